/* What the run files (solver/h5md.c, checkpoint.c) and the catalogue
 * (analysis/store.c) share of HDF5: the checksummed dataset, string
 * attributes through H5LT, and HDF5's error printer kept quiet for one call
 * and given back. */
#include "base.h"

#include <hdf5.h>
#include <hdf5_hl.h>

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

int64_t base_h5_create_dataset(int64_t loc, const char *name, int64_t file_type, int rank,
                               const unsigned long long *dims, unsigned long long chunk0)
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
    if (space >= 0 && dcpl >= 0 && H5Pset_chunk(dcpl, rank, chunk) >= 0 &&
        H5Pset_fletcher32(dcpl) >= 0)
        ds = H5Dcreate2(loc, name, file_type, space, H5P_DEFAULT, dcpl, H5P_DEFAULT);
    if (dcpl >= 0) H5Pclose(dcpl);
    if (space >= 0) H5Sclose(space);
    return ds;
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
