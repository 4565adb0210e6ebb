/* cli_farm: the merge command, and the render farm's flags of render. */
#include "cli/cli.h"

#include <stddef.h>

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "tools/merge.h"

static bool parse_u32_pair(const char *s, char sep, unsigned long long lo, unsigned long long hi,
                           unsigned long long *a, unsigned long long *b)
{
    char *e;
    errno = 0;
    if (*s < '0' || *s > '9')
        return false;
    *a = strtoull(s, &e, 10);
    if (errno || *e != sep || e[1] < '0' || e[1] > '9')
        return false;
    s = e + 1;
    *b = strtoull(s, &e, 10);
    return !errno && !*e && *a >= lo && *b >= lo && *a <= hi && *b <= hi;
}

int cli_farm_parse_part(const char *v, int *part, int *nparts)
{
    unsigned long long i, n;
    if (!v || !parse_u32_pair(v, '/', 1, 1 << 20, &i, &n) || i > n)
        return args_usage_error("render", "--part takes I/N with 1 <= I <= N, not \"%s\"",
                                v ? v : "");
    *part = (int)i;
    *nparts = (int)n;
    return 0;
}

int cli_farm_parse_range(const char *v, unsigned *begin, unsigned *end)
{
    unsigned long long a, b;
    if (!v || !parse_u32_pair(v, ':', 0, 1 << 24, &a, &b) || a >= b)
        return args_usage_error("render", "--sample-range takes A:B with 0 <= A < B, not \"%s\"",
                                v ? v : "");
    *begin = (unsigned)a;
    *end = (unsigned)b;
    return 0;
}

typedef struct merge_args {
    const char *out;
    bool previews, quiet;
    const char **parts;
    int nparts;
} merge_args;

static int add_part(void *ctx, const char *flag, const char *v)
{
    merge_args *m = ctx;
    m->parts[m->nparts++] = v;
    return 0;
}

#define CLI_CTX merge_args
static const cli_opt merge_opts[] = {
    CLI_STRING("-o", "--output", "FILE.exr", out, "the frame (required)"),
    CLI_FALSE("--no-preview", previews, "do not write PNG previews"),
    CLI_TRUE("--quiet", quiet, "no summary"),
};
#undef CLI_CTX

static const cli_command merge_command = {
    .name = "merge",
    .synopsis = "merge PART.exr... -o OUT.exr [--no-preview] [--quiet]",
    .about = "Writes the frame from the partial EXRs of a render farm: parts made with\n"
             "render --part I/N (disjoint tiles; merged, bit-identical to the full render)\n"
             "and/or --sample-range A:B (sample indices A..B-1 of every pixel; merged, the\n"
             "sums are added: equal to the full render up to float rounding).\n"
             "The parts must come from the same scene and settings and hold every pixel's\n"
             "samples from 0 exactly once, to the same end; otherwise merge names the\n"
             "missing, overlapping or mismatched parts and writes nothing.\n\n",
    .input_fn = add_part,
    .input_noun = "part",
    .input_desc = "the partial EXRs of the parts",
    .opts = merge_opts,
    .nopts = CLI_COUNT(merge_opts),
};

int cli_merge(int argc, char **argv)
{
    merge_args m = {.previews = true, .parts = calloc((size_t)argc + 1, sizeof *m.parts)};
    if (!m.parts) {
        error_msg("out of memory");
        return 1;
    }
    int rc = args_parse(&merge_command, argc, argv, &m);
    if (rc < 0 && !m.out)
        rc = args_usage_error("merge", "%s", "merge needs -o OUT.exr");
    if (rc < 0)
        rc = merge_parts(m.parts, m.nparts, m.out, m.previews, m.quiet) == SL_OK ? 0 : 1;
    free(m.parts);
    return rc;
}
