/* volume: what the media of a scene do to rays, for the integrators.
 *
 * Media are pbrt-v3's: a ray carries the medium it travels in (-1: vacuum);
 * crossing a shape whose MediumInterface has two different sides moves it to
 * the side its direction points to; other shapes leave it unchanged. Medium
 * boundaries (surfaces without material) do not stop shadow rays, which
 * accumulate the transmittance of every medium they pass. */
#ifndef SL_VOLUME_H
#define SL_VOLUME_H

#include "base/rng.h"
#include "layers/media_layers.h"
#include "scene/scene.h"
#include "shading/surface.h"
#include "trace/accel.h"

/* The medium a ray in `current` is in after leaving sf in direction d. */
int volume_medium_after(const scene *s, const surface *sf, vec3 d, int current);

/* Transmittance along r (its whole parameter range), starting in medium m,
 * through the medium boundaries it crosses. Other surfaces are not looked at:
 * the caller's visibility test decides about them. */
vec3 volume_transmittance(const scene *s, const accel *a, int m, ray r, rng *g);
/* The same per shadow-layer class of medium (media_layers_class under c; c
 * NULL: everything in class 0): tr[MEDIA_LAYERS_CLASSES] is set. */
void volume_transmittance_split(const scene *s, const accel *a, const shadow_config *c, int m,
                                ray r, rng *g, vec3 *tr);

#endif
