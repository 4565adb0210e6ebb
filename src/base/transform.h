/* transform: 4x4 affine and projective transforms kept with their inverses,
 * in double precision (scene files chain many of them). */
#ifndef SL_TRANSFORM_H
#define SL_TRANSFORM_H

#include <stdbool.h>

#include "base/vecmath.h"

typedef struct transform {
    double m[4][4]; /* row-major: p' = m * p for column vectors */
    double inv[4][4];
} transform;

transform transform_identity(void);
transform transform_translate(double x, double y, double z);
transform transform_scale(double x, double y, double z);
/* Rotation by angle degrees about axis (right-handed, as pbrt's Rotate). */
transform transform_rotate(double angle_deg, double ax, double ay, double az);
/* pbrt's LookAt: a world-to-camera transform. Returns false if up is parallel
 * to the viewing direction or eye equals look. */
bool transform_look_at(const double eye[3], const double look[3], const double up[3],
                       transform *out);
/* The perspective projection of pbrt-v3 (fov in degrees, camera space to
 * screen space, z mapped to [0,1] between n and f). */
transform transform_perspective(double fov_deg, double n, double f);
/* From 16 numbers in pbrt's file order (column-major: m[j][i] = v[4i+j]).
 * Returns false if the matrix is singular. */
bool transform_from_pbrt(const double v[16], transform *out);
transform transform_compose(const transform *a, const transform *b); /* a * b */
transform transform_inverse(const transform *t);
bool transform_is_identity(const transform *t);
/* True if the transform flips handedness (negative determinant of the 3x3). */
bool transform_swaps_handedness(const transform *t);

vec3 transform_point(const transform *t, vec3 p);
vec3 transform_vector(const transform *t, vec3 v);
/* Normals go by the inverse transpose; the result is not normalised. */
vec3 transform_normal(const transform *t, vec3 n);
/* Same with the inverse transform. */
vec3 transform_point_inv(const transform *t, vec3 p);
vec3 transform_vector_inv(const transform *t, vec3 v);

#endif
