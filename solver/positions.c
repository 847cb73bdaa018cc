/* Reading a filament's stations from a CSV or from a snapshot of an H5MD run
 * file (docs/runfile.md, "Positions files"): the one reader of the solver's
 * initial shapes and of `catalogue classify`. */
#include "fil_positions.h"

#include <errno.h>
#include <hdf5.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define H5MD_POSITION "/particles/filament/position/value"
#define H5MD_TIME "/particles/filament/position/time"

/* Appends a station, doubling the arrays when full; -1 when out of memory
 * (the stations read so far stay valid). */
static int push(fil_positions *p, size_t *cap, double x, double y)
{
    if (p->n == *cap) {
        size_t n = *cap ? 2 * *cap : 256;
        double *nx = realloc(p->x, n * sizeof *nx);
        if (!nx) return -1;
        p->x = nx;
        double *ny = realloc(p->y, n * sizeof *ny);
        if (!ny) return -1;
        p->y = ny;
        *cap = n;
    }
    p->x[p->n] = x;
    p->y[p->n++] = y;
    return 0;
}

static int blank(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n'; }

/* 1 when the whole line is "x,y" (blanks allowed around both numbers). */
static int parse_xy(const char *line, double *x, double *y)
{
    char *end;
    *x = strtod(line, &end);
    if (end == line) return 0;
    while (*end == ' ' || *end == '\t') end++;
    if (*end++ != ',') return 0;
    const char *rest = end;
    *y = strtod(rest, &end);
    if (end == rest) return 0;
    while (blank(*end)) end++;
    return *end == '\0';
}

/* A header: the first line with content, when it does not start with a number. */
static int header(const char *t)
{
    char *end;
    strtod(t, &end);
    return end == t;
}

static int read_csv(FILE *f, const char *path, fil_positions *p, fil_error *err)
{
    char *line = NULL;
    size_t size = 0, lineno = 0, cap = 0;
    int rc = FIL_OK, content = 0; /* content: lines seen that are not blank or comments */
    while (!rc) {
        errno = 0;
        if (getline(&line, &size, f) == -1) {
            if (!feof(f)) /* an error, not the end: nothing read so far is the whole file */
                rc = errno == ENOMEM ? fil_error_set(err, FIL_ENOMEM, "%s: out of memory", path)
                                     : fil_error_set(err, FIL_EIO, "%s: read error (%s)", path,
                                                     strerror(errno));
            break;
        }
        lineno++;
        char *t = line;
        while (blank(*t)) t++;
        if (!*t || *t == '#') continue;
        char *e = t + strlen(t);
        while (e > t && blank(e[-1])) *--e = '\0'; /* for the message: no CR, no LF */
        double x, y;
        if (parse_xy(t, &x, &y)) {
            if (!isfinite(x) || !isfinite(y))
                rc = fil_error_set(err, FIL_EINVAL, "%s:%zu: '%.60s' is not finite", path,
                                   lineno, t);
            else if (push(p, &cap, x, y))
                rc = fil_error_set(err, FIL_ENOMEM, "%s: out of memory at line %zu", path, lineno);
        } else if (content || !header(t)) {
            rc = fil_error_set(err, FIL_EINVAL, "%s:%zu: '%.60s' is not an x,y line", path,
                               lineno, t);
        }
        content = 1;
    }
    free(line);
    return rc;
}

/* The time of snapshot k, NAN when the file has no time series of its length. */
static double snapshot_time(hid_t file, hsize_t nsnap, hsize_t k)
{
    double time = NAN;
    hid_t ts = H5Lexists(file, H5MD_TIME, H5P_DEFAULT) > 0 ? H5Dopen2(file, H5MD_TIME, H5P_DEFAULT)
                                                           : -1;
    hid_t space = ts >= 0 ? H5Dget_space(ts) : -1;
    hsize_t nt, one = 1;
    if (space >= 0 && H5Sget_simple_extent_ndims(space) == 1 &&
        H5Sget_simple_extent_dims(space, &nt, NULL) == 1 && nt == nsnap) {
        hid_t mem = H5Screate_simple(1, &one, NULL);
        if (H5Sselect_hyperslab(space, H5S_SELECT_SET, &k, NULL, &one, NULL) < 0 ||
            H5Dread(ts, H5T_NATIVE_DOUBLE, mem, space, H5P_DEFAULT, &time) < 0)
            time = NAN;
        H5Sclose(mem);
    }
    if (space >= 0) H5Sclose(space);
    if (ts >= 0) H5Dclose(ts);
    return time;
}

static int read_h5md(const char *path, long snapshot, fil_positions *p, fil_error *err)
{
    hid_t file = H5Fopen(path, H5F_ACC_RDONLY, H5P_DEFAULT), set = -1, space = -1, mem = -1;
    if (file < 0) return fil_error_set(err, FIL_EIO, "%s: cannot open as HDF5", path);
    int rc = FIL_OK;
    hsize_t dims[3];
    double *xy = NULL;
    if (H5Lexists(file, "/particles", H5P_DEFAULT) <= 0 ||
        H5Lexists(file, "/particles/filament", H5P_DEFAULT) <= 0 ||
        H5Lexists(file, "/particles/filament/position", H5P_DEFAULT) <= 0 ||
        H5Lexists(file, H5MD_POSITION, H5P_DEFAULT) <= 0 ||
        (set = H5Dopen2(file, H5MD_POSITION, H5P_DEFAULT)) < 0 ||
        (space = H5Dget_space(set)) < 0 || H5Sget_simple_extent_ndims(space) != 3 ||
        H5Sget_simple_extent_dims(space, dims, NULL) != 3 || dims[2] != 2 || dims[0] < 1) {
        rc = fil_error_set(err, FIL_EINVAL, "%s: no dataset %s of shape (snapshots, N, 2)", path,
                           H5MD_POSITION);
        goto done;
    }
    p->count = (size_t)dims[0];
    long nsnap = (long)dims[0], k = snapshot < 0 ? nsnap + snapshot : snapshot;
    if (k < 0 || k >= nsnap) {
        rc = fil_error_set(err, FIL_EINVAL, "--snapshot: %ld is outside the %ld snapshots of %s",
                           snapshot, nsnap, path);
        goto done;
    }
    const size_t n = (size_t)dims[1];
    xy = malloc(2 * n * sizeof *xy + 1);
    p->x = malloc(n * sizeof *p->x + 1);
    p->y = malloc(n * sizeof *p->y + 1);
    if (!xy || !p->x || !p->y) {
        rc = fil_error_set(err, FIL_ENOMEM, "%s: out of memory", path);
        goto done;
    }
    hsize_t start[3] = {(hsize_t)k, 0, 0}, block[3] = {1, dims[1], 2};
    mem = H5Screate_simple(3, block, NULL);
    if (H5Sselect_hyperslab(space, H5S_SELECT_SET, start, NULL, block, NULL) < 0 ||
        H5Dread(set, H5T_NATIVE_DOUBLE, mem, space, H5P_DEFAULT, xy) < 0) {
        rc = fil_error_set(err, FIL_EIO, "%s: cannot read snapshot %ld of %s", path, k,
                           H5MD_POSITION);
        goto done;
    }
    for (size_t i = 0; i < n; i++) {
        p->x[i] = xy[2 * i];
        p->y[i] = xy[2 * i + 1];
        if (!isfinite(p->x[i]) || !isfinite(p->y[i])) {
            rc = fil_error_set(err, FIL_EINVAL, "%s: station %zu of snapshot %ld is not finite",
                               path, i, k);
            goto done;
        }
    }
    p->n = n;
    p->time = snapshot_time(file, dims[0], (hsize_t)k);
done:
    free(xy);
    if (mem >= 0) H5Sclose(mem);
    if (space >= 0) H5Sclose(space);
    if (set >= 0) H5Dclose(set);
    H5Fclose(file);
    return rc;
}

int fil_read_positions(const char *path, long snapshot, fil_positions *out, fil_error *err)
{
    fil_positions p = {.time = NAN, .count = 1};
    memset(out, 0, sizeof *out);
    FILE *f = fopen(path, "rb");
    if (!f) return fil_error_set(err, FIL_EIO, "%s: cannot open (%s)", path, strerror(errno));
    /* errors come back as fil_error: HDF5's own printer is off for the call */
    base_h5_printer printer;
    base_h5_quiet(&printer);
    int rc = H5Fis_hdf5(path) > 0 ? read_h5md(path, snapshot, &p, err) : read_csv(f, path, &p, err);
    base_h5_restore(&printer);
    fclose(f);
    if (!rc && p.n < FIL_POSITIONS_MIN)
        rc = fil_error_set(err, FIL_EINVAL, "%s: %zu stations, at least %d needed", path, p.n,
                           FIL_POSITIONS_MIN);
    if (rc) {
        fil_positions_free(&p);
        return rc;
    }
    *out = p;
    return FIL_OK;
}

void fil_positions_free(fil_positions *p)
{
    free(p->x);
    free(p->y);
    p->x = p->y = NULL;
    p->n = 0;
}
