/* args: one table-driven parser for every command's flags, and the --help
 * generated from the same table.
 *
 * A command declares a context struct (what its flags fill) and a table of
 * options, each naming its flag, the kind of value, the field it fills
 * (an offset into the context) and its help line; adding a flag is one entry:
 *
 *     #define CLI_CTX render_args
 *     CLI_INT("--spp", "N", o.spp, 1, 1 << 24, "samples per pixel"),
 *
 * Every flag that takes a value takes the next argument, whatever it looks
 * like ("--spp -3" is a bad --spp, not a missing one). Bad usage prints
 * "shadowlayers: <message>" and "(try shadowlayers COMMAND --help)" on
 * stderr and gives exit status 2. */
#ifndef SL_ARGS_H
#define SL_ARGS_H

#include <stdbool.h>
#include <stddef.h>
#include <stdio.h>

typedef enum cli_kind {
    CLI_K_SECTION, /* no flag: a heading in the help */
    CLI_K_TRUE,    /* bool field set to true */
    CLI_K_FALSE,   /* bool field set to false */
    CLI_K_ONE,     /* int field set to 1 */
    CLI_K_STRING,  /* const char * field: the argument itself */
    CLI_K_CHOICE,  /* const char * field: one of the '|'-separated choices */
    CLI_K_INT,     /* int field, an integer in [lo, hi] */
    CLI_K_ULLONG,  /* unsigned long long field, the same */
    CLI_K_FLOAT,   /* float field, a finite number in [lo, hi] (> lo with above_lo) */
    CLI_K_DOUBLE,  /* double field, the same */
    CLI_K_CALL,    /* fn(ctx, flag, value): 0, or the exit status to stop with */
} cli_kind;

typedef int (*cli_fn)(void *ctx, const char *flag, const char *value);

typedef struct cli_opt {
    const char *name;  /* "--spp" */
    const char *alias; /* "-o", or NULL */
    const char *value; /* the value's name in the help ("N"); NULL: the flag takes none */
    cli_kind kind;
    size_t offset; /* of the field in the context */
    double lo, hi;
    bool above_lo;
    const char *choices;
    cli_fn fn;
    const char *help; /* lines after the first are indented under it */
} cli_opt;

typedef struct cli_command {
    const char *name;     /* "render" */
    const char *synopsis; /* usage lines after "usage: shadowlayers " */
    const char *about;    /* the paragraph(s) before the options */
    /* The one positional argument: its field's offset, what it is ("scene",
     * for "more than one scene given") and how it is named when absent
     * ("a scene file", for "render needs a scene file"). */
    size_t input_offset;
    const char *input_noun, *input_desc;
    /* Instead, for commands that take any number of them (at least one):
     * called with each, the flag NULL. */
    cli_fn input_fn;
    const cli_opt *opts;
    int nopts;
    const char *epilogue; /* after the options, before "-h, --help" */
} cli_command;

#define CLI_FIELD(field) offsetof(CLI_CTX, field)
#define CLI_SECTION(head)                                                                          \
    {                                                                                              \
        .kind = CLI_K_SECTION, .help = head                                                        \
    }
#define CLI_TRUE(nm, field, h)                                                                     \
    {                                                                                              \
        .name = nm, .kind = CLI_K_TRUE, .offset = CLI_FIELD(field), .help = h                      \
    }
#define CLI_FALSE(nm, field, h)                                                                    \
    {                                                                                              \
        .name = nm, .kind = CLI_K_FALSE, .offset = CLI_FIELD(field), .help = h                     \
    }
#define CLI_ONE(nm, field, h)                                                                      \
    {                                                                                              \
        .name = nm, .kind = CLI_K_ONE, .offset = CLI_FIELD(field), .help = h                       \
    }
#define CLI_STRING(al, nm, val, field, h)                                                          \
    {                                                                                              \
        .name = nm, .alias = al, .value = val, .kind = CLI_K_STRING, .offset = CLI_FIELD(field),   \
        .help = h                                                                                  \
    }
#define CLI_CHOICE(nm, val, field, ch, h)                                                          \
    {                                                                                              \
        .name = nm, .value = val, .kind = CLI_K_CHOICE, .offset = CLI_FIELD(field), .choices = ch, \
        .help = h                                                                                  \
    }
#define CLI_INT(nm, val, field, l, u, h)                                                           \
    {                                                                                              \
        .name = nm, .value = val, .kind = CLI_K_INT, .offset = CLI_FIELD(field), .lo = l, .hi = u, \
        .help = h                                                                                  \
    }
#define CLI_ULLONG(nm, val, field, l, u, h)                                                        \
    {                                                                                              \
        .name = nm, .value = val, .kind = CLI_K_ULLONG, .offset = CLI_FIELD(field), .lo = l,       \
        .hi = u, .help = h                                                                         \
    }
#define CLI_FLOAT(nm, val, field, l, u, above, h)                                                  \
    {                                                                                              \
        .name = nm, .value = val, .kind = CLI_K_FLOAT, .offset = CLI_FIELD(field), .lo = l,        \
        .hi = u, .above_lo = above, .help = h                                                      \
    }
#define CLI_DOUBLE(nm, val, field, l, u, above, h)                                                 \
    {                                                                                              \
        .name = nm, .value = val, .kind = CLI_K_DOUBLE, .offset = CLI_FIELD(field), .lo = l,       \
        .hi = u, .above_lo = above, .help = h                                                      \
    }
#define CLI_CALL(nm, val, f, h)                                                                    \
    {                                                                                              \
        .name = nm, .value = val, .kind = CLI_K_CALL, .fn = f, .help = h                           \
    }
#define CLI_COUNT(table) ((int)(sizeof table / sizeof table[0]))

/* Fills ctx from argv. Returns -1 when the command should go on, 0 after
 * printing the help (-h, --help), or the exit status of an error. */
int args_parse(const cli_command *cmd, int argc, char **argv, void *ctx);

/* The command's help, as --help prints it. */
void args_help(FILE *f, const cli_command *cmd);

/* "shadowlayers: <message>" (fmt with one %s for arg) and where to find help
 * (the command's --help; cmd NULL: the general one) on stderr; returns 2. */
int args_usage_error(const char *cmd, const char *fmt, const char *arg);

#endif
