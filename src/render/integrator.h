/* integrator: unidirectional path tracing with next-event estimation and
 * multiple importance sampling, in named stages. With a shadow configuration
 * the same paths also estimate every caster's shadow layer (METHOD.md); the
 * bookkeeping lives in shadow_layers. */
#ifndef SL_INTEGRATOR_H
#define SL_INTEGRATOR_H

#include "trace/accel.h"
#include "trace/film.h"
#include "base/sampler.h"
#include "scene/scene.h"
#include "layers/shadow_layers.h"
#include "shading/light_grid.h"

typedef struct integrator {
    const scene *s;
    const accel *a;
    const shadow_config *shadow; /* NULL: plain path tracing, no layer bookkeeping */
    int maxdepth;
    float rrthreshold;
    bool direct_only;
    float pixel_spread; /* angle a pixel subtends at the camera: ray-cone texture footprints */
    light_grid *lights; /* next-event light selection by position; NULL: by power */
} integrator;

/* Bins of the path length histogram; the last holds every longer path. */
#define INTEGRATOR_LENGTH_BINS 32

typedef struct integrator_stats {
    unsigned long long paths, rays, shadow_rays, zero_connections;
    /* paths by their number of bounces (pa.depth at the end) */
    unsigned long long length_hist[INTEGRATOR_LENGTH_BINS];
} integrator_stats;

/* A camera ray's closest hit, found beforehand (with others, as a packet). */
typedef struct integrator_first {
    hit h;
    bool found;
} integrator_first;

/* Traces one camera path with camera weight w, adding its contributions to fs.
 * skip_rng is the shadow layers' own random stream. first, if not NULL, is the
 * camera ray's closest hit as accel_intersect finds it without a filter; it
 * is used where the path would trace just that (not in scenes with media). */
void integrator_trace(const integrator *it, ray r, float w, const integrator_first *first,
                      sampler *smp, rng *skip_rng, film_sample *fs, integrator_stats *st);

#endif
