/* Tests of materials: creation with pbrt-v3 defaults through a fake resolver
 * (standing in for the builder), then the BSDFs they produce, checked through
 * the bsdf API: Monte Carlo albedos with fixed seeds and 5-sigma tolerances
 * from the estimated standard error, exact specular weights, Fresnel at normal
 * incidence, copper colour, warnings for unsupported input. */
#include <stdlib.h>
#include <string.h>

#include "check.h"
#define CHECK_PARAMS_FILE "test.pbrt"
#include "check_params.h"
#include "shading/materials.h"
#include "base/rng.h"
#include "load/builder.h"
#include "shading/surface.h"
#include "trace/accel.h"

/* ---- a fake builder: texture and material arrays of a hand-made scene ---- */

#define FAKE_MAX 256
#include "check_scene.h"

static const texture_resolver RES = {NULL, fake_input};

/* Creates a material from l (freed here); returns its index, -1 on failure. */
static int make(const char *type, param_list *l)
{
    material m;
    sl_status st = materials_create(type, l, test_loc(1), &RES, &m);
    params_free(l);
    if (st != SL_OK || S.nmaterials >= FAKE_MAX)
        return -1;
    MAT[S.nmaterials] = m;
    return S.nmaterials++;
}

static int make_default(const char *type)
{
    param_list l;
    params_init(&l);
    return make(type, &l);
}

/* ---- shading ---- */

static const surface_ctx SC = {
    .p = {0.0f, 0.0f, 0.0f},
    .ng = {0.0f, 0.0f, 1.0f},
    .ns = {0.0f, 0.0f, 1.0f},
    .dpdu = {1.0f, 0.0f, 0.0f},
    .uv = {0.5f, 0.5f},
};

static vec3 dir_at(float theta_deg)
{
    float t = sl_radians(theta_deg);
    return v3(sinf(t), 0.0f, cosf(t));
}

static float tex_value(int tex)
{
    texture_ctx c = {.uv = SC.uv, .p = SC.p};
    return textures_eval_float(&S, tex, &c);
}

typedef struct estimate {
    vec3 mean, se; /* standard error of the mean */
} estimate;

/* Albedo sum f |cos| / pdf over bsdf_sample_f samples (specular ones
 * included), with its standard error per channel. */
static estimate albedo(const bsdf *b, vec3 wo, int n, uint64_t seed)
{
    rng r;
    rng_seed(&r, 7, seed);
    double s[3] = {0}, s2[3] = {0};
    for (int i = 0; i < n; i++) {
        float ul = rng_float(&r);
        vec2 u = v2(rng_float(&r), rng_float(&r));
        bsdf_sample bs;
        if (!bsdf_sample_f(b, wo, ul, u, &bs))
            continue;
        vec3 w = v3_scale(bs.f, v3_absdot(bs.wi, SC.ns) / bs.pdf);
        for (int c = 0; c < 3; c++) {
            double x = (double)v3_get(w, c);
            s[c] += x;
            s2[c] += x * x;
        }
    }
    float m[3], e[3];
    for (int c = 0; c < 3; c++) {
        double mean = s[c] / n;
        double var = s2[c] / n - mean * mean;
        m[c] = (float)mean;
        e[c] = (float)sqrt(fmax(var, 0.0) / n);
    }
    return (estimate){v3(m[0], m[1], m[2]), v3(e[0], e[1], e[2])};
}

/* The same integral of bsdf_f |cos| by uniform hemisphere sampling: checks
 * that what bsdf_f says and what the sampler produces agree. */
static estimate albedo_uniform(const bsdf *b, vec3 wo, int n, uint64_t seed)
{
    rng r;
    rng_seed(&r, 11, seed);
    double s[3] = {0}, s2[3] = {0};
    for (int i = 0; i < n; i++) {
        float z = rng_float(&r), phi = 2.0f * SL_PI * rng_float(&r);
        float rad = sqrtf(fmaxf(0.0f, 1.0f - z * z));
        vec3 wi = v3(rad * cosf(phi), rad * sinf(phi), z);
        vec3 w = v3_scale(bsdf_f(b, wo, wi), z * 2.0f * SL_PI);
        for (int c = 0; c < 3; c++) {
            double x = (double)v3_get(w, c);
            s[c] += x;
            s2[c] += x * x;
        }
    }
    float m[3], e[3];
    for (int c = 0; c < 3; c++) {
        double mean = s[c] / n;
        m[c] = (float)mean;
        e[c] = (float)sqrt(fmax(s2[c] / n - mean * mean, 0.0) / n);
    }
    return (estimate){v3(m[0], m[1], m[2]), v3(e[0], e[1], e[2])};
}

/* 5 sigma, with a floor for zero-variance estimates (float rounding). */
static double tol5(float se)
{
    return 5.0 * (double)se + 1e-4;
}

/* ---- tests ---- */

static void test_matte(void)
{
    int m = make_default("matte");
    CHECK(m >= 0);
    CHECK(MAT[m].kind == MAT_MATTE);
    bsdf b;
    CHECK(materials_bsdf(&S, m, &SC, &b));
    CHECK(b.n == 1 && b.b[0].kind == BXDF_LAMBERT);
    vec3 f = bsdf_f(&b, dir_at(30.0f), dir_at(-60.0f));
    CHECK_NEAR(f.x, 0.5f * SL_INV_PI, 1e-6);
    CHECK_NEAR(f.z, 0.5f * SL_INV_PI, 1e-6);
    for (int a = 0; a <= 80; a += 40) {
        estimate e = albedo(&b, dir_at((float)a), 20000, 1 + (uint64_t)a);
        CHECK_NEAR(e.mean.x, 0.5f, tol5(e.se.x));
        CHECK_NEAR(e.mean.y, 0.5f, tol5(e.se.y));
        estimate u = albedo_uniform(&b, dir_at((float)a), 20000, 2 + (uint64_t)a);
        CHECK_NEAR(u.mean.x, 0.5f, tol5(u.se.x));
    }
    CHECK(!materials_is_specular(&S, m));

    /* Oren-Nayar: sigma in degrees; darker than Lambert, sampling consistent */
    param_list l;
    params_init(&l);
    add_rgb(&l, "Kd", 0.8, 0.4, 0.2);
    add_float(&l, "sigma", 30.0);
    int on = make("matte", &l);
    CHECK(materials_bsdf(&S, on, &SC, &b));
    CHECK(b.n == 1 && b.b[0].kind == BXDF_OREN_NAYAR);
    estimate e = albedo(&b, dir_at(60.0f), 40000, 5);
    estimate u = albedo_uniform(&b, dir_at(60.0f), 40000, 6);
    CHECK_NEAR(e.mean.x, u.mean.x, 5.0 * sqrt((double)(e.se.x * e.se.x + u.se.x * u.se.x)) + 1e-4);
    CHECK(e.mean.x < 0.8f && e.mean.x > 0.6f);
    CHECK_NEAR(e.mean.y / e.mean.x, 0.5f, 1e-3); /* colour ratios kept */

    /* negative colours are clamped to 0 (pbrt-v3 Clamp) */
    params_init(&l);
    add_rgb(&l, "Kd", -1.0, 0.5, 0.5);
    int neg = make("matte", &l);
    CHECK(materials_bsdf(&S, neg, &SC, &b));
    f = bsdf_f(&b, dir_at(0.0f), dir_at(10.0f));
    CHECK(f.x == 0.0f && f.y > 0.0f);
}

static void test_mirror(void)
{
    int m = make_default("mirror");
    bsdf b;
    CHECK(materials_bsdf(&S, m, &SC, &b));
    CHECK(materials_is_specular(&S, m));
    vec3 wo = v3_norm(v3(0.3f, -0.4f, 0.8f));
    bsdf_sample bs;
    CHECK(bsdf_sample_f(&b, wo, 0.3f, v2(0.2f, 0.7f), &bs));
    CHECK(bs.specular && !bs.transmission);
    CHECK_NEAR(bs.wi.x, -wo.x, 1e-6);
    CHECK_NEAR(bs.wi.y, -wo.y, 1e-6);
    CHECK_NEAR(bs.wi.z, wo.z, 1e-6);
    vec3 w = v3_scale(bs.f, v3_absdot(bs.wi, SC.ns) / bs.pdf);
    CHECK_NEAR(w.x, 0.9f, 1e-5);
    CHECK_NEAR(w.z, 0.9f, 1e-5);
    /* a delta: no value for any explicit pair */
    CHECK(v3_is_black(bsdf_f(&b, wo, bs.wi)));

    param_list l;
    params_init(&l);
    add_rgb(&l, "Kr", 0.2, 0.5, 1.0);
    int c = make("mirror", &l);
    CHECK(materials_bsdf(&S, c, &SC, &b));
    CHECK(bsdf_sample_f(&b, dir_at(70.0f), 0.5f, v2(0.5f, 0.5f), &bs));
    w = v3_scale(bs.f, v3_absdot(bs.wi, SC.ns) / bs.pdf);
    CHECK_NEAR(w.x, 0.2f, 1e-5);
    CHECK_NEAR(w.y, 0.5f, 1e-5);
    CHECK_NEAR(w.z, 1.0f, 1e-5);
}

static void test_glass(void)
{
    int m = make_default("glass");
    CHECK(MAT[m].kind == MAT_GLASS);
    CHECK_NEAR(tex_value(MAT[m].eta), 1.5f, 0.0);
    CHECK(materials_is_specular(&S, m));
    bsdf b;
    CHECK(materials_bsdf(&S, m, &SC, &b));
    CHECK(b.n == 1 && b.b[0].kind == BXDF_FRESNEL_SPECULAR);

    /* normal incidence: reflection picked with probability ((1.5-1)/(1.5+1))^2 = 4% */
    vec3 wo = v3(0.0f, 0.0f, 1.0f);
    bsdf_sample bs;
    CHECK(bsdf_sample_f(&b, wo, 0.5f, v2(0.01f, 0.5f), &bs));
    CHECK(!bs.transmission && bs.specular);
    CHECK_NEAR(bs.pdf, 0.04f, 1e-5);
    CHECK_NEAR(bs.f.x * v3_absdot(bs.wi, SC.ns) / bs.pdf, 1.0f, 1e-5); /* Kr F / F */
    CHECK(bsdf_sample_f(&b, wo, 0.5f, v2(0.5f, 0.5f), &bs));
    CHECK(bs.transmission);
    CHECK_NEAR(bs.wi.z, -1.0f, 1e-6);
    CHECK_NEAR(bs.pdf, 0.96f, 1e-5);
    /* radiance is compressed by (1/1.5)^2 entering the glass */
    CHECK_NEAR(bs.f.x * v3_absdot(bs.wi, SC.ns) / bs.pdf, 1.0f / 2.25f, 1e-5);

    /* and statistically: the fraction of reflected samples */
    rng r;
    rng_seed(&r, 3, 99);
    int n = 20000, refl = 0;
    for (int i = 0; i < n; i++)
        if (bsdf_sample_f(&b, wo, rng_float(&r), v2(rng_float(&r), rng_float(&r)), &bs) &&
            !bs.transmission)
            refl++;
    double frac = (double)refl / n, sd = sqrt(0.04 * 0.96 / n);
    CHECK_NEAR(frac, 0.04, 5.0 * sd);

    /* the older parameter name "index" */
    param_list l;
    params_init(&l);
    add_float(&l, "index", 1.33);
    int ix = make("glass", &l);
    CHECK_NEAR(tex_value(MAT[ix].eta), 1.33f, 1e-6);
    /* with both, eta wins and index is reported unused */
    params_init(&l);
    add_float(&l, "eta", 2.0);
    add_float(&l, "index", 1.33);
    int w0 = error_warning_count();
    int both = make("glass", &l);
    CHECK(error_warning_count() == w0 + 1);
    CHECK_NEAR(tex_value(MAT[both].eta), 2.0f, 1e-6);

    /* rough glass: microfacet reflection + transmission, not specular, albedo <= 1 */
    params_init(&l);
    add_float(&l, "uroughness", 0.3);
    add_float(&l, "vroughness", 0.3);
    int rg = make("glass", &l);
    CHECK(!materials_is_specular(&S, rg));
    CHECK(materials_bsdf(&S, rg, &SC, &b));
    CHECK(b.n == 2);
    CHECK(b.b[0].kind == BXDF_MICROFACET_REFLECTION && b.b[1].kind == BXDF_MICROFACET_TRANSMISSION);
    CHECK_NEAR(b.b[0].alpha_x, bsdf_roughness_to_alpha(0.3f), 1e-6);
    estimate e = albedo(&b, dir_at(30.0f), 40000, 17);
    CHECK(e.mean.x <= 1.0f + (float)tol5(e.se.x));
    CHECK(e.mean.x > 0.3f);

    /* remaproughness false: alphas as given */
    params_init(&l);
    add_float(&l, "uroughness", 0.2);
    add_float(&l, "vroughness", 0.4);
    add_bool(&l, "remaproughness", false);
    int raw = make("glass", &l);
    CHECK(materials_bsdf(&S, raw, &SC, &b));
    CHECK(b.n == 2);
    CHECK_NEAR(b.b[0].alpha_x, 0.2f, 1e-6);
    CHECK_NEAR(b.b[0].alpha_y, 0.4f, 1e-6);

    /* rough along v only is still rough glass */
    params_init(&l);
    add_float(&l, "vroughness", 0.3);
    int rv = make("glass", &l);
    CHECK(!materials_is_specular(&S, rv));
    CHECK(materials_bsdf(&S, rv, &SC, &b));
    CHECK(b.n == 2 && b.b[0].kind == BXDF_MICROFACET_REFLECTION);
}

static void test_plastic(void)
{
    int m = make_default("plastic");
    CHECK(MAT[m].kind == MAT_PLASTIC);
    CHECK_NEAR(tex_value(MAT[m].Kd), 0.25f, 0.0);
    CHECK_NEAR(tex_value(MAT[m].Ks), 0.25f, 0.0);
    CHECK_NEAR(tex_value(MAT[m].roughness), 0.1f, 1e-7);
    CHECK(MAT[m].remap_roughness);
    bsdf b;
    CHECK(materials_bsdf(&S, m, &SC, &b));
    CHECK(b.n == 2 && b.b[0].kind == BXDF_LAMBERT && b.b[1].kind == BXDF_MICROFACET_REFLECTION);
    CHECK_NEAR(b.b[1].alpha_x, bsdf_roughness_to_alpha(0.1f), 1e-6);
    CHECK(!materials_is_specular(&S, m));

    /* energy: Kd + Ks = 1 may not reflect more than 1, and no less than Kd */
    param_list l;
    params_init(&l);
    add_rgb(&l, "Kd", 0.6, 0.6, 0.6);
    add_rgb(&l, "Ks", 0.4, 0.4, 0.4);
    add_float(&l, "roughness", 0.05);
    int p = make("plastic", &l);
    CHECK(materials_bsdf(&S, p, &SC, &b));
    for (int a = 0; a <= 85; a += 17) {
        estimate e = albedo(&b, dir_at((float)a), 40000, 40 + (uint64_t)a);
        CHECK(e.mean.x <= 1.0f + (float)tol5(e.se.x));
        CHECK(e.mean.x >= 0.6f - (float)tol5(e.se.x));
        estimate u = albedo_uniform(&b, dir_at((float)a), 40000, 80 + (uint64_t)a);
        double both = 5.0 * sqrt((double)(e.se.x * e.se.x + u.se.x * u.se.x)) + 1e-4;
        CHECK_NEAR(e.mean.x, u.mean.x, both);
    }

    /* a glossy highlight: far above the diffuse value in the mirror direction */
    params_init(&l);
    add_float(&l, "roughness", 0.02);
    add_bool(&l, "remaproughness", false);
    int g = make("plastic", &l);
    CHECK(materials_bsdf(&S, g, &SC, &b));
    CHECK_NEAR(b.b[1].alpha_x, 0.02f, 1e-7);
    vec3 wo = dir_at(20.0f), wr = v3(-wo.x, -wo.y, wo.z);
    CHECK(bsdf_f(&b, wo, wr).x > 10.0f * 0.25f * SL_INV_PI);

    /* pbrt-v3's plastic Fresnel is FresnelDielectric(1.5, 1) (source, not book):
     * 4% at normal incidence, total reflection past asin(1/1.5) = 41.8 degrees.
     * A smooth specular coat (alpha below 1e-3 becomes a delta) shows it exactly. */
    params_init(&l);
    add_rgb(&l, "Kd", 0.0, 0.0, 0.0);
    add_rgb(&l, "Ks", 1.0, 1.0, 1.0);
    add_float(&l, "roughness", 0.0);
    add_bool(&l, "remaproughness", false);
    int coat = make("plastic", &l);
    CHECK(materials_bsdf(&S, coat, &SC, &b));
    CHECK(b.n == 1);
    bsdf_sample bs;
    CHECK(bsdf_sample_f(&b, dir_at(0.0f), 0.5f, v2(0.5f, 0.5f), &bs));
    CHECK_NEAR(bs.f.x * v3_absdot(bs.wi, SC.ns) / bs.pdf, 0.04f, 1e-5);
    CHECK(bsdf_sample_f(&b, dir_at(60.0f), 0.5f, v2(0.5f, 0.5f), &bs));
    CHECK_NEAR(bs.f.x * v3_absdot(bs.wi, SC.ns) / bs.pdf, 1.0f, 1e-5);
}

static void test_metal(void)
{
    int m = make_default("metal");
    CHECK(MAT[m].kind == MAT_METAL);
    CHECK(MAT[m].uroughness == -1 && MAT[m].vroughness == -1);
    texture_ctx c = {.uv = SC.uv};
    vec3 eta = textures_eval(&S, MAT[m].eta, &c), k = textures_eval(&S, MAT[m].k, &c);
    /* copper: red reflects most */
    vec3 r0 = bsdf_fr_conductor(1.0f, v3s(1.0f), eta, k);
    CHECK(r0.x > r0.y && r0.y > r0.z);
    CHECK(r0.x > 0.9f && r0.z < 0.6f);
    bsdf b;
    CHECK(materials_bsdf(&S, m, &SC, &b));
    CHECK(b.n == 1 && b.b[0].kind == BXDF_MICROFACET_REFLECTION);
    CHECK_NEAR(b.b[0].alpha_x, bsdf_roughness_to_alpha(0.01f), 1e-6);
    CHECK(!materials_is_specular(&S, m));
    estimate e = albedo(&b, dir_at(0.0f), 20000, 21);
    CHECK(e.mean.x > e.mean.y + (float)tol5(e.se.x + e.se.y));
    CHECK(e.mean.y > e.mean.z + (float)tol5(e.se.y + e.se.z));
    CHECK(e.mean.x <= r0.x + (float)tol5(e.se.x));
    CHECK(e.mean.x > 0.8f);

    /* uroughness overrides roughness along u only */
    param_list l;
    params_init(&l);
    add_float(&l, "uroughness", 0.5);
    add_float(&l, "roughness", 0.2);
    int an = make("metal", &l);
    CHECK(MAT[an].uroughness >= 0 && MAT[an].vroughness == -1);
    CHECK(materials_bsdf(&S, an, &SC, &b));
    CHECK_NEAR(b.b[0].alpha_x, bsdf_roughness_to_alpha(0.5f), 1e-6);
    CHECK_NEAR(b.b[0].alpha_y, bsdf_roughness_to_alpha(0.2f), 1e-6);

    /* given eta and k are used */
    params_init(&l);
    add_rgb(&l, "eta", 0.2, 0.2, 0.2);
    add_rgb(&l, "k", 3.0, 3.0, 3.0);
    int silver = make("metal", &l);
    CHECK_NEAR(textures_eval(&S, MAT[silver].k, &c).y, 3.0f, 1e-6);
}

static void test_none_and_unsupported(void)
{
    bsdf b;
    int n = make_default("none");
    CHECK(MAT[n].kind == MAT_NONE);
    CHECK(!materials_bsdf(&S, n, &SC, &b));
    CHECK(!materials_is_specular(&S, n));
    int e = make_default("");
    CHECK(MAT[e].kind == MAT_NONE);
    CHECK(!materials_bsdf(&S, -1, &SC, &b));
    CHECK(!materials_bsdf(&S, S.nmaterials + 3, &SC, &b));

    /* an unknown type: one warning, a grey matte */
    int w0 = error_warning_count();
    int u = make_default("velvetish");
    CHECK(error_warning_count() == w0 + 1);
    CHECK(u >= 0 && MAT[u].kind == MAT_MATTE);
    CHECK(materials_bsdf(&S, u, &SC, &b));
    CHECK_NEAR(bsdf_f(&b, dir_at(10.0f), dir_at(20.0f)).y, 0.5f * SL_INV_PI, 1e-6);

    /* fourier (unsupported): a matte of its Kd, its other parameters not
     * reported one by one */
    param_list l;
    params_init(&l);
    add_rgb(&l, "Kd", 0.1, 0.2, 0.3);
    add_rgb(&l, "Ks", 0.5, 0.5, 0.5);
    add_float(&l, "roughness", 0.3);
    w0 = error_warning_count();
    int ub = make("fourier", &l);
    CHECK(error_warning_count() == w0 + 1);
    CHECK(MAT[ub].kind == MAT_MATTE);
    CHECK(materials_bsdf(&S, ub, &SC, &b));
    vec3 f = bsdf_f(&b, dir_at(10.0f), dir_at(20.0f));
    CHECK_NEAR(f.x, 0.1f * SL_INV_PI, 1e-6);
    CHECK_NEAR(f.z, 0.3f * SL_INV_PI, 1e-6);

    /* disney: its "color", from a named texture, is kept in Kd */
    int red = add_const(v3(0.9f, 0.1f, 0.1f), "red", false);
    params_init(&l);
    add_texture(&l, "color", "red");
    int dn = make("disney", &l);
    CHECK(MAT[dn].kind == MAT_DISNEY && MAT[dn].Kd == red);

    /* bumpmap: resolved as a float texture, no warning */
    int bumps = add_const(v3s(0.1f), "bumps", true);
    params_init(&l);
    add_texture(&l, "bumpmap", "bumps");
    w0 = error_warning_count();
    int bm = make("matte", &l);
    CHECK(bm >= 0 && error_warning_count() == w0);
    CHECK(bm >= 0 && MAT[bm].bump == bumps);

    /* unused parameters of supported types are reported */
    params_init(&l);
    add_float(&l, "roughness", 0.3);
    w0 = error_warning_count();
    CHECK(make("mirror", &l) >= 0);
    CHECK(error_warning_count() == w0 + 1);

    /* a missing named texture is an error, not a crash */
    int e0 = error_error_count();
    params_init(&l);
    add_texture(&l, "Kd", "nosuch");
    CHECK(make("matte", &l) == -1);
    CHECK(error_error_count() == e0 + 1);
    params_init(&l);
    add_texture(&l, "Kd", "bumps"); /* a float texture where a colour is needed */
    CHECK(make("plastic", &l) == -1);
    CHECK(error_error_count() == e0 + 2);
}

static void test_textured(void)
{
    /* a checkerboard Kd: the BSDF follows uv */
    int white = add_const(v3s(1.0f), NULL, false), black = add_const(v3s(0.0f), NULL, false);
    texture cb = {.kind = TEX_CHECKERBOARD,
                  .tex1 = white,
                  .tex2 = black,
                  .amount = -1,
                  .su = 2.0f,
                  .sv = 2.0f};
    add_tex(cb, "checks", false);
    param_list l;
    params_init(&l);
    add_texture(&l, "Kd", "checks");
    int m = make("matte", &l);
    surface_ctx sc = SC;
    bsdf b;
    sc.uv = v2(0.25f, 0.25f);
    CHECK(materials_bsdf(&S, m, &sc, &b));
    CHECK_NEAR(bsdf_f(&b, dir_at(0.0f), dir_at(30.0f)).x, SL_INV_PI, 1e-6);
    sc.uv = v2(0.75f, 0.25f);
    CHECK(materials_bsdf(&S, m, &sc, &b));
    CHECK(v3_is_black(bsdf_f(&b, dir_at(0.0f), dir_at(30.0f))));

    /* glass whose roughness is a varying texture is not declared specular */
    add_tex((texture){.kind = TEX_CHECKERBOARD,
                      .tex1 = add_const(v3s(0.0f), NULL, true),
                      .tex2 = add_const(v3s(0.2f), NULL, true),
                      .amount = -1,
                      .su = 1.0f,
                      .sv = 1.0f},
            "rough", true);
    params_init(&l);
    add_texture(&l, "uroughness", "rough");
    int g = make("glass", &l);
    CHECK(!materials_is_specular(&S, g));
}

/* surface_from_hit_shading skips a sphere's, disk's or mesh's uv and dpdv exactly where the
 * material does not read them, and agrees with surface_from_hit on the rest;
 * materials_reads_uv answers per material kind and input. */
static const char *uv_scene =
    "WorldBegin\n"
    "Texture \"c\" \"color\" \"checkerboard\" \"float uscale\" 4\n"
    "Texture \"b\" \"float\" \"scale\" \"float tex1\" 0.01\n"
    "AttributeBegin Translate -3 0 0 Material \"matte\" \"rgb Kd\" [0.5 0.4 0.3] "
    "Shape \"sphere\" AttributeEnd\n"
    "AttributeBegin Translate 0 0 0 Material \"matte\" \"texture Kd\" \"c\" "
    "Shape \"sphere\" AttributeEnd\n"
    "AttributeBegin Translate 3 0 0 Material \"plastic\" \"texture bumpmap\" \"b\" "
    "Shape \"sphere\" AttributeEnd\n"
    "AttributeBegin Translate 6 0 0 Material \"glass\" "
    "Shape \"disk\" AttributeEnd\n"
    "AttributeBegin Translate 9 0 0 Material \"uber\" "
    "Shape \"sphere\" AttributeEnd\n"
    "AttributeBegin Translate 12 0 0 Material \"matte\" \"rgb Kd\" [0.5 0.4 0.3] "
    "Shape \"trianglemesh\" \"integer indices\" [0 1 2 0 2 3] "
    "\"point P\" [-1 -1 0 1 -1 0 1 1 0 -1 1 0] AttributeEnd\n"
    "AttributeBegin Translate 15 0 0 Material \"matte\" \"texture Kd\" \"c\" "
    "Shape \"trianglemesh\" \"integer indices\" [0 1 2 0 2 3] "
    "\"point P\" [-1 -1 0 1 -1 0 1 1 0 -1 1 0] AttributeEnd\n"
    "WorldEnd\n";

static bool same3(vec3 a, vec3 b)
{
    return a.x == b.x && a.y == b.y && a.z == b.z;
}

static void test_reads_uv(void)
{
    scene s;
    accel *a = NULL;
    if (builder_load_string("uv.pbrt", uv_scene, &s) != SL_OK) {
        CHECK(!"uv scene loads");
        return;
    }
    CHECK(accel_build(&s, &a) == SL_OK);
    /* Expected per shape, in file order: constant matte no; textured matte,
     * bump-mapped plastic yes; constant glass no; uber (not inspected) yes;
     * meshes: constant matte no, textured matte yes. */
    const bool expect[] = {false, true, true, false, true, false, true};
    CHECK(s.nshapes == 7);
    for (int i = 0; i < s.nshapes && i < 7 && a; i++) {
        CHECK(materials_reads_uv(&s, s.shapes[i].material) == expect[i]);
        ray r = {v3(-3.0f + 3.0f * (float)i + 0.3f, 0.2f, 5.0f), v3(0, 0, -1), 0.0f, INFINITY};
        hit h;
        CHECK(accel_intersect(a, &r, &h, NULL) && h.shape == i);
        surface full, sh;
        surface_from_hit(&s, &r, &h, &full);
        surface_from_hit_shading(&s, &r, &h, &sh);
        CHECK(same3(full.p, sh.p) && same3(full.ng, sh.ng) && same3(full.ns, sh.ns) &&
              same3(full.dpdu, sh.dpdu) && full.material == sh.material);
        if (expect[i]) {
            CHECK(same3(full.dpdv, sh.dpdv) && full.uv.x == sh.uv.x && full.uv.y == sh.uv.y);
        } else {
            CHECK(v3_is_black(sh.dpdv) && sh.uv.x == 0.0f && sh.uv.y == 0.0f);
            CHECK(!v3_is_black(full.dpdv));
        }
    }
    CHECK(!materials_reads_uv(&s, -1));
    accel_free(a);
    scene_free(&s);
}

/* Mesh triangles' frames computed once at load (tri_frame) give exactly
 * the per-hit values: with and without uv and normals, reversed, with
 * degenerate uv (dp/du from the edges). */
static const char mesh_scene[] =
    "WorldBegin\n"
    "Material \"matte\"\n"
    "Shape \"trianglemesh\" \"integer indices\" [0 1 2 0 2 3] "
    "\"point P\" [-1.3 -1 0 -0.2 -1.1 0.1 -0.1 1 0 -1.2 0.9 -0.1] "
    "\"normal N\" [0.1 0 1 0 0.2 1 -0.1 0 1 0 -0.3 1] \"float uv\" [0 0 0.7 0 1 1.2 0 1]\n"
    "Shape \"trianglemesh\" \"integer indices\" [0 1 2 0 2 3] "
    "\"point P\" [0.2 -1 0 1.3 -1 0.2 1.2 1.1 0 0.1 1 0.1]\n"
    "AttributeBegin ReverseOrientation "
    "Shape \"trianglemesh\" \"integer indices\" [0 1 2] "
    "\"point P\" [1.6 -1 0 2.6 -1 0.1 2.5 1 0] \"float uv\" [0.5 0.5 0.5 0.5 0.5 0.5]\n"
    "AttributeEnd\n"
    "WorldEnd\n";

static bool same_surface(const surface *a, const surface *b)
{
    return same3(a->p, b->p) && same3(a->ng, b->ng) && same3(a->ns, b->ns) &&
           same3(a->dpdu, b->dpdu) && same3(a->dpdv, b->dpdv) && a->uv.x == b->uv.x &&
           a->uv.y == b->uv.y && a->shape == b->shape;
}

static void test_mesh_frames(void)
{
    scene s;
    accel *a = NULL;
    if (builder_load_string("mesh.pbrt", mesh_scene, &s) != SL_OK) {
        CHECK(!"mesh scene loads");
        return;
    }
    CHECK(accel_build(&s, &a) == SL_OK);
    CHECK(s.nshapes == 3);
    int hits = 0;
    for (int i = 0; i < 60 && a; i++) {
        float x = -1.25f + 3.8f * (float)i / 59.0f,
              y = -0.9f + 1.7f * (float)((i * 7) % 13) / 12.0f;
        ray r = {v3(x, y, 3.0f), v3(0.01f * (float)(i % 5), -0.02f, -1.0f), 0.0f, INFINITY};
        hit h;
        if (!accel_intersect(a, &r, &h, NULL))
            continue;
        hits++;
        shape *sh = &s.shapes[h.shape];
        CHECK(sh->tri_frame != NULL);
        surface cached, direct;
        surface_from_hit(&s, &r, &h, &cached);
        vec3 ns_c, ns_d;
        vec3 ng_c = surface_triangle_normal(sh, h.prim, h.u, h.v, &ns_c);
        float *keep = sh->tri_frame;
        sh->tri_frame = NULL;
        surface_from_hit(&s, &r, &h, &direct);
        vec3 ng_d = surface_triangle_normal(sh, h.prim, h.u, h.v, &ns_d);
        sh->tri_frame = keep;
        CHECK(same_surface(&cached, &direct));
        CHECK(same3(ng_c, ng_d) && same3(ns_c, ns_d));
    }
    CHECK(hits >= 40);
    accel_free(a);
    scene_free(&s);
}

int main(void)
{
    error_set_quiet(true);
    S.textures = TEX;
    S.materials = MAT;
    test_matte();
    test_mirror();
    test_glass();
    test_plastic();
    test_metal();
    test_none_and_unsupported();
    test_textured();
    test_reads_uv();
    test_mesh_frames();
    return check_done("test_materials");
}
