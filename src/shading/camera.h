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
    vec3 origin; /* the camera-space origin in the world (every pinhole ray's) */
} camera;

/* Prepares the camera for a film of xres x yres (the full image, not the crop). */
void camera_init(camera *c, const camera_desc *d, int xres, int yres);

/* The ray through raster position (x, y) (pixels from the top-left corner) and
 * lens sample u; returns the ray weight (1 for this camera). */
float camera_ray(const camera *c, float x, float y, vec2 u, ray *out);

/* The camera as an emitter of importance, for light tracing (PBR book 3rd
 * ed., 16.1.1): a ray's importance is We = 1 / (A lens_area cos^4 theta),
 * where A is the film's area on the plane z = 1 of camera space and theta
 * the angle to the axis; lens_area is 1 for a pinhole. */
float camera_we(const camera *c, vec3 d);
/* The densities with which camera_ray over the whole film produces a ray of
 * world direction d: per unit lens area and per unit solid angle. */
void camera_pdf(const camera *c, vec3 d, float *pdf_pos, float *pdf_dir);

/* A point on the lens seen from ref, for connecting to the camera. */
typedef struct camera_wi {
    vec3 p;     /* the lens point (world) */
    vec3 wi;    /* unit direction from ref towards p */
    float pdf;  /* solid angle at ref */
    float we;   /* importance of the ray from p towards ref */
    float x, y; /* raster position (full image) */
} camera_wi;

/* Samples the lens with u and connects ref to it; false if ref is behind the
 * camera or outside the film. */
bool camera_sample_wi(const camera *c, vec3 ref, vec2 u, camera_wi *out);

#endif
