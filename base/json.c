/* Strict JSON objects: the key check and the short text of a value that the
 * scene parser (solver/scene.c) and the sweep config (sweep/config.c) share. */
#include "base.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

int base_json_keys(const json_t *obj, const char *path, const char *const *allowed,
                   base_error *err)
{
    const char *key;
    json_t *v;
    json_object_foreach((json_t *)obj, key, v) {
        const char *const *a = allowed;
        while (*a && strcmp(key, *a)) a++;
        if (!*a)
            return base_error_set(err, BASE_EINVAL, "%s%s%s: unknown field", path,
                                  *path ? "." : "", key);
    }
    return BASE_OK;
}

void base_json_describe(const json_t *v, char buf[BASE_DESCRIBE_MAX])
{
    char *text = json_dumps(v, JSON_ENCODE_ANY | JSON_COMPACT | JSON_REAL_PRECISION(12));
    snprintf(buf, BASE_DESCRIBE_MAX, "%.60s", text ? text : "?");
    free(text);
}
