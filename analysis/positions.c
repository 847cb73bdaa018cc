/* Reading a filament's stations from a CSV or from the last snapshot of an
 * H5MD run file (the layout the solver writes, docs/runfile.md). */
#include "cat.h"

#include <errno.h>
#include <hdf5.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define H5MD_POSITION "/particles/filament/position/value"
#define H5MD_TIME "/particles/filament/position/time"

typedef struct points {
    double *x, *y;
    size_t n, cap;
} points;

static int push(points *p, double x, double y)
{
    if (p->n == p->cap) {
        size_t cap = p->cap ? 2 * p->cap : 256;
        double *nx = realloc(p->x, cap * sizeof *nx);
        if (!nx) return -1;
        p->x = nx;
        double *ny = realloc(p->y, cap * sizeof *ny);
        if (!ny) return -1;
        p->y = ny;
        p->cap = cap;
    }
    p->x[p->n] = x;
    p->y[p->n++] = y;
    return 0;
}

/* "x,y" with optional blanks; 1 when the whole line is that. */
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
    while (*end == ' ' || *end == '\t' || *end == '\r' || *end == '\n') end++;
    return *end == '\0';
}

static int read_csv(const char *path, points *p, cat_error *err)
{
    FILE *f = fopen(path, "r");
    if (!f) return cat_error_set(err, CAT_EINVAL, "%s: cannot open (%s)", path, strerror(errno));
    char line[1024];
    int rc = CAT_OK, lineno = 0, data = 0;
    while (!rc && fgets(line, sizeof line, f)) {
        lineno++;
        const char *t = line + strspn(line, " \t\r\n");
        if (!*t || *t == '#') continue;
        double x, y;
        if (parse_xy(t, &x, &y)) {
            if (push(p, x, y)) rc = cat_error_set(err, CAT_ENOMEM, "%s: out of memory", path);
        } else if (data) { /* only the first line may be a header */
            t = strtok(line, "\r\n");
            rc = cat_error_set(err, CAT_EINVAL, "%s:%d: '%.60s' is not x,y", path, lineno,
                               t ? t : "");
        }
        data = 1;
    }
    fclose(f);
    return rc;
}

static int read_h5md(const char *path, long snapshot, points *p, double *time, size_t *count,
                     cat_error *err)
{
    int rc = CAT_OK;
    hid_t file = H5Fopen(path, H5F_ACC_RDONLY, H5P_DEFAULT), set = -1, space = -1, mem = -1;
    if (file < 0) return cat_error_set(err, CAT_EINVAL, "%s: unreadable HDF5 file", path);
    hsize_t dims[3];
    if (H5Lexists(file, "/particles", H5P_DEFAULT) <= 0 ||
        H5Lexists(file, "/particles/filament", H5P_DEFAULT) <= 0 ||
        H5Lexists(file, "/particles/filament/position", H5P_DEFAULT) <= 0 ||
        (set = H5Dopen2(file, H5MD_POSITION, H5P_DEFAULT)) < 0 ||
        (space = H5Dget_space(set)) < 0 || H5Sget_simple_extent_ndims(space) != 3 ||
        H5Sget_simple_extent_dims(space, dims, NULL) != 3 || dims[2] != 2 || dims[0] < 1) {
        rc = cat_error_set(err, CAT_EINVAL, "%s: no dataset %s of shape (snapshots, N, 2)", path,
                           H5MD_POSITION);
        goto done;
    }
    if (count) *count = (size_t)dims[0];
    long nsnap = (long)dims[0], k = snapshot < 0 ? nsnap + snapshot : snapshot;
    if (k < 0 || k >= nsnap) {
        rc = cat_error_set(err, CAT_EINVAL, "--snapshot: %ld is outside the %ld snapshots of %s",
                           snapshot, nsnap, path);
        goto done;
    }
    size_t n = (size_t)dims[1];
    double *xy = malloc(2 * n * sizeof *xy + 1);
    if (!xy) {
        rc = cat_error_set(err, CAT_ENOMEM, "%s: out of memory", path);
        goto done;
    }
    hsize_t start[3] = {(hsize_t)k, 0, 0}, block[3] = {1, dims[1], 2};
    mem = H5Screate_simple(3, block, NULL);
    if (H5Sselect_hyperslab(space, H5S_SELECT_SET, start, NULL, block, NULL) < 0 ||
        H5Dread(set, H5T_NATIVE_DOUBLE, mem, space, H5P_DEFAULT, xy) < 0)
        rc = cat_error_set(err, CAT_EINVAL, "%s: cannot read snapshot %ld of %s", path, k,
                           H5MD_POSITION);
    for (size_t i = 0; !rc && i < n; i++)
        if (push(p, xy[2 * i], xy[2 * i + 1])) rc = cat_error_set(err, CAT_ENOMEM, "out of memory");
    free(xy);
    if (time) {
        *time = NAN;
        hid_t ts = H5Lexists(file, H5MD_TIME, H5P_DEFAULT) > 0
                       ? H5Dopen2(file, H5MD_TIME, H5P_DEFAULT) : -1;
        hid_t tsp = ts >= 0 ? H5Dget_space(ts) : -1;
        hsize_t nt;
        if (tsp >= 0 && H5Sget_simple_extent_ndims(tsp) == 1 &&
            H5Sget_simple_extent_dims(tsp, &nt, NULL) == 1 && nt == dims[0]) {
            hsize_t last = (hsize_t)k, one = 1;
            hid_t m1 = H5Screate_simple(1, &one, NULL);
            H5Sselect_hyperslab(tsp, H5S_SELECT_SET, &last, NULL, &one, NULL);
            if (H5Dread(ts, H5T_NATIVE_DOUBLE, m1, tsp, H5P_DEFAULT, time) < 0) *time = NAN;
            H5Sclose(m1);
        }
        if (tsp >= 0) H5Sclose(tsp);
        if (ts >= 0) H5Dclose(ts);
    }
done:
    if (mem >= 0) H5Sclose(mem);
    if (space >= 0) H5Sclose(space);
    if (set >= 0) H5Dclose(set);
    H5Fclose(file);
    return rc;
}

int cat_read_positions(const char *path, double **x, double **y, size_t *n, double *time,
                       cat_error *err)
{
    return cat_read_snapshot(path, -1, x, y, n, time, NULL, err);
}

int cat_read_snapshot(const char *path, long snapshot, double **x, double **y, size_t *n,
                      double *time, size_t *count, cat_error *err)
{
    points p = {0};
    /* Errors come back as cat_error; HDF5 must not print its own stack. */
    H5Eset_auto2(H5E_DEFAULT, NULL, NULL);
    FILE *probe = fopen(path, "rb");
    if (!probe) return cat_error_set(err, CAT_EINVAL, "%s: cannot open (%s)", path, strerror(errno));
    fclose(probe);
    if (time) *time = NAN;
    if (count) *count = 1;
    int rc = H5Fis_hdf5(path) > 0 ? read_h5md(path, snapshot, &p, time, count, err)
                                  : read_csv(path, &p, err);
    if (!rc && p.n < 3)
        rc = cat_error_set(err, CAT_EINVAL, "%s: %zu stations, at least 3 needed", path, p.n);
    if (rc) {
        free(p.x), free(p.y);
        return rc;
    }
    *x = p.x;
    *y = p.y;
    *n = p.n;
    return CAT_OK;
}
