/* materials: pbrt-v3 materials (matte, plastic, glass, mirror, metal, none),
 * created from parameters and turned into a BSDF at a shading point.
 *
 * A material record holds texture indices for its inputs (see scene.h);
 * materials_bsdf evaluates them and adds the lobes pbrt-v3's
 * ComputeScatteringFunctions adds, so renders match pbrt-v3's. */
#ifndef SL_MATERIALS_H
#define SL_MATERIALS_H

#include "bsdf.h"
#include "scene.h"
#include "textures.h"

/* Creates a material of pbrt-v3 type `type` from params into *out, resolving
 * every input through res (not NULL). Parameters and defaults as pbrt-v3:
 *   matte:   Kd 0.5, sigma 0 (degrees; 0: Lambert, else Oren-Nayar)
 *   plastic: Kd 0.25, Ks 0.25, roughness 0.1, remaproughness true
 *   glass:   Kr 1, Kt 1, eta (or its older name "index") 1.5, uroughness 0,
 *            vroughness 0, remaproughness true (both roughnesses 0: smooth
 *            Fresnel-specular glass, else microfacet reflection + transmission)
 *   mirror:  Kr 0.9
 *   metal:   eta, k copper, roughness 0.01, uroughness/vroughness (override
 *            roughness when given), remaproughness true
 *   none or "": MAT_NONE (no surface; rays pass through)
 * Unsupported types (uber, substrate, disney, translucent, mix, subsurface,
 * kdsubsurface, fourier, hair, anything else) give a warning at loc naming the
 * type and the substitute: a matte of the type's main colour parameter (the
 * first of "Kd", "color", "reflectance" present) else grey 0.5; their other
 * parameters are not reported one by one. "bumpmap": warning, ignored. Unused
 * parameters of supported types are reported with
 * params_report_unused(params, "Material \"type\""). Returns SL_ERROR only
 * when the resolver failed (already reported). type NULL counts as "". */
sl_status materials_create(const char *type, param_list *params, src_loc loc,
                           const texture_resolver *res, material *out);

/* The surface point being shaded: ng, ns unit and on the same side; dpdu the
 * surface tangent along u (any length; zero gives an arbitrary frame). */
typedef struct surface_ctx {
    vec3 p, ng, ns, dpdu;
    vec2 uv;
    vec3 dpdv; /* tangent along v (bump mapping) */
    float footprint; /* world-space width of the pixel's ray cone here (texture filtering) */
} surface_ctx;

/* Initialises b at sc and adds material m's lobes (colours clamped to >= 0,
 * as pbrt-v3). Returns false for MAT_NONE or an invalid index (the surface
 * does not scatter; rays pass through); b is then initialised with no lobes.
 * A material whose colours are black returns true with no lobes (a black
 * surface). Thread-safe (reads s only). */
bool materials_bsdf(const scene *s, int m, const surface_ctx *sc, bsdf *b);

/* True if every lobe m can produce is perfectly specular (mirror; glass whose
 * roughnesses are constant 0), so the integrator may skip light sampling.
 * Conservative: false where it cannot be decided without a shading point
 * (e.g. roughness given by a varying texture); false for MAT_NONE. */
bool materials_is_specular(const scene *s, int m);

#endif
