/* fileio: the few file operations every reader and writer shares.
 *
 * Inputs come from other people: a reader takes whole regular files up to a
 * stated size, checked before anything is allocated. Outputs are written to
 * a temporary file beside the target, made durable, and renamed over it, so
 * an interrupted or failed write never leaves a partial file behind nor
 * deletes an existing one. Every error is reported once, naming the file. */
#ifndef SL_FILEIO_H
#define SL_FILEIO_H

#include <stddef.h>
#include <stdio.h>

#include "base/error.h"

/* Reads the whole of `path`, which must be a regular file of at most
 * max_size bytes. *data gets size + 1 bytes, the last one 0 (text readers can
 * treat it as a C string); free it with free(). On error *data is NULL. */
sl_status fileio_read(const char *path, size_t max_size, unsigned char **data, size_t *size);
/* fileio_read with its error reported at `where` (the directive that names
 * the file, say); a zero src_loc reports without a location. */
sl_status fileio_read_at(src_loc where, const char *path, size_t max_size, unsigned char **data,
                         size_t *size);

/* Opens `path` for streamed reading under fileio_read's checks (a regular
 * file of at most max_size bytes, *size), for files too large to hold twice;
 * close *fp with fclose. On error *fp is NULL. */
sl_status fileio_open_read(const char *path, size_t max_size, FILE **fp, size_t *size);

/* NULL when `path` names a regular file, else why not ("is a directory",
 * "not a regular file" or strerror's text), for readers that report the
 * reason themselves at a better place. */
const char *fileio_why_not_regular(const char *path);
/* "<path>.tmp.<pid>" in a new allocation (free it), or NULL after an
 * out-of-memory report. */
char *fileio_temp_path(const char *path);
/* Makes the finished temporary file durable (fsync) and renames it over
 * `path`; on any failure the temporary file is removed. */
sl_status fileio_commit(const char *tmp, const char *path);
/* Removes an unfinished temporary file (errors ignored: it may not exist). */
void fileio_discard(const char *tmp);

/* `name` as written in `file` (a scene or Include file): absolute names as
 * they are, relative ones relative to the folder of `file`. A new allocation,
 * or NULL after an out-of-memory report. */
char *fileio_resolve(const char *file, const char *name);

#endif
