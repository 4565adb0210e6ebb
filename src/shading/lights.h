/* lights: sampling incident light at a point and evaluating emission.
 * pdfs are per unit solid angle at the receiving point and do not include
 * the probability of choosing the light. */
#ifndef SL_LIGHTS_H
#define SL_LIGHTS_H

#include "pbrt/params.h"
#include "scene/scene.h"
#include "shading/surface.h"

/* Creates a LightSource of pbrt-v3 type from params under transform ctm.
 * *supported is false (with a warning) for types not handled; the render
 * goes on without them. Unused parameters are reported. The caller sets
 * index and shape. Lights "point", "spot", "distant", "infinite",
 * "goniometric" (kind LIGHT_POINT) and "projection" (kind LIGHT_SPOT), all
 * with "scale"; "mapname" images (OpenEXR, PFM, PNG, TGA through image_read,
 * relative to the scene file's directory) that cannot be read are errors.
 * What the light owns is freed by scene_light_free. */
sl_status lights_create(const char *type, param_list *params, const transform *ctm, src_loc loc,
                        light *out, bool *supported);

typedef struct light_sample {
    vec3 wi;    /* unit direction towards the light */
    vec3 L;     /* incident radiance (or intensity / dist^2 for delta lights) */
    float pdf;  /* solid angle; 1 for delta lights */
    bool delta; /* point, spot, distant: no MIS with BSDF sampling */
    ray shadow; /* the visibility ray to test */
    vec3 p, n;  /* the point sampled and its outside normal (0 for point lights); distant
                   and infinite lights: a point beyond the scene along wi, and n = -wi */
} light_sample;

/* Frees what lights_create allocated (maps, distributions) and the area
 * light's triangle table; zeroes those fields, so a second call is harmless. */

/* Area mesh lights: caches each triangle's outside normal where it is the
 * same over the whole triangle (the usual case), so that sampling a point
 * needs no cross product or normal interpolation. */
sl_status lights_cache_normals(light *l, const shape *sh);

/* Samples light l as seen from sf with u. Returns false if it gives nothing. */
bool lights_sample(const scene *s, int l, const surface *sf, vec2 u, light_sample *out);

/* lights_sample for a point `at` in space without the shadow ray (out->shadow
 * is not set): the same wi, L, pdf, p and n, for weighing lights. */
bool lights_sample_unshadowed(const scene *s, int l, vec3 at, vec2 u, light_sample *out);

/* The point (and outside normal) on area light l, uniform by area, that
 * lights_sample picks for u; and lights_sample_unshadowed with that point
 * given, so that callers may reuse points across receivers. */
void lights_area_point(const scene *s, int l, vec2 u, vec3 *p, vec3 *n);
bool lights_area_toward(const scene *s, int l, vec3 at, vec3 p, vec3 n, light_sample *out);
/* The sum over i < count of lights_area_toward's mean radiance over its pdf,
 * v3_avg(L) / pdf, from at[i] to p[i] (normal n[i]), counting those that are
 * finite and positive, in order of i. */
double lights_area_weight_sum(const scene *s, int l, const vec3 *at, const vec3 *p, const vec3 *n,
                              int count);

/* Radiance emitted by area light l from a point with outside normal n towards w. */
vec3 lights_area_le(const scene *s, int l, vec3 n, vec3 w);

/* Radiance arriving along a ray that escapes the scene in direction d (the
 * scene's first infinite light). */
vec3 lights_escaped(const scene *s, vec3 d);

/* Solid-angle pdf with which lights_sample picks the point `on` (normal n) of
 * area light l from p; and for the infinite light, the direction d. */
float lights_area_pdf(const scene *s, int l, vec3 p, vec3 on, vec3 n);
float lights_infinite_pdf(const scene *s, vec3 d);

/* Intensity of a point-like light (point, spot, goniometric, projection)
 * towards world direction w (unit, from the light outwards): I * scale times
 * pbrt-v3's spot falloff, goniometric image or projected image. */
vec3 lights_intensity(const light *l, vec3 w);

/* One infinite light: radiance arriving from world direction d (unit, from the
 * receiver outwards), its solid-angle sampling pdf, and a sample (false if
 * none). Environment maps follow pbrt-v3: in light space (the LightSource's
 * CTM), u = phi / 2pi, v = theta / pi, image row 0 at theta = 0 (+z). */
vec3 lights_infinite_le(const light *l, vec3 d);
float lights_infinite_dir_pdf(const light *l, vec3 d);
bool lights_sample_infinite(const light *l, vec2 u, vec3 *wi, vec3 *L, float *pdf);

/* Once the scene is complete (shape areas known): each light's power, which
 * light selection is proportional to (delta lights by their intensity,
 * distant and infinite ones over a disk of the scene's world_radius, area
 * lights by area), the triangle distributions and cached normals of mesh area
 * lights, and the scene's light selection distribution. */
sl_status lights_prepare(scene *s, float world_radius);
/* Light leaving light l, for light tracing (PBR book 3rd ed., 16.1.2): a
 * ray with its origin on the light and the densities of its origin (per unit
 * area: of the light's surface, or of a disk perpendicular to the direction
 * for distant and infinite lights; 1 for point lights) and of its direction
 * (solid angle; 1 for distant lights). */
typedef struct light_emission {
    ray r;
    vec3 n;  /* outside normal at the origin (area lights), else r.d */
    vec3 Le; /* radiance (intensity for point lights) along r */
    float pdf_pos, pdf_dir;
} light_emission;

bool lights_sample_emission(const scene *s, int l, vec2 u_pos, vec2 u_dir, light_emission *out);
/* The densities lights_sample_emission has for a ray leaving the point p
 * (normal n) of light l in unit direction w: area lights and point lights
 * (pdf_pos as above). For distant and infinite lights pdf_pos is the disk's
 * and pdf_dir the density of -w as seen from the scene (lights_infinite_dir_pdf,
 * 0 for a distant light, which is a delta). */
void lights_emission_pdf(const scene *s, int l, vec3 n, vec3 w, float *pdf_pos, float *pdf_dir);
/* The bounding sphere of the scene's geometry. */
float lights_scene_radius(const scene *s, vec3 *center);

/* Probability of choosing light l (by power). */
float lights_select_pdf(const scene *s, int l);
/* Chooses a light with u; returns its index and its probability, or -1. */
int lights_select(const scene *s, float u, float *pdf);

#endif
