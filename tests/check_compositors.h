/* check_compositors: what the compositor tests share: a temporary folder,
 * running commands in it, rendering tests/scenes/casters_splits.pbrt (two
 * casters, one named "Glass.001", two lights, every split, a Samples
 * channel) in either channel-name scheme, and comparing EXRs. */
#ifndef SL_CHECK_COMPOSITORS_H
#define SL_CHECK_COMPOSITORS_H

#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include "io/exr.h"

static char cc_dir[256];
static const char *cc_binary, *cc_source;

/* Runs a shell command in the folder; its exit status (-1 when killed). */
static inline int cc_sh(const char *cmd)
{
    char full[16384];
    snprintf(full, sizeof full, "cd %s && %s", cc_dir, cmd);
    int st = system(full);
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

/* Whether a program is on PATH. */
static inline bool cc_have(const char *prog)
{
    char cmd[512];
    snprintf(cmd, sizeof cmd, "command -v %s >/dev/null 2>&1", prog);
    int st = system(cmd);
    return WIFEXITED(st) && WEXITSTATUS(st) == 0;
}

static inline const char *cc_path(const char *name)
{
    static char bufs[8][1024];
    static int next;
    char *b = bufs[next++ % 8];
    if (snprintf(b, sizeof bufs[0], "%s/%s", cc_dir, name) >= (int)sizeof bufs[0])
        b[0] = '\0'; /* never found */
    return b;
}

/* SL_BINARY and SL_SOURCE_DIR and a fresh folder; false: skip. */
static inline bool cc_setup(const char *tag)
{
    cc_binary = getenv("SL_BINARY");
    cc_source = getenv("SL_SOURCE_DIR");
    if (!cc_binary || !cc_source) {
        printf("SL_BINARY or SL_SOURCE_DIR is not set; skipped\n");
        return false;
    }
    snprintf(cc_dir, sizeof cc_dir, "/tmp/sl_%s_XXXXXX", tag);
    return mkdtemp(cc_dir) != NULL;
}

/* Removes the folder when every check passed (kept to look at otherwise). */
static inline void cc_cleanup(int failures)
{
    char cmd[512];
    if (failures == 0 && cc_dir[0] && strncmp(cc_dir, "/tmp/sl_", 8) == 0) {
        snprintf(cmd, sizeof cmd, "rm -rf '%s'", cc_dir);
        if (system(cmd) != 0)
            fprintf(stderr, "could not remove %s\n", cc_dir);
    }
}

/* Renders the test scene to out (scheme "compositor" or "paper"). */
static inline bool cc_render(const char *out, const char *scheme)
{
    char cmd[4096];
    snprintf(cmd, sizeof cmd,
             "%s render %s/tests/scenes/casters_splits.pbrt -o %s --quiet --no-preview --seed 3 "
             "--split-lights --split-direct --scattered --target-noise 0.3 --min-spp 2 "
             "--max-spp 8 --channel-names %s",
             cc_binary, cc_source, out, scheme);
    return cc_sh(cmd) == 0;
}

static inline bool cc_read(const char *name, exr_image *img)
{
    return exr_read(cc_path(name), img) == SL_OK;
}

/* Largest |a - b| over channels R, G, B of two EXRs of one size; INFINITY
 * when they cannot be compared. */
static inline double cc_max_diff_rgb(const exr_image *a, const exr_image *b)
{
    if (a->width != b->width || a->height != b->height)
        return INFINITY;
    static const char *const rgb[3] = {"R", "G", "B"};
    double worst = 0;
    size_t n = (size_t)a->width * (size_t)a->height;
    for (int c = 0; c < 3; c++) {
        const float *x = exr_image_channel(a, rgb[c]), *y = exr_image_channel(b, rgb[c]);
        if (!x || !y)
            return INFINITY;
        for (size_t i = 0; i < n; i++) {
            double d = fabs((double)x[i] - (double)y[i]);
            if (!(d <= worst))
                worst = d;
        }
    }
    return worst;
}

#endif
