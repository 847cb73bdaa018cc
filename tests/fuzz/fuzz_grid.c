/* The sweep config reader (sweep/config.c): the grid's expansion and every
 * scene of it, as sweep reads CONFIG.json. */
#include "fuzz.h"
#include "sweep.h"

#include <stdlib.h>
#include <string.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    char *text = malloc(size + 1);
    if (!text) return 0;
    memcpy(text, data, size);
    text[size] = '\0';
    swp_config cfg;
    swp_error err = {0};
    if (swp_config_parse(text, "grid.json", &cfg, &err) == SWP_OK) swp_config_free(&cfg);
    free(text);
    return 0;
}
