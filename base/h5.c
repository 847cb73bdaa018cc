/* What the run files (solver/h5md.c, checkpoint.c) and the catalogue
 * (analysis/store.c) share of HDF5: the checksummed dataset, string
 * attributes through H5LT, the checks of what their readers read, and
 * HDF5's error printer kept quiet for one call and given back. */
#include "base.h"

#include <hdf5.h>
#include <hdf5_hl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* base.h names HDF5's ids, sizes and printer by their C types */
_Static_assert(sizeof(hid_t) == sizeof(int64_t), "hid_t is int64_t");
_Static_assert(sizeof(hsize_t) == sizeof(unsigned long long), "hsize_t is unsigned long long");

void base_h5_quiet(base_h5_printer *saved)
{
    H5E_auto2_t fn;
    H5Eget_auto2(H5E_DEFAULT, &fn, &saved->data);
    saved->fn = fn;
    H5Eset_auto2(H5E_DEFAULT, NULL, NULL);
}

void base_h5_restore(const base_h5_printer *saved)
{
    H5Eset_auto2(H5E_DEFAULT, saved->fn, saved->data);
}

/* Deflate's level for the packed datasets (docs/catalogue.md, "Layout"). */
#define DEFLATE_LEVEL 4

static hid_t create_dataset(hid_t loc, const char *name, hid_t file_type, int rank,
                            const hsize_t *dims, hsize_t chunk0, int packed)
{
    hsize_t maxdims[BASE_H5_MAX_RANK], chunk[BASE_H5_MAX_RANK];
    if (rank < 1 || rank > BASE_H5_MAX_RANK) return -1;
    for (int i = 0; i < rank; i++) {
        maxdims[i] = dims[i];
        chunk[i] = dims[i] ? dims[i] : 1;
    }
    /* a chunk may not be larger than a fixed axis: an empty dataset gets an
     * extendable first axis */
    if (!dims[0]) maxdims[0] = H5S_UNLIMITED;
    chunk[0] = chunk0 ? chunk0 : chunk[0] > BASE_H5_CHUNK_ROWS ? BASE_H5_CHUNK_ROWS : chunk[0];
    hid_t space = H5Screate_simple(rank, dims, maxdims);
    hid_t dcpl = H5Pcreate(H5P_DATASET_CREATE);
    hid_t ds = -1;
    /* the checksum last, over the bytes as stored */
    if (space >= 0 && dcpl >= 0 && H5Pset_chunk(dcpl, rank, chunk) >= 0 &&
        (!packed || (H5Pset_shuffle(dcpl) >= 0 && H5Pset_deflate(dcpl, DEFLATE_LEVEL) >= 0)) &&
        H5Pset_fletcher32(dcpl) >= 0)
        ds = H5Dcreate2(loc, name, file_type, space, H5P_DEFAULT, dcpl, H5P_DEFAULT);
    if (dcpl >= 0) H5Pclose(dcpl);
    if (space >= 0) H5Sclose(space);
    return ds;
}

int64_t base_h5_create_dataset(int64_t loc, const char *name, int64_t file_type, int rank,
                               const unsigned long long *dims, unsigned long long chunk0)
{
    return create_dataset(loc, name, file_type, rank, dims, chunk0, 0);
}

int64_t base_h5_create_packed(int64_t loc, const char *name, int64_t file_type, int rank,
                              const unsigned long long *dims, unsigned long long chunk0)
{
    return create_dataset(loc, name, file_type, rank, dims, chunk0, 1);
}

int base_h5_put_dataset(int64_t loc, const char *name, int64_t file_type, int64_t mem_type,
                        int rank, const unsigned long long *dims, unsigned long long chunk0,
                        const void *data)
{
    hid_t ds = base_h5_create_dataset(loc, name, file_type, rank, dims, chunk0);
    if (ds < 0) return -1;
    herr_t st = dims[0] ? H5Dwrite(ds, mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data) : 0;
    if (H5Dclose(ds) < 0) st = -1;
    return st < 0 ? -1 : 0;
}

int base_h5_put_string(int64_t loc, const char *object, const char *name, const char *value)
{
    return H5LTset_attribute_string(loc, object, name, value) < 0 ? -1 : 0;
}

/* ------------------------------------------------------------- reading */

/* The longest string attribute a reader takes: HDF5 keeps attributes in
 * the object header, 64 kB, and the longest this project writes (a sweep's
 * config in the catalogue) is 60000 bytes. */
#define TEXT_MAX 65536
/* Deflate's largest ratio is 1032: a compressed dataset (a positions file
 * from elsewhere) may declare that many times what it stores. */
#define COMPRESSION_MAX 1032

int base_h5_exists(int64_t loc, const char *path)
{
    char prefix[512];
    size_t len = strlen(path);
    if (!len || len >= sizeof prefix) return 0;
    for (size_t n = 1; n <= len; n++) {
        if (n < len && path[n] != '/') continue;
        memcpy(prefix, path, n);
        prefix[n] = '\0';
        if (H5Lexists(loc, prefix, H5P_DEFAULT) <= 0) return 0;
    }
    return 1;
}

static int holds(enum base_h5_kind kind, hid_t type)
{
    H5T_class_t cls = H5Tget_class(type);
    switch (kind) {
    case BASE_H5_NUMBERS: return cls == H5T_INTEGER || cls == H5T_FLOAT;
    case BASE_H5_STRINGS: return cls == H5T_STRING && H5Tis_variable_str(type) == 0;
    case BASE_H5_RECORDS: return cls == H5T_COMPOUND;
    }
    return 0;
}

static const char *class_name(hid_t type)
{
    switch (H5Tget_class(type)) {
    case H5T_INTEGER: return "integers";
    case H5T_FLOAT: return "floats";
    case H5T_STRING: return H5Tis_variable_str(type) > 0 ? "strings of variable length"
                                                         : "strings";
    case H5T_COMPOUND: return "records";
    default: return "values of another class";
    }
}

/* How many times its stored bytes a dataset may declare: once, unless a
 * filter other than the checksum compresses it; 0 when its values live
 * outside the file (external or virtual storage), which no writer here
 * makes. */
static hsize_t expansion(hid_t ds)
{
    hid_t dcpl = H5Dget_create_plist(ds);
    if (dcpl < 0) return 0;
    H5D_layout_t layout = H5Pget_layout(dcpl);
    hsize_t factor = layout == H5D_COMPACT || layout == H5D_CONTIGUOUS || layout == H5D_CHUNKED
                         ? 1 : 0;
    if (H5Pget_external_count(dcpl) != 0) factor = 0;
    int nfilters = H5Pget_nfilters(dcpl);
    for (int i = 0; factor && i < nfilters; i++) {
        unsigned flags;
        size_t nvalues = 0;
        H5Z_filter_t f = H5Pget_filter2(dcpl, (unsigned)i, &flags, &nvalues, NULL, 0, NULL, NULL);
        if (f != H5Z_FILTER_FLETCHER32 && f != H5Z_FILTER_SHUFFLE) factor = COMPRESSION_MAX;
    }
    H5Pclose(dcpl);
    return factor;
}

static int check_dataset(hid_t ds, enum base_h5_kind kind, int rank, hsize_t *dims, char *why)
{
    static const char *const kinds[] = {"numbers", "strings of a fixed length", "records"};
    hid_t type = H5Dget_type(ds), space = H5Dget_space(ds);
    int rc = -1, got = space < 0 ? -1 : H5Sget_simple_extent_ndims(space);
    if (type < 0 || space < 0 || got < 0) {
        snprintf(why, BASE_H5_WHY_MAX, "cannot be read");
    } else if (!holds(kind, type)) {
        snprintf(why, BASE_H5_WHY_MAX, "%s, not %s", class_name(type), kinds[kind]);
    } else if (got != rank) {
        snprintf(why, BASE_H5_WHY_MAX, "of rank %d, not %d", got, rank);
    } else {
        H5Sget_simple_extent_dims(space, dims, NULL);
        hsize_t n = (hsize_t)H5Sget_simple_extent_npoints(space), size = H5Tget_size(type);
        hsize_t stored = H5Dget_storage_size(ds), factor = expansion(ds);
        if (!factor)
            snprintf(why, BASE_H5_WHY_MAX, "stored outside the file");
        else if (n && (!size || n / factor > stored / size))
            snprintf(why, BASE_H5_WHY_MAX, "declares %llu values of %llu bytes and stores %llu",
                     (unsigned long long)n, (unsigned long long)size,
                     (unsigned long long)stored);
        else
            rc = 0;
    }
    if (space >= 0) H5Sclose(space);
    if (type >= 0) H5Tclose(type);
    return rc;
}

int64_t base_h5_open_dataset(int64_t loc, const char *name, enum base_h5_kind kind, int rank,
                             unsigned long long *dims, char why[BASE_H5_WHY_MAX])
{
    if (!base_h5_exists(loc, name)) {
        snprintf(why, BASE_H5_WHY_MAX, "missing");
        return -1;
    }
    hid_t ds = H5Dopen2(loc, name, H5P_DEFAULT);
    if (ds < 0) {
        snprintf(why, BASE_H5_WHY_MAX, "not a dataset");
        return -1;
    }
    if (check_dataset(ds, kind, rank, dims, why)) {
        H5Dclose(ds);
        return -1;
    }
    return ds;
}

/* The attribute, open, when it holds one value of class `want` (a number
 * for H5T_NO_CLASS); -1 with why, or with *absent set when there is none. */
static hid_t open_attribute(hid_t loc, const char *object, const char *name, H5T_class_t want,
                            int *absent, char *why)
{
    *absent = H5Aexists_by_name(loc, object, name, H5P_DEFAULT) <= 0;
    if (*absent) return -1;
    hid_t a = H5Aopen_by_name(loc, object, name, H5P_DEFAULT, H5P_DEFAULT);
    hid_t type = a < 0 ? -1 : H5Aget_type(a), space = a < 0 ? -1 : H5Aget_space(a);
    H5T_class_t cls = type < 0 ? H5T_NO_CLASS : H5Tget_class(type);
    hssize_t n = space < 0 ? -1 : H5Sget_simple_extent_npoints(space);
    int ok = want == H5T_NO_CLASS ? cls == H5T_INTEGER || cls == H5T_FLOAT : cls == want;
    if (a < 0 || type < 0 || space < 0)
        snprintf(why, BASE_H5_WHY_MAX, "cannot be read");
    else if (!ok || n != 1)
        snprintf(why, BASE_H5_WHY_MAX, "%lld %s, not one %s", (long long)n, class_name(type),
                 want == H5T_STRING ? "string" : "number");
    if (space >= 0) H5Sclose(space);
    if (type >= 0) H5Tclose(type);
    if (a >= 0 && ok && n == 1) return a;
    if (a >= 0) H5Aclose(a);
    return -1;
}

int base_h5_get_number(int64_t loc, const char *object, const char *name, int64_t mem_type,
                       void *out, char why[BASE_H5_WHY_MAX])
{
    int absent;
    hid_t a = open_attribute(loc, object, name, H5T_NO_CLASS, &absent, why);
    if (a < 0) return absent ? 1 : -1;
    herr_t st = H5Aread(a, mem_type, out);
    H5Aclose(a);
    if (st < 0) snprintf(why, BASE_H5_WHY_MAX, "cannot be read");
    return st < 0 ? -1 : 0;
}

/* A fixed-length string of the attribute's own type, NUL-terminated. */
static char *fixed_string(hid_t a, hid_t type, char *why)
{
    size_t n = H5Tget_size(type);
    if (n > TEXT_MAX) {
        snprintf(why, BASE_H5_WHY_MAX, "a string of %zu bytes, more than %d", n, TEXT_MAX);
        return NULL;
    }
    char *text = malloc(n + 1);
    if (text && H5Aread(a, type, text) < 0) {
        free(text);
        text = NULL;
    }
    if (text) text[n] = '\0';
    else snprintf(why, BASE_H5_WHY_MAX, "cannot be read");
    return text;
}

static char *variable_string(hid_t a, char *why)
{
    hid_t mem = H5Tcopy(H5T_C_S1);
    char *v = NULL, *text = NULL;
    if (mem >= 0 && H5Tset_size(mem, H5T_VARIABLE) >= 0 && H5Aread(a, mem, &v) >= 0)
        text = strdup(v ? v : "");
    H5free_memory(v);
    if (mem >= 0) H5Tclose(mem);
    if (!text) snprintf(why, BASE_H5_WHY_MAX, "cannot be read");
    return text;
}

int base_h5_get_string(int64_t loc, const char *object, const char *name, char **text,
                       char why[BASE_H5_WHY_MAX])
{
    int absent;
    *text = NULL;
    hid_t a = open_attribute(loc, object, name, H5T_STRING, &absent, why);
    if (a < 0) return absent ? 1 : -1;
    hid_t type = H5Aget_type(a);
    if (type >= 0)
        *text = H5Tis_variable_str(type) > 0 ? variable_string(a, why) : fixed_string(a, type, why);
    if (type >= 0) H5Tclose(type);
    H5Aclose(a);
    return *text ? 0 : -1;
}
