/* Editing HDF5 files into bad ones through HDF5's own API (h5edit.h). */
#include "h5edit.h"

#include <stdlib.h>
#include <string.h>

/* A rewritten dataset's chunk: at most CHUNK_AXIS along an axis and
 * CHUNK_BYTES in all, well under HDF5's 4 GB whatever the dimensions
 * declare. */
#define CHUNK_AXIS 1024
#define CHUNK_BYTES (1u << 20)
/* The most a dataset read for editing may hold. */
#define READ_MAX (16u << 20)

int h5edit_read(hid_t loc, const char *name, h5edit_data *d)
{
    memset(d, 0, sizeof *d);
    d->type = -1;
    hid_t ds = H5Dopen2(loc, name, H5P_DEFAULT);
    hid_t ftype = ds < 0 ? -1 : H5Dget_type(ds), space = ds < 0 ? -1 : H5Dget_space(ds);
    int rc = -1;
    /* variable-length values would need HDF5 to free them: no writer here makes them */
    if (ftype >= 0 && space >= 0 && H5Tdetect_class(ftype, H5T_VLEN) == 0 &&
        H5Tis_variable_str(ftype) == 0 && (d->type = H5Tget_native_type(ftype, H5T_DIR_DEFAULT)) >= 0) {
        d->rank = H5Sget_simple_extent_ndims(space);
        H5Sget_simple_extent_dims(space, d->dims, NULL);
        d->count = (size_t)H5Sget_simple_extent_npoints(space);
        d->size = H5Tget_size(d->type);
        /* a dataset declared longer than any file here holds is edited no further */
        d->values = d->count <= READ_MAX / d->size ? calloc(d->count + 1, d->size) : NULL;
        rc = d->values && (!d->count || H5Dread(ds, d->type, H5S_ALL, H5S_ALL, H5P_DEFAULT,
                                               d->values) >= 0) ? 0 : -1;
    }
    if (space >= 0) H5Sclose(space);
    if (ftype >= 0) H5Tclose(ftype);
    if (ds >= 0) H5Dclose(ds);
    if (rc) h5edit_data_free(d);
    return rc;
}

void h5edit_data_free(h5edit_data *d)
{
    if (d->type >= 0) H5Tclose(d->type);
    free(d->values);
    memset(d, 0, sizeof *d);
    d->type = -1;
}

/* A chunked dataset of `dims` with an unlimited first axis and checksums,
 * as the project writes them (base_h5_create_dataset). */
static hid_t create(hid_t loc, const char *name, hid_t type, int rank, const hsize_t *dims)
{
    if (rank == 0) {
        hid_t space = H5Screate(H5S_SCALAR);
        hid_t ds = H5Dcreate2(loc, name, type, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
        H5Sclose(space);
        return ds;
    }
    hsize_t maxdims[H5S_MAX_RANK], chunk[H5S_MAX_RANK], bytes = H5Tget_size(type);
    for (int i = 0; i < rank; i++) {
        maxdims[i] = H5S_UNLIMITED;
        chunk[i] = dims[i] < 1 ? 1 : dims[i] > CHUNK_AXIS ? CHUNK_AXIS : dims[i];
        bytes *= chunk[i];
    }
    /* the largest axis halved until a chunk is at most CHUNK_BYTES */
    while (bytes > CHUNK_BYTES) {
        int big = 0;
        for (int i = 1; i < rank; i++)
            if (chunk[i] > chunk[big]) big = i;
        if (chunk[big] == 1) break;
        bytes = bytes / chunk[big] * ((chunk[big] + 1) / 2);
        chunk[big] = (chunk[big] + 1) / 2;
    }
    hid_t space = H5Screate_simple(rank, dims, maxdims), dcpl = H5Pcreate(H5P_DATASET_CREATE);
    hid_t ds = -1;
    if (space >= 0 && dcpl >= 0 && H5Pset_chunk(dcpl, rank, chunk) >= 0 &&
        H5Pset_fletcher32(dcpl) >= 0)
        ds = H5Dcreate2(loc, name, type, space, H5P_DEFAULT, dcpl, H5P_DEFAULT);
    if (dcpl >= 0) H5Pclose(dcpl);
    if (space >= 0) H5Sclose(space);
    return ds;
}

int h5edit_write(hid_t loc, const char *name, hid_t type, int rank, const hsize_t *dims,
                 hsize_t rows, const void *values)
{
    if (H5Lexists(loc, name, H5P_DEFAULT) > 0 && H5Ldelete(loc, name, H5P_DEFAULT) < 0) return -1;
    hid_t ds = create(loc, name, type, rank, dims);
    if (ds < 0) return -1;
    herr_t st = 0;
    if (values && rank == 0) {
        st = H5Dwrite(ds, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, values);
    } else if (values && rows) {
        hsize_t start[H5S_MAX_RANK] = {0}, block[H5S_MAX_RANK];
        memcpy(block, dims, (size_t)rank * sizeof *block);
        block[0] = rows < dims[0] ? rows : dims[0];
        hid_t file = H5Dget_space(ds), mem = H5Screate_simple(rank, block, NULL);
        st = H5Sselect_hyperslab(file, H5S_SELECT_SET, start, NULL, block, NULL);
        if (st >= 0) st = H5Dwrite(ds, type, mem, file, H5P_DEFAULT, values);
        H5Sclose(mem);
        H5Sclose(file);
    }
    if (H5Dclose(ds) < 0) st = -1;
    return st < 0 ? -1 : 0;
}

int h5edit_attribute(hid_t loc, const char *object, const char *name, hid_t type, hsize_t n,
                     const void *values)
{
    if (H5Aexists_by_name(loc, object, name, H5P_DEFAULT) > 0 &&
        H5Adelete_by_name(loc, object, name, H5P_DEFAULT) < 0)
        return -1;
    hid_t space = n ? H5Screate_simple(1, &n, NULL) : H5Screate(H5S_SCALAR);
    hid_t a = H5Acreate_by_name(loc, object, name, type, space, H5P_DEFAULT, H5P_DEFAULT,
                                H5P_DEFAULT);
    void *zeros = values ? NULL : calloc(n ? n : 1, H5Tget_size(type));
    herr_t st = a < 0 || (!values && !zeros) ? -1 : H5Awrite(a, type, values ? values : zeros);
    free(zeros);
    if (a >= 0 && H5Aclose(a) < 0) st = -1;
    H5Sclose(space);
    return st < 0 ? -1 : 0;
}

hid_t h5edit_string_type(size_t size)
{
    hid_t t = H5Tcopy(H5T_C_S1);
    H5Tset_size(t, size ? size : 1);
    return t;
}
