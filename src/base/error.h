/* error: statuses and diagnostics with a source location.
 *
 * Every function that can fail returns sl_status. The place that detects a
 * problem reports it once, with where it happened; callers only propagate the
 * status. Only main decides to exit. */
#ifndef SL_ERROR_H
#define SL_ERROR_H

#include <stdbool.h>

typedef enum sl_status { SL_OK = 0, SL_ERROR = 1 } sl_status;

/* A place in an input file. `file` is interned by error_intern and lives until
 * exit; line and col count from 1; line 0 means "the whole file". */
typedef struct src_loc {
    const char *file;
    int line, col;
} src_loc;

/* Returns a copy of s that lives until the process exits (file names). */
const char *error_intern(const char *s);

/* "file:line:col: error: message" on stderr. Always returns SL_ERROR so that
 * callers can write `return error_at(loc, ...)`. */
sl_status error_at(src_loc loc, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
/* "error: message" for errors without a file location. */
sl_status error_msg(const char *fmt, ...) __attribute__((format(printf, 1, 2)));

/* "file:line:col: warning: message"; a message already printed for the same
 * location is not printed again. */
void error_warn_at(src_loc loc, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
void error_warn(const char *fmt, ...) __attribute__((format(printf, 1, 2)));

/* Counts of warnings and errors printed so far (tests use them). */
int error_warning_count(void);
int error_error_count(void);

/* When quiet, warnings are counted but not printed (the tests' default). */
void error_set_quiet(bool quiet);

#endif
