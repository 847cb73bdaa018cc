/* A sweep's log of records (sweep/store.c), as the sweep reads it when it
 * starts again: the store of tests/fuzz/part/config.json opened with the
 * input as its records.log, and the catalogue built from it. Byte
 * mutations suit it: the log is the records' frames end to end. */
#include "fuzz.h"
#include "sweep.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static swp_config cfg;
static char part[8192], catalogue[8192];

/* The config, its output moved into this process's folder. */
int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    (void)argc, (void)argv;
    fuzz_quiet(NULL);
    const char *name = getenv("FUZZ_PART_CONFIG");
    json_t *root = json_load_file(name ? name : "tests/fuzz/part/config.json", 0, NULL);
    snprintf(catalogue, sizeof catalogue, "%s", fuzz_path("cat.h5"));
    json_object_set_new(root, "output", json_string(catalogue));
    char *text = json_dumps(root, JSON_SORT_KEYS);
    swp_error err = {0};
    if (!text || swp_config_parse(text, "config.json", &cfg, &err)) {
        fprintf(stderr, "fuzz_part: %s\n", err.msg);
        abort();
    }
    free(text);
    json_decref(root);
    snprintf(part, sizeof part, "%s.parts/records.log", catalogue);
    /* the parts' folder and its stamp, as a sweep that ran leaves them */
    swp_store *st;
    if (swp_store_open(&cfg, 0, &st, &err)) {
        fprintf(stderr, "fuzz_part: %s\n", err.msg);
        abort();
    }
    swp_store_close(st);
    return 0;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    /* each input alone: no catalogue left by the one before to adopt */
    remove(catalogue);
    fuzz_write(part, data, size);
    swp_store *st;
    swp_error err = {0};
    if (swp_store_open(&cfg, 0, &st, &err) == SWP_OK) {
        swp_summary sum;
        swp_store_build(st, &sum, NULL, NULL, &err);
        swp_store_close(st);
    }
    return 0;
}
