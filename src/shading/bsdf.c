#include "shading/bsdf.h"

#include <string.h>

#include "base/sampling.h"

/* Below this both alphas make a microfacet lobe a mirror in all but name
 * (pbrt-v4's EffectivelySmooth); the lobe is then made specular. */
#define SMOOTH_ALPHA 1e-3f
/* Lower bound on each alpha of a rough lobe so that D and Lambda stay finite. */
#define MIN_ALPHA 1e-4f

/* ---- Fresnel ---- */

fresnel bsdf_fresnel_dielectric(float eta_i, float eta_t)
{
    fresnel f = {0};
    f.kind = FRESNEL_DIELECTRIC;
    f.eta_i = eta_i;
    f.eta_t = eta_t;
    return f;
}

fresnel bsdf_fresnel_disney(vec3 r0, float metallic, float eta)
{
    fresnel f = {0};
    f.kind = FRESNEL_DISNEY;
    f.eta_i = 1.0f;
    f.eta_t = eta;
    f.r0 = r0;
    f.metallic = metallic;
    return f;
}

float bsdf_schlick_weight(float cos_theta)
{
    float m = sl_clampf(1.0f - cos_theta, 0.0f, 1.0f);
    if (!(m == m))
        m = 1.0f;
    return (m * m) * (m * m) * m;
}

static vec3 schlick(vec3 r0, float cos_theta)
{
    float w = bsdf_schlick_weight(cos_theta);
    return v3_add(v3_scale(r0, 1.0f - w), v3s(w));
}

fresnel bsdf_fresnel_conductor(float eta_i, vec3 eta, vec3 k)
{
    fresnel f = {0};
    f.kind = FRESNEL_CONDUCTOR;
    f.eta_i = eta_i;
    f.eta = eta;
    f.k = k;
    return f;
}

/* In double: 1 - F near grazing incidence on a facet would otherwise lose
 * most of its digits, breaking the reciprocity of refraction. */
static double fr_dielectric_d(double cos_theta_i, float eta_i, float eta_t)
{
    double ci = fmin(1.0, fmax(-1.0, cos_theta_i));
    double ei = (double)eta_i, et = (double)eta_t;
    if (!(cos_theta_i == cos_theta_i))
        return 1.0;
    if (ci < 0.0) {
        double tmp = ei;
        ei = et;
        et = tmp;
        ci = -ci;
    }
    if (!(ei > 0.0) || !(et > 0.0))
        return 1.0;
    double sin_i = sqrt(fmax(0.0, 1.0 - ci * ci));
    double sin_t = ei / et * sin_i;
    if (sin_t >= 1.0)
        return 1.0;
    double ct = sqrt(fmax(0.0, 1.0 - sin_t * sin_t));
    double par_d = et * ci + ei * ct, perp_d = ei * ci + et * ct;
    if (!(par_d > 0.0) || !(perp_d > 0.0))
        return 1.0;
    double r_par = (et * ci - ei * ct) / par_d;
    double r_perp = (ei * ci - et * ct) / perp_d;
    return fmin(1.0, fmax(0.0, 0.5 * (r_par * r_par + r_perp * r_perp)));
}

float bsdf_fr_dielectric(float cos_theta_i, float eta_i, float eta_t)
{
    return (float)fr_dielectric_d((double)cos_theta_i, eta_i, eta_t);
}

/* 1 - F without cancellation. */
static float tr_dielectric(double cos_theta_i, float eta_i, float eta_t)
{
    return (float)(1.0 - fr_dielectric_d(cos_theta_i, eta_i, eta_t));
}

static float fr_conductor1(float ci, float eta_i, float eta, float k)
{
    if (!(eta_i > 0.0f))
        return 1.0f;
    float e = eta / eta_i, ek = k / eta_i;
    float cos2 = ci * ci, sin2 = 1.0f - cos2;
    float e2 = e * e, ek2 = ek * ek;
    float t0 = e2 - ek2 - sin2;
    float a2b2 = sqrtf(sl_maxf(0.0f, t0 * t0 + 4.0f * e2 * ek2));
    float t1 = a2b2 + cos2;
    float a = sqrtf(sl_maxf(0.0f, 0.5f * (a2b2 + t0)));
    float t2 = 2.0f * ci * a;
    float t3 = cos2 * a2b2 + sin2 * sin2;
    float t4 = t2 * sin2;
    if (!(t1 + t2 > 0.0f) || !(t3 + t4 > 0.0f))
        return 1.0f;
    float rs = (t1 - t2) / (t1 + t2);
    float rp = rs * (t3 - t4) / (t3 + t4);
    float r = 0.5f * (rp + rs);
    return r == r ? sl_clampf(r, 0.0f, 1.0f) : 1.0f;
}

vec3 bsdf_fr_conductor(float cos_theta_i, vec3 eta_i, vec3 eta, vec3 k)
{
    float ci = sl_minf(fabsf(cos_theta_i), 1.0f);
    if (!(ci == ci))
        ci = 0.0f;
    return v3(fr_conductor1(ci, eta_i.x, eta.x, k.x), fr_conductor1(ci, eta_i.y, eta.y, k.y),
              fr_conductor1(ci, eta_i.z, eta.z, k.z));
}

static vec3 fresnel_eval(const fresnel *fr, float cos_i)
{
    switch (fr->kind) {
    case FRESNEL_DIELECTRIC:
        return v3s(bsdf_fr_dielectric(cos_i, fr->eta_i, fr->eta_t));
    case FRESNEL_CONDUCTOR:
        return bsdf_fr_conductor(cos_i, v3s(fr->eta_i), fr->eta, fr->k);
    case FRESNEL_DISNEY: {
        /* The dielectric part sees total internal reflection from inside
         * (cos_i < 0); Schlick's form has no inside, so it takes |cos|. */
        float m = fr->metallic;
        vec3 d = v3s((1.0f - m) * bsdf_fr_dielectric(cos_i, 1.0f, fr->eta_t));
        return v3_add(d, v3_scale(schlick(fr->r0, fabsf(cos_i)), m));
    }
    case FRESNEL_ONE:
    default:
        return v3s(1.0f);
    }
}

/* ---- Local-frame geometry helpers (z is the normal) ---- */

static bool same_hemisphere(vec3 a, vec3 b)
{
    return a.z * b.z > 0.0f;
}

static bool finite_pos(float x)
{
    return isfinite(x) && x > 0.0f;
}

/* Refracts w (pointing away, on n's side) through the interface with relative
 * index eta = eta_w / eta_other; false under total internal reflection. */
static bool refract(vec3 w, vec3 n, float eta, vec3 *wt)
{
    float ci = v3_dot(n, w);
    float sin2_i = sl_maxf(0.0f, 1.0f - ci * ci);
    float sin2_t = eta * eta * sin2_i;
    if (sin2_t >= 1.0f)
        return false;
    float ct = sqrtf(1.0f - sin2_t);
    *wt = v3_add(v3_scale(w, -eta), v3_scale(n, eta * ci - ct));
    return true;
}

static vec3 reflect(vec3 w, vec3 n)
{
    return v3_sub(v3_scale(n, 2.0f * v3_dot(w, n)), w);
}

/* ---- Trowbridge-Reitz distribution ---- */

/* D(h) for unit h; this form of pbrt's expression avoids tan^2 and cos^4,
 * which overflow and underflow at grazing angles. */
static float tr_d(const bxdf *x, vec3 h)
{
    float ax = x->alpha_x, ay = x->alpha_y;
    float q = h.x * h.x / (ax * ax) + h.y * h.y / (ay * ay) + h.z * h.z;
    float den = SL_PI * ax * ay * q * q;
    return den > 0.0f ? 1.0f / den : 0.0f;
}

/* Smith Lambda; the form x / (1 + sqrt(1 + x)) is exact and keeps precision
 * for small x, unlike sqrt(1 + x) - 1. */
static float tr_lambda(const bxdf *x, vec3 w)
{
    float z2 = w.z * w.z;
    float n = x->alpha_x * x->alpha_x * w.x * w.x + x->alpha_y * x->alpha_y * w.y * w.y;
    if (!(z2 > 0.0f))
        return 1e30f;
    float a2t2 = n / z2;
    if (!isfinite(a2t2))
        return 1e30f;
    return 0.5f * a2t2 / (1.0f + sqrtf(1.0f + a2t2));
}

static float tr_g1(const bxdf *x, vec3 w)
{
    return 1.0f / (1.0f + tr_lambda(x, w));
}

static float tr_g(const bxdf *x, vec3 wo, vec3 wi)
{
    return 1.0f / (1.0f + tr_lambda(x, wo) + tr_lambda(x, wi));
}

/* Density of the visible normal h seen from wo: D(h) G1(wo) |wo.h| / |cos wo|. */
static float tr_pdf(const bxdf *x, vec3 wo, vec3 h)
{
    float co = fabsf(wo.z);
    if (!(co > 0.0f))
        return 0.0f;
    return tr_d(x, h) * tr_g1(x, wo) * v3_absdot(wo, h) / co;
}

/* Samples a visible normal for wo in the upper hemisphere (Heitz 2018,
 * "Sampling the GGX distribution of visible normals"); it draws from the same
 * density as pbrt-v3's sampleVisibleArea path. */
static vec3 tr_sample_visible(const bxdf *x, vec3 wo, vec2 u)
{
    vec3 vh = v3_norm(v3(x->alpha_x * wo.x, x->alpha_y * wo.y, wo.z));
    float lensq = vh.x * vh.x + vh.y * vh.y;
    vec3 t1 =
        lensq > 0.0f ? v3_scale(v3(-vh.y, vh.x, 0.0f), 1.0f / sqrtf(lensq)) : v3(1.0f, 0.0f, 0.0f);
    vec3 t2 = v3_cross(vh, t1);
    float r = sqrtf(u.x), phi = 2.0f * SL_PI * u.y;
    float p1 = r * cosf(phi), p2 = r * sinf(phi);
    float s = 0.5f * (1.0f + vh.z);
    p2 = (1.0f - s) * sqrtf(sl_maxf(0.0f, 1.0f - p1 * p1)) + s * p2;
    float p3 = sqrtf(sl_maxf(0.0f, 1.0f - p1 * p1 - p2 * p2));
    vec3 nh = v3_add(v3_add(v3_scale(t1, p1), v3_scale(t2, p2)), v3_scale(vh, p3));
    return v3_norm(v3(x->alpha_x * nh.x, x->alpha_y * nh.y, sl_maxf(0.0f, nh.z)));
}

/* pbrt's Sample_wh: the normal lies in wo's hemisphere. */
static vec3 tr_sample_wh(const bxdf *x, vec3 wo, vec2 u)
{
    bool flip = wo.z < 0.0f;
    vec3 h = tr_sample_visible(x, flip ? v3_neg(wo) : wo, u);
    return flip ? v3_neg(h) : h;
}

/* ---- Lobe evaluation in the local frame ---- */

static bool kind_specular(bxdf_kind k)
{
    return k == BXDF_SPECULAR_REFLECTION || k == BXDF_SPECULAR_TRANSMISSION ||
           k == BXDF_FRESNEL_SPECULAR;
}

static bool kind_reflects(bxdf_kind k)
{
    return k == BXDF_LAMBERT || k == BXDF_OREN_NAYAR || k == BXDF_SPECULAR_REFLECTION ||
           k == BXDF_FRESNEL_SPECULAR || k == BXDF_MICROFACET_REFLECTION ||
           k == BXDF_FRESNEL_BLEND || k == BXDF_FRESNEL_DIFFUSE || k == BXDF_DISNEY_DIFFUSE ||
           k == BXDF_DISNEY_FAKE_SS || k == BXDF_DISNEY_RETRO || k == BXDF_DISNEY_SHEEN ||
           k == BXDF_DISNEY_CLEARCOAT;
}

/* Lobes sampled with the cosine-weighted hemisphere on wo's side. */
static bool kind_cosine_reflection(bxdf_kind k)
{
    return k == BXDF_LAMBERT || k == BXDF_OREN_NAYAR || k == BXDF_FRESNEL_DIFFUSE ||
           k == BXDF_DISNEY_DIFFUSE || k == BXDF_DISNEY_FAKE_SS || k == BXDF_DISNEY_RETRO ||
           k == BXDF_DISNEY_SHEEN;
}

static bool kind_transmits(bxdf_kind k)
{
    return k == BXDF_SPECULAR_TRANSMISSION || k == BXDF_FRESNEL_SPECULAR ||
           k == BXDF_MICROFACET_TRANSMISSION || k == BXDF_LAMBERT_TRANSMISSION;
}

static vec3 oren_nayar_f(const bxdf *x, vec3 wo, vec3 wi)
{
    float sin_i = sqrtf(sl_maxf(0.0f, 1.0f - wi.z * wi.z));
    float sin_o = sqrtf(sl_maxf(0.0f, 1.0f - wo.z * wo.z));
    float max_cos = 0.0f;
    if (sin_i > 1e-4f && sin_o > 1e-4f) {
        float cpi = sl_clampf(wi.x / sin_i, -1.0f, 1.0f),
              spi = sl_clampf(wi.y / sin_i, -1.0f, 1.0f);
        float cpo = sl_clampf(wo.x / sin_o, -1.0f, 1.0f),
              spo = sl_clampf(wo.y / sin_o, -1.0f, 1.0f);
        max_cos = sl_maxf(0.0f, cpi * cpo + spi * spo);
    }
    float ci = fabsf(wi.z), co = fabsf(wo.z);
    float sin_alpha, tan_beta;
    if (ci > co) {
        sin_alpha = sin_o;
        tan_beta = sin_i / ci;
    } else {
        sin_alpha = sin_i;
        tan_beta = co > 0.0f ? sin_o / co : 0.0f;
    }
    return v3_scale(x->R, SL_INV_PI * (x->A + x->B * max_cos * sin_alpha * tan_beta));
}

static float lobe_g(const bxdf *x, vec3 wo, vec3 wi)
{
    return x->separable_g ? tr_g1(x, wo) * tr_g1(x, wi) : tr_g(x, wo, wi);
}

static vec3 microfacet_reflection_f(const bxdf *x, vec3 wo, vec3 wi)
{
    float co = fabsf(wo.z), ci = fabsf(wi.z);
    vec3 h = v3_add(wi, wo);
    float den = 4.0f * ci * co;
    if (!(den > 0.0f) || v3_len2(h) == 0.0f)
        return v3s(0.0f);
    float len = v3_len(h);
    h = v3_scale(h, 1.0f / len);
    /* Fresnel at wi.h with h turned to +z, so that inside reflections see
     * TIR. wi.h = wo.h = |wo + wi| / 2 exactly; this form is symmetric in wo
     * and wi even in rounding, which matters where F is steep near TIR. */
    vec3 F = fresnel_eval(&x->fr, h.z < 0.0f ? -0.5f * len : 0.5f * len);
    float s = tr_d(x, h) * lobe_g(x, wo, wi) / den;
    return v3_scale(v3_mul(x->R, F), s);
}

/* The generalised half vector of a refraction pair, turned to +z, with the
 * cosines the Fresnel term and the Jacobian need. In double: near total
 * internal reflection 1 - F is ill-conditioned in these cosines, and float
 * rounding would make f visibly non-reciprocal. */
typedef struct refr_half {
    vec3 h;
    double eta, doh, dih, den; /* den = (wo.h + eta wi.h)^2 */
} refr_half;

/* False if the pair cannot come from a microfacet refraction. */
static bool transmission_half(const bxdf *x, vec3 wo, vec3 wi, refr_half *r)
{
    if (same_hemisphere(wo, wi) || wo.z == 0.0f || wi.z == 0.0f)
        return false;
    double eta =
        wo.z > 0.0f ? (double)x->eta_b / (double)x->eta_a : (double)x->eta_a / (double)x->eta_b;
    double hx = (double)wo.x + eta * (double)wi.x, hy = (double)wo.y + eta * (double)wi.y;
    double hz = (double)wo.z + eta * (double)wi.z;
    double len = sqrt(hx * hx + hy * hy + hz * hz);
    if (!(len > 0.0))
        return false;
    double sg = hz < 0.0 ? -1.0 / len : 1.0 / len;
    hx *= sg;
    hy *= sg;
    hz *= sg;
    r->doh = (double)wo.x * hx + (double)wo.y * hy + (double)wo.z * hz;
    r->dih = (double)wi.x * hx + (double)wi.y * hy + (double)wi.z * hz;
    /* The facet must face both directions (pbrt-v4's test; pbrt-v3 only
     * asked for opposite sides of it, which admits back-facing facets that
     * sampling never produces and breaks reciprocity). */
    if (r->doh * (double)wo.z <= 0.0 || r->dih * (double)wi.z <= 0.0)
        return false;
    double sd = r->doh + eta * r->dih;
    r->den = sd * sd;
    if (!(r->den > 0.0))
        return false;
    r->eta = eta;
    r->h = v3((float)hx, (float)hy, (float)hz);
    return true;
}

static vec3 microfacet_transmission_f(const bxdf *x, vec3 wo, vec3 wi)
{
    refr_half r;
    if (!transmission_half(x, wo, wi, &r))
        return v3s(0.0f);
    float t = tr_dielectric(r.doh, x->eta_a, x->eta_b);
    /* Radiance mode: the eta^2 of the Jacobian times (1/eta)^2 cancel. */
    double geo = fabs(r.dih * r.doh / ((double)wi.z * (double)wo.z * r.den));
    float s = tr_d(x, r.h) * lobe_g(x, wo, wi) * (float)geo;
    return v3_scale(x->T, t * s);
}

static float pow5(float x)
{
    return (x * x) * (x * x) * x;
}

/* Unit half vector of a reflection pair; false if wo = -wi. */
static bool half_vector(vec3 wo, vec3 wi, vec3 *h)
{
    vec3 s = v3_add(wo, wi);
    float l = v3_len(s);
    if (!(l > 0.0f))
        return false;
    *h = v3_scale(s, 1.0f / l);
    return true;
}

static vec3 fresnel_blend_f(const bxdf *x, vec3 wo, vec3 wi)
{
    float ci = fabsf(wi.z), co = fabsf(wo.z);
    vec3 h;
    if (!half_vector(wo, wi, &h))
        return v3s(0.0f);
    float kd =
        28.0f / (23.0f * SL_PI) * (1.0f - pow5(1.0f - 0.5f * ci)) * (1.0f - pow5(1.0f - 0.5f * co));
    vec3 diffuse = v3_scale(v3_mul(x->R, v3_sub(v3s(1.0f), x->T)), kd);
    float dih = v3_absdot(wi, h), den = 4.0f * dih * sl_maxf(ci, co);
    if (!(den > 0.0f))
        return diffuse;
    vec3 spec = v3_scale(schlick(x->T, dih), tr_d(x, h) / den);
    return v3_add(diffuse, spec);
}

/* GTR1 (Berry) distribution of the Disney clearcoat, normalised so that
 * the integral of D cos over the hemisphere is 1. */
static float gtr1(float cos_h, float alpha)
{
    float a2 = alpha * alpha;
    return (a2 - 1.0f) / (SL_PI * logf(a2) * (1.0f + (a2 - 1.0f) * cos_h * cos_h));
}

/* Smith G1 for GGX with alpha, divided by 2 cos (Disney's smithG_GGX). */
static float smith_g_ggx(float c, float alpha)
{
    float a2 = alpha * alpha, c2 = c * c;
    float d = c + sqrtf(sl_maxf(0.0f, a2 + c2 - a2 * c2));
    return d > 0.0f ? 1.0f / d : 0.0f;
}

static vec3 disney_f(const bxdf *x, vec3 wo, vec3 wi)
{
    float fo = bsdf_schlick_weight(fabsf(wo.z)), fi = bsdf_schlick_weight(fabsf(wi.z));
    if (x->kind == BXDF_DISNEY_DIFFUSE)
        return v3_scale(x->R, SL_INV_PI * (1.0f - 0.5f * fo) * (1.0f - 0.5f * fi));
    vec3 h;
    if (!half_vector(wo, wi, &h))
        return v3s(0.0f);
    float cd = v3_dot(wi, h);
    switch (x->kind) {
    case BXDF_DISNEY_FAKE_SS: {
        float fss90 = cd * cd * x->rough;
        float fss = (1.0f + (fss90 - 1.0f) * fo) * (1.0f + (fss90 - 1.0f) * fi);
        float sum = fabsf(wo.z) + fabsf(wi.z);
        if (!(sum > 0.0f))
            return v3s(0.0f);
        float ss = 1.25f * (fss * (1.0f / sum - 0.5f) + 0.5f);
        return v3_scale(x->R, SL_INV_PI * ss);
    }
    case BXDF_DISNEY_RETRO: {
        float rr = 2.0f * x->rough * cd * cd;
        return v3_scale(x->R, SL_INV_PI * rr * (fo + fi + fo * fi * (rr - 1.0f)));
    }
    case BXDF_DISNEY_SHEEN:
        return v3_scale(x->R, bsdf_schlick_weight(cd));
    case BXDF_DISNEY_CLEARCOAT: {
        float d = gtr1(fabsf(h.z), x->alpha_x);
        float fr = 0.04f + 0.96f * bsdf_schlick_weight(v3_dot(wo, h));
        float g = smith_g_ggx(fabsf(wo.z), 0.25f) * smith_g_ggx(fabsf(wi.z), 0.25f);
        return v3_scale(x->R, 0.25f * g * fr * d);
    }
    default:
        return v3s(0.0f);
    }
}

static vec3 fresnel_diffuse_f(const bxdf *x, vec3 wo, vec3 wi)
{
    float to = tr_dielectric(fabsf(wo.z), 1.0f, x->eta_b);
    float ti = tr_dielectric(fabsf(wi.z), 1.0f, x->eta_b);
    return v3_scale(x->R, to * ti * SL_INV_PI / x->A);
}

/* f without the lobe's scale. */
static vec3 lobe_f_raw(const bxdf *x, vec3 wo, vec3 wi)
{
    switch (x->kind) {
    case BXDF_FRESNEL_BLEND:
        return fresnel_blend_f(x, wo, wi);
    case BXDF_FRESNEL_DIFFUSE:
        return fresnel_diffuse_f(x, wo, wi);
    case BXDF_DISNEY_DIFFUSE:
    case BXDF_DISNEY_FAKE_SS:
    case BXDF_DISNEY_RETRO:
    case BXDF_DISNEY_SHEEN:
    case BXDF_DISNEY_CLEARCOAT:
        return disney_f(x, wo, wi);
    case BXDF_LAMBERT:
        return v3_scale(x->R, SL_INV_PI);
    case BXDF_LAMBERT_TRANSMISSION:
        return v3_scale(x->T, SL_INV_PI);
    case BXDF_OREN_NAYAR:
        return oren_nayar_f(x, wo, wi);
    case BXDF_MICROFACET_REFLECTION:
        return microfacet_reflection_f(x, wo, wi);
    case BXDF_MICROFACET_TRANSMISSION:
        return microfacet_transmission_f(x, wo, wi);
    default:
        return v3s(0.0f); /* deltas */
    }
}

static vec3 lobe_f(const bxdf *x, vec3 wo, vec3 wi)
{
    return v3_mul(lobe_f_raw(x, wo, wi), x->scale);
}

static float lobe_pdf(const bxdf *x, vec3 wo, vec3 wi)
{
    if (kind_cosine_reflection(x->kind))
        return same_hemisphere(wo, wi) ? fabsf(wi.z) * SL_INV_PI : 0.0f;
    switch (x->kind) {
    case BXDF_FRESNEL_BLEND: {
        vec3 h;
        if (!same_hemisphere(wo, wi) || !half_vector(wo, wi, &h))
            return 0.0f;
        float d = v3_absdot(wo, h);
        float spec = d > 0.0f ? tr_pdf(x, wo, h) / (4.0f * d) : 0.0f;
        return 0.5f * (fabsf(wi.z) * SL_INV_PI + spec);
    }
    case BXDF_DISNEY_CLEARCOAT: {
        vec3 h;
        if (!same_hemisphere(wo, wi) || !half_vector(wo, wi, &h))
            return 0.0f;
        float d = v3_absdot(wo, h);
        return d > 0.0f ? gtr1(fabsf(h.z), x->alpha_x) * fabsf(h.z) / (4.0f * d) : 0.0f;
    }
    case BXDF_LAMBERT_TRANSMISSION:
        return !same_hemisphere(wo, wi) ? fabsf(wi.z) * SL_INV_PI : 0.0f;
    case BXDF_MICROFACET_REFLECTION: {
        if (!same_hemisphere(wo, wi))
            return 0.0f;
        vec3 h = v3_norm(v3_add(wo, wi));
        float d = v3_absdot(wo, h);
        return d > 0.0f ? tr_pdf(x, wo, h) / (4.0f * d) : 0.0f;
    }
    case BXDF_MICROFACET_TRANSMISSION: {
        refr_half r;
        if (!transmission_half(x, wo, wi, &r))
            return 0.0f;
        return tr_pdf(x, wo, r.h) * (float)fabs(r.eta * r.eta * r.dih / r.den);
    }
    default:
        return 0.0f;
    }
}

/* Samples wi for one lobe; returns f (for deltas the weight over |cos wi|,
 * without the lobe's scale) and sets *pdf (0: no sample). */
/* The mirror direction of wo about the local normal; false at grazing
 * incidence, where it carries nothing. *c is its |cos|. */
static bool specular_mirror(vec3 wo, vec3 *wi, float *c)
{
    vec3 w = v3(-wo.x, -wo.y, wo.z);
    *c = fabsf(w.z);
    if (!(*c > 0.0f))
        return false;
    *wi = w;
    return true;
}

/* The refracted direction of wo through x's interface (false on total
 * internal reflection), its |cos| and the radiance factor (eta_i/eta_t)^2. */
static bool specular_refract(const bxdf *x, vec3 wo, vec3 *wi, float *c, float *radiance)
{
    bool entering = wo.z > 0.0f;
    float ei = entering ? x->eta_a : x->eta_b, et = entering ? x->eta_b : x->eta_a;
    vec3 w;
    if (!refract(wo, v3(0.0f, 0.0f, entering ? 1.0f : -1.0f), ei / et, &w))
        return false;
    *c = fabsf(w.z);
    if (!(*c > 0.0f))
        return false;
    *wi = w;
    *radiance = (ei * ei) / (et * et);
    return true;
}

/* Samples wi for one lobe and sets its pdf. Returns f only for the specular
 * (delta) kinds; for the others it returns 0, since bsdf_sample_f evaluates
 * the whole BSDF at the returned direction itself (evaluating f here too was
 * thrown away: a second microfacet or Disney evaluation per sample). Longer
 * than 100 lines: one branch per lobe kind, each the sampling formula of that
 * kind; keeping them side by side with lobe_f_raw and lobe_pdf's branches
 * makes the three easy to check together. */
static vec3 lobe_sample_raw(const bxdf *x, vec3 wo, vec2 u, vec3 *wi, float *pdf)
{
    *pdf = 0.0f;
    *wi = v3(0.0f, 0.0f, 1.0f);
    if (kind_cosine_reflection(x->kind) || x->kind == BXDF_LAMBERT_TRANSMISSION) {
        vec3 w = sampling_cosine_hemisphere(u);
        bool below = x->kind == BXDF_LAMBERT_TRANSMISSION ? wo.z > 0.0f : wo.z < 0.0f;
        if (below)
            w.z = -w.z;
        *wi = w;
        *pdf = lobe_pdf(x, wo, w);
        return v3s(0.0f);
    }
    switch (x->kind) {
    case BXDF_FRESNEL_BLEND: {
        vec3 w;
        if (u.x < 0.5f) {
            w = sampling_cosine_hemisphere(v2(sl_minf(2.0f * u.x, 0x1.fffffep-1f), u.y));
            if (wo.z < 0.0f)
                w.z = -w.z;
        } else {
            if (wo.z == 0.0f)
                return v3s(0.0f);
            vec3 h = tr_sample_wh(x, wo, v2(sl_minf(2.0f * (u.x - 0.5f), 0x1.fffffep-1f), u.y));
            w = reflect(wo, h);
            if (!same_hemisphere(wo, w))
                return v3s(0.0f);
        }
        *wi = w;
        *pdf = lobe_pdf(x, wo, w);
        return v3s(0.0f);
    }
    case BXDF_DISNEY_CLEARCOAT: {
        if (wo.z == 0.0f)
            return v3s(0.0f);
        float a2 = x->alpha_x * x->alpha_x;
        float c2 = (1.0f - powf(a2, 1.0f - u.x)) / (1.0f - a2);
        float ct = sqrtf(sl_clampf(c2, 0.0f, 1.0f)), st = sqrtf(sl_maxf(0.0f, 1.0f - ct * ct));
        float phi = 2.0f * SL_PI * u.y;
        vec3 h = v3(st * cosf(phi), st * sinf(phi), ct);
        if (wo.z < 0.0f)
            h = v3_neg(h);
        vec3 w = reflect(wo, h);
        if (!same_hemisphere(wo, w))
            return v3s(0.0f);
        *wi = w;
        *pdf = lobe_pdf(x, wo, w);
        return v3s(0.0f);
    }
    case BXDF_SPECULAR_REFLECTION: {
        float c;
        if (!specular_mirror(wo, wi, &c))
            return v3s(0.0f);
        *pdf = 1.0f;
        return v3_scale(v3_mul(fresnel_eval(&x->fr, wi->z), x->R), 1.0f / c);
    }
    case BXDF_SPECULAR_TRANSMISSION: {
        float c, radiance;
        if (!specular_refract(x, wo, wi, &c, &radiance))
            return v3s(0.0f);
        *pdf = 1.0f;
        float t = tr_dielectric(wi->z, x->eta_a, x->eta_b);
        return v3_scale(x->T, t * radiance / c);
    }
    case BXDF_FRESNEL_SPECULAR: {
        float F = bsdf_fr_dielectric(wo.z, x->eta_a, x->eta_b), c, radiance;
        if (u.x < F) {
            if (!specular_mirror(wo, wi, &c))
                return v3s(0.0f);
            *pdf = F;
            return v3_scale(x->R, F / c);
        }
        if (!specular_refract(x, wo, wi, &c, &radiance))
            return v3s(0.0f);
        float t = tr_dielectric(wo.z, x->eta_a, x->eta_b);
        *pdf = t;
        return v3_scale(x->T, t * radiance / c);
    }
    case BXDF_MICROFACET_REFLECTION: {
        if (wo.z == 0.0f)
            return v3s(0.0f);
        vec3 h = tr_sample_wh(x, wo, u);
        float doh = v3_dot(wo, h);
        if (!(doh > 0.0f))
            return v3s(0.0f);
        vec3 w = reflect(wo, h);
        if (!same_hemisphere(wo, w))
            return v3s(0.0f);
        *wi = w;
        *pdf = tr_pdf(x, wo, h) / (4.0f * doh);
        return v3s(0.0f);
    }
    case BXDF_MICROFACET_TRANSMISSION: {
        if (wo.z == 0.0f)
            return v3s(0.0f);
        vec3 h = tr_sample_wh(x, wo, u);
        if (!(v3_dot(wo, h) > 0.0f))
            return v3s(0.0f);
        float eta = wo.z > 0.0f ? x->eta_a / x->eta_b : x->eta_b / x->eta_a;
        vec3 w;
        if (!refract(wo, h, eta, &w))
            return v3s(0.0f);
        *wi = w;
        *pdf = lobe_pdf(x, wo, w);
        return v3s(0.0f);
    }
    default:
        break;
    }
    return v3s(0.0f);
}

/* f (specular kinds only, see lobe_sample_raw) with the lobe's scale. */
static vec3 lobe_sample(const bxdf *x, vec3 wo, vec2 u, vec3 *wi, float *pdf)
{
    return v3_mul(lobe_sample_raw(x, wo, u, wi, pdf), x->scale);
}

/* ---- Building a BSDF ---- */

void bsdf_init(bsdf *b, vec3 ns, vec3 dpdu, vec3 ng)
{
    /* Only the header: lobes past n are never read, and add_lobe clears each
     * lobe it adds (clearing all 16 was 4% of a render's instructions). */
    b->n = 0;
    b->shading = frame_from_normal_tangent(ns, dpdu);
    b->ng = ng;
}

static bxdf *add_lobe(bsdf *b, bxdf_kind kind)
{
    if (b->n >= BSDF_MAX_BXDFS)
        return NULL;
    bxdf *x = &b->b[b->n++];
    /* A copy of a zero lobe, not memset: GCC turns a memset of this size
     * into a rep stos, slow to start for 124 bytes. */
    static const bxdf zero;
    *x = zero;
    x->kind = kind;
    x->scale = v3s(1.0f);
    return x;
}

static bool usable_color(vec3 c)
{
    return v3_is_finite(c) && !v3_is_black(c);
}

static void lambert_cache(bsdf *b);

void bsdf_add_lambert(bsdf *b, vec3 R)
{
    bxdf *x;
    if (!usable_color(R) || !(x = add_lobe(b, BXDF_LAMBERT)))
        return;
    x->R = R;
    if (b->n == 1) {
        /* lambert_cache with scale 1 and R finite: f = 0 + R / pi is finite,
         * so bsdf_f's sanitising is the clamp at 0 that sampling does. */
        vec3 f = v3_max(v3_add(v3s(0.0f), v3_scale(R, SL_INV_PI)), v3s(0.0f));
        b->lam_f = b->lam_fs = f;
        b->lam_ok = !v3_is_black(f);
    }
}

void bsdf_add_lambert_transmission(bsdf *b, vec3 T)
{
    bxdf *x;
    if (usable_color(T) && (x = add_lobe(b, BXDF_LAMBERT_TRANSMISSION)))
        x->T = T;
}

void bsdf_add_oren_nayar(bsdf *b, vec3 R, float sigma_deg)
{
    if (!isfinite(sigma_deg) || sigma_deg == 0.0f) {
        bsdf_add_lambert(b, R);
        return;
    }
    bxdf *x;
    if (!usable_color(R) || !(x = add_lobe(b, BXDF_OREN_NAYAR)))
        return;
    float s = sl_radians(sigma_deg), s2 = s * s;
    x->R = R;
    x->A = 1.0f - s2 / (2.0f * (s2 + 0.33f));
    x->B = 0.45f * s2 / (s2 + 0.09f);
}

void bsdf_add_specular_reflection(bsdf *b, vec3 R, fresnel fr)
{
    bxdf *x;
    if (usable_color(R) && (x = add_lobe(b, BXDF_SPECULAR_REFLECTION))) {
        x->R = R;
        x->fr = fr;
    }
}

static bool usable_etas(float eta_a, float eta_b)
{
    return finite_pos(eta_a) && finite_pos(eta_b);
}

void bsdf_add_specular_transmission(bsdf *b, vec3 T, float eta_a, float eta_b)
{
    bxdf *x;
    if (usable_color(T) && usable_etas(eta_a, eta_b) &&
        (x = add_lobe(b, BXDF_SPECULAR_TRANSMISSION))) {
        x->T = T;
        x->eta_a = eta_a;
        x->eta_b = eta_b;
        x->fr = bsdf_fresnel_dielectric(eta_a, eta_b);
    }
}

void bsdf_add_fresnel_specular(bsdf *b, vec3 R, vec3 T, float eta_a, float eta_b)
{
    if (!v3_is_finite(R) || !v3_is_finite(T) || (v3_is_black(R) && v3_is_black(T)) ||
        !usable_etas(eta_a, eta_b))
        return;
    bxdf *x = add_lobe(b, BXDF_FRESNEL_SPECULAR);
    if (!x)
        return;
    x->R = R;
    x->T = T;
    x->eta_a = eta_a;
    x->eta_b = eta_b;
    x->fr = bsdf_fresnel_dielectric(eta_a, eta_b);
}

static float sane_alpha(float a)
{
    return isfinite(a) && a > 0.0f ? a : 0.0f;
}

void bsdf_add_microfacet_reflection(bsdf *b, vec3 R, float alpha_x, float alpha_y, fresnel fr)
{
    alpha_x = sane_alpha(alpha_x);
    alpha_y = sane_alpha(alpha_y);
    if (sl_maxf(alpha_x, alpha_y) < SMOOTH_ALPHA) {
        bsdf_add_specular_reflection(b, R, fr);
        return;
    }
    bxdf *x;
    if (usable_color(R) && (x = add_lobe(b, BXDF_MICROFACET_REFLECTION))) {
        x->R = R;
        x->alpha_x = sl_maxf(alpha_x, MIN_ALPHA);
        x->alpha_y = sl_maxf(alpha_y, MIN_ALPHA);
        x->fr = fr;
    }
}

void bsdf_add_microfacet_transmission(bsdf *b, vec3 T, float alpha_x, float alpha_y, float eta_a,
                                      float eta_b)
{
    alpha_x = sane_alpha(alpha_x);
    alpha_y = sane_alpha(alpha_y);
    if (sl_maxf(alpha_x, alpha_y) < SMOOTH_ALPHA || eta_a == eta_b) {
        bsdf_add_specular_transmission(b, T, eta_a, eta_b);
        return;
    }
    bxdf *x;
    if (usable_color(T) && usable_etas(eta_a, eta_b) &&
        (x = add_lobe(b, BXDF_MICROFACET_TRANSMISSION))) {
        x->T = T;
        x->alpha_x = sl_maxf(alpha_x, MIN_ALPHA);
        x->alpha_y = sl_maxf(alpha_y, MIN_ALPHA);
        x->eta_a = eta_a;
        x->eta_b = eta_b;
        x->fr = bsdf_fresnel_dielectric(eta_a, eta_b);
    }
}

void bsdf_add_fresnel_blend(bsdf *b, vec3 Rd, vec3 Rs, float alpha_x, float alpha_y)
{
    if (!v3_is_finite(Rd) || !v3_is_finite(Rs) || (v3_is_black(Rd) && v3_is_black(Rs)))
        return;
    bxdf *x = add_lobe(b, BXDF_FRESNEL_BLEND);
    if (!x)
        return;
    x->R = v3_max(Rd, v3s(0.0f));
    x->T = v3_min(v3_max(Rs, v3s(0.0f)), v3s(1.0f));
    x->alpha_x = sl_maxf(sane_alpha(alpha_x), MIN_ALPHA);
    x->alpha_y = sl_maxf(sane_alpha(alpha_y), MIN_ALPHA);
}

float bsdf_fresnel_diffuse_norm(float eta)
{
    /* Midpoint rule in mu^2 (the integrand is smooth in it): c = the
     * integral over t = mu^2 in [0, 1] of 1 - Fr(sqrt t). */
    enum { N = 256 };
    double sum = 0.0;
    for (int i = 0; i < N; i++) {
        double t = (i + 0.5) / N;
        sum += 1.0 - fr_dielectric_d(sqrt(t), 1.0f, eta);
    }
    return (float)(sum / N);
}

void bsdf_add_fresnel_diffuse(bsdf *b, vec3 R, float eta, float norm)
{
    bxdf *x;
    if (usable_color(R) && finite_pos(eta) && finite_pos(norm) &&
        (x = add_lobe(b, BXDF_FRESNEL_DIFFUSE))) {
        x->R = R;
        x->eta_a = 1.0f;
        x->eta_b = eta;
        x->A = norm;
    }
}

static void add_disney_lobe(bsdf *b, bxdf_kind kind, vec3 R, float roughness)
{
    bxdf *x;
    if (usable_color(R) && (x = add_lobe(b, kind))) {
        x->R = R;
        x->rough = isfinite(roughness) ? roughness : 0.0f;
    }
}

void bsdf_add_disney_diffuse(bsdf *b, vec3 R)
{
    add_disney_lobe(b, BXDF_DISNEY_DIFFUSE, R, 0.0f);
}

void bsdf_add_disney_fake_ss(bsdf *b, vec3 R, float roughness)
{
    add_disney_lobe(b, BXDF_DISNEY_FAKE_SS, R, roughness);
}

void bsdf_add_disney_retro(bsdf *b, vec3 R, float roughness)
{
    add_disney_lobe(b, BXDF_DISNEY_RETRO, R, roughness);
}

void bsdf_add_disney_sheen(bsdf *b, vec3 R)
{
    add_disney_lobe(b, BXDF_DISNEY_SHEEN, R, 0.0f);
}

void bsdf_add_disney_clearcoat(bsdf *b, float weight, float gloss)
{
    if (!isfinite(gloss))
        gloss = 1.0f;
    gloss = sl_clampf(gloss, 0.0f, 1.0f);
    add_disney_lobe(b, BXDF_DISNEY_CLEARCOAT, v3s(weight), 0.0f);
    if (b->n > 0 && b->b[b->n - 1].kind == BXDF_DISNEY_CLEARCOAT)
        b->b[b->n - 1].alpha_x = b->b[b->n - 1].alpha_y = 0.1f + (0.001f - 0.1f) * gloss;
}

/* Marks the lobe just added (if any was, of that kind) as using Disney's G. */
static void mark_separable(bsdf *b, int n_before, bxdf_kind kind)
{
    if (b->n > n_before && b->b[b->n - 1].kind == kind)
        b->b[b->n - 1].separable_g = true;
}

void bsdf_add_disney_specular(bsdf *b, vec3 R, float alpha_x, float alpha_y, fresnel fr)
{
    int n = b->n;
    bsdf_add_microfacet_reflection(b, R, alpha_x, alpha_y, fr);
    mark_separable(b, n, BXDF_MICROFACET_REFLECTION);
}

void bsdf_add_disney_transmission(bsdf *b, vec3 T, float alpha_x, float alpha_y, float eta_a,
                                  float eta_b)
{
    int n = b->n;
    bsdf_add_microfacet_transmission(b, T, alpha_x, alpha_y, eta_a, eta_b);
    mark_separable(b, n, BXDF_MICROFACET_TRANSMISSION);
}

void bsdf_scale_lobes(bsdf *b, int first, vec3 s)
{
    s = v3_is_finite(s) ? v3_max(s, v3s(0.0f)) : v3s(0.0f);
    if (first < 0)
        first = 0;
    int out = first;
    for (int i = first; i < b->n; i++) {
        bxdf x = b->b[i];
        x.scale = v3_mul(x.scale, s);
        if (!v3_is_black(x.scale))
            b->b[out++] = x;
    }
    b->n = out;
    lambert_cache(b);
}

float bsdf_roughness_to_alpha(float roughness)
{
    float r = sl_maxf(roughness, 1e-3f);
    if (!isfinite(r))
        r = 1e-3f;
    float x = logf(r);
    return 1.62142f + 0.819955f * x + 0.1734f * x * x + 0.0171201f * x * x * x +
           0.000640711f * x * x * x * x;
}

/* ---- Evaluation and sampling in world space ---- */

static vec3 sanitize3(vec3 c)
{
    return v3_is_finite(c) ? v3_max(c, v3s(0.0f)) : v3s(0.0f);
}

static bool lobe_matches(const bxdf *x, bool refl)
{
    return refl ? kind_reflects(x->kind) : kind_transmits(x->kind);
}

/* A BSDF of one Lambert lobe (matte): bsdf_f, bsdf_pdf and bsdf_sample_f
 * then skip the lobe loop and its kind tests. Each fast path computes the
 * same expressions in the same order as the general code, so results are
 * bit-identical. */
static bool only_lambert(const bsdf *b)
{
    return b->n == 1 && b->b[0].kind == BXDF_LAMBERT;
}

/* The fast paths' f, computed once per BSDF (it depends on the lobe only)
 * with the general code's expressions: lam_f as bsdf_f's sum over lobes,
 * lam_fs as bsdf_sample_f's clamp. */
static void lambert_cache(bsdf *b)
{
    if (!only_lambert(b))
        return;
    const bxdf *x = &b->b[0];
    vec3 f = v3_add(v3s(0.0f), v3_mul(v3_scale(x->R, SL_INV_PI), x->scale));
    b->lam_f = sanitize3(f);
    b->lam_fs = v3_max(f, v3s(0.0f));
    b->lam_ok = v3_is_finite(b->lam_fs) && !v3_is_black(b->lam_fs);
}

static vec3 lambert_f(const bsdf *b, vec3 wo, vec3 wi)
{
    if (frame_to_local(&b->shading, wo).z == 0.0f)
        return v3s(0.0f);
    if (!(v3_dot(wi, b->ng) * v3_dot(wo, b->ng) > 0.0f))
        return v3s(0.0f);
    return b->lam_f;
}

vec3 bsdf_f(const bsdf *b, vec3 wo, vec3 wi)
{
    if (only_lambert(b))
        return lambert_f(b, wo, wi);
    vec3 lo = frame_to_local(&b->shading, wo), li = frame_to_local(&b->shading, wi);
    if (lo.z == 0.0f)
        return v3s(0.0f);
    bool refl = v3_dot(wi, b->ng) * v3_dot(wo, b->ng) > 0.0f;
    vec3 f = v3s(0.0f);
    for (int i = 0; i < b->n; i++)
        if (!kind_specular(b->b[i].kind) && lobe_matches(&b->b[i], refl))
            f = v3_add(f, lobe_f(&b->b[i], lo, li));
    return sanitize3(f);
}

float bsdf_pdf(const bsdf *b, vec3 wo, vec3 wi)
{
    if (b->n == 0)
        return 0.0f;
    if (only_lambert(b)) {
        float lz = v3_dot(wo, b->shading.n), iz = v3_dot(wi, b->shading.n);
        if (lz == 0.0f)
            return 0.0f;
        float pdf = 0.0f + (lz * iz > 0.0f ? fabsf(iz) * SL_INV_PI : 0.0f);
        return isfinite(pdf) && pdf > 0.0f ? pdf : 0.0f;
    }
    vec3 lo = frame_to_local(&b->shading, wo), li = frame_to_local(&b->shading, wi);
    if (lo.z == 0.0f)
        return 0.0f;
    float pdf = 0.0f;
    for (int i = 0; i < b->n; i++)
        if (!kind_specular(b->b[i].kind))
            pdf += lobe_pdf(&b->b[i], lo, li);
    pdf /= (float)b->n;
    return isfinite(pdf) && pdf > 0.0f ? pdf : 0.0f;
}

/* bsdf_sample_f of a lone Lambert lobe (*out already zeroed). */
static bool lambert_sample(const bsdf *b, vec3 wo, vec2 u, bsdf_sample *out)
{
    float lz = v3_dot(wo, b->shading.n);
    if (lz == 0.0f)
        return false;
    /* The general path's clamp of u to [0, 1) is the disk map's own. */
    vec3 li = sampling_cosine_hemisphere(u);
    if (lz < 0.0f)
        li.z = -li.z;
    float pdf = lz * li.z > 0.0f ? fabsf(li.z) * SL_INV_PI : 0.0f;
    if (!(pdf > 0.0f) || !isfinite(pdf))
        return false;
    vec3 wi = v3_norm(frame_to_world(&b->shading, li));
    float side = v3_dot(wi, b->ng) * v3_dot(wo, b->ng);
    /* f is 0 on the other side (no sample), else the lobe's constant. */
    if (!(side > 0.0f) || !b->lam_ok)
        return false;
    out->wi = wi;
    out->f = b->lam_fs;
    out->pdf = pdf;
    out->eta_scale = 1.0f;
    return true;
}

/* bsdf_sample_f of two or more lobes, or one that is not Lambert (*out
 * already zeroed); kept out of line so that the lone Lambert's path does
 * not carry its register saves and stack frame. */
static __attribute__((noinline)) bool sample_lobes(const bsdf *b, vec3 wo, float u_lobe, vec2 u,
                                                   bsdf_sample *out)
{
    int comp = u_lobe >= 0.0f ? (int)sl_minf(u_lobe * (float)b->n, (float)(b->n - 1)) : 0;
    const bxdf *x = &b->b[comp];
    vec3 lo = frame_to_local(&b->shading, wo);
    if (lo.z == 0.0f)
        return false;
    u.x = sl_clampf(u.x == u.x ? u.x : 0.0f, 0.0f, 0x1.fffffep-1f);
    u.y = sl_clampf(u.y == u.y ? u.y : 0.0f, 0.0f, 0x1.fffffep-1f);
    vec3 li;
    float pdf;
    vec3 f = lobe_sample(x, lo, u, &li, &pdf);
    if (!(pdf > 0.0f) || !isfinite(pdf))
        return false;
    vec3 wi = v3_norm(frame_to_world(&b->shading, li));
    bool specular = kind_specular(x->kind);
    if (!specular) {
        /* The mixture density and the full BSDF value, evaluated at the
         * returned wi as bsdf_pdf and bsdf_f do: near total internal
         * reflection f is so steep that the rounding of the frame change
         * would otherwise show. */
        li = frame_to_local(&b->shading, wi);
        bool refl = v3_dot(wi, b->ng) * v3_dot(wo, b->ng) > 0.0f;
        f = v3s(0.0f);
        for (int i = 0; i < b->n; i++) {
            const bxdf *y = &b->b[i];
            if (kind_specular(y->kind))
                continue;
            if (i != comp)
                pdf += lobe_pdf(y, lo, li);
            if (lobe_matches(y, refl))
                f = v3_add(f, lobe_f(y, lo, li));
        }
    }
    pdf /= (float)b->n;
    f = v3_max(f, v3s(0.0f)); /* negative colours from a scene contribute nothing */
    if (!(pdf > 0.0f) || !isfinite(pdf) || !v3_is_finite(f) || v3_is_black(f))
        return false;
    out->wi = wi;
    out->f = f;
    out->pdf = pdf;
    out->specular = specular;
    out->transmission = v3_dot(wi, b->ng) * v3_dot(wo, b->ng) <= 0.0f;
    out->eta_scale = 1.0f;
    if (specular && lo.z * li.z < 0.0f && x->eta_a > 0.0f && x->eta_b > 0.0f) {
        float ei = lo.z > 0.0f ? x->eta_a : x->eta_b, et = lo.z > 0.0f ? x->eta_b : x->eta_a;
        out->eta_scale = (ei * ei) / (et * et);
    }
    return true;
}

bool bsdf_sample_f(const bsdf *b, vec3 wo, float u_lobe, vec2 u, bsdf_sample *out)
{
    memset(out, 0, sizeof *out);
    if (b->n == 0)
        return false;
    if (only_lambert(b))
        return lambert_sample(b, wo, u, out);
    return sample_lobes(b, wo, u_lobe, u, out);
}

bool bsdf_has_nonspecular(const bsdf *b)
{
    for (int i = 0; i < b->n; i++)
        if (!kind_specular(b->b[i].kind))
            return true;
    return false;
}
