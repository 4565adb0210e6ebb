/* bdpt: bidirectional path tracing (Veach 1997, chapter 10; PBR book 3rd
 * ed., 16.3). Each pixel sample traces a camera sub-path and a light
 * sub-path and joins every pair of their prefixes (s light vertices, t
 * camera vertices), including s = 0 (the camera path hits a light) and
 * t = 1 (light tracing: the light path is connected to the lens and splatted
 * to the film's pixel there). The strategies are combined with the power
 * heuristic through the ratio recursion over vertex densities. */
#ifndef SL_BDPT_H
#define SL_BDPT_H

#include "render/integrator.h"
#include "shading/camera.h"

/* What bdpt needs beside the path tracer's integrator settings. */
typedef struct bdpt_ctx {
    const integrator *it;
    const camera *cam;
    film *film; /* splats of light tracing (t = 1) go here; needs film_enable_splats */
    int x0, y0; /* the film's offset in the full image (crop) */
    filter_desc filter;
    float filter_norm; /* 1 / the filter's integral over its support (raster units) */
    /* Debug: >= 0 keeps the single strategy (only_s, only_t), unweighted. */
    int only_s, only_t;
} bdpt_ctx;

/* Per-thread vertex storage. */
typedef struct bdpt_scratch {
    struct bdpt_vertex *camera, *light;
    int ncam, nlight; /* capacity */
    /* A joined path for the shadow layers' classifier (layers/path_layer):
     * vertices' shapes, segments' crossed casters, strategies' factors. */
    int *shape;
    uint64_t *cross;
    float *factor;
} bdpt_scratch;

sl_status bdpt_ctx_init(bdpt_ctx *c, const integrator *it, const camera *cam, film *f, int x0,
                        int y0, filter_desc filter);
sl_status bdpt_scratch_init(bdpt_scratch *sc, int maxdepth);
void bdpt_scratch_free(bdpt_scratch *sc);

/* One pixel sample: camera ray r of weight w. Camera-side contributions go to
 * fs, light tracing to the film's splats. With the integrator's shadow
 * configuration, every contribution goes to the layers of its joined path
 * (layers/path_layer); skip_rng is the camera sub-path's stream for the skip
 * decisions, as the path tracer's. */
void bdpt_trace(const bdpt_ctx *c, ray r, float w, sampler *smp, rng *skip_rng, film_sample *fs,
                bdpt_scratch *sc, integrator_stats *st);

/* For tests: traces a camera sub-path from r; every prefix of it that ends
 * on an emitter is a full path. Each full path is split in every way a
 * strategy (s, t) could have produced it, the sub-paths' densities are
 * rebuilt as those strategies' sub-paths would hold them, and the MIS
 * weights of all of them are summed: *max_err gets the largest |sum - 1|
 * seen (it is not lowered). Returns the number of full paths checked. */
int bdpt_check_mis(const bdpt_ctx *c, ray r, sampler *smp, rng *skip_rng, bdpt_scratch *sc,
                   double *max_err);

#endif
