/* check_exact: a point light over a plane of albedo EX_A, with a sphere
 * between them: the plane's radiance and the sphere's direct shadow in
 * closed form (test_layers_identities, test_bdpt_layers). Header-only;
 * needs check_layers.h first. */
#ifndef SL_CHECK_EXACT_H
#define SL_CHECK_EXACT_H

#include "check_layers.h"

/* Camera at height EX_H looking straight down (up = +y), a point light at
 * (EX_LX, EX_LY, EX_LH), a sphere at (0, 0, EX_SZ), a plane z = 0 of albedo
 * EX_A, maxdepth 1. The plane's radiance without the sphere is
 * a/pi * I * cos(theta) / d^2 = a I h / (pi d^3). */
#define EX_RES 48
#define EX_H 10.0
#define EX_FOV 40.0
#define EX_LX 0.8
#define EX_LY 0.5
#define EX_LH 4.0
#define EX_I 10.0
#define EX_SZ 2.0
#define EX_SR 0.5
static const double ex_albedo[3] = {0.5, 0.3, 0.2};

static const char *scene_exact =
    "LookAt 0 0 10  0 0 0  0 1 0\n"
    "Camera \"perspective\" \"float fov\" [40]\n"
    "Film \"image\" \"integer xresolution\" [48] \"integer yresolution\" [48]\n"
    "Sampler \"random\" \"integer pixelsamples\" [16]\n"
    "Integrator \"shadow\" \"integer maxdepth\" [1] \"string casters\" [\"Sphere\"]\n"
    "WorldBegin\n"
    "LightSource \"point\" \"rgb I\" [10 10 10] \"point from\" [0.8 0.5 4]\n"
    "AttributeBegin\n"
    "Material \"identifier\" \"string identifier\" \"Plane\" \"string material\" \"matte\" "
    "\"rgb Kd\" [0.5 0.3 0.2]\n" QUAD(
        -100, -100, 0, 100, -100, 0, 100, 100, 0, -100, 100,
        0) "AttributeEnd\n" SPHERE("Sphere",
                                   "\"string material\" \"matte\" \"rgb Kd\" [0.8 0.8 0.8]", 0, 0,
                                   2, 0.5);

/* The plane point seen at raster position (x, y): pbrt's perspective camera
 * maps raster x to world -x and raster y (down) to world -y here. */
static inline void ex_plane_point(double x, double y, double *px, double *py)
{
    double t = tan(EX_FOV * 0.5 * M_PI / 180.0);
    double sx = -1 + 2 * x / EX_RES, sy = 1 - 2 * y / EX_RES;
    *px = -sx * t * EX_H;
    *py = sy * t * EX_H;
}

/* Whether the segment from plane point (px, py, 0) to the light meets the
 * sphere of radius r. */
static inline bool ex_shadowed_by(double px, double py, const sphere_geo *g, double r)
{
    double dx = EX_LX - px, dy = EX_LY - py, dz = EX_LH;
    double ox = px - g->x, oy = py - g->y, oz = -g->z;
    double a = dx * dx + dy * dy + dz * dz, b = ox * dx + oy * dy + oz * dz;
    double c = ox * ox + oy * oy + oz * oz - r * r;
    double disc = b * b - a * c;
    if (disc <= 0)
        return false;
    double t0 = (-b - sqrt(disc)) / a, t1 = (-b + sqrt(disc)) / a;
    return t1 > 0 && t0 < 1;
}

/* Whether the camera ray to plane point (px, py) meets the sphere g, radius r. */
static inline bool ex_sees(double px, double py, const sphere_geo *g, double r)
{
    vec3 o = v3(0, 0, (float)EX_H);
    vec3 d = v3((float)px, (float)py, (float)-EX_H);
    return hits_sphere(o, d, g->x, g->y, g->z, r);
}

static const sphere_geo ex_sphere = {0, 0, EX_SZ, EX_SR};

static inline bool ex_shadowed(double px, double py, double r)
{
    return ex_shadowed_by(px, py, &ex_sphere, r);
}

static inline bool ex_sees_sphere(double px, double py, double r)
{
    return ex_sees(px, py, &ex_sphere, r);
}

static inline double ex_radiance(double px, double py, int c)
{
    double dx = px - EX_LX, dy = py - EX_LY;
    double d = sqrt(dx * dx + dy * dy + EX_LH * EX_LH);
    return ex_albedo[c] / M_PI * EX_I * EX_LH / (d * d * d);
}

/* The closed form's mean over pixel (x, y), by the midpoint rule. */
static inline void ex_pixel_mean(int x, int y, double out[3])
{
    double sum[3] = {0};
    for (int j = 0; j < 16; j++)
        for (int k = 0; k < 16; k++) {
            double px, py;
            ex_plane_point(x + (k + 0.5) / 16, y + (j + 0.5) / 16, &px, &py);
            for (int c = 0; c < 3; c++)
                sum[c] += ex_radiance(px, py, c);
        }
    for (int c = 0; c < 3; c++)
        out[c] = sum[c] / 256;
}

#endif
