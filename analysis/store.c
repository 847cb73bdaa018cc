/* The HDF5 shape catalogue (the schema is docs/catalogue.md): a compound
 * table /runs with one row per run, and a group /run/<run_id> of arrays per
 * run. Every dataset is chunked with Fletcher-32 checksums, so a damaged
 * file fails to read instead of returning wrong numbers. */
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
#define TABLE_CHUNK 128    /* rows per chunk of /runs: ~25 kB */
#define MAX_ATTR_TEXT 60000 /* attributes live in the object header (64 kB) */

struct cat_catalogue {
    hid_t file, runs, group, row_mem, row_file;
    int writable;
    size_t nrows;
    char *code_version, *config;
    char *run_info; /* NULL: none (a catalogue of many runs) */
    /* run_ids of the rows as 64-bit keys (16 hex digits, one to one),
     * sorted: membership by bsearch, as sweep/store.c indexes its runs */
    uint64_t *ids;
    size_t ids_cap;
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

/* The memory layout is cat_row; the file layout is packed little-endian with
 * strings one byte shorter (NUL-padded, not NUL-terminated: run_id is 16
 * characters). HDF5 converts between the two on read and write. */
static hid_t row_type(int in_file)
{
    size_t ncol, off = 0;
    const cat_column *col = cat_columns(&ncol);
    size_t total = 0;
    for (size_t i = 0; i < ncol; i++)
        total += col[i].type == CAT_COL_STRING ? col[i].size - 1 : col[i].size;
    hid_t t = H5Tcreate(H5T_COMPOUND, in_file ? total : sizeof(cat_row));
    for (size_t i = 0; i < ncol; i++) {
        hid_t m;
        switch (col[i].type) {
        case CAT_COL_STRING:
            m = in_file ? string_type(col[i].size - 1, H5T_STR_NULLPAD)
                        : string_type(col[i].size, H5T_STR_NULLTERM);
            break;
        case CAT_COL_INT: m = H5Tcopy(in_file ? H5T_STD_I32LE : H5T_NATIVE_INT32); break;
        case CAT_COL_INT64: m = H5Tcopy(in_file ? H5T_STD_I64LE : H5T_NATIVE_INT64); break;
        default: m = H5Tcopy(in_file ? H5T_IEEE_F64LE : H5T_NATIVE_DOUBLE); break;
        }
        H5Tinsert(t, col[i].name, in_file ? off : col[i].offset, m);
        off += H5Tget_size(m);
        H5Tclose(m);
    }
    return t;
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

/* -------------------------------------------------------- attributes */

static int put_string_attr(hid_t loc, const char *name, const char *text)
{
    return base_h5_put_string(loc, ".", name, text);
}

static int put_int_attr(hid_t loc, const char *name, int value)
{
    hid_t sp = H5Screate(H5S_SCALAR);
    hid_t a = H5Acreate2(loc, name, H5T_STD_I32LE, sp, H5P_DEFAULT, H5P_DEFAULT);
    herr_t st = a < 0 ? -1 : H5Awrite(a, H5T_NATIVE_INT, &value);
    if (a >= 0) H5Aclose(a);
    H5Sclose(sp);
    return st < 0 ? -1 : 0;
}

/* The root's string attribute `name` into *text (malloc'ed; "" when
 * absent, or NULL for run_info, which only a part has). */
static int get_root_string(cat_catalogue *c, const char *name, int optional, char **text,
                           cat_error *err)
{
    char why[BASE_H5_WHY_MAX];
    int got = base_h5_get_string(c->file, ".", name, text, why);
    if (got < 0)
        return cat_error_set(err, CAT_EFORMAT, "%s: attribute %s: %s", c->path, name, why);
    if (got > 0 && !optional && !(*text = strdup("")))
        return cat_error_set(err, CAT_ENOMEM, "out of memory");
    return CAT_OK;
}

/* -------------------------------------------------------------- arrays */

/* A checksummed dataset of `rank` dims (dim 0 may be 0) written from
 * `data`, one snapshot a chunk, with units and a description as attributes. */
static int put_array(hid_t loc, const char *name, hid_t ftype, hid_t mtype, int rank,
                     const hsize_t *dims, const void *data, const char *units, const char *doc)
{
    int rc = base_h5_put_dataset(loc, name, ftype, mtype, rank, dims, rank == 3 ? 1 : 0, data);
    if (!rc && units) rc = base_h5_put_string(loc, name, "units", units);
    if (!rc) rc = base_h5_put_string(loc, name, "description", doc);
    return rc;
}

/* Reads dataset `name` of a run's group, of `kind` on `rank` axes that the
 * file stores in full, into a zeroed buffer of `type` elements (elem bytes
 * each: a record's fields the file lacks stay 0); dims out. Absent: *data
 * NULL, dims zero. 0, or -1 with why. */
static int get_array(hid_t loc, const char *name, enum base_h5_kind kind, hid_t type, size_t elem,
                     int rank, hsize_t *dims, void **data, char *why)
{
    *data = NULL;
    for (int i = 0; i < rank; i++) dims[i] = 0;
    if (!base_h5_exists(loc, name)) return 0;
    hid_t d = base_h5_open_dataset(loc, name, kind, rank, dims, why);
    if (d < 0) return -1;
    size_t count = 1;
    for (int i = 0; i < rank; i++) count *= (size_t)dims[i];
    int rc = 0;
    if (!(*data = calloc(count + 1, elem))) {
        snprintf(why, BASE_H5_WHY_MAX, "out of memory");
        rc = -1;
    } else if (count && H5Dread(d, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, *data) < 0) {
        snprintf(why, BASE_H5_WHY_MAX, "cannot be read (corrupt: checksum mismatch)");
        rc = -1;
    }
    if (rc) {
        free(*data);
        *data = NULL;
    }
    H5Dclose(d);
    return rc;
}

/* ------------------------------------------------------------ run ids */

/* run_id is 16 lowercase hex digits (cat_row_check), so every id has its
 * own key, 0 included. */
static uint64_t id_key(const char *run_id) { return strtoull(run_id, NULL, 16); }

static int cmp_key(const void *a, const void *b)
{
    uint64_t x = *(const uint64_t *)a, y = *(const uint64_t *)b;
    return (x > y) - (x < y);
}

/* Room for one more id; -1 when out of memory (the set is unchanged). */
static int ids_reserve(cat_catalogue *c)
{
    if (c->nrows < c->ids_cap) return 0;
    size_t cap = c->ids_cap ? 2 * c->ids_cap : 1024;
    uint64_t *t = realloc(c->ids, cap * sizeof *t);
    if (!t) return -1;
    c->ids = t;
    c->ids_cap = cap;
    return 0;
}

static int ids_has(const cat_catalogue *c, const char *run_id)
{
    uint64_t k = id_key(run_id);
    return c->nrows && bsearch(&k, c->ids, c->nrows, sizeof k, cmp_key) != NULL;
}

/* Inserts the id of row c->nrows in order, after ids_reserve; the caller
 * counts the row. */
static void ids_insert(cat_catalogue *c, const char *run_id)
{
    uint64_t k = id_key(run_id);
    size_t lo = 0, hi = c->nrows;
    while (lo < hi) {
        size_t mid = lo + (hi - lo) / 2;
        if (c->ids[mid] < k) lo = mid + 1; else hi = mid;
    }
    memmove(c->ids + lo + 1, c->ids + lo, (c->nrows - lo) * sizeof k);
    c->ids[lo] = k;
}

/* ---------------------------------------------------- open and create */

static cat_catalogue *alloc_catalogue(const char *path)
{
    cat_catalogue *c = calloc(1, sizeof *c + strlen(path) + 1);
    if (!c) return NULL;
    strcpy(c->path, path);
    c->file = c->runs = c->group = c->row_mem = c->row_file = -1;
    return c;
}

static void release(cat_catalogue *c)
{
    if (c->row_file >= 0) H5Tclose(c->row_file);
    if (c->row_mem >= 0) H5Tclose(c->row_mem);
    if (c->group >= 0) H5Gclose(c->group);
    if (c->runs >= 0) H5Dclose(c->runs);
    if (c->file >= 0) H5Fclose(c->file);
    free(c->code_version);
    free(c->config);
    free(c->run_info);
    free(c->ids);
    free(c);
}

static int close_catalogue(cat_catalogue *cat, cat_error *err)
{
    if (!cat) return CAT_OK;
    int rc = CAT_OK;
    if (cat->writable && H5Fflush(cat->file, H5F_SCOPE_GLOBAL) < 0)
        rc = cat_error_set(err, CAT_EIO, "%s: flush failed", cat->path);
    release(cat);
    return rc;
}

static int put_column_docs(hid_t runs)
{
    size_t ncol;
    const cat_column *col = cat_columns(&ncol);
    char name[96];
    for (size_t i = 0; i < ncol; i++) {
        snprintf(name, sizeof name, "%s.description", col[i].name);
        if (put_string_attr(runs, name, col[i].doc)) return -1;
        if (col[i].type == CAT_COL_STRING) continue;
        snprintf(name, sizeof name, "%s.units", col[i].name);
        if (put_string_attr(runs, name, col[i].units[0] ? col[i].units : "1")) return -1;
    }
    return put_string_attr(runs, "description",
                           "one row per run: parameters, outcome, final shape class, energies");
}

static int create(const char *path, const char *code_version, const char *config, int overwrite,
                  cat_catalogue **out, cat_error *err)
{
    *out = NULL;
    code_version = code_version ? code_version : "";
    config = config ? config : "";
    if (strlen(config) > MAX_ATTR_TEXT || strlen(code_version) > MAX_ATTR_TEXT)
        return cat_error_set(err, CAT_EINVAL, "config: %zu bytes, at most %d fit an attribute",
                             strlen(config), MAX_ATTR_TEXT);
    if (!overwrite && access(path, F_OK) == 0)
        return cat_error_set(err, CAT_EINVAL, "%s: exists (not overwritten)", path);
    cat_catalogue *c = alloc_catalogue(path);
    if (!c) return cat_error_set(err, CAT_ENOMEM, "out of memory");
    c->writable = 1;
    c->file = H5Fcreate(path, H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    if (c->file < 0) {
        release(c);
        return cat_error_set(err, CAT_EIO, "%s: cannot create (%s)", path, strerror(errno));
    }
    char stamp[32];
    time_t now = time(NULL);
    strftime(stamp, sizeof stamp, "%Y-%m-%dT%H:%M:%SZ", gmtime(&now));
    c->row_mem = row_type(0);
    c->row_file = row_type(1);
    hsize_t zero = 0;
    c->runs = base_h5_create_dataset(c->file, "runs", c->row_file, 1, &zero, TABLE_CHUNK);
    c->group = H5Gcreate2(c->file, "run", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    c->code_version = strdup(code_version);
    c->config = strdup(config);
    if (c->runs < 0 || c->group < 0 || !c->code_version || !c->config ||
        put_int_attr(c->file, "schema_version", CAT_SCHEMA_VERSION) ||
        put_string_attr(c->file, "kind", KIND) ||
        put_string_attr(c->file, "code_version", code_version) ||
        put_string_attr(c->file, "config", config) || put_string_attr(c->file, "created", stamp) ||
        put_column_docs(c->runs) ||
        put_string_attr(c->group, "description", "one group of arrays per run, named by run_id") ||
        H5Fflush(c->file, H5F_SCOPE_GLOBAL) < 0) {
        release(c);
        return cat_error_set(err, CAT_EIO, "%s: cannot write the catalogue's structure", path);
    }
    *out = c;
    return CAT_OK;
}

/* The file's /runs must hold every column of this schema with the right
 * kind of type; extra columns are tolerated (h5py readers do the same), and so
 * are missing optional ones (a catalogue written before they were added), but
 * only for reading: rows appended to such a file would lose those values. */
static int check_table_type(const cat_catalogue *c, cat_error *err)
{
    hid_t t = H5Dget_type(c->runs);
    int rc = CAT_OK;
    if (H5Tget_class(t) != H5T_COMPOUND)
        rc = cat_error_set(err, CAT_EFORMAT, "%s: /runs is not a table of runs", c->path);
    size_t ncol;
    const cat_column *col = cat_columns(&ncol);
    for (size_t i = 0; !rc && i < ncol; i++) {
        int k = H5Tget_member_index(t, col[i].name);
        H5T_class_t want = col[i].type == CAT_COL_STRING   ? H5T_STRING
                           : col[i].type == CAT_COL_DOUBLE ? H5T_FLOAT
                                                            : H5T_INTEGER;
        if (k < 0 && col[i].optional && c->writable)
            rc = cat_error_set(err, CAT_EFORMAT,
                               "%s: written before column '%s' existed: open it read-only, or "
                               "rebuild it to append",
                               c->path, col[i].name);
        else if ((k < 0 && !col[i].optional) ||
                 (k >= 0 && H5Tget_member_class(t, (unsigned)k) != want))
            rc = cat_error_set(err, CAT_EFORMAT, "%s: /runs has no %s column '%s' (schema %d)",
                               c->path, want == H5T_STRING ? "string" : "numeric", col[i].name,
                               CAT_SCHEMA_VERSION);
    }
    H5Tclose(t);
    return rc;
}

static int read_table(cat_catalogue *cat, cat_row **rows, size_t *n, cat_error *err);

static int load_ids(cat_catalogue *c, cat_error *err)
{
    cat_row *rows;
    size_t n;
    int rc = read_table(c, &rows, &n, err);
    if (rc) return rc;
    c->nrows = 0;
    c->ids_cap = n + 1;
    c->ids = malloc(c->ids_cap * sizeof *c->ids);
    if (!c->ids) rc = cat_error_set(err, CAT_ENOMEM, "out of memory");
    for (size_t i = 0; !rc && i < n; i++) c->ids[i] = id_key(rows[i].run_id);
    if (!rc) {
        qsort(c->ids, n, sizeof *c->ids, cmp_key);
        c->nrows = n;
    }
    /* the runs are keyed by run_id: two rows of one would be one run */
    for (size_t i = 1; !rc && i < n; i++)
        if (c->ids[i] == c->ids[i - 1])
            rc = cat_error_set(err, CAT_EFORMAT, "%s: /runs: run_id %016llx is in two rows",
                               c->path, (unsigned long long)c->ids[i]);
    free(rows);
    return rc;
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
    int rc = CAT_OK, version = -1;
    char why[BASE_H5_WHY_MAX];
    hsize_t nrows;
    int got = base_h5_get_number(c->file, ".", "schema_version", H5T_NATIVE_INT, &version, why);
    if (got)
        rc = cat_error_set(err, CAT_EFORMAT, "%s: not a shape catalogue (schema_version: %s)",
                           path, got > 0 ? "missing" : why);
    else if (version != CAT_SCHEMA_VERSION)
        rc = cat_error_set(err, CAT_EFORMAT, "%s: schema_version %d, this reader understands %d",
                           path, version, CAT_SCHEMA_VERSION);
    if (!rc && (c->runs = base_h5_open_dataset(c->file, "runs", BASE_H5_RECORDS, 1, &nrows,
                                               why)) < 0)
        rc = cat_error_set(err, CAT_EFORMAT, "%s: /runs: %s", path, why);
    if (!rc && (!base_h5_exists(c->file, "run") ||
                (c->group = H5Gopen2(c->file, "run", H5P_DEFAULT)) < 0))
        rc = cat_error_set(err, CAT_EFORMAT, "%s: catalogue without the group /run", path);
    if (!rc) rc = check_table_type(c, err);
    if (!rc) {
        c->row_mem = row_type(0);
        c->row_file = row_type(1);
        rc = get_root_string(c, "code_version", 0, &c->code_version, err);
    }
    if (!rc) rc = get_root_string(c, "config", 0, &c->config, err);
    if (!rc) rc = get_root_string(c, "run_info", 1, &c->run_info, err);
    if (!rc) {
        rc = load_ids(c, err);
    }
    if (rc) {
        release(c);
        return rc;
    }
    *out = c;
    return CAT_OK;
}

/* -------------------------------------------------------------- rows */

size_t cat_count(const cat_catalogue *cat) { return cat->nrows; }
const char *cat_code_version(const cat_catalogue *cat) { return cat->code_version; }
const char *cat_config(const cat_catalogue *cat) { return cat->config; }
const char *cat_run_info(const cat_catalogue *cat) { return cat->run_info; }

static int set_run_info(cat_catalogue *c, const char *text, cat_error *err)
{
    if (!c->writable) return cat_error_set(err, CAT_EINVAL, "%s: not open for writing", c->path);
    if (c->run_info) return cat_error_set(err, CAT_EINVAL, "%s: has its run_info", c->path);
    if (strlen(text) > MAX_ATTR_TEXT)
        return cat_error_set(err, CAT_EINVAL, "run_info: %zu bytes, at most %d fit an attribute",
                             strlen(text), MAX_ATTR_TEXT);
    if (put_string_attr(c->file, "run_info", text) || H5Fflush(c->file, H5F_SCOPE_GLOBAL) < 0)
        return cat_error_set(err, CAT_EIO, "%s: cannot write run_info", c->path);
    if (!(c->run_info = strdup(text))) return cat_error_set(err, CAT_ENOMEM, "out of memory");
    return CAT_OK;
}

/* The value of an optional column a catalogue lacks, in every row: NaN for
 * the quantities it did not record; counts stay 0 (the rows come zeroed). */
static int absent_defaults(const cat_catalogue *cat, cat_row *rows, size_t n)
{
    hid_t t = H5Dget_type(cat->runs);
    if (t < 0) return -1;
    size_t ncol;
    const cat_column *col = cat_columns(&ncol);
    for (size_t i = 0; i < ncol; i++) {
        if (col[i].type != CAT_COL_DOUBLE || H5Tget_member_index(t, col[i].name) >= 0) continue;
        const double nan = NAN;
        for (size_t k = 0; k < n; k++) memcpy((char *)&rows[k] + col[i].offset, &nan, sizeof nan);
    }
    H5Tclose(t);
    return 0;
}

static int read_table(cat_catalogue *cat, cat_row **rows, size_t *n, cat_error *err)
{
    *rows = NULL;
    *n = 0;
    hid_t sp = H5Dget_space(cat->runs);
    hsize_t dims = 0;
    if (sp < 0 || H5Sget_simple_extent_ndims(sp) != 1) {
        if (sp >= 0) H5Sclose(sp);
        return cat_error_set(err, CAT_EFORMAT, "%s: /runs is not one-dimensional", cat->path);
    }
    H5Sget_simple_extent_dims(sp, &dims, NULL);
    H5Sclose(sp);
    if (!dims) return CAT_OK;
    cat_row *r = calloc((size_t)dims, sizeof *r);
    if (!r) return cat_error_set(err, CAT_ENOMEM, "out of memory (%llu rows)",
                                 (unsigned long long)dims);
    /* HDF5 leaves the members the file lacks as they are in the buffer */
    if (absent_defaults(cat, r, (size_t)dims) ||
        H5Dread(cat->runs, cat->row_mem, H5S_ALL, H5S_ALL, H5P_DEFAULT, r) < 0) {
        free(r);
        return cat_error_set(err, CAT_EFORMAT,
                             "%s: /runs is corrupt (checksum mismatch or unreadable data)",
                             cat->path);
    }
    /* what the writer checked of every row holds for every row read */
    for (size_t i = 0; i < (size_t)dims; i++)
        if (cat_row_check(&r[i], err)) {
            free(r);
            return base_error_prefix(err, CAT_EFORMAT, "%s: /runs row %zu", cat->path, i);
        }
    *rows = r;
    *n = (size_t)dims;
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

/* Compound members cannot carry attributes: the dataset has one per field. */
static int put_band_docs(hid_t g)
{
    hid_t d = H5Dopen2(g, "bands", H5P_DEFAULT);
    char name[64];
    int rc = d < 0 ? -1 : 0;
    for (size_t i = 0; !rc && i < NBAND_FIELDS; i++) {
        snprintf(name, sizeof name, "%s.description", band_fields[i].name);
        rc = put_string_attr(d, name, band_fields[i].doc);
    }
    if (d >= 0) H5Dclose(d);
    return rc;
}

static int write_group(hid_t g, const cat_run *run, const double *kappa)
{
    size_t n = run->n;
    double *xy = malloc(2 * n * sizeof *xy + 1);
    if (!xy) return -1;
    for (size_t i = 0; i < n; i++) {
        xy[2 * i] = run->x[i];
        xy[2 * i + 1] = run->y[i];
    }
    hsize_t d2[2] = {n, 2}, d1 = n, nb = run->nbands, ne = run->nenergy, ns = run->nsnap;
    hsize_t d3[3] = {run->nsnap, n, 2};
    hid_t bf = band_type(1), bm = band_type(0);
    hid_t eg = H5Gcreate2(g, "energy", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    hid_t sg = H5Gcreate2(g, "snapshots", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    int rc = eg < 0 || sg < 0 ? -1 : 0;
    if (!rc) rc = put_array(g, "shape", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, 2, d2, xy, "L",
                            "final centreline: x, y of each station");
    if (!rc) rc = put_array(g, "curvature", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, 1, &d1, kappa,
                            "1/L", "signed curvature of the final shape at each station");
    if (!rc) rc = put_array(g, "bands", bf, bm, 1, &nb, run->bands, NULL,
                            "contact bands of the final shape (docs/shapes.md); arc lengths in L");
    if (!rc) rc = put_band_docs(g);
    if (!rc) rc = put_array(eg, "time", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, 1, &ne,
                            run->energy_time, "zeta L^4/B", "times of the energy trace");
    if (!rc) rc = put_array(eg, "value", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, 1, &ne, run->energy,
                            "B/L", "total energy (eq. Energy plus the work of the end forces)");
    if (!rc) rc = put_array(sg, "time", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, 1, &ns,
                            run->snap_time, "zeta L^4/B", "times of the snapshots");
    if (!rc) rc = put_array(sg, "position", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, 3, d3,
                            run->snap_xy, "L", "centreline at each snapshot: (snapshot, station, xy)");
    if (sg >= 0) H5Gclose(sg);
    if (eg >= 0) H5Gclose(eg);
    H5Tclose(bf);
    H5Tclose(bm);
    free(xy);
    return rc;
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

static int append(cat_catalogue *cat, const cat_run *run, cat_error *err)
{
    if (!cat->writable)
        return cat_error_set(err, CAT_EINVAL, "%s: opened read-only", cat->path);
    int rc = check_run(run, err);
    if (rc) return rc;
    const char *id = run->row.run_id;
    if (ids_has(cat, id))
        return cat_error_set(err, CAT_EINVAL, "run_id: %s is already in %s", id, cat->path);
    if (ids_reserve(cat)) return cat_error_set(err, CAT_ENOMEM, "out of memory");
    double *kappa = NULL;
    if (run->n && !run->curvature) { /* a run nobody classified still gets its curvature */
        if (!(kappa = malloc(run->n * sizeof *kappa)))
            return cat_error_set(err, CAT_ENOMEM, "out of memory");
        if (run->n >= 3) rc = cat_curvature(run->x, run->y, run->n, kappa, err);
        else memset(kappa, 0, run->n * sizeof *kappa);
        if (rc) {
            free(kappa);
            return rc;
        }
    }
    /* A group without a row is what an interrupted append leaves: replace it. */
    if (H5Lexists(cat->group, id, H5P_DEFAULT) > 0) H5Ldelete(cat->group, id, H5P_DEFAULT);
    hid_t g = H5Gcreate2(cat->group, id, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    rc = g < 0 || write_group(g, run, kappa ? kappa : run->curvature) ? -1 : 0;
    if (g >= 0) H5Gclose(g);
    free(kappa);
    if (rc) return cat_error_set(err, CAT_EIO, "%s: cannot write /run/%s", cat->path, id);

    hsize_t size = cat->nrows + 1, start = cat->nrows, one = 1;
    hid_t fs = -1, ms = H5Screate_simple(1, &one, NULL);
    rc = H5Dset_extent(cat->runs, &size) < 0 || (fs = H5Dget_space(cat->runs)) < 0 ||
                 H5Sselect_hyperslab(fs, H5S_SELECT_SET, &start, NULL, &one, NULL) < 0 ||
                 H5Dwrite(cat->runs, cat->row_mem, ms, fs, H5P_DEFAULT, &run->row) < 0 ||
                 H5Fflush(cat->file, H5F_SCOPE_GLOBAL) < 0
             ? -1 : 0;
    if (fs >= 0) H5Sclose(fs);
    H5Sclose(ms);
    if (rc) return cat_error_set(err, CAT_EIO, "%s: cannot append the row of %s", cat->path, id);
    ids_insert(cat, id);
    cat->nrows++;
    return CAT_OK;
}

/* A run group's arrays, in the order read_arrays reads them. */
enum { A_SHAPE, A_CURVATURE, A_BANDS, A_ENERGY_TIME, A_ENERGY, A_SNAP_TIME, A_SNAP_XY, A_N };
static const char *const array_names[A_N] = {"shape", "curvature", "bands", "energy/time",
                                              "energy/value", "snapshots/time",
                                              "snapshots/position"};

/* The reason into why, and the array k it names. */
static int name_array(int k, char *why, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));
static int name_array(int k, char *why, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(why, BASE_H5_WHY_MAX, fmt, ap);
    va_end(ap);
    return k;
}

/* The array of a run (dims d) that does not agree with the others, its
 * reason in why; -1 when they agree: the final shape (n, 2), n curvatures
 * or none (`curvature`: there is a dataset), as many energies as their
 * times, and (nsnap, n, 2) positions for the nsnap snapshot times. */
static int disagree(hsize_t d[A_N][3], int curvature, char *why)
{
    const hsize_t n = d[A_SHAPE][0], ns = d[A_SNAP_TIME][0], *p = d[A_SNAP_XY];
    if (n && d[A_SHAPE][1] != 2)
        return name_array(A_SHAPE, why, "shape (%llu, %llu), not (n, 2)", n, d[A_SHAPE][1]);
    if (curvature && d[A_CURVATURE][0] != n)
        return name_array(A_CURVATURE, why, "%llu values for %llu stations", d[A_CURVATURE][0],
                          n);
    if (d[A_ENERGY][0] != d[A_ENERGY_TIME][0])
        return name_array(A_ENERGY, why, "%llu values for %llu times", d[A_ENERGY][0],
                          d[A_ENERGY_TIME][0]);
    if (p[0] != ns || (ns && (p[1] != n || p[2] != 2)))
        return name_array(A_SNAP_XY, why,
                          "shape (%llu, %llu, %llu), not (%llu snapshots, %llu, 2)", p[0], p[1],
                          p[2], ns, n);
    return -1;
}

/* The arrays of the run's group g into out, checked (disagree); 0, or -1
 * with the array in *bad and why. */
static int read_arrays(hid_t g, cat_run *out, const char **bad, char *why)
{
    double *xy = NULL;
    void **data[A_N] = {(void **)&xy, (void **)&out->curvature, (void **)&out->bands,
                        (void **)&out->energy_time, (void **)&out->energy,
                        (void **)&out->snap_time, (void **)&out->snap_xy};
    hsize_t d[A_N][3] = {{0}};
    hid_t bm = band_type(0);
    int rc = 0;
    for (int k = 0; !rc && k < A_N; k++) {
        const int bands = k == A_BANDS, rank = k == A_SHAPE ? 2 : k == A_SNAP_XY ? 3 : 1;
        rc = get_array(g, array_names[k], bands ? BASE_H5_RECORDS : BASE_H5_NUMBERS,
                       bands ? bm : H5T_NATIVE_DOUBLE, bands ? sizeof(cat_band) : sizeof(double),
                       rank, d[k], data[k], why);
        if (rc) *bad = array_names[k];
    }
    H5Tclose(bm);
    int odd = rc ? -1 : disagree(d, out->curvature != NULL, why);
    if (odd >= 0) {
        *bad = array_names[odd];
        rc = -1;
    }
    out->n = (size_t)d[A_SHAPE][0];
    out->nbands = (size_t)d[A_BANDS][0];
    out->nenergy = (size_t)d[A_ENERGY_TIME][0];
    out->nsnap = (size_t)d[A_SNAP_TIME][0];
    if (!rc && out->n) {
        out->x = malloc(out->n * sizeof *out->x);
        out->y = malloc(out->n * sizeof *out->y);
        if (!out->x || !out->y) {
            snprintf(why, BASE_H5_WHY_MAX, "out of memory");
            rc = -1;
        }
        for (size_t k = 0; !rc && k < out->n; k++) {
            out->x[k] = xy[2 * k];
            out->y[k] = xy[2 * k + 1];
        }
    }
    free(xy);
    return rc;
}

static int read_run(cat_catalogue *cat, const char *run_id, cat_run *out, cat_error *err)
{
    memset(out, 0, sizeof *out);
    cat_row *rows;
    size_t n;
    int rc = read_table(cat, &rows, &n, err);
    if (rc) return rc;
    size_t i = 0;
    while (i < n && strcmp(rows[i].run_id, run_id)) i++;
    if (i == n) {
        free(rows);
        return cat_error_set(err, CAT_ENOTFOUND, "run_id: no run '%s' in %s", run_id, cat->path);
    }
    out->row = rows[i];
    free(rows);
    hid_t g = H5Lexists(cat->group, run_id, H5P_DEFAULT) > 0
                  ? H5Gopen2(cat->group, run_id, H5P_DEFAULT) : -1;
    if (g < 0)
        return cat_error_set(err, CAT_EFORMAT, "%s: run %s has a row but no group /run/%s",
                             cat->path, run_id, run_id);
    const char *bad = "";
    char why[BASE_H5_WHY_MAX];
    rc = read_arrays(g, out, &bad, why);
    H5Gclose(g);
    if (rc) {
        cat_run_free(out);
        return cat_error_set(err, CAT_EFORMAT, "%s: /run/%s/%s: %s", cat->path, run_id, bad, why);
    }
    /* derived from the bands, not stored (older catalogues have bands too) */
    cat_fold_generations(out->bands, out->nbands);
    return CAT_OK;
}

/* ------------------------------------------------------------ the API */

int cat_create(const char *path, const char *code_version, const char *config, int overwrite,
               cat_catalogue **out, cat_error *err)
{
    QUIETLY(create(path, code_version, config, overwrite, out, err));
}

int cat_open(const char *path, int writable, cat_catalogue **out, cat_error *err)
{
    QUIETLY(open_catalogue(path, writable, out, err));
}

int cat_append(cat_catalogue *cat, const cat_run *run, cat_error *err)
{
    QUIETLY(append(cat, run, err));
}

int cat_close(cat_catalogue *cat, cat_error *err) { QUIETLY(close_catalogue(cat, err)); }

int cat_set_run_info(cat_catalogue *cat, const char *text, cat_error *err)
{
    QUIETLY(set_run_info(cat, text, err));
}

int cat_read_table(cat_catalogue *cat, cat_row **rows, size_t *n, cat_error *err)
{
    QUIETLY(read_table(cat, rows, n, err));
}

int cat_read_run(cat_catalogue *cat, const char *run_id, cat_run *out, cat_error *err)
{
    QUIETLY(read_run(cat, run_id, out, err));
}
