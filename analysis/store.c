/* The HDF5 shape catalogue (the schema is docs/catalogue.md), laid out for
 * 1e5 rows and more: one dataset per column of the table under /runs, the
 * rows' arrays end to end in ragged datasets under /arrays, and under
 * /index each row's offset and count in them. Every dataset is chunked,
 * compressed and checksummed (Fletcher-32), so a damaged file fails to read
 * instead of returning wrong numbers. Appends are buffered and written a
 * block at a time: one group and seven datasets per run (schema 1) cost
 * 44 kB a row and a metadata operation per array. */
#include "cat.h"

#include <errno.h>
#include <stdarg.h>
#include <hdf5.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#define KIND "filament shape catalogue"
#define CHUNK_ROWS 4096     /* rows of a column, or of a ragged array, per chunk */
#define FLUSH_ROWS 4096     /* appended rows buffered before a block is written */
#define FLUSH_BYTES (32u << 20) /* ... or buffered bytes of arrays */
#define MAX_ATTR_TEXT 60000 /* attributes live in the object header (64 kB) */

/* The families of ragged arrays: each row has an offset and a count in
 * each, /index/<family>_offset and _count; the positions of the snapshots
 * have no count of their own (snapshots_count x shape_count rows). */
enum { F_SHAPE, F_BANDS, F_ENERGY, F_SNAP, F_POS, F_N };
static const char *const family_names[F_N] = {"shape", "bands", "energy", "snapshots",
                                               "positions"};
#define N_INDEX (2 * F_N - 1) /* offsets of every family, counts of all but F_POS */

/* The ragged datasets, in the order they are written and read. */
enum { D_SHAPE, D_CURVATURE, D_BANDS, D_ENERGY_TIME, D_ENERGY, D_SNAP_TIME, D_SNAP_XY, D_N };
static const struct {
    const char *name;
    int family, width; /* width: values per row of the dataset (2: x, y) */
    const char *units, *doc;
} arrays[D_N] = {
    {"arrays/shape", F_SHAPE, 2, "L", "final centrelines, row after row: x, y of each station"},
    {"arrays/curvature", F_SHAPE, 1, "1/L", "signed curvature of the final shape at each station"},
    {"arrays/bands", F_BANDS, 1, NULL,
     "contact bands of the final shapes (docs/shapes.md); arc lengths in L"},
    {"arrays/energy_time", F_ENERGY, 1, "zeta L^4/B", "times of the energy traces"},
    {"arrays/energy_value", F_ENERGY, 1, "B/L",
     "total energy (eq. Energy plus the work of the end forces)"},
    {"arrays/snapshot_time", F_SNAP, 1, "zeta L^4/B", "times of the snapshots"},
    {"arrays/snapshot_position", F_POS, 2, "L",
     "centreline at each snapshot: the stations of one snapshot after another, x, y"},
};

/* A dataset appended to in blocks: its rows in the file, and those
 * buffered (elem bytes each in memory) for the next write. */
typedef struct grow {
    hid_t ds, mem;
    size_t elem;
    hsize_t len, width;
    char *buf;
    size_t nbuf, cap;
} grow;

/* A row's place in the catalogue: its run_id as a 64-bit key (16 hex
 * digits, one to one), sorted for bsearch. */
typedef struct id_row {
    uint64_t key;
    size_t row;
} id_row;

struct cat_catalogue {
    hid_t file;
    int writable, summary_only, final_only;
    size_t nrows;      /* rows, buffered ones included */
    size_t committed;  /* rows in the file (the root attribute rows) */
    cat_row *rows;     /* every row, read at open and kept: the table is small */
    size_t rows_cap;
    id_row *ids;       /* sorted by key */
    int64_t *index[N_INDEX]; /* each row's offsets and counts */
    hsize_t ends[F_N];       /* the rows of each family so far */
    size_t ncol;
    grow *cols;        /* the table's columns, then the index's, then the arrays */
    size_t buffered_bytes;
    char *code_version, *config;
    char path[];
};

/* Errors come back as cat_error, so HDF5 must not print its own stack: each
 * public function runs its body with the printer off and gives the caller's
 * printer back (a program that prints HDF5's errors keeps doing so). */
#define QUIETLY(call)                \
    do {                             \
        base_h5_printer printer_;    \
        base_h5_quiet(&printer_);    \
        int rc_ = (call);            \
        base_h5_restore(&printer_);  \
        return rc_;                  \
    } while (0)

/* ------------------------------------------------------------- types */

static hid_t string_type(size_t size, H5T_str_t pad)
{
    hid_t t = H5Tcopy(H5T_C_S1);
    H5Tset_size(t, size);
    H5Tset_strpad(t, pad);
    return t;
}

/* A column's type in the file (little-endian; strings one byte shorter than
 * the field, NUL-padded: run_id is 16 characters) and in cat_row. */
static hid_t column_type(const cat_column *col, int in_file)
{
    switch (col->type) {
    case CAT_COL_STRING:
        return in_file ? string_type(col->size - 1, H5T_STR_NULLPAD)
                       : string_type(col->size, H5T_STR_NULLTERM);
    case CAT_COL_INT: return H5Tcopy(in_file ? H5T_STD_I32LE : H5T_NATIVE_INT32);
    case CAT_COL_INT64: return H5Tcopy(in_file ? H5T_STD_I64LE : H5T_NATIVE_INT64);
    case CAT_COL_DOUBLE: break;
    }
    return H5Tcopy(in_file ? H5T_IEEE_F64LE : H5T_NATIVE_DOUBLE);
}

static const struct {
    const char *name;
    size_t offset;
    int is_int;
    const char *doc;
} band_fields[] = {
    {"parallel", offsetof(cat_band, parallel), 1, "1: strands run the same way, 0: opposite"},
    {"a0", offsetof(cat_band, a0), 0, "start of side a (arc length, L)"},
    {"a1", offsetof(cat_band, a1), 0, "end of side a (L)"},
    {"b0", offsetof(cat_band, b0), 0, "start of side b (L)"},
    {"b1", offsetof(cat_band, b1), 0, "end of side b (L)"},
    {"length", offsetof(cat_band, length), 0, "mean extent of the two sides (L)"},
    {"eye", offsetof(cat_band, eye), 0, "arc length enclosed by the closest pair (L)"},
    {"gap", offsetof(cat_band, gap), 0, "mean distance between the strands (L)"},
    {"alignment", offsetof(cat_band, alignment), 0, "mean tangent dot product"},
    {"loop", offsetof(cat_band, loop), 1, "1 when the band closes a loop"},
};
#define NBAND_FIELDS (sizeof band_fields / sizeof band_fields[0])

static hid_t band_type(int in_file)
{
    size_t total = 0;
    for (size_t i = 0; i < NBAND_FIELDS; i++) total += band_fields[i].is_int ? 4 : 8;
    hid_t t = H5Tcreate(H5T_COMPOUND, in_file ? total : sizeof(cat_band));
    size_t off = 0;
    for (size_t i = 0; i < NBAND_FIELDS; i++) {
        hid_t m = band_fields[i].is_int ? (in_file ? H5T_STD_I32LE : H5T_NATIVE_INT)
                                        : (in_file ? H5T_IEEE_F64LE : H5T_NATIVE_DOUBLE);
        H5Tinsert(t, band_fields[i].name, in_file ? off : band_fields[i].offset, m);
        off += band_fields[i].is_int ? 4 : 8;
    }
    return t;
}

/* The datasets of a catalogue in the order of cat_catalogue.cols: the
 * table's columns, the index, the arrays. */
static size_t dataset_count(void)
{
    size_t ncol;
    cat_columns(&ncol);
    return ncol + N_INDEX + D_N;
}

/* Index entry k: the offset (k < F_N) or count of a family. */
static void index_name(int k, char *out, size_t size)
{
    if (k < F_N) snprintf(out, size, "index/%s_offset", family_names[k]);
    else snprintf(out, size, "index/%s_count", family_names[k - F_N]);
}

/* Dataset j's path, its file and memory types, and its row in memory. */
static void dataset_info(size_t j, char *name, size_t size, hid_t *ftype, hid_t *mtype,
                         size_t *elem, hsize_t *width)
{
    size_t ncol;
    const cat_column *col = cat_columns(&ncol);
    *width = 1;
    if (j < ncol) {
        snprintf(name, size, "runs/%s", col[j].name);
        *ftype = column_type(&col[j], 1);
        *mtype = column_type(&col[j], 0);
        *elem = col[j].size;
    } else if (j < ncol + N_INDEX) {
        index_name((int)(j - ncol), name, size);
        *ftype = H5Tcopy(H5T_STD_I64LE);
        *mtype = H5Tcopy(H5T_NATIVE_INT64);
        *elem = sizeof(int64_t);
    } else {
        int d = (int)(j - ncol - N_INDEX);
        snprintf(name, size, "%s", arrays[d].name);
        *ftype = d == D_BANDS ? band_type(1) : H5Tcopy(H5T_IEEE_F64LE);
        *mtype = d == D_BANDS ? band_type(0) : H5Tcopy(H5T_NATIVE_DOUBLE);
        *elem = d == D_BANDS ? sizeof(cat_band) : (size_t)arrays[d].width * sizeof(double);
        *width = (hsize_t)arrays[d].width;
    }
}

/* -------------------------------------------------------- attributes */

static int put_string_attr(hid_t loc, const char *name, const char *text)
{
    return base_h5_put_string(loc, ".", name, text);
}

static int put_int_attr(hid_t loc, const char *name, hid_t ftype, hid_t mtype,
                        const void *value)
{
    hid_t a = -1, sp = H5Screate(H5S_SCALAR);
    if (H5Aexists(loc, name) > 0) a = H5Aopen(loc, name, H5P_DEFAULT);
    else a = H5Acreate2(loc, name, ftype, sp, H5P_DEFAULT, H5P_DEFAULT);
    herr_t st = a < 0 ? -1 : H5Awrite(a, mtype, value);
    if (a >= 0) H5Aclose(a);
    H5Sclose(sp);
    return st < 0 ? -1 : 0;
}

/* The root's string attribute `name` into *text (malloc'ed; "" when absent). */
static int get_root_string(cat_catalogue *c, const char *name, char **text, cat_error *err)
{
    char why[BASE_H5_WHY_MAX];
    int got = base_h5_get_string(c->file, ".", name, text, why);
    if (got < 0)
        return cat_error_set(err, CAT_EFORMAT, "%s: attribute %s: %s", c->path, name, why);
    if (got > 0 && !(*text = strdup("")))
        return cat_error_set(err, CAT_ENOMEM, "out of memory");
    return CAT_OK;
}

/* ------------------------------------------------------------ run ids */

/* run_id is 16 lowercase hex digits (cat_row_check), so every id has its
 * own key, 0 included. */
static uint64_t id_key(const char *run_id) { return strtoull(run_id, NULL, 16); }

static int cmp_id(const void *a, const void *b)
{
    uint64_t x = ((const id_row *)a)->key, y = ((const id_row *)b)->key;
    return (x > y) - (x < y);
}

/* The row of run_id, or -1. */
static long long find_row(const cat_catalogue *c, const char *run_id)
{
    id_row k = {id_key(run_id), 0};
    const id_row *hit = c->nrows ? bsearch(&k, c->ids, c->nrows, sizeof k, cmp_id) : NULL;
    return hit ? (long long)hit->row : -1;
}

/* Room for `want` rows, their ids and their index; -1 when out of memory. */
static int rows_reserve(cat_catalogue *c, size_t want)
{
    if (want <= c->rows_cap) return 0;
    size_t cap = c->rows_cap ? c->rows_cap : 1024;
    while (cap < want) cap *= 2;
    cat_row *r = realloc(c->rows, cap * sizeof *r);
    if (r) c->rows = r;
    id_row *ids = r ? realloc(c->ids, cap * sizeof *ids) : NULL;
    if (ids) c->ids = ids;
    int bad = !r || !ids;
    for (int k = 0; !bad && k < N_INDEX; k++) {
        int64_t *t = realloc(c->index[k], cap * sizeof *t);
        if (t) c->index[k] = t;
        bad = !t;
    }
    if (bad) return -1;
    c->rows_cap = cap;
    return 0;
}

/* Inserts the id of row c->nrows in order; the caller counts the row. */
static void ids_insert(cat_catalogue *c, const char *run_id)
{
    uint64_t k = id_key(run_id);
    size_t lo = 0, hi = c->nrows;
    while (lo < hi) {
        size_t mid = lo + (hi - lo) / 2;
        if (c->ids[mid].key < k) lo = mid + 1; else hi = mid;
    }
    memmove(c->ids + lo + 1, c->ids + lo, (c->nrows - lo) * sizeof *c->ids);
    c->ids[lo] = (id_row){k, c->nrows};
}

/* ---------------------------------------------------- open and create */

static cat_catalogue *alloc_catalogue(const char *path)
{
    cat_catalogue *c = calloc(1, sizeof *c + strlen(path) + 1);
    if (!c) return NULL;
    strcpy(c->path, path);
    c->file = -1;
    c->ncol = dataset_count();
    c->cols = calloc(c->ncol, sizeof *c->cols);
    if (!c->cols) {
        free(c);
        return NULL;
    }
    for (size_t j = 0; j < c->ncol; j++) c->cols[j].ds = c->cols[j].mem = -1;
    return c;
}

static void release(cat_catalogue *c)
{
    for (size_t j = 0; j < c->ncol; j++) {
        if (c->cols[j].ds >= 0) H5Dclose(c->cols[j].ds);
        if (c->cols[j].mem >= 0) H5Tclose(c->cols[j].mem);
        free(c->cols[j].buf);
    }
    free(c->cols);
    if (c->file >= 0) H5Fclose(c->file);
    for (int k = 0; k < N_INDEX; k++) free(c->index[k]);
    free(c->rows);
    free(c->ids);
    free(c->code_version);
    free(c->config);
    free(c);
}

/* Writes what the datasets have buffered, arrays and index first, the
 * columns next, the root's `rows` last, and flushes: a writer killed in
 * the middle leaves datasets longer than `rows`, which readers do not read
 * past and the next writer cuts back. */
static int flush_rows(cat_catalogue *c)
{
    for (size_t n = c->ncol, k = 0; k < n; k++) {
        grow *g = &c->cols[n - 1 - k];
        if (!g->nbuf) continue;
        hsize_t size[2] = {g->len + g->nbuf, g->width}, start[2] = {g->len, 0},
                count[2] = {g->nbuf, g->width};
        int rank = g->width > 1 ? 2 : 1;
        hid_t fs = -1, ms = H5Screate_simple(rank, count, NULL);
        int bad = H5Dset_extent(g->ds, size) < 0 || (fs = H5Dget_space(g->ds)) < 0 ||
                  H5Sselect_hyperslab(fs, H5S_SELECT_SET, start, NULL, count, NULL) < 0 ||
                  H5Dwrite(g->ds, g->mem, ms, fs, H5P_DEFAULT, g->buf) < 0;
        if (fs >= 0) H5Sclose(fs);
        H5Sclose(ms);
        if (bad) return -1;
        g->len += g->nbuf;
        g->nbuf = 0;
    }
    c->buffered_bytes = 0;
    long long rows = (long long)c->nrows;
    if (put_int_attr(c->file, "rows", H5T_STD_I64LE, H5T_NATIVE_LLONG, &rows) ||
        H5Fflush(c->file, H5F_SCOPE_GLOBAL) < 0)
        return -1;
    c->committed = c->nrows;
    return 0;
}

static int flush_catalogue(cat_catalogue *c, cat_error *err)
{
    if (!c->writable || c->committed == c->nrows) return CAT_OK;
    if (flush_rows(c))
        return cat_error_set(err, CAT_EIO, "%s: cannot write the rows appended", c->path);
    return CAT_OK;
}

static int close_catalogue(cat_catalogue *cat, cat_error *err)
{
    if (!cat) return CAT_OK;
    int rc = flush_catalogue(cat, err);
    release(cat);
    return rc;
}

/* Each dataset's units and description as attributes: the table's
 * columns', and the bands' fields (compound members cannot carry
 * attributes: the dataset has one per field). */
static int put_docs(hid_t file)
{
    size_t ncol;
    const cat_column *col = cat_columns(&ncol);
    char name[96];
    for (size_t i = 0; i < ncol; i++) {
        snprintf(name, sizeof name, "runs/%s", col[i].name);
        if (base_h5_put_string(file, name, "description", col[i].doc)) return -1;
        if (col[i].type != CAT_COL_STRING &&
            base_h5_put_string(file, name, "units", col[i].units[0] ? col[i].units : "1"))
            return -1;
    }
    for (int k = 0; k < N_INDEX; k++) {
        index_name(k, name, sizeof name);
        int f = k < F_N ? k : k - F_N;
        char doc[160];
        snprintf(doc, sizeof doc, k < F_N ? "each row's first row in the %s arrays"
                                          : "each row's rows in the %s arrays",
                 family_names[f]);
        if (base_h5_put_string(file, name, "description", doc) ||
            base_h5_put_string(file, name, "units", "1"))
            return -1;
    }
    for (int d = 0; d < D_N; d++) {
        if (base_h5_put_string(file, arrays[d].name, "description", arrays[d].doc) ||
            (arrays[d].units && base_h5_put_string(file, arrays[d].name, "units", arrays[d].units)))
            return -1;
    }
    for (size_t i = 0; i < NBAND_FIELDS; i++) {
        snprintf(name, sizeof name, "%s.description", band_fields[i].name);
        if (base_h5_put_string(file, "arrays/bands", name, band_fields[i].doc)) return -1;
    }
    return put_string_attr(file, "description",
                           "a table of runs, one dataset per column under /runs; each row's "
                           "arrays under /arrays at the offsets and counts of /index");
}

static int create(const char *path, const char *code_version, const char *config,
                  unsigned flags, cat_catalogue **out, cat_error *err)
{
    *out = NULL;
    code_version = code_version ? code_version : "";
    config = config ? config : "";
    if (strlen(config) > MAX_ATTR_TEXT || strlen(code_version) > MAX_ATTR_TEXT)
        return cat_error_set(err, CAT_EINVAL, "config: %zu bytes, at most %d fit an attribute",
                             strlen(config), MAX_ATTR_TEXT);
    if ((flags & CAT_SUMMARY_ONLY) && (flags & CAT_FINAL_ONLY))
        return cat_error_set(err, CAT_EINVAL, "summary-only rows have no final shape to keep");
    if (!(flags & CAT_OVERWRITE) && access(path, F_OK) == 0)
        return cat_error_set(err, CAT_EINVAL, "%s: exists (not overwritten)", path);
    cat_catalogue *c = alloc_catalogue(path);
    if (!c) return cat_error_set(err, CAT_ENOMEM, "out of memory");
    c->writable = 1;
    c->summary_only = (flags & CAT_SUMMARY_ONLY) != 0;
    c->final_only = (flags & CAT_FINAL_ONLY) != 0;
    c->file = H5Fcreate(path, H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    if (c->file < 0) {
        release(c);
        return cat_error_set(err, CAT_EIO, "%s: cannot create (%s)", path, strerror(errno));
    }
    char stamp[32];
    time_t now = time(NULL);
    strftime(stamp, sizeof stamp, "%Y-%m-%dT%H:%M:%SZ", gmtime(&now));
    int bad = 0;
    const char *const groups[] = {"runs", "index", "arrays"};
    for (int k = 0; k < 3 && !bad; k++) {
        hid_t g = H5Gcreate2(c->file, groups[k], H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
        bad = g < 0 || H5Gclose(g) < 0;
    }
    for (size_t j = 0; j < c->ncol && !bad; j++) {
        char name[96];
        hid_t ftype;
        hsize_t dims[2];
        dataset_info(j, name, sizeof name, &ftype, &c->cols[j].mem, &c->cols[j].elem,
                     &c->cols[j].width);
        dims[0] = 0;
        dims[1] = c->cols[j].width;
        c->cols[j].ds = base_h5_create_packed(c->file, name, ftype, dims[1] > 1 ? 2 : 1, dims,
                                              CHUNK_ROWS);
        H5Tclose(ftype);
        bad = c->cols[j].ds < 0;
    }
    int version = CAT_SCHEMA_VERSION, summary = c->summary_only, final = c->final_only;
    long long zero = 0;
    c->code_version = strdup(code_version);
    c->config = strdup(config);
    if (bad || !c->code_version || !c->config ||
        put_int_attr(c->file, "schema_version", H5T_STD_I32LE, H5T_NATIVE_INT, &version) ||
        put_int_attr(c->file, "summary_only", H5T_STD_I32LE, H5T_NATIVE_INT, &summary) ||
        put_int_attr(c->file, "final_only", H5T_STD_I32LE, H5T_NATIVE_INT, &final) ||
        put_int_attr(c->file, "rows", H5T_STD_I64LE, H5T_NATIVE_LLONG, &zero) ||
        put_string_attr(c->file, "kind", KIND) ||
        put_string_attr(c->file, "code_version", code_version) ||
        put_string_attr(c->file, "config", config) || put_string_attr(c->file, "created", stamp) ||
        put_docs(c->file) || H5Fflush(c->file, H5F_SCOPE_GLOBAL) < 0) {
        release(c);
        return cat_error_set(err, CAT_EIO, "%s: cannot write the catalogue's structure", path);
    }
    *out = c;
    return CAT_OK;
}

/* The first `rows` values of dataset d (of `elem` bytes in memory type
 * mem, `width` per row) into buf. */
static int read_head(hid_t d, hid_t mem, hsize_t rows, hsize_t width, void *buf)
{
    if (!rows) return 0;
    hsize_t start[2] = {0, 0}, count[2] = {rows, width};
    int rank = width > 1 ? 2 : 1;
    hid_t fs = H5Dget_space(d), ms = H5Screate_simple(rank, count, NULL);
    int bad = fs < 0 || ms < 0 ||
              H5Sselect_hyperslab(fs, H5S_SELECT_SET, start, NULL, count, NULL) < 0 ||
              H5Dread(d, mem, ms, fs, H5P_DEFAULT, buf) < 0;
    if (fs >= 0) H5Sclose(fs);
    if (ms >= 0) H5Sclose(ms);
    return bad ? -1 : 0;
}

/* Column i of the table into every row: absent (an optional column the
 * file was written without) reads as NaN for a quantity and 0 for a count,
 * or as 0 for CAT_ABSENT_ZERO; a string column may not be longer than its
 * field. */
static int read_column(cat_catalogue *c, size_t i, hsize_t rows, cat_error *err)
{
    size_t ncol;
    const cat_column *col = cat_columns(&ncol);
    char name[96], why[BASE_H5_WHY_MAX];
    snprintf(name, sizeof name, "runs/%s", col[i].name);
    const int text = col[i].type == CAT_COL_STRING;
    if (!base_h5_exists(c->file, name)) {
        if (!col[i].optional)
            return cat_error_set(err, CAT_EFORMAT, "%s: /%s: missing (schema %d)", c->path, name,
                                 CAT_SCHEMA_VERSION);
        if (c->writable)
            return cat_error_set(err, CAT_EFORMAT,
                                 "%s: written before column '%s' existed: open it read-only, "
                                 "or rebuild it to append",
                                 c->path, col[i].name);
        const double nan = NAN;
        const int as_nan = col[i].type == CAT_COL_DOUBLE && col[i].optional == CAT_ABSENT_NAN;
        for (size_t k = 0; as_nan && k < rows; k++)
            memcpy((char *)&c->rows[k] + col[i].offset, &nan, sizeof nan);
        return CAT_OK;
    }
    hsize_t dims[1];
    hid_t d = base_h5_open_dataset(c->file, name, text ? BASE_H5_STRINGS : BASE_H5_NUMBERS, 1,
                                   dims, why);
    if (d < 0) return cat_error_set(err, CAT_EFORMAT, "%s: /%s: %s", c->path, name, why);
    int rc = CAT_OK;
    hid_t ft = H5Dget_type(d);
    if (text && H5Tget_size(ft) > col[i].size - 1)
        rc = cat_error_set(err, CAT_EFORMAT, "%s: /%s: strings of %zu bytes, the column holds %zu",
                           c->path, name, H5Tget_size(ft), col[i].size - 1);
    else if (dims[0] < rows)
        rc = cat_error_set(err, CAT_EFORMAT, "%s: /%s: %llu values for %llu rows", c->path, name,
                           dims[0], rows);
    H5Tclose(ft);
    hid_t mem = column_type(&col[i], 0);
    char *buf = rc ? NULL : calloc((size_t)rows + 1, col[i].size);
    if (!rc && !buf) rc = cat_error_set(err, CAT_ENOMEM, "out of memory");
    if (!rc && read_head(d, mem, rows, 1, buf))
        rc = cat_error_set(err, CAT_EFORMAT, "%s: /%s is corrupt (checksum mismatch or "
                           "unreadable data)", c->path, name);
    for (size_t k = 0; !rc && k < rows; k++)
        memcpy((char *)&c->rows[k] + col[i].offset, buf + k * col[i].size, col[i].size);
    free(buf);
    H5Tclose(mem);
    H5Dclose(d);
    return rc;
}

/* The table and the index: every row checked as the writer checks it, no
 * run_id twice, and each family's counts end to end from 0 within the
 * arrays that they index. */
static int read_index(cat_catalogue *c, hsize_t rows, cat_error *err)
{
    char name[96], why[BASE_H5_WHY_MAX];
    hsize_t len[D_N];
    for (int d = 0; d < D_N; d++) {
        hsize_t dims[2] = {0, 0};
        int rank = arrays[d].width > 1 ? 2 : 1;
        hid_t ds = base_h5_open_dataset(c->file, arrays[d].name,
                                        d == D_BANDS ? BASE_H5_RECORDS : BASE_H5_NUMBERS, rank,
                                        dims, why);
        if (ds < 0) return cat_error_set(err, CAT_EFORMAT, "%s: /%s: %s", c->path,
                                         arrays[d].name, why);
        H5Dclose(ds);
        if (rank == 2 && dims[1] != 2)
            return cat_error_set(err, CAT_EFORMAT, "%s: /%s: (%llu, %llu), not (n, 2)", c->path,
                                 arrays[d].name, dims[0], dims[1]);
        len[d] = dims[0];
    }
    for (int k = 0; k < N_INDEX; k++) {
        index_name(k, name, sizeof name);
        hsize_t dims[1];
        hid_t d = base_h5_open_dataset(c->file, name, BASE_H5_NUMBERS, 1, dims, why);
        if (d < 0) return cat_error_set(err, CAT_EFORMAT, "%s: /%s: %s", c->path, name, why);
        int bad = dims[0] < rows || read_head(d, H5T_NATIVE_INT64, rows, 1, c->index[k]);
        H5Dclose(d);
        if (bad)
            return cat_error_set(err, CAT_EFORMAT, "%s: /%s: %s", c->path, name,
                                 dims[0] < rows ? "fewer values than rows" : "corrupt");
    }
    /* hsize_t sums of counts each below a dataset's length cannot wrap */
    hsize_t end[F_N] = {0}, most[F_N];
    most[F_SHAPE] = len[D_SHAPE] < len[D_CURVATURE] ? len[D_SHAPE] : len[D_CURVATURE];
    most[F_BANDS] = len[D_BANDS];
    most[F_ENERGY] = len[D_ENERGY_TIME] < len[D_ENERGY] ? len[D_ENERGY_TIME] : len[D_ENERGY];
    most[F_SNAP] = len[D_SNAP_TIME];
    most[F_POS] = len[D_SNAP_XY];
    for (size_t i = 0; i < rows; i++) {
        for (int f = 0; f < F_N; f++) {
            int64_t off = c->index[f][i], cnt;
            if (f == F_POS) {
                int64_t n = c->index[F_N + F_SHAPE][i], s = c->index[F_N + F_SNAP][i];
                if (s && !n)
                    return cat_error_set(err, CAT_EFORMAT, "%s: row %zu: %lld snapshots of no "
                                         "stations", c->path, i, (long long)s);
                /* both are within their arrays (checked above): no overflow */
                cnt = s * n;
            } else {
                cnt = c->index[F_N + f][i];
            }
            if (cnt < 0 || (hsize_t)cnt > most[f] - end[f])
                return cat_error_set(err, CAT_EFORMAT,
                                     "%s: row %zu: %lld %s rows from %llu, past the %llu the "
                                     "arrays hold", c->path, i, (long long)cnt, family_names[f],
                                     end[f], most[f]);
            if (off < 0 || (hsize_t)off != end[f])
                return cat_error_set(err, CAT_EFORMAT,
                                     "%s: /index: row %zu: %s_offset %lld, not %llu (the rows "
                                     "before it end there)", c->path, i, family_names[f],
                                     (long long)off, end[f]);
            end[f] += (hsize_t)cnt;
        }
    }
    memcpy(c->ends, end, sizeof end);
    return CAT_OK;
}

static int read_table(cat_catalogue *c, hsize_t rows, cat_error *err)
{
    size_t ncol;
    cat_columns(&ncol);
    c->nrows = 0;
    if (rows_reserve(c, (size_t)rows + 1))
        return cat_error_set(err, CAT_ENOMEM, "out of memory (%llu rows)", rows);
    memset(c->rows, 0, (size_t)rows * sizeof *c->rows);
    int rc = CAT_OK;
    for (size_t i = 0; !rc && i < ncol; i++) rc = read_column(c, i, rows, err);
    /* what the writer checked of every row holds for every row read */
    for (size_t i = 0; !rc && i < (size_t)rows; i++)
        if (cat_row_check(&c->rows[i], err))
            rc = base_error_prefix(err, CAT_EFORMAT, "%s: /runs row %zu", c->path, i);
    for (size_t i = 0; !rc && i < (size_t)rows; i++)
        c->ids[i] = (id_row){id_key(c->rows[i].run_id), i};
    if (!rc) qsort(c->ids, (size_t)rows, sizeof *c->ids, cmp_id);
    /* the runs are keyed by run_id: two rows of one would be one run */
    for (size_t i = 1; !rc && i < (size_t)rows; i++)
        if (c->ids[i].key == c->ids[i - 1].key)
            rc = cat_error_set(err, CAT_EFORMAT, "%s: /runs: run_id %016llx is in two rows",
                               c->path, (unsigned long long)c->ids[i].key);
    if (!rc) rc = read_index(c, rows, err);
    if (!rc) c->nrows = c->committed = (size_t)rows;
    return rc;
}

/* For appending: each dataset open, cut back to what `rows` covers. */
static int open_for_append(cat_catalogue *c, cat_error *err)
{
    size_t ncol;
    cat_columns(&ncol);
    for (size_t j = 0; j < c->ncol; j++) {
        char name[96];
        hid_t ftype;
        grow *g = &c->cols[j];
        dataset_info(j, name, sizeof name, &ftype, &g->mem, &g->elem, &g->width);
        H5Tclose(ftype);
        g->len = j < ncol + N_INDEX ? c->nrows
                                    : c->ends[arrays[j - ncol - N_INDEX].family];
        hsize_t size[2] = {g->len, g->width};
        g->ds = H5Dopen2(c->file, name, H5P_DEFAULT);
        if (g->ds < 0 || H5Dset_extent(g->ds, size) < 0)
            return cat_error_set(err, CAT_EFORMAT, "%s: /%s cannot be extended", c->path, name);
    }
    return CAT_OK;
}

static int open_catalogue(const char *path, int writable, cat_catalogue **out, cat_error *err)
{
    *out = NULL;
    if (access(path, F_OK) != 0)
        return cat_error_set(err, CAT_EINVAL, "%s: cannot open (%s)", path, strerror(errno));
    if (H5Fis_hdf5(path) <= 0)
        return cat_error_set(err, CAT_EFORMAT, "%s: not an HDF5 file (not a catalogue)", path);
    cat_catalogue *c = alloc_catalogue(path);
    if (!c) return cat_error_set(err, CAT_ENOMEM, "out of memory");
    c->writable = writable;
    c->file = H5Fopen(path, writable ? H5F_ACC_RDWR : H5F_ACC_RDONLY, H5P_DEFAULT);
    if (c->file < 0) {
        release(c);
        return cat_error_set(err, CAT_EFORMAT,
                             "%s: cannot open as HDF5 (truncated, corrupt or locked by a writer)",
                             path);
    }
    int rc = CAT_OK, version = -1, summary = 0, final = 0;
    long long rows = -1;
    char why[BASE_H5_WHY_MAX];
    int got = base_h5_get_number(c->file, ".", "schema_version", H5T_NATIVE_INT, &version, why);
    if (got)
        rc = cat_error_set(err, CAT_EFORMAT, "%s: not a shape catalogue (schema_version: %s)",
                           path, got > 0 ? "missing" : why);
    else if (version == 1)
        rc = cat_error_set(err, CAT_EFORMAT,
                           "%s: schema_version 1, the layout of one HDF5 group per run, which "
                           "this reader (schema %d: columns and ragged arrays) does not read; "
                           "run its sweep again with this build, or read it with the build "
                           "that wrote it (docs/catalogue.md, \"Schema 1\")",
                           path, CAT_SCHEMA_VERSION);
    else if (version != CAT_SCHEMA_VERSION)
        rc = cat_error_set(err, CAT_EFORMAT, "%s: schema_version %d, this reader understands %d",
                           path, version, CAT_SCHEMA_VERSION);
    if (!rc && (got = base_h5_get_number(c->file, ".", "rows", H5T_NATIVE_LLONG, &rows, why)))
        rc = cat_error_set(err, CAT_EFORMAT, "%s: attribute rows: %s", path,
                           got > 0 ? "missing" : why);
    if (!rc && rows < 0)
        rc = cat_error_set(err, CAT_EFORMAT, "%s: attribute rows: %lld", path, rows);
    if (!rc && (got = base_h5_get_number(c->file, ".", "summary_only", H5T_NATIVE_INT, &summary,
                                         why)) < 0)
        rc = cat_error_set(err, CAT_EFORMAT, "%s: attribute summary_only: %s", path, why);
    /* absent from catalogues written before the option */
    if (!rc && (got = base_h5_get_number(c->file, ".", "final_only", H5T_NATIVE_INT, &final,
                                         why)) < 0)
        rc = cat_error_set(err, CAT_EFORMAT, "%s: attribute final_only: %s", path, why);
    c->summary_only = summary != 0;
    c->final_only = final != 0;
    /* no more rows than the run_id column stores: `rows` sizes the table */
    hsize_t ids_len = 0;
    hid_t d = rc ? -1 : base_h5_open_dataset(c->file, "runs/run_id", BASE_H5_STRINGS, 1,
                                             &ids_len, why);
    if (!rc && d < 0) rc = cat_error_set(err, CAT_EFORMAT, "%s: /runs/run_id: %s", path, why);
    if (d >= 0) H5Dclose(d);
    if (!rc && (hsize_t)rows > ids_len)
        rc = cat_error_set(err, CAT_EFORMAT, "%s: attribute rows: %lld, /runs/run_id holds %llu",
                           path, rows, ids_len);
    if (!rc) rc = read_table(c, (hsize_t)rows, err);
    if (!rc) rc = get_root_string(c, "code_version", &c->code_version, err);
    if (!rc) rc = get_root_string(c, "config", &c->config, err);
    if (!rc && writable) rc = open_for_append(c, err);
    if (rc) {
        release(c);
        return rc;
    }
    *out = c;
    return CAT_OK;
}

/* -------------------------------------------------------------- rows */

size_t cat_count(const cat_catalogue *cat) { return cat->nrows; }
int cat_summary_only(const cat_catalogue *cat) { return cat->summary_only; }
int cat_final_only(const cat_catalogue *cat) { return cat->final_only; }
const char *cat_code_version(const cat_catalogue *cat) { return cat->code_version; }
const char *cat_config(const cat_catalogue *cat) { return cat->config; }

static int copy_table(const cat_catalogue *cat, cat_row **rows, size_t *n, cat_error *err)
{
    *rows = NULL;
    *n = 0;
    if (!cat->nrows) return CAT_OK;
    if (!(*rows = malloc(cat->nrows * sizeof **rows)))
        return cat_error_set(err, CAT_ENOMEM, "out of memory (%zu rows)", cat->nrows);
    memcpy(*rows, cat->rows, cat->nrows * sizeof **rows);
    *n = cat->nrows;
    return CAT_OK;
}

void cat_run_attach_shape(cat_run *run, const cat_shape *shape)
{
    snprintf(run->row.class_name, sizeof run->row.class_name, "%s", cat_class_name(shape->cls));
    run->row.loops = shape->loops;
    run->row.folds = shape->folds;
    run->row.contacts = shape->contacts;
    run->row.generations = shape->generations;
    run->curvature = shape->curvature;
    run->nbands = shape->nbands;
    run->bands = shape->bands;
}

void cat_run_free(cat_run *run)
{
    free(run->x);
    free(run->y);
    free(run->curvature);
    free(run->bands);
    free(run->energy_time);
    free(run->energy);
    free(run->snap_time);
    free(run->snap_xy);
    memset(run, 0, sizeof *run);
}

static int check_run(const cat_run *run, cat_error *err)
{
    int rc = cat_row_check(&run->row, err);
    if (rc) return rc;
    if (run->n && (!run->x || !run->y))
        return cat_error_set(err, CAT_EINVAL, "run %s: n = %zu but no x or y", run->row.run_id,
                             run->n);
    if ((run->nbands && !run->bands) || (run->nenergy && (!run->energy_time || !run->energy)) ||
        (run->nsnap && (!run->snap_time || !run->snap_xy)))
        return cat_error_set(err, CAT_EINVAL, "run %s: an array has a size but no data",
                             run->row.run_id);
    if (run->nsnap && !run->n)
        return cat_error_set(err, CAT_EINVAL, "run %s: snapshots need n stations",
                             run->row.run_id);
    return CAT_OK;
}

/* Room for `rows` more rows in g's buffer; -1 when out of memory. */
static int grow_reserve(grow *g, size_t rows)
{
    if (g->nbuf + rows <= g->cap) return 0;
    size_t cap = g->cap ? g->cap : 64;
    while (cap < g->nbuf + rows) cap *= 2;
    char *b = realloc(g->buf, cap * g->elem);
    if (!b) return -1;
    g->buf = b;
    g->cap = cap;
    return 0;
}

/* The next `rows` rows of g's buffer, reserved before. */
static char *grow_take(grow *g, size_t rows)
{
    char *p = g->buf + g->nbuf * g->elem;
    g->nbuf += rows;
    return p;
}

/* The run's row, index and arrays into the buffers (nothing is taken when
 * memory runs out). */
static int buffer_run(cat_catalogue *c, const cat_run *run, const double *kappa)
{
    size_t ncol;
    const cat_column *col = cat_columns(&ncol);
    const int keep = !c->summary_only, trace = keep && !c->final_only;
    const size_t n = keep ? run->n : 0, nb = keep ? run->nbands : 0,
                 ne = trace ? run->nenergy : 0, ns = trace ? run->nsnap : 0;
    const size_t count[F_N] = {n, nb, ne, ns, ns * n};
    /* everything reserved first, so that a failure leaves the buffers whole */
    for (size_t j = 0; j < c->ncol; j++)
        if (grow_reserve(&c->cols[j], j < ncol + N_INDEX ? 1
                                                         : count[arrays[j - ncol - N_INDEX].family]))
            return -1;
    for (size_t i = 0; i < ncol; i++)
        memcpy(grow_take(&c->cols[i], 1), (const char *)&run->row + col[i].offset, col[i].size);
    const size_t r = c->nrows;
    for (int f = 0; f < F_N; f++) {
        c->index[f][r] = (int64_t)c->ends[f];
        if (f < F_N - 1) c->index[F_N + f][r] = (int64_t)count[f];
    }
    for (int k = 0; k < N_INDEX; k++)
        memcpy(grow_take(&c->cols[ncol + (size_t)k], 1), &c->index[k][r], sizeof(int64_t));
    grow *a = c->cols + ncol + N_INDEX;
    double *xy = (double *)grow_take(&a[D_SHAPE], n);
    for (size_t i = 0; i < n; i++) {
        xy[2 * i] = run->x[i];
        xy[2 * i + 1] = run->y[i];
    }
    const struct {
        const void *src;
        size_t rows;
    } copies[D_N] = {{NULL, 0},         {kappa, n},
                     {run->bands, nb},  {run->energy_time, ne},
                     {run->energy, ne}, {run->snap_time, ns},
                     {run->snap_xy, ns * n}};
    for (int d = D_CURVATURE; d < D_N; d++) {
        char *p = grow_take(&a[d], copies[d].rows);
        if (copies[d].rows) memcpy(p, copies[d].src, copies[d].rows * a[d].elem);
        c->buffered_bytes += copies[d].rows * a[d].elem;
    }
    c->buffered_bytes += n * a[D_SHAPE].elem;
    for (int f = 0; f < F_N; f++) c->ends[f] += count[f];
    return 0;
}

static int append(cat_catalogue *cat, const cat_run *run, cat_error *err)
{
    if (!cat->writable)
        return cat_error_set(err, CAT_EINVAL, "%s: opened read-only", cat->path);
    int rc = check_run(run, err);
    if (rc) return rc;
    const char *id = run->row.run_id;
    if (find_row(cat, id) >= 0)
        return cat_error_set(err, CAT_EINVAL, "run_id: %s is already in %s", id, cat->path);
    if (rows_reserve(cat, cat->nrows + 1)) return cat_error_set(err, CAT_ENOMEM, "out of memory");
    double *kappa = NULL;
    if (run->n && !run->curvature && !cat->summary_only) {
        /* a run nobody classified still gets its curvature */
        if (!(kappa = malloc(run->n * sizeof *kappa)))
            return cat_error_set(err, CAT_ENOMEM, "out of memory");
        if (run->n >= 3) rc = cat_curvature(run->x, run->y, run->n, kappa, err);
        else memset(kappa, 0, run->n * sizeof *kappa);
        if (rc) {
            free(kappa);
            return rc;
        }
    }
    rc = buffer_run(cat, run, kappa ? kappa : run->curvature);
    free(kappa);
    if (rc) return cat_error_set(err, CAT_ENOMEM, "out of memory");
    cat->rows[cat->nrows] = run->row;
    ids_insert(cat, id);
    cat->nrows++;
    if (cat->nrows - cat->committed >= FLUSH_ROWS || cat->buffered_bytes >= FLUSH_BYTES)
        return flush_catalogue(cat, err);
    return CAT_OK;
}

/* `rows` rows of ragged dataset d from `start` into a buffer malloc'ed in
 * *out (NULL when rows is 0). */
static int read_rows(cat_catalogue *c, int d, hsize_t start, hsize_t rows, void **out)
{
    *out = NULL;
    if (!rows) return 0;
    size_t ncol;
    cat_columns(&ncol);
    char name[96];
    hid_t ftype, mem;
    size_t elem;
    hsize_t width;
    dataset_info(ncol + N_INDEX + (size_t)d, name, sizeof name, &ftype, &mem, &elem, &width);
    H5Tclose(ftype);
    hid_t ds = H5Dopen2(c->file, name, H5P_DEFAULT);
    hid_t fs = ds < 0 ? -1 : H5Dget_space(ds);
    hsize_t at[2] = {start, 0}, count[2] = {rows, width};
    hid_t ms = H5Screate_simple(width > 1 ? 2 : 1, count, NULL);
    /* calloc: the fields of a band the file lacks stay 0 */
    void *buf = calloc((size_t)rows, elem);
    int bad = !buf || fs < 0 || H5Sselect_hyperslab(fs, H5S_SELECT_SET, at, NULL, count, NULL) < 0 ||
              H5Dread(ds, mem, ms, fs, H5P_DEFAULT, buf) < 0;
    if (fs >= 0) H5Sclose(fs);
    H5Sclose(ms);
    if (ds >= 0) H5Dclose(ds);
    H5Tclose(mem);
    if (bad) {
        free(buf);
        return -1;
    }
    *out = buf;
    return 0;
}

static int read_run(cat_catalogue *cat, const char *run_id, cat_run *out, cat_error *err)
{
    memset(out, 0, sizeof *out);
    long long i = find_row(cat, run_id);
    if (i < 0) return cat_error_set(err, CAT_ENOTFOUND, "run_id: no run '%s' in %s", run_id,
                                    cat->path);
    int rc = flush_catalogue(cat, err);
    if (rc) return rc;
    out->row = cat->rows[i];
    hsize_t off[F_N], cnt[F_N];
    for (int f = 0; f < F_N; f++) {
        off[f] = (hsize_t)cat->index[f][i];
        cnt[f] = f == F_POS ? 0 : (hsize_t)cat->index[F_N + f][i];
    }
    cnt[F_POS] = cnt[F_SNAP] * cnt[F_SHAPE];
    double *xy = NULL;
    void **data[D_N] = {(void **)&xy, (void **)&out->curvature, (void **)&out->bands,
                        (void **)&out->energy_time, (void **)&out->energy,
                        (void **)&out->snap_time, (void **)&out->snap_xy};
    int bad = -1;
    for (int d = 0; d < D_N && bad < 0; d++) {
        int f = arrays[d].family;
        if (read_rows(cat, d, off[f], cnt[f], data[d])) bad = d;
    }
    out->n = (size_t)cnt[F_SHAPE];
    out->nbands = (size_t)cnt[F_BANDS];
    out->nenergy = (size_t)cnt[F_ENERGY];
    out->nsnap = (size_t)cnt[F_SNAP];
    if (bad < 0 && out->n) {
        out->x = malloc(out->n * sizeof *out->x);
        out->y = malloc(out->n * sizeof *out->y);
        if (!out->x || !out->y) {
            free(xy);
            cat_run_free(out);
            return cat_error_set(err, CAT_ENOMEM, "out of memory");
        }
        for (size_t k = 0; k < out->n; k++) {
            out->x[k] = xy[2 * k];
            out->y[k] = xy[2 * k + 1];
        }
    }
    free(xy);
    if (bad >= 0) {
        cat_run_free(out);
        return cat_error_set(err, CAT_EFORMAT,
                             "%s: /%s: rows %llu to %llu of run %s cannot be read (corrupt: "
                             "checksum mismatch)",
                             cat->path, arrays[bad].name, off[arrays[bad].family],
                             off[arrays[bad].family] + cnt[arrays[bad].family], run_id);
    }
    /* derived from the bands, not stored */
    cat_fold_generations(out->bands, out->nbands);
    return CAT_OK;
}

/* ------------------------------------------------------------ the API */

int cat_create(const char *path, const char *code_version, const char *config, unsigned flags,
               cat_catalogue **out, cat_error *err)
{
    QUIETLY(create(path, code_version, config, flags, out, err));
}

int cat_open(const char *path, int writable, cat_catalogue **out, cat_error *err)
{
    QUIETLY(open_catalogue(path, writable, out, err));
}

int cat_append(cat_catalogue *cat, const cat_run *run, cat_error *err)
{
    QUIETLY(append(cat, run, err));
}

int cat_flush(cat_catalogue *cat, cat_error *err) { QUIETLY(flush_catalogue(cat, err)); }

int cat_close(cat_catalogue *cat, cat_error *err) { QUIETLY(close_catalogue(cat, err)); }

int cat_read_table(cat_catalogue *cat, cat_row **rows, size_t *n, cat_error *err)
{
    return copy_table(cat, rows, n, err);
}

int cat_read_run(cat_catalogue *cat, const char *run_id, cat_run *out, cat_error *err)
{
    QUIETLY(read_run(cat, run_id, out, err));
}
