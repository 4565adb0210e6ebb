/* surface: the local geometry at a ray hit, and rays that leave surfaces. */
#ifndef SL_SURFACE_H
#define SL_SURFACE_H

#include "base/ray.h"
#include "scene/scene.h"

typedef struct surface {
    vec3 p;
    vec3 ng;   /* unit geometric normal on the shape's outside (its emitting side) */
    vec3 ns;   /* unit shading normal, same side as ng */
    vec3 dpdu; /* tangent along u (not normalised, may be zero) */
    vec3 dpdv; /* tangent along v (not normalised, may be zero) */
    vec2 uv;
    int shape, material, object, light;
} surface;

/* Fills *sf for hit h of ray r. */
void surface_from_hit(const scene *s, const ray *r, const hit *h, surface *sf);
/* surface_from_hit for shading with the hit's material: uv and dpdv are
 * computed only where the material reads them (materials_reads_uv, kept in
 * shape.uv_unread at load), else zero (meshes: where their frames are
 * cached); everything else is as surface_from_hit gives it. */
void surface_from_hit_shading(const scene *s, const ray *r, const hit *h, surface *sf);

/* A ray leaving sf in direction d (unit), its origin offset off the surface on
 * the side d goes. */
ray surface_spawn(const surface *sf, vec3 d);
/* A shadow ray from sf to the point q (on a surface with normal nq, or
 * nq = 0 for points in space) that stops just short of q. */
ray surface_spawn_to(const surface *sf, vec3 q, vec3 nq);
/* A shadow ray from sf towards direction d without end (distant lights). */
ray surface_spawn_inf(const surface *sf, vec3 d, float dist);

/* The geometric normal of triangle t of a mesh with the shape's orientation
 * rule (pbrt-v3: follows interpolated shading normals where given, else the
 * winding flipped by ReverseOrientation), in the mesh's own space. */
vec3 surface_triangle_normal(const shape *sh, size_t t, float b1, float b2, vec3 *ns_out);
/* Fills sh->tri_frame (mesh shapes, after their vertices are final): the
 * per-triangle part of surface_from_hit, computed once; it stays NULL if out
 * of memory (computed per hit then, the same values). */
void surface_prepare_mesh(shape *sh);

#endif
