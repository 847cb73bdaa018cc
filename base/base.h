/* base.h: what the solver, the analysis and the sweep share (prefix base_,
 * and cli_ for the helpers of the three commands): the one error type and
 * its codes, the exit code of a code, the monotonic clock, strict JSON
 * objects, name tables, the vocabulary of run statuses, and the command
 * line's messages.
 *
 * Layering: base/ is the bottom of the tree. It includes nothing of the
 * project; solver/ (fil.h), analysis/ (cat.h) and sweep/ (sweep.h) include
 * it and give its error type their own prefix (fil_error, cat_error,
 * swp_error are one type, and FIL_EINVAL == CAT_EINVAL == SWP_EINVAL). So
 * the arrows stay sweep -> solver, sweep -> analysis, bench -> solver, and
 * all of them -> base, with nothing back up (docs/layout.md).
 *
 * Conventions: as the libraries above it, nothing here but the cli_
 * functions prints, and nothing exits. */
#ifndef BASE_H
#define BASE_H

#include <jansson.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

/* ---------------------------------------------------------------- errors */

/* Every code means one thing in every folder. */
enum base_code {
    BASE_OK = 0,
    BASE_EFAIL = 1,     /* not the input's fault, and none of the below (MPI, a run's part) */
    BASE_EINVAL = 2,    /* bad input: a field, an option, a config or an input file */
    BASE_ENOMEM = 3,    /* allocation failed */
    BASE_EIO = 4,       /* a file could not be read or written */
    BASE_ENUMERIC = 5,  /* a numerical routine (root finder, LAPACK) failed */
    BASE_EFORMAT = 6,   /* not a catalogue, another schema, truncated or corrupt */
    BASE_ENOTFOUND = 7, /* no such record (a run id in a catalogue) */
};

/* One size for every message: a sweep's message holds a run's label and the
 * solver's message about it, which holds a path. */
#define BASE_MSG_MAX 1024

typedef struct base_error {
    int code;               /* one of enum base_code */
    char msg[BASE_MSG_MAX]; /* one line, naming the field or option and its value */
} base_error;

/* Fills `err` (when not NULL) and returns `code`; printf-style message. */
int base_error_set(base_error *err, int code, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));
/* Puts "<prefix>: " before the message `err` holds and sets `code`;
 * returns `code`. */
int base_error_prefix(base_error *err, int code, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));

/* The process exit code of a command that failed with `code`: 0 for
 * BASE_OK, 2 for bad input (EINVAL, EFORMAT, ENOTFOUND), 1 otherwise. */
int base_exit_code(int code);

/* The code's version string (git describe at build time). */
const char *base_version(void);

/* Seconds of a monotonic clock (wall time, not CPU time). */
double base_now_s(void);

/* A duration for people: "0.9s" below 10 s, then "42s", "5m00s", "2h05m",
 * "12 days" (whole seconds rounded first: 299.7 s is 5m00s, not 4m60s), or
 * "?" for a negative one. */
void base_format_duration(double s, char *buf, size_t n);

/* ------------------------------------------------------------ name tables */

/* The index of `name` in names[0..n-1], or -1. */
int base_name_find(const char *const *names, int n, const char *name);

/* Where a run ended (docs/scene.md, "Rest and stability"; docs/catalogue.md),
 * X(ID, "name"): the solver's statuses in the order of enum fil_status. The
 * catalogue's enum cat_status begins with the same list. Adding a status is
 * one line here (and its meaning in fil.h and docs/scene.md). */
#define BASE_RUN_STATUSES(X)     \
    X(OK, "ok")                  \
    X(STABLE, "stable")          \
    X(REST, "rest")              \
    X(EVOLVING, "evolving")      \
    X(DIVERGED, "diverged")      \
    X(TIME_LIMIT, "time_limit")  \
    X(STEP_LIMIT, "step_limit")  \
    X(INTERRUPTED, "interrupted") \
    X(SADDLE, "saddle")

/* ------------------------------------------------------------------- JSON */

/* FIL_EINVAL "<path>.<key>: unknown field" for the first key of `obj` not in
 * the NULL-terminated `allowed` ("" is the root: "<key>: unknown field"). */
int base_json_keys(const json_t *obj, const char *path, const char *const *allowed,
                   base_error *err);

/* The value as short text for messages and labels: compact JSON, 12
 * significant digits (0.05 rather than 0.050000000000000003), at most 60
 * characters. */
#define BASE_DESCRIBE_MAX 64
void base_json_describe(const json_t *v, char buf[BASE_DESCRIBE_MAX]);

/* ------------------------------------------------------------------ HDF5 */

/* What the run files and the catalogue share (base/h5.c). HDF5's ids and
 * sizes by their C types (hid_t is int64_t, hsize_t unsigned long long), so
 * that this header needs no hdf5.h. Negative returns are failures. */

/* HDF5's error printer, saved: the libraries report failures in their
 * error type, so each public call that touches HDF5 runs with the printer
 * off and gives the caller's back (a program that prints HDF5's errors
 * keeps doing so). */
typedef struct base_h5_printer {
    int (*fn)(int64_t, void *);
    void *data;
} base_h5_printer;
void base_h5_quiet(base_h5_printer *saved);
void base_h5_restore(const base_h5_printer *saved);

#define BASE_H5_MAX_RANK 3
/* The first axis's chunk when the caller leaves it to the writer: the whole
 * axis up to this many rows, which keeps chunks well under HDF5's 4 GB. */
#define BASE_H5_CHUNK_ROWS 65536
/* A dataset of `rank` (<= BASE_H5_MAX_RANK) axes, chunked with Fletcher-32
 * checksums, so that damaged data fails to read instead of returning wrong
 * numbers: a chunk is the whole of every axis but the first, of which it
 * takes chunk0 rows (0: the whole axis, up to BASE_H5_CHUNK_ROWS). An empty
 * first axis (dims[0] = 0) is extendable. The dataset's id, to close. */
int64_t base_h5_create_dataset(int64_t loc, const char *name, int64_t file_type, int rank,
                               const unsigned long long *dims, unsigned long long chunk0);
/* The same, compressed (shuffle and deflate before the checksum): for the
 * catalogue's columns and arrays, which readers take in chunks. */
int64_t base_h5_create_packed(int64_t loc, const char *name, int64_t file_type, int rank,
                              const unsigned long long *dims, unsigned long long chunk0);
/* The same, written from `data` (of HDF5 type mem_type) and closed; 0 or -1. */
int base_h5_put_dataset(int64_t loc, const char *name, int64_t file_type, int64_t mem_type,
                        int rank, const unsigned long long *dims, unsigned long long chunk0,
                        const void *data);
/* The string attribute `name` = value of the object `object` of loc ("."
 * for loc itself), by H5LT: a scalar, NUL-terminated fixed-length string.
 * 0 or -1. */
int base_h5_put_string(int64_t loc, const char *object, const char *name, const char *value);

/* What every reader checks of what it reads (base/h5.c), so that no count
 * in a file sizes an allocation or indexes an array by itself. Each returns
 * 0, or -1 with the reason in `why`, which names the value ("of rank 2, not
 * 3", "declares 1000000 values of 8 bytes and stores 816"), for a message
 * that the caller begins with the file and the object. */
#define BASE_H5_WHY_MAX 128
enum base_h5_kind { BASE_H5_NUMBERS, BASE_H5_STRINGS, BASE_H5_RECORDS };

/* 1 when the object at `path` of loc exists, every group on the way
 * included (H5Lexists fails on a missing one), else 0. */
int base_h5_exists(int64_t loc, const char *path);
/* Dataset `name` of loc, opened when it holds `kind` (numbers: integers or
 * floats; strings of a fixed length; records: a compound) on `rank` axes,
 * their lengths into dims, and the file stores every value it declares:
 * a length inflated past what was written, or a dataset cut short, is
 * refused before anything is read or allocated for it. The dataset's id,
 * or -1 with why ("missing" when there is none). */
int64_t base_h5_open_dataset(int64_t loc, const char *name, enum base_h5_kind kind, int rank,
                             unsigned long long *dims, char why[BASE_H5_WHY_MAX]);
/* The attribute `name` of the object `object` of loc ("." for loc itself)
 * read as one value of the number type mem_type into *out, or as one string
 * (fixed or variable length) into *text, malloc'ed: 0, 1 when there is no
 * such attribute (*out untouched, *text NULL), -1 when it is not one value
 * of that kind or cannot be read, with why. */
int base_h5_get_number(int64_t loc, const char *object, const char *name, int64_t mem_type,
                       void *out, char why[BASE_H5_WHY_MAX]);
int base_h5_get_string(int64_t loc, const char *object, const char *name, char **text,
                       char why[BASE_H5_WHY_MAX]);

/* ----------------------------------------------------- the command line */

/* For the commands only (filament, catalogue, sweep): every function that
 * returns an int returns the process exit code. Messages go to stderr as
 * "<command> <sub>: <message>", results to stdout as JSON. */

/* A subcommand: its name and its function of (argc, argv) from its name on. */
typedef struct cli_sub {
    const char *name;
    int (*fn)(int argc, char **argv);
} cli_sub;

/* The main of a command with subcommands: --help, --version and dispatch
 * (exit 2 on a missing or unknown subcommand). Names the command for
 * cli_fail. */
int cli_main(const char *command, const char *usage, const cli_sub *subs, size_t nsubs,
             int argc, char **argv);
/* Names the command for cli_fail, for a command without cli_main. */
void cli_name(const char *command);

/* Prints "<command> <sub>: <message>" ("<command>: <message>" when `sub` is
 * NULL) on stderr and returns `code`. */
int cli_fail(const char *sub, int code, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));
int cli_vfail(const char *sub, int code, const char *fmt, va_list ap)
    __attribute__((format(printf, 3, 0)));
/* The end of a getopt switch with a leading ':' in optstring: the message
 * and exit code 2 for ':' (a missing value) and '?' (an unknown option). */
int cli_bad_option(const char *sub, int c, char **argv);
/* Parses `text` as a finite number in [lo, hi] for option `opt` of `sub`;
 * on failure prints one line naming the option and the value and returns 2. */
int cli_number(const char *sub, const char *opt, const char *text, double lo, double hi,
               double *out);
/* Prints `value` as one line of compact JSON on stdout (keys in insertion
 * order, 17 significant digits) and drops the reference. Returns 0, or 1 on
 * error. */
int cli_print_json(json_t *value);

#endif
