/* camera: pbrt-v3's perspective camera (fov on the shorter image axis, thin
 * lens, screen window), mapping film positions to world rays. */
#ifndef SL_CAMERA_H
#define SL_CAMERA_H

#include "base/ray.h"
#include "scene/scene.h"

typedef struct camera {
    transform camera_to_world;
    float screen[4]; /* xmin xmax ymin ymax */
    float tan_half;  /* tan(fov / 2) */
    float lens_radius, focal_distance;
    int xres, yres;
} camera;

/* Prepares the camera for a film of xres x yres (the full image, not the crop). */
void camera_init(camera *c, const camera_desc *d, int xres, int yres);

/* The ray through raster position (x, y) (pixels from the top-left corner) and
 * lens sample u; returns the ray weight (1 for this camera). */
float camera_ray(const camera *c, float x, float y, vec2 u, ray *out);

#endif
