/* fuzz: what the libFuzzer targets share (header-only; each target is one
 * file). Inputs are written into a scratch directory made once per process,
 * which also holds the small files a scene may refer to (inc.pbrt, mesh.ply,
 * tex.png, tex.tga, tex.pfm, tex.exr), so Include, PLY and texture look-ups
 * resolve there. Every target checks the readers' contract: a call that fails
 * has reported an error (error_error_count grew), else it aborts. */
#ifndef SL_FUZZ_H
#define SL_FUZZ_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <fcntl.h>
#include <unistd.h>

#include "base/error.h"
#include "io/exr.h"
#include "io/image_cache.h"
#include "io/pngio.h"
#include "load/builder.h"

int LLVMFuzzerInitialize(int *argc, char ***argv);
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static char fuzz_scratch[64];

static inline void fuzz_put(const char *name, const void *data, size_t size)
{
    char p[256];
    snprintf(p, sizeof p, "%s/%s", fuzz_scratch, name);
    FILE *f = fopen(p, "wb");
    if (!f || fwrite(data, 1, size, f) != size || fclose(f) != 0)
        abort(); /* the harness itself failed: not a finding */
}

/* Writes the input to scratch/name; returns its path (static storage). */
static inline const char *fuzz_input(const char *name, const uint8_t *data, size_t size)
{
    static char p[256];
    fuzz_put(name, data, size);
    snprintf(p, sizeof p, "%s/%s", fuzz_scratch, name);
    return p;
}

static const char fuzz_inc_pbrt[] =
    "Material \"matte\" \"rgb Kd\" [0.5 0.5 0.5]\nShape \"sphere\" \"float radius\" 0.5\n";
static const char fuzz_mesh_ply[] = "ply\nformat ascii 1.0\nelement vertex 4\nproperty float "
                                    "x\nproperty float y\nproperty float z\nproperty float "
                                    "u\nproperty float v\nelement face 1\nproperty list uchar int "
                                    "vertex_indices\nend_header\n-1 -1 0 0 0\n1 -1 0 1 0\n1 1 0 "
                                    "1 1\n-1 1 0 0 1\n4 0 1 2 3\n";
/* A tiny scene every command can render at once. */
static const char fuzz_tiny_pbrt[] =
    "Film \"image\" \"integer xresolution\" 4 \"integer yresolution\" 3 \"string filename\" "
    "\"tiny.exr\"\nSampler \"random\" \"integer pixelsamples\" 1\nLookAt 0 0 5 0 0 0 0 1 0\n"
    "Camera \"perspective\" \"float fov\" 40\nIntegrator \"shadow\" \"string casters\" "
    "[\"Ball\"]\nWorldBegin\nLightSource \"point\" \"point from\" [2 2 2] \"rgb I\" [10 10 "
    "10]\nMaterial \"identifier\" \"string identifier\" \"Ball\" \"string material\" "
    "\"matte\"\nShape \"sphere\" \"float radius\" 0.5\nMaterial \"matte\"\nShape \"plymesh\" "
    "\"string filename\" \"mesh.ply\"\n";

static inline void fuzz_cleanup(void)
{
    char cmd[128];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", fuzz_scratch);
    if (system(cmd) != 0)
        fprintf(stderr, "fuzz: could not remove %s\n", fuzz_scratch);
}

/* Makes the scratch directory and its files, and silences warnings. */
static inline void fuzz_setup(void)
{
    if (fuzz_scratch[0])
        return;
    snprintf(fuzz_scratch, sizeof fuzz_scratch, "/tmp/slfuzz.XXXXXX");
    if (!mkdtemp(fuzz_scratch))
        abort();
    atexit(fuzz_cleanup);
    error_set_quiet(true);
    fuzz_put("inc.pbrt", fuzz_inc_pbrt, sizeof fuzz_inc_pbrt - 1);
    fuzz_put("mesh.ply", fuzz_mesh_ply, sizeof fuzz_mesh_ply - 1);
    fuzz_put("tiny.pbrt", fuzz_tiny_pbrt, sizeof fuzz_tiny_pbrt - 1);
    static const char pfm[] = "PF\n2 1\n-1\n";
    float px[6] = {0.1f, 0.2f, 0.3f, 0.4f, 0.5f, 0.6f};
    char pbuf[64];
    memcpy(pbuf, pfm, sizeof pfm - 1);
    memcpy(pbuf + sizeof pfm - 1, px, sizeof px);
    fuzz_put("tex.pfm", pbuf, sizeof pfm - 1 + sizeof px);
    /* Uncompressed 2x1 true-colour TGA. */
    const unsigned char tga[18 + 6] = {0, 0, 2, 0, 0,  0, 0,  0,  0,  0,  0,  0,
                                       2, 0, 1, 0, 24, 0, 10, 20, 30, 40, 50, 60};
    fuzz_put("tex.tga", tga, sizeof tga);
    char p[256];
    const unsigned char rgb[6] = {10, 20, 30, 200, 100, 50};
    snprintf(p, sizeof p, "%s/tex.png", fuzz_scratch);
    if (pngio_write_rgb8(p, 2, 1, rgb) != SL_OK)
        abort();
    const float img[6] = {0.5f, 0.25f, 1.0f, 2.0f, 0.0f, 0.125f};
    const float sh[6] = {0.1f, 0.1f, 0.1f, 0.2f, 0.2f, 0.2f};
    exr_layer layers[2] = {{"", 3, img}, {"Shadow.Ball", 3, sh}};
    snprintf(p, sizeof p, "%s/tex.exr", fuzz_scratch);
    if (exr_write(p, 2, 1, layers, 2, NULL, 0) != SL_OK)
        abort();
}

/* Aborts (a finding) when st is an error that nothing reported. */
static inline void fuzz_reported(sl_status st, int errors_before)
{
    if (st != SL_OK && error_error_count() == errors_before) {
        fputs("fuzz: failed without reporting an error\n", stderr);
        abort();
    }
}

/* The input loaded as a scene file in the scratch directory; a failure must
 * have been reported. */
static inline sl_status fuzz_load_scene(const uint8_t *data, size_t size, scene *s)
{
    const char *path = fuzz_input("scene.pbrt", data, size);
    int errors = error_error_count();
    sl_status st = builder_load_file(path, s);
    fuzz_reported(st, errors);
    return st;
}

/* The file as image textures read it: colour (sRGB decoded, repeat) and
 * float (linear, clamp) pyramids through the image cache, a few filtered
 * lookups in each, then released (so the next input is read again). */
static inline void fuzz_texture(const char *path)
{
    for (int k = 0; k < 2; k++) {
        int errors = error_error_count();
        const image_mip *m =
            image_cache_get(path, k == 1, k == 0, k == 0 ? IMAGE_WRAP_REPEAT : IMAGE_WRAP_CLAMP);
        fuzz_reported(m ? SL_OK : SL_ERROR, errors);
        if (!m)
            continue;
        const float st[4][3] = {
            {0.5f, 0.5f, 0.0f}, {-0.3f, 1.7f, 0.01f}, {0.1f, 0.9f, 0.5f}, {1e9f, -1e9f, 2.0f}};
        for (int i = 0; i < 4; i++) {
            vec3 v = image_mip_lookup(m, v2(st[i][0], st[i][1]), st[i][2]);
            v = v3_add(v, image_mip_bilinear(m, 0, v2(st[i][0], st[i][1])));
            (void)v;
        }
        image_cache_release(m);
    }
}

/* Runs fn with the scratch directory as the working directory, then comes
 * back (libFuzzer and the replay driver name their files relative to it). */
static inline int fuzz_in_scratch(int (*fn)(void *), void *arg)
{
    int here = open(".", O_RDONLY | O_DIRECTORY);
    if (here < 0 || chdir(fuzz_scratch) != 0)
        abort();
    int rc = fn(arg);
    if (fchdir(here) != 0)
        abort();
    close(here);
    return rc;
}

#endif
