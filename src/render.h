/* render: tiles over threads, deterministic per-pixel seeding, progress, and
 * writing the results. The same seed, spp and resolution give the same
 * image whatever the number of threads: each pixel is rendered whole by one
 * thread, its samples in order. */
#ifndef SL_RENDER_H
#define SL_RENDER_H

#include "film.h"
#include "scene.h"
#include "shadow_layers.h"

typedef struct render_options {
    const char *output; /* NULL: the Film's filename with extension .exr */
    int spp;            /* 0: the scene's */
    int threads;        /* 0: all cores */
    int width, height;  /* 0: the scene's */
    unsigned long long seed;
    bool quiet;
    bool plain;         /* no shadow-layer bookkeeping at all */
    bool squares;       /* keep sums of squares (error estimates) */
    bool previews;      /* write PNG previews beside the EXR */
    shadow_options shadow;
} render_options;

typedef struct render_result {
    film film;
    shadow_config shadow;
    bool has_shadow;
    int x0, y0;          /* the crop window's offset in the full image */
    int full_w, full_h;
    uint32_t spp;
    double seconds;
    unsigned long long samples, rays, shadow_rays, zero_connections;
} render_result;

/* Options with every field at its default. */
render_options render_options_default(void);

/* Renders s. The result's film holds the main layer and, unless plain, the
 * shadow layers of the casters the scene or the options name. */
sl_status render_scene(const scene *s, const render_options *o, render_result *out);
void render_result_free(render_result *r);

/* Writes the EXR (one multi-layer file, or one per layer when the scene's
 * shadow integrator says singlefile false) and PNG previews. */
sl_status render_write(const scene *s, const render_options *o, const render_result *r,
                       const char *path);

/* The default output path for s: the Film filename with extension .exr,
 * in the working directory. */
void render_default_output(const scene *s, char *buf, size_t n);

#endif
