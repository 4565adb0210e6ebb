/* Tests of the BSDF lobes: Fresnel terms, energy conservation, reciprocity,
 * agreement of bsdf_sample_f with bsdf_f/bsdf_pdf (value checks, an
 * independent uniform-sphere estimate and a chi-square test of the sampled
 * directions), and finiteness at grazing and normal incidence. Statistical
 * tolerances are 5 standard errors of the estimates (fixed seeds). */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "shading/bsdf.h"
#include "check.h"
#include "check_bsdf.h"
#include "check_stats.h"

static vec3 uniform_sphere(vec2 u)
{
    float z = 1.0f - 2.0f * u.x;
    float s = sqrtf(fmaxf(0.0f, 1.0f - z * z)), phi = 2.0f * SL_PI * u.y;
    return v3(s * cosf(phi), s * sinf(phi), z);
}

/* ---- configurations ---- */

static const vec3 copper_eta = {0.200438f, 0.924033f, 1.10221f};
static const vec3 copper_k = {3.91295f, 2.45285f, 2.14219f};

typedef struct config {
    const char *name;
    bool specular;     /* has delta lobes: no density tests */
    bool no_lost_mass; /* ∫ pdf = 1 */
    bool inside;       /* wo below the surface */
    float eta_in;      /* index inside for transmissive configs (outside is 1), else 0 */
} config;

enum {
    C_LAMBERT,
    C_OREN_NAYAR,
    C_PLASTIC,
    C_PLASTIC_ANISO,
    C_METAL,
    C_GLASS,
    C_GLASS_INSIDE,
    C_ROUGH_GLASS,
    C_ROUGH_GLASS_INSIDE,
    C_MIRROR,
    C_TRANSLUCENT,
    C_SMOOTH_METAL,
    C_NCONFIG
};

static const config configs[C_NCONFIG] = {
    [C_LAMBERT] = {"lambert", false, true, false, 0.0f},
    [C_OREN_NAYAR] = {"oren-nayar 20", false, true, false, 0.0f},
    [C_PLASTIC] = {"plastic 0.1", false, false, false, 0.0f},
    [C_PLASTIC_ANISO] = {"plastic 0.1/0.5", false, false, false, 0.0f},
    [C_METAL] = {"copper 0.3", false, false, false, 0.0f},
    [C_GLASS] = {"smooth glass", true, false, false, 1.5f},
    [C_GLASS_INSIDE] = {"smooth glass inside", true, false, true, 1.5f},
    [C_ROUGH_GLASS] = {"rough glass 0.3", false, false, false, 1.5f},
    [C_ROUGH_GLASS_INSIDE] = {"rough glass 0.3 inside", false, false, true, 1.5f},
    [C_MIRROR] = {"mirror", true, false, false, 0.0f},
    [C_TRANSLUCENT] = {"lambert translucent", false, true, false, 0.0f},
    [C_SMOOTH_METAL] = {"smooth copper", true, false, false, 0.0f},
};

static void build(bsdf *b, int c, vec3 n, vec3 t)
{
    bsdf_init(b, n, t, n);
    switch (c) {
    case C_LAMBERT:
        bsdf_add_lambert(b, v3s(1.0f));
        break;
    case C_OREN_NAYAR:
        bsdf_add_oren_nayar(b, v3s(1.0f), 20.0f);
        break;
    case C_PLASTIC:
        bsdf_add_lambert(b, v3s(0.5f));
        bsdf_add_microfacet_reflection(b, v3s(1.0f), 0.1f, 0.1f,
                                       bsdf_fresnel_dielectric(1.0f, 1.5f));
        break;
    case C_PLASTIC_ANISO:
        bsdf_add_lambert(b, v3s(0.5f));
        bsdf_add_microfacet_reflection(b, v3s(1.0f), 0.1f, 0.5f,
                                       bsdf_fresnel_dielectric(1.0f, 1.5f));
        break;
    case C_METAL:
        bsdf_add_microfacet_reflection(b, v3s(1.0f), 0.3f, 0.3f,
                                       bsdf_fresnel_conductor(1.0f, copper_eta, copper_k));
        break;
    case C_GLASS:
    case C_GLASS_INSIDE:
        bsdf_add_fresnel_specular(b, v3s(1.0f), v3s(1.0f), 1.0f, 1.5f);
        break;
    case C_ROUGH_GLASS:
    case C_ROUGH_GLASS_INSIDE:
        bsdf_add_microfacet_reflection(b, v3s(1.0f), 0.3f, 0.3f,
                                       bsdf_fresnel_dielectric(1.0f, 1.5f));
        bsdf_add_microfacet_transmission(b, v3s(1.0f), 0.3f, 0.3f, 1.0f, 1.5f);
        break;
    case C_MIRROR:
        bsdf_add_specular_reflection(b, v3s(1.0f), (fresnel){.kind = FRESNEL_ONE});
        break;
    case C_TRANSLUCENT:
        bsdf_add_lambert(b, v3s(0.3f));
        bsdf_add_lambert_transmission(b, v3s(0.7f));
        break;
    case C_SMOOTH_METAL:
        bsdf_add_specular_reflection(b, v3s(1.0f),
                                     bsdf_fresnel_conductor(1.0f, copper_eta, copper_k));
        break;
    }
}

/* A tilted shading frame so the world/local transforms are exercised. */
static vec3 tilted_n(void)
{
    return v3_norm(v3(0.3f, -0.5f, 0.8f));
}
static vec3 tilted_t(void)
{
    return v3(1.0f, 0.2f, 0.1f);
}

static bool rel_close(double a, double b, double rel, double abs_tol)
{
    return fabs(a - b) <= rel * fmax(fabs(a), fabs(b)) + abs_tol;
}

/* ---- statistical tests per configuration and outgoing direction ---- */

#define NCOS 20
#define NPHI 32
#define SUBC 24
#define SUBP 12

static void test_config_wo(int c, float cos_o, float phi_o, pcg32 *r)
{
    enum { N = 100000, NU = 100000 };
    const config *cf = &configs[c];
    char name[128];
    snprintf(name, sizeof name, "%s, cos(wo) %g", cf->name, (double)cos_o);
    vec3 n = tilted_n();
    bsdf b;
    build(&b, c, n, tilted_t());
    const frame *fr = &b.shading;
    vec3 wo = frame_to_world(fr, dir_cos_phi(cf->inside ? -cos_o : cos_o, phi_o));

    static double obs[NCOS * NPHI], expd[NCOS * NPHI];
    memset(obs, 0, sizeof obs);
    moments w = {0}, we = {0};
    w.n = we.n = N;
    long ok = 0, nonfinite = 0, mismatch = 0, refl = 0, bad_glass = 0;
    for (int i = 0; i < N; i++) {
        bsdf_sample s;
        float ul = rnd(r);
        vec2 u = rnd2(r);
        if (!bsdf_sample_f(&b, wo, ul, u, &s)) {
            mom_add(&w, v3s(0.0f));
            mom_add(&we, v3s(0.0f));
            continue;
        }
        ok++;
        if (!v3_is_finite(s.f) || !isfinite(s.pdf) || !(s.pdf > 0.0f) || !v3_is_finite(s.wi) ||
            fabsf(v3_len(s.wi) - 1.0f) > 1e-4f || s.f.x < 0.0f || s.f.y < 0.0f || s.f.z < 0.0f) {
            nonfinite++;
            continue;
        }
        vec3 wt = v3_scale(s.f, v3_absdot(s.wi, n) / s.pdf);
        mom_add(&w, wt);
        /* Divide out the radiance scaling (eta_wo / eta_wi)^2 of refraction. */
        vec3 wet = wt;
        if (s.transmission && cf->eta_in > 0.0f) {
            bool wo_out = v3_dot(wo, n) > 0.0f;
            float e_wo = wo_out ? 1.0f : cf->eta_in, e_wi = wo_out ? cf->eta_in : 1.0f;
            wet = v3_scale(wt, (e_wi * e_wi) / (e_wo * e_wo));
        }
        mom_add(&we, wet);
        if (!s.transmission)
            refl++;
        vec3 li = frame_to_local(fr, s.wi), lo = frame_to_local(fr, wo);
        if (cf->specular) {
            /* Deltas: mirror direction, or Snell's law with the normal flipped. */
            if (!s.transmission) {
                if (fabsf(li.x + lo.x) > 1e-4f || fabsf(li.y + lo.y) > 1e-4f ||
                    fabsf(li.z - lo.z) > 1e-4f)
                    bad_glass++;
            } else {
                float rel = lo.z > 0.0f ? 1.0f / cf->eta_in : cf->eta_in;
                if (fabsf(li.x + rel * lo.x) > 1e-4f || fabsf(li.y + rel * lo.y) > 1e-4f ||
                    li.z * lo.z >= 0.0f)
                    bad_glass++;
            }
            if (!s.specular || v3_dot(li, li) < 0.5f)
                bad_glass++;
            if (c == C_GLASS || c == C_GLASS_INSIDE)
                for (int k = 0; k < 3; k++)
                    if (fabsf(v3_get(wet, k) - 1.0f) > 1e-4f)
                        bad_glass++;
            continue;
        }
        /* (3) The sample's f and pdf are bsdf_f and bsdf_pdf at wi. */
        vec3 f = bsdf_f(&b, wo, s.wi);
        float pdf = bsdf_pdf(&b, wo, s.wi);
        if (s.specular || !rel_close(s.pdf, pdf, 1e-3, 1e-7) ||
            !rel_close(s.f.x, f.x, 1e-3, 1e-7) || !rel_close(s.f.y, f.y, 1e-3, 1e-7) ||
            !rel_close(s.f.z, f.z, 1e-3, 1e-7))
            mismatch++;
        obs[check_dir_bin(li, NCOS, NPHI)] += 1.0;
    }
    CHECK(nonfinite == 0);
    CHECK(mismatch == 0);
    CHECK(bad_glass == 0);
    if (nonfinite || mismatch || bad_glass)
        fprintf(stderr, "  in %s: %ld non-finite, %ld mismatched, %ld bad deltas\n", name,
                nonfinite, mismatch, bad_glass);

    /* Energy conservation, per channel, with the radiance scaling divided out. */
    for (int k = 0; k < 3; k++) {
        double mu = mom_mean(&we, k), se = mom_se(&we, k);
        CHECK(mu <= 1.0 + 5.0 * se + 1e-4);
        if (!(mu <= 1.0 + 5.0 * se + 1e-4))
            fprintf(stderr, "  %s: albedo %g (se %g)\n", name, mu, se);
        /* Without the division the radiance weight from outside is below 1 too. */
        if (!cf->inside)
            CHECK(mom_mean(&w, k) <= 1.0 + 5.0 * mom_se(&w, k) + 1e-4);
    }
    if (c == C_LAMBERT) {
        /* Every sample weighs exactly R; a sample may be lost only when u
         * hits the disk's rim (wi on the horizon, pdf 0). */
        CHECK(N - ok <= 3);
        for (int k = 0; k < 3; k++)
            CHECK_NEAR(mom_mean(&w, k) * N / (double)ok, 1.0, 1e-5);
    }
    if (c == C_GLASS || c == C_GLASS_INSIDE) {
        float F = bsdf_fr_dielectric(cf->inside ? -cos_o : cos_o, 1.0f, 1.5f);
        double p = (double)refl / N, se = sqrt(fmax((double)F * (1.0 - (double)F), 1e-12) / N);
        CHECK_NEAR(p, F, 5.0 * se + 1e-6);
        CHECK(ok == N);
    }
    if (c == C_MIRROR)
        CHECK_NEAR(mom_mean(&w, 0), 1.0, 1e-4);
    if (c == C_SMOOTH_METAL) {
        vec3 F = bsdf_fr_conductor(cos_o, v3s(1.0f), copper_eta, copper_k);
        for (int k = 0; k < 3; k++)
            CHECK_NEAR(mom_mean(&w, k), v3_get(F, k), 1e-3 * (double)v3_get(F, k));
    }
    if (cf->specular)
        return;

    /* (1) Independent estimate of ∫ f |cos| and of ∫ pdf by uniform sphere
     * sampling; ∫ pdf is the probability that sample_f succeeds. */
    moments g = {0}, p = {0};
    g.n = p.n = NU;
    for (int i = 0; i < NU; i++) {
        vec3 wi = uniform_sphere(rnd2(r));
        vec3 f = bsdf_f(&b, wo, wi);
        float pdf = bsdf_pdf(&b, wo, wi);
        if (!v3_is_finite(f) || !isfinite(pdf))
            nonfinite++;
        mom_add(&g, v3_scale(f, v3_absdot(wi, n) * 4.0f * SL_PI));
        mom_add(&p, v3s(pdf * 4.0f * SL_PI));
    }
    CHECK(nonfinite == 0);
    for (int k = 0; k < 3; k++) {
        double d = fabs(mom_mean(&g, k) - mom_mean(&w, k));
        double tol = 5.0 * hypot(mom_se(&g, k), mom_se(&w, k)) + 1e-4;
        CHECK(d <= tol);
        if (!(d <= tol))
            fprintf(stderr, "  %s: sampled albedo %g vs uniform %g (tol %g)\n", name,
                    mom_mean(&w, k), mom_mean(&g, k), tol);
    }
    double succ = (double)ok / N, se_succ = sqrt(fmax(succ * (1.0 - succ), 0.0) / N);
    double tol = 5.0 * hypot(mom_se(&p, 0), se_succ) + 1e-4;
    CHECK_NEAR(mom_mean(&p, 0), succ, tol);
    if (cf->no_lost_mass) {
        CHECK_NEAR(mom_mean(&p, 0), 1.0, 5.0 * mom_se(&p, 0) + 1e-4);
        CHECK(N - ok <= 3);
    }

    /* (2) Chi-square of the sampled directions against bsdf_pdf integrated
     * over each (cos theta, phi) bin. */
    check_bsdf_expected(expd, NCOS, NPHI, SUBC, SUBP, N, &b, wo, fr);
    CHECK(check_chi2(name, obs, expd, NCOS * NPHI, 3.0));
}

static void test_statistics(void)
{
    static const float cos_os[] = {1.0f, 0.8f, 0.4f, 0.1f};
    pcg32 r = pcg32_seeded(2024, 1);
    for (int c = 0; c < C_NCONFIG; c++)
        for (int i = 0; i < 4; i++)
            test_config_wo(c, cos_os[i], 0.7f + 1.3f * (float)i, &r);
}

/* ---- deterministic properties ---- */

static void test_fresnel(void)
{
    CHECK_NEAR(bsdf_fr_dielectric(1.0f, 1.0f, 1.5f), 0.04, 1e-6);
    CHECK_NEAR(bsdf_fr_dielectric(-1.0f, 1.0f, 1.5f), 0.04, 1e-6);
    CHECK_NEAR(bsdf_fr_dielectric(0.0f, 1.0f, 1.5f), 1.0, 1e-6);
    CHECK_NEAR(bsdf_fr_dielectric(0.7f, 1.0f, 1.0f), 0.0, 1e-7);
    /* Total internal reflection beyond the critical angle, seen from inside. */
    float crit = sqrtf(1.0f - 1.0f / (1.5f * 1.5f)); /* cos of the critical angle */
    CHECK(bsdf_fr_dielectric(-(crit - 0.01f), 1.0f, 1.5f) == 1.0f);
    CHECK(bsdf_fr_dielectric(-(crit + 0.01f), 1.0f, 1.5f) < 1.0f);
    /* Both sides of a refraction see the same reflectance. */
    for (int i = 1; i < 10; i++) {
        float ci = 0.1f * (float)i, si = sqrtf(1.0f - ci * ci);
        float st = si / 1.5f, ct = sqrtf(1.0f - st * st);
        CHECK_NEAR(bsdf_fr_dielectric(ci, 1.0f, 1.5f), bsdf_fr_dielectric(-ct, 1.0f, 1.5f), 1e-5);
        /* A conductor with k = 0 is a dielectric. */
        vec3 fc = bsdf_fr_conductor(ci, v3s(1.0f), v3s(1.5f), v3s(0.0f));
        CHECK_NEAR(fc.x, bsdf_fr_dielectric(ci, 1.0f, 1.5f), 1e-5);
        vec3 cu = bsdf_fr_conductor(ci, v3s(1.0f), copper_eta, copper_k);
        CHECK(cu.x >= 0.0f && cu.x <= 1.0f && cu.y <= 1.0f && cu.z <= 1.0f);
    }
    /* Normal incidence on a conductor: ((n-1)^2 + k^2) / ((n+1)^2 + k^2). */
    vec3 cu = bsdf_fr_conductor(1.0f, v3s(1.0f), copper_eta, copper_k);
    for (int k = 0; k < 3; k++) {
        double e = v3_get(copper_eta, k), kk = v3_get(copper_k, k);
        CHECK_NEAR(v3_get(cu, k), ((e - 1) * (e - 1) + kk * kk) / ((e + 1) * (e + 1) + kk * kk),
                   1e-5);
    }
    vec3 g = bsdf_fr_conductor(0.0f, v3s(1.0f), copper_eta, copper_k);
    CHECK_NEAR(g.x, 1.0, 1e-5);
    CHECK(bsdf_fr_conductor(-0.5f, v3s(1.0f), copper_eta, copper_k).x ==
          bsdf_fr_conductor(0.5f, v3s(1.0f), copper_eta, copper_k).x);
    CHECK(isfinite(bsdf_fr_dielectric(NAN, 1.0f, 1.5f)));
    CHECK(v3_is_finite(bsdf_fr_conductor(NAN, v3s(1.0f), v3s(0.0f), v3s(0.0f))));
}

static void test_reciprocity(void)
{
    static const int recip[] = {C_LAMBERT, C_OREN_NAYAR,  C_PLASTIC,    C_PLASTIC_ANISO,
                                C_METAL,   C_ROUGH_GLASS, C_TRANSLUCENT};
    pcg32 r = pcg32_seeded(99, 2);
    vec3 n = tilted_n();
    for (size_t ci = 0; ci < sizeof recip / sizeof recip[0]; ci++) {
        bsdf b;
        build(&b, recip[ci], n, tilted_t());
        long bad = 0, bad_t = 0, nonzero = 0;
        for (int i = 0; i < 20000; i++) {
            vec3 a = uniform_sphere(rnd2(&r)), c = uniform_sphere(rnd2(&r));
            if (fabsf(v3_dot(a, n)) < 1e-3f || fabsf(v3_dot(c, n)) < 1e-3f)
                continue;
            vec3 f1 = bsdf_f(&b, a, c), f2 = bsdf_f(&b, c, a);
            if (v3_dot(a, n) * v3_dot(c, n) > 0.0f) {
                for (int k = 0; k < 3; k++)
                    if (!rel_close(v3_get(f1, k), v3_get(f2, k), 1e-4, 1e-9))
                        bad++;
            } else {
                /* Transmission: f(a, c) eta_c^2 = f(c, a) eta_a^2 (radiance mode). */
                float ea = v3_dot(a, n) > 0.0f ? 1.0f : 1.5f,
                      ec = v3_dot(c, n) > 0.0f ? 1.0f : 1.5f;
                if (recip[ci] == C_TRANSLUCENT) {
                    ea = ec = 1.0f;
                } else {
                    /* Skip facets seen at grazing from outside, i.e. at the
                     * critical angle from inside, where 1 - F amplifies the
                     * 1e-7 rounding of the directions' lengths a thousandfold. */
                    vec3 out = ea == 1.0f ? a : c, in = ea == 1.0f ? c : a;
                    vec3 h = v3_norm(v3_add(out, v3_scale(in, 1.5f)));
                    if (v3_absdot(out, h) < 0.02f)
                        continue;
                }
                for (int k = 0; k < 3; k++)
                    if (!rel_close(v3_get(f1, k) * ec * ec, v3_get(f2, k) * ea * ea, 1e-3, 1e-9))
                        bad_t++;
            }
            if (!v3_is_black(f1))
                nonzero++;
        }
        CHECK(bad == 0);
        CHECK(bad_t == 0);
        CHECK(nonzero > 1000);
        if (bad || bad_t)
            fprintf(stderr, "  reciprocity of %s: %ld/%ld bad\n", configs[recip[ci]].name, bad,
                    bad_t);
    }
}

static bool finite_sample(const bsdf_sample *s)
{
    return v3_is_finite(s->f) && isfinite(s->pdf) && v3_is_finite(s->wi) && s->pdf >= 0.0f &&
           s->f.x >= 0.0f && s->f.y >= 0.0f && s->f.z >= 0.0f;
}

/* No NaN or inf at grazing angles, exactly normal incidence and odd samples,
 * in a tilted and an axis-aligned frame, for every configuration and for
 * extreme roughness. */
static void test_finite(void)
{
    static const float cosines[] = {1.0f, 1e-6f, -1e-6f, -1.0f, 0.5f, -0.5f, 0.0f, 0.999999f};
    static const float us[] = {0.0f, 0.5f, 0x1.fffffep-1f, 1.0f, NAN};
    pcg32 r = pcg32_seeded(5, 3);
    long bad = 0, total = 0;
    for (int c = -2; c < C_NCONFIG; c++)
        for (int fr = 0; fr < 2; fr++) {
            vec3 n = fr ? tilted_n() : v3(0.0f, 0.0f, 1.0f);
            vec3 t = fr ? tilted_t() : v3(1.0f, 0.0f, 0.0f);
            bsdf b;
            if (c >= 0) {
                build(&b, c, n, t);
            } else if (c == -1) { /* nearly smooth and extremely anisotropic lobes */
                bsdf_init(&b, n, t, n);
                bsdf_add_microfacet_reflection(&b, v3s(1.0f), 1e-4f, 0.4f,
                                               bsdf_fresnel_dielectric(1.0f, 1.5f));
                bsdf_add_microfacet_transmission(&b, v3s(1.0f), 2e-3f, 1e-4f, 1.0f, 1.5f);
                bsdf_add_oren_nayar(&b, v3s(0.5f), 90.0f);
            } else { /* very rough */
                bsdf_init(&b, n, t, n);
                bsdf_add_microfacet_reflection(&b, v3s(1.0f), 5.0f, 3.0f,
                                               bsdf_fresnel_conductor(1.0f, copper_eta, copper_k));
                bsdf_add_microfacet_transmission(&b, v3s(1.0f), 4.0f, 4.0f, 1.5f, 1.0f);
            }
            const frame *f = &b.shading;
            for (int i = 0; i < 8; i++)
                for (int j = 0; j < 4; j++) {
                    vec3 wo = v3_norm(frame_to_world(f, dir_cos_phi(cosines[i], 1.57f * (float)j)));
                    if (fr == 0 && i == 0)
                        wo = v3(0.0f, 0.0f, 1.0f);
                    for (int k = 0; k < 8; k++) {
                        vec3 wis[3] = {
                            v3_norm(frame_to_world(f, dir_cos_phi(cosines[k], 0.3f * (float)j))),
                            v3_norm(frame_to_world(
                                f, dir_cos_phi(cosines[k], 1.57f * (float)j + SL_PI))),
                            uniform_sphere(rnd2(&r))};
                        for (int m = 0; m < 3; m++) {
                            vec3 fv = bsdf_f(&b, wo, wis[m]);
                            float pdf = bsdf_pdf(&b, wo, wis[m]);
                            total++;
                            if (!v3_is_finite(fv) || !isfinite(pdf) || pdf < 0.0f || fv.x < 0.0f)
                                bad++;
                        }
                    }
                    for (int k = 0; k < 200; k++) {
                        bsdf_sample s;
                        vec2 u = rnd2(&r);
                        float ul = rnd(&r);
                        if (k < 25)
                            u = v2(us[k % 5], us[k / 5]);
                        bool got = bsdf_sample_f(&b, wo, ul, u, &s);
                        total++;
                        if (!finite_sample(&s) || (got && !(s.pdf > 0.0f)))
                            bad++;
                    }
                }
        }
    CHECK(bad == 0);
    CHECK(total > 10000);
    if (bad)
        fprintf(stderr, "  %ld of %ld evaluations not finite\n", bad, total);
}

static void test_structure(void)
{
    vec3 n = v3(0.0f, 0.0f, 1.0f);
    bsdf b;
    bsdf_init(&b, n, v3s(0.0f), n);
    bsdf_sample s;
    vec3 wo = v3_norm(v3(0.2f, 0.1f, 0.9f)), wi = v3_norm(v3(-0.3f, 0.2f, 0.8f));
    CHECK(b.n == 0 && !bsdf_has_nonspecular(&b));
    CHECK(v3_is_black(bsdf_f(&b, wo, wi)) && bsdf_pdf(&b, wo, wi) == 0.0f);
    CHECK(!bsdf_sample_f(&b, wo, 0.5f, v2(0.5f, 0.5f), &s));
    /* Black lobes and bad indices are ignored. */
    bsdf_add_lambert(&b, v3s(0.0f));
    bsdf_add_microfacet_reflection(&b, v3s(0.0f), 0.2f, 0.2f, bsdf_fresnel_dielectric(1, 1.5f));
    bsdf_add_fresnel_specular(&b, v3s(0.0f), v3s(0.0f), 1.0f, 1.5f);
    bsdf_add_specular_transmission(&b, v3s(1.0f), 0.0f, 1.5f);
    bsdf_add_microfacet_transmission(&b, v3s(1.0f), 0.2f, 0.2f, 1.0f, NAN);
    CHECK(b.n == 0);
    /* A specular-only BSDF. */
    bsdf_add_fresnel_specular(&b, v3s(1.0f), v3s(1.0f), 1.0f, 1.5f);
    CHECK(b.n == 1 && !bsdf_has_nonspecular(&b));
    CHECK(v3_is_black(bsdf_f(&b, wo, v3(-wo.x, -wo.y, wo.z))));
    CHECK(bsdf_sample_f(&b, wo, 0.0f, v2(0.0f, 0.5f), &s) && s.specular && !s.transmission);
    CHECK(bsdf_sample_f(&b, wo, 0.0f, v2(0.99f, 0.5f), &s) && s.specular && s.transmission);
    /* Nearly smooth microfacets become specular; index-matched transmission too. */
    bsdf_add_microfacet_reflection(&b, v3s(1.0f), 5e-4f, 2e-4f, bsdf_fresnel_dielectric(1, 1.5f));
    bsdf_add_microfacet_transmission(&b, v3s(1.0f), 0.3f, 0.3f, 1.2f, 1.2f);
    CHECK(b.n == 3 && b.b[1].kind == BXDF_SPECULAR_REFLECTION &&
          b.b[2].kind == BXDF_SPECULAR_TRANSMISSION);
    bsdf_add_microfacet_reflection(&b, v3s(1.0f), 1e-5f, 0.2f, bsdf_fresnel_dielectric(1, 1.5f));
    CHECK(b.n == 4 && b.b[3].kind == BXDF_MICROFACET_REFLECTION && b.b[3].alpha_x >= 1e-4f);
    CHECK(bsdf_has_nonspecular(&b));
    /* Index-matched straight-through transmission: wi = -wo, weight 1. */
    CHECK(bsdf_sample_f(&b, wo, 0.6f, v2(0.5f, 0.5f), &s) && s.transmission);
    CHECK_NEAR(s.wi.x, -wo.x, 1e-6);
    CHECK_NEAR(s.wi.z, -wo.z, 1e-6);
    CHECK_NEAR(s.f.x * fabsf(s.wi.z) / s.pdf, (double)b.n, 1e-5); /* 1 / (pick probability) */
    /* Adds past the maximum are ignored. */
    for (int i = 0; i < BSDF_MAX_BXDFS + 2; i++)
        bsdf_add_lambert(&b, v3s(0.1f));
    CHECK(b.n == BSDF_MAX_BXDFS);

    /* Oren-Nayar terms (pbrt-v3) and its limits. */
    bsdf_init(&b, n, v3(1, 0, 0), n);
    bsdf_add_oren_nayar(&b, v3s(0.8f), 20.0f);
    double sg = 20.0 * M_PI / 180.0, s2 = sg * sg;
    CHECK(b.b[0].kind == BXDF_OREN_NAYAR);
    CHECK_NEAR(b.b[0].A, 1.0 - s2 / (2.0 * (s2 + 0.33)), 1e-6);
    CHECK_NEAR(b.b[0].B, 0.45 * s2 / (s2 + 0.09), 1e-6);
    /* At normal exitance only A remains. */
    CHECK_NEAR(bsdf_f(&b, v3(0, 0, 1), wi).x, 0.8 * (double)b.b[0].A / M_PI, 1e-6);
    /* Backscatter in the plane: (A + B sin(alpha) tan(beta)) R / pi. */
    vec3 wa = dir_cos_phi(0.6f, 0.0f), wb = dir_cos_phi(0.8f, 0.0f);
    double want = 0.8 / M_PI * ((double)b.b[0].A + (double)b.b[0].B * 0.8 * (0.6 / 0.8));
    CHECK_NEAR(bsdf_f(&b, wa, wb).x, want, 1e-6);
    bsdf_add_oren_nayar(&b, v3s(0.8f), 0.0f);
    CHECK(b.b[1].kind == BXDF_LAMBERT);

    /* Lambert value and pdf. */
    bsdf_init(&b, n, v3(1, 0, 0), n);
    bsdf_add_lambert(&b, v3s(0.5f));
    CHECK_NEAR(bsdf_f(&b, wo, wi).x, 0.5 / M_PI, 1e-7);
    CHECK_NEAR(bsdf_pdf(&b, wo, wi), (double)wi.z / M_PI, 1e-7);
    CHECK(v3_is_black(bsdf_f(&b, wo, v3_neg(wi))) && bsdf_pdf(&b, wo, v3_neg(wi)) == 0.0f);
    CHECK(bsdf_sample_f(&b, wo, 0.3f, v2(0.3f, 0.7f), &s) && !s.specular && !s.transmission);
    /* Perpendicular wo: no value, no sample. */
    vec3 wg = v3(1.0f, 0.0f, 0.0f);
    CHECK(v3_is_black(bsdf_f(&b, wg, wi)) && !bsdf_sample_f(&b, wg, 0.3f, v2(0.3f, 0.7f), &s));

    /* Reflection vs transmission follows the geometric normal. */
    vec3 ng = v3_norm(v3(0.0f, 0.6f, 0.8f));
    bsdf_init(&b, n, v3(1, 0, 0), ng);
    bsdf_add_lambert(&b, v3s(0.5f));
    vec3 wo2 = v3_norm(v3(0.0f, 0.3f, 1.0f)), wi2 = v3_norm(v3(0.0f, -1.0f, 0.3f));
    CHECK(v3_dot(wi2, n) > 0.0f && v3_dot(wi2, ng) < 0.0f);
    CHECK(v3_is_black(bsdf_f(&b, wo2, wi2)));

    /* Smooth-glass refraction weight: (1 - F) (eta_i / eta_t)^2 from outside. */
    bsdf_init(&b, n, v3(1, 0, 0), n);
    bsdf_add_fresnel_specular(&b, v3s(1.0f), v3s(1.0f), 1.0f, 1.5f);
    CHECK(bsdf_sample_f(&b, v3(0, 0, 1), 0.0f, v2(0.9f, 0.0f), &s) && s.transmission);
    CHECK_NEAR(s.f.x * fabsf(s.wi.z) / s.pdf, 1.0 / 2.25, 1e-6);
    CHECK_NEAR(s.pdf, 0.96, 1e-6);
    CHECK(bsdf_sample_f(&b, v3(0, 0, -1), 0.0f, v2(0.9f, 0.0f), &s) && s.transmission);
    CHECK_NEAR(s.f.x * fabsf(s.wi.z) / s.pdf, 2.25, 1e-5);

    /* Plain specular transmission: (1 - F) (eta_i / eta_t)^2 both ways. */
    bsdf_init(&b, n, v3(1, 0, 0), n);
    bsdf_add_specular_transmission(&b, v3s(1.0f), 1.0f, 1.5f);
    vec3 wt = dir_cos_phi(0.6f, 0.4f);
    CHECK(bsdf_sample_f(&b, wt, 0.5f, v2(0.5f, 0.5f), &s) && s.transmission && s.specular);
    CHECK_NEAR(s.wi.x, -wt.x / 1.5f, 1e-6);
    CHECK_NEAR(s.f.x * fabsf(s.wi.z) / s.pdf,
               (1.0 - (double)bsdf_fr_dielectric(0.6f, 1, 1.5f)) / 2.25, 1e-6);
    vec3 wt2 = s.wi; /* the reverse path: from inside back to wt */
    CHECK(bsdf_sample_f(&b, wt2, 0.5f, v2(0.5f, 0.5f), &s) && s.transmission);
    CHECK_NEAR(s.wi.x, wt.x, 1e-5);
    CHECK_NEAR(s.wi.z, wt.z, 1e-5);
    CHECK_NEAR(s.f.x * fabsf(s.wi.z) / s.pdf,
               (1.0 - (double)bsdf_fr_dielectric(0.6f, 1, 1.5f)) * 2.25, 1e-5);
    /* Beyond the critical angle from inside there is no refraction. */
    CHECK(!bsdf_sample_f(&b, dir_cos_phi(-0.5f, 0.0f), 0.5f, v2(0.5f, 0.5f), &s));

    /* Rough reflection from inside a dielectric sees total internal
     * reflection: beyond the critical angle F = 1 on the mirror facet. */
    bsdf b1, b2;
    bsdf_init(&b1, n, v3(1, 0, 0), n);
    bsdf_init(&b2, n, v3(1, 0, 0), n);
    bsdf_add_microfacet_reflection(&b1, v3s(1.0f), 0.3f, 0.3f, bsdf_fresnel_dielectric(1, 1.5f));
    bsdf_add_microfacet_reflection(&b2, v3s(1.0f), 0.3f, 0.3f, (fresnel){.kind = FRESNEL_ONE});
    vec3 wr = dir_cos_phi(-0.5f, 0.3f), wm = v3(-wr.x, -wr.y, wr.z);
    CHECK_NEAR(bsdf_f(&b1, wr, wm).x / bsdf_f(&b2, wr, wm).x, 1.0, 1e-5);
    vec3 wr2 = dir_cos_phi(0.9f, 0.3f), wm2 = v3(-wr2.x, -wr2.y, wr2.z);
    CHECK_NEAR(bsdf_f(&b1, wr2, wm2).x / bsdf_f(&b2, wr2, wm2).x,
               (double)bsdf_fr_dielectric(0.9f, 1, 1.5f), 1e-5);

    /* The shading frame follows dpdu, so alpha_x is the roughness along it. */
    bsdf_init(&b, n, v3(0.0f, 2.0f, 0.5f), n);
    CHECK_NEAR(b.shading.s.y, 1.0, 1e-6);
    CHECK_NEAR(b.shading.t.x, -1.0, 1e-6); /* t = n x s */
    bsdf_add_microfacet_reflection(&b, v3s(1.0f), 0.05f, 0.5f, (fresnel){.kind = FRESNEL_ONE});
    vec3 along = v3_norm(v3(0.0f, 0.3f, 1.0f)), across = v3_norm(v3(0.3f, 0.0f, 1.0f));
    CHECK(bsdf_f(&b, v3(0, 0, 1), along).x * 10.0f < bsdf_f(&b, v3(0, 0, 1), across).x);

    CHECK_NEAR(bsdf_roughness_to_alpha(0.1f), 0.46176, 2e-4);
    CHECK_NEAR(bsdf_roughness_to_alpha(0.5f), 1.13080, 2e-4);
    CHECK(bsdf_roughness_to_alpha(0.0f) == bsdf_roughness_to_alpha(1e-3f));
    CHECK(bsdf_roughness_to_alpha(0.2f) > bsdf_roughness_to_alpha(0.1f));
    CHECK(isfinite(bsdf_roughness_to_alpha(NAN)));
}

int main(void)
{
    test_fresnel();
    test_structure();
    test_reciprocity();
    test_finite();
    test_statistics();
    return check_done("bsdf");
}
