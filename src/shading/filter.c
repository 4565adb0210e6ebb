#include "shading/filter.h"

#include <math.h>

/* A 1D offset for u within radius: uniform for box and Gaussian; for the
 * triangle, the inverse of its CDF. */
static float offset_1d(filter_kind kind, float u, float radius)
{
    switch (kind) {
    case FILTER_BOX:
    case FILTER_GAUSSIAN:
        return (2 * u - 1) * radius;
    case FILTER_TRIANGLE:
        return u < 0.5f ? radius * (sqrtf(2 * u) - 1) : radius * (1 - sqrtf(2 - 2 * u));
    }
    return 0;
}

/* pbrt's truncated Gaussian: zero at the radius. */
static float gaussian_1d(float x, float r, float alpha)
{
    return fmaxf(0.0f, expf(-alpha * x * x) - expf(-alpha * r * r));
}

float filter_sample(const filter_desc *f, vec2 u, float *dx, float *dy)
{
    *dx = offset_1d(f->kind, u.x, f->xwidth);
    *dy = offset_1d(f->kind, u.y, f->ywidth);
    if (f->kind != FILTER_GAUSSIAN)
        return 1;
    return gaussian_1d(*dx, f->xwidth, f->alpha) * gaussian_1d(*dy, f->ywidth, f->alpha);
}
