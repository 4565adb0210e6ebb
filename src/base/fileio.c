#include "base/fileio.h"

#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

sl_status fileio_read(const char *path, size_t max_size, unsigned char **data, size_t *size)
{
    return fileio_read_at((src_loc){0}, path, max_size, data, size);
}

/* Opens `path` for reading if it is a regular file of at most max_size bytes. */
static sl_status open_regular(src_loc where, const char *path, size_t max_size, int *fd_out,
                              size_t *size)
{
    int fd = open(path, O_RDONLY);
    if (fd < 0)
        return error_at(where, "cannot read '%s': %s", path, strerror(errno));
    struct stat st;
    if (fstat(fd, &st) != 0) {
        int e = errno;
        close(fd);
        return error_at(where, "cannot read '%s': %s", path, strerror(e));
    }
    if (!S_ISREG(st.st_mode)) {
        close(fd);
        return error_at(where, "cannot read '%s': %s", path,
                        S_ISDIR(st.st_mode) ? "is a directory" : "not a regular file");
    }
    if ((unsigned long long)st.st_size > max_size) {
        close(fd);
        return error_at(where, "cannot read '%s': %lld bytes, more than the limit of %zu", path,
                        (long long)st.st_size, max_size);
    }
    *fd_out = fd;
    *size = (size_t)st.st_size;
    return SL_OK;
}

sl_status fileio_open_read(const char *path, size_t max_size, FILE **fp, size_t *size)
{
    *fp = NULL;
    *size = 0;
    int fd = -1;
    if (open_regular((src_loc){0}, path, max_size, &fd, size) != SL_OK)
        return SL_ERROR;
    *fp = fdopen(fd, "rb");
    if (!*fp) {
        int e = errno;
        close(fd);
        return error_msg("cannot read '%s': %s", path, strerror(e));
    }
    return SL_OK;
}

sl_status fileio_read_at(src_loc where, const char *path, size_t max_size, unsigned char **data,
                         size_t *size)
{
    *data = NULL;
    *size = 0;
    int fd = -1;
    size_t n = 0;
    if (open_regular(where, path, max_size, &fd, &n) != SL_OK)
        return SL_ERROR;
    unsigned char *b = malloc(n + 1);
    if (!b) {
        close(fd);
        return error_at(where, "cannot read '%s': out of memory", path);
    }
    size_t got = 0;
    while (got < n) {
        ssize_t r = read(fd, b + got, n - got);
        if (r < 0 && errno == EINTR)
            continue;
        if (r <= 0)
            break;
        got += (size_t)r;
    }
    close(fd);
    if (got != n) {
        free(b);
        return error_at(where, "cannot read '%s': read error (file changed while read?)", path);
    }
    b[n] = 0;
    *data = b;
    *size = n;
    return SL_OK;
}

const char *fileio_why_not_regular(const char *path)
{
    struct stat st;
    if (stat(path, &st) != 0)
        return strerror(errno);
    if (!S_ISREG(st.st_mode))
        return S_ISDIR(st.st_mode) ? "is a directory" : "not a regular file";
    return NULL;
}

char *fileio_temp_path(const char *path)
{
    size_t len = strlen(path) + 32;
    char *tmp = malloc(len);
    if (!tmp) {
        error_msg("cannot write '%s': out of memory", path);
        return NULL;
    }
    snprintf(tmp, len, "%s.tmp.%ld", path, (long)getpid());
    return tmp;
}

sl_status fileio_commit(const char *tmp, const char *path)
{
    int fd = open(tmp, O_RDWR);
    bool ok = fd >= 0 && fsync(fd) == 0;
    int e = errno;
    if (fd >= 0)
        close(fd);
    if (ok && rename(tmp, path) == 0)
        return SL_OK;
    if (ok)
        e = errno;
    unlink(tmp);
    return error_msg("cannot write '%s': %s", path, strerror(e));
}

void fileio_discard(const char *tmp)
{
    if (tmp)
        unlink(tmp);
}

char *fileio_resolve(const char *file, const char *name)
{
    const char *slash = file ? strrchr(file, '/') : NULL;
    size_t dir = (name[0] == '/' || !slash) ? 0 : (size_t)(slash - file) + 1;
    size_t len = dir + strlen(name) + 1;
    char *out = malloc(len);
    if (!out) {
        error_msg("cannot open '%s': out of memory", name);
        return NULL;
    }
    if (dir)
        memcpy(out, file, dir);
    memcpy(out + dir, name, len - dir);
    return out;
}
