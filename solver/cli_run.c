/* filament run SCENE.json -o RUN.h5 [--json] [--force] */
#define _GNU_SOURCE
#include "cli.h"
#include "fil.h"

#include <getopt.h>
#include <math.h>
#include <stdlib.h>
#include <stdio.h>
#include <string.h>
#include <unistd.h>

static const char usage[] =
    "usage: filament run SCENE.json -o RUN.h5 [--json] [--force]\n"
    "\n"
    "Runs the scene (docs/scene.md) and writes its trajectory as an H5MD run file\n"
    "(docs/runfile.md): positions and tension at the output times, energy, stretch\n"
    "and step-size traces, every parameter and the scene text.\n"
    "\n"
    "  -o, --output FILE  the run file (required); written under a temporary name\n"
    "                     and renamed when complete\n"
    "  --force            overwrite FILE if it exists (otherwise refused, exit 2)\n"
    "  --json             print a summary object on stdout: status, t, steps,\n"
    "                     steps_rejected (error-controlled runs), energy,\n"
    "                     energy_initial, energy_bending, energy_capillary,\n"
    "                     max_stretch, wall_s, reason, output\n"
    "  -h, --help         this text\n"
    "\n"
    "A diverging run is a result: status \"diverged\" with the time and reason,\n"
    "exit 0. Bad input exits 2.\n";

static void progress_bar(double t, double t_end, void *ctx)
{
    (void)ctx;
    int width = 40, done = (int)(width * t / t_end);
    fprintf(stderr, "\r[%.*s%*s] t = %.4g / %.4g", done, "########################################",
            width - done, "", t, t_end);
}

int cli_run(int argc, char **argv)
{
    static const struct option opts[] = {{"output", required_argument, 0, 'o'},
                                         {"json", no_argument, 0, 'j'},
                                         {"force", no_argument, 0, 'f'},
                                         {"help", no_argument, 0, 'h'},
                                         {0, 0, 0, 0}};
    const char *out = NULL;
    int json = 0, force = 0, c;
    opterr = 0;
    optind = 1;
    while ((c = getopt_long(argc, argv, ":o:h", opts, NULL)) != -1) {
        switch (c) {
        case 'o': out = optarg; break;
        case 'j': json = 1; break;
        case 'f': force = 1; break;
        case 'h': fputs(usage, stdout); return 0;
        case ':': return cli_fail("run", 2, "option %s needs a value", argv[optind - 1]);
        default: return cli_fail("run", 2, "unknown option '%s' (try --help)", argv[optind - 1]);
        }
    }
    if (optind != argc - 1) return cli_fail("run", 2, "expected one SCENE.json (try --help)");
    if (!out) return cli_fail("run", 2, "-o/--output: missing (where to write the run file)");
    const char *path = argv[optind];
    json_error_t jerr;
    json_t *root = json_load_file(path, JSON_REJECT_DUPLICATES, &jerr);
    if (!root)
        return cli_fail("run", 2, "%s:%d:%d: %s", path, jerr.line, jerr.column, jerr.text);
    fil_scene scene;
    fil_error err = {0};
    if (fil_scene_from_json(root, &scene, &err)) {
        json_decref(root);
        return cli_fail("run", 2, "%s: %s", path, err.msg);
    }
    if (!force && access(out, F_OK) == 0) {
        json_decref(root);
        return cli_fail("run", 2, "%s: exists (use --force to overwrite)", out);
    }
    char *text = json_dumps(root, JSON_SORT_KEYS | JSON_COMPACT | JSON_REAL_PRECISION(17));
    json_decref(root);
    fil_result res;
    int rc = fil_run(&scene, &res, isatty(2) ? progress_bar : NULL, NULL, &err);
    if (isatty(2)) fputc('\n', stderr);
    if (rc) {
        free(text);
        return cli_fail("run", rc == FIL_EINVAL ? 2 : 1, "%s", err.msg);
    }
    rc = fil_write_run(out, &scene, text, &res, force, &err);
    free(text);
    if (rc) {
        fil_result_free(&res);
        return cli_fail("run", rc == FIL_EINVAL ? 2 : 1, "%s", err.msg);
    }
    if (res.status != FIL_RUN_OK)
        fprintf(stderr, "filament run: %s: %s\n", fil_status_name(res.status), res.reason);
    if (json) {
        json_t *o = json_pack("{ss s:f s:I s:I s:f s:f s:f s:f s:f s:f s:ss:s}", "status",
                              fil_status_name(res.status), "t", res.t, "steps",
                              (json_int_t)res.steps, "steps_rejected",
                              (json_int_t)res.steps_rejected, "energy", res.energy, "energy_initial",
                              res.energy_initial, "energy_bending", res.energy_bending,
                              "energy_capillary", res.energy_capillary, "max_stretch",
                              res.max_stretch, "wall_s", res.wall_s, "reason", res.reason,
                              "output", out);
        json_object_set_new(o, "t_rest", isnan(res.t_rest) ? json_null() : json_real(res.t_rest));
        json_object_set_new(o, "probes", json_integer((json_int_t)res.n_probes));
        json_object_set_new(o, "escapes", json_integer((json_int_t)res.n_escapes));
        rc = cli_print_json(o);
    }
    fil_result_free(&res);
    return rc;
}
