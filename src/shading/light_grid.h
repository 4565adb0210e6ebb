/* light_grid: light selection that follows the shading point, for the path
 * tracer's next-event estimation (pbrt-v3's SpatialLightDistribution). A
 * voxel grid over the scene's bounds (at most 64 voxels along its longest
 * side) holds one distribution over the lights per voxel, proportional to
 * each light's unoccluded incident radiance over its sampling pdf, averaged
 * over 32 fixed points and light samples in the voxel (at least 1/1000 of
 * the mean, so no light is starved). Voxels are built when first asked for;
 * a voxel's distribution depends only on the scene and the voxel, so
 * whichever thread builds it, images come out the same. Bidirectional path
 * tracing keeps choosing by power (lights_select). */
#ifndef SL_LIGHT_GRID_H
#define SL_LIGHT_GRID_H

#include "scene/scene.h"

typedef struct light_grid light_grid;

/* The grid for scene s (lights_prepare done). *out is NULL, with SL_OK, when
 * choosing by position cannot differ from choosing by power (fewer than two
 * lights); the functions below then choose by power. */
sl_status light_grid_create(const scene *s, light_grid **out);
void light_grid_free(light_grid *g);

/* Chooses a light for a point p with u: its index and its probability, or -1.
 * Thread-safe (may build p's voxel). */
int light_grid_select_any(light_grid *g, const scene *s, vec3 p, float u, float *pdf);
/* light_grid_select_any, with the scene of one light (lights_select's answer)
 * inline: it is on every shading point's path. */
static inline int light_grid_select(light_grid *g, const scene *s, vec3 p, float u, float *pdf)
{
    if (!g && s->nlights == 1 && !(s->light_select.integral <= 0)) {
        *pdf = 1;
        return 0;
    }
    return light_grid_select_any(g, s, p, u, pdf);
}
/* The probability that light_grid_select at p returns light l. */
float light_grid_pdf(light_grid *g, const scene *s, vec3 p, int l);

#endif
