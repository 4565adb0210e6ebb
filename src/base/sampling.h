/* sampling: warps from the unit square to disks, hemispheres, spheres, cones
 * and triangles, multiple importance weights, and piecewise-constant 1D and 2D
 * distributions (pbrt-v3, chapters 13 and 14.2).
 *
 * Every u argument is expected in [0,1)^2; values slightly outside are
 * clamped rather than producing NaN. Every pdf is with respect to solid angle
 * (directions) or area of the unit square (2D distributions). */
#ifndef SL_SAMPLING_H
#define SL_SAMPLING_H

#include "base/error.h"
#include "base/vecmath.h"

/* Shirley-Chiu concentric map to the unit disk (uniform in area, pdf 1/pi). */
vec2 sampling_concentric_disk(vec2 u);
/* sin a and cos a for |a| <= pi/4 (the concentric map's angles) by
 * polynomials: at most 0.81 ulp (sin) and 1.14 ulp (cos) from the exact
 * values over every float of that range. Cheaper than libm's sincosf, which
 * reduces any argument. */
void sampling_sincos_quarter(float a, float *s, float *c);
/* Cosine-weighted direction on the hemisphere around +z (Malley's method). */
vec3 sampling_cosine_hemisphere(vec2 u);
/* cos_theta / pi for cos_theta > 0, else 0. */
float sampling_cosine_hemisphere_pdf(float cos_theta);
/* Uniform direction on the unit sphere; pdf 1/(4 pi). */
vec3 sampling_uniform_sphere(vec2 u);
float sampling_uniform_sphere_pdf(void);
/* Uniform direction inside the cone of directions around +z with
 * cos(theta) >= cos_theta_max (cos_theta_max in [-1,1], clamped). */
vec3 sampling_uniform_cone(vec2 u, float cos_theta_max);
/* 1 / (2 pi (1 - cos_theta_max)); 0 for a degenerate cone (cos_theta_max >= 1),
 * which is a delta distribution that callers must treat as a point. */
float sampling_uniform_cone_pdf(float cos_theta_max);
/* Barycentrics (b0, b1), b2 = 1 - b0 - b1, uniform in the triangle's area
 * (pdf 1/area). */
vec2 sampling_uniform_triangle(vec2 u);
/* Veach's power heuristic (beta = 2) weight of strategy f, with nf samples of
 * density f_pdf, against ng samples of g_pdf. Never NaN: an infinite f pdf
 * (a delta) gets weight 1, an infinite g pdf weight 0, both infinite 0.5,
 * both zero 0; NaN inputs count as 0. Large finite pdfs do not overflow. */
float sampling_power_heuristic(float nf, float f_pdf, float ng, float g_pdf);

/* Piecewise-constant 1D distribution over [0,1) with n equal bins (pbrt's
 * Distribution1D). func is a copy of the input, cdf has n + 1 entries with
 * cdf[0] = 0 and cdf[n] = 1, integral is the mean of func (the integral over
 * [0,1)). If func is all zero, integral stays 0 but the distribution samples
 * uniformly and every pdf reports the uniform density, so callers never see
 * 0/0. */
typedef struct distrib1d {
    float *func, *cdf;
    int n;
    float integral;
} distrib1d;

/* Builds d from f[0..n-1] (copied; f is not kept). n must be >= 1; negative or
 * non-finite values, a NULL f, or out of memory report an error and return
 * SL_ERROR with d zeroed (distrib1d_free is still safe). */
sl_status distrib1d_init(distrib1d *d, const float *f, int n);
/* Frees the arrays and zeroes d; NULL or a zeroed d is fine. */
void distrib1d_free(distrib1d *d);
/* Picks a bin with probability func[i] / (n integral). pdf (may be NULL)
 * receives that probability; u_remapped (may be NULL) receives u's position
 * inside the bin's cdf interval, in [0,1), for reuse as a fresh sample. */
int distrib1d_sample_discrete(const distrib1d *d, float u, float *pdf, float *u_remapped);
/* The bin sample_discrete picks for u from a cdf of n bins as distrib1d
 * holds it (cdf[0] = 0, non-decreasing, cdf[n] = 1), for tables kept elsewhere. */
int distrib1d_find(const float *cdf, int n, float u);
/* Probability of bin i as returned by sample_discrete; 0 for i out of range. */
float distrib1d_discrete_pdf(const distrib1d *d, int i);
/* Inverts the piecewise-linear cdf: returns x in [0,1) with density
 * func[offset] / integral (written to pdf, may be NULL), and the bin index to
 * offset (may be NULL). */
float distrib1d_sample_continuous(const distrib1d *d, float u, float *pdf, int *offset);

/* Piecewise-constant 2D distribution over [0,1)^2 (pbrt's Distribution2D):
 * a marginal over the nv rows and one conditional per row. */
typedef struct distrib2d {
    distrib1d *conditional; /* nv entries, each over nu bins */
    distrib1d marginal;     /* over nv bins; func[v] = conditional[v].integral */
    int nu, nv;
} distrib2d;

/* Builds d from f[v * nu + u], nu, nv >= 1 (copied). Same errors as
 * distrib1d_init; on error d is zeroed and distrib2d_free is safe. */
sl_status distrib2d_init(distrib2d *d, const float *f, int nu, int nv);
void distrib2d_free(distrib2d *d);
/* Returns (x, y) in [0,1)^2: u.y picks the row y, u.x the position inside it.
 * pdf (may be NULL) receives the density with respect to area on [0,1)^2. */
vec2 distrib2d_sample_continuous(const distrib2d *d, vec2 u, float *pdf);
/* Density at p (clamped to the unit square) as returned by sample_continuous;
 * 0 for non-finite p. */
float distrib2d_pdf(const distrib2d *d, vec2 p);

#endif
