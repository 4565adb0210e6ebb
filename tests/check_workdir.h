/* check_workdir: command lines run in a test's scratch folder, and the files they leave there
 * compared bit for bit. Header-only; shared by the tests that drive the binary. */
#ifndef SL_CHECK_WORKDIR_H
#define SL_CHECK_WORKDIR_H

#include <stdbool.h>
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>

#include "io/exr.h"

/* Runs a shell command line in dir; its exit status, its stderr in err (n bytes at most). */
static inline int workdir_sh(const char *dir, const char *line, char *err, size_t n)
{
    char cmd[16384];
    snprintf(cmd, sizeof cmd, "cd %s && %s 2>%s/stderr.txt >%s/stdout.txt", dir, line, dir, dir);
    int st = system(cmd);
    char p[512];
    snprintf(p, sizeof p, "%s/stderr.txt", dir);
    FILE *f = fopen(p, "rb");
    size_t len = f ? fread(err, 1, n - 1, f) : 0;
    err[len] = '\0';
    if (f)
        fclose(f);
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

static inline bool workdir_exists(const char *dir, const char *name)
{
    char p[512];
    struct stat sb;
    snprintf(p, sizeof p, "%s/%s", dir, name);
    return stat(p, &sb) == 0;
}

static inline bool workdir_load(const char *dir, const char *name, exr_image *img)
{
    char p[512];
    snprintf(p, sizeof p, "%s/%s", dir, name);
    return exr_read(p, img) == SL_OK;
}

/* The same channels with the same bits (attributes not compared). */
static inline bool workdir_same_channels(const exr_image *a, const exr_image *b, const char *a_name,
                                         const char *b_name)
{
    bool ok = a->width == b->width && a->height == b->height && a->nchannels == b->nchannels;
    size_t n = ok ? (size_t)a->width * (size_t)a->height : 0;
    for (int c = 0; ok && c < a->nchannels; c++) {
        const float *o = exr_image_channel(b, a->names[c]);
        ok = o && memcmp(a->data[c], o, n * sizeof(float)) == 0;
        if (!ok && b_name)
            fprintf(stderr, "%s and %s: channel %s differs\n", a_name, b_name, a->names[c]);
    }
    return ok;
}

/* The same channels with the same bits and the same attributes, but the time and a partial
 * EXR's copy of all attributes (which holds the time too). */
static inline bool workdir_identical(const char *dir, const char *a_name, const char *b_name)
{
    exr_image a, b;
    memset(&a, 0, sizeof a);
    memset(&b, 0, sizeof b);
    bool ok = workdir_load(dir, a_name, &a) && workdir_load(dir, b_name, &b);
    ok = ok && a.nattrs == b.nattrs && workdir_same_channels(&a, &b, a_name, b_name);
    for (int i = 0; ok && i < a.nattrs; i++) {
        if (strcmp(a.attr_names[i], "shadowlayers.seconds") == 0 ||
            strcmp(a.attr_names[i], "shadowlayers.farm.attrs") == 0)
            continue;
        const char *o = exr_image_attr(&b, a.attr_names[i]);
        ok = o && strcmp(o, a.attr_values[i]) == 0;
        if (!ok)
            fprintf(stderr, "%s and %s: attribute %s differs (%s, %s)\n", a_name, b_name,
                    a.attr_names[i], a.attr_values[i], o ? o : "absent");
    }
    exr_image_free(&a);
    exr_image_free(&b);
    return ok;
}

#endif
