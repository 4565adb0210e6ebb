/* main: the command line's dispatcher; the only place that exits. */
#include <stdio.h>
#include <string.h>

#include "cli/cli.h"

typedef struct command {
    const char *name;
    int (*run)(int argc, char **argv);
    const char *summary;
} command;

static const command commands[] = {
    {"render", cli_render, "render a pbrt-v3 scene to a multi-layer EXR with PNG previews"},
    {"info", cli_info, "layers, statistics and settings of an EXR; a contact sheet of its layers"},
    {"composite", cli_composite, "edit shadows (strength, tint, blur, offset, matte) to EXR/PNG"},
    {"view", cli_view, "a self-contained HTML page that recomposites the shadows live"},
    {"merge", cli_merge, "the frame from the partial EXRs of render --part / --sample-range"},
    {"split", cli_split, "each layer of an EXR as its own RGB EXR and PNG (GIMP, Krita)"},
};

static void help(FILE *f)
{
    fputs("usage: shadowlayers COMMAND [options]\n\ncommands:\n", f);
    for (size_t i = 0; i < sizeof commands / sizeof commands[0]; i++)
        fprintf(f, "  %-10s %s\n", commands[i].name, commands[i].summary);
    fputs("\n'shadowlayers COMMAND --help' describes each.\n\n", f);
    args_help(f, &cli_render_command);
}

int main(int argc, char **argv)
{
    if (argc < 2)
        return args_usage_error(NULL, "%s", "no command given");
    if (strcmp(argv[1], "-h") == 0 || strcmp(argv[1], "--help") == 0) {
        help(stdout);
        return 0;
    }
    for (size_t i = 0; i < sizeof commands / sizeof commands[0]; i++)
        if (strcmp(argv[1], commands[i].name) == 0)
            return commands[i].run(argc - 2, argv + 2);
    return args_usage_error(NULL, "unknown command \"%s\"", argv[1]);
}
