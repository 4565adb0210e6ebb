/* bsdf: the reflection and transmission lobes of pbrt-v3 (chapters 8 and 14)
 * combined into a BSDF at a shading point.
 *
 * Only camera paths are traced (pbrt's TransportMode::Radiance): refraction
 * from index eta_i into eta_t scales radiance by (eta_i / eta_t)^2, which the
 * transmissive lobes include in f. All colours are linear RGB. Lobes work in a
 * local shading frame (z = shading normal); the bsdf_* functions take world
 * directions. Nothing here allocates; a bsdf is a plain value. */
#ifndef SL_BSDF_H
#define SL_BSDF_H

#include <stdbool.h>

#include "base/vecmath.h"

typedef enum fresnel_kind {
    FRESNEL_ONE,
    FRESNEL_DIELECTRIC,
    FRESNEL_CONDUCTOR,
    FRESNEL_DISNEY
} fresnel_kind;

/* Dielectric: eta_i is the index outside (the side the normal points to),
 * eta_t inside. Conductor: eta_i outside, eta + i k the metal's complex index
 * per RGB channel. FRESNEL_ONE reflects everything (a perfect mirror).
 * Disney (pbrt-v3 DisneyFresnel): lerp(metallic, FrDielectric(cos, 1, eta_t),
 * Schlick(r0, |cos|)). */
typedef struct fresnel {
    fresnel_kind kind;
    float eta_i, eta_t;
    vec3 eta, k;
    vec3 r0;
    float metallic;
} fresnel;

fresnel bsdf_fresnel_dielectric(float eta_i, float eta_t);
fresnel bsdf_fresnel_conductor(float eta_i, vec3 eta, vec3 k);
fresnel bsdf_fresnel_disney(vec3 r0, float metallic, float eta);
/* Schlick's (1 - cos)^5, cos clamped to [0, 1]. */
float bsdf_schlick_weight(float cos_theta);
/* Unpolarised Fresnel reflectance of a dielectric interface (pbrt's
 * FrDielectric). cos_theta_i > 0: light on the eta_i side; < 0: on the eta_t
 * side (the indices are swapped). Returns 1 under total internal reflection. */
float bsdf_fr_dielectric(float cos_theta_i, float eta_i, float eta_t);
/* Fresnel reflectance of a conductor (pbrt's FrConductor); uses |cos_theta_i|. */
vec3 bsdf_fr_conductor(float cos_theta_i, vec3 eta_i, vec3 eta, vec3 k);

typedef enum bxdf_kind {
    BXDF_LAMBERT,
    BXDF_OREN_NAYAR,
    BXDF_SPECULAR_REFLECTION,
    BXDF_SPECULAR_TRANSMISSION,
    BXDF_FRESNEL_SPECULAR,
    BXDF_MICROFACET_REFLECTION,
    BXDF_MICROFACET_TRANSMISSION,
    BXDF_LAMBERT_TRANSMISSION,
    BXDF_FRESNEL_BLEND,   /* Ashikhmin-Shirley (pbrt's FresnelBlend): R diffuse, T specular */
    BXDF_FRESNEL_DIFFUSE, /* subsurface stand-in: R (1 - F(wo)) (1 - F(wi)) / (c pi) */
    BXDF_DISNEY_DIFFUSE,
    BXDF_DISNEY_FAKE_SS,
    BXDF_DISNEY_RETRO,
    BXDF_DISNEY_SHEEN,
    BXDF_DISNEY_CLEARCOAT /* GTR1 with alpha_x, weight in R */
} bxdf_kind;

/* One lobe. R/T: reflection/transmission colour; alpha_x/y: Trowbridge-Reitz
 * roughness along the frame's s and t axes; A, B: Oren-Nayar terms; eta_a:
 * index outside (+z side), eta_b inside; fr: the Fresnel term of reflective
 * lobes (dielectric eta_a/eta_b for transmissive ones); rough: Disney
 * roughness (fake subsurface, retro-reflection); separable_g: Disney's
 * G1(wo) G1(wi) instead of the height-uncorrelated G; scale: a weight on f
 * (pbrt's ScaledBxDF, for mix materials), 1 unless bsdf_scale_lobes changed
 * it. Filled by the bsdf_add_* functions; fields a lobe does not use are zero.
 * Every lobe's f is linear in scale and its sampling does not depend on it. */
typedef struct bxdf {
    bxdf_kind kind;
    vec3 R, T;
    float alpha_x, alpha_y;
    float A, B;
    float eta_a, eta_b;
    float rough;
    bool separable_g;
    vec3 scale;
    fresnel fr;
} bxdf;

/* A thin Disney material has 8 lobes; a mix of two such has 16. */
#define BSDF_MAX_BXDFS 16

typedef struct bsdf {
    frame shading;
    vec3 ng;
    int n;
    /* A lone Lambert lobe's constant f, set where that lobe is added or
     * scaled: as bsdf_f returns it (lam_f) and as bsdf_sample_f does (lam_fs,
     * usable if lam_ok). Read only while the BSDF is that one lobe. */
    vec3 lam_f, lam_fs;
    bool lam_ok;
    bxdf b[BSDF_MAX_BXDFS];
} bsdf;

/* ns: unit shading normal; dpdu: a tangent (any length, may be zero or
 * parallel to ns: then an arbitrary frame is built); ng: unit geometric normal
 * on the same side as ns. Starts with no lobes (f = 0, no sample). */
void bsdf_init(bsdf *b, vec3 ns, vec3 dpdu, vec3 ng);

/* Each add ignores the lobe if its colour is black (for Fresnel specular: both
 * colours), if an index of refraction is not finite and positive, and once
 * BSDF_MAX_BXDFS lobes are present. */
void bsdf_add_lambert(bsdf *b, vec3 R);
void bsdf_add_lambert_transmission(bsdf *b, vec3 T);
/* sigma_deg: standard deviation of the facet angle in degrees (pbrt's
 * OrenNayar); sigma 0 (or not finite) adds a Lambert lobe instead. */
void bsdf_add_oren_nayar(bsdf *b, vec3 R, float sigma_deg);
void bsdf_add_specular_reflection(bsdf *b, vec3 R, fresnel fr);
/* eta_a outside (+z side of the shading normal), eta_b inside. */
void bsdf_add_specular_transmission(bsdf *b, vec3 T, float eta_a, float eta_b);
/* Smooth glass: one lobe choosing reflection (probability F) or refraction. */
void bsdf_add_fresnel_specular(bsdf *b, vec3 R, vec3 T, float eta_a, float eta_b);
/* Trowbridge-Reitz (GGX) microfacet lobes with the Smith height-uncorrelated
 * G and visible-normal sampling (same density as pbrt-v3 with
 * sampleVisibleArea). alpha_x is the roughness along dpdu (the frame's s),
 * alpha_y along t. Alphas are used as given (no remapping, see
 * bsdf_roughness_to_alpha); negative or non-finite alphas count as 0. If both
 * alphas are below 1e-3 the surface is effectively smooth and the matching
 * specular lobe is added instead; otherwise each alpha is raised to at least
 * 1e-4 so that D stays finite. The Fresnel term of reflection sees total
 * internal reflection when wo is below the surface (pbrt-v3's Faceforward).
 * Transmission uses the generalised half vector and the radiance scaling of
 * pbrt-v3, but rejects facets that face away from wo or wi (pbrt-v4's test;
 * pbrt-v3's weaker test gives such pairs a value that sampling never
 * produces and that is not reciprocal). eta_a == eta_b (index-matched: light
 * goes straight through) adds a specular transmission instead. */
void bsdf_add_microfacet_reflection(bsdf *b, vec3 R, float alpha_x, float alpha_y, fresnel fr);
void bsdf_add_microfacet_transmission(bsdf *b, vec3 T, float alpha_x, float alpha_y, float eta_a,
                                      float eta_b);
/* pbrt-v3 FresnelBlend (Ashikhmin-Shirley): diffuse Rd under a glossy coat of
 * normal-incidence reflectance Rs (Schlick), Trowbridge-Reitz alphas (clamped
 * to at least 1e-4; never made specular). Sampling: half cosine, half visible
 * normals. Ignored if both colours are black. */
void bsdf_add_fresnel_blend(bsdf *b, vec3 Rd, vec3 Rs, float alpha_x, float alpha_y);
/* The diffuse lobe standing in for subsurface scattering under a smooth
 * dielectric boundary of index eta (outside 1): f = R (1 - Fr(cos_o))
 * (1 - Fr(cos_i)) / (c pi), with c = bsdf_fresnel_diffuse_norm(eta), so that
 * its albedo is R (1 - Fr(cos_o)) and, with the boundary's specular
 * reflection, the total is Fr + (1 - Fr) R <= 1 (pbrt-v3's SeparableBSSRDF
 * directional terms, collapsed to one point). Cosine sampling. */
void bsdf_add_fresnel_diffuse(bsdf *b, vec3 R, float eta, float norm);
/* c = 2 * integral over mu in [0, 1] of (1 - Fr(mu; 1, eta)) mu (numerical). */
float bsdf_fresnel_diffuse_norm(float eta);

/* pbrt-v3 DisneyMaterial lobes (Burley 2012/2015). All reflect only and are
 * cosine-sampled except the clearcoat (GTR1 half-vector sampling with the
 * same alpha as its D, which pbrt-v3 gets wrong: its f is kept, so images
 * match in expectation). */
void bsdf_add_disney_diffuse(bsdf *b, vec3 R);
void bsdf_add_disney_fake_ss(bsdf *b, vec3 R, float roughness);
void bsdf_add_disney_retro(bsdf *b, vec3 R, float roughness);
void bsdf_add_disney_sheen(bsdf *b, vec3 R);
/* weight: the clearcoat parameter; gloss in [0, 1] (alpha = lerp(gloss, 0.1, 0.001)). */
void bsdf_add_disney_clearcoat(bsdf *b, float weight, float gloss);
/* Microfacet reflection / transmission with Disney's separable G (pbrt-v3's
 * DisneyMicrofacetDistribution); otherwise as the plain ones. */
void bsdf_add_disney_specular(bsdf *b, vec3 R, float alpha_x, float alpha_y, fresnel fr);
void bsdf_add_disney_transmission(bsdf *b, vec3 T, float alpha_x, float alpha_y, float eta_a,
                                  float eta_b);

/* Multiplies the scale of lobes first..n-1 by s (negative or non-finite
 * components count as 0) and drops those whose scale becomes black. */
void bsdf_scale_lobes(bsdf *b, int first, vec3 s);

/* pbrt-v3 TrowbridgeReitzDistribution::RoughnessToAlpha (roughness clamped to
 * at least 1e-3). */
float bsdf_roughness_to_alpha(float roughness);

/* wi: unit world direction away from the surface; f: the BSDF value (without
 * the cosine); pdf: solid-angle density of wi (for a specular pick: the
 * discrete probability of that pick, so f |cos| / pdf is the path weight);
 * specular: the picked lobe is a delta; transmission: wi and wo lie on
 * opposite sides of the geometric normal. */
typedef struct bsdf_sample {
    vec3 wi;
    vec3 f;
    float pdf;
    bool specular;
    bool transmission;
    /* The radiance factor (eta_wo / eta_wi)^2 that f holds for a specular
     * refraction (1 otherwise): light tracing divides it out. */
    float eta_scale;
} bsdf_sample;

/* wo, wi: unit world directions pointing away from the surface. Whether the
 * pair is a reflection or a transmission is decided with the geometric
 * normal, as pbrt-v3; only the matching lobes contribute. Specular lobes
 * contribute nothing. Always finite and >= 0; 0 if wo is perpendicular to the
 * shading normal. */
vec3 bsdf_f(const bsdf *b, vec3 wo, vec3 wi);
/* Density with which bsdf_sample_f produces wi through a non-specular lobe:
 * the mean of the non-specular lobes' densities over all n lobes. */
float bsdf_pdf(const bsdf *b, vec3 wo, vec3 wi);
/* Picks lobe floor(u_lobe * n), then samples its direction with u. For a
 * non-specular pick, out->f equals bsdf_f and out->pdf bsdf_pdf at the sampled
 * wi (sums/averages over all non-specular lobes, as pbrt-v3's BSDF::Sample_f).
 * For a specular pick, out->f is the lobe's delta weight divided by |cos| and
 * out->pdf the lobe's choice probability divided by n. Returns false (and a
 * zeroed *out) if there is no sample: pdf 0, f black or anything non-finite. */
bool bsdf_sample_f(const bsdf *b, vec3 wo, float u_lobe, vec2 u, bsdf_sample *out);
/* False if every lobe is specular (or there are none): next-event estimation
 * is pointless then. */
bool bsdf_has_nonspecular(const bsdf *b);

#endif
