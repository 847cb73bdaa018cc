/* filament linear: the linear theory of the straight filament as one JSON
 * object (docs/linear.md). */
#define _GNU_SOURCE
#include "cli.h"
#include "fil.h"

#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

static const char usage[] =
    "usage: filament linear --omega W [--force F] [--k K]...\n"
    "\n"
    "Linear stability of the straight filament (paper, sec. IV):\n"
    "  sigma(k) = -k^4 + k^2 (Omega - 2F)/2 + Omega g(k),\n"
    "  g(k) = 2[1 - cos k + gamma_E + log k - k Si(k) - Ci(k)].\n"
    "\n"
    "options:\n"
    "  --omega W   elastocapillary number Omega, 0 <= W <= 1e150 (required)\n"
    "  --force F   end pulling force F, 0 <= F <= 1e150 (default 0)\n"
    "  --k K       also report sigma at wavenumber K, 0 <= K <= 1e75; repeat\n"
    "              for more\n"
    "  --help      print this help and exit\n"
    "\n"
    "Prints one JSON object on stdout:\n"
    "  omega, force      the inputs\n"
    "  omega_c           critical Omega at this force (144 at F = 0)\n"
    "  unstable          true when some k > 0 has sigma(k) > 0\n"
    "  k_star            most unstable wavenumber (null when stable)\n"
    "  sigma_star        sigma(k_star) (null when stable)\n"
    "  band              [k_lo, k_hi], where sigma > 0 (null when stable;\n"
    "                    k_lo = 0 at F = 0)\n"
    "  k_star_estimate   large-k estimate sqrt(Omega - 2F)/2 (eq. ks)\n"
    "  k_max_estimate    large-k estimate sqrt(2) k_star_estimate\n"
    "  sigma             [{k, sigma}, ...], one entry per --k, in order\n"
    "Exit status: 0 success, 2 bad input, 1 numerical failure.\n";

enum { OPT_OMEGA = 'w', OPT_FORCE = 'f', OPT_K = 'k', OPT_HELP = 'h' };

static json_t *number_or_null(int valid, double x)
{
    return valid && isfinite(x) ? json_real(x) : json_null();
}

int cli_linear(int argc, char **argv)
{
    static const struct option longopts[] = {
        {"omega", required_argument, NULL, OPT_OMEGA},
        {"force", required_argument, NULL, OPT_FORCE},
        {"k", required_argument, NULL, OPT_K},
        {"help", no_argument, NULL, OPT_HELP},
        {NULL, 0, NULL, 0},
    };
    double omega = NAN, force = 0.0;
    double *ks = malloc(sizeof *ks * (size_t)(argc > 0 ? argc : 1));
    int nk = 0, opt, rc = 0;
    if (!ks) return cli_fail("linear", 1, "out of memory");

    opterr = 0; /* our own messages */
    optind = 1;
    while (rc == 0 && (opt = getopt_long(argc, argv, ":", longopts, NULL)) != -1) {
        switch (opt) {
        case OPT_OMEGA: rc = cli_number("linear", "--omega", optarg, 0.0, 1e150, &omega); break;
        case OPT_FORCE: rc = cli_number("linear", "--force", optarg, 0.0, 1e150, &force); break;
        case OPT_K: rc = cli_number("linear", "--k", optarg, 0.0, 1e75, &ks[nk++]); break;
        case OPT_HELP:
            fputs(usage, stdout);
            free(ks);
            return 0;
        case ':':
            rc = cli_fail("linear", 2, "option '%s' needs a value (try filament linear --help)",
                          argv[optind - 1]);
            break;
        default:
            if (optopt)
                rc = cli_fail("linear", 2, "unknown option '-%c' (try filament linear --help)",
                              optopt);
            else
                rc = cli_fail("linear", 2, "unknown option '%s' (try filament linear --help)",
                              argv[optind - 1]);
            break;
        }
    }
    if (rc == 0 && optind < argc)
        rc = cli_fail("linear", 2, "unexpected argument '%s' (try filament linear --help)",
                      argv[optind]);
    if (rc == 0 && isnan(omega))
        rc = cli_fail("linear", 2, "--omega is required (try filament linear --help)");
    if (rc != 0) {
        free(ks);
        return rc;
    }

    fil_linear lin;
    fil_error err = {0};
    if (fil_linear_analyse(omega, force, &lin, &err) != FIL_OK) {
        free(ks);
        return cli_fail("linear", base_exit_code(err.code), "%s", err.msg);
    }
    json_t *out = json_object();
    json_object_set_new(out, "omega", json_real(omega));
    json_object_set_new(out, "force", json_real(force));
    json_object_set_new(out, "omega_c", json_real(lin.omega_c));
    json_object_set_new(out, "unstable", json_boolean(lin.unstable));
    json_object_set_new(out, "k_star", number_or_null(lin.unstable, lin.k_star));
    json_object_set_new(out, "sigma_star", number_or_null(lin.unstable, lin.sigma_star));
    json_object_set_new(out, "band", lin.unstable ? json_pack("[ff]", lin.k_lo, lin.k_hi)
                                                  : json_null());
    json_object_set_new(out, "k_star_estimate",
                        json_real(fil_linear_k_star_estimate(omega, force)));
    json_object_set_new(out, "k_max_estimate", json_real(fil_linear_k_max_estimate(omega, force)));
    json_t *sig = json_array();
    for (int i = 0; i < nk; i++)
        json_array_append_new(sig, json_pack("{s:f,s:o}", "k", ks[i], "sigma",
                                             number_or_null(1, fil_linear_sigma(ks[i], omega, force))));
    json_object_set_new(out, "sigma", sig);
    free(ks);
    return cli_print_json(out);
}
