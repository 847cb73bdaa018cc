/* Sweep configs (docs/sweep.md): strict parsing, expansion of the grid into
 * the cartesian product of its value lists, explicit runs merged onto the
 * base, per-run limits, and validation of every scene before anything runs. */
#include "sweep.h"

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* A bound on the product, so a typo such as count 1e9 fails fast instead of
 * exhausting memory. */
#define MAX_RUNS 1000000
/* The catalogue keeps the config in an attribute (docs/catalogue.md). */
#define MAX_TEXT 60000
#define CANON (JSON_SORT_KEYS | JSON_COMPACT | JSON_REAL_PRECISION(17))

void swp_hash(const char *text, char out[17])
{
    uint64_t h = 0xcbf29ce484222325u;
    for (const unsigned char *p = (const unsigned char *)text; *p; p++) {
        h ^= *p;
        h *= 0x100000001b3u;
    }
    snprintf(out, 17, "%016llx", (unsigned long long)h);
}

/* ------------------------------------------------------- value lists */

/* One grid axis: its dotted path and the values it takes. */
struct axis {
    const char *path;
    json_t *values; /* array, owned */
};

static int range_number(const json_t *r, const char *path, const char *key, double *out,
                        swp_error *err)
{
    json_t *v = json_object_get(r, key);
    if (!v) return swp_error_set(err, SWP_EINVAL, "%s.%s: missing (required)", path, key);
    char text[BASE_DESCRIBE_MAX];
    base_json_describe(v, text);
    if (!json_is_number(v) || !isfinite(json_number_value(v)))
        return swp_error_set(err, SWP_EINVAL, "%s.%s: %s is not a number", path, key, text);
    *out = json_number_value(v);
    return SWP_OK;
}

/* {"from", "to", "count"[, "log"]}: count values from `from` to `to`, both
 * included, evenly spaced (geometrically with log). Integer ends with an
 * integer step give integers, so a range can drive "seed" or "initial.mode". */
static int expand_range(const json_t *r, const char *path, json_t **out, swp_error *err)
{
    static const char *const keys[] = {"from", "to", "count", "log", NULL};
    int rc = base_json_keys(r, path, keys, err);
    double from = 0, to = 0;
    if (!rc) rc = range_number(r, path, "from", &from, err);
    if (!rc) rc = range_number(r, path, "to", &to, err);
    if (rc) return rc;
    json_t *c = json_object_get(r, "count"), *lg = json_object_get(r, "log");
    char text[BASE_DESCRIBE_MAX];
    if (!c) return swp_error_set(err, SWP_EINVAL, "%s.count: missing (required)", path);
    base_json_describe(c, text);
    if (!json_is_integer(c) || json_integer_value(c) < 1 || json_integer_value(c) > MAX_RUNS)
        return swp_error_set(err, SWP_EINVAL, "%s.count: %s is not an integer in [1, %d]", path,
                             text, MAX_RUNS);
    if (lg && !json_is_boolean(lg))
        return swp_error_set(err, SWP_EINVAL, "%s.log: not true or false", path);
    long count = (long)json_integer_value(c);
    int log_scale = lg && json_is_true(lg);
    if (count == 1 && from != to)
        return swp_error_set(err, SWP_EINVAL, "%s.count: 1 needs from == to (from %g, to %g)",
                             path, from, to);
    if (log_scale && !(from > 0 && to > 0))
        return swp_error_set(err, SWP_EINVAL, "%s.log: needs from > 0 and to > 0 (from %g, to %g)",
                             path, from, to);
    const json_t *jf = json_object_get(r, "from"), *jt = json_object_get(r, "to");
    json_int_t a = json_integer_value(jf), step = 0;
    int integers = !log_scale && json_is_integer(jf) && json_is_integer(jt);
    if (integers && count > 1) {
        json_int_t span = json_integer_value(jt) - a;
        integers = span % (count - 1) == 0;
        step = span / (count - 1);
    }
    json_t *list = json_array();
    for (long i = 0; list && i < count; i++) {
        double f = count > 1 ? (double)i / (double)(count - 1) : 0.0;
        double v = log_scale ? from * pow(to / from, f) : from + f * (to - from);
        if (i == count - 1) v = to; /* the end is exact, whatever the rounding */
        json_t *x = integers ? json_integer(a + step * i) : json_real(v);
        if (!x || json_array_append_new(list, x)) {
            json_decref(list);
            list = NULL;
        }
    }
    if (!list) return swp_error_set(err, SWP_ENOMEM, "%s: out of memory", path);
    *out = list;
    return SWP_OK;
}

static int axis_values(const json_t *v, const char *path, json_t **out, swp_error *err)
{
    if (json_is_array(v)) {
        if (json_array_size(v) == 0)
            return swp_error_set(err, SWP_EINVAL, "%s: empty list (give at least one value)", path);
        *out = json_deep_copy(v);
        return *out ? SWP_OK : swp_error_set(err, SWP_ENOMEM, "%s: out of memory", path);
    }
    if (json_is_object(v)) return expand_range(v, path, out, err);
    char text[BASE_DESCRIBE_MAX];
    base_json_describe(v, text);
    return swp_error_set(err, SWP_EINVAL,
                         "%s: %s is neither a list of values nor a range {\"from\", \"to\", \"count\"}",
                         path, text);
}

/* ----------------------------------------------------- scene editing */

/* Sets the field at dotted `path` of `scene` to a copy of `value`, creating
 * missing objects on the way. */
static int set_path(json_t *scene, const char *path, const json_t *value, swp_error *err)
{
    char buf[256];
    snprintf(buf, sizeof buf, "%s", path);
    json_t *obj = scene;
    char *seg = buf;
    for (char *dot; (dot = strchr(seg, '.')); seg = dot + 1) {
        *dot = '\0';
        json_t *next = json_object_get(obj, seg);
        if (!next) {
            next = json_object();
            if (!next || json_object_set_new(obj, seg, next))
                return swp_error_set(err, SWP_ENOMEM, "grid.%s: out of memory", path);
        } else if (!json_is_object(next)) {
            return swp_error_set(err, SWP_EINVAL, "grid.%s: base.%s is not an object", path, buf);
        }
        obj = next;
    }
    if (json_object_set_new(obj, seg, json_deep_copy(value)))
        return swp_error_set(err, SWP_ENOMEM, "grid.%s: out of memory", path);
    return SWP_OK;
}

static int check_path(const char *path, swp_error *err)
{
    size_t n = strlen(path);
    if (n == 0 || n >= 256 || path[0] == '.' || path[n - 1] == '.' || strstr(path, ".."))
        return swp_error_set(err, SWP_EINVAL, "grid.\"%.80s\": not a dotted field path such as initial.mode",
                             path);
    return SWP_OK;
}

/* JSON merge patch (RFC 7386): objects merge key by key, null deletes a key,
 * anything else replaces. Returns the new target (the old one is consumed). */
static json_t *merge_patch(json_t *target, const json_t *patch)
{
    if (!json_is_object(patch)) {
        json_decref(target);
        return json_deep_copy(patch);
    }
    if (!json_is_object(target)) {
        json_decref(target);
        target = json_object();
    }
    const char *key;
    json_t *v;
    json_object_foreach((json_t *)patch, key, v) {
        if (json_is_null(v)) {
            json_object_del(target, key);
            continue;
        }
        json_t *old = json_object_get(target, key);
        json_t *merged = merge_patch(old ? json_incref(old) : NULL, v);
        if (!merged || json_object_set_new(target, key, merged)) {
            json_decref(target);
            return NULL;
        }
    }
    return target;
}

/* The sweep's limits fill the limits a scene does not set itself. */
static int apply_limits(json_t *scene, const json_t *limits)
{
    if (!limits) return 0;
    json_t *own = json_object_get(scene, "limits");
    if (!own) return json_object_set_new(scene, "limits", json_deep_copy(limits));
    if (!json_is_object(own)) return 0; /* the scene parser names it */
    const char *key;
    json_t *v;
    json_object_foreach((json_t *)limits, key, v)
        if (!json_object_get(own, key) && json_object_set(own, key, v)) return -1;
    return 0;
}

/* The sweep's limits are a scene's limits object: the scene parser checks them. */
static int check_limits(const json_t *lim, swp_error *err)
{
    fil_scene sc;
    fil_scene_defaults(&sc);
    return fil_scene_limits(lim, &sc, err);
}

/* ------------------------------------------------------------ runs */

void swp_config_free(swp_config *cfg)
{
    for (size_t i = 0; cfg->runs && i < cfg->n; i++) {
        json_decref(cfg->runs[i].scene);
        free(cfg->runs[i].text);
    }
    free(cfg->runs);
    free(cfg->raw);
    free(cfg->text);
    memset(cfg, 0, sizeof *cfg);
}

/* Validates scene i, fills its canonical text, id and expected cost. */
static int finish_run(swp_config *cfg, size_t i, const json_t *limits, swp_error *err)
{
    swp_run *r = &cfg->runs[i];
    if (apply_limits(r->scene, limits))
        return swp_error_set(err, SWP_ENOMEM, "run %zu: out of memory", i);
    fil_scene sc;
    fil_error ferr = {0};
    if (fil_scene_from_json(r->scene, &sc, &ferr))
        return swp_error_set(err, SWP_EINVAL, "run %zu (%s): %s", i, r->label, ferr.msg);
    r->text = json_dumps(r->scene, CANON);
    if (!r->text) return swp_error_set(err, SWP_ENOMEM, "run %zu: out of memory", i);
    swp_hash(r->text, r->id);
    double steps = ceil(sc.t_end / sc.dt);
    if (sc.max_steps > 0 && (double)sc.max_steps < steps) steps = (double)sc.max_steps;
    r->cost = steps * (sc.M + 1.0) * (sc.M + 1.0) * (1.0 + pow(sc.omega / 500.0, 1.5));
    r->t_end = sc.t_end;
    r->omega = sc.omega;
    r->M = sc.M;
    r->force = 0;
    for (int k = 0; k < sc.force.n; k++)
        if (fabs(sc.force.force[k]) > r->force) r->force = fabs(sc.force.force[k]);
    double omega_c;
    if (fil_linear_omega_c(r->force, &omega_c, &ferr))
        return swp_error_set(err, SWP_EINVAL, "run %zu (%s): %s", i, r->label, ferr.msg);
    r->unstable = sc.omega > omega_c;
    r->hairpin = sc.initial.shape == FIL_SHAPE_HAIRPIN;
    return SWP_OK;
}

/* The catalogue keys runs by id: two equal scenes would be one run. */
struct keyed {
    const char *text;
    size_t i;
};

static int by_text(const void *a, const void *b)
{
    const struct keyed *x = a, *y = b;
    int c = strcmp(x->text, y->text);
    return c ? c : (x->i > y->i) - (x->i < y->i);
}

static int check_unique(const swp_config *cfg, swp_error *err)
{
    struct keyed *k = malloc(cfg->n * sizeof *k);
    if (!k) return swp_error_set(err, SWP_ENOMEM, "out of memory");
    for (size_t i = 0; i < cfg->n; i++) k[i] = (struct keyed){cfg->runs[i].text, i};
    qsort(k, cfg->n, sizeof *k, by_text);
    int rc = SWP_OK;
    for (size_t j = 1; !rc && j < cfg->n; j++)
        if (!strcmp(k[j - 1].text, k[j].text))
            rc = swp_error_set(err, SWP_EINVAL, "run %zu (%s): the same scene as run %zu (%s)",
                               k[j].i, cfg->runs[k[j].i].label, k[j - 1].i,
                               cfg->runs[k[j - 1].i].label);
    free(k);
    return rc;
}

static int expand_grid(swp_config *cfg, const json_t *base, const struct axis *ax, size_t nax,
                       size_t count, swp_error *err)
{
    for (size_t i = 0; i < count; i++) {
        swp_run *r = &cfg->runs[cfg->n];
        r->scene = json_deep_copy(base);
        cfg->n++;
        if (!r->scene) return swp_error_set(err, SWP_ENOMEM, "out of memory");
        /* mixed radix, the first axis varying slowest as in nested loops */
        size_t rest = i, stride = count, len = 0;
        for (size_t a = 0; a < nax; a++) {
            stride /= json_array_size(ax[a].values);
            const json_t *v = json_array_get(ax[a].values, rest / stride);
            rest %= stride;
            int rc = set_path(r->scene, ax[a].path, v, err);
            if (rc) return rc;
            char text[BASE_DESCRIBE_MAX];
            base_json_describe(v, text);
            if (len < sizeof r->label)
                len += (size_t)snprintf(r->label + len, sizeof r->label - len, "%s%s=%s",
                                        a ? " " : "", ax[a].path, text);
        }
        if (nax == 0) snprintf(r->label, sizeof r->label, "base");
    }
    return SWP_OK;
}

static int parse_root(const json_t *root, swp_config *cfg, swp_error *err)
{
    static const char *const keys[] = {"base",    "grid",         "runs", "output", "limits",
                                       "comment", "summary_only", "final_only", NULL};
    if (!json_is_object(root)) return swp_error_set(err, SWP_EINVAL, "config: not a JSON object");
    int rc = base_json_keys(root, "", keys, err);
    if (rc) return rc;
    const json_t *base = json_object_get(root, "base"), *grid = json_object_get(root, "grid"),
                 *runs = json_object_get(root, "runs"), *out = json_object_get(root, "output"),
                 *limits = json_object_get(root, "limits");
    if (!base) return swp_error_set(err, SWP_EINVAL, "base: missing (required: a scene)");
    if (!json_is_object(base)) return swp_error_set(err, SWP_EINVAL, "base: not an object (a scene)");
    if (grid && !json_is_object(grid)) return swp_error_set(err, SWP_EINVAL, "grid: not an object");
    if (runs && !json_is_array(runs))
        return swp_error_set(err, SWP_EINVAL, "runs: not a list of scene objects");
    if (!out) return swp_error_set(err, SWP_EINVAL, "output: missing (required: the catalogue's path)");
    if (!json_is_string(out) || !*json_string_value(out))
        return swp_error_set(err, SWP_EINVAL, "output: not a non-empty string");
    if (strlen(json_string_value(out)) >= sizeof cfg->output - 16)
        return swp_error_set(err, SWP_EINVAL, "output: longer than %zu characters",
                             sizeof cfg->output - 17);
    snprintf(cfg->output, sizeof cfg->output, "%s", json_string_value(out));
    if (limits && (rc = check_limits(limits, err))) return rc;
    const json_t *summary = json_object_get(root, "summary_only");
    if (summary && !json_is_boolean(summary))
        return swp_error_set(err, SWP_EINVAL, "summary_only: not true or false");
    cfg->summary_only = json_is_true(summary);
    const json_t *final = json_object_get(root, "final_only");
    if (final && !json_is_boolean(final))
        return swp_error_set(err, SWP_EINVAL, "final_only: not true or false");
    cfg->final_only = json_is_true(final);
    if (cfg->summary_only && cfg->final_only)
        return swp_error_set(err, SWP_EINVAL,
                             "final_only: summary_only drops the final shapes too (set one)");

    /* no grid and no runs: the base alone; runs without a grid: the runs alone */
    size_t nax = grid ? json_object_size(grid) : 0, count = grid || !runs ? 1 : 0;
    struct axis *ax = calloc(nax + 1, sizeof *ax);
    if (!ax) return swp_error_set(err, SWP_ENOMEM, "out of memory");
    size_t a = 0;
    const char *key;
    json_t *v;
    if (grid) json_object_foreach((json_t *)grid, key, v) {
        char path[300];
        snprintf(path, sizeof path, "grid.%s", key);
        ax[a].path = key;
        if ((rc = check_path(key, err)) || (rc = axis_values(v, path, &ax[a].values, err))) break;
        size_t m = json_array_size(ax[a].values);
        a++;
        if (count > MAX_RUNS / m) {
            rc = swp_error_set(err, SWP_EINVAL, "grid: more than %d runs", MAX_RUNS);
            break;
        }
        count *= m;
    }
    size_t nruns = runs ? json_array_size(runs) : 0;
    if (!rc && count + nruns > MAX_RUNS)
        rc = swp_error_set(err, SWP_EINVAL, "runs: more than %d runs in all", MAX_RUNS);
    if (!rc && count + nruns == 0) rc = swp_error_set(err, SWP_EINVAL, "runs: empty (nothing to run)");
    if (!rc && !(cfg->runs = calloc(count + nruns, sizeof *cfg->runs)))
        rc = swp_error_set(err, SWP_ENOMEM, "out of memory");
    if (!rc) rc = expand_grid(cfg, base, ax, nax, count, err);
    for (size_t i = 0; !rc && i < nruns; i++) {
        const json_t *patch = json_array_get(runs, i);
        if (!json_is_object(patch)) {
            rc = swp_error_set(err, SWP_EINVAL, "runs[%zu]: not an object", i);
            break;
        }
        swp_run *r = &cfg->runs[cfg->n++];
        snprintf(r->label, sizeof r->label, "runs[%zu]", i);
        if (!(r->scene = merge_patch(json_deep_copy(base), patch)))
            rc = swp_error_set(err, SWP_ENOMEM, "out of memory");
    }
    for (size_t i = 0; !rc && i < cfg->n; i++) rc = finish_run(cfg, i, limits, err);
    if (!rc) rc = check_unique(cfg, err);
    for (size_t i = 0; i < a; i++) json_decref(ax[i].values);
    free(ax);
    return rc;
}

/* Sorted keys, no "output": the output path names where the catalogue goes,
 * not what is in it. */
static char *identity(json_t *root)
{
    json_object_del(root, "output");
    return json_dumps(root, CANON);
}

char *swp_config_identity(const char *text)
{
    json_t *root = json_loads(text, JSON_REJECT_DUPLICATES, NULL);
    char *id = json_is_object(root) ? identity(root) : NULL;
    json_decref(root);
    return id;
}

int swp_config_parse(const char *text, const char *name, swp_config *cfg, swp_error *err)
{
    memset(cfg, 0, sizeof *cfg);
    if (strlen(text) > MAX_TEXT)
        return swp_error_set(err, SWP_EINVAL, "%s: %zu bytes, the catalogue keeps at most %d",
                             name, strlen(text), MAX_TEXT);
    json_error_t jerr;
    json_t *root = json_loads(text, JSON_REJECT_DUPLICATES, &jerr);
    if (!root)
        return swp_error_set(err, SWP_EINVAL, "%s:%d:%d: %s", name, jerr.line, jerr.column,
                             jerr.text);
    int rc = parse_root(root, cfg, err);
    if (!rc && (!(cfg->text = identity(root)) || !(cfg->raw = strdup(text))))
        rc = swp_error_set(err, SWP_ENOMEM, "out of memory");
    json_decref(root);
    if (rc) swp_config_free(cfg);
    return rc;
}
