/* The HDF5 catalogue: round trip, append, interrupted appends, h5dump,
 * damaged and foreign files, --where filters, two catalogues paired by
 * cat_diff_rows, and the query, stats, show, export, diff and classify
 * commands, including the examples of docs/catalogue.md. */
#define _GNU_SOURCE /* memmem */
#include "cat.h"
#include "testutil.h"

#include <check.h>
#include <hdf5.h>
#include <hdf5_hl.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#define NRUNS 6

/* Run i of a small fake sweep: omega 1000 * (i + 1), force 0 or 100, the
 * final shape the archetype of class i % 8, classified for real; runs 0-2
 * stable, 3 at an unprobed rest, 4 still evolving, 5 diverged; the odd ones
 * under the barrier of width 0.5, i energy rises in 1000 + i intervals and
 * 2 i Newton failures. */
typedef struct fake {
    cat_run run;
    cat_shape shape;
    double t[5], e[5], st[2], *sxy;
} fake;

static void fake_run(int i, fake *f)
{
    static const enum cat_class shapes[] = {CAT_ACCORDION, CAT_RACQUET, CAT_LOOP, CAT_NEEDLE,
                                            CAT_ACCORDION, CAT_WAVY,    CAT_STRAIGHT, CAT_ARC};
    memset(f, 0, sizeof *f);
    cat_row *r = &f->run.row;
    snprintf(r->run_id, sizeof r->run_id, "%016llx", 0xabc0000000000000ull + (unsigned)i);
    r->omega = 1000.0 * (i + 1);
    r->force = i % 2 ? 100 : 0;
    r->delta = 0.01;
    snprintf(r->shape, sizeof r->shape, "sine");
    r->mode = i + 1;
    r->k = 3.14159 * (i + 1);
    r->amplitude = 0.05;
    r->seed = 1234567890123ll + i;
    snprintf(r->preset, sizeof r->preset, "draft");
    r->M = 200;
    static const char *const status[] = {"stable", "stable",   "stable",
                                         "rest",   "evolving", "diverged"};
    snprintf(r->status, sizeof r->status, "%s", status[i % 6]);
    r->energy_initial = -10.0 * i;
    r->energy_final = i == 5 ? NAN : -100.0 * (i + 1);
    r->energy_bending = 5;
    r->energy_capillary = -105;
    r->t_final = 1e-4 * (i + 1);
    r->steps = 10000 + i;
    r->wall_s = 1.5;
    r->max_stretch = 1e-3;
    r->t_rest = i < 4 ? 0.5 * r->t_final : NAN;
    r->probes = i < 3 ? i + 1 : i == 4 ? 2 : 0;
    r->escapes = i < 3 ? i : i == 4 ? 2 : 0;
    /* the odd runs under the barrier */
    snprintf(r->contact_force, sizeof r->contact_force, "%s", i % 2 ? "barrier" : "rule");
    r->contact_width = i % 2 ? 0.5 : NAN;
    r->contact_drag = i % 2 ? 0.25 * i : NAN;
    r->energy_rises = i;
    r->energy_checked = 1000 + i;
    r->energy_rise_max = 1e-6 * i;
    r->newton_failures = 2 * i;
    size_t n = 150 + 10 * (size_t)i;
    ck_assert_int_eq(cat_archetype(shapes[i % 8], n, &f->run.x, &f->run.y, NULL), CAT_OK);
    f->run.n = n;
    ck_assert_int_eq(cat_classify(f->run.x, f->run.y, n, NULL, &f->shape, NULL), CAT_OK);
    cat_run_attach_shape(&f->run, &f->shape);
    for (int k = 0; k < 5; k++) {
        f->t[k] = 1e-5 * k;
        f->e[k] = -10.0 * k * (i + 1);
    }
    f->run.nenergy = 5;
    f->run.energy_time = f->t;
    f->run.energy = f->e;
    f->st[0] = 0;
    f->st[1] = r->t_final;
    f->sxy = malloc(2 * 2 * n * sizeof *f->sxy);
    for (size_t k = 0; k < 2 * n; k++) {
        f->sxy[2 * k] = k < n ? (double)k / (double)(n - 1) : f->run.x[k - n];
        f->sxy[2 * k + 1] = k < n ? 0 : f->run.y[k - n];
    }
    f->run.nsnap = 2;
    f->run.snap_time = f->st;
    f->run.snap_xy = f->sxy;
}

static void fake_free(fake *f)
{
    free(f->run.x);
    free(f->run.y);
    free(f->sxy);
    cat_shape_free(&f->shape);
}

static const char config_text[] = "{\"omega\": [1000, 2000], \"force\": [0, 100]}";

/* The NRUNS fake runs into a new catalogue at path, created with flags. */
static void write_catalogue(const char *path, unsigned flags)
{
    cat_catalogue *cat;
    cat_error err = {0};
    ck_assert_msg(cat_create(path, "v-test", config_text, flags, &cat, &err) == CAT_OK, "%s",
                  err.msg);
    for (int i = 0; i < NRUNS; i++) {
        fake f;
        fake_run(i, &f);
        ck_assert_msg(cat_append(cat, &f.run, &err) == CAT_OK, "%s", err.msg);
        fake_free(&f);
    }
    ck_assert_int_eq(cat_close(cat, &err), CAT_OK);
}

/* A catalogue of NRUNS fake runs in a fresh directory; the path is malloc'ed. */
static char *make_catalogue(char **dir_out)
{
    char *dir = tu_tmpdir(), *path = malloc(4096);
    snprintf(path, 4096, "%s/cat.h5", dir);
    write_catalogue(path, 0);
    if (dir_out) *dir_out = dir;
    else free(dir);
    return path;
}

static int count_lines(const char *s)
{
    int n = 0;
    for (; *s; s++) n += *s == '\n';
    return n;
}

/* Runs `catalogue ARGS`; returns the exit code, fills out and err. */
static int catalogue(const char *args, char **out, char **err)
{
    char cmd[16384];
    snprintf(cmd, sizeof cmd, "%s %s", tu_bin("catalogue"), args);
    return tu_run(cmd, out, err);
}

/* ------------------------------------------------------------ library */

/* A summary-only catalogue keeps every row and no array, a final-only one
 * every row and its final shape, curvature and bands, no trace and no
 * snapshot; each says so. */
START_TEST(test_summary_only)
{
    char *dir = tu_tmpdir(), path[4200];
    cat_catalogue *cat;
    cat_error err = {0};
    snprintf(path, sizeof path, "%s/both.h5", dir);
    ck_assert_int_eq(cat_create(path, "v-test", config_text, CAT_SUMMARY_ONLY | CAT_FINAL_ONLY,
                                &cat, &err),
                     CAT_EINVAL);
    for (int final = 0; final < 2; final++) {
        snprintf(path, sizeof path, "%s/%s.h5", dir, final ? "final" : "summary");
        write_catalogue(path, final ? CAT_FINAL_ONLY : CAT_SUMMARY_ONLY);
        ck_assert_msg(cat_open(path, 0, &cat, &err) == CAT_OK, "%s", err.msg);
        ck_assert_int_eq(cat_summary_only(cat), !final);
        ck_assert_int_eq(cat_final_only(cat), final);
        ck_assert_int_eq(cat_count(cat), NRUNS);
        cat_run r;
        ck_assert_int_eq(cat_read_run(cat, "abc0000000000002", &r, &err), CAT_OK);
        ck_assert_double_eq(r.row.omega, 3000);
        ck_assert(r.nenergy == 0 && r.nsnap == 0);
        if (final) {
            fake f;
            fake_run(2, &f);
            ck_assert(r.n == f.run.n && r.nbands == f.run.nbands && r.curvature);
            ck_assert_mem_eq(r.x, f.run.x, r.n * sizeof *r.x);
            ck_assert_mem_eq(r.curvature, f.run.curvature, r.n * sizeof *r.x);
            fake_free(&f);
        } else {
            ck_assert(r.n == 0 && r.nbands == 0 && !r.x);
        }
        ck_assert_str_eq(r.row.class_name, "loop");
        cat_run_free(&r);
        cat_close(cat, NULL);
    }
    free(dir);
}
END_TEST

START_TEST(test_round_trip)
{
    char *path = make_catalogue(NULL);
    cat_catalogue *cat;
    cat_error err = {0};
    ck_assert_msg(cat_open(path, 0, &cat, &err) == CAT_OK, "%s", err.msg);
    ck_assert_int_eq(cat_count(cat), NRUNS);
    ck_assert_str_eq(cat_code_version(cat), "v-test");
    ck_assert_str_eq(cat_config(cat), config_text);
    ck_assert_int_eq(cat_summary_only(cat), 0);
    cat_row *rows;
    size_t n;
    ck_assert_int_eq(cat_read_table(cat, &rows, &n, &err), CAT_OK);
    ck_assert_int_eq(n, NRUNS);
    for (int i = 0; i < NRUNS; i++) {
        fake f;
        fake_run(i, &f);
        const cat_row *a = &f.run.row, *b = &rows[i];
        ck_assert_str_eq(a->run_id, b->run_id);
        ck_assert_str_eq(b->class_name, cat_class_name(f.shape.cls));
        ck_assert_str_eq(a->status, b->status);
        ck_assert_str_eq(a->preset, b->preset);
        ck_assert_str_eq(a->shape, b->shape);
        ck_assert(a->omega == b->omega && a->force == b->force && a->k == b->k);
        ck_assert(a->seed == b->seed && a->steps == b->steps && a->M == b->M);
        ck_assert(a->mode == b->mode && a->loops == b->loops && a->folds == b->folds);
        ck_assert(a->contacts == b->contacts && a->t_final == b->t_final);
        ck_assert(isnan(a->energy_final) ? isnan(b->energy_final)
                                         : a->energy_final == b->energy_final);
        ck_assert_msg(isnan(a->t_rest) ? isnan(b->t_rest) : a->t_rest == b->t_rest,
                      "run %d: t_rest %g read as %g", i, a->t_rest, b->t_rest);
        ck_assert_int_eq(b->probes, a->probes);
        ck_assert_int_eq(b->escapes, a->escapes);
        ck_assert_str_eq(b->contact_force, a->contact_force);
        ck_assert(isnan(a->contact_width) ? isnan(b->contact_width)
                                          : a->contact_width == b->contact_width);
        ck_assert(isnan(a->contact_drag) ? isnan(b->contact_drag)
                                         : a->contact_drag == b->contact_drag);
        ck_assert(b->energy_rises == a->energy_rises && b->energy_checked == a->energy_checked);
        ck_assert(b->energy_rise_max == a->energy_rise_max);
        ck_assert(b->newton_failures == a->newton_failures);
        cat_run r;
        ck_assert_msg(cat_read_run(cat, a->run_id, &r, &err) == CAT_OK, "%s", err.msg);
        ck_assert_int_eq(r.n, f.run.n);
        ck_assert_int_eq(r.nbands, f.shape.nbands);
        ck_assert_int_eq(r.nenergy, 5);
        ck_assert_int_eq(r.nsnap, 2);
        for (size_t k = 0; k < r.n; k++) {
            ck_assert(r.x[k] == f.run.x[k] && r.y[k] == f.run.y[k]);
            ck_assert(r.curvature[k] == f.shape.curvature[k]);
        }
        for (size_t k = 0; k < r.nbands; k++) { /* field by field: the struct has padding */
            const cat_band *p = &r.bands[k], *q = &f.shape.bands[k];
            ck_assert(p->parallel == q->parallel && p->loop == q->loop && p->a0 == q->a0);
            ck_assert(p->a1 == q->a1 && p->b0 == q->b0 && p->b1 == q->b1 && p->eye == q->eye);
            ck_assert(p->length == q->length && p->gap == q->gap && p->alignment == q->alignment);
        }
        for (size_t k = 0; k < 4 * r.n; k++) ck_assert(r.snap_xy[k] == f.sxy[k]);
        ck_assert(r.energy[4] == f.e[4] && r.energy_time[3] == f.t[3] && r.snap_time[1] == f.st[1]);
        cat_run_free(&r);
        fake_free(&f);
    }
    free(rows);
    cat_run r;
    ck_assert_int_eq(cat_read_run(cat, "0000000000000000", &r, &err), CAT_ENOTFOUND);
    ck_assert_int_eq(cat_close(cat, &err), CAT_OK);
    /* Creating over an existing catalogue is refused unless asked. */
    ck_assert_int_eq(cat_create(path, NULL, NULL, 0, &cat, &err), CAT_EINVAL);
    ck_assert_ptr_nonnull(strstr(err.msg, "exists"));
    free(path);
}
END_TEST

START_TEST(test_append_checks)
{
    char *path = make_catalogue(NULL);
    cat_catalogue *cat;
    cat_error err = {0};
    ck_assert_int_eq(cat_open(path, 1, &cat, &err), CAT_OK);
    fake f;
    fake_run(2, &f); /* already there */
    ck_assert_int_eq(cat_append(cat, &f.run, &err), CAT_EINVAL);
    ck_assert_ptr_nonnull(strstr(err.msg, "already"));
    snprintf(f.run.row.run_id, sizeof f.run.row.run_id, "ABC");
    ck_assert_int_eq(cat_append(cat, &f.run, &err), CAT_EINVAL);
    ck_assert_ptr_nonnull(strstr(err.msg, "run_id"));
    snprintf(f.run.row.run_id, sizeof f.run.row.run_id, "00000000000000ff");
    snprintf(f.run.row.status, sizeof f.run.row.status, "finished");
    ck_assert_int_eq(cat_append(cat, &f.run, &err), CAT_EINVAL);
    ck_assert_ptr_nonnull(strstr(err.msg, "status: 'finished'"));
    ck_assert_ptr_nonnull(strstr(err.msg, "stable, rest, evolving"));
    snprintf(f.run.row.status, sizeof f.run.row.status, "ok");
    snprintf(f.run.row.class_name, sizeof f.run.row.class_name, "spiral");
    ck_assert_int_eq(cat_append(cat, &f.run, &err), CAT_EINVAL);
    ck_assert_ptr_nonnull(strstr(err.msg, "class: 'spiral'"));
    /* A failed run: no shape, no class, no arrays. */
    cat_run bare = {0};
    bare.row = f.run.row;
    bare.row.class_name[0] = '\0';
    snprintf(bare.row.status, sizeof bare.row.status, "failed");
    ck_assert_msg(cat_append(cat, &bare, &err) == CAT_OK, "%s", err.msg);
    /* A run without curvature gets it computed; the legacy status is still
     * taken (the records of old catalogues are copied by the sweep). */
    f.run.curvature = NULL;
    snprintf(f.run.row.run_id, sizeof f.run.row.run_id, "00000000000000fe");
    snprintf(f.run.row.class_name, sizeof f.run.row.class_name, "loop");
    snprintf(f.run.row.status, sizeof f.run.row.status, "equilibrium");
    ck_assert_msg(cat_append(cat, &f.run, &err) == CAT_OK, "%s", err.msg);
    ck_assert_int_eq(cat_count(cat), NRUNS + 2);
    ck_assert_int_eq(cat_close(cat, &err), CAT_OK);

    ck_assert_int_eq(cat_open(path, 0, &cat, &err), CAT_OK);
    ck_assert_int_eq(cat_count(cat), NRUNS + 2);
    cat_run r;
    ck_assert_int_eq(cat_read_run(cat, "00000000000000ff", &r, &err), CAT_OK);
    ck_assert_int_eq(r.n, 0);
    ck_assert_str_eq(r.row.status, "failed");
    cat_run_free(&r);
    ck_assert_int_eq(cat_read_run(cat, "00000000000000fe", &r, &err), CAT_OK);
    ck_assert_double_eq_tol(r.curvature[10], f.shape.curvature[10], 1e-12);
    cat_run_free(&r);
    ck_assert_int_eq(cat_append(cat, &f.run, &err), CAT_EINVAL); /* read-only */
    cat_close(cat, NULL);
    fake_free(&f);
    free(path);
}
END_TEST

/* Every run id is its own key: 0 and 8000000000000001 (one key in the hash
 * set this replaced) both fit, in either order, and each is refused a second
 * time, also after reopening, and so is the id of any row. */
START_TEST(test_run_ids_distinct)
{
    static const char *const ids[] = {"8000000000000001", "0000000000000000",
                                      "ffffffffffffffff", "7fffffffffffffff"};
    char *path = make_catalogue(NULL);
    cat_error err = {0};
    for (int reopen = 0; reopen < 2; reopen++) {
        cat_catalogue *cat;
        ck_assert_int_eq(cat_open(path, 1, &cat, &err), CAT_OK);
        fake f;
        fake_run(0, &f);
        for (size_t i = 0; i < sizeof ids / sizeof ids[0]; i++) {
            snprintf(f.run.row.run_id, sizeof f.run.row.run_id, "%s", ids[i]);
            int rc = cat_append(cat, &f.run, &err);
            if (reopen) {
                ck_assert_int_eq(rc, CAT_EINVAL);
                ck_assert_ptr_nonnull(strstr(err.msg, "already"));
            } else {
                ck_assert_msg(rc == CAT_OK, "%s: %s", ids[i], err.msg);
            }
        }
        for (int i = 0; i < NRUNS; i++) {
            snprintf(f.run.row.run_id, sizeof f.run.row.run_id, "%016llx",
                     0xabc0000000000000ull + (unsigned)i);
            ck_assert_int_eq(cat_append(cat, &f.run, &err), CAT_EINVAL);
        }
        ck_assert_int_eq(cat_count(cat), NRUNS + 4);
        fake_free(&f);
        cat_run r;
        for (size_t i = 0; i < sizeof ids / sizeof ids[0]; i++) {
            ck_assert_msg(cat_read_run(cat, ids[i], &r, &err) == CAT_OK, "%s", err.msg);
            ck_assert_str_eq(r.row.run_id, ids[i]);
            cat_run_free(&r);
        }
        ck_assert_int_eq(cat_close(cat, &err), CAT_OK);
    }
    free(path);
}
END_TEST

/* What a writer killed in the middle of a block leaves, datasets longer
 * than the root's `rows`, is not read, and the next writer cuts it away. */
START_TEST(test_interrupted_append)
{
    char *path = make_catalogue(NULL);
    hid_t file = H5Fopen(path, H5F_ACC_RDWR, H5P_DEFAULT);
    ck_assert_int_ge(file, 0);
    const char *longer[] = {"runs/run_id", "runs/omega", "index/shape_count", "arrays/shape"};
    for (size_t k = 0; k < sizeof longer / sizeof longer[0]; k++) {
        hid_t d = H5Dopen2(file, longer[k], H5P_DEFAULT);
        hid_t sp = H5Dget_space(d);
        hsize_t dims[2];
        H5Sget_simple_extent_dims(sp, dims, NULL);
        dims[0] += 3;
        ck_assert_int_ge(H5Dset_extent(d, dims), 0);
        H5Sclose(sp);
        H5Dclose(d);
    }
    H5Fclose(file);
    cat_catalogue *cat;
    cat_error err = {0};
    ck_assert_msg(cat_open(path, 0, &cat, &err) == CAT_OK, "%s", err.msg);
    ck_assert_int_eq(cat_count(cat), NRUNS);
    cat_close(cat, NULL);
    ck_assert_int_eq(cat_open(path, 1, &cat, &err), CAT_OK);
    fake f;
    fake_run(0, &f);
    snprintf(f.run.row.run_id, sizeof f.run.row.run_id, "00000000000000aa");
    ck_assert_msg(cat_append(cat, &f.run, &err) == CAT_OK, "%s", err.msg);
    ck_assert_int_eq(cat_close(cat, &err), CAT_OK);
    ck_assert_msg(cat_open(path, 0, &cat, &err) == CAT_OK, "%s", err.msg);
    ck_assert_int_eq(cat_count(cat), NRUNS + 1);
    cat_run r;
    ck_assert_int_eq(cat_read_run(cat, "00000000000000aa", &r, &err), CAT_OK);
    ck_assert_int_eq(r.n, f.run.n);
    for (size_t k = 0; k < r.n; k++) ck_assert(r.x[k] == f.run.x[k] && r.y[k] == f.run.y[k]);
    cat_run_free(&r);
    cat_close(cat, NULL);
    fake_free(&f);
    free(path);
}
END_TEST

START_TEST(test_where)
{
    fake f;
    fake_run(0, &f); /* omega 1000, force 0, accordion, stable, probes 1, t_rest 5e-5 */
    static const struct { const char *expr; int match; } cases[] = {
        {"omega == 1000", 1},
        {"omega >= 2000 || class == \"accordion\"", 1},
        {"omega >= 2000 && class == \"accordion\"", 0},
        {"!(omega > 500) || force != 0", 0},
        {"!(omega > 500 && force == 0)", 0},
        {"omega < 1e4 && M <= 200 && seed > 1234567890122", 1},
        {"status != \"ok\" || loops == 0 && folds > 1", 1},
        {"(status != \"ok\" || loops == 0) && folds > 100", 0},
        {"class < \"b\"", 1},
        {"energy_final != energy_final", 0},
        {"-1 < force", 1},
        {"status == \"stable\" && probes == 1 && escapes == 0 && t_rest < t_final", 1},
        {"contact_force == \"rule\" && contact_width != contact_width", 1},
        {"energy_rises == 0 && energy_checked == 1000 && energy_rise_max == 0", 1},
        {"newton_failures > 0 || contact_force == \"barrier\"", 0},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        cat_where *w;
        cat_error err = {0};
        ck_assert_msg(cat_where_parse(cases[i].expr, &w, &err) == CAT_OK, "%s: %s",
                      cases[i].expr, err.msg);
        ck_assert_msg(cat_where_match(w, &f.run.row) == cases[i].match, "%s", cases[i].expr);
        cat_where_free(w);
    }
    f.run.row.energy_final = NAN; /* NaN satisfies only != */
    cat_where *w;
    ck_assert_int_eq(cat_where_parse("energy_final < 0 || energy_final >= 0", &w, NULL), CAT_OK);
    ck_assert_int_eq(cat_where_match(w, &f.run.row), 0);
    cat_where_free(w);
    static const struct { const char *expr, *msg; } bad[] = {
        {"omgea > 1", "unknown column 'omgea' at position 1"},
        {"omega >", "position 8"},
        {"omega 5", "position 7: expected a comparison"},
        {"(omega > 1", "expected ')'"},
        {"omega > 1 &&", "position 13"},
        {"class == accordion", "unknown column 'accordion'"},
        {"class == 3", "type mismatch"},
        {"class == \"loop", "unterminated string"},
        {"omega > 1 force", "unexpected text"},
        {"", "position 1"},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        cat_error err = {0};
        ck_assert_int_eq(cat_where_parse(bad[i].expr, &w, &err), CAT_EINVAL);
        ck_assert_msg(strstr(err.msg, bad[i].msg), "'%s': got '%s'", bad[i].expr, err.msg);
    }
    fake_free(&f);
}
END_TEST

/* ---------------------------------------------------------- diff */

/* Catalogue B of diff's tests: the runs of make_catalogue's under other
 * run_ids and the barrier, where run 1 ends in another class with a lower
 * energy, run 2 with another loop count and a higher energy, run 3 diverged
 * (another class, no loop count, no energy), run 4 is missing, and one run
 * of another seed is B's alone. With `duplicate`, run 0 a second time. */
static char *make_other_catalogue(const char *dir, int duplicate)
{
    char *path = malloc(4096);
    snprintf(path, 4096, "%s/%s.h5", dir, duplicate ? "twice" : "barrier");
    cat_catalogue *cat;
    cat_error err = {0};
    ck_assert_msg(cat_create(path, "v-test", config_text, 0, &cat, &err) == CAT_OK, "%s", err.msg);
    for (int i = 0; i < NRUNS + 1 + duplicate; i++) {
        if (i == 4) continue;
        fake f;
        fake_run(i < NRUNS ? i : 0, &f);
        cat_row *r = &f.run.row;
        snprintf(r->run_id, sizeof r->run_id, "%016llx", 0xbbb0000000000000ull + (unsigned)i);
        snprintf(r->contact_force, sizeof r->contact_force, "barrier");
        r->contact_width = 0.5;
        r->contact_drag = 2.0;
        if (i == 1) {
            snprintf(r->class_name, sizeof r->class_name, "loop");
            r->energy_final -= 1;
        }
        if (i == 2) {
            r->loops += 1;
            r->energy_final += 1;
        }
        if (i == 3) {
            snprintf(r->status, sizeof r->status, "diverged");
            r->class_name[0] = '\0';
            r->loops = 5; /* what a classless row says of loops is no count */
            r->energy_final = NAN;
        }
        if (i == NRUNS) r->seed = 1; /* B's alone */
        ck_assert_msg(cat_append(cat, &f.run, &err) == CAT_OK, "%s", err.msg);
        fake_free(&f);
    }
    ck_assert_int_eq(cat_close(cat, &err), CAT_OK);
    return path;
}

static cat_row *read_rows(const char *path, size_t *n)
{
    cat_catalogue *cat;
    cat_row *rows;
    cat_error err = {0};
    ck_assert_msg(cat_open(path, 0, &cat, &err) == CAT_OK, "%s", err.msg);
    ck_assert_int_eq(cat_read_table(cat, &rows, n, &err), CAT_OK);
    cat_close(cat, NULL);
    return rows;
}

START_TEST(test_diff)
{
    char *dir, *path_a = make_catalogue(&dir), *path_b = make_other_catalogue(dir, 0);
    size_t na, nb;
    cat_row *a = read_rows(path_a, &na), *b = read_rows(path_b, &nb);
    ck_assert_int_eq(na, NRUNS);
    ck_assert_int_eq(nb, NRUNS);
    cat_diff d;
    cat_error err = {0};
    ck_assert_msg(cat_diff_rows(a, na, b, nb, "A", "B", &d, &err) == CAT_OK, "%s", err.msg);
    ck_assert_int_eq(d.npairs, NRUNS - 1);
    ck_assert_int_eq(d.only_in_a, 1);
    ck_assert_int_eq(d.only_in_b, 1);
    ck_assert_int_eq(d.differ, 3);
    ck_assert_int_eq(d.class_differs, 2);
    ck_assert_int_eq(d.loops_differ, 1);
    ck_assert_int_eq(d.lower_energy_a, 1); /* run 2 */
    ck_assert_int_eq(d.lower_energy_b, 1); /* run 1; run 3 has no energy in B */
    /* in A's order, each pair the same run under both models */
    static const int want_class[] = {0, 1, 0, 1, 0}, want_loops[] = {0, 0, 1, 0, 0};
    static const size_t want_a[] = {0, 1, 2, 3, 5};
    for (size_t i = 0; i < d.npairs; i++) {
        const cat_pair *p = &d.pairs[i];
        ck_assert_int_eq(p->a, want_a[i]);
        ck_assert_str_eq(b[p->b].run_id + 3, a[p->a].run_id + 3);
        ck_assert_msg(p->class_differs == want_class[i] && p->loops_differ == want_loops[i],
                      "pair %zu: class %d loops %d", i, p->class_differs, p->loops_differ);
    }
    ck_assert_str_eq(d.keys[0]->name, "omega");
    ck_assert_str_eq(d.keys[CAT_DIFF_KEYS - 1]->name, "replica");
    cat_diff_free(&d);
    /* against itself: every run pairs, none differs */
    ck_assert_int_eq(cat_diff_rows(a, na, a, na, "A", "A", &d, &err), CAT_OK);
    ck_assert(d.npairs == NRUNS && d.differ == 0 && d.only_in_a == 0 && d.only_in_b == 0);
    cat_diff_free(&d);
    /* the same inputs twice in one catalogue: refused, naming it, the runs and the inputs */
    char *path_twice = make_other_catalogue(dir, 1);
    size_t nt;
    cat_row *t = read_rows(path_twice, &nt);
    ck_assert_int_eq(cat_diff_rows(a, na, t, nt, "A", "twice.h5", &d, &err), CAT_EINVAL);
    ck_assert_msg(strstr(err.msg, "twice.h5: runs bbb0000000000000 and bbb0000000000007") &&
                      strstr(err.msg, "omega 1000, force 0, delta 0.01, shape sine, mode 1") &&
                      strstr(err.msg, "seed 1234567890123"),
                  "%s", err.msg);
    ck_assert_ptr_null(d.pairs);
    ck_assert_int_eq(cat_diff_rows(t, nt, a, na, "twice.h5", "A", &d, &err), CAT_EINVAL);
    ck_assert_ptr_nonnull(strstr(err.msg, "twice.h5: runs"));
    free(t);
    free(a);
    free(b);
    free(path_twice);
    free(path_b);
    free(path_a);
    free(dir);
}
END_TEST

START_TEST(test_cli_diff)
{
    char *dir, *path_a = make_catalogue(&dir), *path_b = make_other_catalogue(dir, 0);
    char args[8192], *out, *err;
    snprintf(args, sizeof args, "diff %s %s", path_a, path_b);
    ck_assert_int_eq(catalogue(args, &out, &err), 0);
    ck_assert_int_eq(count_lines(out), 3 + 1);
    json_t *j = tu_json(strtok(out, "\n")), *side = json_object_get(j, "a");
    ck_assert(json_real_value(json_object_get(j, "omega")) == 2000); /* run 1 */
    ck_assert_int_eq(json_integer_value(json_object_get(j, "seed")), 1234567890124ll);
    ck_assert(json_is_true(json_object_get(j, "class_differs")));
    ck_assert(json_is_false(json_object_get(j, "loops_differ")));
    ck_assert_str_eq(json_string_value(json_object_get(side, "run_id")), "abc0000000000001");
    ck_assert_str_eq(json_string_value(json_object_get(side, "class")), "racquet");
    ck_assert_str_eq(json_string_value(json_object_get(side, "contact_force")), "barrier");
    side = json_object_get(j, "b");
    ck_assert_str_eq(json_string_value(json_object_get(side, "class")), "loop");
    ck_assert(json_real_value(json_object_get(side, "contact_width")) == 0.5);
    ck_assert(json_real_value(json_object_get(side, "contact_drag")) == 2.0);
    ck_assert(json_real_value(json_object_get(side, "energy_final")) == -201);
    ck_assert_int_eq(json_object_size(side), 8);
    json_decref(j);
    strtok(NULL, "\n");
    strtok(NULL, "\n");
    j = tu_json(strtok(NULL, "\n"));
    static const struct { const char *key; json_int_t n; } summary[] = {
        {"pairs", 5},          {"differ", 3},         {"class_differs", 2}, {"loops_differ", 1},
        {"lower_energy_a", 1}, {"lower_energy_b", 1}, {"only_in_a", 1},     {"only_in_b", 1}};
    ck_assert_int_eq(json_object_size(j), 8);
    for (size_t k = 0; k < 8; k++)
        ck_assert_msg(json_integer_value(json_object_get(j, summary[k].key)) == summary[k].n,
                      "%s", summary[k].key);
    json_decref(j);
    free(out), free(err);

    snprintf(args, sizeof args, "diff %s %s --all", path_a, path_b);
    ck_assert_int_eq(catalogue(args, &out, &err), 0);
    ck_assert_int_eq(count_lines(out), 5 + 1);
    free(out), free(err);

    snprintf(args, sizeof args, "diff %s %s --table", path_a, path_b);
    ck_assert_int_eq(catalogue(args, &out, &err), 0);
    ck_assert_msg(strstr(out, "| omega | F | shape | mode | class/loops A | class/loops B | "
                              "energy A | energy B |\n|---|"),
                  "%s", out);
    ck_assert_msg(strstr(out, "| 2000 | 100 | sine | 2 | racquet/") &&
                      strstr(out, "| loop/") && strstr(out, "| -201 |\n"),
                  "%s", out);
    ck_assert_msg(strstr(out, "| needle/0 | diverged | -400 | - |"), "%s", out);
    ck_assert_msg(strstr(out, "\n5 pairs, 3 differ (class 2, loops 1)"), "%s", out);
    ck_assert_int_eq(count_lines(out), 2 + 3 + 2);
    free(out), free(err);

    /* bad input: exit 2, one line naming it */
    char *twice = make_other_catalogue(dir, 1), text[4200];
    snprintf(text, sizeof text, "%s/text.h5", dir);
    tu_write(text, "run_id,omega\n");
    const struct { const char *fmt, *a, *b, *msg; } bad[] = {
        {"diff %s %s", path_a, twice, "have the same inputs"},
        {"diff %s %s", path_a, text, "not an HDF5 file"},
        {"diff %s %s", text, path_b, "text.h5"},
        {"diff %s %s/missing.h5", path_a, dir, "missing.h5"},
        {"diff %s%s", path_a, "", "expected A.h5 B.h5"},
        {"diff %s %s --tabel", path_a, path_b, "'--tabel'"},
    };
    for (size_t k = 0; k < sizeof bad / sizeof bad[0]; k++) {
        snprintf(args, sizeof args, bad[k].fmt, bad[k].a, bad[k].b);
        ck_assert_int_eq(catalogue(args, &out, &err), 2);
        ck_assert_msg(strstr(err, bad[k].msg) && count_lines(err) == 1, "%s: %s", args, err);
        ck_assert_str_eq(out, "");
        free(out), free(err);
    }
    free(twice);
    free(path_b);
    free(path_a);
    free(dir);
}
END_TEST

/* ----------------------------------------------------- files and tools */

START_TEST(test_h5dump)
{
    char *path = make_catalogue(NULL), cmd[8192], *out;
    snprintf(cmd, sizeof cmd, "h5dump -H -p %s", path);
    ck_assert_int_eq(tu_run(cmd, &out, NULL), 0);
    const char *want[] = {"GROUP \"runs\"", "DATASET \"run_id\"", "STRSIZE 16",
                          "H5T_STR_NULLPAD", "DATASET \"energy_final\"", "FLETCHER32",
                          "DEFLATE", "SHUFFLE", "ATTRIBUTE \"schema_version\"",
                          "ATTRIBUTE \"rows\"", "ATTRIBUTE \"config\"",
                          "DATASET \"curvature\"", "DATASET \"snapshot_position\"",
                          "DATASET \"shape_offset\"", "H5S_UNLIMITED"};
    for (size_t i = 0; i < sizeof want / sizeof want[0]; i++)
        ck_assert_msg(strstr(out, want[i]), "h5dump -H has no %s", want[i]);
    free(out);
    /* The table itself, as any HDF5 tool sees it. */
    snprintf(cmd, sizeof cmd, "h5dump -d /runs/run_id -A 0 %s", path);
    ck_assert_int_eq(tu_run(cmd, &out, NULL), 0);
    ck_assert_ptr_nonnull(strstr(out, "\"abc0000000000003\""));
    free(out);
    free(path);
}
END_TEST

/* Expects exit 2 and exactly one line on stderr containing `msg`. */
static void expect_bad_file(const char *path, const char *msg)
{
    char args[8192], *out, *err;
    const char *verbs[] = {"query %s", "stats %s", "show %s abc0000000000001", "export %s --csv",
                           "diff %1$s %1$s"};
    for (size_t v = 0; v < sizeof verbs / sizeof verbs[0]; v++) {
        snprintf(args, sizeof args, verbs[v], path);
        ck_assert_int_eq(catalogue(args, &out, &err), 2);
        ck_assert_msg(strstr(err, msg), "%s: expected '%s', got '%s'", args, msg, err);
        ck_assert_msg(count_lines(err) == 1, "%s: not one line: '%s'", args, err);
        free(out);
        free(err);
    }
}

static void copy_file(const char *from, const char *to)
{
    char cmd[8192];
    snprintf(cmd, sizeof cmd, "cp %s %s", from, to);
    ck_assert_int_eq(tu_run(cmd, NULL, NULL), 0);
}

START_TEST(test_damaged_files)
{
    char *dir, *path = make_catalogue(&dir), other[4096];

    snprintf(other, sizeof other, "%s/text.h5", dir);
    tu_write(other, "run_id,omega\n");
    expect_bad_file(other, "not an HDF5 file");

    snprintf(other, sizeof other, "%s/missing.h5", dir);
    expect_bad_file(other, "No such file");

    snprintf(other, sizeof other, "%s/truncated.h5", dir);
    copy_file(path, other);
    FILE *f = fopen(other, "rb+");
    fseek(f, 0, SEEK_END);
    long size = ftell(f);
    fclose(f);
    ck_assert_int_eq(truncate(other, size / 2), 0);
    expect_bad_file(other, "truncated");

    /* One flipped byte inside a column's compressed chunk: the checksum
     * catches it. */
    snprintf(other, sizeof other, "%s/corrupt.h5", dir);
    copy_file(path, other);
    hid_t file = H5Fopen(other, H5F_ACC_RDONLY, H5P_DEFAULT);
    hid_t d = H5Dopen2(file, "runs/omega", H5P_DEFAULT);
    hsize_t origin = 0, chunk_size = 0;
    haddr_t chunk_at = 0;
    unsigned mask;
    ck_assert_int_ge(H5Dget_chunk_info_by_coord(d, &origin, &mask, &chunk_at, &chunk_size), 0);
    H5Dclose(d);
    H5Fclose(file);
    f = fopen(other, "rb+");
    fseek(f, (long)(chunk_at + chunk_size / 2), SEEK_SET);
    int byte = fgetc(f);
    fseek(f, (long)(chunk_at + chunk_size / 2), SEEK_SET);
    fputc(byte ^ 0x5a, f);
    fclose(f);
    expect_bad_file(other, "corrupt");

    snprintf(other, sizeof other, "%s/plain.h5", dir);
    H5Fclose(H5Fcreate(other, H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT));
    expect_bad_file(other, "not a shape catalogue");

    /* Another schema; the one before, named */
    const struct {
        int version;
        const char *msg;
    } schemas[] = {{3, "schema_version 3, this reader understands 2"},
                   {1, "schema_version 1, the layout of one HDF5 group per run"}};
    for (int k = 0; k < 2; k++) {
        snprintf(other, sizeof other, "%s/schema%d.h5", dir, schemas[k].version);
        copy_file(path, other);
        file = H5Fopen(other, H5F_ACC_RDWR, H5P_DEFAULT);
        hid_t a = H5Aopen(file, "schema_version", H5P_DEFAULT);
        H5Awrite(a, H5T_NATIVE_INT, &schemas[k].version);
        H5Aclose(a);
        H5Fclose(file);
        expect_bad_file(other, schemas[k].msg);
    }

    /* A catalogue whose table lacks a column, or whose index says a row's
     * arrays begin elsewhere than where the row before ends. */
    snprintf(other, sizeof other, "%s/nocolumn.h5", dir);
    copy_file(path, other);
    file = H5Fopen(other, H5F_ACC_RDWR, H5P_DEFAULT);
    H5Ldelete(file, "runs/status", H5P_DEFAULT);
    H5Fclose(file);
    expect_bad_file(other, "/runs/status: missing");
    snprintf(other, sizeof other, "%s/offset.h5", dir);
    copy_file(path, other);
    file = H5Fopen(other, H5F_ACC_RDWR, H5P_DEFAULT);
    d = H5Dopen2(file, "index/energy_offset", H5P_DEFAULT);
    hid_t fs = H5Dget_space(d), ms = H5Screate(H5S_SCALAR);
    hsize_t row = 3;
    long long moved = 2;
    H5Sselect_elements(fs, H5S_SELECT_SET, 1, &row);
    ck_assert_int_ge(H5Dwrite(d, H5T_NATIVE_LLONG, ms, fs, H5P_DEFAULT, &moved), 0);
    H5Sclose(ms), H5Sclose(fs), H5Dclose(d), H5Fclose(file);
    expect_bad_file(other, "row 3: energy_offset 2, not 15");
    free(path);
    free(dir);
}
END_TEST

/* --------------------------------------------------------- the command */

START_TEST(test_cli_query)
{
    char *path = make_catalogue(NULL), args[8192], *out, *err;
    snprintf(args, sizeof args, "query %s", path);
    ck_assert_int_eq(catalogue(args, &out, &err), 0);
    ck_assert_int_eq(count_lines(out), NRUNS);
    json_t *first = tu_json(strtok(out, "\n"));
    size_t ncol;
    cat_columns(&ncol);
    ck_assert_int_eq(json_object_size(first), ncol);
    ck_assert_str_eq(json_string_value(json_object_get(first, "run_id")), "abc0000000000000");
    ck_assert_int_eq(json_integer_value(json_object_get(first, "seed")), 1234567890123ll);
    json_decref(first);
    free(out), free(err);

    snprintf(args, sizeof args, "query %s --where 'omega >= 2000 && class == \"accordion\"'", path);
    ck_assert_int_eq(catalogue(args, &out, &err), 0);
    ck_assert_int_eq(count_lines(out), 1); /* run 4 (omega 5000) */
    json_t *j = tu_json(out);
    ck_assert_str_eq(json_string_value(json_object_get(j, "run_id")), "abc0000000000004");
    json_decref(j);
    free(out), free(err);

    /* Run 5 diverged: its NaN energy is null in JSON. */
    snprintf(args, sizeof args, "query %s --where 'status == \"diverged\"'", path);
    ck_assert_int_eq(catalogue(args, &out, &err), 0);
    j = tu_json(out);
    ck_assert(json_is_null(json_object_get(j, "energy_final")));
    json_decref(j);
    free(out), free(err);

    snprintf(args, sizeof args, "query %s --where 'omgea > 1'", path);
    ck_assert_int_eq(catalogue(args, &out, &err), 2);
    ck_assert_ptr_nonnull(strstr(err, "unknown column 'omgea'"));
    ck_assert_str_eq(out, "");
    free(out), free(err);
    snprintf(args, sizeof args, "query %s --where 'omega >= && force == 0'", path);
    ck_assert_int_eq(catalogue(args, &out, &err), 2);
    ck_assert_ptr_nonnull(strstr(err, "syntax error at position 10"));
    free(out), free(err);
    ck_assert_int_eq(catalogue("query --help", &out, NULL), 0);
    ck_assert_ptr_nonnull(strstr(out, "usage: catalogue query"));
    const cat_column *cols = cat_columns(&ncol);
    for (size_t i = 0; i < ncol; i++) {
        char word[64];
        snprintf(word, sizeof word, " %s", cols[i].name);
        const char *hit = strstr(out, word);
        while (hit && hit[strlen(word)] != ' ' && hit[strlen(word)] != '\n')
            hit = strstr(hit + 1, word);
        ck_assert_msg(hit, "query --help does not list the column %s", cols[i].name);
    }
    free(out);
    snprintf(args, sizeof args, "query %s --bogus", path);
    ck_assert_int_eq(catalogue(args, NULL, NULL), 2);
    free(path);
}
END_TEST

/* query writes its rows itself, not through jansson: each line is the text
 * jansson printed (JSON_REAL_PRECISION(17), compact) for the same values,
 * doubles of every magnitude, negative zero, integers near %.17g's switch
 * to exponents and random bit patterns included, and a string's quotes,
 * backslashes and control characters escaped; a byte that is not UTF-8
 * (which jansson refuses) comes out as U+FFFD. */
START_TEST(test_cli_query_prints_as_jansson)
{
    static const double edge[] = {0.1, -0.0, 0.0, 1e15, 999999999999999.0, -999999999999999.0,
                                  1e16, 123456789012345678.0, 1e17, 1e21, 1e-7, 2.5e-5,
                                  5e-324, 2.2250738585072014e-308, 1.7976931348623157e308,
                                  -1e-300, 100.0, 0.05, 1.0 / 3.0, -2.0 / 3.0, 1e100, 4.35e-11,
                                  NAN, INFINITY, -INFINITY};
    const size_t nedge = sizeof edge / sizeof edge[0], nrows = 64;
    char *dir = tu_tmpdir(), path[4096], args[8192], *out, *err;
    snprintf(path, sizeof path, "%s/values.h5", dir);
    size_t ncol;
    const cat_column *col = cat_columns(&ncol);
    cat_catalogue *cat;
    cat_error cerr = {0};
    ck_assert_int_eq(cat_create(path, "v-test", config_text, CAT_SUMMARY_ONLY, &cat, &cerr),
                     CAT_OK);
    cat_row *rows = calloc(nrows, sizeof *rows);
    uint64_t bits = 0x9e3779b97f4a7c15ull;
    for (size_t i = 0; i < nrows; i++) {
        fake f;
        fake_run((int)(i % NRUNS), &f);
        cat_row *r = &f.run.row;
        snprintf(r->run_id, sizeof r->run_id, "%016zx", i);
        snprintf(r->shape, sizeof r->shape, i == 1 ? "a\"b\\c\x01\n\t/\x7f" : "sine");
        r->seed = i % 2 ? INT64_MIN + (int64_t)i : INT64_MAX - (int64_t)i;
        r->mode = i % 2 ? INT32_MIN : INT32_MAX;
        for (size_t j = 0, k = 0; j < ncol; j++, k++) {
            if (col[j].type != CAT_COL_DOUBLE) continue;
            double v = edge[(i * 7 + k) % nedge];
            if (i >= 16) {
                /* a finite double of any exponent */
                do {
                    bits ^= bits << 13, bits ^= bits >> 7, bits ^= bits << 17;
                    memcpy(&v, &bits, sizeof v);
                } while (!isfinite(v));
            }
            memcpy((char *)r + col[j].offset, &v, sizeof v);
        }
        rows[i] = *r;
        ck_assert_msg(cat_append(cat, &f.run, &cerr) == CAT_OK, "%s", cerr.msg);
        fake_free(&f);
    }
    ck_assert_int_eq(cat_close(cat, &cerr), CAT_OK);
    snprintf(args, sizeof args, "query %s", path);
    ck_assert_int_eq(catalogue(args, &out, &err), 0);
    char *line = out;
    for (size_t i = 0; i < nrows; i++) {
        json_t *o = json_object();
        for (size_t j = 0; j < ncol; j++) {
            const char *p = (const char *)&rows[i] + col[j].offset;
            double v = 0.0; /* read as a double only where it is one: an int at a row's end has 4 bytes */
            if (col[j].type == CAT_COL_DOUBLE) memcpy(&v, p, sizeof v);
            json_object_set_new(o, col[j].name,
                                col[j].type == CAT_COL_STRING  ? json_string(p)
                                : col[j].type == CAT_COL_INT   ? json_integer(*(const int32_t *)p)
                                : col[j].type == CAT_COL_INT64 ? json_integer(*(const int64_t *)p)
                                : isfinite(v)                  ? json_real(v)
                                                               : json_null());
        }
        char *want = json_dumps(o, JSON_REAL_PRECISION(17) | JSON_COMPACT);
        char *end = strchr(line, '\n');
        ck_assert_ptr_nonnull(end);
        *end = '\0';
        ck_assert_str_eq(line, want);
        line = end + 1;
        free(want);
        json_decref(o);
    }
    ck_assert_str_eq(line, "");
    free(out), free(err);

    /* a shape name that is not UTF-8 */
    snprintf(path, sizeof path, "%s/latin1.h5", dir);
    ck_assert_int_eq(cat_create(path, "v-test", config_text, CAT_SUMMARY_ONLY, &cat, &cerr),
                     CAT_OK);
    fake f;
    fake_run(0, &f);
    snprintf(f.run.row.shape, sizeof f.run.row.shape, "caf\xe9 \xe2\x82\xac");
    ck_assert_int_eq(cat_append(cat, &f.run, &cerr), CAT_OK);
    fake_free(&f);
    ck_assert_int_eq(cat_close(cat, &cerr), CAT_OK);
    snprintf(args, sizeof args, "query %s", path);
    ck_assert_int_eq(catalogue(args, &out, &err), 0);
    json_t *j = tu_json(out);
    ck_assert_str_eq(json_string_value(json_object_get(j, "shape")), "caf\xef\xbf\xbd \xe2\x82\xac");
    json_decref(j);
    free(out), free(err);
    free(rows);
    free(dir);
}
END_TEST

/* The groups of `stats --json` output: checks that each group's classes and
 * loop histogram count its runs, and that the groups add up to rows_used. */
static json_t *stats_groups(json_t *j)
{
    json_t *groups = json_object_get(j, "groups"), *g;
    json_int_t sum = 0;
    size_t i;
    json_array_foreach(groups, i, g) {
        json_int_t runs = json_integer_value(json_object_get(g, "runs")), classes = 0, loops = 0;
        sum += runs;
        const char *k;
        json_t *v;
        json_object_foreach(json_object_get(g, "classes"), k, v) classes += json_integer_value(v);
        json_object_foreach(json_object_get(g, "loops"), k, v) loops += json_integer_value(v);
        ck_assert_int_eq(classes, runs);
        ck_assert_int_eq(loops, runs);
    }
    ck_assert_int_eq(sum, json_integer_value(json_object_get(j, "rows_used")));
    return groups;
}

START_TEST(test_cli_stats)
{
    char *path = make_catalogue(NULL), args[8192], *out, *err;
    /* By default the stable runs only: 0 and 2 at force 0, 1 at force 100. */
    snprintf(args, sizeof args, "stats %s --by force --json", path);
    ck_assert_int_eq(catalogue(args, &out, &err), 0);
    json_t *j = tu_json(out), *groups = stats_groups(j);
    ck_assert_str_eq(json_string_value(json_object_get(j, "selection")), "stable");
    ck_assert_int_eq(json_integer_value(json_object_get(j, "runs")), NRUNS);
    ck_assert_int_eq(json_integer_value(json_object_get(j, "rows_used")), 3);
    json_t *st = json_object_get(j, "statuses");
    ck_assert_int_eq(json_object_size(st), 4);
    ck_assert_int_eq(json_integer_value(json_object_get(st, "stable")), 3);
    ck_assert_int_eq(json_integer_value(json_object_get(st, "rest")), 1);
    ck_assert_int_eq(json_integer_value(json_object_get(st, "evolving")), 1);
    ck_assert_int_eq(json_integer_value(json_object_get(st, "diverged")), 1);
    /* the contact models over the runs read: rule 0, 2, 4 and barrier 1, 3, 5 */
    json_t *models = json_object_get(j, "contact_models");
    ck_assert_int_eq(json_object_size(models), 2);
    static const struct { const char *model; json_int_t rises, checked, failures; } law[] = {
        {"rule", 0 + 2 + 4, 3006, 12}, {"barrier", 1 + 3 + 5, 3009, 18}};
    for (size_t m = 0; m < 2; m++) {
        json_t *o = json_object_get(models, law[m].model);
        ck_assert_int_eq(json_integer_value(json_object_get(o, "runs")), 3);
        ck_assert_int_eq(json_integer_value(json_object_get(o, "energy_rises")), law[m].rises);
        ck_assert_int_eq(json_integer_value(json_object_get(o, "energy_checked")), law[m].checked);
        ck_assert_int_eq(json_integer_value(json_object_get(o, "newton_failures")),
                         law[m].failures);
    }
    ck_assert_int_eq(json_array_size(groups), 2);
    json_t *e = json_object_get(json_array_get(groups, 0), "energy_final");
    ck_assert_int_eq(json_integer_value(json_object_get(json_array_get(groups, 0), "runs")), 2);
    ck_assert_double_eq_tol(json_real_value(json_object_get(e, "mean")), -200, 1e-9);
    ck_assert_int_eq(json_integer_value(json_object_get(json_array_get(groups, 1), "runs")), 1);
    json_decref(j);
    free(out), free(err);

    /* --all: every run with a final shape, the diverged run 5 still out. */
    snprintf(args, sizeof args, "stats %s --by force --json --all", path);
    ck_assert_int_eq(catalogue(args, &out, &err), 0);
    j = tu_json(out);
    groups = stats_groups(j);
    ck_assert_str_eq(json_string_value(json_object_get(j, "selection")), "all");
    ck_assert_int_eq(json_integer_value(json_object_get(j, "runs")), NRUNS);
    ck_assert_int_eq(json_integer_value(json_object_get(j, "rows_used")), 5);
    ck_assert_int_eq(json_array_size(groups), 2);
    /* force 0: runs 0, 2, 4 with energies -100, -300, -500. */
    e = json_object_get(json_array_get(groups, 0), "energy_final");
    json_t *key = json_object_get(json_array_get(groups, 0), "key");
    ck_assert(json_real_value(json_object_get(key, "force")) == 0);
    ck_assert_double_eq_tol(json_real_value(json_object_get(e, "mean")), -300, 1e-9);
    ck_assert_double_eq_tol(json_real_value(json_object_get(e, "std")), 200, 1e-9);
    ck_assert_double_eq_tol(json_real_value(json_object_get(e, "min")), -500, 1e-9);
    /* force 100: runs 1 and 3 (the rest). */
    ck_assert_int_eq(json_integer_value(json_object_get(json_array_get(groups, 1), "runs")), 2);
    e = json_object_get(json_array_get(groups, 1), "energy_final");
    ck_assert_int_eq(json_integer_value(json_object_get(e, "n")), 2);
    json_decref(j);
    free(out), free(err);

    snprintf(args, sizeof args, "stats %s --by omega,force --json --all", path);
    ck_assert_int_eq(catalogue(args, &out, &err), 0);
    j = tu_json(out);
    ck_assert_int_eq(json_array_size(json_object_get(j, "groups")), NRUNS - 1);
    json_decref(j);
    free(out), free(err);

    /* The table says what it used. */
    snprintf(args, sizeof args, "stats %s --by force", path);
    ck_assert_int_eq(catalogue(args, &out, &err), 0);
    ck_assert_ptr_nonnull(
        strstr(out, "selection: stable, 3 of 6 runs (stable 3, rest 1, evolving 1, diverged 1)"));
    ck_assert_ptr_nonnull(strstr(out, "force=0 runs 2"));
    ck_assert_ptr_nonnull(strstr(out, "energy_final"));
    ck_assert_msg(strstr(out, "contact rule: 3 runs, energy rose in 6 of 3006 intervals checked, "
                              "12 Newton failures\ncontact barrier: 3 runs"),
                  "%s", out);
    free(out), free(err);
    /* the models among the rows --where kept */
    snprintf(args, sizeof args, "stats %s --json --where 'contact_force == \"barrier\"'", path);
    ck_assert_int_eq(catalogue(args, &out, &err), 0);
    j = tu_json(out);
    ck_assert_int_eq(json_object_size(json_object_get(j, "contact_models")), 1);
    ck_assert_int_eq(json_integer_value(json_object_get(
                         json_object_get(json_object_get(j, "contact_models"), "barrier"), "runs")),
                     3);
    json_decref(j);
    free(out), free(err);
    snprintf(args, sizeof args, "stats %s --by force --all", path);
    ck_assert_int_eq(catalogue(args, &out, &err), 0);
    ck_assert_ptr_nonnull(strstr(out, "selection: all, 5 of 6 runs"));
    ck_assert_ptr_nonnull(strstr(out, "force=0 runs 3"));
    free(out), free(err);
    /* No stable run left: the table says how to see the others. */
    snprintf(args, sizeof args, "stats %s --where 'status != \"stable\"'", path);
    ck_assert_int_eq(catalogue(args, &out, &err), 0);
    ck_assert_ptr_nonnull(strstr(out, "selection: stable, 0 of 3 runs"));
    ck_assert_ptr_nonnull(strstr(out, "--all"));
    free(out), free(err);

    snprintf(args, sizeof args, "stats %s --by omega,forse", path);
    ck_assert_int_eq(catalogue(args, &out, &err), 2);
    ck_assert_ptr_nonnull(strstr(err, "unknown column 'forse'"));
    free(out), free(err);
    snprintf(args, sizeof args, "stats %s --alll", path);
    ck_assert_int_eq(catalogue(args, &out, &err), 2);
    ck_assert_msg(strstr(err, "'--alll'"), "%s", err);
    free(out), free(err);
    ck_assert_int_eq(catalogue("stats --help", &out, NULL), 0);
    ck_assert_ptr_nonnull(strstr(out, "--all"));
    free(out);
    free(path);
}
END_TEST

/* A thermal ensemble: one set-up (fake run 0's inputs) at kT 0.5 and 2, six
 * replicas each, all "ok" as a thermal run ends; at kT 0.5 replicas 0-3 end
 * as run 0's accordion and 4-5 as run 5's wavy shape, at kT 2 all wavy. */
START_TEST(test_thermal_columns)
{
    char *dir = tu_tmpdir(), path[4096], args[8192], *out, *err;
    snprintf(path, sizeof path, "%s/thermal.h5", dir);
    cat_catalogue *cat;
    cat_error cerr = {0};
    ck_assert_int_eq(cat_create(path, "v-test", config_text, 0, &cat, &cerr), CAT_OK);
    fake base;
    fake_run(0, &base);
    for (int i = 0; i < 12; i++) {
        fake f;
        int wavy = i >= 6 || i % 6 >= 4;
        fake_run(wavy ? 5 : 0, &f);
        cat_row *r = &f.run.row;
        snprintf(r->run_id, sizeof r->run_id, "%016llx", 0xbcd0000000000000ull + (unsigned)i);
        r->omega = base.run.row.omega;
        r->force = base.run.row.force;
        r->mode = base.run.row.mode;
        r->k = base.run.row.k;
        r->seed = base.run.row.seed;
        r->kT = i < 6 ? 0.5 : 2;
        r->replica = i % 6;
        snprintf(r->status, sizeof r->status, "ok");
        ck_assert_msg(cat_append(cat, &f.run, &cerr) == CAT_OK, "%s", cerr.msg);
        fake_free(&f);
    }
    fake_free(&base);
    ck_assert_int_eq(cat_close(cat, &cerr), CAT_OK);

    size_t n;
    cat_row *rows = read_rows(path, &n);
    ck_assert_int_eq(n, 12);
    for (size_t i = 0; i < n; i++)
        ck_assert_msg(rows[i].kT == (i < 6 ? 0.5 : 2) && rows[i].replica == (int64_t)(i % 6),
                      "row %zu: kT %g replica %lld", i, rows[i].kT, (long long)rows[i].replica);
    /* each replica pairs with itself: the seed alone would pair six rows */
    cat_diff d;
    ck_assert_msg(cat_diff_rows(rows, n, rows, n, "A", "A", &d, &cerr) == CAT_OK, "%s",
                  cerr.msg);
    ck_assert(d.npairs == 12 && d.differ == 0);
    cat_diff_free(&d);
    free(rows);

    snprintf(args, sizeof args, "query %s --where 'kT == 2 && replica >= 3'", path);
    ck_assert_int_eq(catalogue(args, &out, &err), 0);
    ck_assert_int_eq(count_lines(out), 3);
    json_t *j = tu_json(strtok(out, "\n"));
    ck_assert_double_eq(json_real_value(json_object_get(j, "kT")), 2);
    ck_assert_int_eq(json_integer_value(json_object_get(j, "replica")), 3);
    json_decref(j);
    free(out), free(err);

    /* by temperature: one ensemble each, nothing varies */
    snprintf(args, sizeof args, "stats %s --by omega,force,kT --all --json", path);
    ck_assert_int_eq(catalogue(args, &out, &err), 0);
    j = tu_json(out);
    json_t *groups = stats_groups(j);
    ck_assert_int_eq(json_array_size(groups), 2);
    static const struct { double kT; const char *cls; json_int_t k; } want[] = {
        {0.5, "accordion", 4}, {0.5, "wavy", 2}, {2, "wavy", 6}, {2, "accordion", 0}};
    for (size_t w = 0; w < sizeof want / sizeof want[0]; w++) {
        json_t *g = json_array_get(groups, want[w].kT == 2);
        ck_assert_double_eq(json_real_value(json_object_get(json_object_get(g, "key"), "kT")),
                            want[w].kT);
        ck_assert_int_eq(json_array_size(json_object_get(g, "varies")), 0);
        json_t *p = json_object_get(json_object_get(g, "class_probability"), want[w].cls);
        ck_assert_int_eq(json_integer_value(json_object_get(p, "k")), want[w].k);
        ck_assert_int_eq(json_integer_value(json_object_get(p, "n")), 6);
    }
    json_decref(j);
    free(out), free(err);
    /* without kT in the key the two temperatures mix, and stats says so */
    snprintf(args, sizeof args, "stats %s --by omega,force --all --json", path);
    ck_assert_int_eq(catalogue(args, &out, &err), 0);
    j = tu_json(out);
    json_t *varies = json_object_get(json_array_get(stats_groups(j), 0), "varies");
    ck_assert_int_eq(json_array_size(varies), 1);
    ck_assert_str_eq(json_string_value(json_array_get(varies, 0)), "kT");
    json_decref(j);
    free(out), free(err);
    free(dir);
}
END_TEST

/* A catalogue as written before t_rest, probes, escapes, the contact model,
 * the energy law and the thermal noise existed: the columns of this schema
 * without the optional ones, a run at the legacy "equilibrium" status and
 * a diverged one. */
static void write_old_catalogue(const char *path)
{
    cat_catalogue *cat;
    cat_error err = {0};
    ck_assert_int_eq(cat_create(path, "v-test", config_text, 0, &cat, &err), CAT_OK);
    for (int i = 0; i < 2; i++) {
        fake f;
        fake_run(i, &f);
        snprintf(f.run.row.status, sizeof f.run.row.status, i ? "diverged" : "equilibrium");
        if (i) f.run.row.class_name[0] = '\0';
        f.run.row.kT = 0.5; /* deleted below: it must not read back */
        f.run.row.replica = 3;
        ck_assert_msg(cat_append(cat, &f.run, &err) == CAT_OK, "%s", err.msg);
        fake_free(&f);
    }
    ck_assert_int_eq(cat_close(cat, &err), CAT_OK);
    hid_t file = H5Fopen(path, H5F_ACC_RDWR, H5P_DEFAULT);
    size_t ncol;
    const cat_column *col = cat_columns(&ncol);
    char name[96];
    for (size_t i = 0; i < ncol; i++) {
        if (!col[i].optional) continue;
        snprintf(name, sizeof name, "runs/%s", col[i].name);
        ck_assert_int_ge(H5Ldelete(file, name, H5P_DEFAULT), 0);
    }
    H5Fclose(file);
}

START_TEST(test_old_catalogue)
{
    char *dir = tu_tmpdir(), path[4096], args[8192], *out, *err;
    snprintf(path, sizeof path, "%s/old.h5", dir);
    write_old_catalogue(path);
    cat_catalogue *cat;
    cat_error cerr = {0};
    ck_assert_msg(cat_open(path, 0, &cat, &cerr) == CAT_OK, "%s", cerr.msg);
    cat_row *rows;
    size_t n;
    ck_assert_int_eq(cat_read_table(cat, &rows, &n, &cerr), CAT_OK);
    ck_assert_int_eq(n, 2);
    for (size_t i = 0; i < n; i++) {
        ck_assert_msg(isnan(rows[i].t_rest), "row %zu: t_rest %g", i, rows[i].t_rest);
        ck_assert_int_eq(rows[i].probes, 0);
        ck_assert_int_eq(rows[i].escapes, 0);
        ck_assert_str_eq(rows[i].contact_force, "");
        ck_assert(isnan(rows[i].contact_width) && isnan(rows[i].contact_drag) &&
                  isnan(rows[i].energy_rise_max));
        ck_assert(rows[i].energy_rises == 0 && rows[i].energy_checked == 0);
        ck_assert(rows[i].newton_failures == 0);
        /* the runs were deterministic: kT 0, the one trajectory */
        ck_assert(rows[i].kT == 0 && rows[i].replica == 0);
    }
    ck_assert_str_eq(rows[0].status, "equilibrium");
    ck_assert(rows[0].omega == 1000 && rows[1].omega == 2000);
    free(rows);
    cat_close(cat, NULL);
    /* Appending would lose the new columns' values: refused, saying why. */
    ck_assert_int_eq(cat_open(path, 1, &cat, &cerr), CAT_EFORMAT);
    ck_assert_msg(strstr(cerr.msg, "written before column 'kT'"), "%s", cerr.msg);

    snprintf(args, sizeof args, "query %s", path);
    ck_assert_int_eq(catalogue(args, &out, &err), 0);
    json_t *j = tu_json(strtok(out, "\n"));
    ck_assert(json_is_null(json_object_get(j, "t_rest")));
    ck_assert_int_eq(json_integer_value(json_object_get(j, "probes")), 0);
    ck_assert(json_is_null(json_object_get(j, "contact_width")));
    ck_assert_str_eq(json_string_value(json_object_get(j, "contact_force")), "");
    ck_assert(json_real_value(json_object_get(j, "kT")) == 0 &&
              json_integer_value(json_object_get(j, "replica")) == 0);
    json_decref(j);
    free(out), free(err);
    /* An uncertified rest is not stable: only --all uses it. The contact
     * model was not recorded. */
    snprintf(args, sizeof args, "stats %s --json", path);
    ck_assert_int_eq(catalogue(args, &out, &err), 0);
    j = tu_json(out);
    ck_assert_int_eq(json_integer_value(json_object_get(j, "rows_used")), 0);
    json_t *models = json_object_get(j, "contact_models");
    ck_assert_int_eq(json_object_size(models), 1);
    ck_assert_int_eq(json_integer_value(json_object_get(json_object_get(models, "unrecorded"),
                                                        "runs")), 2);
    ck_assert_int_eq(json_integer_value(json_object_get(json_object_get(j, "statuses"),
                                                        "equilibrium")), 1);
    json_decref(j);
    free(out), free(err);
    snprintf(args, sizeof args, "stats %s --json --all", path);
    ck_assert_int_eq(catalogue(args, &out, &err), 0);
    j = tu_json(out);
    ck_assert_int_eq(json_integer_value(json_object_get(j, "rows_used")), 1);
    json_decref(j);
    free(out), free(err);
    free(dir);
}
END_TEST

START_TEST(test_cli_show_export)
{
    char *dir, *path = make_catalogue(&dir), args[8192], csv[4096], *out, *err;
    snprintf(args, sizeof args, "show %s abc0000000000001", path);
    ck_assert_int_eq(catalogue(args, &out, &err), 0);
    json_t *j = tu_json(out), *arrays = json_object_get(j, "arrays");
    ck_assert_str_eq(json_string_value(json_object_get(j, "class")), "racquet");
    ck_assert_int_eq(json_integer_value(json_array_get(json_object_get(arrays, "shape"), 0)), 160);
    ck_assert_int_eq(json_integer_value(json_array_get(json_object_get(arrays, "snapshots"), 0)), 2);
    ck_assert_int_eq(json_integer_value(json_array_get(json_object_get(arrays, "energy"), 0)), 5);
    ck_assert_int_eq(json_array_size(json_object_get(j, "bands")), 1);
    json_decref(j);
    free(out), free(err);
    snprintf(args, sizeof args, "show %s 0123456789abcdef", path);
    ck_assert_int_eq(catalogue(args, &out, &err), 2);
    ck_assert_ptr_nonnull(strstr(err, "no run '0123456789abcdef'"));
    free(out), free(err);

    snprintf(args, sizeof args, "export %s --csv", path);
    ck_assert_int_eq(catalogue(args, &out, &err), 0);
    ck_assert_int_eq(count_lines(out), NRUNS + 1);
    ck_assert_int_eq(strncmp(out, "run_id,omega,force,delta,shape,mode,", 36), 0);
    ck_assert_ptr_nonnull(strstr(out, "abc0000000000005,6000,100,"));
    free(out), free(err);
    snprintf(csv, sizeof csv, "%s/runs.csv", dir);
    snprintf(args, sizeof args, "export %s --csv -o %s --where 'force == 0'", path, csv);
    ck_assert_int_eq(catalogue(args, &out, &err), 0);
    free(out), free(err);
    ck_assert_int_eq(catalogue(args, &out, &err), 2); /* exists */
    ck_assert_ptr_nonnull(strstr(err, "exists"));
    free(out), free(err);
    snprintf(args, sizeof args, "export %s --csv -o %s --force", path, csv);
    ck_assert_int_eq(catalogue(args, NULL, NULL), 0);
    FILE *f = fopen(csv, "r");
    char line[4096];
    int lines = 0;
    while (fgets(line, sizeof line, f)) lines++;
    fclose(f);
    ck_assert_int_eq(lines, NRUNS + 1);
    /* the output is checked before the table is read: a missing catalogue
     * with a bad output is refused for the output, naming it */
    const char *bad_outputs[][2] = {{"%s/none/x.csv", "does not exist"}, {"%s", "is a folder"}};
    for (size_t k = 0; k < 2; k++) {
        char bad[4200];
        snprintf(bad, sizeof bad, bad_outputs[k][0], dir);
        snprintf(args, sizeof args, "export %s/missing.h5 --csv -o %s", dir, bad);
        ck_assert_int_eq(catalogue(args, &out, &err), 2);
        ck_assert_msg(strstr(err, bad) && strstr(err, bad_outputs[k][1]), "%s", err);
        free(out), free(err);
    }
    snprintf(args, sizeof args, "export %s", path);
    ck_assert_int_eq(catalogue(args, &out, &err), 2);
    ck_assert_ptr_nonnull(strstr(err, "--csv"));
    free(out), free(err);
    const char *verbs[] = {"show", "export", "stats", "archetype", "classify", "query", "diff"};
    for (size_t v = 0; v < sizeof verbs / sizeof verbs[0]; v++) {
        snprintf(args, sizeof args, "%s --help", verbs[v]);
        ck_assert_int_eq(catalogue(args, &out, NULL), 0);
        ck_assert_ptr_nonnull(strstr(out, "usage: catalogue"));
        free(out);
    }
    ck_assert_int_eq(catalogue("frobnicate", NULL, NULL), 2);
    free(path);
    free(dir);
}
END_TEST

/* `classify` of a run file gives the run's contact model and energy law as
 * the catalogue's columns; a run file written before they were recorded
 * gives "", null and 0, a CSV no "run" at all. */
START_TEST(test_cli_classify_run)
{
    char *dir = tu_tmpdir(), path[4200], csv[4200], args[8192], *out, *err;
    double *x, *y;
    const size_t n = 200;
    ck_assert_int_eq(cat_archetype(CAT_LOOP, n, &x, &y, NULL), CAT_OK);
    double *xy = malloc(2 * n * sizeof *xy);
    for (size_t i = 0; i < n; i++) xy[2 * i] = x[i], xy[2 * i + 1] = y[i];
    for (int recorded = 0; recorded < 2; recorded++) {
        snprintf(path, sizeof path, "%s/run%d.h5", dir, recorded);
        tu_write_positions_h5md(path, 1, n, xy, NULL);
        if (recorded) {
            hid_t f = H5Fopen(path, H5F_ACC_RDWR, H5P_DEFAULT);
            H5Gclose(H5Gcreate2(f, "parameters", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT));
            const long rises = 3, checked = 1000, failures = 4;
            const double width = 0.5, rise_max = 2e-3;
            ck_assert_int_ge(H5LTset_attribute_string(f, "parameters", "contact_force", "barrier"),
                             0);
            ck_assert_int_ge(H5LTset_attribute_double(f, "parameters", "contact_width", &width, 1),
                             0);
            ck_assert_int_ge(H5LTset_attribute_long(f, "parameters", "energy_rises", &rises, 1), 0);
            ck_assert_int_ge(H5LTset_attribute_long(f, "parameters", "energy_checked", &checked, 1),
                             0);
            ck_assert_int_ge(
                H5LTset_attribute_double(f, "parameters", "energy_rise_max", &rise_max, 1), 0);
            ck_assert_int_ge(
                H5LTset_attribute_long(f, "parameters", "newton_failures", &failures, 1), 0);
            H5Fclose(f);
        }
        snprintf(args, sizeof args, "classify %s", path);
        ck_assert_int_eq(catalogue(args, &out, &err), 0);
        json_t *j = tu_json(out), *run = json_object_get(j, "run");
        ck_assert_str_eq(json_string_value(json_object_get(j, "class")), "loop");
        ck_assert_str_eq(json_string_value(json_object_get(run, "contact_force")),
                         recorded ? "barrier" : "");
        if (recorded)
            ck_assert(json_real_value(json_object_get(run, "contact_width")) == 0.5 &&
                      json_real_value(json_object_get(run, "energy_rise_max")) == 2e-3);
        else
            ck_assert(json_is_null(json_object_get(run, "contact_width")) &&
                      json_is_null(json_object_get(run, "energy_rise_max")));
        ck_assert_int_eq(json_integer_value(json_object_get(run, "energy_rises")), 3 * recorded);
        ck_assert_int_eq(json_integer_value(json_object_get(run, "energy_checked")),
                         1000 * recorded);
        ck_assert_int_eq(json_integer_value(json_object_get(run, "newton_failures")),
                         4 * recorded);
        json_decref(j);
        free(out), free(err);
    }
    snprintf(csv, sizeof csv, "%s/loop.csv", dir);
    FILE *f = fopen(csv, "w");
    for (size_t i = 0; i < n; i++) fprintf(f, "%.17g,%.17g\n", x[i], y[i]);
    fclose(f);
    snprintf(args, sizeof args, "classify %s", csv);
    ck_assert_int_eq(catalogue(args, &out, &err), 0);
    json_t *j = tu_json(out);
    ck_assert_ptr_null(json_object_get(j, "run"));
    json_decref(j);
    free(out), free(err);
    free(xy), free(x), free(y);
    free(dir);
}
END_TEST

/* Every `catalogue ...` and `h5dump ...` line in the ```sh blocks of
 * docs/catalogue.md runs against a test catalogue (standing in for
 * runs/catalogue.h5, and diff's second one for runs/barrier.h5), exits 0
 * and prints something; the ```python blocks run with Debian's python3 and
 * h5py, the one with pandas when Debian's python3 has it. */
static char *replace_all(const char *s, const char *from, const char *to)
{
    size_t n = 0, lf = strlen(from), lt = strlen(to);
    for (const char *p = strstr(s, from); p; p = strstr(p + lf, from)) n++;
    char *out = malloc(strlen(s) + n * (lt > lf ? lt - lf : 0) + 1), *o = out;
    for (const char *p; (p = strstr(s, from)); s = p + lf) {
        memcpy(o, s, (size_t)(p - s));
        o += p - s;
        memcpy(o, to, lt);
        o += lt;
    }
    strcpy(o, s);
    return out;
}

START_TEST(test_docs_examples)
{
    char *dir, *path = make_catalogue(&dir), *out, *err, line[4096];
    char *other = make_other_catalogue(dir, 0); /* runs/barrier.h5 */
    FILE *doc = fopen("docs/catalogue.md", "r");
    ck_assert_msg(doc != NULL, "docs/catalogue.md not found (run from the repository root)");
    char bin[4096], script[4096], pandas_script[4096], block[16384] = "";
    snprintf(bin, sizeof bin, "%s ", tu_bin("catalogue"));
    snprintf(script, sizeof script, "%s/snippet.py", dir);
    /* not pandas.py, which `import pandas` would find first */
    snprintf(pandas_script, sizeof pandas_script, "%s/snippet_pandas.py", dir);
    FILE *py = fopen(script, "w"), *pd = fopen(pandas_script, "w");
    int in_sh = 0, in_py = 0, ran = 0;
    while (fgets(line, sizeof line, doc)) {
        if (!strncmp(line, "```", 3)) {
            if (in_py) fputs(block, strstr(block, "import pandas") ? pd : py);
            block[0] = '\0';
            in_sh = !in_sh && !in_py && !strncmp(line, "```sh", 5);
            in_py = !in_py && !in_sh && !strncmp(line, "```python", 9);
            continue;
        }
        if (in_py) snprintf(block + strlen(block), sizeof block - strlen(block), "%s", line);
        int h5dump = !strncmp(line, "h5dump ", 7);
        if (!in_sh || (strncmp(line, "catalogue ", 10) && !h5dump)) continue;
        char *b = replace_all(line, "runs/barrier.h5", other);
        char *a = replace_all(b, "runs/catalogue.h5", path);
        char *cmd = h5dump ? strdup(a) : replace_all(a, "catalogue ", bin);
        /* the binary's own path contains no "catalogue " with a space, the verbs do not either */
        int rc = tu_run(cmd, &out, &err);
        ck_assert_msg(rc == 0 && *out, "docs example failed (%d): %s%s", rc, line, err);
        free(out), free(err), free(a), free(b), free(cmd);
        ran++;
    }
    fclose(doc);
    fclose(py);
    fclose(pd);
    ck_assert_int_ge(ran, 8);
    /* tools/install-deps installs python3-h5py for Debian's own python3 (a
     * python3 earlier in PATH may be another one): without it the make
     * target did not do its job, and the snippet is not skipped but fails */
    const char *python = "/usr/bin/python3";
    char cmd[8192];
    snprintf(cmd, sizeof cmd, "%s -c 'import h5py' 2>/dev/null", python);
    ck_assert_msg(tu_run(cmd, NULL, NULL) == 0,
                  "%s cannot import h5py: tools/install-deps installs python3-h5py", python);
    char *text = NULL;
    snprintf(cmd, sizeof cmd, "cat %s", script);
    tu_run(cmd, &text, NULL);
    char *fixed = replace_all(text, "runs/catalogue.h5", path);
    tu_write(script, fixed);
    snprintf(cmd, sizeof cmd, "%s %s", python, script);
    int rc = tu_run(cmd, &out, &err);
    ck_assert_msg(rc == 0 && strstr(out, "abc0000000000000"), "python snippet: %s%s", out, err);
    free(out), free(err), free(text), free(fixed);
    snprintf(cmd, sizeof cmd, "%s -c 'import pandas' 2>/dev/null", python);
    if (tu_run(cmd, NULL, NULL) == 0) {
        snprintf(cmd, sizeof cmd, "cat %s", pandas_script);
        tu_run(cmd, &text, NULL);
        fixed = replace_all(text, "runs/catalogue.h5", path);
        tu_write(pandas_script, fixed);
        snprintf(cmd, sizeof cmd, "%s %s", python, pandas_script);
        rc = tu_run(cmd, &out, &err);
        ck_assert_msg(rc == 0 && strstr(out, "accordion"), "pandas snippet: %s%s", out, err);
        free(out), free(err), free(text), free(fixed);
    }
    free(other);
    free(path);
    free(dir);
}
END_TEST

Suite *catalogue_suite(void)
{
    Suite *s = suite_create("catalogue");
    TCase *lib = tcase_create("library");
    tcase_add_test(lib, test_round_trip);
    tcase_add_test(lib, test_summary_only);
    tcase_add_test(lib, test_append_checks);
    tcase_add_test(lib, test_run_ids_distinct);
    tcase_add_test(lib, test_interrupted_append);
    tcase_add_test(lib, test_where);
    tcase_add_test(lib, test_diff);
    suite_add_tcase(s, lib);
    TCase *files = tcase_create("files");
    tcase_add_test(files, test_h5dump);
    tcase_add_test(files, test_damaged_files);
    tcase_add_test(files, test_old_catalogue);
    suite_add_tcase(s, files);
    TCase *cli = tcase_create("command");
    tcase_add_test(cli, test_cli_query);
    tcase_add_test(cli, test_cli_query_prints_as_jansson);
    tcase_add_test(cli, test_cli_stats);
    tcase_add_test(cli, test_thermal_columns);
    tcase_add_test(cli, test_cli_show_export);
    tcase_add_test(cli, test_cli_diff);
    tcase_add_test(cli, test_cli_classify_run);
    tcase_add_test(cli, test_docs_examples);
    suite_add_tcase(s, cli);
    return s;
}
