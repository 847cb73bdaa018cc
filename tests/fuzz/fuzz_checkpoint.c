/* The checkpoint reader (solver/checkpoint.c) and the restore that checks
 * its counts against the scene's grids (a run file's /checkpoint and the
 * scene it keeps), as filament run --resume and the sweep's continued runs
 * read them: the run is restored and stopped after its first step. */
#include "fil.h"
#include "fuzz.h"

#include <jansson.h>
#include <signal.h>
#include <stdlib.h>

/* The restored run's first step costs about M^2: the scenes of the seed
 * corpus are at draft (M = 100, 400 in contact). */
#define FINEST_M 1000

int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    (void)argc, (void)argv;
    fuzz_quiet(NULL);
    return 0;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    char *text = NULL, version[64];
    fil_checkpoint *ck = NULL;
    fil_error err = {0};
    if (fil_read_checkpoint(NULL, data, size, &text, version, &ck, &err)) return 0;
    json_t *root = json_loads(text, 0, NULL);
    fil_scene sc;
    if (root && fil_scene_from_json(root, &sc, &err) == FIL_OK &&
        fil_scene_finest_M(&sc) <= FINEST_M) {
        volatile sig_atomic_t stop = 1;
        fil_run_opts o = {.resume = ck, .stop = &stop};
        fil_result r;
        if (fil_run_with(&sc, &r, &o, &err) == FIL_OK) fil_result_free(&r);
    }
    json_decref(root);
    fil_checkpoint_free(ck);
    free(text);
    return 0;
}
