/* The readers of a run file (or of a CSV of positions): fil_read_positions
 * as an initial shape and as catalogue classify reads it, every snapshot
 * with the run's parameters (catalogue classify --all, in this process),
 * and fil_read_frames as filament movie reads it. */
#include "cat_cli.h"
#include "fil_internal.h"
#include "fil_positions.h"
#include "fuzz.h"

int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    (void)argc, (void)argv;
    fuzz_quiet("catalogue");
    return 0;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fil_initial init = {.shape = FIL_SHAPE_FILE};
    const char *path = fuzz_path("run.h5");
    snprintf(init.path, sizeof init.path, "%s", path);
    fuzz_write(path, data, size);
    fil_error err = {0};
    double x[101], y[101];
    fil_initial_shape(&init, 1, 100, x, y, &err);
    fil_frames f;
    if (fil_read_frames(path, &f, &err) == FIL_OK) fil_frames_free(&f);
    char *argv[] = {"classify", init.path, "--all", NULL};
    cli_classify(3, argv);
    return 0;
}
