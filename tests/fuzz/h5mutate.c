/* The mutator of the fuzzers of HDF5 files (docs/fuzzing.md): libFuzzer's
 * byte mutations on an HDF5 file break HDF5's own structures, so that the
 * project's readers would never be reached past H5Fopen. This mutator
 * edits the file instead through HDF5 itself (tests/h5edit.c): a dataset
 * declared longer or shorter than it stores, of another rank or type, with
 * values no writer writes (libFuzzer's byte mutations on its values, or
 * counts and indices at their edges), deleted; an attribute of many
 * values, of another type, with its text mutated (a run file's scene), or
 * deleted. What the readers meet is a well-formed HDF5 file with hostile
 * content. An input that HDF5 cannot open gets libFuzzer's own mutations
 * (the CSV positions files of the run file's target). */
#include "h5edit.h"

#include <limits.h>
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

size_t LLVMFuzzerMutate(uint8_t *data, size_t size, size_t max_size);

#define MAX_OBJECTS 256
#define NAME_MAX_LEN 256

/* The datasets and groups of the file, and the attributes of each. */
struct objects {
    size_t n, nattr;
    char name[MAX_OBJECTS][NAME_MAX_LEN];
    int dataset[MAX_OBJECTS];
    char attr_object[MAX_OBJECTS][NAME_MAX_LEN];
    char attr[MAX_OBJECTS][64];
};

static unsigned pick(unsigned *seed, unsigned n)
{
    *seed = *seed * 1103515245u + 12345u;
    return n ? (*seed >> 8) % n : 0;
}

static herr_t add_attribute(hid_t loc, const char *name, const H5A_info_t *info, void *data)
{
    (void)loc, (void)info;
    struct objects *o = data;
    if (o->nattr == MAX_OBJECTS || strlen(name) >= sizeof o->attr[0]) return 0;
    snprintf(o->attr_object[o->nattr], NAME_MAX_LEN, "%s", o->name[o->n - 1]);
    snprintf(o->attr[o->nattr++], sizeof o->attr[0], "%s", name);
    return 0;
}

static herr_t add_object(hid_t loc, const char *name, const H5O_info_t *info, void *data)
{
    struct objects *o = data;
    if (o->n == MAX_OBJECTS || strlen(name) + 2 >= NAME_MAX_LEN) return 0;
    snprintf(o->name[o->n], NAME_MAX_LEN, "/%s", strcmp(name, ".") ? name : "");
    o->dataset[o->n++] = info->type == H5O_TYPE_DATASET;
    H5Aiterate_by_name(loc, name, H5_INDEX_NAME, H5_ITER_NATIVE, NULL, add_attribute, o,
                       H5P_DEFAULT);
    return 0;
}

/* Values at the edges of what counts and indices may be. */
static void edge_value(unsigned *seed, h5edit_data *d, size_t at)
{
    static const long long ints[] = {-1, -2, 0, 1, 2, 3, 100, 101, 400, 20001, INT_MAX,
                                     INT_MIN, LLONG_MAX, 1LL << 40, 1LL << 31};
    static const double reals[] = {NAN, INFINITY, -INFINITY, 0.0, -0.0, -1.0, 1e300,
                                   1e-300, 0.25, 1e6};
    unsigned char *v = d->values + at * d->size;
    H5T_class_t cls = H5Tget_class(d->type);
    if (cls == H5T_FLOAT && d->size == sizeof(double)) {
        double x = reals[pick(seed, sizeof reals / sizeof reals[0])];
        memcpy(v, &x, sizeof x);
    } else if (cls == H5T_INTEGER && d->size <= sizeof(long long)) {
        long long x = ints[pick(seed, sizeof ints / sizeof ints[0])];
        memcpy(v, &x, d->size); /* the low bytes: little-endian */
    } else {
        LLVMFuzzerMutate(v, d->size, d->size);
    }
}

/* New dims for a dataset: one axis longer or shorter, or another rank. */
static int reshape(unsigned *seed, const h5edit_data *d, hsize_t *dims, hsize_t *rows)
{
    static const hsize_t lengths[] = {0, 1, 2, 3, 1000000, 1u << 31, 1ull << 40};
    int rank = d->rank;
    memcpy(dims, d->dims, sizeof d->dims);
    *rows = rank ? d->dims[0] : 0;
    switch (pick(seed, 4)) {
    case 0: /* an axis changed, the values kept along the first */
        if (!rank) break;
        {
            unsigned axis = pick(seed, (unsigned)rank);
            hsize_t was = dims[axis];
            unsigned how = pick(seed, 4);
            dims[axis] = how == 0 ? was + 1 : how == 1 ? 2 * was + 1 : how == 2 ? (was ? was - 1 : 0)
                                                                   : lengths[pick(seed, 7)];
            if (axis) *rows = 0;
        }
        break;
    case 1: /* flattened: the same values on one axis */
        dims[0] = d->count;
        rank = 1;
        *rows = d->count;
        break;
    case 2: /* one more axis of 1 */
        if (rank < 3) {
            memmove(dims + 1, dims, (size_t)rank * sizeof *dims);
            dims[0] = 1;
            rank++;
            *rows = 1;
        }
        break;
    default: /* a scalar */
        rank = 0;
        *rows = 0;
        break;
    }
    return rank;
}

/* Another type for a dataset or attribute, to close. */
static hid_t another_type(unsigned *seed)
{
    switch (pick(seed, 6)) {
    case 0: return H5Tcopy(H5T_NATIVE_INT);
    case 1: return H5Tcopy(H5T_NATIVE_LLONG);
    case 2: return H5Tcopy(H5T_NATIVE_FLOAT);
    case 3: return H5Tcopy(H5T_NATIVE_UCHAR);
    case 4: return h5edit_string_type(1 + pick(seed, 40));
    default: {
        hid_t t = H5Tcreate(H5T_COMPOUND, sizeof(int));
        H5Tinsert(t, "x", 0, H5T_NATIVE_INT);
        return t;
    }
    }
}

static void mutate_dataset(unsigned *seed, hid_t file, const char *name)
{
    h5edit_data d;
    if (h5edit_read(file, name, &d)) return;
    hsize_t dims[H5S_MAX_RANK], rows;
    switch (pick(seed, 5)) {
    case 0: { /* reshaped */
        int rank = reshape(seed, &d, dims, &rows);
        h5edit_write(file, name, d.type, rank, dims, rows, d.values);
        break;
    }
    case 1: { /* of another type, its numbers converted when they can be */
        hid_t t = another_type(seed);
        if (h5edit_write(file, name, t, d.rank, d.dims, d.rank ? d.dims[0] : 0, NULL) == 0) {
            hid_t ds = H5Dopen2(file, name, H5P_DEFAULT);
            if (ds >= 0 && d.count) H5Dwrite(ds, d.type, H5S_ALL, H5S_ALL, H5P_DEFAULT, d.values);
            if (ds >= 0) H5Dclose(ds);
        }
        H5Tclose(t);
        break;
    }
    case 2: /* its bytes mutated */
        if (d.count) LLVMFuzzerMutate(d.values, d.count * d.size, d.count * d.size);
        h5edit_write(file, name, d.type, d.rank, d.dims, d.rank ? d.dims[0] : 1, d.values);
        break;
    case 3: /* values at the edges */
        for (unsigned k = 0, n = 1 + pick(seed, 3); d.count && k < n; k++)
            edge_value(seed, &d, pick(seed, (unsigned)d.count));
        h5edit_write(file, name, d.type, d.rank, d.dims, d.rank ? d.dims[0] : 1, d.values);
        break;
    default: H5Ldelete(file, name, H5P_DEFAULT); break;
    }
    h5edit_data_free(&d);
}

/* The attribute's text, mutated; NULL when it is not a fixed string. */
static char *mutated_text(hid_t file, const char *object, const char *name, size_t *len)
{
    hid_t a = H5Aopen_by_name(file, object, name, H5P_DEFAULT, H5P_DEFAULT);
    hid_t t = a < 0 ? -1 : H5Aget_type(a), space = a < 0 ? -1 : H5Aget_space(a);
    char *text = NULL;
    if (t >= 0 && H5Tget_class(t) == H5T_STRING && H5Tis_variable_str(t) == 0 &&
        H5Sget_simple_extent_npoints(space) == 1) {
        size_t n = H5Tget_size(t), room = n + 4096;
        if ((text = calloc(room, 1)) && H5Aread(a, t, text) >= 0)
            *len = LLVMFuzzerMutate((uint8_t *)text, strnlen(text, n), room - 1);
    }
    if (space >= 0) H5Sclose(space);
    if (t >= 0) H5Tclose(t);
    if (a >= 0) H5Aclose(a);
    return text;
}

/* The attribute's text mutated, when it is one fixed string; 0 when not. */
static int mutate_text(hid_t file, const char *object, const char *name)
{
    size_t len = 0;
    char *text = mutated_text(file, object, name, &len);
    if (!text) return 0;
    hid_t t = h5edit_string_type(len + 1);
    text[len] = '\0';
    h5edit_attribute(file, object, name, t, 0, text);
    H5Tclose(t);
    free(text);
    return 1;
}

static void mutate_attribute(unsigned *seed, hid_t file, const char *object, const char *name)
{
    static const double numbers[] = {NAN, -1, 0, 1, 4, 1e300, 0.25, 1e-9};
    static const hsize_t counts[] = {0, 0, 1, 2, 100};
    double values[100];
    hsize_t n = counts[pick(seed, 5)];
    for (size_t k = 0; k < 100; k++) values[k] = numbers[pick(seed, 8)];
    unsigned how = pick(seed, 4);
    if (how == 0 && mutate_text(file, object, name)) return;
    if (how == 3) {
        H5Adelete_by_name(file, object, name, H5P_DEFAULT);
        return;
    }
    /* n numbers, or as many values of another type */
    hid_t t = how == 2 ? another_type(seed) : H5Tcopy(H5T_NATIVE_DOUBLE);
    h5edit_attribute(file, object, name, t, n, how == 2 ? NULL : values);
    H5Tclose(t);
}

/* The file in memory, open for editing through the core driver; -1 when
 * HDF5 cannot open it. */
static hid_t open_image(uint8_t *data, size_t size)
{
    hid_t fapl = H5Pcreate(H5P_FILE_ACCESS);
    H5Pset_fapl_core(fapl, 1 << 16, 0);
    H5Pset_file_image(fapl, data, size);
    hid_t file = H5Fopen("mutated.h5", H5F_ACC_RDWR, fapl);
    H5Pclose(fapl);
    return file;
}

size_t LLVMFuzzerCustomMutator(uint8_t *data, size_t size, size_t max_size, unsigned int seed)
{
    H5Eset_auto2(H5E_DEFAULT, NULL, NULL);
    hid_t file = size >= 8 ? open_image(data, size) : -1;
    if (file < 0) return LLVMFuzzerMutate(data, size, max_size);
    static struct objects o;
    o.n = o.nattr = 0;
    H5Ovisit(file, H5_INDEX_NAME, H5_ITER_NATIVE, add_object, &o);
    for (unsigned k = 0, edits = 1 + pick(&seed, 3); k < edits && o.n; k++) {
        unsigned which = pick(&seed, (unsigned)(o.n + o.nattr));
        /* an edit of what an earlier one removed fails, and changes nothing */
        if (which < o.n && o.dataset[which]) mutate_dataset(&seed, file, o.name[which]);
        else if (which < o.n && which) H5Ldelete(file, o.name[which], H5P_DEFAULT);
        else if (which >= o.n)
            mutate_attribute(&seed, file, o.attr_object[which - o.n], o.attr[which - o.n]);
    }
    H5Fflush(file, H5F_SCOPE_GLOBAL);
    ssize_t len = H5Fget_file_image(file, NULL, 0);
    if (len > 0 && (size_t)len <= max_size && H5Fget_file_image(file, data, (size_t)len) == len)
        size = (size_t)len;
    H5Fclose(file);
    return size;
}
