/* accel: every ray query, through Embree 3.
 *
 * Top-level shapes are Embree geometries of the world scene; ObjectBegin
 * prototypes are scenes of their own, placed by instance geometries. Spheres
 * and disks are exact user geometries. A query may carry a filter that sees
 * every candidate hit in traversal order of the same single traversal and can
 * pass through it; this is how shadow layers skip casters without re-tracing. */
#ifndef SL_ACCEL_H
#define SL_ACCEL_H

#include "base/ray.h"
#include "scene/scene.h"

typedef struct accel accel;

/* Decides for a candidate surface whether it stops the ray (true) or is
 * passed through (false). Called from inside the traversal, possibly out of
 * distance order, and more than once for the same surface point (on shared
 * triangle edges): callers that record candidates must deduplicate. */
typedef bool (*accel_filter_fn)(void *user, int shape_idx, int inst_idx, float t);

typedef struct accel_filter {
    accel_filter_fn accept;
    void *user;
} accel_filter;

/* Builds the Embree scenes for s, which must outlive the accel. */
sl_status accel_build(const scene *s, accel **out);
void accel_free(accel *a);

/* Closest accepted hit in (r->tmin, r->tmax); false if none. filter may be NULL. */
bool accel_intersect(const accel *a, const ray *r, hit *h, const accel_filter *filter);
/* True if any accepted surface lies in (r->tmin, r->tmax). Medium boundaries
 * (below) never occlude. */
bool accel_occluded(const accel *a, const ray *r, const accel_filter *filter);

/* Scenes with media: top-level surfaces without material are medium
 * boundaries, kept apart. accel_intersect finds them too (continuation rays
 * cross them); accel_intersect_surface and accel_occluded do not (shadow rays
 * pass them, as in pbrt-v3's volpath); accel_intersect_boundary finds only
 * them. Without media there are none, and surfaces without material block
 * shadow rays as in pbrt-v3's path integrator. */
bool accel_has_boundaries(const accel *a);
bool accel_intersect_surface(const accel *a, const ray *r, hit *h, const accel_filter *filter);
bool accel_intersect_boundary(const accel *a, const ray *r, hit *h);

/* Packets: the closest hits of n <= 16 rays at once (no filter), for
 * coherent rays; found[i] false where ray i hit nothing. Only for scenes
 * where accel_packets_ok: no alpha textures, no instances, no medium
 * boundaries (hits are then bitwise those of accel_intersect). */
bool accel_packets_ok(const accel *a);
void accel_intersect_packet(const accel *a, const ray *r, int n, hit *h, bool *found);

#endif
