/* Shared test helpers: running the project's commands, reading their JSON,
 * and classifying a run's final shape. */
#ifndef TESTUTIL_H
#define TESTUTIL_H
#include "fil.h"

#include <jansson.h>

/* Path of a command in the bin directory the Makefile names in FIL_BIN. */
const char *tu_bin(const char *command);

/* Runs `cmdline` with /bin/sh; returns its exit code (or -1) and, when `out`
 * is not NULL, its stdout as a malloc'ed string; stderr goes to `err` likewise. */
int tu_run(const char *cmdline, char **out, char **err);

/* Parses `text` as one JSON value; fails the running test when it is not. */
json_t *tu_json(const char *text);

/* A fresh empty directory under TMPDIR, malloc'ed path. */
char *tu_tmpdir(void);

/* Writes `text` to `path`; fails the running test on error. */
void tu_write(const char *path, const char *text);

/* Writes the H5MD positions of a run file at `path`: nsnap snapshots of n
 * stations, xy[2 (k n + i) + c], as /particles/filament/position/value
 * (nsnap, n, 2), and their times t[k] as .../position/time unless t is NULL. */
void tu_write_positions_h5md(const char *path, size_t nsnap, size_t n, const double *xy,
                             const double *t);

/* The values of dataset `name` in the HDF5 file `path` in their native type,
 * malloc'ed, their size in bytes in *bytes; NULL (and *bytes 0) when the
 * file or the dataset is not there. */
void *tu_read_dataset(const char *path, const char *name, size_t *bytes);

/* The string attribute `attr` of the object `obj` in the HDF5 file `path`,
 * malloc'ed; NULL when absent. */
char *tu_read_string_attr(const char *path, const char *obj, const char *attr);

/* Parses the scene `text` and runs it into r (fil_run, no progress); fails
 * the running test when either is refused. */
void tu_run_scene(const char *text, fil_result *r);

/* The class name of a run's last snapshot (docs/shapes.md, with the
 * contact radius epsilon), its loop count in *loops; fails the running test
 * when the classifier does. */
const char *tu_final_class(const fil_result *r, double epsilon, int *loops);

/* The closest approach, over every snapshot of r, of two stations more than
 * `gap` apart in arc length, the ends included. */
double tu_closest_far_pair(const fil_result *r, double gap);
#endif
