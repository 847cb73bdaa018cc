/* What the fuzz targets share (docs/fuzzing.md). Each target is one
 * libFuzzer entry point, LLVMFuzzerTestOneInput, given a file's bytes. */
#ifndef FUZZ_H
#define FUZZ_H

#include <stddef.h>
#include <stdint.h>

/* A path in a folder of this process's own under TMPDIR, removed at exit. */
const char *fuzz_path(const char *name);
/* The input as the file at `path`, for the readers that take a path. */
void fuzz_write(const char *path, const uint8_t *data, size_t size);
/* stdout and HDF5's and GSL's printers off, as the commands' callers see
 * only their statuses; `command` (or NULL) names the command whose verbs
 * the target calls, for their messages. */
void fuzz_quiet(const char *command);

#endif
