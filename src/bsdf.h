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

#include "vecmath.h"

typedef enum fresnel_kind { FRESNEL_ONE, FRESNEL_DIELECTRIC, FRESNEL_CONDUCTOR } fresnel_kind;

/* Dielectric: eta_i is the index outside (the side the normal points to),
 * eta_t inside. Conductor: eta_i outside, eta + i k the metal's complex index
 * per RGB channel. FRESNEL_ONE reflects everything (a perfect mirror). */
typedef struct fresnel {
    fresnel_kind kind;
    float eta_i, eta_t;
    vec3 eta, k;
} fresnel;

fresnel bsdf_fresnel_dielectric(float eta_i, float eta_t);
fresnel bsdf_fresnel_conductor(float eta_i, vec3 eta, vec3 k);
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
    BXDF_LAMBERT_TRANSMISSION
} bxdf_kind;

/* One lobe. R/T: reflection/transmission colour; alpha_x/y: Trowbridge-Reitz
 * roughness along the frame's s and t axes; A, B: Oren-Nayar terms; eta_a:
 * index outside (+z side), eta_b inside; fr: the Fresnel term of reflective
 * lobes (dielectric eta_a/eta_b for transmissive ones). Filled by the
 * bsdf_add_* functions; fields a lobe does not use are zero. */
typedef struct bxdf {
    bxdf_kind kind;
    vec3 R, T;
    float alpha_x, alpha_y;
    float A, B;
    float eta_a, eta_b;
    fresnel fr;
} bxdf;

#define BSDF_MAX_BXDFS 8

typedef struct bsdf {
    frame shading;
    vec3 ng;
    int n;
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
 * G and visible-normal sampling. Alphas are used as given (no remapping, see
 * bsdf_roughness_to_alpha); negative or non-finite alphas count as 0. If both
 * alphas are below 1e-3 the surface is effectively smooth and the matching
 * specular lobe is added instead; otherwise each alpha is raised to at least
 * 1e-4 so that D stays finite. Microfacet transmission with eta_a == eta_b
 * (index-matched: light goes straight through) also becomes specular. */
void bsdf_add_microfacet_reflection(bsdf *b, vec3 R, float alpha_x, float alpha_y, fresnel fr);
void bsdf_add_microfacet_transmission(bsdf *b, vec3 T, float alpha_x, float alpha_y, float eta_a,
                                      float eta_b);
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
