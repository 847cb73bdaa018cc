/* The scene reader (solver/scene.c): a scene file's JSON, as filament run
 * reads SCENE.json and the scene a run file keeps. */
#include "fil.h"
#include "fuzz.h"

#include <jansson.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    json_t *root = json_loadb((const char *)data, size, JSON_REJECT_DUPLICATES, NULL);
    fil_scene sc;
    fil_error err = {0};
    if (root) fil_scene_from_json(root, &sc, &err);
    json_decref(root);
    return 0;
}
