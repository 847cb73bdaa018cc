/* filament: the solver's command. `filament SUBCOMMAND [options]`. */
#include "cli.h"

#include <gsl/gsl_errno.h>

static const char usage[] =
    "usage: filament SUBCOMMAND [options]\n"
    "\n"
    "Elastic filament on a fluid interface: capillary self-attraction, bending,\n"
    "tension and end forces (Evans, Spagnolie, Bartolo & Lauga).\n"
    "\n"
    "subcommands:\n"
    "  linear   linear stability of the straight filament: Omega_c, k*, the band\n"
    "  growth   measure the growth rate of a sine seed with the full solver\n"
    "  run      run a scene (JSON) and write its trajectory (H5MD)\n"
    "  movie    draw a run file's snapshots as a movie (MP4 or GIF)\n"
    "\n"
    "`filament SUBCOMMAND --help` explains its options. Results are JSON on\n"
    "stdout; exit 0 on success, 2 on bad input, 1 on other failures.\n";

int main(int argc, char **argv)
{
    static const cli_sub subs[] = {
        {"linear", cli_linear},
        {"growth", cli_growth},
        {"run", cli_run},
        {"movie", cli_movie},
    };
    /* GSL's failures as statuses, which the library reports as errors, not
     * GSL's abort: its handler is the process's, set here once (fil.h) */
    gsl_set_error_handler_off();
    return cli_main("filament", usage, subs, sizeof subs / sizeof subs[0], argc, argv);
}
