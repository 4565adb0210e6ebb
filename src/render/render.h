/* render: one render of a scene, from the options to the film's sums.
 *
 * render.c sets it up; render/passes runs the passes over tiles and threads,
 * render/adaptive decides when a pixel stops, render/checkpoint keeps the
 * state on disk, render/output writes the EXR and previews.
 *
 * A render is a series of passes; each brings every pixel still active up to
 * the pass's sample count. A pixel's samples are always summed in index
 * order by one thread, and an adaptive pixel decides whether to stop only
 * after fixed sample counts (min_spp, then +25% each time), from its own sums.
 * So the film is a function of the settings and each pixel's final count
 * alone: the same whatever the thread count, the pass sizes (which follow
 * the clock to keep checkpoints and time budgets on schedule), and whether
 * the render was interrupted and resumed from a checkpoint. */
#ifndef SL_RENDER_H
#define SL_RENDER_H

#include <signal.h>

#include "trace/film.h"
#include "scene/scene.h"
#include "layers/shadow_layers.h"
#include "render/integrator.h"

/* At most this many rendering threads. */
#define RENDER_MAX_THREADS 1024

enum { RENDER_SCENE_INTEGRATOR, RENDER_PATH, RENDER_BDPT };
enum { RENDER_LIGHTS_SCENE, RENDER_LIGHTS_SPATIAL, RENDER_LIGHTS_POWER };

typedef struct render_options {
    const char *output; /* NULL: the Film's filename with extension .exr */
    int spp;            /* 0: the scene's */
    int threads;        /* 0: all cores */
    int width, height;  /* 0: the scene's */
    unsigned long long seed;
    bool quiet;
    bool plain;   /* no shadow-layer bookkeeping at all */
    bool squares; /* keep sums of squares (error estimates) of every layer */
    /* Keep sums of squares only of the layers adaptive sampling judges (the image and each
     * Shadow.c): what --stats reports errors of, at a fraction of the memory. */
    bool judged_squares;
    bool previews; /* write PNG previews beside the EXR */
    shadow_options shadow;
    int integrator; /* 0: the scene's; RENDER_PATH or RENDER_BDPT override it */
    /* The path tracer's next-event light choice: RENDER_LIGHTS_SCENE (0: the Integrator's
     * "lightsamplestrategy", by default spatial), RENDER_LIGHTS_SPATIAL (by the shading
     * point: shading/light_grid) or RENDER_LIGHTS_POWER (by power alone) */
    int light_sampler;
    /* bdpt debug: >= 0 keeps the single strategy (bdpt_s light vertices, bdpt_t camera
     * vertices), unweighted: each is unbiased on its own */
    int bdpt_s, bdpt_t;
    double time_budget; /* > 0: render whole passes until this many seconds are spent */
    /* > 0: per-pixel adaptive sampling: a pixel stops when the standard error of its image
     * is under target_noise times its value, and that of each of its shadow layers under
     * target_noise times the unshadowed value |I| + |S|. Implies squares. */
    float target_noise;
    int min_spp;             /* adaptive: samples before the first decision (0: 16) */
    int max_spp;             /* adaptive: at most this many (0: spp if given, else 1024) */
    const char *checkpoint;  /* keep a checkpoint in this file (NULL: none) */
    double checkpoint_every; /* seconds between checkpoints (default 60; 0: every pass) */
    const char *resume;      /* continue from this checkpoint */
    /* Non-zero (set by a signal handler): finish the samples in flight, then return the
     * image reached so far with `interrupted` set. NULL: never. */
    volatile sig_atomic_t *stop;
    /* Render farms (render/tiles, render/partial): part > 0 renders only the tiles of part
     * `part` of `nparts`; sample_end > 0 renders only sample indices [sample_begin,
     * sample_end) of every pixel. Either writes a partial EXR for `shadowlayers merge`. */
    int part, nparts;
    uint32_t sample_begin, sample_end;
} render_options;

typedef struct render_result {
    film film;
    shadow_config shadow;
    bool has_shadow;
    int x0, y0; /* the crop window's offset in the full image */
    int full_w, full_h;
    uint32_t spp;     /* the most samples a pixel has */
    uint32_t spp_min; /* the fewest */
    uint32_t spp_cap; /* no pixel could take more */
    int threads;      /* rendering threads used */
    uint32_t *counts; /* samples of each pixel, row by row */
    bool adaptive;
    bool interrupted; /* stopped by options.stop before the end */
    int passes;
    double seconds;                   /* rendering time over every session of a resumed render */
    double over_budget;               /* time budget: seconds the last pass finished late */
    unsigned long long pixels_at_max; /* adaptive: pixels stopped by max_spp */
    /* samples traced; rays of all kinds; shadow rays (light connections) and those that
     * reach no layer; camera paths and their lengths (bounces) */
    unsigned long long samples, rays, shadow_rays, zero_connections, paths;
    unsigned long long length_hist[INTEGRATOR_LENGTH_BINS];
    /* The scene and the settings that decide the samples' values, without the part and
     * the sample range: parts that may be merged have the same one. */
    uint64_t fingerprint;
    uint32_t pattern_spp; /* the sampler's samples per pixel (its pattern) */
} render_result;

/* Options with every field at its default. */
render_options render_options_default(void);

/* Renders s. The result's film holds the main layer and, unless plain, the
 * shadow layers of the casters the scene or the options name. With resume,
 * a checkpoint that does not match (corrupt, another scene, other settings)
 * is refused before anything is rendered or written. An interrupted render
 * returns SL_OK with r->interrupted set. */
sl_status render_scene(const scene *s, const render_options *o, render_result *out);
void render_result_free(render_result *r);

/* Writing the results: render/output.h. */

#endif
