/* One Check runner for every suite: `run_tests [suite ...]` runs the named
 * suites (all when none is named) and ends with Check's summary line. */
#include <check.h>
#include <gsl/gsl_errno.h>
#include <stdio.h>
#include <string.h>

#define SUITE(name) Suite *name(void);
#include "suites.h"
#undef SUITE

struct entry { const char *name; Suite *(*make)(void); };

static const struct entry suites[] = {
#define SUITE(name) {#name, name},
#include "suites.h"
#undef SUITE
};

/* Whether `arg` names the suite `name` ("solver" or "solver_suite"). */
static int names(const char *name, const char *arg)
{
    size_t n = strlen(arg);
    return (strncmp(name, arg, n) == 0 && strcmp(name + n, "_suite") == 0) || !strcmp(name, arg);
}

/* The suites named, or every suite; a name after '!' leaves that suite out
 * (make test runs the slow suites beside the others: "!stepping !rest"). */
static int wanted(const char *name, int argc, char **argv)
{
    int any_named = 0, named = 0;
    for (int i = 1; i < argc; i++) {
        if (argv[i][0] == '!') {
            if (names(name, argv[i] + 1)) return 0;
            continue;
        }
        any_named = 1;
        named |= names(name, argv[i]);
    }
    return !any_named || named;
}

int main(int argc, char **argv)
{
    SRunner *runner = NULL;
    size_t n = sizeof suites / sizeof suites[0];
    for (size_t i = 0; i < n; i++) {
        if (!wanted(suites[i].name, argc, argv)) continue;
        if (!runner) runner = srunner_create(suites[i].make());
        else srunner_add_suite(runner, suites[i].make());
    }
    if (!runner) {
        fprintf(stderr, "run_tests: no suite matches the names given\n");
        return 2;
    }
    /* as the commands do (fil.h): a GSL failure is a status the tests see,
     * not an abort */
    gsl_set_error_handler_off();
    srunner_run_all(runner, CK_NORMAL);
    int failed = srunner_ntests_failed(runner);
    srunner_free(runner);
    return failed ? 1 : 0;
}
