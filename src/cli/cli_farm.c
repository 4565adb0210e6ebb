/* cli_farm: the merge command, and the render farm's flags of render. */
#include "cli/cli.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "tools/merge.h"

static const char cli_merge_usage[] =
    "usage: shadowlayers merge PART.exr... -o OUT.exr [--no-preview] [--quiet]\n"
    "\n"
    "Writes the frame from the partial EXRs of a render farm: parts made with\n"
    "render --part I/N (disjoint tiles; merged, bit-identical to the full render)\n"
    "and/or --sample-range A:B (sample indices A..B-1 of every pixel; merged, the\n"
    "sums are added: equal to the full render up to float rounding).\n"
    "The parts must come from the same scene and settings and hold every pixel's\n"
    "samples from 0 exactly once, to the same end; otherwise merge names the\n"
    "missing, overlapping or mismatched parts and writes nothing.\n"
    "\n"
    "  -o, --output FILE.exr  the frame (required)\n"
    "  --no-preview           do not write PNG previews\n"
    "  --quiet                no summary\n"
    "  -h, --help             this text\n";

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
        return cli_usage_error("--part takes I/N with 1 <= I <= N, not \"%s\"", v ? v : "");
    *part = (int)i;
    *nparts = (int)n;
    return 0;
}

int cli_farm_parse_range(const char *v, unsigned *begin, unsigned *end)
{
    unsigned long long a, b;
    if (!v || !parse_u32_pair(v, ':', 0, 1 << 24, &a, &b) || a >= b)
        return cli_usage_error("--sample-range takes A:B with 0 <= A < B, not \"%s\"", v ? v : "");
    *begin = (unsigned)a;
    *end = (unsigned)b;
    return 0;
}

int cli_merge(int argc, char **argv)
{
    const char *out = NULL;
    bool previews = true, quiet = false;
    const char **parts = calloc((size_t)argc + 1, sizeof *parts);
    int n = 0;
    if (!parts)
        return 1;
    for (int i = 0; i < argc; i++) {
        const char *a = argv[i];
        if (strcmp(a, "-h") == 0 || strcmp(a, "--help") == 0) {
            fputs(cli_merge_usage, stdout);
            free(parts);
            return 0;
        } else if (strcmp(a, "-o") == 0 || strcmp(a, "--output") == 0) {
            if (i + 1 >= argc) {
                free(parts);
                return cli_usage_error("%s needs a value", a);
            }
            out = argv[++i];
        } else if (strcmp(a, "--no-preview") == 0) {
            previews = false;
        } else if (strcmp(a, "--quiet") == 0) {
            quiet = true;
        } else if (a[0] == '-' && a[1]) {
            free(parts);
            return cli_usage_error("unknown option \"%s\"", a);
        } else {
            parts[n++] = a;
        }
    }
    int rc = 0;
    if (!out)
        rc = cli_usage_error("%s", "merge needs -o OUT.exr");
    else if (n == 0)
        rc = cli_usage_error("%s", "merge needs the partial EXRs of the parts");
    else if (merge_parts(parts, n, out, previews, quiet) != SL_OK)
        rc = 1;
    free(parts);
    return rc;
}
