/* shapes: pbrt-v3 shapes that are rendered as triangle meshes, built from
 * their parameters in object space, and the parameters of the exact sphere
 * and disk (which accel intersects as they are).
 *
 * trianglemesh "point P", "integer indices" (optional for one triangle),
 *             "normal N" and "float uv" (or "st") per vertex.
 * plymesh     the PLY file "filename", relative to the scene file.
 * loopsubdiv  Loop subdivision with pbrt-v3's rules ("levels", else
 *             "nlevels", default 3), vertices pushed to pbrt's limit
 *             positions, limit normals as N. The control vertices that
 *             faces use come first in the output, in their input order.
 * cylinder, cone, paraboloid, hyperboloid
 *             pbrt's parametric surfaces sampled on a (u, v) grid:
 *             ceil(128 * phimax / 360) steps around; 1 step along for the
 *             cylinder and the cone (ruled: the quads are planar), 32 for the
 *             paraboloid and the hyperboloid, spaced at equal arc length
 *             along the meridian. Exact surface points, normals
 *             normalize(dp/du x dp/dv) as pbrt (outward for the defaults), and
 *             pbrt's (u, v) as uv. Triangles with coincident corners (apexes)
 *             are left out.
 * heightfield nu x nv grid over [0,1]^2 with heights Pz, uv, no N (as pbrt).
 * curve       Bezier / b-spline curves of degree 2 or 3 as strips of
 *             triangles (camera independent). "ribbon" uses N; "flat" and
 *             "cylinder", which pbrt turns towards each ray, get a fixed
 *             orientation (a warning, once): the width direction starts
 *             perpendicular to the curve and to the object-space axis least
 *             aligned with it, and is parallel-transported along the curve.
 *             uv is (u along each segment, v across). */
#ifndef SL_SHAPES_H
#define SL_SHAPES_H

#include "pbrt/params.h"
#include "scene/ply.h"
#include "scene/scene.h"

/* What the module remembers between the shapes of one scene; its owner
 * zeroes it at the start of each scene. */
typedef struct shapes_state {
    bool curve_warned; /* the approximation of flat and cylinder curves was reported */
} shapes_state;

/* The exact shapes: sh's radius, zmin/zmax or inner radius and height, and
 * phimax from params; an error when they leave no surface. */
sl_status shapes_sphere(param_list *params, src_loc loc, shape *sh);
sl_status shapes_disk(param_list *params, src_loc loc, shape *sh);

/* The world-space area of triangle t of mesh sh. */
float shapes_triangle_area(const shape *sh, size_t t);

/* Builds the mesh of shape `type` from params into *out (object space; the
 * caller frees it with ply_mesh_free). *supported is false, with nothing
 * built, for types this module does not know. Errors are reported at loc or
 * at the offending parameter; on error *out is zeroed. The mesh may have no
 * triangles (a degenerate curve); P and indices are never NULL. */
sl_status shapes_create_mesh(shapes_state *state, const char *type, param_list *params, src_loc loc,
                             ply_mesh *out, bool *supported);

/* Whether ReverseOrientation should negate the N of a mesh built for `type`:
 * pbrt flips the normals of its analytic shapes (cylinder, cone, paraboloid,
 * hyperboloid, curve) but ignores ReverseOrientation on triangle meshes that
 * have shading normals (loopsubdiv). */
bool shapes_reverse_flips_normals(const char *type);

#endif
