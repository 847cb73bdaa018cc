/* fil_positions.h: the one reader of a filament's stations from a file, for
 * the solver (initial.shape = file), the catalogue (`catalogue classify`)
 * and the movies (`filament movie`).
 * Part of libfil's public API beside fil.h; the rules are docs/runfile.md,
 * "Positions files". */
#ifndef FIL_POSITIONS_H
#define FIL_POSITIONS_H

#include "fil.h"

#include <stddef.h>

/* At least this many stations, from either kind of file. */
#define FIL_POSITIONS_MIN 3

typedef struct fil_positions {
    double *x, *y; /* n stations in file order, malloc'ed */
    size_t n;
    double time;   /* the snapshot's time; NAN from a CSV or a run file without times */
    size_t count;  /* snapshots in the file: 1 for a CSV, whose one shape any index names */
} fil_positions;

/* Reads snapshot `snapshot` (negative: from the end, -1 the last) of the
 * H5MD run file at `path` (/particles/filament/position/value, (n_snap, N, 2)),
 * or the stations of a CSV of x,y lines (an optional header line, blank lines
 * and #-comments skipped, CRLF or LF). Every value finite, at least
 * FIL_POSITIONS_MIN stations. FIL_EIO when the file cannot be opened or read,
 * FIL_EINVAL when its content is not positions (the message names the file,
 * and the line of a CSV), FIL_ENOMEM. On failure *out holds nothing. */
int fil_read_positions(const char *path, long snapshot, fil_positions *out, fil_error *err);
void fil_positions_free(fil_positions *p);

/* Every snapshot of a run file, as `filament movie` draws them. */
typedef struct fil_frames {
    size_t n, m;     /* snapshots, stations */
    double *xy;      /* (n, m, 2) */
    double *t;       /* (n) */
    double *energy;  /* (n): the energy trace interpolated at the snapshot times */
    double epsilon;  /* the run's contact radius */
} fil_frames;

/* Reads the H5MD run file at `path`: its positions (n >= 1 snapshots of
 * m >= 2 stations, finite), their times (n, finite, in order), the energy
 * trace /observables/energy/{time,value} (at least one point, times in
 * order) and /parameters epsilon (in a scene's range (0, 0.25]).
 * FIL_EINVAL naming the file, the dataset and the value when any is
 * missing or malformed, FIL_EIO when the file cannot be opened, FIL_ENOMEM.
 * On failure *out holds nothing. */
int fil_read_frames(const char *path, fil_frames *out, fil_error *err);
void fil_frames_free(fil_frames *f);

#endif
