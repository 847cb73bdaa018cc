/* catalogue classify FILE | catalogue archetype CLASS: the shape verbs. */
#define _GNU_SOURCE
#include "cat_cli.h"
#include "fil_positions.h"

#include <getopt.h>
#include <hdf5.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char classify_usage[] =
    "usage: catalogue classify FILE [--epsilon E] [--contact D] [--curvature]\n"
    "                          [--snapshot K | --all]\n"
    "\n"
    "Classifies one filament shape (docs/shapes.md). FILE is a CSV of x,y per\n"
    "station in arc-length order (an optional header line; blank lines and\n"
    "#-comments are skipped) or an H5MD run file, whose last snapshot of\n"
    "/particles/filament/position/value (snapshots, N, 2) is used; at least\n"
    "3 stations (docs/runfile.md, \"Positions files\").\n"
    "\n"
    "  --epsilon E    filament radius; the thresholds scale with it (default 0.01)\n"
    "  --contact D    contact distance (default 3 epsilon)\n"
    "  --curvature    include the curvature at every station\n"
    "  --snapshot K   classify snapshot K of a run file instead of the last\n"
    "                 (0 the first, negative counts from the end)\n"
    "  --all          every snapshot of a run file, one JSON object per line\n"
    "  -h, --help     this text\n"
    "\n"
    "Prints one JSON object: class, loops, folds, contacts, the descriptors\n"
    "(length, end_to_end, radius_of_gyration, aspect_ratio, turning_angle,\n"
    "total_curvature, max_curvature, bends, inflections, crossings, free_tails,\n"
    "wave_mode, wave_amplitude, generations: 2 when folds fold again), the\n"
    "contact bands (each with its fold generation), and time (the snapshot's\n"
    "time, H5MD input only). From a run file also \"run\": the run's\n"
    "near-contact model and energy law, named as the catalogue's columns\n"
    "(docs/catalogue.md): contact_force (\"rule\" or \"barrier\"), contact_width\n"
    "and contact_drag (null for the rule), energy_rises, energy_checked, energy_rise_max,\n"
    "newton_failures; \"\", null and 0 from a run file written before they were\n"
    "recorded.\n";

/* A number of the run file's /parameters into `value`, left as it is when
 * the attribute is absent or not one number: a run file written before it
 * existed keeps the caller's default. */
static void get_parameter(hid_t file, const char *name, hid_t type, void *value)
{
    char why[BASE_H5_WHY_MAX];
    base_h5_get_number(file, "/parameters", name, type, value, why);
}

/* The run file's contact model and energy law (docs/runfile.md), as the
 * sweep's row has them (sweep/record.c); NULL for a CSV. */
static json_t *run_json(const char *path)
{
    char why[BASE_H5_WHY_MAX], *model = NULL;
    double width = NAN, drag = NAN, rise_max = NAN;
    int64_t rises = 0, checked = 0, failures = 0;
    base_h5_printer printer;
    base_h5_quiet(&printer);
    if (H5Fis_hdf5(path) <= 0) {
        base_h5_restore(&printer);
        return NULL;
    }
    hid_t file = H5Fopen(path, H5F_ACC_RDONLY, H5P_DEFAULT);
    if (file >= 0) {
        base_h5_get_string(file, "/parameters", "contact_force", &model, why);
        get_parameter(file, "contact_width", H5T_NATIVE_DOUBLE, &width);
        get_parameter(file, "contact_drag", H5T_NATIVE_DOUBLE, &drag);
        get_parameter(file, "energy_rises", H5T_NATIVE_INT64, &rises);
        get_parameter(file, "energy_checked", H5T_NATIVE_INT64, &checked);
        get_parameter(file, "energy_rise_max", H5T_NATIVE_DOUBLE, &rise_max);
        get_parameter(file, "newton_failures", H5T_NATIVE_INT64, &failures);
        H5Fclose(file);
    }
    base_h5_restore(&printer);
    json_t *o = json_pack("{s:s s:o s:o s:I s:I s:o s:I}", "contact_force", model ? model : "",
                          "contact_width", cli_real(width), "contact_drag", cli_real(drag),
                          "energy_rises", (json_int_t)rises,
                          "energy_checked", (json_int_t)checked, "energy_rise_max",
                          cli_real(rise_max), "newton_failures", (json_int_t)failures);
    free(model);
    return o;
}

static json_t *shape_json(const cat_shape *s, int with_curvature, double time)
{
    json_t *bands = json_array();
    for (size_t i = 0; i < s->nbands; i++) json_array_append_new(bands, cli_band_json(&s->bands[i]));
    json_t *o = json_pack(
        "{s:s s:i s:i s:i s:I s:o s:o s:o s:o s:o s:o s:o s:i s:i s:i s:[o,o] s:o}", "class",
        cat_class_name(s->cls), "loops", s->loops, "folds", s->folds, "contacts", s->contacts,
        "n", (json_int_t)s->n, "length", cli_real(s->length), "end_to_end",
        cli_real(s->end_to_end), "radius_of_gyration", cli_real(s->gyration_radius),
        "aspect_ratio", cli_real(s->aspect), "turning_angle", cli_real(s->turning),
        "total_curvature", cli_real(s->total_curvature), "max_curvature",
        cli_real(s->max_curvature), "bends", s->bends, "inflections", s->inflections,
        "crossings", s->crossings, "free_tails", cli_real(s->tail0), cli_real(s->tail1), "bands",
        bands);
    json_object_set_new(o, "generations", json_integer(s->generations));
    json_object_set_new(o, "wave_mode", cli_real(s->wave_mode));
    json_object_set_new(o, "wave_amplitude", cli_real(s->wave_amplitude));
    if (!isnan(time)) json_object_set_new(o, "time", cli_real(time));
    if (with_curvature) {
        json_t *k = json_array();
        for (size_t i = 0; i < s->n; i++) json_array_append_new(k, cli_real(s->curvature[i]));
        json_object_set_new(o, "curvature", k);
    }
    return o;
}

int cli_classify(int argc, char **argv)
{
    static const struct option opts[] = {{"epsilon", required_argument, 0, 'e'},
                                         {"contact", required_argument, 0, 'c'},
                                         {"curvature", no_argument, 0, 'k'},
                                         {"snapshot", required_argument, 0, 's'},
                                         {"all", no_argument, 0, 'a'},
                                         {"help", no_argument, 0, 'h'},
                                         {0, 0, 0, 0}};
    double epsilon = 0.01, contact = NAN;
    int with_curvature = 0, all = 0, c;
    double snapshot = -1;
    opterr = 0;
    optind = 1;
    while ((c = getopt_long(argc, argv, ":h", opts, NULL)) != -1) {
        switch (c) {
        case 'e':
            if (cli_number("classify", "--epsilon", optarg, 1e-6, 1, &epsilon)) return 2;
            break;
        case 'c':
            if (cli_number("classify", "--contact", optarg, 1e-6, 1, &contact)) return 2;
            break;
        case 'k': with_curvature = 1; break;
        case 's':
            if (cli_number("classify", "--snapshot", optarg, -1e9, 1e9, &snapshot)) return 2;
            break;
        case 'a': all = 1; break;
        case 'h': fputs(classify_usage, stdout); return 0;
        default: return cli_bad_option("classify", c, argv);
        }
    }
    if (optind != argc - 1) return cli_fail("classify", 2, "expected one FILE (try --help)");
    cat_shape_opts o;
    cat_shape_defaults(&o, epsilon);
    if (!isnan(contact)) { /* the other lengths follow the contact distance */
        double scale = contact / o.contact;
        o.contact = contact;
        o.exclude *= scale;
        o.min_band *= scale;
        o.eye_max *= scale;
    }
    const char *path = argv[optind];
    size_t count = 1;
    json_t *run = NULL; /* a run file's, read with its first snapshot */
    int rc = 0;
    for (long k = all ? 0 : (long)snapshot; all ? k < (long)count : k == (long)snapshot; k++) {
        fil_positions p;
        fil_error ferr = {0};
        rc = fil_read_positions(path, k, &p, &ferr);
        /* a file that is not positions is bad input, as a bad option is */
        if (rc) {
            rc = cli_fail("classify", rc == FIL_ENOMEM ? 1 : 2, "%s", ferr.msg);
            break;
        }
        count = p.count;
        if (!run) run = run_json(path);
        cat_shape s;
        cat_error err = {0};
        rc = cat_classify(p.x, p.y, p.n, &o, &s, &err);
        double time = p.time;
        fil_positions_free(&p);
        if (rc) {
            rc = cli_fail("classify", base_exit_code(rc), "%s: %s", path, err.msg);
            break;
        }
        json_t *out = shape_json(&s, with_curvature, time);
        if (run) json_object_set(out, "run", run);
        rc = cli_print_json(out);
        cat_shape_free(&s);
        if (rc) break;
    }
    json_decref(run);
    return rc;
}

static const char archetype_usage[] =
    "usage: catalogue archetype CLASS [-n N]\n"
    "\n"
    "Prints the synthetic archetype of a shape class (docs/shapes.md) as a CSV\n"
    "of x,y with a header line: N stations (default 400) uniform in arc length,\n"
    "total length 1, filament radius 0.01. CLASS is one of straight, arc, wavy,\n"
    "hairpin, needle, racquet, loop, accordion.\n"
    "\n"
    "  -n N        stations, 3..100000\n"
    "  -h, --help  this text\n";

int cli_archetype(int argc, char **argv)
{
    static const struct option opts[] = {{"help", no_argument, 0, 'h'}, {0, 0, 0, 0}};
    double n = 400;
    int c;
    opterr = 0;
    optind = 1;
    while ((c = getopt_long(argc, argv, ":hn:", opts, NULL)) != -1) {
        switch (c) {
        case 'n':
            if (cli_number("archetype", "-n", optarg, 3, 100000, &n)) return 2;
            break;
        case 'h': fputs(archetype_usage, stdout); return 0;
        default: return cli_bad_option("archetype", c, argv);
        }
    }
    if (optind != argc - 1) return cli_fail("archetype", 2, "expected one CLASS (try --help)");
    int cls = cat_class_from_name(argv[optind]);
    if (cls < 0 || cls == CAT_OTHER)
        return cli_fail("archetype", 2, "CLASS: '%s' is not a class with an archetype",
                        argv[optind]);
    double *x, *y;
    cat_error err = {0};
    int rc = cat_archetype((enum cat_class)cls, (size_t)n, &x, &y, &err);
    if (rc) return cli_fail("archetype", base_exit_code(rc), "%s", err.msg);
    puts("x,y");
    for (size_t i = 0; i < (size_t)n; i++) printf("%.17g,%.17g\n", x[i], y[i]);
    free(x);
    free(y);
    return fflush(stdout) ? 1 : 0;
}
