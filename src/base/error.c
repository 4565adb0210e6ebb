#include "base/error.h"

#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static pthread_mutex_t error_lock = PTHREAD_MUTEX_INITIALIZER;
static int warnings, errors;
static bool quiet;

/* Seen warnings, kept to print each one once: a small open list suffices,
 * warnings are rare. */
static char **seen;
static size_t nseen, capseen;

const char *error_intern(const char *s)
{
    pthread_mutex_lock(&error_lock);
    static char **interned;
    static size_t n, cap;
    for (size_t i = 0; i < n; i++)
        if (strcmp(interned[i], s) == 0) {
            pthread_mutex_unlock(&error_lock);
            return interned[i];
        }
    if (n == cap) {
        cap = cap ? 2 * cap : 16;
        char **grown = realloc(interned, cap * sizeof *grown);
        if (!grown)
            abort();
        interned = grown;
    }
    char *copy = strdup(s);
    if (!copy)
        abort();
    interned[n++] = copy;
    pthread_mutex_unlock(&error_lock);
    return copy;
}

static void print_loc(FILE *f, src_loc loc)
{
    if (!loc.file)
        return;
    if (loc.line > 0)
        fprintf(f, "%s:%d:%d: ", loc.file, loc.line, loc.col > 0 ? loc.col : 1);
    else
        fprintf(f, "%s: ", loc.file);
}

sl_status error_at(src_loc loc, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    pthread_mutex_lock(&error_lock);
    errors++;
    print_loc(stderr, loc);
    fputs("error: ", stderr);
    vfprintf(stderr, fmt, ap);
    fputc('\n', stderr);
    pthread_mutex_unlock(&error_lock);
    va_end(ap);
    return SL_ERROR;
}

sl_status error_msg(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    pthread_mutex_lock(&error_lock);
    errors++;
    fputs("error: ", stderr);
    vfprintf(stderr, fmt, ap);
    fputc('\n', stderr);
    pthread_mutex_unlock(&error_lock);
    va_end(ap);
    return SL_ERROR;
}

static void warn_v(src_loc loc, const char *fmt, va_list ap)
{
    char msg[1024];
    int off = 0;
    if (loc.file && loc.line > 0)
        off =
            snprintf(msg, sizeof msg, "%s:%d:%d: ", loc.file, loc.line, loc.col > 0 ? loc.col : 1);
    else if (loc.file)
        off = snprintf(msg, sizeof msg, "%s: ", loc.file);
    vsnprintf(msg + off, sizeof msg - (size_t)off, fmt, ap);

    pthread_mutex_lock(&error_lock);
    for (size_t i = 0; i < nseen; i++)
        if (strcmp(seen[i], msg) == 0) {
            pthread_mutex_unlock(&error_lock);
            return;
        }
    if (nseen == capseen) {
        capseen = capseen ? 2 * capseen : 32;
        char **grown = realloc(seen, capseen * sizeof *grown);
        if (!grown)
            abort();
        seen = grown;
    }
    /* Out of memory: the warning is still printed, just not remembered. */
    char *copy = strdup(msg);
    if (copy)
        seen[nseen++] = copy;
    warnings++;
    if (!quiet) {
        /* The location prefix goes before "warning:", as compilers print it. */
        if (off > 0)
            fprintf(stderr, "%.*swarning: %s\n", off, msg, msg + off);
        else
            fprintf(stderr, "warning: %s\n", msg);
    }
    pthread_mutex_unlock(&error_lock);
}

void error_warn_at(src_loc loc, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    warn_v(loc, fmt, ap);
    va_end(ap);
}

void error_warn(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    warn_v((src_loc){0}, fmt, ap);
    va_end(ap);
}

int error_warning_count(void)
{
    return warnings;
}
int error_error_count(void)
{
    return errors;
}
void error_set_quiet(bool q)
{
    quiet = q;
}
