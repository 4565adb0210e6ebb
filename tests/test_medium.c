/* The medium module and the builder's media, against closed forms.
 *
 * - Homogeneous slab: transmittance exp(-sigma_t d) per channel; distance
 *   sampling of a chromatic medium (one channel chosen, mixture pdf) is
 *   unbiased: E[beta * passed] = exp(-sigma_t d) and the expected weight of
 *   scattering in the first half is sigma_s / sigma_t (1 - exp(-sigma_t d/2)).
 * - Grids: ratio tracking's and spectral (delta) tracking's estimates agree
 *   with the transmittance computed by quadrature of the trilinear density,
 *   and a constant-density grid gives the homogeneous medium's values.
 * - Henyey-Greenstein: sampled cosines follow the phase function (chi-square
 *   over bins of the exact CDF; mean cos = g), the pdf returned equals the
 *   value, and the function integrates to 1.
 * - The builder: media records, MediumInterface on shapes and the camera, and
 *   located errors for bad input.
 * Monte Carlo checks use fixed seeds and 4.5 standard errors. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "check.h"
#include "load/builder.h"
#include "shading/medium.h"

static bool quick;

static medium homogeneous(vec3 sa, vec3 ss, float g)
{
    medium m;
    memset(&m, 0, sizeof m);
    m.kind = MEDIUM_HOMOGENEOUS;
    m.sigma_a = sa;
    m.sigma_s = ss;
    m.g = g;
    m.max_density = 1;
    m.world_to_grid = m.grid_to_world = transform_identity();
    return m;
}

/* A grid over the box [-1,1]^3 with density f(i, j, k). */
static medium grid(vec3 sa, vec3 ss, int n, float (*f)(int, int, int), float *buf)
{
    medium m = homogeneous(sa, ss, 0);
    m.kind = MEDIUM_GRID;
    m.nx = m.ny = m.nz = n;
    m.density = buf;
    m.max_density = 0;
    for (int k = 0; k < n; k++)
        for (int j = 0; j < n; j++)
            for (int i = 0; i < n; i++) {
                float v = f(i, j, k);
                buf[(k * n + j) * n + i] = v;
                m.max_density = fmaxf(m.max_density, v);
            }
    transform t = transform_translate(-1, -1, -1), s = transform_scale(2, 2, 2);
    m.grid_to_world = transform_compose(&t, &s);
    m.world_to_grid = transform_inverse(&m.grid_to_world);
    return m;
}

/* Mean and standard error of n samples given their sum and sum of squares. */
static void check_mean(const char *what, double sum, double sum2, long n, double expect)
{
    double mean = sum / (double)n;
    double var = sum2 / (double)n - mean * mean;
    double se = sqrt(fmax(var, 0) / (double)(n - 1));
    double tol = 4.5 * se + 1e-6;
    check_total++;
    if (!(fabs(mean - expect) <= tol)) {
        check_failures++;
        fprintf(stderr, "%s: mean %.6g, expected %.6g, tolerance %.3g\n", what, mean, expect, tol);
    }
}

static void test_slab(void)
{
    vec3 sa = v3(0.2f, 0.5f, 0.05f), ss = v3(0.6f, 0.1f, 1.2f);
    medium m = homogeneous(sa, ss, 0.3f);
    vec3 st = medium_sigma_t(&m);
    float d = 1.7f;
    /* a non-unit direction: distances are along the ray, in world units */
    ray r = {v3(0, 0, 0), v3(0, 0, 2), 0.1f, 0.1f + d / 2};
    vec3 tr = medium_transmittance(&m, &r, NULL);
    CHECK_NEAR(tr.x, expf(-st.x * d), 1e-5);
    CHECK_NEAR(tr.y, expf(-st.y * d), 1e-5);
    CHECK_NEAR(tr.z, expf(-st.z * d), 1e-5);
    ray inf = {v3(0, 0, 0), v3(1, 0, 0), 0, INFINITY};
    vec3 tinf = medium_transmittance(&m, &inf, NULL);
    CHECK(tinf.x == 0 && tinf.y == 0 && tinf.z == 0);

    /* distance sampling from a throughput that is not white */
    rng g;
    rng_seed(&g, 3, 17);
    long n = quick ? 40000 : 400000;
    double pass[3] = {0}, pass2[3] = {0}, scat[3] = {0}, scat2[3] = {0};
    vec3 b0 = v3(1.0f, 0.4f, 0.7f);
    long outside = 0;
    for (long i = 0; i < n; i++) {
        vec3 beta = b0;
        float t;
        bool s = medium_sample(&m, &r, &g, &beta, &t);
        if (s && !(t >= r.tmin && t < r.tmax))
            outside++;
        bool first_half = s && t < r.tmin + 0.5f * (r.tmax - r.tmin);
        for (int c = 0; c < 3; c++) {
            double w = v3_get(beta, c) / v3_get(b0, c);
            double p = s ? 0 : w, q = first_half ? w : 0;
            pass[c] += p, pass2[c] += p * p, scat[c] += q, scat2[c] += q * q;
        }
    }
    CHECK(outside == 0);
    for (int c = 0; c < 3; c++) {
        double stc = v3_get(st, c), ssc = v3_get(ss, c);
        check_mean("homogeneous: passing weight", pass[c], pass2[c], n, exp(-stc * (double)d));
        check_mean("homogeneous: scattering weight, first half", scat[c], scat2[c], n,
                   ssc / stc * (1 - exp(-stc * (double)d / 2)));
    }
}

static float smooth_density(int i, int j, int k)
{
    return 0.2f + 0.8f * (float)((i * 7 + j * 3 + k * 5) % 6) / 5.0f;
}

static float const_density(int i, int j, int k)
{
    return 0.7f;
}

/* Transmittance along r by the midpoint rule on the density. */
static vec3 quadrature_tr(const medium *m, const ray *r)
{
    int n = 20000;
    double len = v3_len(r->d), dt = (r->tmax - r->tmin) / n, tau = 0;
    for (int i = 0; i < n; i++)
        tau += (double)medium_density(m, v3_madd(r->o, r->d, r->tmin + (float)((i + 0.5) * dt))) *
               dt * len;
    vec3 st = medium_sigma_t(m);
    return v3((float)exp(-(double)st.x * tau), (float)exp(-(double)st.y * tau),
              (float)exp(-(double)st.z * tau));
}

/* Ratio tracking and spectral tracking against the exact transmittance. */
static void check_tracking(const char *what, const medium *m, const ray *r, vec3 expect)
{
    rng g;
    rng_seed(&g, 11, 5);
    long n = quick ? 20000 : 200000;
    double rt[3] = {0}, rt2[3] = {0}, dt[3] = {0}, dt2[3] = {0};
    for (long i = 0; i < n; i++) {
        vec3 T = medium_transmittance(m, r, &g);
        vec3 beta = v3(0.9f, 0.5f, 1.0f), b0 = beta;
        float t;
        bool s = medium_sample(m, r, &g, &beta, &t);
        for (int c = 0; c < 3; c++) {
            double a = v3_get(T, c), b = s ? 0 : v3_get(beta, c) / v3_get(b0, c);
            rt[c] += a, rt2[c] += a * a, dt[c] += b, dt2[c] += b * b;
        }
    }
    char buf[128];
    for (int c = 0; c < 3; c++) {
        snprintf(buf, sizeof buf, "%s: ratio tracking, channel %d", what, c);
        check_mean(buf, rt[c], rt2[c], n, v3_get(expect, c));
        snprintf(buf, sizeof buf, "%s: delta tracking, channel %d", what, c);
        check_mean(buf, dt[c], dt2[c], n, v3_get(expect, c));
    }
}

static void test_grid(void)
{
    static float buf[4 * 4 * 4];
    vec3 sa = v3(0.3f, 0.1f, 0.8f), ss = v3(0.9f, 0.4f, 0.2f);
    medium m = grid(sa, ss, 4, smooth_density, buf);
    /* a diagonal ray that starts outside the box and ends inside */
    ray r = {v3(-2, -1.5f, -1.2f), v3_norm(v3(1, 0.8f, 0.7f)), 0.5f, 3.6f};
    vec3 ex = quadrature_tr(&m, &r);
    CHECK(ex.x < 0.9f && ex.x > 0.05f); /* the test says something */
    check_tracking("varying grid", &m, &r, ex);

    /* constant density inside: half a cell from the faces on, pbrt-v3's
     * lookup is exactly constant */
    static float cbuf[4 * 4 * 4];
    medium c = grid(sa, ss, 4, const_density, cbuf);
    medium h = homogeneous(v3_scale(sa, 0.7f), v3_scale(ss, 0.7f), 0);
    ray ri = {v3(-0.7f, -0.6f, -0.7f), v3_norm(v3(1, 0.9f, 1.1f)), 0, 2.0f};
    CHECK_NEAR(medium_density(&c, v3(0.1f, -0.3f, 0.6f)), 0.7, 1e-5);
    vec3 th = medium_transmittance(&h, &ri, NULL);
    check_tracking("constant grid", &c, &ri, th);
    /* scattering in the first half, as for the homogeneous medium */
    rng g;
    rng_seed(&g, 2, 8);
    long n = quick ? 20000 : 200000;
    double sg[3] = {0}, sg2[3] = {0}, sh[3] = {0}, sh2[3] = {0};
    for (long i = 0; i < n; i++) {
        for (int which = 0; which < 2; which++) {
            vec3 beta = v3s(1);
            float t;
            bool s = medium_sample(which ? &h : &c, &ri, &g, &beta, &t);
            bool half = s && t < 1.0f;
            for (int k = 0; k < 3; k++) {
                double w = half ? v3_get(beta, k) : 0;
                if (which)
                    sh[k] += w, sh2[k] += w * w;
                else
                    sg[k] += w, sg2[k] += w * w;
            }
        }
    }
    vec3 st = medium_sigma_t(&h);
    for (int k = 0; k < 3; k++) {
        double stk = v3_get(st, k);
        double e = (double)v3_get(h.sigma_s, k) / stk * (1 - exp(-stk));
        check_mean("constant grid: scattering, first half", sg[k], sg2[k], n, e);
        check_mean("homogeneous: scattering, first half", sh[k], sh2[k], n, e);
    }
    /* outside the box there is nothing */
    ray out = {v3(3, 3, 3), v3(1, 0, 0), 0, 10};
    vec3 tout = medium_transmittance(&m, &out, &g);
    CHECK(tout.x == 1 && tout.y == 1 && tout.z == 1);
}

/* CDF of cos under HG (forward cos = 1), by the inverse of the sampling formula. */
static double hg_cdf(double g, double c)
{
    if (fabs(g) < 1e-3)
        return (c + 1) / 2;
    /* P(cos <= c) = (1 - g^2)/(2g) (1/sqrt(1 + g^2 - 2gc) - 1/(1 + g)) */
    return (1 - g * g) / (2 * g) * (1 / sqrt(1 + g * g - 2 * g * c) - 1 / (1 + g));
}

static void test_hg(void)
{
    const float gs[] = {0.0f, 0.6f, -0.4f, 0.9f};
    rng r;
    rng_seed(&r, 7, 1);
    for (int gi = 0; gi < 4; gi++) {
        float g = gs[gi];
        /* the phase function integrates to 1 over the sphere */
        double integral = 0;
        int nq = 200000;
        for (int i = 0; i < nq; i++) {
            double c = -1 + (i + 0.5) * 2.0 / nq;
            integral += (double)medium_hg(g, (float)c) * 2 * M_PI * 2.0 / nq;
        }
        CHECK_NEAR(integral, 1.0, 2e-3);
        vec3 din = v3_norm(v3(0.3f, -0.5f, 0.8f));
        enum { BINS = 20 };
        long counts[BINS] = {0};
        long n = quick ? 20000 : 200000;
        double sum = 0, sum2 = 0;
        long bad_len = 0;
        for (long i = 0; i < n; i++) {
            float pdf;
            vec3 d = medium_hg_sample(g, din, v2(rng_float(&r), rng_float(&r)), &pdf);
            float c = v3_dot(din, d);
            if (!(fabsf(v3_len(d) - 1) < 1e-4f))
                bad_len++;
            if (i < 50)
                CHECK_NEAR(pdf, medium_hg(g, c), 1e-3 * (double)pdf);
            sum += (double)c, sum2 += (double)c * (double)c;
            int b = (int)((c + 1) / 2 * BINS);
            counts[b < 0 ? 0 : b >= BINS ? BINS - 1 : b]++;
        }
        CHECK(bad_len == 0);
        check_mean("HG mean cosine", sum, sum2, n, g);
        double chi2 = 0;
        for (int b = 0; b < BINS; b++) {
            double lo = -1 + 2.0 * b / BINS, hi = -1 + 2.0 * (b + 1) / BINS;
            double e = (hg_cdf(g, hi) - hg_cdf(g, lo)) * (double)n;
            chi2 += (counts[b] - e) * (counts[b] - e) / e;
        }
        /* 19 degrees of freedom: P(chi2 > 43.8) = 0.001 */
        if (!(chi2 < 43.8))
            fprintf(stderr, "HG g = %g: chi2 %g\n", (double)g, chi2);
        CHECK(chi2 < 43.8);
    }
}

static const char *header = "Camera \"perspective\"\nWorldBegin\n";

static void test_builder(void)
{
    const char *text =
        "MakeNamedMedium \"fog\" \"string type\" \"homogeneous\" \"rgb sigma_a\" [0.1 0.2 0.3]\n"
        "  \"rgb sigma_s\" [1 1 1] \"float scale\" 2 \"float g\" 0.5\n"
        "MakeNamedMedium \"milk\" \"string type\" \"homogeneous\" \"string preset\" \"Wholemilk\"\n"
        "Translate 1 0 0\n"
        "MakeNamedMedium \"smoke\" \"string type\" \"heterogeneous\" \"integer nx\" 2\n"
        "  \"integer ny\" 1 \"integer nz\" 1 \"float density\" [0.5 1] \"point p0\" [0 0 0]\n"
        "  \"point p1\" [2 1 1]\n"
        "Identity\n"
        "MediumInterface \"\" \"fog\"\n"
        "Camera \"perspective\"\n"
        "WorldBegin\n"
        "AttributeBegin\n"
        "MediumInterface \"smoke\" \"fog\"\n"
        "Material \"none\"\n"
        "Shape \"sphere\"\n"
        "AttributeEnd\n"
        "Shape \"sphere\"\n"
        "WorldEnd\n";
    scene s;
    CHECK(builder_load_string("media.pbrt", text, &s) == SL_OK);
    CHECK(s.nmedia == 3);
    if (s.nmedia == 3) {
        CHECK_NEAR(s.media[0].sigma_a.y, 0.4, 1e-6);
        CHECK_NEAR(s.media[0].sigma_s.z, 2.0, 1e-6);
        CHECK_NEAR(s.media[0].g, 0.5, 1e-6);
        CHECK_NEAR(s.media[1].sigma_s.x, 2.55, 1e-6);
        CHECK_NEAR(s.media[1].sigma_a.z, 0.014, 1e-6);
        CHECK(s.media[2].kind == MEDIUM_GRID);
        /* the grid is placed by the CTM (Translate 1) and p0..p1: world x in [1, 3];
         * cell centres at x = 1.5 (0.5) and 2.5 (1) */
        CHECK_NEAR(medium_density(&s.media[2], v3(2.0f, 0.5f, 0.5f)), 0.75, 1e-5);
        CHECK_NEAR(medium_density(&s.media[2], v3(2.5f, 0.5f, 0.5f)), 1.0, 1e-5);
        CHECK(medium_density(&s.media[2], v3(0.5f, 0.5f, 0.5f)) == 0);
        CHECK(s.camera_medium == 0);
        CHECK(s.nshapes == 2);
        CHECK(s.shapes[0].medium_inside == 2 && s.shapes[0].medium_outside == 0);
        CHECK(s.shapes[1].medium_inside == -1 && s.shapes[1].medium_outside == 0);
        /* a medium is an object */
        CHECK(scene_find_object(&s, "smoke") == s.media[2].object);
        CHECK(s.media[2].object >= 0);
        scene_free(&s);
    }
    CHECK(builder_load_string("none.pbrt", "WorldBegin\nShape \"sphere\"\n", &s) == SL_OK);
    CHECK(s.nmedia == 0 && s.camera_medium == -1 && s.shapes[0].medium_inside == -1);
    scene_free(&s);
    (void)header;
}

static char captured[8192];

/* Loads text with stderr captured; true if it failed with `msg` at the start of a line. */
static void expect_error(const char *text, const char *msg)
{
    fflush(stderr);
    FILE *tmp = tmpfile();
    int saved = dup(fileno(stderr));
    dup2(fileno(tmp), fileno(stderr));
    scene s;
    sl_status st = builder_load_string("bad.pbrt", text, &s);
    fflush(stderr);
    dup2(saved, fileno(stderr));
    close(saved);
    rewind(tmp);
    size_t n = fread(captured, 1, sizeof captured - 1, tmp);
    captured[n] = '\0';
    fclose(tmp);
    CHECK(st == SL_ERROR);
    if (st == SL_OK)
        scene_free(&s);
    if (!strstr(captured, msg)) {
        CHECK(!"error message");
        fprintf(stderr, "input: %s\nwant: %s\ngot:  %s", text, msg, captured);
    }
}

static void test_errors(void)
{
    expect_error("MakeNamedMedium \"m\" \"string type\" \"cloudy\"\nWorldBegin\n",
                 "bad.pbrt:1:1: error: unknown medium type \"cloudy\"");
    expect_error(
        "MakeNamedMedium \"m\" \"string type\" \"homogeneous\" \"string preset\" \"Mud\"\n",
        "bad.pbrt:1:49: error: unknown medium preset \"Mud\"");
    expect_error("MakeNamedMedium \"m\" \"string type\" \"homogeneous\"\n"
                 "  \"rgb sigma_a\" [0.1 -0.2 0.3]\n",
                 "bad.pbrt:2:3: error: sigma_a must not be negative");
    expect_error("MakeNamedMedium \"m\" \"string type\" \"homogeneous\" \"float sigma_s\" [-1]\n",
                 "bad.pbrt:1:49: error: sigma_s must not be negative");
    expect_error("MakeNamedMedium \"m\" \"string type\" \"homogeneous\" \"float g\" 1\n",
                 "bad.pbrt:1:49: error: g must lie strictly between -1 and 1");
    expect_error(
        "MakeNamedMedium \"m\" \"string type\" \"heterogeneous\" \"integer nx\" 2\n"
        "  \"float density\" [1 2 3]\n",
        "bad.pbrt:2:3: error: heterogeneous medium: 3 density values for a 2x1x1 grid (2)");
    expect_error("MakeNamedMedium \"m\" \"string type\" \"heterogeneous\" \"float density\" [-1]\n",
                 "bad.pbrt:1:51: error: heterogeneous medium: density 0 is -1");
    expect_error("MakeNamedMedium \"m\" \"string type\" \"heterogeneous\" \"float density\" [1]\n"
                 "  \"point p1\" [0 1 1]\n",
                 "bad.pbrt:2:3: error: heterogeneous medium: the box p0..p1 is empty");
    expect_error("MakeNamedMedium \"m\"\n", "bad.pbrt:1:1: error: MakeNamedMedium \"m\" needs");
    expect_error("WorldBegin\nMediumInterface \"fog\" \"\"\n",
                 "bad.pbrt:2:1: error: MediumInterface: no medium named \"fog\"");
}

/* Every prefix of scenes/fog.pbrt, and copies with bytes replaced, load or
 * fail with an error, never crash (the sanitizer build checks memory). */
static void test_robust(void)
{
    const char *src = getenv("SL_SOURCE_DIR");
    char path[4096];
    snprintf(path, sizeof path, "%s/scenes/fog.pbrt", src ? src : "..");
    FILE *f = fopen(path, "rb");
    if (!f) {
        printf("no %s; robustness skipped\n", path);
        return;
    }
    static char text[1 << 16], buf[1 << 16];
    size_t n = fread(text, 1, sizeof text - 1, f);
    fclose(f);
    text[n] = '\0';
    scene s;
    CHECK(builder_load_string("fog.pbrt", text, &s) == SL_OK);
    if (s.nmedia == 2)
        scene_free(&s);
    else
        CHECK(!"fog.pbrt has two media");
    if (!freopen("/dev/null", "w", stderr))
        return;
    size_t step = quick ? 37 : 5;
    int loaded = 0;
    for (size_t len = 0; len < n; len += step) {
        memcpy(buf, text, len);
        buf[len] = '\0';
        if (builder_load_string("prefix.pbrt", buf, &s) == SL_OK) {
            loaded++;
            scene_free(&s);
        }
    }
    static const char junk[] = "\"[]#0-.e \n9";
    rng r;
    rng_seed(&r, 5, 1);
    for (int k = 0; k < (quick ? 200 : 1000); k++) {
        memcpy(buf, text, n + 1);
        for (int j = 0; j < 2; j++)
            buf[rng_u32(&r) % n] = junk[rng_u32(&r) % (sizeof junk - 1)];
        if (builder_load_string("mutated.pbrt", buf, &s) == SL_OK)
            scene_free(&s);
    }
    CHECK(loaded > 0);
}

int main(void)
{
    quick = getenv("SL_TEST_QUICK") != NULL;
    error_set_quiet(true);
    test_slab();
    test_grid();
    test_hg();
    test_builder();
    test_errors();
    test_robust(); /* last: it silences stderr */
    return check_done("test_medium");
}
