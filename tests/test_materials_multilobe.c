/* Tests of the pbrt-v3 materials added after the first six (uber, substrate,
 * translucent, disney, mix, kdsubsurface, subsurface) and of bump mapping,
 * through materials_create_ex with fake resolvers and the bsdf API:
 *   - white-furnace albedos (sampled, fixed seeds) <= 1 + 5 sigma at several
 *     angles, equal to the independent uniform-sphere integral of bsdf_f;
 *     exact values where they are known (uber Kd = 1: 1; kdsubsurface:
 *     F + (1 - F) Kd);
 *   - sampled directions against bsdf_pdf (chi-square, as tests/test_bsdf.c);
 *   - reciprocity of the reflection lobes;
 *   - f at hand-computed configurations (Disney at normal incidence);
 *   - mix = amount f1 + (1 - amount) f2;
 *   - bump mapping: a step in the bump texture tilts the shading normal by
 *     atan(delta / (du |dpdu|)), computed by hand. */
#include <stdlib.h>
#include <string.h>

#include "check.h"
#define CHECK_PARAMS_FILE "extra.pbrt"
#include "check_params.h"
#include "check_bsdf.h"
#include "check_stats.h"
#include "shading/materials.h"
#include "base/rng.h"

static bool quick, verbose;

/* ---- a fake builder ---- */

#define FAKE_MAX 512
#include "check_scene.h"

static const char *MATNAME[FAKE_MAX];

static int fake_named(void *user, const char *name)
{
    for (int i = S.nmaterials - 1; i >= 0; i--)
        if (MATNAME[i] && strcmp(MATNAME[i], name) == 0)
            return i;
    return -1;
}

static const texture_resolver RES = {NULL, fake_input};
static const material_resolver MRES = {NULL, fake_named};

/* Creates material `name` (may be NULL) from l (freed here); -1 on failure. */
static int make_named(const char *name, const char *type, param_list *l,
                      const material_resolver *mres)
{
    material m;
    sl_status st = materials_create_ex(type, l, test_loc(1), &RES, mres, &m);
    params_free(l);
    if (st != SL_OK || S.nmaterials >= FAKE_MAX)
        return -1;
    MAT[S.nmaterials] = m;
    MATNAME[S.nmaterials] = name;
    return S.nmaterials++;
}

static int make(const char *type, param_list *l)
{
    return make_named(NULL, type, l, &MRES);
}

/* ---- shading at a tilted frame ---- */

static vec3 tilted_n(void)
{
    return v3_norm(v3(0.3f, -0.5f, 0.8f));
}

static surface_ctx tilted_sc(void)
{
    vec3 n = tilted_n();
    vec3 t = v3_norm(v3_sub(v3(1.0f, 0.2f, 0.1f), v3_scale(n, v3_dot(n, v3(1.0f, 0.2f, 0.1f)))));
    surface_ctx sc = {.p = v3s(0.0f),
                      .ng = n,
                      .ns = n,
                      .dpdu = t,
                      .uv = v2(0.3f, 0.6f),
                      .dpdv = v3_cross(n, t),
                      .footprint = 0.0f};
    return sc;
}

static vec3 uniform_sphere(vec2 u)
{
    float z = 1.0f - 2.0f * u.x, r = sqrtf(fmaxf(0.0f, 1.0f - z * z)), phi = 2.0f * SL_PI * u.y;
    return v3(r * cosf(phi), r * sinf(phi), z);
}

static bool rel_close(double a, double b, double rel, double abs_tol)
{
    return fabs(a - b) <= rel * fmax(fabs(a), fabs(b)) + abs_tol;
}

/* ---- statistics ---- */

#define NCOS 20
#define NPHI 32

typedef struct furnace {
    double albedo[3], se[3];
} furnace;

/* Samples b at wo (world, from the shading frame's local cos_o, phi_o):
 * every non-specular sample's f and pdf must be bsdf_f and bsdf_pdf; the
 * albedo must not exceed 1 (5 sigma) and must equal the uniform-sphere
 * integral of bsdf_f |cos|; without deltas the directions must follow
 * bsdf_pdf (chi-square). Returns the sampled albedo. */
static furnace check_bsdf_max(const char *what, const bsdf *b, float cos_o, float phi_o,
                              uint64_t seed, double max_albedo)
{
    const int N = quick ? 20000 : 60000, NU = quick ? 20000 : 60000;
    char name[160];
    snprintf(name, sizeof name, "%s, cos(wo) %g", what, (double)cos_o);
    const frame *fr = &b->shading;
    vec3 n = fr->n;
    vec3 wo = frame_to_world(fr, dir_cos_phi(cos_o, phi_o));
    bool deltas = false;
    for (int i = 0; i < b->n; i++) {
        bxdf_kind k = b->b[i].kind;
        if (k == BXDF_SPECULAR_REFLECTION || k == BXDF_SPECULAR_TRANSMISSION ||
            k == BXDF_FRESNEL_SPECULAR)
            deltas = true;
    }
    rng r;
    rng_seed(&r, seed, 3);
    static double obs[NCOS * NPHI], expd[NCOS * NPHI];
    memset(obs, 0, sizeof obs);
    moments w = {.n = N};
    long bad = 0, mismatch = 0;
    for (int i = 0; i < N; i++) {
        bsdf_sample s;
        float ul = rng_float(&r);
        vec2 u = v2(rng_float(&r), rng_float(&r));
        if (!bsdf_sample_f(b, wo, ul, u, &s)) {
            mom_add(&w, v3s(0.0f));
            continue;
        }
        if (!v3_is_finite(s.f) || !(s.pdf > 0.0f) || !isfinite(s.pdf) ||
            fabsf(v3_len(s.wi) - 1.0f) > 1e-4f) {
            bad++;
            mom_add(&w, v3s(0.0f));
            continue;
        }
        mom_add(&w, v3_scale(s.f, v3_absdot(s.wi, n) / s.pdf));
        if (s.specular)
            continue;
        vec3 f = bsdf_f(b, wo, s.wi);
        float pdf = bsdf_pdf(b, wo, s.wi);
        if (!rel_close(s.pdf, pdf, 1e-3, 1e-7) || !rel_close(s.f.x, f.x, 1e-3, 1e-7) ||
            !rel_close(s.f.y, f.y, 1e-3, 1e-7) || !rel_close(s.f.z, f.z, 1e-3, 1e-7))
            mismatch++;
        obs[check_dir_bin(frame_to_local(fr, s.wi), NCOS, NPHI)] += 1.0;
    }
    CHECK(bad == 0);
    CHECK(mismatch == 0);
    if (bad || mismatch)
        fprintf(stderr, "  %s: %ld bad samples, %ld f/pdf mismatches\n", name, bad, mismatch);
    furnace out;
    for (int k = 0; k < 3; k++) {
        out.albedo[k] = mom_mean(&w, k);
        out.se[k] = mom_se(&w, k);
        CHECK(out.albedo[k] <= max_albedo + 5.0 * out.se[k] + 1e-4);
        if (!(out.albedo[k] <= max_albedo + 5.0 * out.se[k] + 1e-4))
            fprintf(stderr, "  %s: albedo %g (se %g)\n", name, out.albedo[k], out.se[k]);
    }
    if (deltas)
        return out;

    /* The same integral by uniform sphere sampling of bsdf_f. */
    moments g = {.n = NU}, p = {.n = NU};
    for (int i = 0; i < NU; i++) {
        vec3 wi = uniform_sphere(v2(rng_float(&r), rng_float(&r)));
        mom_add(&g, v3_scale(bsdf_f(b, wo, wi), v3_absdot(wi, n) * 4.0f * SL_PI));
        mom_add(&p, v3s(bsdf_pdf(b, wo, wi) * 4.0f * SL_PI));
    }
    for (int k = 0; k < 3; k++) {
        double d = fabs(mom_mean(&g, k) - out.albedo[k]);
        double tol = 5.0 * hypot(mom_se(&g, k), out.se[k]) + 1e-4;
        CHECK(d <= tol);
        if (!(d <= tol))
            fprintf(stderr, "  %s: sampled albedo %g vs uniform %g (tol %g)\n", name, out.albedo[k],
                    mom_mean(&g, k), tol);
    }
    /* The pdf integrates to at most 1. */
    CHECK(mom_mean(&p, 0) <= 1.0 + 5.0 * mom_se(&p, 0) + 1e-4);

    /* Narrow lobes near the horizon (grazing wo) need a finer integration. */
    const int SUBC = cos_o < 0.15f ? 64 : 16, SUBP = cos_o < 0.15f ? 32 : 8;
    check_bsdf_expected(expd, NCOS, NPHI, SUBC, SUBP, N, b, wo, fr);
    CHECK(check_chi2(name, obs, expd, NCOS * NPHI, 3.0));
    return out;
}

static furnace check_bsdf(const char *what, const bsdf *b, float cos_o, float phi_o, uint64_t seed)
{
    return check_bsdf_max(what, b, cos_o, phi_o, seed, 1.0);
}

/* check_bsdf for material m at the tilted frame, at several angles; the
 * albedo must stay below max_albedo (1 for energy-conserving models). */
static void check_material_max(const char *what, int m, uint64_t seed, double max_albedo)
{
    static const float cos_os[] = {0.95f, 0.6f, 0.25f, 0.08f};
    surface_ctx sc = tilted_sc();
    bsdf b;
    CHECK(m >= 0);
    if (m < 0)
        return;
    CHECK(materials_bsdf(&S, m, &sc, &b));
    for (int i = 0; i < 4; i++) {
        furnace f = check_bsdf_max(what, &b, cos_os[i], 0.4f + 1.7f * (float)i,
                                   seed * 10 + (uint64_t)i, max_albedo);
        if (verbose)
            printf("%-32s cos(wo) %.2f: albedo %.4f %.4f %.4f (se %.4f)\n", what, (double)cos_os[i],
                   f.albedo[0], f.albedo[1], f.albedo[2], f.se[0]);
    }
}

static void check_material(const char *what, int m, uint64_t seed)
{
    check_material_max(what, m, seed, 1.0);
}

/* f(wo, wi) = f(wi, wo) for random pairs above the surface. */
static void check_reciprocity(const char *what, int m)
{
    surface_ctx sc = tilted_sc();
    bsdf b;
    materials_bsdf(&S, m, &sc, &b);
    rng r;
    rng_seed(&r, 99, 5);
    int bad = 0;
    for (int i = 0; i < 2000; i++) {
        vec3 a = uniform_sphere(v2(rng_float(&r), rng_float(&r)));
        vec3 c = uniform_sphere(v2(rng_float(&r), rng_float(&r)));
        a.z = fabsf(a.z);
        c.z = fabsf(c.z);
        vec3 wo = frame_to_world(&b.shading, a), wi = frame_to_world(&b.shading, c);
        vec3 f1 = bsdf_f(&b, wo, wi), f2 = bsdf_f(&b, wi, wo);
        for (int k = 0; k < 3; k++)
            if (!rel_close(v3_get(f1, k), v3_get(f2, k), 2e-4, 1e-6))
                bad++;
    }
    CHECK(bad == 0);
    if (bad)
        fprintf(stderr, "  %s: %d non-reciprocal values\n", what, bad);
}

/* ---- tests ---- */

static void test_uber(void)
{
    param_list l;
    params_init(&l);
    int def = make("uber", &l);
    CHECK(def >= 0 && MAT[def].kind == MAT_UBER);
    check_material("uber default", def, 1);
    check_reciprocity("uber default", def);

    /* Kd = 1, nothing else: a white Lambertian, albedo exactly 1. */
    params_init(&l);
    add_rgb(&l, "Kd", 1, 1, 1);
    add_rgb(&l, "Ks", 0, 0, 0);
    int white = make("uber", &l);
    surface_ctx sc = tilted_sc();
    bsdf b;
    materials_bsdf(&S, white, &sc, &b);
    CHECK(b.n == 1);
    for (int i = 0; i < 3; i++) {
        furnace f = check_bsdf("uber Kd 1", &b, 0.9f - 0.4f * (float)i, 1.0f, 40 + (uint64_t)i);
        CHECK_NEAR(f.albedo[0], 1.0, 1e-3);
    }

    /* Anisotropic roughness, mirror and glass lobes, half opaque: deltas
     * (energy only). */
    params_init(&l);
    add_rgb(&l, "Kd", 0.25, 0.25, 0.25);
    add_rgb(&l, "Ks", 0.25, 0.25, 0.25);
    add_rgb(&l, "Kr", 0.5, 0.5, 0.5);
    add_rgb(&l, "Kt", 0.5, 0.5, 0.5);
    add_float(&l, "uroughness", 0.05);
    add_float(&l, "vroughness", 0.3);
    add_rgb(&l, "opacity", 0.5, 0.7, 1.0);
    add_float(&l, "index", 1.33);
    int all = make("uber", &l);
    materials_bsdf(&S, all, &sc, &b);
    CHECK(b.n == 5);
    check_material("uber all lobes", all, 2);
    CHECK(!materials_is_specular(&S, all));

    /* opacity 0: light passes straight through, weight 1 */
    params_init(&l);
    add_rgb(&l, "opacity", 0, 0, 0);
    int clear = make("uber", &l);
    materials_bsdf(&S, clear, &sc, &b);
    CHECK(b.n == 1 && b.b[0].kind == BXDF_SPECULAR_TRANSMISSION);
    bsdf_sample s;
    vec3 wo = frame_to_world(&b.shading, dir_cos_phi(0.6f, 0.3f));
    CHECK(bsdf_sample_f(&b, wo, 0.5f, v2(0.5f, 0.5f), &s));
    CHECK(v3_len(v3_add(s.wi, wo)) < 1e-4f);
    CHECK_NEAR(s.f.x * v3_absdot(s.wi, sc.ns) / s.pdf, 1.0, 1e-4);
    params_init(&l);
    add_rgb(&l, "Kd", 0, 0, 0);
    add_rgb(&l, "Ks", 0, 0, 0);
    add_rgb(&l, "Kr", 1, 1, 1);
    CHECK(materials_is_specular(&S, make("uber", &l)));
}

static void test_substrate(void)
{
    param_list l;
    params_init(&l);
    int def = make("substrate", &l);
    CHECK(def >= 0 && MAT[def].kind == MAT_SUBSTRATE);
    check_material("substrate default", def, 3);
    check_reciprocity("substrate default", def);

    params_init(&l);
    add_rgb(&l, "Kd", 1, 1, 1);
    add_rgb(&l, "Ks", 0.04, 0.04, 0.04);
    add_float(&l, "uroughness", 0.05);
    add_float(&l, "vroughness", 0.4);
    add_bool(&l, "remaproughness", false);
    int an = make("substrate", &l);
    check_material("substrate white aniso", an, 4);
    check_reciprocity("substrate white aniso", an);

    /* Pure diffuse part with Rs = 0: (28 / 23 pi) (1 - (1 - c/2)^5) per
     * direction. At normal incidence both ways: 28/(23 pi) (31/32)^2. */
    params_init(&l);
    add_rgb(&l, "Kd", 1, 1, 1);
    add_rgb(&l, "Ks", 0, 0, 0);
    int d = make("substrate", &l);
    surface_ctx sc = tilted_sc();
    bsdf b;
    materials_bsdf(&S, d, &sc, &b);
    CHECK(b.n == 1);
    double expect = 28.0 / (23.0 * M_PI) * (31.0 / 32.0) * (31.0 / 32.0);
    CHECK_NEAR(bsdf_f(&b, sc.ns, sc.ns).x, expect, 1e-5);
}

static void test_translucent(void)
{
    param_list l;
    params_init(&l);
    int def = make("translucent", &l);
    CHECK(def >= 0 && MAT[def].kind == MAT_TRANSLUCENT);
    surface_ctx sc = tilted_sc();
    bsdf b;
    materials_bsdf(&S, def, &sc, &b);
    CHECK(b.n == 4);
    check_material("translucent default", def, 5);
    check_reciprocity("translucent default", def);

    /* Kd 1, Ks 0, reflect 0.3, transmit 0.7: Lambert both ways, albedo 1. */
    params_init(&l);
    add_rgb(&l, "Kd", 1, 1, 1);
    add_rgb(&l, "Ks", 0, 0, 0);
    add_rgb(&l, "reflect", 0.3, 0.3, 0.3);
    add_rgb(&l, "transmit", 0.7, 0.7, 0.7);
    int lt = make("translucent", &l);
    materials_bsdf(&S, lt, &sc, &b);
    furnace f = check_bsdf("translucent lambert", &b, 0.5f, 0.2f, 51);
    CHECK_NEAR(f.albedo[1], 1.0, 1e-3);
    vec3 wo = sc.ns, below = v3_neg(frame_to_world(&b.shading, dir_cos_phi(0.7f, 1.0f)));
    CHECK_NEAR(bsdf_f(&b, wo, below).x, 0.7 / M_PI, 1e-6);
}

static int disney(double r, double g, double bl, int nf, const char *const *names,
                  const double *vals)
{
    param_list l;
    params_init(&l);
    add_rgb(&l, "color", r, g, bl);
    for (int i = 0; i < nf; i++) {
        if (strcmp(names[i], "thin") == 0)
            add_bool(&l, "thin", vals[i] != 0.0);
        else
            add_float(&l, names[i], vals[i]);
    }
    return make("disney", &l);
}

static void test_disney(void)
{
    surface_ctx sc = tilted_sc();
    bsdf b;

    /* The paper's scene: color (1, .9, .9), roughness 0.2, metallic 0.5. */
    int paper =
        disney(1, 0.9, 0.9, 2, (const char *[]){"roughness", "metallic"}, (double[]){0.2, 0.5});
    CHECK(paper >= 0 && MAT[paper].kind == MAT_DISNEY);
    check_material("disney paper", paper, 6);
    check_reciprocity("disney paper", paper);

    int dflt = disney(0.5, 0.5, 0.5, 0, NULL, NULL);
    check_material("disney default", dflt, 7);

    /* Every reflection lobe: sheen, clearcoat, anisotropy, specular tint. */
    int full = disney(0.8, 0.5, 0.3, 7,
                      (const char *[]){"roughness", "anisotropic", "sheen", "sheentint",
                                       "clearcoat", "clearcoatgloss", "speculartint"},
                      (double[]){0.4, 0.6, 1.0, 0.5, 1.0, 0.3, 0.5});
    materials_bsdf(&S, full, &sc, &b);
    CHECK(b.n == 5);
    /* Sheen and retro-reflection add light at grazing angles by design
     * (Burley 2012 does not conserve energy; measured 1.10 at cos 0.08);
     * the bound is then only a sanity limit. Sampling is checked as usual. */
    check_material_max("disney sheen clearcoat aniso", full, 8, 1.25);
    check_reciprocity("disney sheen clearcoat aniso", full);

    /* Specular transmission (solid) and the thin-surface lobes. */
    int glass = disney(0.9, 0.9, 0.9, 3, (const char *[]){"spectrans", "roughness", "eta"},
                       (double[]){1.0, 0.3, 1.5});
    check_material("disney spectrans", glass, 9);
    int thin =
        disney(0.7, 0.7, 0.7, 6,
               (const char *[]){"thin", "flatness", "difftrans", "spectrans", "roughness", "sheen"},
               (double[]){1, 0.5, 0.6, 0.3, 0.5, 0.5});
    materials_bsdf(&S, thin, &sc, &b);
    CHECK(b.n == 7);
    check_material("disney thin", thin, 10);
    check_reciprocity("disney thin", thin);

    /* Hand values at wo = wi = n (h = n, all Schlick weights 0):
     * metallic 1: f = D G F / 4 = c / (4 pi a^2), a = roughness^2. */
    int metal =
        disney(0.9, 0.6, 0.3, 2, (const char *[]){"metallic", "roughness"}, (double[]){1.0, 0.5});
    materials_bsdf(&S, metal, &sc, &b);
    vec3 f = bsdf_f(&b, sc.ns, sc.ns);
    CHECK_NEAR(f.x, 0.9 / (4.0 * M_PI * 0.0625), 1e-4);
    CHECK_NEAR(f.z, 0.3 / (4.0 * M_PI * 0.0625), 1e-4);
    /* metallic 0: diffuse c / pi, no retro-reflection at normal incidence,
     * specular 0.04 / (4 pi a^2). */
    materials_bsdf(&S, dflt, &sc, &b);
    f = bsdf_f(&b, sc.ns, sc.ns);
    CHECK_NEAR(f.x, 0.5 / M_PI + 0.04 / (4.0 * M_PI * 0.0625), 1e-4);
    /* clearcoat 1, gloss 0 (alpha 0.1) on a black base: 0.25 * Gr * 0.04 * D,
     * Gr = (1/2)^2, D(1) = (a2 - 1) / (pi ln(a2) a2) with a2 = 0.01. */
    int cc = disney(0, 0, 0, 3, (const char *[]){"clearcoat", "clearcoatgloss", "eta"},
                    (double[]){1.0, 0.0, 1.0});
    materials_bsdf(&S, cc, &sc, &b);
    double d1 = (0.01 - 1.0) / (M_PI * log(0.01) * 0.01);
    CHECK_NEAR(bsdf_f(&b, sc.ns, sc.ns).y, 0.25 * 0.25 * 0.04 * d1, 1e-5);
    /* A black base adds no diffuse lobes: the (eta 1: zero) specular and the
     * clearcoat remain. */
    CHECK(b.n == 2);
    check_material("disney clearcoat", cc, 13);

    /* scatterdistance: warning, diffuse kept */
    param_list l;
    params_init(&l);
    add_rgb(&l, "scatterdistance", 0.1, 0.1, 0.1);
    int w0 = error_warning_count();
    int sd = make("disney", &l);
    CHECK(sd >= 0 && error_warning_count() == w0 + 1);
}

static void test_mix(void)
{
    param_list l;
    params_init(&l);
    add_rgb(&l, "Kd", 0.8, 0.4, 0.2);
    add_float(&l, "sigma", 20.0);
    int m1 = make_named("dull", "matte", &l, &MRES);
    params_init(&l);
    add_rgb(&l, "Kd", 0.1, 0.2, 0.3);
    add_float(&l, "roughness", 0.05);
    int m2 = make_named("shiny", "plastic", &l, &MRES);

    params_init(&l);
    add_str(&l, PARAM_STRING, "namedmaterial1", "dull");
    add_str(&l, PARAM_STRING, "namedmaterial2", "shiny");
    add_rgb(&l, "amount", 0.3, 0.6, 0.9);
    int mx = make_named("mixed", "mix", &l, &MRES);
    CHECK(mx >= 0 && MAT[mx].kind == MAT_MIX && MAT[mx].mix1 == m1 && MAT[mx].mix2 == m2);

    surface_ctx sc = tilted_sc();
    bsdf b, b1, b2;
    materials_bsdf(&S, mx, &sc, &b);
    materials_bsdf(&S, m1, &sc, &b1);
    materials_bsdf(&S, m2, &sc, &b2);
    CHECK(b.n == b1.n + b2.n);
    rng r;
    rng_seed(&r, 5, 6);
    int bad = 0;
    const vec3 a = v3(0.3f, 0.6f, 0.9f);
    for (int i = 0; i < 1000; i++) {
        vec3 wo = uniform_sphere(v2(rng_float(&r), rng_float(&r)));
        vec3 wi = uniform_sphere(v2(rng_float(&r), rng_float(&r)));
        vec3 f = bsdf_f(&b, wo, wi);
        vec3 e = v3_add(v3_mul(a, bsdf_f(&b1, wo, wi)),
                        v3_mul(v3_sub(v3s(1.0f), a), bsdf_f(&b2, wo, wi)));
        for (int k = 0; k < 3; k++)
            if (!rel_close(v3_get(f, k), v3_get(e, k), 1e-5, 1e-7))
                bad++;
        /* The density is the lobe average, as pbrt-v3's. */
        float p = bsdf_pdf(&b, wo, wi);
        float pe = (bsdf_pdf(&b1, wo, wi) * (float)b1.n + bsdf_pdf(&b2, wo, wi) * (float)b2.n) /
                   (float)b.n;
        if (!rel_close(p, pe, 1e-5, 1e-7))
            bad++;
    }
    CHECK(bad == 0);
    check_material("mix matte/plastic", mx, 11);
    check_reciprocity("mix matte/plastic", mx);

    /* a mix of a mix; amount 0 drops the first material's lobes */
    params_init(&l);
    add_str(&l, PARAM_STRING, "namedmaterial1", "mixed");
    add_str(&l, PARAM_STRING, "namedmaterial2", "dull");
    add_float(&l, "amount", 0.0);
    int mm = make("mix", &l);
    materials_bsdf(&S, mm, &sc, &b);
    CHECK(b.n == b1.n);
    vec3 wo = sc.ns, wi = frame_to_world(&b.shading, dir_cos_phi(0.5f, 1.0f));
    CHECK_NEAR(bsdf_f(&b, wo, wi).x, bsdf_f(&b1, wo, wi).x, 1e-7);

    /* errors and fallbacks */
    int e0 = error_error_count();
    params_init(&l);
    add_str(&l, PARAM_STRING, "namedmaterial1", "dull");
    add_str(&l, PARAM_STRING, "namedmaterial2", "nosuch");
    CHECK(make("mix", &l) == -1);
    CHECK(error_error_count() == e0 + 1);
    params_init(&l);
    add_str(&l, PARAM_STRING, "namedmaterial1", "dull");
    CHECK(make("mix", &l) == -1);
    CHECK(error_error_count() == e0 + 2);
    int w0 = error_warning_count();
    params_init(&l);
    add_str(&l, PARAM_STRING, "namedmaterial1", "dull");
    add_str(&l, PARAM_STRING, "namedmaterial2", "shiny");
    int nores = make_named(NULL, "mix", &l, NULL);
    CHECK(nores >= 0 && MAT[nores].kind == MAT_MATTE);
    CHECK(error_warning_count() == w0 + 1);

    /* mirror + mirror is specular; matte + mirror is not */
    params_init(&l);
    make_named("m", "mirror", &l, &MRES);
    params_init(&l);
    add_str(&l, PARAM_STRING, "namedmaterial1", "m");
    add_str(&l, PARAM_STRING, "namedmaterial2", "m");
    CHECK(materials_is_specular(&S, make("mix", &l)));
    params_init(&l);
    add_str(&l, PARAM_STRING, "namedmaterial1", "m");
    add_str(&l, PARAM_STRING, "namedmaterial2", "dull");
    CHECK(!materials_is_specular(&S, make("mix", &l)));
}

static void test_subsurface(void)
{
    surface_ctx sc = tilted_sc();
    bsdf b;
    param_list l;
    params_init(&l);
    add_rgb(&l, "Kd", 0.8, 0.5, 0.2);
    add_rgb(&l, "mfp", 1, 1, 1);
    int w0 = error_warning_count();
    int kd = make("kdsubsurface", &l);
    CHECK(kd >= 0 && MAT[kd].kind == MAT_KDSUBSURFACE);
    CHECK(error_warning_count() == w0 + 1);
    materials_bsdf(&S, kd, &sc, &b);
    /* The smooth boundary reflects F; the rest comes back diffusely with
     * albedo Kd: F + (1 - F) Kd exactly. */
    static const float cs[] = {0.9f, 0.5f, 0.15f};
    for (int i = 0; i < 3; i++) {
        furnace f = check_bsdf("kdsubsurface", &b, cs[i], 0.3f, 60 + (uint64_t)i);
        double F = bsdf_fr_dielectric(cs[i], 1.0f, 1.33f);
        CHECK_NEAR(f.albedo[0], F + (1.0 - F) * 0.8, 5.0 * f.se[0] + 1e-4);
        CHECK_NEAR(f.albedo[2], F + (1.0 - F) * 0.2, 5.0 * f.se[2] + 1e-4);
    }
    /* c integrates (1 - F) cos over the hemisphere / pi; at eta 1 it is 1. */
    CHECK_NEAR(bsdf_fresnel_diffuse_norm(1.0f), 1.0, 1e-6);

    params_init(&l);
    add_rgb(&l, "Kd", 0.8, 0.5, 0.2);
    add_float(&l, "uroughness", 0.3);
    add_float(&l, "vroughness", 0.3);
    int rough = make("kdsubsurface", &l);
    check_material("kdsubsurface rough", rough, 12);
    check_reciprocity("kdsubsurface rough", rough);

    params_init(&l);
    add_str(&l, PARAM_STRING, "name", "Skin1");
    add_float(&l, "scale", 10.0);
    w0 = error_warning_count();
    int ss = make("subsurface", &l);
    CHECK(ss >= 0 && MAT[ss].kind == MAT_SUBSURFACE);
    CHECK(error_warning_count() == w0 + 2);
    materials_bsdf(&S, ss, &sc, &b);
    furnace f = check_bsdf("subsurface skin", &b, 0.7f, 0.3f, 70);
    /* Dipole reflectance of the default (albedo ~ 0.9996): bright, below 1. */
    CHECK(f.albedo[0] > 0.8 && f.albedo[2] > 0.6);
    /* An absorbing medium gives a dark surface: albedo 0.5 -> Rd ~ 0.08. */
    params_init(&l);
    add_rgb(&l, "sigma_a", 1, 1, 1);
    add_rgb(&l, "sigma_s", 1, 1, 1);
    int dark = make("subsurface", &l);
    materials_bsdf(&S, dark, &sc, &b);
    f = check_bsdf("subsurface dark", &b, 1.0f, 0.0f, 71);
    CHECK(f.albedo[1] < 0.2);

    /* fourier and hair: warning, matte */
    params_init(&l);
    add_str(&l, PARAM_STRING, "bsdffile", "x.bsdf");
    w0 = error_warning_count();
    int fo = make("fourier", &l);
    CHECK(fo >= 0 && MAT[fo].kind == MAT_MATTE && error_warning_count() == w0 + 1);
    params_init(&l);
    add_float(&l, "eumelanin", 1.3);
    int ha = make("hair", &l);
    CHECK(ha >= 0 && MAT[ha].kind == MAT_MATTE && error_warning_count() == w0 + 2);
    materials_bsdf(&S, ha, &sc, &b);
    CHECK(b.n == 1 && b.b[0].R.x > b.b[0].R.z);
}

/* ---- bump mapping ---- */

/* A bump texture that steps from lo to hi where 2u crosses 1 (a
 * checkerboard in u; v stays inside one row). */
static int step_bump(float lo, float hi, const char *name)
{
    int a = add_const(v3s(lo), NULL, true), c = add_const(v3s(hi), NULL, true);
    texture cb = {
        .kind = TEX_CHECKERBOARD, .tex1 = a, .tex2 = c, .amount = -1, .su = 2.0f, .sv = 2.0f};
    return add_tex(cb, name, true);
}

static int bumped_matte(const char *tex)
{
    param_list l;
    params_init(&l);
    add_str(&l, PARAM_TEXTURE, "bumpmap", tex);
    return make("matte", &l);
}

static void test_bump(void)
{
    step_bump(0.0f, 0.006f, "step");
    int m = bumped_matte("step");
    CHECK(m >= 0 && MAT[m].bump >= 0);

    /* Plane z = 0, u = x / 2, v = y / 2 (|dpdu| = 2). Footprint 0.02: du =
     * 0.02 / 2 / 2 = 0.005; from u = 0.498 the step (0.006) is crossed, so
     * d(u + du) - d(u) = 0.006 and dpdu' = (2, 0, 0.006 / 0.005): the normal
     * tilts towards -x by atan(0.006 / (0.005 * 2)) = atan(0.6). */
    surface_ctx sc = {.p = v3s(0.0f),
                      .ng = v3(0, 0, 1),
                      .ns = v3(0, 0, 1),
                      .dpdu = v3(2, 0, 0),
                      .dpdv = v3(0, 2, 0),
                      .uv = v2(0.498f, 0.25f),
                      .footprint = 0.02f};
    bsdf b;
    CHECK(materials_bsdf(&S, m, &sc, &b));
    double t = atan(0.6);
    CHECK_NEAR(b.shading.n.x, -sin(t), 1e-4);
    CHECK_NEAR(b.shading.n.y, 0.0, 1e-5);
    CHECK_NEAR(b.shading.n.z, cos(t), 1e-4);
    CHECK_NEAR(v3_len(b.shading.n), 1.0, 1e-5);

    /* Without a footprint du = 0.0005: from u = 0.4998, tan = 0.006 / 0.001. */
    sc.footprint = 0.0f;
    sc.uv = v2(0.4998f, 0.25f);
    materials_bsdf(&S, m, &sc, &b);
    t = atan(6.0);
    CHECK_NEAR(b.shading.n.x, -sin(t), 1e-3);
    CHECK_NEAR(b.shading.n.z, cos(t), 1e-3);

    /* Away from the step nothing changes. */
    sc.uv = v2(0.3f, 0.25f);
    materials_bsdf(&S, m, &sc, &b);
    CHECK_NEAR(b.shading.n.z, 1.0, 1e-6);

    /* Seen from the back (ns = -z): the surface displaced along -z by d; the
     * normal on that side is (-sin t, 0, -cos t). */
    sc.ns = sc.ng = v3(0, 0, -1);
    sc.footprint = 0.02f;
    sc.uv = v2(0.498f, 0.25f);
    materials_bsdf(&S, m, &sc, &b);
    t = atan(0.6);
    CHECK_NEAR(b.shading.n.x, -sin(t), 1e-4);
    CHECK_NEAR(b.shading.n.z, -cos(t), 1e-4);

    /* A constant bump keeps an interpolated shading normal. */
    add_const(v3s(0.3f), "flat", true);
    int fl = bumped_matte("flat");
    vec3 ns = v3_norm(v3(0.2f, -0.1f, 1.0f));
    surface_ctx si = {.p = v3s(0.0f),
                      .ng = v3(0, 0, 1),
                      .ns = ns,
                      .dpdu = v3(1, 0, 0),
                      .dpdv = v3(0.3f, 1, 0),
                      .uv = v2(0.3f, 0.3f),
                      .footprint = 0.01f};
    materials_bsdf(&S, fl, &si, &b);
    CHECK(v3_len(v3_sub(b.shading.n, ns)) < 1e-5f);

    /* Bumped lobes are still consistent (the frame is orthonormal). */
    sc = (surface_ctx){.p = v3s(0.0f),
                       .ng = v3(0, 0, 1),
                       .ns = v3(0, 0, 1),
                       .dpdu = v3(2, 0, 0),
                       .dpdv = v3(0, 2, 0),
                       .uv = v2(0.498f, 0.25f),
                       .footprint = 0.02f};
    param_list l;
    params_init(&l);
    add_str(&l, PARAM_TEXTURE, "bumpmap", "step");
    add_float(&l, "roughness", 0.3);
    int pl = make("plastic", &l);
    materials_bsdf(&S, pl, &sc, &b);
    CHECK(fabsf(v3_dot(b.shading.s, b.shading.n)) < 1e-5f);
    CHECK(fabsf(v3_dot(b.shading.t, b.shading.n)) < 1e-5f);
    /* With the geometric normal along the bumped one (so that no direction
     * is cut by the true surface) the lobes pass the usual checks. */
    b.ng = b.shading.n;
    check_bsdf("bumped plastic", &b, 0.7f, 0.5f, 80);

    /* Every material takes a bump map; a mix uses its first material's. */
    static const char *const types[] = {"uber",         "substrate", "translucent", "disney",
                                        "kdsubsurface", "glass",     "metal",       "mirror"};
    for (size_t i = 0; i < sizeof types / sizeof types[0]; i++) {
        params_init(&l);
        add_str(&l, PARAM_TEXTURE, "bumpmap", "step");
        int w0 = error_warning_count();
        int k = make(types[i], &l);
        CHECK(k >= 0 && MAT[k].bump >= 0);
        CHECK(error_warning_count() <= w0 + 1); /* kdsubsurface warns once */
        materials_bsdf(&S, k, &sc, &b);
        CHECK_NEAR(b.shading.n.x, -sin(t), 1e-4);
    }
    params_init(&l);
    add_str(&l, PARAM_TEXTURE, "bumpmap", "step");
    make_named("bumpy", "matte", &l, &MRES);
    params_init(&l);
    make_named("smooth", "matte", &l, &MRES);
    params_init(&l);
    add_str(&l, PARAM_STRING, "namedmaterial1", "bumpy");
    add_str(&l, PARAM_STRING, "namedmaterial2", "smooth");
    materials_bsdf(&S, make("mix", &l), &sc, &b);
    CHECK_NEAR(b.shading.n.x, -sin(t), 1e-4);
}

int main(void)
{
    error_set_quiet(true);
    quick = getenv("SL_TEST_QUICK") != NULL;
    verbose = getenv("SL_TEST_VERBOSE") != NULL;
    S.textures = TEX;
    S.materials = MAT;
    /* S.ntextures and S.nmaterials grow as the fake builder adds records. */
    test_uber();
    test_substrate();
    test_translucent();
    test_disney();
    test_mix();
    test_subsurface();
    test_bump();
    return check_done("test_materials_multilobe");
}
