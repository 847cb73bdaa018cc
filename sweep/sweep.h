/* sweep.h: the public API of the sweep library (prefix swp_): expansion of a
 * sweep config into scenes, one run's record, the resumable store of finished
 * runs and the catalogue built from it, and the MPI work farm.
 *
 * Data flow: config text -> swp_config (every scene validated, each with its
 * run id) -> swp_farm_run (fil_run + cat_classify on every rank) ->
 * swp_record -> swp_store (one log of records) -> the catalogue (cat_*),
 * rebuilt from the log in config order. docs/sweep.md is the user's view.
 *
 * Conventions: functions return SWP_OK (0) or an error code and fill a
 * swp_error with one line naming the field and its value; nothing here prints
 * or exits. Only farm.c knows about MPI. */
#ifndef SWEEP_H
#define SWEEP_H

#include <jansson.h>
#include <stddef.h>

#include "base.h"
#include "cat.h"
#include "fil.h"

/* ---------------------------------------------------------------- errors */

/* The project's one error type and codes (base.h) under this module's prefix. */
enum swp_code {
    SWP_OK = BASE_OK,
    SWP_EFAIL = BASE_EFAIL,   /* anything that is not the input's fault (MPI, a run's part) */
    SWP_EINVAL = BASE_EINVAL, /* bad input: the config, an option, or a store of another config */
    SWP_ENOMEM = BASE_ENOMEM,
    SWP_EIO = BASE_EIO,       /* a file could not be read or written */
};

typedef base_error swp_error;
#define swp_error_set base_error_set

/* --------------------------------------------------- configs (config.c) */

/* 64-bit FNV-1a of `text`, as 16 lowercase hex digits. */
void swp_hash(const char *text, char out[17]);

typedef struct swp_run {
    json_t *scene;      /* the complete scene (owned) */
    char *text;         /* its canonical JSON: sorted keys, compact, 17 digits */
    char id[17];        /* swp_hash(text) */
    double cost;        /* expected cost, for scheduling and as the time-left
                           fit's offset (eta.c): steps x (M+1)^2 x
                           (1 + (Omega/500)^1.5), the last for the short steps of
                           folded shapes in contact (measured, docs/sweep.md) */
    double t_end;
    double omega, force, M; /* the time-left fit's features (eta.c); force: the largest |F| */
    int unstable;           /* Omega above the linear threshold Omega_c(F): it folds */
    int hairpin;            /* the initial hairpin: in contact from the start */
    char label[192];    /* "omega=500 initial.mode=7" (grid) or "runs[2]" */
} swp_run;

typedef struct swp_config {
    char *raw;                  /* the config text as given (the catalogue keeps it) */
    char *text;                 /* canonical config without "output": its identity */
    char output[FIL_PATH_MAX];  /* the catalogue's path */
    int summary_only;           /* keep the rows, not their arrays (an ensemble's) */
    int final_only;             /* keep the rows and final shapes, no traces or snapshots */
    size_t n;
    swp_run *runs;              /* grid runs in product order, then "runs" */
} swp_config;

/* Parses and expands a sweep config (docs/sweep.md) given as text; `name`
 * (the file's name) prefixes JSON syntax errors. Every scene is validated with
 * fil_scene_from_json; rejections name the JSON path, or the run index and the
 * field. On error nothing is left to free. */
int swp_config_parse(const char *text, const char *name, swp_config *cfg, swp_error *err);
void swp_config_free(swp_config *cfg);
/* The identity (swp_config.text) of a config text, malloc'ed; NULL when the
 * text is not a JSON object. */
char *swp_config_identity(const char *text);

/* ------------------------------------------------- one run (record.c) */

/* A run's catalogue record plus why it stopped (fil_result.reason or the
 * error of a failed run). Every array is malloc'ed and owned. */
typedef struct swp_record {
    cat_run run;
    char reason[BASE_MSG_MAX];
} swp_record;

/* How swp_record_make runs: progress as for fil_run; stop as
 * fil_run_opts.stop; resume: the bytes of this run's checkpoint (its
 * interrupted run file), or NULL to start. */
typedef struct swp_run_opts {
    fil_progress_fn progress;
    void *ctx;
    const volatile sig_atomic_t *stop;
    const void *resume;
    size_t resume_len;
} swp_run_opts;

/* Runs scene `run` with fil_run_with, classifies its final shape and fills
 * `rec`. A fil_run error is a record with status "failed" and the error as
 * reason; a shape the classifier rejects keeps the run's status, no class,
 * and the classifier's message as reason; a checkpoint that is not this
 * run's, or that cannot be read, is a record "failed" with the reason. A run
 * stopped by opts->stop has no record: *image is its interrupted run file
 * (fil_run_image, malloc'ed), else NULL. The only error is running out of
 * memory. */
int swp_record_make(const swp_run *run, const swp_run_opts *opts, swp_record *rec, void **image,
                    size_t *image_len, swp_error *err);
/* Run `run`'s checkpoint, from the interrupted run file at `path` or its
 * bytes `image` (path NULL), which must be of this very scene: FIL_EINVAL
 * with the reason otherwise (fil_read_checkpoint). */
int swp_checkpoint_load(const swp_run *run, const char *path, const void *image, size_t len,
                        fil_checkpoint **ck, fil_error *err);
/* The record of a run that could not run: status "failed", `why` as reason,
 * its parameters unknown and every quantity NaN or 0. */
void swp_record_failed(const swp_run *run, const char *why, swp_record *rec);
void swp_record_free(swp_record *rec);

/* Flat byte image of a record (for MPI between ranks of one machine type,
 * and the store's log), and back. */
int swp_record_pack(const swp_record *rec, char **buf, size_t *len, swp_error *err);
int swp_record_unpack(const char *buf, size_t len, swp_record *rec, swp_error *err);
/* The image's layout as a number: a hash of the structs and the columns
 * it copies, which differs between builds whose images differ. */
uint64_t swp_record_layout(void);

/* --------------------------------------- the store of finished runs (store.c) */

typedef struct swp_store swp_store;

/* Opens (creating) the parts directory `<output>.parts` of cfg and its log
 * of records: refuses (SWP_EINVAL) a directory or catalogue of a different
 * config unless `force`, a damaged log or one of another record layout,
 * cuts a torn last record off (swp_store_dropped), adopts the records of a
 * complete catalogue of the same config whose log is gone, and notes which
 * runs are already finished. */
int swp_store_open(const swp_config *cfg, int force, swp_store **out, swp_error *err);
/* 1 when run i of the config has its record. */
int swp_store_has(const swp_store *st, size_t i);
size_t swp_store_count(const swp_store *st);
/* The bytes of a torn last record that swp_store_open cut off (0: none). */
uint64_t swp_store_dropped(const swp_store *st);
/* The code version (fil_version) that started the sweep in this directory. */
const char *swp_store_started_by(const swp_store *st);
/* Appends run i's record to the log (without its arrays when the config is
 * summary_only), and removes its checkpoint. */
int swp_store_put(swp_store *st, size_t i, const swp_record *rec, swp_error *err);
/* Run i's checkpoint, the interrupted run file <run_id>.run.h5 beside the
 * parts: written from its bytes (temporary name, then rename), and read
 * (*image NULL when there is none). */
int swp_store_put_checkpoint(swp_store *st, size_t i, const void *image, size_t len,
                             swp_error *err);
int swp_store_get_checkpoint(const swp_store *st, size_t i, void **image, size_t *len,
                             swp_error *err);

typedef struct swp_summary {
    size_t total, finished;          /* runs in the config, of them in the catalogue */
    size_t status[CAT_NSTATUS];      /* by enum cat_status */
    size_t cls[CAT_NCLASSES + 1];    /* by class; the last: no class */
} swp_summary;

/* Rebuilds the catalogue from the log, in config order, under a temporary
 * name renamed over the output; fills `sum` when not NULL. For each run that
 * is failed or diverged, calls `note` with its index, status and reason. */
int swp_store_build(swp_store *st, swp_summary *sum,
                    void (*note)(size_t i, const char *status, const char *reason, void *ctx),
                    void *ctx, swp_error *err);
void swp_store_close(swp_store *st);

/* -------------------------------------------- the time left (eta.c) */

/* Each run's wall time expected from the runs finished so far: log(wall /
 * swp_run.cost) fitted on log(1 + Omega), F and log M (eta.c says why). */
#define SWP_ETA_NFEAT 5
typedef struct swp_eta {
    const swp_config *cfg;
    size_t n;                     /* finished runs in the fit */
    double *x, *y;                /* their features and log(wall_s / cost) */
    double *ratio;                /* exp(residual) of each */
    double ratio_sum;             /* of every ratio */
    size_t fitted;                /* runs at the last fit: refitted as they grow by 1/16 */
    double *sorted, *tail;        /* that fit's ratios ascending, and the sums of each
                                     one's and those above it */
    double b0, b[SWP_ETA_NFEAT];  /* intercept, slopes on the standardised features */
    double mean[SWP_ETA_NFEAT], scale[SWP_ETA_NFEAT];
    double lo[SWP_ETA_NFEAT], hi[SWP_ETA_NFEAT];  /* the finished runs' range */
} swp_eta;

int swp_eta_init(swp_eta *e, const swp_config *cfg, swp_error *err);
void swp_eta_free(swp_eta *e);
/* Run i finished in wall_s seconds (a record without a wall time is skipped). */
void swp_eta_add(swp_eta *e, size_t i, double wall_s);
/* The wall seconds run i is expected to take after it has run `age` seconds
 * (0: not begun); -1 before any run finished. */
double swp_eta_left_s(const swp_eta *e, size_t i, double age);

/* ------------------------------------------------- the farm (farm.c, MPI) */

int swp_mpi_init(int *argc, char ***argv, int *rank, int *size, swp_error *err);
void swp_mpi_finalize(void);
/* Rank 0's `*code` and `*text` (NUL-terminated) to every rank; `*text` is
 * malloc'ed on the others. */
int swp_mpi_share(int *code, char **text, swp_error *err);

typedef struct swp_progress {
    size_t total, finished;   /* finished includes the resumed */
    size_t resumed;           /* parts found at the start */
    size_t running, failed, diverged;
    size_t continued;         /* runs continued from a checkpoint */
    double elapsed_s, eta_s;  /* eta_s < 0: no estimate yet */
    size_t index;             /* the run that just finished */
    int rank;                 /* where it ran */
    const swp_record *rec;
} swp_progress;

typedef struct swp_farm_opts {
    double checkpoint_s;   /* rebuild the catalogue this often (0: only at the end) */
    void (*report)(const swp_progress *p, void *ctx);   /* each finished run (rank 0) */
    void *ctx;
    /* set by a signal on any rank (SIGTERM: a preemption), and by the farm
     * when another rank was stopped: every rank ends its run after the step
     * under way, rank 0 stores the checkpoints, and the farm returns with
     * *interrupted = the runs checkpointed */
    volatile sig_atomic_t *stop;
    size_t *interrupted;
    size_t *continued;     /* runs continued from a checkpoint (rank 0) */
    /* rank 0's seconds on the records it took in (storing each, the time
     * left, the report), the part of its load that grows with the number
     * of records (docs/sweep.md, "Sweeps of 1e5 runs"); NULL: not asked */
    double *record_s;
} swp_farm_opts;

/* Runs every unfinished run of cfg across the ranks of MPI_COMM_WORLD, a run
 * with a checkpoint in the store continued from it. Rank 0
 * (which passes its store; the others pass NULL) hands out run indices,
 * largest expected cost first, writes the records the others send back, runs
 * simulations itself, answering messages between and during them, and
 * rebuilds the catalogue every opts->checkpoint_s; the final build is the
 * caller's (swp_store_build). Where no orderly stop is left (out of memory for
 * the farm's own bookkeeping) it calls MPI_Abort. */
int swp_farm_run(const swp_config *cfg, swp_store *st, const swp_farm_opts *opts, swp_error *err);

#endif
