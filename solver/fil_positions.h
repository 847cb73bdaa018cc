/* fil_positions.h: the one reader of a filament's stations from a file, for
 * the solver (initial.shape = file) and the catalogue (`catalogue classify`).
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

#endif
