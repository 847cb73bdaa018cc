/* catalogue: classify shapes, and query the HDF5 shape catalogue of a sweep.
 * `catalogue VERB [options]`. */
#include "cat_cli.h"

#include <gsl/gsl_errno.h>

static const char usage[] =
    "usage: catalogue VERB [options]\n"
    "\n"
    "Shape analysis of a floating filament and the HDF5 catalogue of a sweep\n"
    "(docs/shapes.md, docs/catalogue.md).\n"
    "\n"
    "verbs:\n"
    "  classify FILE           class, loop and fold counts and descriptors of a shape\n"
    "                          (CSV of x,y or the last snapshot of an H5MD run file)\n"
    "  query CAT [--where E]   the runs as JSON Lines, one per line\n"
    "  stats CAT [--by COLS]   class counts, loop histograms, energy summaries per group\n"
    "  show CAT RUN_ID         one run's record and the sizes of its arrays\n"
    "  export CAT --csv        the table as CSV\n"
    "  diff A B                the runs of two catalogues paired by their inputs, where\n"
    "                          their classes or loop counts differ\n"
    "  archetype CLASS         the synthetic archetype of a class as CSV\n"
    "\n"
    "`catalogue VERB --help` explains its options. Exit 0 on success, 2 on bad\n"
    "input (including a file that is not a readable catalogue), 1 otherwise.\n";

int main(int argc, char **argv)
{
    gsl_set_error_handler_off(); /* GSL's failures come back as statuses (cat.h) */
    static const cli_sub verbs[] = {
        {"classify", cli_classify}, {"query", cli_query},   {"stats", cli_stats},
        {"show", cli_show},         {"export", cli_export}, {"archetype", cli_archetype},
        {"diff", cli_diff},
    };
    return cli_main("catalogue", usage, verbs, sizeof verbs / sizeof verbs[0], argc, argv);
}
