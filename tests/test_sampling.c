/* Tests of the sampling warps and the piecewise-constant distributions: the
 * samples land in the warp's domain and their histogram matches the
 * documented pdf (chi-square at p ~ 1e-5 with a fixed seed). */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "check_stats.h"
#include "base/error.h"
#include "base/sampling.h"

/* ---- warps of directions ---- */

typedef vec3 (*dir_warp)(vec2 u, float param);
typedef float (*dir_pdf)(vec3 w, float param);

static vec3 warp_cos(vec2 u, float p)
{
    return sampling_cosine_hemisphere(u);
}
static float pdf_cos(vec3 w, float p)
{
    return sampling_cosine_hemisphere_pdf(w.z);
}
static vec3 warp_sphere(vec2 u, float p)
{
    return sampling_uniform_sphere(u);
}
static float pdf_sphere(vec3 w, float p)
{
    return sampling_uniform_sphere_pdf();
}
static vec3 warp_cone(vec2 u, float p)
{
    return sampling_uniform_cone(u, p);
}
static float pdf_cone(vec3 w, float p)
{
    return w.z >= p ? sampling_uniform_cone_pdf(p) : 0.0f;
}

#define NCOS 16
#define NPHI 24

/* Samples n directions, checks them with in_domain, and compares their
 * (cos theta, phi) histogram with the pdf integrated over each bin. */
static void check_dir_warp(const char *name, dir_warp warp, dir_pdf pdf, float param,
                           bool upper_only, float min_cos)
{
    enum { N = 200000, SUB = 8 };
    static double obs[NCOS * NPHI], expd[NCOS * NPHI];
    memset(obs, 0, sizeof obs);
    pcg32 r = pcg32_seeded(7, 1);
    int bad = 0;
    for (int i = 0; i < N; i++) {
        vec3 w = warp(rnd2(&r), param);
        if (!(fabsf(v3_len(w) - 1.0f) < 1e-5f) || (upper_only && w.z < 0.0f) ||
            w.z < min_cos - 1e-6f)
            bad++;
        obs[check_dir_bin(w, NCOS, NPHI)] += 1.0;
    }
    CHECK(bad == 0);
    /* Midpoint rule inside each bin; dω = dcos dphi. */
    double total = 0.0;
    for (int ic = 0; ic < NCOS; ic++)
        for (int ip = 0; ip < NPHI; ip++) {
            double s = 0.0;
            for (int a = 0; a < SUB; a++)
                for (int b = 0; b < SUB; b++) {
                    double c = -1.0 + (ic + (a + 0.5) / SUB) * 2.0 / NCOS;
                    double phi = (ip + (b + 0.5) / SUB) * 2.0 * M_PI / NPHI;
                    double st = sqrt(fmax(0.0, 1.0 - c * c));
                    s += (double)pdf(v3((float)(st * cos(phi)), (float)(st * sin(phi)), (float)c),
                                     param);
                }
            double area = (2.0 / NCOS) * (2.0 * M_PI / NPHI) / (SUB * SUB);
            expd[ic * NPHI + ip] = s * area * N;
            total += s * area;
        }
    CHECK_NEAR(total, 1.0, 1e-3);
    CHECK(check_chi2(name, obs, expd, NCOS * NPHI, 0));
}

static void test_direction_warps(void)
{
    check_dir_warp("cosine hemisphere", warp_cos, pdf_cos, 0.0f, true, 0.0f);
    check_dir_warp("uniform sphere", warp_sphere, pdf_sphere, 0.0f, false, -1.0f);
    check_dir_warp("uniform cone 0.75", warp_cone, pdf_cone, 0.75f, true, 0.75f);
    check_dir_warp("uniform cone -0.5", warp_cone, pdf_cone, -0.5f, false, -0.5f);

    CHECK_NEAR(sampling_uniform_sphere_pdf(), 1.0 / (4.0 * M_PI), 1e-7);
    CHECK_NEAR(sampling_cosine_hemisphere_pdf(0.5f), 0.5 / M_PI, 1e-7);
    CHECK(sampling_cosine_hemisphere_pdf(-0.5f) == 0.0f);
    CHECK_NEAR(sampling_uniform_cone_pdf(0.75f), 1.0 / (2.0 * M_PI * 0.25), 1e-5);
    CHECK(sampling_uniform_cone_pdf(-1.0f) == sampling_uniform_sphere_pdf());
    CHECK(sampling_uniform_cone_pdf(1.0f) == 0.0f);
    vec3 c1 = sampling_uniform_cone(v2(0.3f, 0.6f), 1.0f);
    CHECK(c1.z == 1.0f && c1.x == 0.0f && c1.y == 0.0f);

    /* Out-of-range and NaN inputs stay finite and in the domain. */
    float odd[] = {0.0f, 1.0f, -0.5f, 1.5f, NAN, 0x1.fffffep-1f};
    for (int i = 0; i < 6; i++)
        for (int j = 0; j < 6; j++) {
            vec2 u = v2(odd[i], odd[j]);
            vec2 d = sampling_concentric_disk(u);
            vec3 h = sampling_cosine_hemisphere(u), s = sampling_uniform_sphere(u);
            vec3 c = sampling_uniform_cone(u, 0.2f);
            vec2 t = sampling_uniform_triangle(u);
            CHECK(isfinite(d.x) && isfinite(d.y) && d.x * d.x + d.y * d.y <= 1.0f + 1e-6f);
            CHECK(v3_is_finite(h) && h.z >= 0.0f);
            CHECK(v3_is_finite(s) && v3_is_finite(c) && c.z >= 0.2f - 1e-6f);
            CHECK(t.x >= 0.0f && t.y >= 0.0f && t.x + t.y <= 1.0f + 1e-6f);
        }
}

static void test_disk(void)
{
    enum { N = 200000, NR = 10, NP = 24 };
    double obs[NR * NP] = {0}, expd[NR * NP];
    pcg32 r = pcg32_seeded(11, 2);
    int bad = 0;
    for (int i = 0; i < N; i++) {
        vec2 d = sampling_concentric_disk(rnd2(&r));
        float r2 = d.x * d.x + d.y * d.y;
        if (!(r2 <= 1.0f + 1e-6f))
            bad++;
        /* Uniform in area: r^2 and phi are uniform. */
        int ir = (int)(fminf(r2, 0.999999f) * NR);
        float phi = atan2f(d.y, d.x);
        if (phi < 0.0f)
            phi += 2.0f * SL_PI;
        int ip = (int)(phi * SL_INV_2PI * NP);
        ip = ip >= NP ? NP - 1 : ip;
        obs[ir * NP + ip] += 1.0;
    }
    for (int i = 0; i < NR * NP; i++)
        expd[i] = (double)N / (NR * NP);
    CHECK(bad == 0);
    CHECK(check_chi2("concentric disk", obs, expd, NR * NP, 0));
    vec2 c = sampling_concentric_disk(v2(0.5f, 0.5f));
    CHECK(c.x == 0.0f && c.y == 0.0f);
    vec2 e = sampling_concentric_disk(v2(0x1.fffffep-1f, 0.5f));
    CHECK_NEAR(e.x, 1.0, 1e-6);
    CHECK_NEAR(e.y, 0.0, 1e-6);
}

/* ulps of x from exact e, in units of the float spacing at e. */
static double ulps_from(float x, double e)
{
    float fe = (float)e;
    float up = nextafterf(fabsf(fe), INFINITY), down = nextafterf(fabsf(fe), 0.0f);
    double spacing = fabs((double)x) > fabs(e) ? up - fabsf(fe) : fabsf(fe) - down;
    return fabs((double)x - e) / spacing;
}

/* The worst ulps so far of the polynomials at a and -a (exactly odd and
 * even: a mismatch counts as huge). */
static void sincos_ulps(float a, double *ws, double *wc)
{
    float s, c, ns, nc;
    sampling_sincos_quarter(a, &s, &c);
    sampling_sincos_quarter(-a, &ns, &nc);
    if (ns != -s || nc != c)
        *ws = 1e9;
    if (a > 0.0f)
        *ws = fmax(*ws, ulps_from(s, sin((double)a)));
    *wc = fmax(*wc, ulps_from(c, cos((double)a)));
}

/* The concentric map's sine and cosine over every 97th float of [0, pi/4]
 * and its end: within the documented 0.81 / 1.14 ulp (the maxima over every
 * float of the range, found exhaustively when the coefficients were fitted). */
static void test_sincos_quarter(void)
{
    const float end = SL_PI / 4.0f;
    uint32_t last;
    memcpy(&last, &end, sizeof last);
    double ws = 0.0, wc = 0.0;
    for (uint32_t i = 0; i < last; i += 97) {
        float a;
        memcpy(&a, &i, sizeof a);
        sincos_ulps(a, &ws, &wc);
    }
    sincos_ulps(end, &ws, &wc);
    CHECK(ws <= 0.81);
    CHECK(wc <= 1.14);
    float s0, c0;
    sampling_sincos_quarter(0.0f, &s0, &c0);
    CHECK(s0 == 0.0f && c0 == 1.0f);
    CHECK(ulps_from(sinf(0.5f), sin(0.5)) <= 0.5); /* the measure itself */
}

static void test_triangle(void)
{
    /* Grid cells of side 1/K in (b0, b1): cells under the diagonal have area
     * 1/K^2, cells cut by it 1/(2K^2); the triangle's area is 1/2. */
    enum { N = 200000, K = 12 };
    double obs[K * K] = {0}, expd[K * K];
    pcg32 r = pcg32_seeded(13, 3);
    int bad = 0;
    for (int i = 0; i < N; i++) {
        vec2 b = sampling_uniform_triangle(rnd2(&r));
        if (!(b.x >= 0.0f && b.y >= 0.0f && b.x + b.y <= 1.0f + 1e-6f))
            bad++;
        int i0 = (int)(fminf(b.x, 0.999999f) * K), i1 = (int)(fminf(b.y, 0.999999f) * K);
        obs[i0 * K + i1] += 1.0;
    }
    for (int i0 = 0; i0 < K; i0++)
        for (int i1 = 0; i1 < K; i1++) {
            double a = i0 + i1 < K - 1 ? 1.0 : i0 + i1 == K - 1 ? 0.5 : 0.0;
            expd[i0 * K + i1] = N * 2.0 * a / (K * K);
        }
    CHECK(bad == 0);
    CHECK(check_chi2("uniform triangle", obs, expd, K * K, 0));
}

static void test_power_heuristic(void)
{
    CHECK_NEAR(sampling_power_heuristic(1, 0.5f, 1, 0.5f), 0.5, 1e-7);
    CHECK_NEAR(sampling_power_heuristic(1, 2.0f, 1, 1.0f), 0.8, 1e-6);
    CHECK_NEAR(sampling_power_heuristic(2, 1.0f, 1, 1.0f), 0.8, 1e-6);
    CHECK_NEAR(sampling_power_heuristic(1, 1.0f, 1, 2.0f), 0.2, 1e-6);
    CHECK_NEAR(sampling_power_heuristic(1, 1.0f, 1, 0.0f), 1.0, 0);
    CHECK_NEAR(sampling_power_heuristic(1, 0.0f, 1, 1.0f), 0.0, 0);
    CHECK_NEAR(sampling_power_heuristic(1, 0.0f, 1, 0.0f), 0.0, 0);
    CHECK_NEAR(sampling_power_heuristic(1, INFINITY, 1, 1.0f), 1.0, 0);
    CHECK_NEAR(sampling_power_heuristic(1, 1.0f, 1, INFINITY), 0.0, 0);
    CHECK_NEAR(sampling_power_heuristic(1, INFINITY, 1, INFINITY), 0.5, 0);
    CHECK_NEAR(sampling_power_heuristic(1, NAN, 1, 1.0f), 0.0, 0);
    /* Large finite pdfs whose squares overflow a float. */
    CHECK_NEAR(sampling_power_heuristic(1, 1e30f, 1, 1e30f), 0.5, 1e-6);
    CHECK_NEAR(sampling_power_heuristic(1, 3e38f, 1, 1.0f), 1.0, 1e-6);
    CHECK_NEAR(sampling_power_heuristic(1, 1e-30f, 1, 1e-30f), 0.5, 1e-6);
    /* Weights of the two strategies sum to 1. */
    pcg32 r = pcg32_seeded(17, 4);
    for (int i = 0; i < 1000; i++) {
        float a = rnd(&r) * 10.0f, b = rnd(&r) * 10.0f;
        float s = sampling_power_heuristic(1, a, 3, b) + sampling_power_heuristic(3, b, 1, a);
        if (a > 0.0f || b > 0.0f)
            CHECK_NEAR(s, 1.0, 1e-5);
    }
}

/* ---- distributions ---- */

static void check_discrete(const char *name, const float *f, int n)
{
    enum { N = 200000 };
    distrib1d d;
    CHECK(distrib1d_init(&d, f, n) == SL_OK);
    double *obs = calloc((size_t)n, sizeof *obs), *expd = calloc((size_t)n, sizeof *expd);
    double rem_obs[10] = {0}, rem_exp[10];
    double total = 0.0, psum = 0.0;
    for (int i = 0; i < n; i++)
        total += (double)f[i];
    pcg32 r = pcg32_seeded(19, 5);
    int bad = 0;
    for (int i = 0; i < N; i++) {
        float pdf, rem;
        int k = distrib1d_sample_discrete(&d, rnd(&r), &pdf, &rem);
        if (k < 0 || k >= n || !(rem >= 0.0f && rem < 1.0f) || pdf != distrib1d_discrete_pdf(&d, k))
            bad++;
        obs[k < 0 ? 0 : k >= n ? n - 1 : k] += 1.0;
        rem_obs[(int)(rem * 10.0f) % 10] += 1.0;
    }
    CHECK(bad == 0);
    for (int i = 0; i < n; i++) {
        double p = total > 0.0 ? (double)f[i] / total : 1.0 / n;
        expd[i] = p * N;
        CHECK_NEAR(distrib1d_discrete_pdf(&d, i), p, 1e-6 + 1e-5 * p);
        psum += (double)distrib1d_discrete_pdf(&d, i);
    }
    CHECK_NEAR(psum, 1.0, 1e-5);
    CHECK(check_chi2(name, obs, expd, n, 0));
    /* The remapped sample is uniform again. */
    for (int i = 0; i < 10; i++)
        rem_exp[i] = N / 10.0;
    CHECK(check_chi2("remapped u", rem_obs, rem_exp, 10, 0));
    CHECK(distrib1d_discrete_pdf(&d, -1) == 0.0f && distrib1d_discrete_pdf(&d, n) == 0.0f);
    free(obs);
    free(expd);
    distrib1d_free(&d);
}

static void check_continuous(const char *name, const float *f, int n)
{
    enum { N = 200000, SUB = 4 };
    distrib1d d;
    CHECK(distrib1d_init(&d, f, n) == SL_OK);
    double total = 0.0;
    for (int i = 0; i < n; i++)
        total += (double)f[i];
    double mean = total / n;
    CHECK_NEAR(d.integral, mean, 1e-6 * mean);
    int nb = n * SUB;
    double *obs = calloc((size_t)nb, sizeof *obs), *expd = calloc((size_t)nb, sizeof *expd);
    pcg32 r = pcg32_seeded(23, 6);
    int bad = 0;
    for (int i = 0; i < N; i++) {
        float pdf;
        int off;
        float x = distrib1d_sample_continuous(&d, rnd(&r), &pdf, &off);
        int bin = (int)(x * (float)n);
        double want = mean > 0.0 ? (double)f[bin < n ? bin : n - 1] / mean : 1.0;
        if (!(x >= 0.0f && x < 1.0f) || off != bin || fabs((double)pdf - want) > 1e-5 * want)
            bad++;
        int b = (int)(x * (float)nb);
        obs[b < nb ? b : nb - 1] += 1.0;
    }
    CHECK(bad == 0);
    for (int i = 0; i < nb; i++)
        expd[i] = (mean > 0.0 ? (double)f[i / SUB] / total : 1.0 / n) / SUB * N;
    CHECK(check_chi2(name, obs, expd, nb, 0));
    /* Ends of the unit interval and bad u. */
    float lo = distrib1d_sample_continuous(&d, 0.0f, NULL, NULL);
    float hi = distrib1d_sample_continuous(&d, 1.0f, NULL, NULL);
    float nn = distrib1d_sample_continuous(&d, NAN, NULL, NULL);
    CHECK(lo >= 0.0f && lo < 1.0f && hi >= 0.0f && hi < 1.0f && nn >= 0.0f && nn < 1.0f);
    if (mean > 0.0) {
        CHECK(f[(int)(lo * (float)n)] > 0.0f);
        CHECK(f[(int)(hi * (float)n)] > 0.0f);
    }
    free(obs);
    free(expd);
    distrib1d_free(&d);
}

static void test_distrib1d(void)
{
    const float f1[] = {1.0f, 2.0f, 0.0f, 3.0f, 4.0f, 0.5f, 0.0f, 0.0f, 7.0f, 0.25f};
    const float zeros_at_ends[] = {0.0f, 0.0f, 5.0f, 1.0f, 0.0f};
    const float all_zero[] = {0.0f, 0.0f, 0.0f, 0.0f};
    const float one[] = {3.0f};
    check_discrete("discrete f1", f1, 10);
    check_discrete("discrete zeros at ends", zeros_at_ends, 5);
    check_discrete("discrete all zero", all_zero, 4);
    check_discrete("discrete single", one, 1);
    check_continuous("continuous f1", f1, 10);
    check_continuous("continuous zeros at ends", zeros_at_ends, 5);
    check_continuous("continuous all zero", all_zero, 4);
    check_continuous("continuous single", one, 1);

    /* A long table keeps exact pdfs. */
    enum { BIG = 4096 };
    float *big = malloc(BIG * sizeof *big);
    for (int i = 0; i < BIG; i++)
        big[i] = (float)((i * 37) % 101);
    check_continuous("continuous long", big, BIG);
    free(big);

    distrib1d d;
    CHECK(distrib1d_init(&d, all_zero, 4) == SL_OK);
    CHECK(d.integral == 0.0f);
    float pdf;
    float x = distrib1d_sample_continuous(&d, 0.6f, &pdf, NULL);
    CHECK_NEAR(x, 0.6, 1e-6);
    CHECK(pdf == 1.0f);
    distrib1d_free(&d);
    CHECK(distrib1d_init(&d, one, 1) == SL_OK);
    x = distrib1d_sample_continuous(&d, 0.3f, &pdf, NULL);
    CHECK_NEAR(x, 0.3, 1e-7);
    CHECK(pdf == 1.0f);
    distrib1d_free(&d);

    /* Errors: reported once each, d stays safe to free. */
    const float neg[] = {1.0f, -1.0f};
    const float nan[] = {1.0f, NAN};
    const float inf[] = {INFINITY, 1.0f};
    int e0 = error_error_count();
    CHECK(distrib1d_init(&d, neg, 2) == SL_ERROR);
    distrib1d_free(&d);
    CHECK(distrib1d_init(&d, nan, 2) == SL_ERROR);
    distrib1d_free(&d);
    CHECK(distrib1d_init(&d, inf, 2) == SL_ERROR);
    distrib1d_free(&d);
    CHECK(distrib1d_init(&d, one, 0) == SL_ERROR);
    CHECK(distrib1d_init(&d, NULL, 3) == SL_ERROR);
    CHECK(d.func == NULL && d.cdf == NULL && d.n == 0);
    distrib1d_free(&d);
    distrib1d_free(NULL);
    CHECK(error_error_count() - e0 == 5);
}

static void test_distrib2d(void)
{
    enum { NU = 8, NV = 6, N = 300000 };
    float f[NU * NV];
    for (int v = 0; v < NV; v++)
        for (int u = 0; u < NU; u++)
            f[v * NU + u] = v == 2 ? 0.0f : (float)((u * 3 + v * 5) % 7) + (u == 1 ? 10.0f : 0.0f);
    double total = 0.0;
    for (int i = 0; i < NU * NV; i++)
        total += (double)f[i];
    double mean = total / (NU * NV);
    distrib2d d;
    CHECK(distrib2d_init(&d, f, NU, NV) == SL_OK);
    double obs[NU * NV] = {0}, expd[NU * NV];
    pcg32 r = pcg32_seeded(29, 7);
    int bad = 0;
    double pdf_int = 0.0;
    for (int i = 0; i < N; i++) {
        float pdf;
        vec2 p = distrib2d_sample_continuous(&d, rnd2(&r), &pdf);
        if (!(p.x >= 0.0f && p.x < 1.0f && p.y >= 0.0f && p.y < 1.0f)) {
            bad++;
            continue;
        }
        int iu = (int)(p.x * NU), iv = (int)(p.y * NV);
        double want = (double)f[iv * NU + iu] / mean;
        if (fabs((double)pdf - want) > 1e-5 * want ||
            fabs((double)distrib2d_pdf(&d, p) - want) > 1e-5 * want)
            bad++;
        obs[iv * NU + iu] += 1.0;
        /* ∫ pdf over the square, estimated with uniform points. */
        pdf_int += (double)distrib2d_pdf(&d, rnd2(&r));
    }
    CHECK(bad == 0);
    CHECK_NEAR(pdf_int / N, 1.0, 0.02);
    for (int i = 0; i < NU * NV; i++)
        expd[i] = (double)f[i] / total * N;
    CHECK(check_chi2("distrib2d", obs, expd, NU * NV, 0));
    CHECK(distrib2d_pdf(&d, v2(NAN, 0.5f)) == 0.0f);
    CHECK(isfinite(distrib2d_pdf(&d, v2(2.0f, -1.0f))));
    distrib2d_free(&d);

    float zeros[6] = {0};
    CHECK(distrib2d_init(&d, zeros, 3, 2) == SL_OK);
    float pdf;
    vec2 p = distrib2d_sample_continuous(&d, v2(0.25f, 0.75f), &pdf);
    CHECK_NEAR(p.x, 0.25, 1e-6);
    CHECK_NEAR(p.y, 0.75, 1e-6);
    CHECK(pdf == 1.0f && distrib2d_pdf(&d, p) == 1.0f);
    distrib2d_free(&d);

    float single = 2.0f;
    CHECK(distrib2d_init(&d, &single, 1, 1) == SL_OK);
    p = distrib2d_sample_continuous(&d, v2(0.4f, 0.9f), &pdf);
    CHECK_NEAR(p.x, 0.4, 1e-6);
    CHECK(pdf == 1.0f);
    distrib2d_free(&d);

    float badf[4] = {1.0f, 2.0f, -3.0f, 1.0f};
    int e0 = error_error_count();
    CHECK(distrib2d_init(&d, badf, 2, 2) == SL_ERROR);
    CHECK(d.conditional == NULL);
    distrib2d_free(&d);
    CHECK(distrib2d_init(&d, badf, 0, 2) == SL_ERROR);
    distrib2d_free(&d);
    CHECK(error_error_count() - e0 == 2);
}

int main(void)
{
    error_set_quiet(true);
    test_direction_warps();
    test_disk();
    test_sincos_quarter();
    test_triangle();
    test_power_heuristic();
    test_distrib1d();
    test_distrib2d();
    return check_done("sampling");
}
