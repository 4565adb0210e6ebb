/* path_layer: the shadow layer of a full light path, as a property of the
 * path (METHOD.md, "Shadow layers in bidirectional path tracing"), and the
 * probabilities of the skip decisions that each way of sampling it would
 * have made. Bidirectional path tracing joins a camera sub-path to a light
 * sub-path; this module knows nothing of how: it sees the joined path as
 * vertices from the camera (x_0) to the light (x_k), each with its shape, and
 * for each segment the casters that segment passes through.
 *
 * Layer of a path: alteration begins at its first scattering vertex on a
 * catcher x_a (0 < a < k); the segments after it are altered. The path
 * belongs to the main layer when no segment crosses a caster; to S_c when the
 * altered segments cross c and nothing else, no altered vertex (x_j, j > a)
 * lies on c and c is not a no-self-shadow caster at x_a; else to no layer.
 * The reference modes: the invisible one lets altered segments cross its
 * caster, the black-body one lets no altered vertex lie on it; both give the
 * main layer only.
 *
 * Decision factors: a strategy with t camera vertices traces segments
 * 0 .. t-2 from the camera, tests segment t-1 as a shadow ray (none when
 * t = k + 1) and traces the rest from the light in the ordinary scene.
 * Its density of the path in its layer is its ordinary density times
 * path_layer_factors()[t]: p for the skip at the first altered crossing of
 * a caster on a camera-traced segment, 1 - p for each scatter at a caster's
 * first altered encounter before any skip, 1 for a crossing on the shadow
 * ray, and 0 when a crossing lies on a light-traced segment or the camera
 * sub-path could not have made the path at all. */
#ifndef SL_PATH_LAYER_H
#define SL_PATH_LAYER_H

#include <stdint.h>

#include "layers/shadow_layers.h"

/* The joined path, x_0 (the camera) .. x_{n-1} (on a light). */
typedef struct path_layer_path {
    int n;
    const int *shape;      /* per vertex: its shape, -1 (camera, point light, direction) */
    const uint64_t *cross; /* per segment j (x_j to x_{j+1}): casters it passes through */
} path_layer_path;

typedef struct path_layer_class {
    shadow_dest dest;   /* layer (SL_MAIN, a caster, SL_NONE) and direct: the first crossing
                           is on the last segment */
    uint64_t scattered; /* casters of the altered scattering vertices (Scattered layers) */
} path_layer_class;

/* The layer of the path; with no configuration, the main layer. */
path_layer_class path_layer_classify(const shadow_config *c, const path_layer_path *p);

/* factor[t] for t = 1 .. p->n (the strategy with t camera vertices and
 * n - t light vertices), for the path in its layer (path_layer_classify).
 * factor[0] is unused. */
void path_layer_factors(const shadow_config *c, const path_layer_path *p, float *factor);

#endif
