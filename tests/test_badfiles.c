/* Bad files refused: for each kind of file the project writes and reads
 * back (a scene, a sweep config, a run file, a checkpoint, a catalogue, a
 * sweep's log of records) a truncated one, one whose counts are inflated past what it
 * holds, and one with a field of another type or rank, each given to the
 * commands that read it: exit 2, a message naming the field and its value,
 * and no file written over. The files are real ones, made once by the
 * commands, and edited by HDF5 itself (tests/h5edit.c), as the fuzzers'
 * mutator edits them (docs/fuzzing.md). */
#include "h5edit.h"
#include "sweep.h"
#include "testutil.h"

#include <check.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

/* Fig. 5a's seed at draft, 20 steps: a run file of 80 kB in 0.1 s. */
#define SCENE                                                                                   \
    "{\"omega\": 2500, \"initial\": {\"shape\": \"sine\", \"mode\": 1, \"amplitude\": 0.05}, " \
    "\"resolution\": \"draft\", \"t_end\": 1e-3, \"limits\": {\"steps\": 20}, "               \
    "\"equilibrium\": {}, \"output\": {\"every\": 1e-5}}"
static const char scene_text[] = SCENE;
static const char grid_text[] =
    "{\"base\": " SCENE ", \"grid\": {\"initial.mode\": [1, 2]}, \"output\": \"cat.h5\"}";

/* The pristine files, made once for the suite (an unchecked fixture) in `dir`. */
static char dir[4096], part_id[17];

static void make(const char *cmd)
{
    char *err;
    int rc = tu_run(cmd, NULL, &err);
    ck_assert_msg(rc == 0, "%s: exit %d: %.600s", cmd, rc, err);
    free(err);
}

/* The sweep command: Open MPI's own allocations look like leaks to a
 * sanitizer build (make asan), as in tests/test_stats.c. */
static const char *sweep_command(void)
{
    static char cmd[4200];
    snprintf(cmd, sizeof cmd, "ASAN_OPTIONS=detect_leaks=0 %s", tu_bin("sweep"));
    return cmd;
}

/* A fresh folder holding a copy of `from`'s files (NULL: none). */
static char *copy_of(const char *from)
{
    char *where = tu_tmpdir(), cmd[16384];
    if (from) {
        snprintf(cmd, sizeof cmd, "cp -r %s/. %s", from, where);
        ck_assert_int_eq(system(cmd), 0);
    }
    return where;
}

static void remove_dir(char *where)
{
    char cmd[8192];
    snprintf(cmd, sizeof cmd, "rm -rf %s", where);
    ck_assert_int_eq(system(cmd), 0);
    free(where);
}

/* The run of the scene `text` interrupted after its first step, as a
 * signal would leave it. */
static void write_interrupted(const char *path, const char *text)
{
    json_t *root = tu_json(text);
    fil_scene sc;
    fil_error err = {0};
    ck_assert_msg(fil_scene_from_json(root, &sc, &err) == FIL_OK, "%s", err.msg);
    json_decref(root);
    volatile sig_atomic_t stop = 1;
    fil_run_opts o = {.stop = &stop};
    fil_result r;
    ck_assert_msg(fil_run_with(&sc, &r, &o, &err) == FIL_OK, "%s", err.msg);
    ck_assert_int_eq(r.status, FIL_RUN_INTERRUPTED);
    ck_assert_msg(fil_write_run(path, &sc, text, &r, 1, &err) == FIL_OK, "%s", err.msg);
    fil_result_free(&r);
}

static void set_up(void)
{
    char *tmp = tu_tmpdir(), cmd[16384];
    snprintf(dir, sizeof dir, "%s", tmp);
    free(tmp);
    snprintf(cmd, sizeof cmd, "%s/scene.json", dir);
    tu_write(cmd, scene_text);
    snprintf(cmd, sizeof cmd, "%s/grid.json", dir);
    tu_write(cmd, grid_text);
    snprintf(cmd, sizeof cmd, "cd %s && %s run scene.json -o run.h5 -q", dir, tu_bin("filament"));
    make(cmd);
    snprintf(cmd, sizeof cmd, "cd %s && %s grid.json -q", dir, sweep_command());
    make(cmd);
    snprintf(cmd, sizeof cmd, "%s/checkpoint.h5", dir);
    write_interrupted(cmd, scene_text);
    swp_config cfg;
    swp_error err = {0};
    ck_assert_msg(swp_config_parse(grid_text, "grid.json", &cfg, &err) == SWP_OK, "%s", err.msg);
    snprintf(part_id, sizeof part_id, "%s", cfg.runs[0].id);
    /* resume/: the sweep stopped with its first run checkpointed, before
     * any catalogue was built */
    char copy[5 * sizeof dir + 128];
    snprintf(copy, sizeof copy, "mkdir -p %s/resume/cat.h5.parts && cp %s/grid.json %s/resume && "
             "cp %s/cat.h5.parts/sweep.json %s/resume/cat.h5.parts", dir, dir, dir, dir, dir);
    ck_assert_int_eq(system(copy), 0);
    snprintf(cmd, sizeof cmd, "%s/resume/cat.h5.parts/%s.run.h5", dir, part_id);
    write_interrupted(cmd, cfg.runs[0].text);
    swp_config_free(&cfg);
}

static void tear_down(void) { remove_dir(strdup(dir)); }

/* ---------------------------------------------------------------- edits */

/* The file at `path` edited in place through HDF5. */
static hid_t open_rw(const char *path)
{
    hid_t f = H5Fopen(path, H5F_ACC_RDWR, H5P_DEFAULT);
    ck_assert_msg(f >= 0, "%s: cannot open for editing", path);
    return f;
}

static void truncate_half(const char *path)
{
    struct stat sb;
    ck_assert_int_eq(stat(path, &sb), 0);
    ck_assert_int_eq(truncate(path, sb.st_size / 2), 0);
}

/* Dataset `name` declared `n` long on axis `axis` and stored as it was
 * (its rows, for the first axis) or not at all. */
static void inflate(const char *path, const char *name, int axis, hsize_t n)
{
    hid_t f = open_rw(path);
    h5edit_data d;
    ck_assert_msg(h5edit_read(f, name, &d) == 0, "%s: cannot read %s", path, name);
    hsize_t dims[H5S_MAX_RANK], rows = axis ? 0 : d.dims[0];
    memcpy(dims, d.dims, sizeof dims);
    dims[axis] = n;
    ck_assert_int_eq(h5edit_write(f, name, d.type, d.rank, dims, rows, d.values), 0);
    h5edit_data_free(&d);
    H5Fclose(f);
}

/* Dataset `name` as `rank` axes of n doubles each, or strings when rank < 0. */
static void replace(const char *path, const char *name, int rank, hsize_t n)
{
    hid_t f = open_rw(path), type = rank < 0 ? h5edit_string_type(8) : H5Tcopy(H5T_NATIVE_DOUBLE);
    hsize_t dims[3] = {n, n, n};
    ck_assert_int_eq(h5edit_write(f, name, type, rank < 0 ? 1 : rank, dims, 0, NULL), 0);
    H5Tclose(type);
    H5Fclose(f);
}

/* Attribute `name` of `object` as n doubles, or one string when n = 0. */
static void attribute(const char *path, const char *object, const char *name, hsize_t n)
{
    static const char four[8] = "four";
    hid_t f = open_rw(path), type = n ? H5Tcopy(H5T_NATIVE_DOUBLE) : h5edit_string_type(8);
    ck_assert_int_eq(h5edit_attribute(f, object, name, type, n, n ? NULL : four), 0);
    H5Tclose(type);
    H5Fclose(f);
}

/* Row 0 of the integer dataset `name` (a column, an index) set to v. */
static void set_column(const char *path, const char *name, long long v)
{
    hid_t f = open_rw(path);
    h5edit_data d;
    ck_assert_int_eq(h5edit_read(f, name, &d), 0);
    ck_assert(d.size == 4 || d.size == 8);
    int32_t v32 = (int32_t)v;
    int64_t v64 = v;
    memcpy(d.values, d.size == 4 ? (void *)&v32 : (void *)&v64, d.size);
    ck_assert_int_eq(h5edit_write(f, name, d.type, d.rank, d.dims, d.dims[0], d.values), 0);
    h5edit_data_free(&d);
    H5Fclose(f);
}

/* The byte at `at` (the middle when 0) of the file inverted. */
static void flip(const char *path, long at)
{
    FILE *f = fopen(path, "rb+");
    ck_assert_ptr_nonnull(f);
    if (!at) {
        fseek(f, 0, SEEK_END);
        at = ftell(f) / 2;
    }
    fseek(f, at, SEEK_SET);
    int c = fgetc(f);
    fseek(f, at, SEEK_SET);
    fputc(c ^ 0xff, f);
    fclose(f);
}

/* ---------------------------------------------------------------- cases */

enum edit { TRUNCATE, INFLATE, REPLACE, ATTRIBUTE, SET_COLUMN, FLIP };

/* A bad copy of the pristine file `file` of dir: the edit, the commands
 * that must refuse it (`%s` the bin folder, then the copy), and what their
 * message names. RUN stands for the part's run_id in names. */
static const struct bad_file {
    const char *file;
    enum edit edit;
    const char *name, *object;
    int axis;
    hsize_t n;
    const char *commands[2];
    const char *needle;
} bad_files[] = {
    /* the run file, as catalogue classify and filament movie read it */
    {"run.h5", TRUNCATE, NULL, NULL, 0, 0,
     {"%s/catalogue classify %s", "%s/filament movie %s -o x.mp4"},
     "cannot open as HDF5 (truncated or corrupt)"},
    {"run.h5", INFLATE, "/particles/filament/position/value", NULL, 1, 100000000,
     {"%s/catalogue classify %s", "%s/filament movie %s -o x.mp4"},
     "/particles/filament/position/value: declares 400000000 values of 8 bytes and stores 0"},
    {"run.h5", INFLATE, "/particles/filament/position/time", NULL, 0, 1000000,
     {"%s/catalogue classify %s", "%s/filament movie %s -o x.mp4"},
     "/particles/filament/position/time: declares 1000000 values of 8 bytes and stores"},
    {"run.h5", REPLACE, "/particles/filament/position/value", NULL, -1, 2,
     {"%s/catalogue classify %s", "%s/filament movie %s -o x.mp4"},
     "/particles/filament/position/value: strings, not numbers"},
    {"run.h5", ATTRIBUTE, "epsilon", "/parameters", 0, 3,
     {"%s/filament movie %s -o x.mp4"}, "/parameters attribute epsilon: 3 floats, not one number"},
    /* the checkpoint, as filament run --resume reads it */
    {"checkpoint.h5", TRUNCATE, NULL, NULL, 0, 0, {"%s/filament run --resume %s -q"},
     "cannot open as HDF5 (not a run file, or truncated or corrupt)"},
    {"checkpoint.h5", INFLATE, "/checkpoint/result/trace_t", NULL, 0, 1000000000,
     {"%s/filament run --resume %s -q"},
     "/checkpoint/result/trace_t: declares 1000000000 values of 8 bytes and stores"},
    {"checkpoint.h5", REPLACE, "/checkpoint/sim/x", NULL, 2, 101,
     {"%s/filament run --resume %s -q"}, "/checkpoint/sim/x: of rank 2, not 1"},
    {"checkpoint.h5", ATTRIBUTE, "format", "/checkpoint", 0, 0,
     {"%s/filament run --resume %s -q"},
     "/checkpoint attribute format: 1 strings, not one number"},
    /* the catalogue, as catalogue query and show read it */
    {"cat.h5", TRUNCATE, NULL, NULL, 0, 0, {"%s/catalogue query %s"},
     "cannot open as HDF5 (truncated, corrupt or locked by a writer)"},
    {"cat.h5", INFLATE, "runs/omega", NULL, 0, 1000000, {"%s/catalogue query %s"},
     "/runs/omega: declares 1000000 values of"},
    {"cat.h5", INFLATE, "arrays/curvature", NULL, 0, 1000000, {"%s/catalogue show %s RUN"},
     "/arrays/curvature: declares 1000000 values of"},
    {"cat.h5", SET_COLUMN, "runs/loops", NULL, 0, 1000000000, {"%s/catalogue query %s"},
     "/runs row 0: loops: 1000000000 is not in [0, 99999]"},
    {"cat.h5", SET_COLUMN, "index/shape_count", NULL, 0, 1000000, {"%s/catalogue show %s RUN"},
     "row 0: 1000000 shape rows from 0, past the 202 the arrays hold"},
    {"cat.h5", SET_COLUMN, "index/bands_offset", NULL, 0, 7, {"%s/catalogue query %s"},
     "row 0: bands_offset 7, not 0"},
    {"cat.h5", REPLACE, "arrays/bands", NULL, 1, 3, {"%s/catalogue show %s RUN"},
     "/arrays/bands: floats, not records"},
    {"cat.h5", REPLACE, "runs/omega", NULL, -1, 2, {"%s/catalogue query %s"},
     "/runs/omega: strings, not numbers"},
    {"cat.h5", REPLACE, "runs/status", NULL, -1, 2, {"%s/catalogue query %s"},
     "/runs/status: declares 2 values of 8 bytes and stores 0"},
    /* found by the catalogue's fuzz target on 8aa3591: read into one int,
     * an attribute of many values overflowed the stack */
    {"cat.h5", ATTRIBUTE, "schema_version", "/", 0, 100, {"%s/catalogue query %s"},
     "(schema_version: 100 floats, not one number)"},
    {"cat.h5", ATTRIBUTE, "rows", "/", 0, 3, {"%s/catalogue query %s"},
     "attribute rows: 3 floats, not one number"},
    /* the sweep's log of records, as the sweep reads it when it starts
     * again: damage before its last record is refused (a torn last record
     * is cut off and run again: a_torn_last_record_runs_again) */
    {"cat.h5.parts/records.log", FLIP, NULL, NULL, 0, 0, {"cd %s && %s grid.json -q"},
     "records.log: the record at byte 16: checksum mismatch"},
    {"cat.h5.parts/records.log", FLIP, NULL, NULL, 0, 16, {"cd %s && %s grid.json -q"},
     "records.log: the record at byte 16: no record begins there"},
    {"cat.h5.parts/records.log", FLIP, NULL, NULL, 0, 9, {"cd %s && %s grid.json -q"},
     "records.log: records of a build with another record layout"},
    {"cat.h5.parts/records.log", FLIP, NULL, NULL, 0, 1, {"cd %s && %s grid.json -q"},
     "records.log: not a sweep's records"},
    /* a run's checkpoint, as the sweep reads it when it starts again */
    {"resume/cat.h5.parts/RUN.run.h5", TRUNCATE, NULL, NULL, 0, 0,
     {"cd %s/resume && %s grid.json -q"},
     "run 0: cat.h5.parts/RUN.run.h5: cannot open as HDF5"},
    {"resume/cat.h5.parts/RUN.run.h5", INFLATE, "/checkpoint/sim/x", NULL, 0, 1000000,
     {"cd %s/resume && %s grid.json -q"}, "/checkpoint/sim/x: declares 1000000 values"},
    {"resume/cat.h5.parts/RUN.run.h5", ATTRIBUTE, "scene", "/parameters", 0, 3,
     {"cd %s/resume && %s grid.json -q"}, "not a run file (no /parameters status, scene)"},
};

/* `text` with every "RUN" replaced by the part's run_id. */
static void with_id(const char *text, char *out, size_t n)
{
    size_t k = 0;
    for (const char *c = text; *c && k + 17 < n; c++) {
        if (!strncmp(c, "RUN", 3)) {
            k += (size_t)snprintf(out + k, n - k, "%s", part_id);
            c += 2;
        } else {
            out[k++] = *c;
        }
    }
    out[k] = '\0';
}

static void edit(const struct bad_file *b, const char *path)
{
    char name[512];
    with_id(b->name ? b->name : "", name, sizeof name);
    switch (b->edit) {
    case TRUNCATE: truncate_half(path); break;
    case INFLATE: inflate(path, name, b->axis, b->n); break;
    case REPLACE: replace(path, name, b->axis, b->n); break;
    case ATTRIBUTE: attribute(path, b->object, name, b->n); break;
    case SET_COLUMN: set_column(path, name, (long long)b->n); break;
    case FLIP: flip(path, (long)b->n); break;
    }
}

/* Every file of the copy `where` as it was before the commands ran. */
static void assert_unchanged(const char *where, const char *before_dir)
{
    char cmd[16384];
    snprintf(cmd, sizeof cmd, "diff -r -x lock %s %s >/dev/null", before_dir, where);
    ck_assert_msg(system(cmd) == 0, "a refusal changed a file of %s", where);
}

/* A kill -9 in the middle of a record's write leaves a prefix of it: the
 * next start cuts it off, says so, and runs its run again (the catalogue
 * removed: it would give the record back). */
START_TEST(a_torn_last_record_runs_again)
{
    char *copy = copy_of(dir), cmd[16384], *out, *err;
    snprintf(cmd, sizeof cmd, "%s/cat.h5.parts/records.log", copy);
    struct stat sb;
    ck_assert_int_eq(stat(cmd, &sb), 0);
    ck_assert_int_eq(truncate(cmd, sb.st_size - 100), 0);
    snprintf(cmd, sizeof cmd, "%s/cat.h5", copy);
    ck_assert_int_eq(remove(cmd), 0);
    snprintf(cmd, sizeof cmd, "cd %s && %s grid.json", copy, sweep_command());
    int rc = tu_run(cmd, &out, &err);
    ck_assert_msg(rc == 0 && strstr(err, "a torn last record (") &&
                      strstr(out, "\"resumed\":1") && strstr(out, "\"ran\":1"),
                  "exit %d: %s%s", rc, out, err);
    free(out), free(err);
    snprintf(cmd, sizeof cmd, "%s query %s/cat.h5 | wc -l", tu_bin("catalogue"), copy);
    ck_assert_int_eq(tu_run(cmd, &out, NULL), 0);
    ck_assert_int_eq(atoi(out), 2);
    free(out);
    remove_dir(copy);
}
END_TEST

START_TEST(a_bad_file_is_refused_by_name_and_nothing_is_written)
{
    const struct bad_file *b = &bad_files[_i];
    char *copy = copy_of(dir), cmd[16384], file[512], path[8192];
    with_id(b->file, file, sizeof file);
    snprintf(path, sizeof path, "%s/%s", copy, file);
    edit(b, path);
    char *kept = copy_of(copy);
    char needle[512], bin[4096];
    with_id(b->needle, needle, sizeof needle);
    snprintf(bin, sizeof bin, "%s", tu_bin(""));
    bin[strlen(bin) - 1] = '\0';
    for (int k = 0; k < 2 && b->commands[k]; k++) {
        char line[8192], *out, *err;
        int sweep = !strncmp(b->commands[k], "cd ", 3);
        char run[8192];
        with_id(b->commands[k], run, sizeof run);
        if (sweep) snprintf(line, sizeof line, run, copy, sweep_command());
        else snprintf(line, sizeof line, run, bin, path);
        snprintf(cmd, sizeof cmd, "cd %s && %s", copy, line);
        int rc = tu_run(cmd, &out, &err);
        ck_assert_msg(rc == 2 && strstr(err, needle), "%s: exit %d, '%.600s' lacks '%s'", line, rc,
                      err, needle);
        free(out);
        free(err);
    }
    assert_unchanged(copy, kept);
    remove_dir(copy);
    remove_dir(kept);
}
END_TEST

/* The run's parameters that catalogue classify reports are optional (a run
 * file written before them has none), so one that is not one value is
 * left out as absent; it was read whole into a 16-byte buffer, and an
 * attribute of 100 doubles smashed the stack. */
START_TEST(classify_leaves_out_a_parameter_of_many_values)
{
    char *copy = copy_of(dir), path[8192], cmd[16384], *out, *err;
    snprintf(path, sizeof path, "%s/run.h5", copy);
    attribute(path, "/parameters", "contact_width", 100);
    attribute(path, "/parameters", "contact_force", 100);
    snprintf(cmd, sizeof cmd, "%s classify %s", tu_bin("catalogue"), path);
    int rc = tu_run(cmd, &out, &err);
    ck_assert_msg(rc == 0, "exit %d: %.600s", rc, err);
    json_t *o = tu_json(out), *run = json_object_get(o, "run");
    ck_assert(json_is_null(json_object_get(run, "contact_width")));
    ck_assert_str_eq(json_string_value(json_object_get(run, "contact_force")), "");
    json_decref(o);
    free(out);
    free(err);
    remove_dir(copy);
}
END_TEST

/* A record image between the sweep's ranks whose counts multiply past
 * 2^64 (n = 2^20 stations, 2^40 snapshots: the snapshots' bytes wrap to 0)
 * is refused as a bad image before its counts size anything; on 8aa3591 it
 * was out of memory, 8 TB asked for its snapshot times. The header's
 * counts follow its magic and row (sweep/record.c). */
START_TEST(a_record_image_whose_counts_overflow_is_refused)
{
    swp_run run = {.id = "0123456789abcdef"};
    swp_record rec;
    swp_record_failed(&run, "made up", &rec);
    char *buf;
    size_t len;
    swp_error err = {0};
    ck_assert_int_eq(swp_record_pack(&rec, &buf, &len, &err), SWP_OK);
    const uint64_t n = 1u << 20, nsnap = 1ull << 40;
    const size_t counts = sizeof(uint64_t) + sizeof(cat_row), big = len + 2 * n * sizeof(double);
    char *image = calloc(big, 1);
    memcpy(image, buf, len);
    memcpy(image + counts, &n, sizeof n);
    memcpy(image + counts + 4 * sizeof(uint64_t), &nsnap, sizeof nsnap);
    swp_record back;
    ck_assert_int_eq(swp_record_unpack(image, big, &back, &err), SWP_EFAIL);
    ck_assert_msg(strstr(err.msg, "not what its header's counts take"), "%s", err.msg);
    free(image);
    free(buf);
    swp_record_free(&rec);
}
END_TEST

/* The JSON files: a scene and a sweep config cut in half, with a count
 * past its limit, with a field of another type. */
static const struct bad_json {
    int grid;
    const char *from, *to; /* the pristine text with `from` replaced by `to` */
    int cut;               /* or cut after this many bytes */
    const char *needle;
} bad_jsons[] = {
    {0, NULL, NULL, 60, "scene.json:1:"},
    {0, "\"resolution\": \"draft\"", "\"resolution\": {\"M\": 100000000, \"dt\": 1e-8}", 0,
     "resolution.M: 100000000 is out of range [16, 20000]"},
    {0, "\"omega\": 2500", "\"omega\": \"2500\"", 0, "omega: \"2500\" is not a number"},
    {0, "\"mode\": 1", "\"mode\": [1]", 0, "initial.mode: [1] is not an integer"},
    {1, NULL, NULL, 60, "grid.json:1:"},
    {1, "\"initial.mode\": [1, 2]",
     "\"initial.mode\": {\"from\": 1, \"to\": 9, \"count\": 100000000}", 0,
     "grid.initial.mode.count: 100000000 is not an integer in [1, 1000000]"},
    {1, "\"grid\": {\"initial.mode\": [1, 2]}", "\"grid\": [1, 2]", 0, "grid: not an object"},
};

START_TEST(a_bad_json_file_is_refused_by_name)
{
    const struct bad_json *b = &bad_jsons[_i];
    const char *text = b->grid ? grid_text : scene_text;
    char bad[4096], path[8192], cmd[16384], *out, *err;
    if (b->cut) {
        snprintf(bad, sizeof bad, "%.*s", b->cut, text);
    } else {
        const char *at = strstr(text, b->from);
        ck_assert_ptr_nonnull(at);
        snprintf(bad, sizeof bad, "%.*s%s%s", (int)(at - text), text, b->to,
                 at + strlen(b->from));
    }
    char *where = copy_of(NULL);
    snprintf(path, sizeof path, "%s/%s", where, b->grid ? "grid.json" : "scene.json");
    tu_write(path, bad);
    if (b->grid) snprintf(cmd, sizeof cmd, "cd %s && %s grid.json -q", where, sweep_command());
    else snprintf(cmd, sizeof cmd, "cd %s && %s run scene.json -o out.h5 -q", where,
                  tu_bin("filament"));
    int rc = tu_run(cmd, &out, &err);
    ck_assert_msg(rc == 2 && strstr(err, b->needle), "exit %d, '%.600s' lacks '%s'", rc, err,
                  b->needle);
    /* nothing written: no run file, no catalogue, no parts */
    const char *kept = b->grid ? "grid.json" : "scene.json";
    snprintf(cmd, sizeof cmd, "test \"$(ls %s)\" = %s", where, kept);
    ck_assert_msg(system(cmd) == 0, "a refused %s left files", b->grid ? "config" : "scene");
    free(out);
    free(err);
    remove_dir(where);
}
END_TEST

Suite *badfiles_suite(void)
{
    Suite *s = suite_create("badfiles");
    TCase *tc = tcase_create("refused");
    tcase_add_unchecked_fixture(tc, set_up, tear_down);
    tcase_set_timeout(tc, 120);
    tcase_add_loop_test(tc, a_bad_file_is_refused_by_name_and_nothing_is_written, 0,
                        sizeof bad_files / sizeof bad_files[0]);
    tcase_add_test(tc, a_torn_last_record_runs_again);
    tcase_add_test(tc, classify_leaves_out_a_parameter_of_many_values);
    tcase_add_test(tc, a_record_image_whose_counts_overflow_is_refused);
    tcase_add_loop_test(tc, a_bad_json_file_is_refused_by_name, 0,
                        sizeof bad_jsons / sizeof bad_jsons[0]);
    suite_add_tcase(s, tc);
    return s;
}
