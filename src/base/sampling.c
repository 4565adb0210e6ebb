#include "base/sampling.h"

#include <float.h>
#include <limits.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

/* The largest float below 1: results in [0,1) stay there after rounding. */
#define ONE_MINUS_EPS 0x1.fffffep-1f

/* Clamps to [0, 1) and maps NaN to 0, so float-to-int conversions stay defined. */
static float clamp_unit(float u)
{
    if (!(u >= 0.0f))
        return 0.0f;
    return u < ONE_MINUS_EPS ? u : ONE_MINUS_EPS;
}

/* Minimax coefficients of (sin a - a) / a^3 and (cos a - 1 + a^2 / 2) / a^4
 * as polynomials in a^2 on [0, pi/4], fitted for this range (weighted least
 * squares iterated towards equal relative error, then rounded to float). */
#define SIN_C0 -0x1.555546p-3f
#define SIN_C1 0x1.11073ap-7f
#define SIN_C2 -0x1.9943e2p-13f
#define COS_C0 0x1.55554ap-5f
#define COS_C1 -0x1.6c0c34p-10f
#define COS_C2 0x1.99eb9cp-16f

void sampling_sincos_quarter(float a, float *s, float *c)
{
    float t = a * a;
    *s = a + a * (t * (SIN_C0 + t * (SIN_C1 + t * SIN_C2)));
    *c = 1.0f + t * (-0.5f + t * (COS_C0 + t * (COS_C1 + t * COS_C2)));
}

vec2 sampling_concentric_disk(vec2 u)
{
    float ox = 2.0f * clamp_unit(u.x) - 1.0f, oy = 2.0f * clamp_unit(u.y) - 1.0f;
    if (ox == 0.0f && oy == 0.0f)
        return v2(0.0f, 0.0f);
    /* The angle is a = (pi/4) q with |q| <= 1 from the axis of the larger
     * coordinate; for the y axis, theta = pi/2 - a swaps sine and cosine. */
    float s, c;
    if (fabsf(ox) > fabsf(oy)) {
        sampling_sincos_quarter((SL_PI / 4.0f) * (oy / ox), &s, &c);
        return v2(ox * c, ox * s);
    }
    sampling_sincos_quarter((SL_PI / 4.0f) * (ox / oy), &s, &c);
    return v2(oy * s, oy * c);
}

vec3 sampling_cosine_hemisphere(vec2 u)
{
    vec2 d = sampling_concentric_disk(u);
    float z = sqrtf(sl_maxf(0.0f, 1.0f - d.x * d.x - d.y * d.y));
    return v3(d.x, d.y, z);
}

float sampling_cosine_hemisphere_pdf(float cos_theta)
{
    return cos_theta > 0.0f ? cos_theta * SL_INV_PI : 0.0f;
}

vec3 sampling_uniform_sphere(vec2 u)
{
    float z = 1.0f - 2.0f * clamp_unit(u.x);
    float r = sqrtf(sl_maxf(0.0f, 1.0f - z * z));
    float phi = 2.0f * SL_PI * clamp_unit(u.y);
    return v3(r * cosf(phi), r * sinf(phi), z);
}

float sampling_uniform_sphere_pdf(void)
{
    return SL_INV_4PI;
}

vec3 sampling_uniform_cone(vec2 u, float cos_theta_max)
{
    float c = sl_clampf(cos_theta_max, -1.0f, 1.0f);
    if (!(c == c))
        c = 1.0f;
    float ux = clamp_unit(u.x);
    float z = (1.0f - ux) + ux * c;
    float r = sqrtf(sl_maxf(0.0f, 1.0f - z * z));
    float phi = 2.0f * SL_PI * clamp_unit(u.y);
    return v3(r * cosf(phi), r * sinf(phi), z);
}

float sampling_uniform_cone_pdf(float cos_theta_max)
{
    float c = sl_clampf(cos_theta_max, -1.0f, 1.0f);
    if (!(c < 1.0f))
        return 0.0f;
    return 1.0f / (2.0f * SL_PI * (1.0f - c));
}

vec2 sampling_uniform_triangle(vec2 u)
{
    float su0 = sqrtf(clamp_unit(u.x));
    return v2(1.0f - su0, clamp_unit(u.y) * su0);
}

float sampling_power_heuristic(float nf, float f_pdf, float ng, float g_pdf)
{
    float f = nf * f_pdf, g = ng * g_pdf;
    if (!(f > 0.0f))
        f = 0.0f; /* also NaN */
    if (!(g > 0.0f))
        g = 0.0f;
    if (isinf(f))
        return isinf(g) ? 0.5f : 1.0f;
    if (isinf(g) || f == 0.0f)
        return 0.0f;
    /* Scale by the larger so f*f cannot overflow. */
    float m = sl_maxf(f, g);
    f /= m;
    g /= m;
    return f * f / (f * f + g * g);
}

sl_status distrib1d_init(distrib1d *d, const float *f, int n)
{
    memset(d, 0, sizeof *d);
    if (!f)
        return error_msg("distribution: no values given");
    if (n < 1)
        return error_msg("distribution: need at least one value (got %d)", n);
    if ((size_t)n >= SIZE_MAX / sizeof(float) - 1 || n == INT_MAX)
        return error_msg("distribution: too many values (%d)", n);
    double total = 0.0;
    for (int i = 0; i < n; i++) {
        if (!isfinite(f[i]) || f[i] < 0.0f)
            return error_msg("distribution: value %d is %g (must be finite and >= 0)", i,
                             (double)f[i]);
        total += (double)f[i];
    }
    d->func = malloc((size_t)n * sizeof *d->func);
    d->cdf = malloc(((size_t)n + 1) * sizeof *d->cdf);
    if (!d->func || !d->cdf) {
        distrib1d_free(d);
        return error_msg("distribution: out of memory for %d values", n);
    }
    memcpy(d->func, f, (size_t)n * sizeof *f);
    d->n = n;
    d->integral = (float)(total / n);
    /* Accumulate in double so long tables keep a monotone, accurate cdf. */
    d->cdf[0] = 0.0f;
    if (d->integral > 0.0f) {
        double acc = 0.0;
        for (int i = 1; i < n; i++) {
            acc += (double)f[i - 1];
            d->cdf[i] = (float)(acc / total);
        }
    } else {
        /* All zero (or a float-underflowing mean): sample uniformly. */
        d->integral = 0.0f;
        for (int i = 1; i < n; i++)
            d->cdf[i] = (float)((double)i / n);
    }
    d->cdf[n] = 1.0f;
    return SL_OK;
}

void distrib1d_free(distrib1d *d)
{
    if (!d)
        return;
    free(d->func);
    free(d->cdf);
    memset(d, 0, sizeof *d);
}

/* The bin o with cdf[o] <= u < cdf[o + 1]; such a bin has positive width, so
 * bins of zero func are never returned (unless the whole table is zero). */
static int find_bin(const float *cdf, int n, float u)
{
    int lo = 0, hi = n;
    while (hi - lo > 1) {
        int mid = lo + (hi - lo) / 2;
        if (cdf[mid] <= u)
            lo = mid;
        else
            hi = mid;
    }
    return lo;
}

int distrib1d_find(const float *cdf, int n, float u)
{
    return find_bin(cdf, n, clamp_unit(u));
}

/* func[i] / integral, with the all-zero table behaving as uniform. */
static float bin_density(const distrib1d *d, int i)
{
    if (d->integral == 0.0f)
        return 1.0f;
    return d->func[i] / d->integral;
}

int distrib1d_sample_discrete(const distrib1d *d, float u, float *pdf, float *u_remapped)
{
    u = clamp_unit(u);
    int o = find_bin(d->cdf, d->n, u);
    if (pdf)
        *pdf = bin_density(d, o) / (float)d->n;
    if (u_remapped) {
        float w = d->cdf[o + 1] - d->cdf[o];
        float r = w > 0.0f ? (u - d->cdf[o]) / w : 0.0f;
        *u_remapped = clamp_unit(r);
    }
    return o;
}

float distrib1d_discrete_pdf(const distrib1d *d, int i)
{
    if (i < 0 || i >= d->n)
        return 0.0f;
    return bin_density(d, i) / (float)d->n;
}

float distrib1d_sample_continuous(const distrib1d *d, float u, float *pdf, int *offset)
{
    u = clamp_unit(u);
    int o = find_bin(d->cdf, d->n, u);
    if (offset)
        *offset = o;
    if (pdf)
        *pdf = bin_density(d, o);
    float w = d->cdf[o + 1] - d->cdf[o];
    float du = w > 0.0f ? (u - d->cdf[o]) / w : 0.0f;
    float x = ((float)o + sl_clampf(du, 0.0f, 1.0f)) / (float)d->n;
    /* Rounding may reach the next bin's start; stay inside bin o and below 1. */
    float hi = (float)(o + 1) / (float)d->n;
    if (x >= hi)
        x = nextafterf(hi, 0.0f);
    return x < ONE_MINUS_EPS ? x : ONE_MINUS_EPS;
}

sl_status distrib2d_init(distrib2d *d, const float *f, int nu, int nv)
{
    memset(d, 0, sizeof *d);
    if (!f)
        return error_msg("2D distribution: no values given");
    if (nu < 1 || nv < 1)
        return error_msg("2D distribution: need at least 1x1 values (got %dx%d)", nu, nv);
    if ((size_t)nu > SIZE_MAX / sizeof(float) / (size_t)nv || nu >= INT_MAX / nv)
        return error_msg("2D distribution: too many values (%dx%d)", nu, nv);
    d->conditional = calloc((size_t)nv, sizeof *d->conditional);
    if (!d->conditional)
        return error_msg("2D distribution: out of memory for %dx%d values", nu, nv);
    d->nu = nu;
    d->nv = nv;
    float *row_int = malloc((size_t)nv * sizeof *row_int);
    if (!row_int) {
        distrib2d_free(d);
        return error_msg("2D distribution: out of memory for %dx%d values", nu, nv);
    }
    for (int v = 0; v < nv; v++) {
        if (distrib1d_init(&d->conditional[v], f + (size_t)v * (size_t)nu, nu) != SL_OK) {
            free(row_int);
            distrib2d_free(d);
            return SL_ERROR;
        }
        row_int[v] = d->conditional[v].integral;
    }
    sl_status st = distrib1d_init(&d->marginal, row_int, nv);
    free(row_int);
    if (st != SL_OK)
        distrib2d_free(d);
    return st;
}

void distrib2d_free(distrib2d *d)
{
    if (!d)
        return;
    if (d->conditional)
        for (int v = 0; v < d->nv; v++)
            distrib1d_free(&d->conditional[v]);
    free(d->conditional);
    distrib1d_free(&d->marginal);
    memset(d, 0, sizeof *d);
}

vec2 distrib2d_sample_continuous(const distrib2d *d, vec2 u, float *pdf)
{
    float pdf_v, pdf_u;
    int v;
    float y = distrib1d_sample_continuous(&d->marginal, u.y, &pdf_v, &v);
    float x = distrib1d_sample_continuous(&d->conditional[v], u.x, &pdf_u, NULL);
    if (pdf)
        *pdf = pdf_u * pdf_v;
    return v2(x, y);
}

float distrib2d_pdf(const distrib2d *d, vec2 p)
{
    if (!isfinite(p.x) || !isfinite(p.y))
        return 0.0f;
    int iu = (int)(sl_clampf(p.x, 0.0f, 1.0f) * (float)d->nu);
    int iv = (int)(sl_clampf(p.y, 0.0f, 1.0f) * (float)d->nv);
    iu = iu < d->nu ? iu : d->nu - 1;
    iv = iv < d->nv ? iv : d->nv - 1;
    if (d->marginal.integral == 0.0f)
        return 1.0f;
    /* A zero row has func 0 here, matching the marginal never picking it. */
    return d->conditional[iv].func[iu] / d->marginal.integral;
}
