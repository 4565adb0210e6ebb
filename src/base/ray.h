/* ray: a ray segment and the record of where it hit a surface.
 *
 * Plain data shared by the camera, the surface geometry and the ray queries,
 * so that none of them needs the accelerator to describe a ray. */
#ifndef SL_RAY_H
#define SL_RAY_H

#include "base/vecmath.h"

typedef struct ray {
    vec3 o, d;
    float tmin, tmax;
} ray;

typedef struct hit {
    float t;
    int shape;    /* index into scene.shapes */
    int instance; /* index into scene.instances, -1 for top-level shapes */
    unsigned prim;
    float u, v; /* triangle barycentrics of vertices 1 and 2 */
} hit;

#endif
