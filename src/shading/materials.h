/* materials: pbrt-v3 materials (matte, plastic, glass, mirror, metal, uber,
 * substrate, translucent, disney, mix, none; kdsubsurface and subsurface
 * approximated), with bump mapping, created from parameters and turned into
 * a BSDF at a shading point.
 *
 * A material record holds texture indices for its inputs (see scene.h);
 * materials_bsdf evaluates them and adds the lobes pbrt-v3's
 * ComputeScatteringFunctions adds, so renders match pbrt-v3's. */
#ifndef SL_MATERIALS_H
#define SL_MATERIALS_H

#include "shading/bsdf.h"
#include "scene/scene.h"
#include "shading/surface.h"
#include "shading/textures.h"

/* How materials_create_ex finds the materials a "mix" names: the index in
 * scene.materials of named material `name`, or -1 if there is none (not
 * reported: materials_create_ex reports it). */
typedef struct material_resolver {
    void *user;
    int (*named_material)(void *user, const char *name);
} material_resolver;

/* Creates a material of pbrt-v3 type `type` from params into *out, resolving
 * every input through res (not NULL) and the named materials of "mix"
 * through mres (NULL: mix is replaced by a grey matte with a warning).
 * Parameters and defaults as pbrt-v3:
 *   matte:   Kd 0.5, sigma 0 (degrees; 0: Lambert, else Oren-Nayar)
 *   plastic: Kd 0.25, Ks 0.25, roughness 0.1, remaproughness true
 *   glass:   Kr 1, Kt 1, eta (or its older name "index") 1.5, uroughness 0,
 *            vroughness 0, remaproughness true (both roughnesses 0: smooth
 *            Fresnel-specular glass, else microfacet reflection + transmission)
 *   mirror:  Kr 0.9
 *   metal:   eta, k copper, roughness 0.01, uroughness/vroughness (override
 *            roughness when given), remaproughness true
 *   uber:    Kd 0.25, Ks 0.25, Kr 0, Kt 0, roughness 0.1, uroughness and
 *            vroughness (override when given), eta (or "index") 1.5, opacity 1,
 *            remaproughness true
 *   substrate: Kd 0.5, Ks 0.5, uroughness 0.1, vroughness 0.1, remaproughness
 *   translucent: Kd 0.25, Ks 0.25, reflect 0.5, transmit 0.5, roughness 0.1,
 *            remaproughness (index 1.5 fixed, as pbrt-v3)
 *   disney:  color 0.5, metallic 0, eta 1.5, roughness 0.5, speculartint 0,
 *            anisotropic 0, sheen 0, sheentint 0.5, clearcoat 0,
 *            clearcoatgloss 1, spectrans 0, thin false, flatness 0,
 *            difftrans 1; a non-black scatterdistance gives a warning (no
 *            subsurface scattering: the diffuse lobe is kept)
 *   mix:     "string namedmaterial1", "namedmaterial2", amount (colour) 0.5;
 *            as pbrt-v3's code (not its documentation): namedmaterial1's
 *            lobes weigh amount, namedmaterial2's 1 - amount. An undefined
 *            name is an error at the parameter.
 *   kdsubsurface (Kd 0.5, mfp, eta 1.33, scale, Kr 1, Kt 1, uroughness 0,
 *   vroughness 0, remaproughness) and subsurface (sigma_a, sigma_s skin
 *   defaults, scale, eta 1.33, g 0, name: warning, Kr, Kt, uroughness,
 *   vroughness, remaproughness): warning; approximated by the dielectric
 *   boundary's reflection plus a Fresnel-weighted diffuse lobe (see
 *   bsdf_add_fresnel_diffuse) of reflectance Kt * Kd, resp. Kt * the
 *   dipole's total diffuse reflectance of the reduced albedo (Jensen et al.
 *   2001); light transport under the surface is not simulated.
 *   none or "": MAT_NONE (no surface; rays pass through)
 * Every type but none and mix takes a float texture "bumpmap" (pbrt-v3's
 * Material::Bump, see materials_bsdf). fourier, hair and unknown types (and
 * pbrt-v4 names) give a warning at loc naming the type and the substitute: a
 * matte of the type's main colour parameter (the first of "Kd", "color",
 * "reflectance" present) else grey 0.5 (hair: a dark brown); their other
 * parameters are not reported one by one. Unused parameters of supported
 * types are reported with params_report_unused(params, "Material \"type\"").
 * Returns SL_ERROR only when a resolver failed (already reported) or a mix
 * names an undefined material. type NULL counts as "". */
sl_status materials_create_ex(const char *type, param_list *params, src_loc loc,
                              const texture_resolver *res, const material_resolver *mres,
                              material *out);
/* materials_create_ex without named materials (mix falls back to a matte). */
sl_status materials_create(const char *type, param_list *params, src_loc loc,
                           const texture_resolver *res, material *out);

/* The surface point being shaded: ng, ns unit and on the same side; dpdu the
 * surface tangent along u (any length; zero gives an arbitrary frame). */
typedef struct surface_ctx {
    vec3 p, ng, ns, dpdu;
    vec2 uv;
    vec3 dpdv;       /* tangent along v (bump mapping) */
    float footprint; /* world-space width of the pixel's ray cone here (texture filtering) */
} surface_ctx;

/* Initialises b at sc and adds material m's lobes (colours clamped to >= 0,
 * as pbrt-v3). A bump map displaces the surface along ns by d(u, v); the
 * shading normal becomes normalize(cross(dpdu', dpdv')) with dpdu' = the part
 * of dpdu tangent to ns + (d(u + du, v) - d(u, v)) / du * ns (likewise v),
 * turned to ns's side; du = half the footprint in u (footprint / |dpdu| / 2),
 * or 0.0005 without a footprint (pbrt-v3's Material::Bump, without the
 * d * dn/du term: surfaces carry no normal derivatives). A mix takes the
 * shading frame (bump) of namedmaterial1 (recursively) for all its lobes.
 * Returns false for MAT_NONE or an invalid index (the surface does not
 * scatter; rays pass through); b is then initialised with no lobes.
 * A material whose colours are black returns true with no lobes (a black
 * surface). Thread-safe (reads s only). */
bool materials_bsdf(const scene *s, int m, const surface_ctx *sc, bsdf *b);
/* materials_bsdf for the hit sf of material sf->material, with the ray
 * cone's footprint there: the same BSDF, and a surface_ctx is built only for
 * materials that read more than the frame (the integrator's hot path: a
 * copy of the context at every vertex was 1% of a matte render). */
bool materials_bsdf_at(const scene *s, const surface *sf, float footprint, bsdf *b);

/* False if materials_bsdf for m reads neither sc->uv nor sc->dpdv (its
 * inputs are constants and it has no bump map), so the surface need not
 * compute them. Conservative: true for kinds it does not inspect. */
bool materials_reads_uv(const scene *s, int m);

/* True if every lobe m can produce is perfectly specular (mirror; glass whose
 * roughnesses are constant 0), so the integrator may skip light sampling.
 * Conservative: false where it cannot be decided without a shading point
 * (e.g. roughness given by a varying texture); false for MAT_NONE. */
bool materials_is_specular(const scene *s, int m);

#endif
