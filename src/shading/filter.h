/* filter: sampling the pixel reconstruction filter.
 *
 * Each camera sample is offset from its pixel's centre by a draw from the
 * filter and contributes to that pixel only (docs/NOTES.md): box and triangle
 * are importance-sampled exactly (weight 1), the Gaussian uniformly over its
 * radius with the filter's value as the weight. */
#ifndef SL_FILTER_H
#define SL_FILTER_H

#include "base/vecmath.h"
#include "scene/scene.h"

/* The offset (*dx, *dy) in pixels for the uniform pair u, and the sample's
 * weight (0: the sample adds nothing, but still counts). */
float filter_sample(const filter_desc *f, vec2 u, float *dx, float *dy);

#endif
