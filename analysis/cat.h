/* cat.h: the public API of the analysis library (prefix cat_): shape
 * descriptors and the classifier of a filament's centreline, synthetic
 * archetypes of each class, and the HDF5 shape catalogue of a sweep.
 *
 * The library knows nothing of the solver: it takes positions as plain arrays
 * (x[i], y[i]) of stations ordered by arc length (`catalogue classify` reads
 * them from files with the solver's reader, fil_positions.h). Criteria:
 * docs/shapes.md; the file format: docs/catalogue.md.
 *
 * Conventions: functions return CAT_OK (0) or an error code and fill a
 * cat_error (when not NULL) with one line naming the field and the value;
 * nothing here prints or exits. No globals. GSL's error handler is the
 * program's (solver/fil.h): a GSL failure comes back as a status once the
 * program has turned GSL's aborting default off, as the commands do. */
#ifndef CAT_H
#define CAT_H

#include <stddef.h>
#include <stdint.h>

#include "base.h"

/* ---------------------------------------------------------------- errors */

/* The project's one error type and codes (base.h) under this module's prefix. */
enum cat_code {
    CAT_OK = BASE_OK,
    CAT_EINVAL = BASE_EINVAL,       /* bad input: an argument, a field or an input file */
    CAT_ENOMEM = BASE_ENOMEM,       /* allocation failed */
    CAT_EIO = BASE_EIO,             /* a file could not be written */
    CAT_EFORMAT = BASE_EFORMAT,     /* not a catalogue, another schema, truncated or corrupt */
    CAT_ENOTFOUND = BASE_ENOTFOUND, /* no such run in the catalogue */
};

typedef base_error cat_error;
#define cat_error_set base_error_set

/* The code's version string (git describe at build time). */
#define cat_version base_version

/* ------------------------------------------------- shape analysis (shape.c) */

/* The classes of docs/shapes.md, X(ID, "name"), in the order of the
 * catalogue's counts and of `catalogue stats`. */
#define CAT_CLASSES(X)         \
    X(STRAIGHT, "straight")    \
    X(ARC, "arc")              \
    X(WAVY, "wavy")            \
    X(HAIRPIN, "hairpin")      \
    X(NEEDLE, "needle")        \
    X(RACQUET, "racquet")      \
    X(LOOP, "loop")            \
    X(ACCORDION, "accordion")  \
    X(OTHER, "other")

enum cat_class {
#define CAT_X(id, name) CAT_##id,
    CAT_CLASSES(CAT_X)
#undef CAT_X
    CAT_NCLASSES
};

/* "straight", "arc", ...; NULL outside the enum. */
const char *cat_class_name(enum cat_class c);
/* The class called `name`, or -1. */
int cat_class_from_name(const char *name);

/* Thresholds of the analysis, in units of the filament length (angles in
 * radians). cat_shape_defaults derives them from the filament radius
 * epsilon; docs/shapes.md says why each default is what it is. */
typedef struct cat_shape_opts {
    double contact;   /* two stations touch when closer than this (3 epsilon) */
    double exclude;   /* ... and more than this apart in arc length (2 contact) */
    double min_band;  /* shorter contact bands are ignored (contact / 2) */
    double eye_max;   /* an antiparallel band closes a loop when the arc it
                         encloses is longer than this (4 contact) */
    double bend_min;  /* the tangent must turn back by this to end a bend (0.25) */
    double fold_turn; /* a bend turning at least this is a fold (3 pi / 4) */
} cat_shape_opts;

void cat_shape_defaults(cat_shape_opts *opts, double epsilon);

/* A contact band: a connected run of contact pairs (s_a, s_b), s_a < s_b.
 * Side a spans [a0, a1] and side b [b0, b1] in arc length. */
typedef struct cat_band {
    int parallel;     /* 1: the strands run the same way, 0: opposite ways */
    double a0, a1, b0, b1;
    double length;    /* mean of the two sides' extents */
    double eye;       /* arc length enclosed by the band's closest pair */
    double gap;       /* mean distance between the strands */
    double alignment; /* mean tangent dot product, in [-1, 1] */
    int loop;         /* 1 when the band closes a loop (see docs/shapes.md) */
    int generation;   /* 1: a fold, 2: a fold of a fold, ...; 0: parallel (cat_fold_generations) */
} cat_band;

typedef struct cat_shape {
    enum cat_class cls;
    int loops, folds, contacts;   /* contacts: number of bands */
    int bends, inflections, crossings;
    double length, end_to_end, gyration_radius;
    double aspect;                /* minor / major principal axis, in [0, 1] */
    double turning;               /* total signed turning angle of the tangent */
    double total_curvature;       /* integral of |kappa| ds */
    double max_curvature;         /* max |kappa| over the stations */
    double tail0, tail1;          /* arc length from each end to the first contact */
    /* The transverse wave: the deviation of the centreline from its
     * end-to-end chord as a sine series in arc length, sum_n b_n sin(n pi s/L)
     * (docs/shapes.md). wave_mode is the power-weighted mean n (a sine
     * a sin(k pi s) gives k), wave_amplitude the largest deviation; both NaN
     * when the ends coincide. Meaningful for a buckled, unfolded filament. */
    double wave_mode, wave_amplitude;
    int generations;              /* the deepest fold generation (cat_fold_generations):
                                     1 folds, 2 folds of folds, ...; 0 without a fold band */
    size_t n;
    double *curvature;            /* n signed values at the stations (malloc'ed) */
    size_t nbands;
    cat_band *bands;              /* malloc'ed, ordered by a0 */
} cat_shape;

/* Analyses the n >= 3 stations (x[i], y[i]) (finite, ordered by arc length,
 * any spacing) and classifies the shape. `opts` NULL means the defaults for
 * epsilon = 0.01. The result does not depend on position, orientation,
 * direction of parameterisation or resolution. Free with cat_shape_free. */
int cat_classify(const double *x, const double *y, size_t n, const cat_shape_opts *opts,
                 cat_shape *out, cat_error *err);
void cat_shape_free(cat_shape *shape);

/* Sets each band's generation (docs/shapes.md, "Folds of folds"): 0 for a
 * parallel band; an antiparallel band (a fold) is of generation 1 unless
 * its span [a0, b1] lies within one side of another antiparallel band (to
 * within that band's gap), a strand already zipped that folds again, and
 * then one more than the deepest such band's. Returns the deepest (0 when
 * there is no antiparallel band). cat_classify calls it, and so does
 * cat_read_run on the bands it reads (the catalogue does not store it). */
int cat_fold_generations(cat_band *bands, size_t nbands);

/* Signed curvature at each station: the Menger curvature of the station and
 * its neighbours (exact on a circle), the ends copy their neighbour. */
int cat_curvature(const double *x, const double *y, size_t n, double *kappa, cat_error *err);

/* --------------------------------------------- archetypes (archetype.c) */

/* n >= 3 stations, uniform in arc length over total length 1, of the class's
 * archetype for filament radius epsilon = 0.01 (the shapes of docs/shapes.md;
 * CAT_OTHER has none). x and y are malloc'ed. */
int cat_archetype(enum cat_class c, size_t n, double **x, double **y, cat_error *err);

/* ------------------------------------------- the table of runs (table.c) */

#define CAT_SCHEMA_VERSION 2

/* One row of /runs. Strings are NUL-terminated; the file stores them as
 * fixed strings of the array size minus one. */
typedef struct cat_row {
    char run_id[17];      /* 16 lowercase hex digits */
    double omega, force, delta;
    char shape[24];       /* initial shape name */
    int32_t mode;
    double k, amplitude;
    int64_t seed;
    double kT;            /* the scene's temperature, B/L (0: deterministic) */
    int64_t replica;      /* the scene's thermal trajectory (0 at kT = 0) */
    char preset[16];
    int32_t M;
    char status[16];      /* a name of enum cat_status */
    char class_name[16];  /* a class name, or "" when there is no final shape */
    int32_t loops, folds, contacts;
    double energy_initial, energy_final, energy_bending, energy_capillary, t_final;
    int64_t steps;
    double wall_s, max_stretch;
    double t_rest;        /* time of the rest that ended the run (stable, rest), else NaN */
    int32_t probes, escapes; /* stability probes made, and those the state escaped from */
    int32_t generations;  /* the final shape's deepest fold generation (cat_shape) */
    char contact_force[16]; /* the scene's near-contact model, "rule" or "barrier"; "" in
                               catalogues written before it was recorded */
    double contact_width; /* the barrier's width in epsilon; NaN for the rule */
    double contact_drag;  /* the lubrication's coefficient (docs/model.md); NaN for the rule */
    /* the energy law (docs/model.md, "The energy law"): the trace intervals
     * whose traced energy rose by more than 1e-5 |E|, of those checked, and
     * the largest rise */
    int64_t energy_rises, energy_checked;
    double energy_rise_max;
    int64_t newton_failures; /* implicit steps refused because Newton did not converge */
    /* equilibrium.spectrum (docs/spectrum.md): the last candidate rest's
     * leading growth rate and eigenvalues above the margin (NaN, -1: none
     * taken), and the candidates found saddles */
    double growth;
    int32_t unstable, saddles;
} cat_row;

/* Where a run ended: the solver's statuses (fil_status_name), then the
 * sweep's own, then the legacy one of catalogues written before the
 * certified rest stop. Only `stable` is a certified stable shape. */
enum cat_status {
#define CAT_X(id, name) CAT_STATUS_##id,
    BASE_RUN_STATUSES(CAT_X) /* the solver's (fil_status_name), in its order */
#undef CAT_X
    CAT_STATUS_FAILED,      /* the run did not run (bad scene, out of memory) */
    CAT_STATUS_EQUILIBRIUM, /* legacy: an uncertified rest */
    CAT_NSTATUS
};

/* "ok", "stable", ...; NULL outside the enum. */
const char *cat_status_name(int status);
/* The status called `name`, or -1. */
int cat_status_from_name(const char *name);

/* Which rows a summary uses: the certified stable shapes, or every run with
 * a final shape (all but diverged and failed). */
enum cat_selection { CAT_SELECT_STABLE, CAT_SELECT_SHAPED };

/* "stable" or "all" (the `catalogue stats` flag that selects it). */
const char *cat_selection_name(enum cat_selection sel);
int cat_row_selected(const cat_row *row, enum cat_selection sel);

enum cat_col_type { CAT_COL_STRING, CAT_COL_INT, CAT_COL_INT64, CAT_COL_DOUBLE };

/* The columns of /runs in file order: the one description of the table that
 * the writer, the reader, the queries and the exports share. */
typedef struct cat_column {
    const char *name;
    enum cat_col_type type;
    size_t offset, size;  /* of the field in cat_row */
    const char *units;    /* "" when dimensionless or not a quantity */
    const char *doc;
    int optional;         /* enum cat_absent */
} cat_column;

/* How a column absent from a catalogue written before it was added reads. */
enum cat_absent {
    CAT_REQUIRED,    /* it is not: the file is refused */
    CAT_ABSENT_NAN,  /* NaN (double) or 0: the quantity was not recorded */
    CAT_ABSENT_ZERO, /* 0: the runs then had no such input, which is its value 0 (kT, replica) */
};

const cat_column *cat_columns(size_t *count);
/* The column called `name`, or NULL. */
const cat_column *cat_column_find(const char *name);
/* A numeric column's value as a double (int64 beyond 2^53 loses digits). */
double cat_row_number(const cat_row *row, const cat_column *col);
/* A string column's value. */
const char *cat_row_string(const cat_row *row, const cat_column *col);
/* Orders rows by the columns `cols`, the first first: numbers numerically
 * (NaN after every number and equal to NaN; int64 by every digit), strings
 * by bytes. */
int cat_row_compare(const cat_row *a, const cat_row *b, const cat_column *const *cols,
                    size_t ncols);
/* Checks run_id, status, class_name and the counts (CAT_EINVAL naming the
 * field and its value): none negative, and the final shape's loops, folds,
 * contacts and generations below CAT_COUNT_MAX. */
int cat_row_check(const cat_row *row, cat_error *err);
/* Above any count of bands, loops or folds of a filament: the finest grid
 * a scene may use has 20001 stations (docs/scene.md). `catalogue stats`
 * counts each loop number from the least to the most, so a row's counts
 * size what it allocates. */
#define CAT_COUNT_MAX 100000

/* --------------------------------------------- the catalogue (store.c) */

/* One run's record: the row plus its arrays. For cat_append the caller owns
 * every pointer; cat_read_run fills malloc'ed arrays freed by cat_run_free. */
typedef struct cat_run {
    cat_row row;
    size_t n;               /* stations of the final shape (0: none) */
    double *x, *y;          /* final shape, n each */
    double *curvature;      /* n, or NULL */
    size_t nbands;
    cat_band *bands;
    size_t nenergy;
    double *energy_time, *energy;  /* the energy trace, nenergy each */
    size_t nsnap;
    double *snap_time;      /* nsnap */
    double *snap_xy;        /* nsnap x n x 2: x, y of station i of snapshot k
                               at [2 (k n + i)], the layout of the dataset */
} cat_run;

/* Copies the classification into run->row (class, loops, folds, contacts)
 * and points run->curvature and run->bands at shape's arrays. */
void cat_run_attach_shape(cat_run *run, const cat_shape *shape);
void cat_run_free(cat_run *run);

typedef struct cat_catalogue cat_catalogue;

/* cat_create's flags: replace an existing file; keep the rows only (the
 * arrays of every run appended are dropped: an ensemble's catalogue); keep
 * the rows and their final shapes, curvatures and bands (the energy traces
 * and snapshots, 80% of a near-empty run's bytes, are dropped). */
#define CAT_OVERWRITE 1u
#define CAT_SUMMARY_ONLY 2u
#define CAT_FINAL_ONLY 4u

/* Creates a catalogue at `path` (refused when it exists unless
 * CAT_OVERWRITE) with the provenance root attributes code_version and
 * config (either may be NULL: stored as ""). */
int cat_create(const char *path, const char *code_version, const char *config, unsigned flags,
               cat_catalogue **out, cat_error *err);
/* Opens an existing catalogue, for appending when `writable`. Anything that
 * is not a readable catalogue of CAT_SCHEMA_VERSION is CAT_EFORMAT. A
 * catalogue written before an optional column existed reads with that column
 * as its enum cat_absent says, and is CAT_EFORMAT for writing. Only one process may have a
 * catalogue open for writing. */
int cat_open(const char *path, int writable, cat_catalogue **out, cat_error *err);
/* Adds one run (its run_id must be new). Rows are buffered and written a
 * block at a time (4096 rows, or 32 MB of arrays), the arrays first and the
 * root's row count last: a writer killed in between leaves the rows of the
 * blocks before, and the next cat_open for writing cuts the rest away. */
int cat_append(cat_catalogue *cat, const cat_run *run, cat_error *err);
/* Writes the rows buffered so far. */
int cat_flush(cat_catalogue *cat, cat_error *err);
/* Flushes, closes and frees (also on error). */
int cat_close(cat_catalogue *cat, cat_error *err);

size_t cat_count(const cat_catalogue *cat);
/* 1 when the catalogue keeps rows without their arrays (CAT_SUMMARY_ONLY). */
int cat_summary_only(const cat_catalogue *cat);
/* 1 when the rows keep their final shapes without traces or snapshots
 * (CAT_FINAL_ONLY). */
int cat_final_only(const cat_catalogue *cat);
/* Provenance: pointers valid until cat_close. config is the configuration
 * the runs belong to (a sweep's config text). */
const char *cat_code_version(const cat_catalogue *cat);
const char *cat_config(const cat_catalogue *cat);
/* Every row, in file order (malloc'ed, *rows NULL when empty): cat_open
 * read and checked them, with the index of every row's arrays. */
int cat_read_table(cat_catalogue *cat, cat_row **rows, size_t *n, cat_error *err);
/* One run's row and arrays (CAT_ENOTFOUND when no row has that run_id;
 * no arrays in a summary-only catalogue). */
int cat_read_run(cat_catalogue *cat, const char *run_id, cat_run *out, cat_error *err);

/* ------------------------------------------ row filters (where.c) */

/* A --where expression over the columns: comparisons (== != < <= > >=)
 * between columns, numbers and double-quoted strings, combined with && || !
 * and parentheses. Errors name the unknown column or give the 1-based
 * position of the syntax error. */
typedef struct cat_where cat_where;

int cat_where_parse(const char *text, cat_where **out, cat_error *err);
int cat_where_match(const cat_where *where, const cat_row *row);
void cat_where_free(cat_where *where);

/* ------------------------------------ ensemble statistics (stats.c) */

/* An estimated probability k/n with its Wilson score interval [lo, hi]:
 * always inside [0, 1] and around p, also at k = 0 and k = n. With n = 0,
 * p is NaN and the interval [0, 1]. */
typedef struct cat_proportion {
    size_t k, n;
    double p, lo, hi;
} cat_proportion;

/* The Wilson score interval of k successes in n trials at a two-sided
 * `confidence` in (0, 1) (0.95: z = 1.95996). */
int cat_wilson(size_t k, size_t n, double confidence, cat_proportion *out, cat_error *err);

#define CAT_ENSEMBLE_INPUTS 10

/* The outcomes of a group of runs that should differ only in their noise
 * seed or thermal replica: the probability of each final class over all the runs (the last,
 * classes[CAT_NCLASSES], is "no final shape": diverged or failed), so they
 * sum to one, and of each loop count over the runs that have a final shape
 * (`shaped`; a run without one has no loop count). `varies` names the input
 * columns (omega, force, delta, shape, mode, k, amplitude, kT, preset, M) that
 * are not constant across the group: when there is any, the group is not an
 * ensemble of seeds and the probabilities mix set-ups. */
typedef struct cat_ensemble {
    size_t runs, shaped;
    cat_proportion classes[CAT_NCLASSES + 1];
    int loops_min, nloops;   /* loops[v]: loops_min + v loops */
    cat_proportion *loops;   /* malloc'ed, nloops entries */
    size_t nvaries;
    const cat_column *varies[CAT_ENSEMBLE_INPUTS];
} cat_ensemble;

int cat_ensemble_stats(const cat_row *const *rows, size_t n, double confidence,
                       cat_ensemble *out, cat_error *err);
void cat_ensemble_free(cat_ensemble *e);

/* ------------------------------- two catalogues side by side (diff.c) */

/* The inputs that pair the runs of two catalogues: the set-up, the seed and
 * the thermal trajectory (kT, replica), not the resolution (preset, M) nor
 * the near-contact model, so that one sweep run under two models, or at two
 * resolutions, pairs up run by run. */
#define CAT_DIFF_KEYS 10

/* One pair: a run of each catalogue with the same inputs. */
typedef struct cat_pair {
    size_t a, b;          /* the rows' indices in each table */
    int class_differs;    /* the final classes differ ("" when there is none) */
    int loops_differ;     /* both have a class and their loop counts differ */
} cat_pair;

typedef struct cat_diff {
    const cat_column *keys[CAT_DIFF_KEYS]; /* omega, force, delta, shape, mode, k,
                                              amplitude, seed, kT, replica */
    size_t npairs;
    cat_pair *pairs;      /* every pair, in the order of a's rows (malloc'ed) */
    size_t differ;        /* pairs whose class or loop count differ */
    size_t class_differs, loops_differ;
    /* of the differing pairs, those whose energy_final is the lower in a,
     * in b (a NaN or a tie counts in neither) */
    size_t lower_energy_a, lower_energy_b;
    size_t only_in_a, only_in_b; /* rows without a partner */
} cat_diff;

/* Pairs the rows of two tables by their inputs (CAT_DIFF_KEYS; NaN equals
 * NaN). Inputs that occur in two rows of one table are CAT_EINVAL, the
 * message naming the table (name_a or name_b), both run_ids and the
 * inputs. Free with cat_diff_free. */
int cat_diff_rows(const cat_row *a, size_t na, const cat_row *b, size_t nb, const char *name_a,
                  const char *name_b, cat_diff *out, cat_error *err);
void cat_diff_free(cat_diff *d);

#endif
