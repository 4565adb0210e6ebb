/* Lights of pbrt-v3 with images and cones, loaded through the builder from
 * scene text and small OpenEXR files written here:
 *
 * - infinite with "mapname": pbrt-v3's direction mapping hits the expected
 *   texels (texel centres, the phi seam, the pole, a rotated LightSource);
 *   "L" and "scale" multiply; the sampling pdf integrates to 1 (uniform-sphere
 *   MC); sampled directions follow the pdf (chi-square on a (theta, phi)
 *   grid, expected counts by quadrature of the pdf); samples report the pdf
 *   and radiance of their direction; the integral of L by importance
 *   sampling agrees with uniform sampling; a constant map gives the radiance
 *   and the irradiance (pi L) of a constant infinite light.
 * - spot: pbrt-v3's falloff ((cos - cos_total) / (cos_start - cos_total))^4
 *   at known angles, "conedeltaangle", the LightSource transform.
 * - point: pbrt-v3 adds "from" in world space (Translate(from) * CTM).
 * - goniometric and projection: the intensity in directions built by hand to
 *   hit texel centres, zero outside the projection frustum, and the power of
 *   the projection light.
 * - images through image_read: a PFM written by hand maps with row 0 at the
 *   top; missing, broken and unknown-format images are errors, without crashes.
 * - sampling without a shadow ray (light selection by position builds on it):
 *   lights_sample_unshadowed, lights_area_point + lights_area_toward and
 *   lights_area_weight_sum give lights_sample's values bit for bit, for every
 *   light kind and points in front of, beside and behind one-sided lights;
 *   the weight sum over many points (four at a time with SSE2) equals the
 *   ordered sum of the single-point weights bit for bit.
 * - one light: lights_select returns it with probability exactly 1.
 *
 * Statistical tolerances are 4.5 standard errors estimated from the samples. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <stdint.h>
#include <string.h>
#include <unistd.h>

#include "load/builder.h"
#include "check.h"
#include "io/exr.h"
#include "shading/lights.h"
#include "base/rng.h"
#include "base/transform.h"

static bool quick;
static char dir[64];

static void free_scene(scene *s)
{
    for (int i = 0; i < s->nlights; i++)
        scene_light_free(&s->lights[i]);
    scene_free(s);
}

/* Writes an RGB EXR of w x h texels from f(x, y). */
static bool write_map(const char *name, int w, int h, vec3 (*f)(int x, int y))
{
    float *px = malloc((size_t)w * (size_t)h * 3 * sizeof *px);
    if (!px)
        return false;
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++) {
            vec3 c = f(x, y);
            float *p = &px[3 * (y * w + x)];
            p[0] = c.x, p[1] = c.y, p[2] = c.z;
        }
    char path[256];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    exr_layer layer = {"", 3, px};
    sl_status st = exr_write(path, w, h, &layer, 1, NULL, 0);
    free(px);
    return st == SL_OK;
}

/* Loads "WorldBegin <body> WorldEnd" as if from dir/scene.pbrt. */
static sl_status load(const char *body, scene *s)
{
    char name[128], text[4096];
    snprintf(name, sizeof name, "%s/scene.pbrt", dir);
    snprintf(text, sizeof text, "WorldBegin\n%s\nWorldEnd\n", body);
    return builder_load_string(name, text, s);
}

static bool near3(vec3 a, vec3 b, float rel)
{
    float tol =
        rel * fmaxf(1e-6f, v3_max_comp(v3_max(v3(fabsf(b.x), fabsf(b.y), fabsf(b.z)), v3s(0))));
    return fabsf(a.x - b.x) <= tol && fabsf(a.y - b.y) <= tol && fabsf(a.z - b.z) <= tol;
}

static vec3 sph(float theta, float phi)
{
    return v3(sinf(theta) * cosf(phi), sinf(theta) * sinf(phi), cosf(theta));
}

/* ---- the direction mapping ---- */

static vec3 distinct8x4(int x, int y)
{
    return v3((float)x + 1, (float)y + 1, 100.0f + x + 8 * y);
}

static void test_env_mapping(void)
{
    CHECK(write_map("distinct.exr", 8, 4, distinct8x4));
    scene s;
    /* Rotate -90 about x takes light +z (map row 0) to world +y, as in
     * anim-bluespheres: world (x, y, z) = light (x, -z... ) by hand below. */
    sl_status st = load("AttributeBegin\nRotate -90 1 0 0\n"
                        "LightSource \"infinite\" \"string mapname\" \"distinct.exr\" "
                        "\"rgb L\" [2 1 0.5] \"float scale\" 1.5\nAttributeEnd",
                        &s);
    CHECK(st == SL_OK);
    if (st != SL_OK)
        return;
    CHECK(s.nlights == 1 && s.infinite_light == 0);
    const light *l = &s.lights[0];
    vec3 k = v3(3, 1.5f, 0.75f);
    for (int y = 0; y < 4; y++)
        for (int x = 0; x < 8; x++) {
            vec3 wl = sph(SL_PI * ((float)y + 0.5f) / 4, 2 * SL_PI * ((float)x + 0.5f) / 8);
            /* Rotation by -90 degrees about x: (x, y, z) -> (x, z, -y). */
            vec3 ww = v3(wl.x, wl.z, -wl.y);
            vec3 want = v3_mul(k, distinct8x4(x, y));
            CHECK(near3(lights_infinite_le(l, ww), want, 1e-4f));
            CHECK(near3(lights_escaped(&s, ww), want, 1e-4f));
        }
    /* Near the pole (world up) rows clamp: row 0 alone, at column 3's centre. */
    vec3 wp = sph(0.01f, 2 * SL_PI * 3.5f / 8);
    CHECK(near3(lights_infinite_le(l, v3(wp.x, wp.z, -wp.y)), v3_mul(k, distinct8x4(3, 0)), 1e-4f));
    /* Light +x (phi = 0, theta = pi/2) is world +x: halfway across the seam
     * between columns 7 and 0, and between rows 1 and 2. */
    vec3 seam = v3_scale(v3_add(v3_add(distinct8x4(7, 1), distinct8x4(0, 1)),
                                v3_add(distinct8x4(7, 2), distinct8x4(0, 2))),
                         0.25f);
    CHECK(near3(lights_infinite_le(l, v3(1, 0, 0)), v3_mul(k, seam), 1e-4f));
    /* Light -y (phi = 3pi/2, theta = pi/2) is world +z: columns 5 and 6, rows 1 and 2. */
    vec3 mid = v3_scale(v3_add(v3_add(distinct8x4(5, 1), distinct8x4(6, 1)),
                               v3_add(distinct8x4(5, 2), distinct8x4(6, 2))),
                        0.25f);
    CHECK(near3(lights_infinite_le(l, v3(0, 0, 1)), v3_mul(k, mid), 1e-4f));
    /* The mean emission for the power: L * scale * mean texel. */
    vec3 mean = v3(4.5f, 2.5f, 100 + 3.5f + 8 * 1.5f);
    CHECK(near3(l->L, v3_mul(k, mean), 1e-4f));
    free_scene(&s);
}

/* ---- sampling the environment ---- */

/* A sky gradient, a bright sun texel and a black patch. */
static vec3 sky32x16(int x, int y)
{
    if (x == 20 && y == 4)
        return v3(60, 50, 40);
    if (y == 12 && x < 10)
        return v3s(0);
    return v3(0.2f + 0.8f * (float)y / 15, 0.5f, 1 - 0.5f * (float)x / 31);
}

static void test_env_sampling(void)
{
    CHECK(write_map("sky.exr", 32, 16, sky32x16));
    scene s;
    sl_status st = load("AttributeBegin\nRotate 30 1 1 0\n"
                        "LightSource \"infinite\" \"string mapname\" \"sky.exr\"\nAttributeEnd",
                        &s);
    CHECK(st == SL_OK);
    if (st != SL_OK)
        return;
    const light *l = &s.lights[0];
    transform rot = transform_rotate(30, 1, 1, 0);
    int n = quick ? 40000 : 400000;
    rng r;
    rng_seed(&r, 7, 11);

    /* The pdf integrates to 1 over the sphere. */
    double sum = 0, sum2 = 0;
    for (int i = 0; i < n; i++) {
        vec3 w = sampling_uniform_sphere(v2(rng_float(&r), rng_float(&r)));
        double v = (double)lights_infinite_dir_pdf(l, w) * 4 * M_PI;
        sum += v;
        sum2 += v * v;
    }
    double mean = sum / n, se = sqrt((sum2 / n - mean * mean) / n);
    CHECK_NEAR(mean, 1.0, 4.5 * se);

    /* Histogram on a 16 x 8 (phi, theta) grid of light space against the pdf's
     * quadrature (4 x 4 midpoints per bin: exact for a pdf constant on texel cells). */
    enum { NP = 16, NT = 8 };
    double expect[NT][NP], count[NT][NP];
    memset(count, 0, sizeof count);
    for (int b = 0; b < NT; b++)
        for (int a = 0; a < NP; a++) {
            double p = 0;
            for (int j = 0; j < 4; j++)
                for (int i = 0; i < 4; i++) {
                    float u = ((float)a + ((float)i + 0.5f) / 4) / NP;
                    float v = ((float)b + ((float)j + 0.5f) / 4) / NT;
                    vec3 ww = transform_vector(&rot, sph(v * SL_PI, u * 2 * SL_PI));
                    p += (double)lights_infinite_dir_pdf(l, ww) * 2 * M_PI * M_PI *
                         sin((double)v * M_PI);
                }
            expect[b][a] = p / (16.0 * NP * NT);
        }
    double total = 0, is_sum[3] = {0}, is_sum2[3] = {0};
    int consistent = 0;
    for (int i = 0; i < n; i++) {
        vec3 wi, L;
        float pdf;
        if (!lights_sample_infinite(l, v2(rng_float(&r), rng_float(&r)), &wi, &L, &pdf))
            continue;
        if (fabsf(pdf - lights_infinite_dir_pdf(l, wi)) <= 1e-3f * pdf &&
            near3(L, lights_infinite_le(l, wi), 1e-3f))
            consistent++;
        vec3 wl = transform_vector_inv(&rot, wi);
        double theta = acos(fmax(-1.0, fmin(1.0, (double)wl.z)));
        double phi = atan2((double)wl.y, (double)wl.x);
        if (phi < 0)
            phi += 2 * M_PI;
        int a = (int)(phi / (2 * M_PI) * NP), b = (int)(theta / M_PI * NT);
        count[b < NT ? b : NT - 1][a < NP ? a : NP - 1]++;
        total++;
        for (int c = 0; c < 3; c++) {
            double v = (double)v3_get(L, c) / (double)pdf;
            is_sum[c] += v;
            is_sum2[c] += v * v;
        }
    }
    /* Directions that round onto a texel-cell boundary may land in the neighbour. */
    CHECK(consistent >= n - n / 20000);
    double chi2 = 0, rest_o = 0, rest_e = 0;
    int bins = 0;
    for (int b = 0; b < NT; b++)
        for (int a = 0; a < NP; a++) {
            double e = expect[b][a] * total;
            if (e < 5) {
                rest_o += count[b][a];
                rest_e += e;
                continue;
            }
            chi2 += (count[b][a] - e) * (count[b][a] - e) / e;
            bins++;
        }
    if (rest_e >= 5) {
        chi2 += (rest_o - rest_e) * (rest_o - rest_e) / rest_e;
        bins++;
    } else {
        CHECK(rest_o <= 5 + 5 * sqrt(rest_e));
    }
    double dof = bins - 1;
    CHECK(chi2 < dof + 5 * sqrt(2 * dof));
    printf("env map: pdf integral %.4f +- %.4f, chi2 %.1f for %d dof, %d/%d samples consistent\n",
           mean, se, chi2, (int)dof, consistent, n);

    /* The integral of L: importance sampling against uniform sampling. */
    double un_sum[3] = {0}, un_sum2[3] = {0};
    for (int i = 0; i < n; i++) {
        vec3 w = sampling_uniform_sphere(v2(rng_float(&r), rng_float(&r)));
        vec3 L = lights_infinite_le(l, w);
        for (int c = 0; c < 3; c++) {
            double v = (double)v3_get(L, c) * 4 * M_PI;
            un_sum[c] += v;
            un_sum2[c] += v * v;
        }
    }
    for (int c = 0; c < 3; c++) {
        double mi = is_sum[c] / n, vi = (is_sum2[c] / n - mi * mi) / n;
        double mu = un_sum[c] / n, vu = (un_sum2[c] / n - mu * mu) / n;
        CHECK_NEAR(mi, mu, 4.5 * sqrt(vi + vu));
        printf("  integral of L[%d]: importance %.4f +- %.4f, uniform %.4f +- %.4f\n", c, mi,
               sqrt(vi), mu, sqrt(vu));
        /* Importance sampling is the point: far less noise than uniform. */
        CHECK(vi < 0.25 * vu);
    }
    free_scene(&s);
}

static vec3 grey4x2(int x, int y)
{
    return v3(0.8f, 0.8f, 0.8f);
}

/* Irradiance at a point with normal +z by light sampling: pi L for constant L. */
static void irradiance(const scene *s, int li, rng *r, int n, double *mean, double *se)
{
    surface sf;
    memset(&sf, 0, sizeof sf);
    sf.ng = sf.ns = v3(0, 0, 1);
    sf.light = -1;
    double sum = 0, sum2 = 0;
    for (int i = 0; i < n; i++) {
        light_sample ls;
        double v = 0;
        if (lights_sample(s, li, &sf, v2(rng_float(r), rng_float(r)), &ls))
            v = (double)ls.L.y * fmax(0.0, (double)ls.wi.z) / (double)ls.pdf;
        sum += v;
        sum2 += v * v;
    }
    *mean = sum / n;
    *se = sqrt((sum2 / n - *mean * *mean) / n);
}

static void test_env_constant(void)
{
    CHECK(write_map("grey.exr", 4, 2, grey4x2));
    scene s;
    sl_status st = load("AttributeBegin\nRotate 50 0 1 1\n"
                        "LightSource \"infinite\" \"string mapname\" \"grey.exr\" "
                        "\"rgb L\" [0.5 1 2]\nAttributeEnd\n"
                        "LightSource \"infinite\" \"rgb L\" [0.4 0.8 1.6]",
                        &s);
    CHECK(st == SL_OK);
    if (st != SL_OK)
        return;
    CHECK(s.nlights == 2);
    rng r;
    rng_seed(&r, 3, 5);
    for (int i = 0; i < 100; i++) {
        vec3 w = sampling_uniform_sphere(v2(rng_float(&r), rng_float(&r)));
        CHECK(
            near3(lights_infinite_le(&s.lights[0], w), lights_infinite_le(&s.lights[1], w), 1e-5f));
    }
    CHECK(near3(s.lights[0].L, s.lights[1].L, 1e-6f));
    CHECK_NEAR(s.lights[0].power, s.lights[1].power, 1e-5 * (double)s.lights[1].power);
    int n = quick ? 20000 : 200000;
    for (int li = 0; li < 2; li++) {
        double m, se;
        irradiance(&s, li, &r, n, &m, &se);
        CHECK_NEAR(m, M_PI * 0.8, 4.5 * se + 1e-6);
        printf("constant %s: irradiance %.5f +- %.5f (pi L = %.5f)\n", li ? "light" : "map", m, se,
               M_PI * 0.8);
    }
    free_scene(&s);
}

/* ---- spot and point ---- */

static float falloff(float deg, float cone, float start)
{
    float c = cosf(sl_radians(deg)), ct = cosf(sl_radians(cone)), cs = cosf(sl_radians(start));
    if (c < ct)
        return 0;
    if (c > cs)
        return 1;
    float d = (c - ct) / (cs - ct);
    return d * d * d * d;
}

static void test_spot_point(void)
{
    scene s;
    sl_status st = load("AttributeBegin\nTranslate 1 1 1\nRotate 90 0 0 1\n"
                        "LightSource \"spot\" \"rgb I\" [2 2 2] \"float scale\" 3 "
                        "\"point from\" [0 0 1] \"point to\" [1 0 1] "
                        "\"float coneangle\" 30 \"float conedeltaangle\" 10\n"
                        "LightSource \"point\" \"point from\" [1 0 0] \"rgb I\" [1 2 3] "
                        "\"rgb scale\" [2 2 2]\nAttributeEnd",
                        &s);
    CHECK(st == SL_OK);
    if (st != SL_OK)
        return;
    const light *sp = &s.lights[0], *pt = &s.lights[1];
    /* Rotate 90 about z: (x, y, z) -> (-y, x, z); the axis +x becomes +y. */
    CHECK(near3(sp->pos, v3(1, 1, 2), 1e-5f));
    static const float angles[] = {0, 10, 19.5f, 20.5f, 25, 29.5f, 30.5f, 90, 180};
    for (size_t i = 0; i < sizeof angles / sizeof *angles; i++) {
        float a = sl_radians(angles[i]);
        vec3 w = v3(sinf(a), cosf(a), 0);
        float want = 6 * falloff(angles[i], 30, 20);
        vec3 got = lights_intensity(sp, w);
        CHECK_NEAR(got.x, want, 1e-4f);
        CHECK_NEAR(got.z, want, 1e-4f);
        /* The same by lights_sample from a point 2 away along w. */
        surface sf;
        memset(&sf, 0, sizeof sf);
        sf.p = v3_add(sp->pos, v3_scale(w, 2));
        sf.ng = sf.ns = v3_neg(w);
        light_sample ls;
        bool ok = lights_sample(&s, 0, &sf, v2(0.5f, 0.5f), &ls);
        CHECK(ok == (want > 0));
        if (ok)
            CHECK_NEAR(ls.L.y, want / 4, 1e-4f);
    }
    /* by hand: ((.90631 - .86603) / (.93969 - .86603))^4 */
    CHECK_NEAR(falloff(25, 30, 20), 0.08941, 1e-4);
    /* pbrt-v3: point lights are at CTM(0) + from. */
    CHECK(near3(pt->pos, v3(2, 1, 1), 1e-5f));
    CHECK(near3(lights_intensity(pt, v3(0, 1, 0)), v3(2, 4, 6), 1e-6f));
    CHECK_NEAR(pt->power, 4 * M_PI * 4, 1e-3);
    free_scene(&s);
}

/* ---- goniometric and projection ---- */

static vec3 distinct4x2(int x, int y)
{
    return v3((float)x + 1, 10.0f * ((float)y + 1), 3);
}

static void test_goniometric_projection(void)
{
    CHECK(write_map("distinct4x2.exr", 4, 2, distinct4x2));
    scene s;
    sl_status st = load("AttributeBegin\nTranslate 1 2 3\nRotate 90 0 0 1\n"
                        "LightSource \"goniometric\" \"string mapname\" \"distinct.exr\" "
                        "\"rgb I\" [1 2 4] \"float scale\" 0.5\nAttributeEnd\n"
                        "AttributeBegin\nRotate 90 0 1 0\n"
                        "LightSource \"projection\" \"string mapname\" \"distinct4x2.exr\" "
                        "\"float fov\" 60 \"rgb I\" [2 2 2]\nAttributeEnd",
                        &s);
    CHECK(st == SL_OK);
    if (st != SL_OK)
        return;
    const light *g = &s.lights[0], *pr = &s.lights[1];
    CHECK(near3(g->pos, v3(1, 2, 3), 1e-5f));
    vec3 k = v3(0.5f, 1, 2);
    for (int y = 0; y < 4; y++)
        for (int x = 0; x < 8; x++) {
            /* pbrt-v3 swaps y and z before taking (theta, phi). */
            vec3 sw = sph(SL_PI * ((float)y + 0.5f) / 4, 2 * SL_PI * ((float)x + 0.5f) / 8);
            vec3 wl = v3(sw.x, sw.z, sw.y);
            vec3 ww = v3(-wl.y, wl.x, wl.z); /* Rotate 90 about z */
            vec3 want = v3_mul(k, distinct8x4(x, y));
            CHECK(near3(lights_intensity(g, ww), want, 1e-4f));
            surface sf;
            memset(&sf, 0, sizeof sf);
            sf.p = v3_add(g->pos, v3_scale(ww, 2));
            sf.ng = sf.ns = v3_neg(ww);
            light_sample ls;
            CHECK(lights_sample(&s, 0, &sf, v2(0.5f, 0.5f), &ls) &&
                  near3(ls.L, v3_scale(want, 0.25f), 1e-4f));
        }

    /* Projection: aspect 2, screen [-2, 2] x [-1, 1] at tan(30 deg). Rotate 90
     * about y: (x, y, z) -> (z, y, -x). */
    float t = tanf(sl_radians(30));
    for (int y = 0; y < 2; y++)
        for (int x = 0; x < 4; x++) {
            float px = (float)x - 1.5f, py = (float)y - 0.5f;
            vec3 ww = v3_norm(v3(1, py * t, -px * t));
            CHECK(near3(lights_intensity(pr, ww), v3_scale(distinct4x2(x, y), 2), 1e-4f));
        }
    CHECK(v3_is_black(lights_intensity(pr, v3_norm(v3(1, 0, -2.2f * t)))));
    CHECK(v3_is_black(lights_intensity(pr, v3_norm(v3(1, 1.1f * t, 0)))));
    CHECK(v3_is_black(lights_intensity(pr, v3(-1, 0, 0))));
    CHECK(!v3_is_black(lights_intensity(pr, v3_norm(v3(1, 0, -1.9f * t)))));
    /* pbrt-v3's power: 2 pi I mean (1 - cos(atan(tan(fov/2) sqrt(1 + 1/aspect^2)))). */
    double mean = (2.5 + 15 + 3) / 3.0 * 2;
    double power = 2 * M_PI * mean * (1 - cos(atan(tan(M_PI / 6) * sqrt(1.25))));
    CHECK_NEAR(pr->power, power, 1e-4 * power);
    free_scene(&s);
}

/* ---- bad input ---- */

static void test_bad_files(void)
{
    scene s;
    int errors = error_error_count();
    CHECK(load("LightSource \"infinite\" \"string mapname\" \"missing.exr\"", &s) != SL_OK);
    CHECK(error_error_count() > errors);
    char path[256];
    snprintf(path, sizeof path, "%s/broken.exr", dir);
    FILE *f = fopen(path, "wb");
    if (f) {
        fputs("v/1\001 this is not an OpenEXR file", f);
        fclose(f);
    }
    CHECK(load("LightSource \"goniometric\" \"string mapname\" \"broken.exr\"", &s) != SL_OK);
    snprintf(path, sizeof path, "%s/sky.hdr", dir);
    f = fopen(path, "wb");
    if (f) {
        fputs("#?RADIANCE\n", f);
        fclose(f);
    }
    CHECK(load("LightSource \"projection\" \"string mapname\" \"sky.hdr\"", &s) != SL_OK);
}

/* A PFM (written here by hand: rows bottom to top, little endian for a
 * negative scale) through image_read: 2 x 2 texels, row 0 at the top. */
static void test_pfm(void)
{
    char path[256];
    snprintf(path, sizeof path, "%s/map.pfm", dir);
    FILE *f = fopen(path, "wb");
    if (!f) {
        CHECK(!"cannot write the PFM");
        return;
    }
    /* bottom row (theta > pi/2) first: texels (0,1) (1,1); then the top row (0,0) (1,0) */
    const float px[12] = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12};
    fputs("PF\n2 2\n-1.0\n", f);
    for (int i = 0; i < 12; i++) {
        unsigned char b[4];
        uint32_t u;
        memcpy(&u, &px[i], 4);
        for (int k = 0; k < 4; k++)
            b[k] = (unsigned char)(u >> (8 * k));
        fwrite(b, 1, 4, f);
    }
    fclose(f);
    scene s;
    sl_status st = load("LightSource \"infinite\" \"string mapname\" \"map.pfm\"", &s);
    CHECK(st == SL_OK);
    if (st != SL_OK)
        return;
    /* Texel centres: theta = pi/4 (top row) or 3pi/4, phi = pi/2 or 3pi/2. */
    CHECK(near3(lights_infinite_le(&s.lights[0], sph(SL_PI / 4, SL_PI / 2)), v3(7, 8, 9), 1e-5f));
    CHECK(near3(lights_infinite_le(&s.lights[0], sph(SL_PI / 4, 1.5f * SL_PI)), v3(10, 11, 12),
                1e-5f));
    CHECK(
        near3(lights_infinite_le(&s.lights[0], sph(0.75f * SL_PI, SL_PI / 2)), v3(1, 2, 3), 1e-5f));
    free_scene(&s);
    remove(path);
}

static bool same_bits(const void *a, const void *b, size_t n)
{
    return memcmp(a, b, n) == 0;
}

static bool same_sample(const light_sample *a, const light_sample *b)
{
    return same_bits(&a->wi, &b->wi, sizeof a->wi) && same_bits(&a->L, &b->L, sizeof a->L) &&
           same_bits(&a->pdf, &b->pdf, sizeof a->pdf) && a->delta == b->delta &&
           same_bits(&a->p, &b->p, sizeof a->p) && same_bits(&a->n, &b->n, sizeof a->n);
}

static void test_unshadowed(void)
{
    scene s;
    CHECK(load("LightSource \"point\" \"point from\" [0 3 0] \"rgb I\" [1 2 3]\n"
               "LightSource \"spot\" \"point from\" [1 3 0] \"point to\" [1 0 0]\n"
               "LightSource \"distant\" \"point from\" [0 1 1] \"point to\" [0 0 0]\n"
               "AttributeBegin\n"
               "AreaLightSource \"diffuse\" \"rgb L\" [4 5 6]\n"
               "Shape \"trianglemesh\" \"integer indices\" [0 1 2 0 2 3]\n"
               "  \"point P\" [-1 2 -1 -1 2 1 1 2 1 1 2 -1]\n"
               "AttributeEnd\n"
               "AttributeBegin\n"
               "AreaLightSource \"diffuse\" \"rgb L\" [1 1 1] \"bool twosided\" true\n"
               "Translate 2 1 0\n"
               "Shape \"sphere\" \"float radius\" 0.3\n"
               "AttributeEnd\n"
               "Shape \"trianglemesh\" \"integer indices\" [0 1 2 0 2 3]\n"
               "  \"point P\" [-5 0 -5 5 0 -5 5 0 5 -5 0 5]\n",
               &s) == SL_OK);
    CHECK(s.nlights == 5);
    rng r;
    rng_seed(&r, 7, 3);
    int area = 0, nonzero = 0, zero = 0;
    /* Per light, the points and weights so far: lights_area_weight_sum over
     * many points at once (four at a time where SSE2 is) must equal the sum
     * of its single-point weights in order. */
    enum { NPTS = 403 };
    static vec3 at_l[5][NPTS], p_l[5][NPTS], n_l[5][NPTS];
    static double want_l[5][NPTS];
    int np_l[5] = {0};
    for (int k = 0; k < 2000; k++) {
        int l = k % s.nlights;
        /* Points below, level with and above the one-sided ceiling panel. */
        vec3 at = v3(-3 + 6 * rng_float(&r), -0.5f + 3.5f * rng_float(&r), -3 + 6 * rng_float(&r));
        vec2 u = v2(rng_float(&r), rng_float(&r));
        surface sf = {.p = at, .ng = v3(0, 1, 0), .ns = v3(0, 1, 0), .shape = -1, .light = -1};
        light_sample a, b;
        memset(&a, 0, sizeof a);
        memset(&b, 0, sizeof b);
        bool oka = lights_sample(&s, l, &sf, u, &a);
        CHECK(oka == lights_sample_unshadowed(&s, l, at, u, &b));
        if (oka)
            CHECK(same_sample(&a, &b));
        if (s.lights[l].kind != LIGHT_AREA)
            continue;
        area++;
        vec3 p, n;
        lights_area_point(&s, l, u, &p, &n);
        light_sample c;
        memset(&c, 0, sizeof c);
        CHECK(oka == lights_area_toward(&s, l, at, p, n, &c));
        double w = lights_area_weight_sum(&s, l, &at, &p, &n, 1), want = 0;
        if (oka) {
            CHECK(same_sample(&a, &c));
            want = (double)v3_avg(a.L) / (double)a.pdf;
            if (!(isfinite(want) && want > 0))
                want = 0;
        }
        CHECK(same_bits(&w, &want, sizeof w));
        nonzero += w > 0;
        zero += w == 0;
        if (np_l[l] < NPTS) {
            int i = np_l[l]++;
            at_l[l][i] = at, p_l[l][i] = p, n_l[l][i] = n, want_l[l][i] = want;
        }
    }
    CHECK(area == 800 && nonzero > 100 && zero > 100);
    int blocks = 0;
    for (int l = 0; l < s.nlights; l++)
        for (int count = 1; count <= np_l[l]; count += count < 9 ? 1 : 37) {
            double want = 0;
            for (int i = 0; i < count; i++)
                want += want_l[l][i];
            double w = lights_area_weight_sum(&s, l, at_l[l], p_l[l], n_l[l], count);
            CHECK(same_bits(&w, &want, sizeof w));
            blocks++;
        }
    CHECK(blocks > 30);
    free_scene(&s);

    CHECK(load("LightSource \"point\" \"point from\" [0 3 0] \"rgb I\" [1 2 3]\n", &s) == SL_OK);
    float sel = 0;
    CHECK(lights_select(&s, 0.7f, &sel) == 0 && sel == 1.0f);
    CHECK(lights_select_pdf(&s, 0) == 1.0f && lights_select_pdf(&s, 1) == 0.0f);
    free_scene(&s);
}

int main(void)
{
    quick = getenv("SL_TEST_QUICK") != NULL;
    error_set_quiet(true);
    snprintf(dir, sizeof dir, "/tmp/sl_test_lights_XXXXXX");
    if (!mkdtemp(dir)) {
        perror("mkdtemp");
        return 1;
    }
    test_env_mapping();
    test_env_sampling();
    test_env_constant();
    test_spot_point();
    test_goniometric_projection();
    test_bad_files();
    test_pfm();
    test_unshadowed();
    static const char *files[] = {"distinct.exr",    "sky.exr",    "grey.exr",
                                  "distinct4x2.exr", "broken.exr", "sky.hdr"};
    for (size_t i = 0; i < sizeof files / sizeof *files; i++) {
        char path[256];
        snprintf(path, sizeof path, "%s/%s", dir, files[i]);
        remove(path);
    }
    rmdir(dir);
    return check_done("test_lights");
}
