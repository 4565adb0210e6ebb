/* cli: the subcommands behind main. Each declares its flags as a table
 * (cli/args.h), from which its --help is generated, and returns the process
 * exit status (0 ok, 1 failure, 2 bad usage). */
#ifndef SL_CLI_H
#define SL_CLI_H

#include "cli/args.h"

extern const cli_command cli_render_command;
int cli_render(int argc, char **argv);

int cli_info(int argc, char **argv);
int cli_composite(int argc, char **argv);
int cli_view(int argc, char **argv);
int cli_split(int argc, char **argv);
int cli_merge(int argc, char **argv);

/* render's farm flags: --part I/N and --sample-range A:B; 0, or the usage error's 2. */
int cli_farm_parse_part(const char *v, int *part, int *nparts);
int cli_farm_parse_range(const char *v, unsigned *begin, unsigned *end);

#endif
