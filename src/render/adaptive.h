/* adaptive: when a pixel stops taking samples.
 *
 * Every render has a cap (no pixel goes past it: --spp, the scene's spp, or
 * --max-spp). With --target-noise, a pixel also stops once its image and each
 * of its shadow layers are under the target noise, judged only at fixed
 * sample counts (min_spp, then 25% more each time) from the pixel's own
 * sums: so the decision does not depend on threads, pass sizes or resuming. */
#ifndef SL_ADAPTIVE_H
#define SL_ADAPTIVE_H

#include <stdint.h>

#include "base/sampler.h"
#include "layers/shadow_layers.h"
#include "render/render.h"
#include "trace/film.h"

/* Without --spp, adaptive sampling stops a pixel at this many at the latest. */
#define ADAPTIVE_DEFAULT_MAX_SPP 1024u
/* Without --min-spp, the first decision comes after this many. */
#define ADAPTIVE_DEFAULT_MIN_SPP 16u
/* A time budget without --spp renders up to this many samples per pixel. */
#define ADAPTIVE_BUDGET_CAP (1u << 24)

typedef struct adaptive {
    bool on;                        /* --target-noise given */
    double noise;                   /* the target relative standard error */
    uint32_t min_spp;               /* the first decision's count */
    uint32_t cap;                   /* no pixel goes past this many samples */
    int layers[1 + SL_MAX_CASTERS]; /* layers whose noise is judged: 0 and each Shadow.c */
    int nlayers;
} adaptive;

/* The policy of options o; sets sd's samples per pixel to what o asks. */
void adaptive_init(adaptive *a, const render_options *o, sampler_desc *sd);
/* Judges the shadow layers of c too (not for references, which have none). */
void adaptive_add_layers(adaptive *a, const shadow_config *c);
/* The first decision count above n. */
uint32_t adaptive_next_decision(const adaptive *a, uint32_t n);
/* Pixel (x, y) of f, with n samples, is under the target noise. */
bool adaptive_converged(const adaptive *a, const film *f, int x, int y, uint32_t n);

#endif
