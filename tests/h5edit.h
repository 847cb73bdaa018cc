/* h5edit: the project's HDF5 files edited into bad ones, by HDF5 itself, so
 * that what a reader meets is a well-formed HDF5 file with the wrong
 * content: a dataset of another length, rank or type, an attribute of many
 * values, values no writer writes. For the bad-file tests
 * (tests/test_badfiles.c) and the fuzzers' mutator (tests/fuzz/h5mutate.c).
 * Every function returns 0, or -1 when HDF5 refused the edit. */
#ifndef H5EDIT_H
#define H5EDIT_H

#include <hdf5.h>

/* The values of a dataset in its native type. */
typedef struct h5edit_data {
    hid_t type;                 /* the native memory type, to close */
    int rank;
    hsize_t dims[H5S_MAX_RANK];
    size_t size;                /* bytes of one value */
    size_t count;               /* values */
    unsigned char *values;      /* count * size bytes, malloc'ed */
} h5edit_data;

/* Reads dataset `name` of loc whole; free with h5edit_data_free. */
int h5edit_read(hid_t loc, const char *name, h5edit_data *d);
void h5edit_data_free(h5edit_data *d);

/* Writes dataset `name` of loc anew (after deleting whatever is there), of
 * `type` on `rank` axes `dims`, chunked along an unlimited first axis, and
 * writes the first `rows` rows of `values` (in `type`; NULL: none), so that
 * rows < dims[0] leaves the rest declared and not stored. */
int h5edit_write(hid_t loc, const char *name, hid_t type, int rank, const hsize_t *dims,
                 hsize_t rows, const void *values);

/* Sets attribute `name` of the object `object` of loc ("." for loc) anew,
 * of `type` holding n values (n = 0: one value in a scalar space). */
int h5edit_attribute(hid_t loc, const char *object, const char *name, hid_t type, hsize_t n,
                     const void *values);

/* A fixed-length string type of `size` bytes, to close. */
hid_t h5edit_string_type(size_t size);

#endif
