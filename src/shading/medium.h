/* medium: participating media as pbrt-v3 defines them (PBR book 3rd ed.,
 * chapters 11 and 15): records made from MakeNamedMedium, the
 * Henyey-Greenstein phase function, transmittance and distance sampling.
 *
 * Chromatic media (per-channel sigma) without bias, one rule for both kinds:
 * - homogeneous, closed form: one channel c is chosen with probability
 *   q_c = beta_c / sum(beta) (the path throughput so far), a distance is drawn
 *   from sigma_t[c] exp(-sigma_t[c] d), and the weight divides by the mixture
 *   pdf sum_c q_c p_c(d) (one-sample MIS with the balance heuristic over
 *   channels, as the PBR book 4th ed. does over wavelengths);
 * - grids: spectral tracking (Kutz et al. 2017) with one scalar majorant per
 *   medium, max density times the largest channel of sigma_t: at each
 *   tentative collision absorption, scattering or a null collision is chosen
 *   with probabilities proportional to avg(beta * sigma_x), and beta is
 *   weighted by sigma_x / (majorant * P_x). For a grey medium this is plain
 *   delta tracking.
 * Transmittance is exp(-sigma_t d) for homogeneous media and ratio tracking
 * with the same majorant for grids.
 *
 * Directions: `d_in` is the direction the light (or the path, the phase
 * function is symmetric) travels before scattering and `d_out` after, so
 * cos = dot(d_in, d_out) = 1 is forward scattering, favoured by g > 0. */
#ifndef SL_MEDIUM_H
#define SL_MEDIUM_H

#include "base/ray.h"
#include "base/rng.h"
#include "pbrt/params.h"
#include "scene/scene.h"

/* Makes a medium of pbrt-v3 type ("homogeneous", "heterogeneous") from
 * MakeNamedMedium's parameters under the CTM. Errors (with loc or a
 * parameter's location): unknown type or preset, negative coefficients,
 * |g| >= 1, grid sizes that do not match the density count, negative
 * densities, an empty p0..p1 box. Reports unused parameters. The caller sets
 * name and object; out->density is owned by the record (scene_free frees it). */
sl_status medium_create(const char *type, param_list *params, const transform *ctm, src_loc loc,
                        medium *out);

/* pbrt-v3's measured media (Jensen et al. 2001, Narasimhan et al. 2006), per mm:
 * true and the coefficients if `name` is in the table. */
bool medium_preset(const char *name, vec3 *sigma_a, vec3 *sigma_s);

/* Henyey-Greenstein phase function value at cos = dot(d_in, d_out). */
float medium_hg(float g, float cos_theta);
/* Samples d_out for d_in (unit) with u; *pdf gets its solid-angle density
 * (equal to the phase function's value). */
vec3 medium_hg_sample(float g, vec3 d_in, vec2 u, float *pdf);

/* Density at a world point (1 for homogeneous media). */
float medium_density(const medium *m, vec3 p);
/* sigma_t at density 1 and the majorant of sigma_t over the medium. */
vec3 medium_sigma_t(const medium *m);
float medium_majorant(const medium *m);

/* Transmittance of m along r between r->tmin and r->tmax (tmax may be
 * INFINITY); r->d need not be unit. Grids draw from g (ratio tracking). */
vec3 medium_transmittance(const medium *m, const ray *r, rng *g);

/* Distance sampling along r from r->tmin up to r->tmax. Returns true with *t
 * the ray parameter of a scattering event, false when the ray passes the
 * whole segment; *beta is multiplied by the estimator's weight either way
 * (it becomes 0 when the path is absorbed, which ends it). In expectation,
 * beta * [passed] is beta * Tr, and beta * [scattered at t] is
 * beta * Tr(t) * sigma_s(t) per unit length. */
bool medium_sample(const medium *m, const ray *r, rng *g, vec3 *beta, float *t);

#endif
