/* filament growth --omega W --force F --k K [...]: the protocol of sec. IV A */
#define _GNU_SOURCE
#include "cli.h"
#include "fil.h"

#include <getopt.h>
#include <stdio.h>
#include <string.h>

static const char usage[] =
    "usage: filament growth --omega W --k K [--force F] [--M 2000] [--dt 1e-9]\n"
    "                       [--steps 10] [--amplitude 1e-4] [--delta 0.01]\n"
    "                       [--kernel-domain tangent|unit]\n"
    "\n"
    "Seeds y = a0 sin(k s) on a straight filament, takes `steps` IMEX steps of dt\n"
    "with the full solver and prints one JSON object with three growth rates:\n"
    "  sigma_numeric   log(a_n/a_0)/(n dt), a = 2 int sin(ks) y ds (the protocol)\n"
    "  sigma_analytic  eq. dispersion, -k^4 + k^2 (Omega - 2F)/2 + Omega g(k)\n"
    "  sigma_linear    the exact instantaneous linear rate of the seed on the\n"
    "                  finite filament with the actual T*(s) and delta\n"
    "\n"
    "  --omega W        elastocapillary number, >= 0 (required)\n"
    "  --k K            wavenumber, > 0 (required)\n"
    "  --force F        end pulling force, >= 0 (default 0)\n"
    "  --M N            grid intervals (default 2000)\n"
    "  --dt DT          time step (default 1e-9)\n"
    "  --steps N        number of steps (default 10)\n"
    "  --amplitude A    seed amplitude a0 (default 1e-4)\n"
    "  --delta D        cut-off a/L (default 0.01)\n"
    "  --kernel-domain  tangent: s' in [-delta, 1+delta] with tangent extension\n"
    "                   (default); unit: s' in [0, 1]\n";

int cli_growth(int argc, char **argv)
{
    static const struct option opts[] = {
        {"omega", required_argument, 0, 'w'}, {"force", required_argument, 0, 'F'},
        {"k", required_argument, 0, 'k'},     {"M", required_argument, 0, 'M'},
        {"dt", required_argument, 0, 't'},    {"steps", required_argument, 0, 'n'},
        {"amplitude", required_argument, 0, 'a'}, {"delta", required_argument, 0, 'd'},
        {"kernel-domain", required_argument, 0, 'D'}, {"help", no_argument, 0, 'h'},
        {0, 0, 0, 0}};
    fil_growth g = {0};
    fil_growth_defaults(&g);
    int have_omega = 0, have_k = 0, c, rc = 0;
    double v;
    opterr = 0;
    optind = 1;
    while (!rc && (c = getopt_long(argc, argv, ":h", opts, NULL)) != -1) {
        const char *name = argv[optind - 1];
        switch (c) {
        case 'w': rc = cli_number("growth", "--omega", optarg, 0, 1e7, &g.omega); have_omega = 1; break;
        case 'F': rc = cli_number("growth", "--force", optarg, 0, 1e7, &g.force); break;
        case 'k': rc = cli_number("growth", "--k", optarg, 1e-6, 1e5, &g.k); have_k = 1; break;
        case 'M': rc = cli_number("growth", "--M", optarg, 16, 100000, &v); g.M = (int)v; break;
        case 't': rc = cli_number("growth", "--dt", optarg, 1e-16, 1e-3, &g.dt); break;
        case 'n': rc = cli_number("growth", "--steps", optarg, 1, 1e7, &v); g.steps = (int)v; break;
        case 'a': rc = cli_number("growth", "--amplitude", optarg, 1e-12, 0.1, &g.amplitude); break;
        case 'd': rc = cli_number("growth", "--delta", optarg, 1e-6, 0.25, &g.delta); break;
        case 'D':
            if (!strcmp(optarg, "tangent")) g.kernel_domain = FIL_KERNEL_TANGENT;
            else if (!strcmp(optarg, "unit")) g.kernel_domain = FIL_KERNEL_UNIT;
            else rc = cli_fail("growth", 2, "--kernel-domain: '%s' is not tangent or unit", optarg);
            break;
        case 'h': fputs(usage, stdout); return 0;
        case ':': return cli_fail("growth", 2, "option %s needs a value", name);
        default: return cli_fail("growth", 2, "unknown option '%s' (try --help)", name);
        }
    }
    if (rc) return rc;
    if (optind < argc) return cli_fail("growth", 2, "unexpected argument '%s'", argv[optind]);
    if (!have_omega) return cli_fail("growth", 2, "--omega: missing (required)");
    if (!have_k) return cli_fail("growth", 2, "--k: missing (required)");
    fil_error err = {0};
    rc = fil_growth_measure(&g, &err);
    if (rc) return cli_fail("growth", base_exit_code(rc), "%s", err.msg);
    json_t *o = json_pack("{s:f s:f s:f s:f s:i s:f s:i s:f s:s s:f s:f s:f}", "omega", g.omega,
                          "force", g.force, "k", g.k, "delta", g.delta, "M", g.M, "dt", g.dt,
                          "steps", g.steps, "amplitude", g.amplitude, "kernel_domain",
                          g.kernel_domain == FIL_KERNEL_UNIT ? "unit" : "tangent",
                          "sigma_numeric", g.sigma_numeric, "sigma_analytic", g.sigma_analytic,
                          "sigma_linear", g.sigma_linear);
    return cli_print_json(o);
}
