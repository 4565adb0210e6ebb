#include "shading/materials.h"

#include <stdio.h>
#include <string.h>

/* pbrt-v3's default metal is copper: the measured spectra CopperN and CopperK
 * (pbrt-v3 src/materials/metal.cpp, 56 samples 298.8-885.6 nm) converted once
 * to linear sRGB as pbrt-v3's RGBSpectrum::FromSampled does (integrated
 * against the CIE 1931 tables with the constant spectrum 1 giving Y = 1, then
 * XYZ to sRGB). Recomputing with the Wyman-Sloan-Shirley fit of the matching
 * functions gives eta (0.2037, 0.9220, 1.1017) and k (3.884, 2.463, 2.140),
 * within 1% of these. */
#define COPPER_ETA v3(0.200438f, 0.924033f, 1.10221f)
#define COPPER_K v3(3.91295f, 2.45285f, 2.14219f)

/* pbrt-v3's PlasticMaterial builds its Fresnel term as FresnelDielectric(1.5, 1)
 * (the book says (1, 1.5)); the source was kept so that existing renders do
 * not change (pbrt-v3 issue #210). We follow the source, so plastic renders
 * match pbrt-v3's, including its strong highlights at grazing angles. */
#define PLASTIC_ETA_I 1.5f
#define PLASTIC_ETA_T 1.0f

static void init_material(material *m, material_kind kind, src_loc loc)
{
    memset(m, 0, sizeof *m);
    m->kind = kind;
    m->loc = loc;
    m->Kd = m->Ks = m->Kr = m->Kt = m->sigma = m->roughness = -1;
    m->uroughness = m->vroughness = m->eta = m->k = -1;
    m->bump = m->opacity = -1;
    m->metallic = m->speculartint = m->anisotropic = m->sheen = m->sheentint = -1;
    m->clearcoat = m->clearcoatgloss = m->spectrans = m->flatness = m->difftrans = -1;
    m->mix1 = m->mix2 = m->amount = -1;
    m->sigma_a = m->sigma_s = -1;
    m->remap_roughness = true;
}

/* Resolves one input; false after the resolver reported an error. */
static bool input(const texture_resolver *res, param_list *params, const char *name, vec3 def,
                  bool is_float, int *out)
{
    *out = res->input(res->user, params, name, def, is_float);
    return *out >= 0;
}

static bool input_f(const texture_resolver *res, param_list *params, const char *name, float def,
                    int *out)
{
    return input(res, params, name, v3s(def), true, out);
}

static bool input_c(const texture_resolver *res, param_list *params, const char *name, vec3 def,
                    int *out)
{
    return input(res, params, name, def, false, out);
}

/* An input resolved only when given (else *out stays -1). */
static bool input_f_opt(const texture_resolver *res, param_list *params, const char *name, int *out)
{
    *out = -1;
    return !params_find(params, name) || input_f(res, params, name, 0.0f, out);
}

/* Table of inputs: name, default, float?, where it goes. */
typedef struct input_spec {
    const char *name;
    float def;
    bool is_float;
    int *out;
} input_spec;

static bool inputs(const texture_resolver *res, param_list *params, const input_spec *in, size_t n)
{
    for (size_t i = 0; i < n; i++)
        if (!input(res, params, in[i].name, v3s(in[i].def), in[i].is_float, in[i].out))
            return false;
    return true;
}

#define INPUTS(res, params, ...)                                                                   \
    inputs(res, params, (const input_spec[]){__VA_ARGS__},                                         \
           sizeof((const input_spec[]){__VA_ARGS__}) / sizeof(input_spec))

/* pbrt-v3 materials (and pbrt-v4 spellings of them) that are not implemented;
 * they render as a matte of their main colour. */
static const char *const unsupported_types[] = {
    "fourier",  "hair", "coateddiffuse", "coatedconductor", "thindielectric", "diffusetransmission",
    "measured",
};

static sl_status substitute(const char *type, param_list *params, src_loc loc,
                            const texture_resolver *res, const char *why, material *out)
{
    static const char *const colour_names[] = {"Kd", "color", "reflectance"};
    const char *found = NULL;
    for (size_t i = 0; i < sizeof colour_names / sizeof colour_names[0] && !found; i++)
        if (params_find(params, colour_names[i]))
            found = colour_names[i];

    bool known = false;
    for (size_t i = 0; i < sizeof unsupported_types / sizeof unsupported_types[0]; i++)
        if (strcmp(type, unsupported_types[i]) == 0)
            known = true;
    const char *what = why ? why : known ? "is not supported" : "is unknown";
    /* Hair without a colour: pbrt-v3's default eumelanin 1.3 is a dark brown. */
    bool hair = strcmp(type, "hair") == 0;
    vec3 def = hair ? v3(0.25f, 0.15f, 0.08f) : v3s(0.5f);
    if (found)
        error_warn_at(loc, "material type \"%s\" %s; using a matte material with its \"%s\"", type,
                      what, found);
    else
        error_warn_at(loc, "material type \"%s\" %s; using a %s matte material", type, what,
                      hair ? "dark brown" : "grey (0.5)");

    /* sigma stays -1, which evaluates to 0: a Lambertian surface. The type's
     * other parameters are not reported: the warning above covers them. */
    init_material(out, MAT_MATTE, loc);
    return input_c(res, params, found ? found : "Kd", def, &out->Kd) ? SL_OK : SL_ERROR;
}

/* pbrt-v3 accepts "eta" and its older name "index"; with both, "index" is unused. */
static const char *eta_name(param_list *params)
{
    return params_find(params, "eta") ? "eta" : "index";
}

static sl_status create_mix(param_list *params, src_loc loc, const texture_resolver *res,
                            const material_resolver *mres, material *out)
{
    if (!mres || !mres->named_material) {
        sl_status st = substitute("mix", params, loc, res,
                                  "needs named materials the builder did "
                                  "not provide",
                                  out);
        return st;
    }
    init_material(out, MAT_MIX, loc);
    static const char *const names[2] = {"namedmaterial1", "namedmaterial2"};
    int *slots[2] = {&out->mix1, &out->mix2};
    for (int i = 0; i < 2; i++) {
        param *p = params_find(params, names[i]);
        const char *name = params_get_string(params, names[i], NULL);
        if (!name)
            return error_at(p ? p->loc : loc, "Material \"mix\" needs \"string %s\"", names[i]);
        *slots[i] = mres->named_material(mres->user, name);
        if (*slots[i] < 0)
            return error_at(p ? p->loc : loc, "no material named \"%s\"", name);
    }
    return input_c(res, params, "amount", v3s(0.5f), &out->amount) ? SL_OK : SL_ERROR;
}

/* Jensen et al. 2001: total diffuse reflectance of a semi-infinite medium of
 * reduced albedo a under a boundary of index eta (classical dipole). */
static float dipole_rd(float a, float eta)
{
    a = sl_clampf(a == a ? a : 0.0f, 0.0f, 1.0f);
    float fdr = -1.440f / (eta * eta) + 0.710f / eta + 0.668f + 0.0636f * eta;
    float A = (1.0f + fdr) / (1.0f - fdr);
    float s = sqrtf(3.0f * (1.0f - a));
    return 0.5f * a * (1.0f + expf(-4.0f / 3.0f * A * s)) * expf(-s);
}

static sl_status create_subsurface(const char *type, param_list *params, src_loc loc,
                                   const texture_resolver *res, material *out)
{
    bool kd = strcmp(type, "kdsubsurface") == 0;
    init_material(out, kd ? MAT_KDSUBSURFACE : MAT_SUBSURFACE, loc);
    error_warn_at(loc,
                  "subsurface scattering is not supported; Material \"%s\" is approximated by "
                  "its dielectric boundary over a diffuse surface of the same reflectance",
                  type);
    out->sss_eta = params_get_float(params, "eta", 1.33f);
    if (!(out->sss_eta > 0.0f) || !isfinite(out->sss_eta))
        out->sss_eta = 1.33f;
    out->sss_norm = bsdf_fresnel_diffuse_norm(out->sss_eta);
    /* The profile's scale ("mfp", "scale") does not change the reflectance. */
    params_find(params, "scale");
    if (kd) {
        params_find(params, "mfp");
        if (!input_c(res, params, "Kd", v3s(0.5f), &out->Kd))
            return SL_ERROR;
    } else {
        param *np = params_find(params, "name");
        const char *name = params_get_string(params, "name", NULL);
        if (name && *name)
            error_warn_at(np->loc,
                          "measured scattering data \"%s\" is not available; using "
                          "the default sigma_a, sigma_s",
                          name);
        out->g = sl_clampf(params_get_float(params, "g", 0.0f), -0.99f, 0.99f);
        if (!input_c(res, params, "sigma_a", v3(0.0011f, 0.0024f, 0.014f), &out->sigma_a) ||
            !input_c(res, params, "sigma_s", v3(2.55f, 3.21f, 3.77f), &out->sigma_s))
            return SL_ERROR;
    }
    if (!INPUTS(res, params, {"Kr", 1.0f, false, &out->Kr}, {"Kt", 1.0f, false, &out->Kt},
                {"uroughness", 0.0f, true, &out->uroughness},
                {"vroughness", 0.0f, true, &out->vroughness}))
        return SL_ERROR;
    out->remap_roughness = params_get_bool(params, "remaproughness", true);
    return SL_OK;
}

static sl_status create_disney(param_list *params, src_loc loc, const texture_resolver *res,
                               material *out)
{
    init_material(out, MAT_DISNEY, loc);
    if (!INPUTS(
            res, params, {"metallic", 0.0f, true, &out->metallic}, {"eta", 1.5f, true, &out->eta},
            {"roughness", 0.5f, true, &out->roughness},
            {"speculartint", 0.0f, true, &out->speculartint},
            {"anisotropic", 0.0f, true, &out->anisotropic}, {"sheen", 0.0f, true, &out->sheen},
            {"sheentint", 0.5f, true, &out->sheentint}, {"clearcoat", 0.0f, true, &out->clearcoat},
            {"clearcoatgloss", 1.0f, true, &out->clearcoatgloss},
            {"spectrans", 0.0f, true, &out->spectrans}, {"flatness", 0.0f, true, &out->flatness},
            {"difftrans", 1.0f, true, &out->difftrans}) ||
        !input_c(res, params, "color", v3s(0.5f), &out->Kd))
        return SL_ERROR;
    out->thin = params_get_bool(params, "thin", false);
    param *sd = params_find(params, "scatterdistance");
    if (sd) {
        vec3 v = params_get_rgb(params, "scatterdistance", v3s(0.0f));
        if (sd->type == PARAM_TEXTURE || !v3_is_black(v))
            error_warn_at(sd->loc, "subsurface scattering is not supported; \"scatterdistance\" "
                                   "of Material \"disney\" ignored (the diffuse lobe is kept)");
    }
    return SL_OK;
}

/* Longer than 100 lines: one case per pbrt-v3 material type, each a few
 * parameter reads with pbrt's defaults; the types with more logic (disney,
 * subsurface, mix) already have their own functions. */
sl_status materials_create_ex(const char *type, param_list *params, src_loc loc,
                              const texture_resolver *res, const material_resolver *mres,
                              material *out)
{
    if (!type)
        type = "";
    bool bumpable = true;
    /* "interface" is pbrt-v4's spelling of "none". */
    if (type[0] == '\0' || strcmp(type, "none") == 0 || strcmp(type, "interface") == 0) {
        init_material(out, MAT_NONE, loc);
        bumpable = false;
    } else if (strcmp(type, "matte") == 0) {
        init_material(out, MAT_MATTE, loc);
        if (!input_c(res, params, "Kd", v3s(0.5f), &out->Kd) ||
            !input_f(res, params, "sigma", 0.0f, &out->sigma))
            return SL_ERROR;
    } else if (strcmp(type, "plastic") == 0) {
        init_material(out, MAT_PLASTIC, loc);
        if (!input_c(res, params, "Kd", v3s(0.25f), &out->Kd) ||
            !input_c(res, params, "Ks", v3s(0.25f), &out->Ks) ||
            !input_f(res, params, "roughness", 0.1f, &out->roughness))
            return SL_ERROR;
        out->remap_roughness = params_get_bool(params, "remaproughness", true);
    } else if (strcmp(type, "glass") == 0) {
        init_material(out, MAT_GLASS, loc);
        if (!input_c(res, params, "Kr", v3s(1.0f), &out->Kr) ||
            !input_c(res, params, "Kt", v3s(1.0f), &out->Kt) ||
            !input_f(res, params, eta_name(params), 1.5f, &out->eta) ||
            !input_f(res, params, "uroughness", 0.0f, &out->uroughness) ||
            !input_f(res, params, "vroughness", 0.0f, &out->vroughness))
            return SL_ERROR;
        out->remap_roughness = params_get_bool(params, "remaproughness", true);
    } else if (strcmp(type, "diffuse") == 0) {
        /* pbrt-v4's names for pbrt-v3 materials: the same models. */
        init_material(out, MAT_MATTE, loc);
        if (!input_c(res, params, "reflectance", v3s(0.5f), &out->Kd) ||
            !input_f(res, params, "sigma", 0.0f, &out->sigma))
            return SL_ERROR;
    } else if (strcmp(type, "dielectric") == 0) {
        init_material(out, MAT_GLASS, loc);
        float rough = params_get_float(params, "roughness", 0.0f);
        if (!input_c(res, params, "Kr", v3s(1.0f), &out->Kr) ||
            !input_c(res, params, "Kt", v3s(1.0f), &out->Kt) ||
            !input_f(res, params, eta_name(params), 1.5f, &out->eta) ||
            !input_f(res, params, "uroughness", rough, &out->uroughness) ||
            !input_f(res, params, "vroughness", rough, &out->vroughness))
            return SL_ERROR;
        out->remap_roughness = params_get_bool(params, "remaproughness", true);
    } else if (strcmp(type, "conductor") == 0) {
        init_material(out, MAT_METAL, loc);
        if (!input_c(res, params, "eta", COPPER_ETA, &out->eta) ||
            !input_c(res, params, "k", COPPER_K, &out->k) ||
            !input_f(res, params, "roughness", 0.0f, &out->roughness) ||
            !input_f_opt(res, params, "uroughness", &out->uroughness) ||
            !input_f_opt(res, params, "vroughness", &out->vroughness))
            return SL_ERROR;
        out->remap_roughness = params_get_bool(params, "remaproughness", true);
    } else if (strcmp(type, "mirror") == 0) {
        init_material(out, MAT_MIRROR, loc);
        if (!input_c(res, params, "Kr", v3s(0.9f), &out->Kr))
            return SL_ERROR;
    } else if (strcmp(type, "metal") == 0) {
        init_material(out, MAT_METAL, loc);
        if (!input_c(res, params, "eta", COPPER_ETA, &out->eta) ||
            !input_c(res, params, "k", COPPER_K, &out->k) ||
            !input_f(res, params, "roughness", 0.01f, &out->roughness) ||
            /* uroughness / vroughness replace roughness only when given. */
            !input_f_opt(res, params, "uroughness", &out->uroughness) ||
            !input_f_opt(res, params, "vroughness", &out->vroughness))
            return SL_ERROR;
        out->remap_roughness = params_get_bool(params, "remaproughness", true);
    } else if (strcmp(type, "uber") == 0) {
        init_material(out, MAT_UBER, loc);
        if (!INPUTS(res, params, {"Kd", 0.25f, false, &out->Kd}, {"Ks", 0.25f, false, &out->Ks},
                    {"Kr", 0.0f, false, &out->Kr}, {"Kt", 0.0f, false, &out->Kt},
                    {"roughness", 0.1f, true, &out->roughness},
                    {eta_name(params), 1.5f, true, &out->eta},
                    {"opacity", 1.0f, false, &out->opacity}) ||
            !input_f_opt(res, params, "uroughness", &out->uroughness) ||
            !input_f_opt(res, params, "vroughness", &out->vroughness))
            return SL_ERROR;
        out->remap_roughness = params_get_bool(params, "remaproughness", true);
    } else if (strcmp(type, "substrate") == 0) {
        init_material(out, MAT_SUBSTRATE, loc);
        if (!INPUTS(res, params, {"Kd", 0.5f, false, &out->Kd}, {"Ks", 0.5f, false, &out->Ks},
                    {"uroughness", 0.1f, true, &out->uroughness},
                    {"vroughness", 0.1f, true, &out->vroughness}))
            return SL_ERROR;
        out->remap_roughness = params_get_bool(params, "remaproughness", true);
    } else if (strcmp(type, "translucent") == 0) {
        init_material(out, MAT_TRANSLUCENT, loc);
        if (!INPUTS(res, params, {"Kd", 0.25f, false, &out->Kd}, {"Ks", 0.25f, false, &out->Ks},
                    {"reflect", 0.5f, false, &out->Kr}, {"transmit", 0.5f, false, &out->Kt},
                    {"roughness", 0.1f, true, &out->roughness}))
            return SL_ERROR;
        out->remap_roughness = params_get_bool(params, "remaproughness", true);
    } else if (strcmp(type, "disney") == 0) {
        if (create_disney(params, loc, res, out) != SL_OK)
            return SL_ERROR;
    } else if (strcmp(type, "mix") == 0) {
        if (create_mix(params, loc, res, mres, out) != SL_OK)
            return SL_ERROR;
        if (out->kind != MAT_MIX)
            return SL_OK; /* the substitute; its parameters are covered by the warning */
        bumpable = false;
    } else if (strcmp(type, "kdsubsurface") == 0 || strcmp(type, "subsurface") == 0) {
        if (create_subsurface(type, params, loc, res, out) != SL_OK)
            return SL_ERROR;
    } else {
        return substitute(type, params, loc, res, NULL, out);
    }

    if (bumpable && params_find(params, "bumpmap") &&
        !input_f(res, params, "bumpmap", 0.0f, &out->bump))
        return SL_ERROR;

    char what[128];
    snprintf(what, sizeof what, "Material \"%s\"", type);
    params_report_unused(params, what);
    return SL_OK;
}

sl_status materials_create(const char *type, param_list *params, src_loc loc,
                           const texture_resolver *res, material *out)
{
    return materials_create_ex(type, params, loc, res, NULL, out);
}

static bool mat_valid(const scene *s, int m)
{
    return s && m >= 0 && m < s->nmaterials;
}

static vec3 clamp0(vec3 c)
{
    /* fmaxf also turns NaN into 0. */
    return v3(sl_maxf(c.x, 0.0f), sl_maxf(c.y, 0.0f), sl_maxf(c.z, 0.0f));
}

static float alpha_of(float roughness, bool remap)
{
    return remap ? bsdf_roughness_to_alpha(roughness) : roughness;
}

/* pbrt's RGBSpectrum::y(). */
static float luminance(vec3 c)
{
    return 0.212671f * c.x + 0.715160f * c.y + 0.072169f * c.z;
}

static vec3 lerp3(float t, vec3 a, vec3 b)
{
    return v3_add(v3_scale(a, 1.0f - t), v3_scale(b, t));
}

/* Finite-difference step in u or v for bump mapping: half the footprint in
 * parameter units, else pbrt-v3's fallback. */
static float bump_step(float footprint, vec3 dpd)
{
    float l = v3_len(dpd);
    float d = l > 0.0f ? 0.5f * footprint / l : 0.0f;
    return isfinite(d) && d > 0.0f ? d : 0.0005f;
}

/* pbrt-v3 Material::Bump: the shading normal and tangent of the surface
 * displaced along ns by texture `bump`. Leaves *ns, *dpdu alone where the
 * parameterisation is degenerate. */
static void bump_frame(const scene *s, int bump, const surface_ctx *sc, const texture_ctx *tc,
                       vec3 *ns, vec3 *dpdu)
{
    vec3 n = sc->ns;
    /* The parts of the tangents in ns's plane, so that an unbumped surface
     * keeps its (interpolated) shading normal. */
    vec3 tu = v3_sub(sc->dpdu, v3_scale(n, v3_dot(n, sc->dpdu)));
    vec3 tv = v3_sub(sc->dpdv, v3_scale(n, v3_dot(n, sc->dpdv)));
    if (!(v3_len2(v3_cross(tu, tv)) > 0.0f) || !v3_is_finite(tu) || !v3_is_finite(tv))
        return;
    float du = bump_step(sc->footprint, sc->dpdu), dv = bump_step(sc->footprint, sc->dpdv);
    float d = textures_eval_float(s, bump, tc);
    texture_ctx cu = *tc, cv = *tc;
    cu.uv = v2(tc->uv.x + du, tc->uv.y);
    cu.p = v3_add(tc->p, v3_scale(sc->dpdu, du));
    cv.uv = v2(tc->uv.x, tc->uv.y + dv);
    cv.p = v3_add(tc->p, v3_scale(sc->dpdv, dv));
    float ddu = (textures_eval_float(s, bump, &cu) - d) / du;
    float ddv = (textures_eval_float(s, bump, &cv) - d) / dv;
    vec3 bu = v3_add(tu, v3_scale(n, ddu)), bv = v3_add(tv, v3_scale(n, ddv));
    vec3 nb = v3_cross(bu, bv);
    float l = v3_len(nb);
    if (!(l > 0.0f) || !isfinite(l))
        return;
    nb = v3_scale(nb, 1.0f / l);
    *ns = v3_dot(nb, n) < 0.0f ? v3_neg(nb) : nb;
    *dpdu = bu;
}

static void add_uber(const scene *s, const material *mt, const texture_ctx *tc, bsdf *b)
{
    float e = textures_eval_float(s, mt->eta, tc);
    vec3 op = clamp0(textures_eval(s, mt->opacity, tc));
    vec3 t = clamp0(v3_sub(v3s(1.0f), op));
    /* Index-matched: what is not opaque goes straight through. */
    bsdf_add_specular_transmission(b, t, 1.0f, 1.0f);
    bsdf_add_lambert(b, v3_mul(op, clamp0(textures_eval(s, mt->Kd, tc))));
    vec3 ks = v3_mul(op, clamp0(textures_eval(s, mt->Ks, tc)));
    if (!v3_is_black(ks)) {
        float ur = mt->uroughness >= 0 ? textures_eval_float(s, mt->uroughness, tc)
                                       : textures_eval_float(s, mt->roughness, tc);
        float vr = mt->vroughness >= 0 ? textures_eval_float(s, mt->vroughness, tc) : ur;
        bsdf_add_microfacet_reflection(b, ks, alpha_of(ur, mt->remap_roughness),
                                       alpha_of(vr, mt->remap_roughness),
                                       bsdf_fresnel_dielectric(1.0f, e));
    }
    vec3 kr = v3_mul(op, clamp0(textures_eval(s, mt->Kr, tc)));
    bsdf_add_specular_reflection(b, kr, bsdf_fresnel_dielectric(1.0f, e));
    vec3 kt = v3_mul(op, clamp0(textures_eval(s, mt->Kt, tc)));
    bsdf_add_specular_transmission(b, kt, 1.0f, e);
}

static void add_translucent(const scene *s, const material *mt, const texture_ctx *tc, bsdf *b)
{
    const float eta = 1.5f;
    vec3 r = clamp0(textures_eval(s, mt->Kr, tc)), t = clamp0(textures_eval(s, mt->Kt, tc));
    if (v3_is_black(r) && v3_is_black(t))
        return;
    vec3 kd = clamp0(textures_eval(s, mt->Kd, tc));
    bsdf_add_lambert(b, v3_mul(r, kd));
    bsdf_add_lambert_transmission(b, v3_mul(t, kd));
    vec3 ks = clamp0(textures_eval(s, mt->Ks, tc));
    if (v3_is_black(ks))
        return;
    float a = alpha_of(textures_eval_float(s, mt->roughness, tc), mt->remap_roughness);
    bsdf_add_microfacet_reflection(b, v3_mul(r, ks), a, a, bsdf_fresnel_dielectric(1.0f, eta));
    bsdf_add_microfacet_transmission(b, v3_mul(t, ks), a, a, 1.0f, eta);
}

/* pbrt-v3 DisneyMaterial::ComputeScatteringFunctions (its final version: the
 * specular lobe is not tinted by the base colour, pbrt-v3 issue #224). */
static void add_disney(const scene *s, const material *mt, const texture_ctx *tc, bsdf *b)
{
#define F(tex) textures_eval_float(s, mt->tex, tc)
    vec3 c = clamp0(textures_eval(s, mt->Kd, tc));
    float metallic = F(metallic), e = F(eta), strans = F(spectrans), rough = F(roughness);
    float diffuse_w = (1.0f - metallic) * (1.0f - strans);
    float dt = F(difftrans) / 2.0f; /* 0: all diffuse reflected, 1: all transmitted */
    float lum = luminance(c);
    vec3 ctint = lum > 0.0f ? v3_scale(c, 1.0f / lum) : v3s(1.0f);
    float sheen_w = F(sheen);
    vec3 csheen = sheen_w > 0.0f ? lerp3(F(sheentint), v3s(1.0f), ctint) : v3s(0.0f);

    if (diffuse_w > 0.0f) {
        vec3 cd = v3_scale(c, diffuse_w);
        if (mt->thin) {
            float flat = F(flatness);
            bsdf_add_disney_diffuse(b, v3_scale(cd, (1.0f - flat) * (1.0f - dt)));
            bsdf_add_disney_fake_ss(b, v3_scale(cd, flat * (1.0f - dt)), rough);
        } else {
            bsdf_add_disney_diffuse(b, cd);
        }
        bsdf_add_disney_retro(b, cd, rough);
        if (sheen_w > 0.0f)
            bsdf_add_disney_sheen(b, v3_scale(csheen, diffuse_w * sheen_w));
    }

    float aspect = sqrtf(sl_maxf(0.0f, 1.0f - F(anisotropic) * 0.9f));
    if (!(aspect > 0.0f))
        aspect = 1.0f;
    float ax = sl_maxf(0.001f, rough * rough / aspect),
          ay = sl_maxf(0.001f, rough * rough * aspect);
    float r0 = (e - 1.0f) * (e - 1.0f) / ((e + 1.0f) * (e + 1.0f));
    vec3 cspec0 = lerp3(metallic, v3_scale(lerp3(F(speculartint), v3s(1.0f), ctint), r0), c);
    bsdf_add_disney_specular(b, v3s(1.0f), ax, ay, bsdf_fresnel_disney(cspec0, metallic, e));

    float cc = F(clearcoat);
    if (cc > 0.0f)
        bsdf_add_disney_clearcoat(b, cc, F(clearcoatgloss));

    if (strans > 0.0f) {
        /* sqrt(c): after two refractions the colour is c. */
        vec3 T = v3_scale(v3(sqrtf(c.x), sqrtf(c.y), sqrtf(c.z)), strans);
        if (mt->thin) {
            /* Roughness scaled with the index (Burley 2015, figure 15). */
            float rs = (0.65f * e - 0.35f) * rough;
            float tx = sl_maxf(0.001f, rs * rs / aspect), ty = sl_maxf(0.001f, rs * rs * aspect);
            bsdf_add_microfacet_transmission(b, T, tx, ty, 1.0f, e);
        } else {
            bsdf_add_disney_transmission(b, T, ax, ay, 1.0f, e);
        }
    }
    if (mt->thin)
        bsdf_add_lambert_transmission(b, v3_scale(c, dt));
#undef F
}

static void add_subsurface(const scene *s, const material *mt, const texture_ctx *tc, bsdf *b)
{
    vec3 R = clamp0(textures_eval(s, mt->Kr, tc)), T = clamp0(textures_eval(s, mt->Kt, tc));
    float ur = textures_eval_float(s, mt->uroughness, tc);
    float vr = textures_eval_float(s, mt->vroughness, tc);
    float eta = mt->sss_eta;
    fresnel fr = bsdf_fresnel_dielectric(1.0f, eta);
    if (ur == 0.0f && vr == 0.0f)
        bsdf_add_specular_reflection(b, R, fr);
    else
        bsdf_add_microfacet_reflection(b, R, alpha_of(ur, mt->remap_roughness),
                                       alpha_of(vr, mt->remap_roughness), fr);
    vec3 rd;
    if (mt->kind == MAT_KDSUBSURFACE) {
        rd = v3_min(clamp0(textures_eval(s, mt->Kd, tc)), v3s(1.0f));
    } else {
        vec3 sa = clamp0(textures_eval(s, mt->sigma_a, tc));
        vec3 ss = v3_scale(clamp0(textures_eval(s, mt->sigma_s, tc)), 1.0f - mt->g);
        float c[3];
        for (int i = 0; i < 3; i++) {
            float st = v3_get(sa, i) + v3_get(ss, i);
            c[i] = dipole_rd(st > 0.0f ? v3_get(ss, i) / st : 0.0f, eta);
        }
        rd = v3(c[0], c[1], c[2]);
    }
    bsdf_add_fresnel_diffuse(b, v3_mul(T, rd), eta, mt->sss_norm);
}

static void add_matte(const scene *s, const material *mt, const texture_ctx *tc, bsdf *b)
{
    vec3 kd = clamp0(textures_eval(s, mt->Kd, tc));
    float sigma = sl_clampf(textures_eval_float(s, mt->sigma, tc), 0.0f, 90.0f);
    if (sigma == 0.0f)
        bsdf_add_lambert(b, kd);
    else
        bsdf_add_oren_nayar(b, kd, sigma);
}

/* Constant in the sense of textures_eval's shortcut (-1 reads as black). */
static bool input_const(const scene *s, int tex)
{
    return tex < 0 || tex >= s->ntextures || s->textures[tex].kind == TEX_CONSTANT;
}

/* The value textures_eval gives an input for which input_const holds. */
static vec3 const_value(const scene *s, int tex)
{
    return tex >= 0 && tex < s->ntextures ? s->textures[tex].value : v3s(0.0f);
}

/* add_matte for constant Kd and sigma. */
static void add_matte_const(const scene *s, const material *mt, bsdf *b)
{
    vec3 kd = clamp0(const_value(s, mt->Kd));
    float sigma = sl_clampf(const_value(s, mt->sigma).x, 0.0f, 90.0f);
    if (sigma == 0.0f)
        bsdf_add_lambert(b, kd);
    else
        bsdf_add_oren_nayar(b, kd, sigma);
}

/* Mixes nest (each names earlier materials); this bounds malformed records. */
#define MAX_MIX_DEPTH 16

/* Adds material m's lobes to b. The first material that adds lobes sets
 * b's shading frame (with its bump map) while b is still empty. Longer than
 * 100 lines: one case per material kind, each the lobes pbrt-v3 gives it. */
static void add_lobes(const scene *s, int m, const surface_ctx *sc, bsdf *b, int depth,
                      bool *framed)
{
    if (!mat_valid(s, m) || depth > MAX_MIX_DEPTH)
        return;
    const material *mt = &s->materials[m];
    texture_ctx tc = {
        .uv = sc->uv, .p = sc->p, .dpdu = sc->dpdu, .dpdv = sc->dpdv, .footprint = sc->footprint};
    if (mt->kind == MAT_NONE)
        return;
    if (mt->kind == MAT_MIX) {
        vec3 a = clamp0(textures_eval(s, mt->amount, &tc));
        int n0 = b->n;
        add_lobes(s, mt->mix1, sc, b, depth + 1, framed);
        bsdf_scale_lobes(b, n0, a);
        int n1 = b->n;
        add_lobes(s, mt->mix2, sc, b, depth + 1, framed);
        bsdf_scale_lobes(b, n1, clamp0(v3_sub(v3s(1.0f), a)));
        return;
    }
    if (!*framed) {
        *framed = true;
        if (mt->bump >= 0) {
            vec3 ns = sc->ns, dpdu = sc->dpdu;
            bump_frame(s, mt->bump, sc, &tc, &ns, &dpdu);
            bsdf_init(b, ns, dpdu, sc->ng);
        }
    }

    switch (mt->kind) {
    case MAT_NONE:
    case MAT_MIX:
        return;
    case MAT_MATTE:
        add_matte(s, mt, &tc, b);
        return;
    case MAT_PLASTIC: {
        bsdf_add_lambert(b, clamp0(textures_eval(s, mt->Kd, &tc)));
        vec3 ks = clamp0(textures_eval(s, mt->Ks, &tc));
        if (!v3_is_black(ks)) {
            float a = alpha_of(textures_eval_float(s, mt->roughness, &tc), mt->remap_roughness);
            bsdf_add_microfacet_reflection(b, ks, a, a,
                                           bsdf_fresnel_dielectric(PLASTIC_ETA_I, PLASTIC_ETA_T));
        }
        return;
    }
    case MAT_GLASS: {
        float eta = textures_eval_float(s, mt->eta, &tc);
        float ur = textures_eval_float(s, mt->uroughness, &tc);
        float vr = textures_eval_float(s, mt->vroughness, &tc);
        vec3 R = clamp0(textures_eval(s, mt->Kr, &tc));
        vec3 T = clamp0(textures_eval(s, mt->Kt, &tc));
        if (ur == 0.0f && vr == 0.0f) {
            bsdf_add_fresnel_specular(b, R, T, 1.0f, eta);
        } else {
            float ax = alpha_of(ur, mt->remap_roughness);
            float ay = alpha_of(vr, mt->remap_roughness);
            bsdf_add_microfacet_reflection(b, R, ax, ay, bsdf_fresnel_dielectric(1.0f, eta));
            bsdf_add_microfacet_transmission(b, T, ax, ay, 1.0f, eta);
        }
        return;
    }
    case MAT_MIRROR: {
        fresnel one = {.kind = FRESNEL_ONE, .eta_i = 1.0f, .eta_t = 1.0f};
        bsdf_add_specular_reflection(b, clamp0(textures_eval(s, mt->Kr, &tc)), one);
        return;
    }
    case MAT_METAL: {
        float r = textures_eval_float(s, mt->roughness, &tc);
        float ur = mt->uroughness >= 0 ? textures_eval_float(s, mt->uroughness, &tc) : r;
        float vr = mt->vroughness >= 0 ? textures_eval_float(s, mt->vroughness, &tc) : r;
        vec3 eta = textures_eval(s, mt->eta, &tc);
        vec3 k = textures_eval(s, mt->k, &tc);
        bsdf_add_microfacet_reflection(b, v3s(1.0f), alpha_of(ur, mt->remap_roughness),
                                       alpha_of(vr, mt->remap_roughness),
                                       bsdf_fresnel_conductor(1.0f, eta, k));
        return;
    }
    case MAT_UBER:
        add_uber(s, mt, &tc, b);
        return;
    case MAT_SUBSTRATE: {
        vec3 kd = clamp0(textures_eval(s, mt->Kd, &tc)), ks = clamp0(textures_eval(s, mt->Ks, &tc));
        float ur = textures_eval_float(s, mt->uroughness, &tc);
        float vr = textures_eval_float(s, mt->vroughness, &tc);
        bsdf_add_fresnel_blend(b, kd, ks, alpha_of(ur, mt->remap_roughness),
                               alpha_of(vr, mt->remap_roughness));
        return;
    }
    case MAT_TRANSLUCENT:
        add_translucent(s, mt, &tc, b);
        return;
    case MAT_DISNEY:
        add_disney(s, mt, &tc, b);
        return;
    case MAT_KDSUBSURFACE:
    case MAT_SUBSURFACE:
        add_subsurface(s, mt, &tc, b);
        return;
    }
}

/* materials_bsdf's constant matte without bump map (the most common case,
 * without add_lobes' recursion and framing, not even a texture context):
 * true if m is one and b was built. */
static bool const_matte_bsdf(const scene *s, int m, bsdf *b)
{
    const material *mt = &s->materials[m];
    if (mt->kind != MAT_MATTE || mt->bump >= 0 || !input_const(s, mt->Kd) ||
        !input_const(s, mt->sigma))
        return false;
    add_matte_const(s, mt, b);
    return true;
}

/* materials_bsdf past the frame and the constant matte. */
static void add_material(const scene *s, int m, const surface_ctx *sc, bsdf *b)
{
    const material *mt = &s->materials[m];
    if (mt->kind == MAT_MATTE && mt->bump < 0) {
        texture_ctx tc = {.uv = sc->uv,
                          .p = sc->p,
                          .dpdu = sc->dpdu,
                          .dpdv = sc->dpdv,
                          .footprint = sc->footprint};
        add_matte(s, mt, &tc, b);
        return;
    }
    bool framed = false;
    add_lobes(s, m, sc, b, 0, &framed);
}

bool materials_bsdf(const scene *s, int m, const surface_ctx *sc, bsdf *b)
{
    bsdf_init(b, sc->ns, sc->dpdu, sc->ng);
    if (!mat_valid(s, m) || s->materials[m].kind == MAT_NONE)
        return false;
    if (!const_matte_bsdf(s, m, b))
        add_material(s, m, sc, b);
    return true;
}

bool materials_bsdf_at(const scene *s, const surface *sf, float footprint, bsdf *b)
{
    int m = sf->material;
    bsdf_init(b, sf->ns, sf->dpdu, sf->ng);
    if (!mat_valid(s, m) || s->materials[m].kind == MAT_NONE)
        return false;
    if (!const_matte_bsdf(s, m, b)) {
        surface_ctx sc = {sf->p, sf->ng, sf->ns, sf->dpdu, sf->uv, sf->dpdv, footprint};
        add_material(s, m, &sc, b);
    }
    return true;
}

bool materials_reads_uv(const scene *s, int m)
{
    if (!mat_valid(s, m))
        return false;
    const material *mt = &s->materials[m];
    if (mt->bump >= 0)
        return mt->kind != MAT_NONE;
    switch (mt->kind) {
    case MAT_NONE:
        return false;
    case MAT_MATTE:
        return !input_const(s, mt->Kd) || !input_const(s, mt->sigma);
    case MAT_MIRROR:
        return !input_const(s, mt->Kr);
    case MAT_PLASTIC:
        return !input_const(s, mt->Kd) || !input_const(s, mt->Ks) || !input_const(s, mt->roughness);
    case MAT_GLASS:
        return !input_const(s, mt->Kr) || !input_const(s, mt->Kt) || !input_const(s, mt->eta) ||
               !input_const(s, mt->uroughness) || !input_const(s, mt->vroughness);
    case MAT_METAL:
        return !input_const(s, mt->eta) || !input_const(s, mt->k) ||
               !input_const(s, mt->roughness) || !input_const(s, mt->uroughness) ||
               !input_const(s, mt->vroughness);
    default:
        return true;
    }
}

/* True if texture tex is a constant 0 everywhere. */
static bool const_zero(const scene *s, int tex)
{
    vec3 v;
    return textures_is_constant(s, tex, &v) && v.x == 0.0f;
}

static bool const_black(const scene *s, int tex)
{
    vec3 v;
    return textures_is_constant(s, tex, &v) && v3_is_black(v);
}

static bool is_specular(const scene *s, int m, int depth)
{
    if (!mat_valid(s, m) || depth > MAX_MIX_DEPTH)
        return false;
    const material *mt = &s->materials[m];
    switch (mt->kind) {
    case MAT_MIRROR:
        return true;
    case MAT_GLASS:
        return const_zero(s, mt->uroughness) && const_zero(s, mt->vroughness);
    case MAT_UBER:
        /* Only the diffuse and glossy lobes are not deltas. */
        return const_black(s, mt->Kd) && const_black(s, mt->Ks);
    case MAT_MIX:
        return is_specular(s, mt->mix1, depth + 1) && is_specular(s, mt->mix2, depth + 1);
    default:
        return false;
    }
}

bool materials_is_specular(const scene *s, int m)
{
    return is_specular(s, m, 0);
}
