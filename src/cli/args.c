#include "cli/args.h"

#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

/* Help layout: flags in a column this wide, then the help text. */
#define FLAG_COLUMN 22

int args_usage_error(const char *cmd, const char *fmt, const char *arg)
{
    fputs("shadowlayers: ", stderr);
    fprintf(stderr, fmt, arg);
    if (cmd)
        fprintf(stderr, "\n(try shadowlayers %s --help)\n", cmd);
    else
        fputs("\n(try shadowlayers --help)\n", stderr);
    return 2;
}

static bool parse_integer(const char *s, long long *out)
{
    char *end;
    errno = 0;
    long long v = strtoll(s, &end, 10);
    if (errno || end == s || *end)
        return false;
    *out = v;
    return true;
}

static bool parse_number(const char *s, double *out)
{
    char *end;
    errno = 0;
    double v = strtod(s, &end);
    if (errno || end == s || *end || !isfinite(v))
        return false;
    *out = v;
    return true;
}

static bool in_range(const cli_opt *op, double v)
{
    return (op->above_lo ? v > op->lo : v >= op->lo) && v <= op->hi;
}

/* What a number flag takes, for its error message. */
static void describe_range(const cli_opt *op, char *buf, size_t n)
{
    bool upper = op->hi < HUGE_VAL;
    if (op->kind == CLI_K_INT || op->kind == CLI_K_ULLONG)
        snprintf(buf, n, "an integer from %.0f to %.0f", op->lo, op->hi);
    else if (op->lo == -HUGE_VAL && !upper)
        snprintf(buf, n, "a number");
    else if (op->lo == 0 && !upper)
        snprintf(buf, n, op->above_lo ? "a positive number" : "a non-negative number");
    else
        snprintf(buf, n, "a number in %s%g, %g]", op->above_lo ? "(" : "[", op->lo, op->hi);
}

static bool is_choice(const char *choices, const char *v)
{
    size_t len = strlen(v);
    for (const char *c = choices; *c;) {
        const char *bar = strchr(c, '|');
        size_t n = bar ? (size_t)(bar - c) : strlen(c);
        if (n == len && strncmp(c, v, n) == 0)
            return true;
        c += n + (bar ? 1 : 0);
    }
    return false;
}

/* Stores value v of option op into ctx; 0, or the exit status. */
static int apply(const cli_command *cmd, const cli_opt *op, const char *v, void *ctx)
{
    void *field = (char *)ctx + op->offset;
    char what[160], msg[320];
    double d;
    long long i;
    switch (op->kind) {
    case CLI_K_SECTION:
        return 0;
    case CLI_K_TRUE:
    case CLI_K_FALSE:
        *(bool *)field = op->kind == CLI_K_TRUE;
        return 0;
    case CLI_K_ONE:
        *(int *)field = 1;
        return 0;
    case CLI_K_STRING:
        *(const char **)field = v;
        return 0;
    case CLI_K_CHOICE:
        if (!is_choice(op->choices, v)) {
            snprintf(msg, sizeof msg, "%s takes %s, not \"%%s\"", op->name, op->choices);
            return args_usage_error(cmd->name, msg, v);
        }
        *(const char **)field = v;
        return 0;
    case CLI_K_INT:
        if (!parse_integer(v, &i) || !in_range(op, (double)i))
            break;
        *(int *)field = (int)i;
        return 0;
    case CLI_K_ULLONG:
        if (!parse_integer(v, &i) || !in_range(op, (double)i))
            break;
        *(unsigned long long *)field = (unsigned long long)i;
        return 0;
    case CLI_K_FLOAT:
    case CLI_K_DOUBLE:
        if (!parse_number(v, &d) || !in_range(op, op->kind == CLI_K_FLOAT ? (double)(float)d : d))
            break;
        if (op->kind == CLI_K_FLOAT)
            *(float *)field = (float)d;
        else
            *(double *)field = d;
        return 0;
    case CLI_K_CALL:
        return op->fn(ctx, op->name, v);
    }
    describe_range(op, what, sizeof what);
    snprintf(msg, sizeof msg, "%s takes %s, not \"%%s\"", op->name, what);
    return args_usage_error(cmd->name, msg, v);
}

static const cli_opt *find(const cli_command *cmd, const char *a)
{
    for (int k = 0; k < cmd->nopts; k++) {
        const cli_opt *op = &cmd->opts[k];
        if (op->kind != CLI_K_SECTION &&
            (strcmp(a, op->name) == 0 || (op->alias && strcmp(a, op->alias) == 0)))
            return op;
    }
    return NULL;
}

int args_parse(const cli_command *cmd, int argc, char **argv, void *ctx)
{
    const char **input = (const char **)(void *)((char *)ctx + cmd->input_offset);
    int ninputs = 0;
    for (int i = 0; i < argc; i++) {
        const char *a = argv[i];
        if (strcmp(a, "-h") == 0 || strcmp(a, "--help") == 0) {
            args_help(stdout, cmd);
            return 0;
        }
        const cli_opt *op = find(cmd, a);
        if (op) {
            const char *v = NULL;
            if (op->value) {
                if (i + 1 >= argc)
                    return args_usage_error(cmd->name, "%s needs a value", a);
                v = argv[++i];
            }
            int rc = apply(cmd, op, v, ctx);
            if (rc != 0)
                return rc;
        } else if (a[0] == '-' && a[1]) {
            return args_usage_error(cmd->name, "unknown option \"%s\"", a);
        } else if (cmd->input_fn) {
            int rc = cmd->input_fn(ctx, NULL, a);
            if (rc != 0)
                return rc;
            ninputs++;
        } else if (!*input) {
            *input = a;
            ninputs++;
        } else {
            char msg[160];
            snprintf(msg, sizeof msg, "more than one %s given (\"%%s\")", cmd->input_noun);
            return args_usage_error(cmd->name, msg, a);
        }
    }
    if (ninputs == 0) {
        char msg[160];
        snprintf(msg, sizeof msg, "%s needs %s", cmd->name, cmd->input_desc);
        return args_usage_error(cmd->name, "%s", msg);
    }
    return -1;
}

/* "  -o, --output FILE  help", the help's later lines under its first. */
static void help_line(FILE *f, const char *flag, const char *help)
{
    if (strlen(flag) > FLAG_COLUMN)
        fprintf(f, "  %s\n  %*s ", flag, FLAG_COLUMN, "");
    else
        fprintf(f, "  %-*s ", FLAG_COLUMN, flag);
    for (const char *p = help; *p; p++) {
        fputc(*p, f);
        if (*p == '\n' && p[1])
            fprintf(f, "  %*s ", FLAG_COLUMN, "");
    }
    fputc('\n', f);
}

void args_help(FILE *f, const cli_command *cmd)
{
    fprintf(f, "usage: shadowlayers %s\n\n%s", cmd->synopsis, cmd->about);
    for (int k = 0; k < cmd->nopts; k++) {
        const cli_opt *op = &cmd->opts[k];
        if (op->kind == CLI_K_SECTION) {
            fprintf(f, "\n%s\n", op->help);
            continue;
        }
        char flag[160];
        snprintf(flag, sizeof flag, "%s%s%s%s%s", op->alias ? op->alias : "", op->alias ? ", " : "",
                 op->name, op->value ? " " : "", op->value ? op->value : "");
        help_line(f, flag, op->help);
    }
    if (cmd->epilogue)
        fprintf(f, "\n%s", cmd->epilogue);
    fputc('\n', f);
    help_line(f, "-h, --help", "this text");
}
