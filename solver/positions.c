/* Reading a filament's stations from a CSV or from a snapshot of an H5MD run
 * file (docs/runfile.md, "Positions files"): the one reader of the solver's
 * initial shapes and of `catalogue classify`; and every snapshot of a run
 * file with its times and energies, for `filament movie`. Every count is
 * checked against what the file stores before it sizes anything. */
#include "fil_positions.h"

#include <errno.h>
#include <hdf5.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define H5MD_POSITION "/particles/filament/position/value"
#define H5MD_TIME "/particles/filament/position/time"
#define H5MD_ENERGY_TIME "/observables/energy/time"
#define H5MD_ENERGY "/observables/energy/value"
/* a scene's largest epsilon (docs/scene.md): a movie's contact marks scale with it */
#define EPSILON_MAX 0.25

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

/* Dataset `name` of the run file, of numbers on `rank` axes that the file
 * stores in full (base_h5_open_dataset); -1 after the message naming the
 * file, the dataset and why not. */
static hid_t open_numbers(hid_t file, const char *path, const char *name, int rank,
                          hsize_t *dims, fil_error *err)
{
    char why[BASE_H5_WHY_MAX];
    hid_t ds = base_h5_open_dataset(file, name, BASE_H5_NUMBERS, rank, dims, why);
    if (ds < 0) fil_error_set(err, FIL_EINVAL, "%s: %s: %s", path, name, why);
    return ds;
}

/* The selection `space` of the open dataset into `mem`, as doubles: a
 * checksum that does not match is the file's fault, as a missing dataset. */
static int read_doubles(hid_t ds, hid_t mem, hid_t space, double *out, const char *path,
                        const char *name, fil_error *err)
{
    if (H5Dread(ds, H5T_NATIVE_DOUBLE, mem, space, H5P_DEFAULT, out) >= 0) return FIL_OK;
    return fil_error_set(err, FIL_EINVAL, "%s: %s: cannot be read (corrupt: checksum mismatch)",
                         path, name);
}

/* The whole of dataset `name` on `rank` axes (their lengths into dims), malloc'ed. */
static int read_all(hid_t file, const char *path, const char *name, int rank, hsize_t *dims,
                    double **out, fil_error *err)
{
    *out = NULL;
    hid_t ds = open_numbers(file, path, name, rank, dims, err);
    if (ds < 0) return FIL_EINVAL;
    size_t n = 1;
    for (int d = 0; d < rank; d++) n *= (size_t)dims[d];
    *out = malloc(n * sizeof **out + 1);
    int rc = !*out ? fil_error_set(err, FIL_ENOMEM, "%s: out of memory", path)
                   : read_doubles(ds, H5S_ALL, H5S_ALL, *out, path, name, err);
    H5Dclose(ds);
    if (rc) {
        free(*out);
        *out = NULL;
    }
    return rc;
}

/* The time of snapshot k, NAN when the file has no times; times that are
 * not one number a snapshot are refused. */
static int snapshot_time(hid_t file, const char *path, hsize_t nsnap, hsize_t k, double *time,
                         fil_error *err)
{
    *time = NAN;
    if (!base_h5_exists(file, H5MD_TIME)) return FIL_OK;
    hsize_t nt, one = 1;
    hid_t ts = open_numbers(file, path, H5MD_TIME, 1, &nt, err);
    if (ts < 0) return FIL_EINVAL;
    int rc = nt == nsnap ? FIL_OK
                         : fil_error_set(err, FIL_EINVAL, "%s: %s: %llu times for %llu snapshots",
                                         path, H5MD_TIME, (unsigned long long)nt,
                                         (unsigned long long)nsnap);
    hid_t space = H5Dget_space(ts), mem = H5Screate_simple(1, &one, NULL);
    if (!rc && H5Sselect_hyperslab(space, H5S_SELECT_SET, &k, NULL, &one, NULL) < 0)
        rc = fil_error_set(err, FIL_EINVAL, "%s: %s: no time %llu", path, H5MD_TIME,
                           (unsigned long long)k);
    if (!rc) rc = read_doubles(ts, mem, space, time, path, H5MD_TIME, err);
    H5Sclose(mem);
    H5Sclose(space);
    H5Dclose(ts);
    return rc;
}

/* Snapshot k of the open positions dataset `set` of dims (nsnap, n, 2). */
static int read_snapshot(hid_t set, const hsize_t *dims, hsize_t k, const char *path,
                         fil_positions *p, fil_error *err)
{
    const size_t n = (size_t)dims[1];
    double *xy = malloc(2 * n * sizeof *xy + 1);
    p->x = malloc(n * sizeof *p->x + 1);
    p->y = malloc(n * sizeof *p->y + 1);
    hsize_t start[3] = {k, 0, 0}, block[3] = {1, dims[1], 2};
    hid_t space = H5Dget_space(set), mem = H5Screate_simple(3, block, NULL);
    int rc = !xy || !p->x || !p->y ? fil_error_set(err, FIL_ENOMEM, "%s: out of memory", path)
             : H5Sselect_hyperslab(space, H5S_SELECT_SET, start, NULL, block, NULL) < 0
                 ? fil_error_set(err, FIL_EINVAL, "%s: no snapshot %llu", path,
                                 (unsigned long long)k)
                 : read_doubles(set, mem, space, xy, path, H5MD_POSITION, err);
    for (size_t i = 0; !rc && i < n; i++) {
        p->x[i] = xy[2 * i];
        p->y[i] = xy[2 * i + 1];
        if (!isfinite(p->x[i]) || !isfinite(p->y[i]))
            rc = fil_error_set(err, FIL_EINVAL, "%s: station %zu of snapshot %llu is not finite",
                               path, i, (unsigned long long)k);
    }
    if (!rc) p->n = n;
    H5Sclose(mem);
    H5Sclose(space);
    free(xy);
    return rc;
}

/* An HDF5 file that the C library could tell by its signature and still
 * cannot open is cut short or damaged: bad input, as a bad field is. */
static hid_t open_run_file(const char *path, fil_error *err)
{
    hid_t file = H5Fopen(path, H5F_ACC_RDONLY, H5P_DEFAULT);
    if (file < 0)
        fil_error_set(err, FIL_EINVAL, "%s: cannot open as HDF5 (truncated or corrupt)", path);
    return file;
}

static int read_h5md(const char *path, long snapshot, fil_positions *p, fil_error *err)
{
    hid_t file = open_run_file(path, err);
    if (file < 0) return FIL_EINVAL;
    hsize_t dims[3];
    hid_t set = open_numbers(file, path, H5MD_POSITION, 3, dims, err);
    int rc = set < 0 ? FIL_EINVAL : FIL_OK;
    if (!rc && (dims[0] < 1 || dims[2] != 2))
        rc = fil_error_set(err, FIL_EINVAL,
                           "%s: %s: shape (%llu, %llu, %llu), not (snapshots, N, 2)", path,
                           H5MD_POSITION, (unsigned long long)dims[0],
                           (unsigned long long)dims[1], (unsigned long long)dims[2]);
    long nsnap = rc ? 0 : (long)dims[0], k = snapshot < 0 ? nsnap + snapshot : snapshot;
    if (!rc && (k < 0 || k >= nsnap))
        rc = fil_error_set(err, FIL_EINVAL, "--snapshot: %ld is outside the %ld snapshots of %s",
                           snapshot, nsnap, path);
    if (!rc) {
        p->count = (size_t)nsnap;
        rc = read_snapshot(set, dims, (hsize_t)k, path, p, err);
    }
    if (!rc) rc = snapshot_time(file, path, dims[0], (hsize_t)k, &p->time, err);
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

/* -------------------------------------------------------------- frames */

static int read_epsilon(hid_t file, const char *path, double *eps, fil_error *err)
{
    char why[BASE_H5_WHY_MAX];
    int got = base_h5_get_number(file, "/parameters", "epsilon", H5T_NATIVE_DOUBLE, eps, why);
    if (got)
        return fil_error_set(err, FIL_EINVAL, "%s: /parameters attribute epsilon: %s", path,
                             got > 0 ? "missing" : why);
    if (!(*eps > 0 && *eps <= EPSILON_MAX))
        return fil_error_set(err, FIL_EINVAL,
                             "%s: /parameters attribute epsilon: %g is out of range (0, %g]", path,
                             *eps, EPSILON_MAX);
    return FIL_OK;
}

/* The energy trace at time t: linear between trace points, the end values
 * outside them. */
static double energy_at(const double *et, const double *ev, size_t n, double t)
{
    if (t <= et[0]) return ev[0];
    if (t >= et[n - 1]) return ev[n - 1];
    size_t lo = 0, hi = n - 1;
    while (hi - lo > 1) {
        size_t mid = (lo + hi) / 2;
        if (et[mid] <= t) lo = mid;
        else hi = mid;
    }
    double w = et[hi] > et[lo] ? (t - et[lo]) / (et[hi] - et[lo]) : 0;
    return ev[lo] + w * (ev[hi] - ev[lo]);
}

/* Finite positions at times in order, a trace in order; then the energies. */
static int check_frames(const char *path, fil_frames *f, const double *et, const double *ev,
                        size_t ne, fil_error *err)
{
    for (size_t k = 0; k < f->n; k++) {
        if (!isfinite(f->t[k]) || (k && f->t[k] < f->t[k - 1]))
            return fil_error_set(err, FIL_EINVAL, "%s: %s[%zu]: %g is not a finite time after the "
                                 "one before", path, H5MD_TIME, k, f->t[k]);
        for (size_t i = 0; i < 2 * f->m; i++)
            if (!isfinite(f->xy[2 * f->m * k + i]))
                return fil_error_set(err, FIL_EINVAL, "%s: %s: snapshot %zu is not finite", path,
                                     H5MD_POSITION, k);
    }
    for (size_t j = 1; j < ne; j++)
        if (!(et[j] >= et[j - 1]))
            return fil_error_set(err, FIL_EINVAL, "%s: %s[%zu]: %g is not a time after the one "
                                 "before", path, H5MD_ENERGY_TIME, j, et[j]);
    if (!(f->energy = malloc(f->n * sizeof *f->energy)))
        return fil_error_set(err, FIL_ENOMEM, "%s: out of memory", path);
    for (size_t k = 0; k < f->n; k++) f->energy[k] = energy_at(et, ev, ne, f->t[k]);
    return FIL_OK;
}

static int read_frames(const char *path, fil_frames *f, fil_error *err)
{
    hid_t file = open_run_file(path, err);
    if (file < 0) return FIL_EINVAL;
    hsize_t pd[3], td[1], ed[1], vd[1];
    double *et = NULL, *ev = NULL;
    int rc = read_all(file, path, H5MD_POSITION, 3, pd, &f->xy, err);
    if (!rc && (pd[0] < 1 || pd[1] < 2 || pd[2] != 2))
        rc = fil_error_set(err, FIL_EINVAL, "%s: %s: shape (%llu, %llu, %llu), expected "
                           "(snapshots >= 1, stations >= 2, 2)", path, H5MD_POSITION,
                           (unsigned long long)pd[0], (unsigned long long)pd[1],
                           (unsigned long long)pd[2]);
    if (!rc) rc = read_all(file, path, H5MD_TIME, 1, td, &f->t, err);
    if (!rc && td[0] != pd[0])
        rc = fil_error_set(err, FIL_EINVAL, "%s: %s: %llu times for %llu snapshots", path,
                           H5MD_TIME, (unsigned long long)td[0], (unsigned long long)pd[0]);
    if (!rc) rc = read_all(file, path, H5MD_ENERGY_TIME, 1, ed, &et, err);
    if (!rc) rc = read_all(file, path, H5MD_ENERGY, 1, vd, &ev, err);
    if (!rc && (vd[0] != ed[0] || ed[0] < 1))
        rc = fil_error_set(err, FIL_EINVAL, "%s: /observables/energy: %llu values for %llu times",
                           path, (unsigned long long)vd[0], (unsigned long long)ed[0]);
    if (!rc) rc = read_epsilon(file, path, &f->epsilon, err);
    H5Fclose(file);
    if (!rc) {
        f->n = (size_t)pd[0];
        f->m = (size_t)pd[1];
        rc = check_frames(path, f, et, ev, (size_t)ed[0], err);
    }
    free(et);
    free(ev);
    return rc;
}

int fil_read_frames(const char *path, fil_frames *out, fil_error *err)
{
    fil_frames f = {0};
    memset(out, 0, sizeof *out);
    base_h5_printer printer;
    base_h5_quiet(&printer);
    int rc = H5Fis_hdf5(path) > 0
                 ? read_frames(path, &f, err)
                 : fil_error_set(err, FIL_EINVAL, "%s: not an HDF5 file (a run file of %s)", path,
                                 "filament run");
    base_h5_restore(&printer);
    if (rc) {
        fil_frames_free(&f);
        return rc;
    }
    *out = f;
    return FIL_OK;
}

void fil_frames_free(fil_frames *f)
{
    free(f->xy);
    free(f->t);
    free(f->energy);
    memset(f, 0, sizeof *f);
}
