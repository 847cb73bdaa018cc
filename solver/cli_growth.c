#include "cli.h"

int cli_growth(int argc, char **argv)
{
    (void)argc;
    (void)argv;
    return cli_fail("growth", 1, "not built yet");
}
