/* One run's record: fil_run, the classifier on the final shape, the
 * catalogue row; and the record as a flat byte image for the farm. */
#include "sweep.h"

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

void swp_record_free(swp_record *rec)
{
    /* every array is malloc'ed, the layout cat_run_free expects */
    cat_run_free(&rec->run);
    memset(rec, 0, sizeof *rec);
}

static double *copy(const double *src, size_t n)
{
    double *d = malloc(n * sizeof *d + 1);
    if (d && n) memcpy(d, src, n * sizeof *d);
    return d;
}

/* The row's parameters, from the validated scene and its JSON. */
static void fill_params(const swp_run *run, const fil_scene *sc, cat_row *row)
{
    snprintf(row->run_id, sizeof row->run_id, "%s", run->id);
    row->omega = sc->omega;
    row->force = fil_force_at(&sc->force, 0.0);
    row->delta = sc->delta;
    const json_t *shape = json_object_get(json_object_get(run->scene, "initial"), "shape");
    snprintf(row->shape, sizeof row->shape, "%s", json_string_value(shape));
    int moded = sc->initial.shape == FIL_SHAPE_SINE || sc->initial.shape == FIL_SHAPE_BEAM_MODE;
    row->mode = moded ? sc->initial.mode : 0;
    row->k = sc->initial.k;
    row->amplitude = sc->initial.amplitude;
    row->seed = sc->seed;
    row->kT = sc->kT;
    row->replica = sc->replica;
    snprintf(row->preset, sizeof row->preset, "%.15s", sc->preset);
    row->M = sc->M;
    snprintf(row->contact_force, sizeof row->contact_force, "%s",
             sc->contact_barrier ? "barrier" : "rule");
    row->contact_width = sc->contact_barrier ? sc->contact_width : NAN;
    row->contact_drag = sc->contact_barrier ? sc->contact_drag : NAN;
}

/* What a run has not reached until its result says otherwise. */
static void unreached(cat_row *row)
{
    row->energy_initial = row->energy_final = row->energy_bending = row->energy_capillary = NAN;
    row->t_final = row->max_stretch = row->t_rest = row->energy_rise_max = NAN;
    row->growth = NAN;
    row->unstable = -1;
}

static void set_failed(swp_record *rec, const char *why)
{
    snprintf(rec->run.row.status, sizeof rec->run.row.status, "%s",
             cat_status_name(CAT_STATUS_FAILED));
    snprintf(rec->reason, sizeof rec->reason, "%s", why);
}

void swp_record_failed(const swp_run *run, const char *why, swp_record *rec)
{
    memset(rec, 0, sizeof *rec);
    snprintf(rec->run.row.run_id, sizeof rec->run.row.run_id, "%s", run->id);
    unreached(&rec->run.row);
    rec->run.row.contact_width = NAN; /* no scene, no contact model */
    rec->run.row.contact_drag = NAN;
    set_failed(rec, why);
}

/* The final state, its traces and its class (none for a diverged run: the
 * last finite state is kept to look at, but it is not a shape of the model). */
static int fill_result(swp_record *rec, const fil_scene *sc, const fil_result *res)
{
    cat_run *r = &rec->run;
    cat_row *row = &r->row;
    snprintf(row->status, sizeof row->status, "%s", fil_status_name(res->status));
    snprintf(rec->reason, sizeof rec->reason, "%s", res->reason);
    row->energy_initial = res->energy_initial;
    row->energy_final = res->energy;
    row->energy_bending = res->energy_bending;
    row->energy_capillary = res->energy_capillary;
    row->t_final = res->t;
    row->steps = res->steps;
    row->wall_s = res->wall_s;
    row->max_stretch = res->max_stretch;
    row->t_rest = res->t_rest;
    row->probes = (int32_t)res->n_probes;
    row->escapes = (int32_t)res->n_escapes;
    row->energy_rises = res->energy_rises;
    row->energy_checked = res->energy_checked;
    row->energy_rise_max = res->energy_rise_max;
    row->newton_failures = res->newton_failures;
    row->growth = res->growth;
    row->unstable = (int32_t)res->unstable;
    row->saddles = (int32_t)res->n_saddles;

    const size_t n = res->M + 1;
    r->nenergy = res->n_trace;
    r->nsnap = res->n_snap;
    r->energy_time = copy(res->trace_t, res->n_trace);
    r->energy = copy(res->trace_energy, res->n_trace);
    r->snap_time = copy(res->snap_t, res->n_snap);
    r->snap_xy = copy(res->snap_xy, 2 * n * res->n_snap);
    r->x = malloc(n * sizeof *r->x);
    r->y = malloc(n * sizeof *r->y);
    if (!r->energy_time || !r->energy || !r->snap_time || !r->snap_xy || !r->x || !r->y)
        return SWP_ENOMEM;
    if (res->n_snap == 0) { /* nothing finite was ever recorded */
        r->n = r->nsnap = 0;
        return SWP_OK;
    }
    r->n = n;
    const double *last = res->snap_xy + 2 * n * (res->n_snap - 1);
    for (size_t i = 0; i < n; i++) {
        r->x[i] = last[2 * i];
        r->y[i] = last[2 * i + 1];
    }
    if (res->status == FIL_RUN_DIVERGED) return SWP_OK;
    cat_shape_opts opts;
    cat_shape_defaults(&opts, sc->epsilon);
    cat_shape shape;
    cat_error cerr = {0};
    int rc = cat_classify(r->x, r->y, n, &opts, &shape, &cerr);
    if (rc == CAT_ENOMEM) return SWP_ENOMEM;
    if (rc) {
        /* the run itself is fine: keep its status, say why it has no class */
        base_error_prefix(&cerr, cerr.code, "classifier");
        snprintf(rec->reason, sizeof rec->reason, "%s", cerr.msg);
        return SWP_OK;
    }
    cat_run_attach_shape(r, &shape); /* the record now owns curvature and bands */
    return SWP_OK;
}

int swp_checkpoint_load(const swp_run *run, const char *path, const void *image, size_t len,
                        fil_checkpoint **ck, fil_error *err)
{
    char *text = NULL, version[64];
    int rc = fil_read_checkpoint(path, image, len, &text, version, ck, err);
    if (!rc && strcmp(text, run->text)) {
        fil_checkpoint_free(*ck);
        *ck = NULL;
        rc = fil_error_set(err, FIL_EINVAL, "its checkpoint is of another scene");
    }
    free(text);
    return rc;
}

int swp_record_make(const swp_run *run, const swp_run_opts *opts, swp_record *rec, void **image,
                    size_t *image_len, swp_error *err)
{
    memset(rec, 0, sizeof *rec);
    *image = NULL;
    *image_len = 0;
    fil_scene sc;
    fil_error ferr = {0};
    /* the config validated this scene; parsing it again is cheap and keeps
     * swp_run free of solver structs */
    if (fil_scene_from_json(run->scene, &sc, &ferr)) {
        swp_record_failed(run, ferr.msg, rec);
        return SWP_OK;
    }
    fill_params(run, &sc, &rec->run.row);
    unreached(&rec->run.row);
    fil_run_opts ro = {.progress = opts->progress, .ctx = opts->ctx, .stop = opts->stop};
    fil_checkpoint *ck = NULL;
    if (opts->resume &&
        swp_checkpoint_load(run, NULL, opts->resume, opts->resume_len, &ck, &ferr)) {
        set_failed(rec, ferr.msg);
        return SWP_OK;
    }
    ro.resume = ck;
    fil_result res;
    int failed = fil_run_with(&sc, &res, &ro, &ferr);
    fil_checkpoint_free(ck);
    if (failed) {
        set_failed(rec, ferr.msg);
        return SWP_OK;
    }
    int rc;
    if (res.status == FIL_RUN_INTERRUPTED) {
        rc = fil_run_image(&sc, run->text, &res, image, image_len, &ferr);
        fil_result_free(&res);
        swp_record_free(rec);
        return rc ? swp_error_set(err, SWP_ENOMEM, "run %s: its checkpoint: %s", run->id, ferr.msg)
                  : SWP_OK;
    }
    rc = fill_result(rec, &sc, &res);
    fil_result_free(&res);
    if (rc) {
        swp_record_free(rec);
        return swp_error_set(err, SWP_ENOMEM, "run %s: out of memory for its record", run->id);
    }
    return SWP_OK;
}

/* ------------------------------------------------------- byte image */

/* Layout: header, then x, y, curvature (n each), bands, energy time and
 * value, snapshot times, snapshot positions, reason. Both ends are ranks of
 * one build on one kind of machine, so native layout is the format. */
struct image_header {
    uint64_t magic;
    cat_row row;
    uint64_t n, has_curvature, nbands, nenergy, nsnap, reason_len;
};

#define IMAGE_MAGIC 0x31646365723a7773u /* "sw:recd1" */

uint64_t swp_record_layout(void)
{
    char text[8192];
    size_t ncol, len = (size_t)snprintf(text, sizeof text, "%llx %zu %zu %zu",
                                        (unsigned long long)IMAGE_MAGIC,
                                        sizeof(struct image_header), sizeof(cat_row),
                                        sizeof(cat_band));
    const cat_column *col = cat_columns(&ncol);
    for (size_t i = 0; i < ncol && len < sizeof text; i++)
        len += (size_t)snprintf(text + len, sizeof text - len, " %s:%d:%zu:%zu", col[i].name,
                                (int)col[i].type, col[i].offset, col[i].size);
    char hex[17];
    swp_hash(text, hex);
    return strtoull(hex, NULL, 16);
}

/* A piece of the image: rows of `a` by `b` values of `unit` bytes at p. */
struct span {
    void *p;
    uint64_t a, b;
    size_t unit;
};

static size_t spans(const cat_run *r, int has_curvature, struct span s[8])
{
    const size_t d = sizeof(double);
    size_t k = 0;
    s[k++] = (struct span){r->x, r->n, 1, d};
    s[k++] = (struct span){r->y, r->n, 1, d};
    s[k++] = (struct span){r->curvature, has_curvature ? r->n : 0, 1, d};
    s[k++] = (struct span){r->bands, r->nbands, 1, sizeof(cat_band)};
    s[k++] = (struct span){r->energy_time, r->nenergy, 1, d};
    s[k++] = (struct span){r->energy, r->nenergy, 1, d};
    s[k++] = (struct span){r->snap_time, r->nsnap, 1, d};
    s[k++] = (struct span){r->snap_xy, r->nsnap, r->n, 2 * d};
    return k;
}

/* The image's length: the header, the spans and the reason; -1 when the
 * counts overflow what a length holds. */
static int image_length(const struct span *s, size_t ns, uint64_t reason_len, size_t *total)
{
    uint64_t t = sizeof(struct image_header) + reason_len;
    for (size_t k = 0; k < ns; k++) {
        if (s[k].b && s[k].a > UINT64_MAX / s[k].b) return -1;
        uint64_t n = s[k].a * s[k].b;
        if (n > (UINT64_MAX - t) / s[k].unit) return -1;
        t += n * s[k].unit;
    }
    if (t > SIZE_MAX) return -1;
    *total = (size_t)t;
    return 0;
}

int swp_record_pack(const swp_record *rec, char **buf, size_t *len, swp_error *err)
{
    const cat_run *r = &rec->run;
    struct image_header h;
    memset(&h, 0, sizeof h);
    h.magic = IMAGE_MAGIC;
    h.row = r->row;
    h.n = r->n;
    h.has_curvature = r->curvature != NULL;
    h.nbands = r->nbands;
    h.nenergy = r->nenergy;
    h.nsnap = r->nsnap;
    h.reason_len = strlen(rec->reason);
    struct span s[8];
    size_t ns = spans(r, (int)h.has_curvature, s), total = 0;
    char *b = image_length(s, ns, h.reason_len, &total) ? NULL : malloc(total);
    if (!b) return swp_error_set(err, SWP_ENOMEM, "run %s: out of memory packing its record",
                                 r->row.run_id);
    size_t at = 0;
    memcpy(b, &h, sizeof h);
    at += sizeof h;
    for (size_t k = 0; k < ns; k++) {
        size_t bytes = (size_t)(s[k].a * s[k].b) * s[k].unit;
        if (bytes) memcpy(b + at, s[k].p, bytes);
        at += bytes;
    }
    memcpy(b + at, rec->reason, h.reason_len);
    *buf = b;
    *len = total;
    return SWP_OK;
}

/* The arrays the header's counts need, after the counts were checked
 * against the image's length. */
static int allocate(cat_run *r, int has_curvature)
{
    r->x = malloc(r->n * sizeof(double) + 1);
    r->y = malloc(r->n * sizeof(double) + 1);
    r->curvature = has_curvature ? malloc(r->n * sizeof(double) + 1) : NULL;
    r->bands = malloc(r->nbands * sizeof(cat_band) + 1);
    r->energy_time = malloc(r->nenergy * sizeof(double) + 1);
    r->energy = malloc(r->nenergy * sizeof(double) + 1);
    r->snap_time = malloc(r->nsnap * sizeof(double) + 1);
    r->snap_xy = malloc(2 * r->nsnap * r->n * sizeof(double) + 1);
    return !r->x || !r->y || (has_curvature && !r->curvature) || !r->bands || !r->energy_time ||
           !r->energy || !r->snap_time || !r->snap_xy;
}

int swp_record_unpack(const char *buf, size_t len, swp_record *rec, swp_error *err)
{
    memset(rec, 0, sizeof *rec);
    struct image_header h;
    if (len < sizeof h) return swp_error_set(err, SWP_EFAIL, "record image: %zu bytes, too short", len);
    memcpy(&h, buf, sizeof h);
    if (h.magic != IMAGE_MAGIC || h.has_curvature > 1 || h.reason_len >= sizeof rec->reason)
        return swp_error_set(err, SWP_EFAIL, "record image: bad header");
    cat_error cerr = {0};
    if (cat_row_check(&h.row, &cerr))
        return swp_error_set(err, SWP_EFAIL, "record image: %s", cerr.msg);
    cat_run *r = &rec->run;
    r->row = h.row;
    r->n = h.n;
    r->nbands = h.nbands;
    r->nenergy = h.nenergy;
    r->nsnap = h.nsnap;
    struct span s[8];
    size_t ns = spans(r, (int)h.has_curvature, s), total = 0;
    /* the counts must add up to the image's length before they size anything */
    if (image_length(s, ns, h.reason_len, &total) || total != len) {
        memset(rec, 0, sizeof *rec);
        return swp_error_set(err, SWP_EFAIL, "record image: %zu bytes, not what its header's "
                             "counts take", len);
    }
    if (allocate(r, (int)h.has_curvature)) {
        swp_record_free(rec);
        return swp_error_set(err, SWP_ENOMEM, "record image: out of memory");
    }
    ns = spans(r, (int)h.has_curvature, s);
    size_t at = sizeof h;
    for (size_t k = 0; k < ns; k++) {
        size_t bytes = (size_t)(s[k].a * s[k].b) * s[k].unit;
        if (bytes) memcpy(s[k].p, buf + at, bytes);
        at += bytes;
    }
    memcpy(rec->reason, buf + at, h.reason_len);
    rec->reason[h.reason_len] = '\0';
    return SWP_OK;
}
