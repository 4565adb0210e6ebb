#include "render/volume.h"

#include <math.h>

#include "shading/medium.h"

/* Boundaries a shadow ray may cross, against loops on degenerate geometry. */
#define MAX_CROSSINGS 64

int volume_medium_after(const scene *s, const surface *sf, vec3 d, int current)
{
    const shape *sh = &s->shapes[sf->shape];
    if (sh->medium_inside == sh->medium_outside)
        return current;
    return v3_dot(d, sf->ng) > 0 ? sh->medium_outside : sh->medium_inside;
}

vec3 volume_transmittance(const scene *s, const accel *a, int m, ray r, rng *g)
{
    vec3 T = v3s(1);
    float tmax = r.tmax;
    for (int k = 0;; k++) {
        hit h;
        bool crossed = k < MAX_CROSSINGS && accel_intersect_boundary(a, &r, &h);
        ray seg = r;
        seg.tmax = crossed ? h.t : tmax;
        if (m >= 0)
            T = v3_mul(T, medium_transmittance(&s->media[m], &seg, g));
        if (!crossed || v3_is_black(T))
            return T;
        surface sf;
        surface_from_hit(s, &r, &h, &sf);
        m = volume_medium_after(s, &sf, r.d, m);
        /* on along the same ray, just past the boundary */
        r.tmin = h.t + fmaxf(1e-4f * h.t, 1e-6f);
        if (!(r.tmin < tmax))
            return T;
    }
}
