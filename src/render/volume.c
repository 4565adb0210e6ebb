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

void volume_transmittance_split(const scene *s, const accel *a, const shadow_config *c, int m,
                                ray r, rng *g, vec3 *tr)
{
    int n = c ? c->ncasters + 1 : 1;
    for (int k = 0; k < n; k++)
        tr[k] = v3s(1);
    float tmax = r.tmax;
    for (int k = 0;; k++) {
        hit h;
        bool crossed = k < MAX_CROSSINGS && accel_intersect_boundary(a, &r, &h);
        ray seg = r;
        seg.tmax = crossed ? h.t : tmax;
        if (m >= 0) {
            int cl = media_layers_class(c, s, m);
            tr[cl] = v3_mul(tr[cl], medium_transmittance(&s->media[m], &seg, g));
        }
        if (!crossed)
            return;
        surface sf;
        surface_from_hit(s, &r, &h, &sf);
        m = volume_medium_after(s, &sf, r.d, m);
        /* on along the same ray, just past the boundary */
        r.tmin = h.t + fmaxf(1e-4f * h.t, 1e-6f);
        if (!(r.tmin < tmax))
            return;
    }
}

vec3 volume_transmittance(const scene *s, const accel *a, int m, ray r, rng *g)
{
    vec3 tr;
    volume_transmittance_split(s, a, NULL, m, r, g, &tr);
    return tr;
}
