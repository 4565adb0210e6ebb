/* The command line: the input is split at newlines into arguments, the
 * first naming the command (render, info, composite, view, merge, split), and the command
 * runs with the scratch directory as working directory, where tiny.pbrt (a
 * 4x3 scene of 1 sample) and tex.exr (a render of it) are. Arguments holding
 * '/' (paths outside), numbers above 16 (long renders, huge images) or
 * --time (a render of that many seconds) are not tried: they are valid
 * requests for a lot of work, not defects. */
#include <ctype.h>

#include "cli/cli.h"
#include "fuzz.h"

struct call {
    int (*run)(int, char **);
    int argc;
    char **argv;
};

static int call_in(void *arg)
{
    struct call *c = arg;
    return c->run(c->argc, c->argv);
}

/* part1.exr and part2.exr: samples 0:1 and 1:2 of tiny.pbrt, for merge. */
int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    (void)argc;
    (void)argv;
    fuzz_setup();
    for (int i = 1; i <= 2; i++) {
        char range[8], out[16];
        snprintf(range, sizeof range, "%d:%d", i - 1, i);
        snprintf(out, sizeof out, "part%d.exr", i);
        char *args[] = {"tiny.pbrt", "--sample-range", range,          "--spp", "2", "-o",
                        out,         "--quiet",        "--no-preview", NULL};
        struct call c = {cli_render, 9, args};
        if (fuzz_in_scratch(call_in, &c) != 0)
            abort();
    }
    return 0;
}

static bool too_much(const char *a)
{
    if (strchr(a, '/') || strstr(a, "--time"))
        return true;
    for (const char *p = a; *p; p++)
        if (isdigit((unsigned char)*p)) {
            double v = strtod(p, NULL);
            if (!(v <= 16.0))
                return true;
            while (isdigit((unsigned char)p[1]))
                p++;
        }
    return false;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size > 4096 || memchr(data, 0, size))
        return 0;
    char *text = malloc(size + 1);
    if (!text)
        abort();
    memcpy(text, data, size);
    text[size] = '\0';
    char *argv[64];
    int argc = 0;
    for (char *p = text, *e; argc < 63 && p; p = e ? e + 1 : NULL) {
        e = strchr(p, '\n');
        if (e)
            *e = '\0';
        if (too_much(p)) {
            free(text);
            return 0;
        }
        argv[argc++] = p;
    }
    argv[argc] = NULL;
    static const struct {
        const char *name;
        int (*run)(int, char **);
    } cmds[] = {{"render", cli_render}, {"info", cli_info},   {"composite", cli_composite},
                {"view", cli_view},     {"merge", cli_merge}, {"split", cli_split}};
    int errors = error_error_count();
    for (size_t i = 0; argc > 0 && i < sizeof cmds / sizeof cmds[0]; i++)
        if (strcmp(argv[0], cmds[i].name) == 0) {
            struct call c = {cmds[i].run, argc - 1, argv + 1};
            int rc = fuzz_in_scratch(call_in, &c);
            /* 2 is bad usage, printed by the parser; 1 a reported error. */
            if (rc == 1 && error_error_count() == errors) {
                fputs("fuzz: exit status 1 without an error\n", stderr);
                abort();
            }
            break;
        }
    free(text);
    return 0;
}
