#include "materials.h"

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

static void warn_bumpmap(param_list *params, const char *type)
{
    param *p = params_find(params, "bumpmap");
    if (p)
        error_warn_at(p->loc,
                      "bump mapping is not supported; \"bumpmap\" of Material \"%s\" ignored",
                      type);
}

/* pbrt-v3 materials (and pbrt-v4 spellings of them) that are not implemented;
 * they render as a matte of their main colour. */
static const char *const unsupported_types[] = {
    "uber", "substrate", "disney", "translucent", "mix", "subsurface", "kdsubsurface", "fourier",
    "hair", "coateddiffuse", "coatedconductor", "conductor", "dielectric", "thindielectric",
    "diffuse", "diffusetransmission", "measured",
};

static sl_status substitute(const char *type, param_list *params, src_loc loc,
                            const texture_resolver *res, material *out)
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
    const char *what = known ? "is not supported" : "is unknown";
    if (found)
        error_warn_at(loc, "material type \"%s\" %s; using a matte material with its \"%s\"", type,
                      what, found);
    else
        error_warn_at(loc, "material type \"%s\" %s; using a grey (0.5) matte material", type,
                      what);

    /* sigma stays -1, which evaluates to 0: a Lambertian surface. The type's
     * other parameters are not reported: the warning above covers them. */
    init_material(out, MAT_MATTE, loc);
    return input_c(res, params, found ? found : "Kd", v3s(0.5f), &out->Kd) ? SL_OK : SL_ERROR;
}

sl_status materials_create(const char *type, param_list *params, src_loc loc,
                           const texture_resolver *res, material *out)
{
    if (!type)
        type = "";
    /* "interface" is pbrt-v4's spelling of "none". */
    if (type[0] == '\0' || strcmp(type, "none") == 0 || strcmp(type, "interface") == 0) {
        init_material(out, MAT_NONE, loc);
    } else if (strcmp(type, "matte") == 0) {
        init_material(out, MAT_MATTE, loc);
        if (!input_c(res, params, "Kd", v3s(0.5f), &out->Kd) ||
            !input_f(res, params, "sigma", 0.0f, &out->sigma))
            return SL_ERROR;
        warn_bumpmap(params, type);
    } else if (strcmp(type, "plastic") == 0) {
        init_material(out, MAT_PLASTIC, loc);
        if (!input_c(res, params, "Kd", v3s(0.25f), &out->Kd) ||
            !input_c(res, params, "Ks", v3s(0.25f), &out->Ks) ||
            !input_f(res, params, "roughness", 0.1f, &out->roughness))
            return SL_ERROR;
        out->remap_roughness = params_get_bool(params, "remaproughness", true);
        warn_bumpmap(params, type);
    } else if (strcmp(type, "glass") == 0) {
        init_material(out, MAT_GLASS, loc);
        /* "index" is the older name of "eta"; with both, "index" is unused. */
        const char *eta_name = params_find(params, "eta") ? "eta" : "index";
        if (!input_c(res, params, "Kr", v3s(1.0f), &out->Kr) ||
            !input_c(res, params, "Kt", v3s(1.0f), &out->Kt) ||
            !input_f(res, params, eta_name, 1.5f, &out->eta) ||
            !input_f(res, params, "uroughness", 0.0f, &out->uroughness) ||
            !input_f(res, params, "vroughness", 0.0f, &out->vroughness))
            return SL_ERROR;
        out->remap_roughness = params_get_bool(params, "remaproughness", true);
        warn_bumpmap(params, type);
    } else if (strcmp(type, "mirror") == 0) {
        init_material(out, MAT_MIRROR, loc);
        if (!input_c(res, params, "Kr", v3s(0.9f), &out->Kr))
            return SL_ERROR;
        warn_bumpmap(params, type);
    } else if (strcmp(type, "metal") == 0) {
        init_material(out, MAT_METAL, loc);
        if (!input_c(res, params, "eta", COPPER_ETA, &out->eta) ||
            !input_c(res, params, "k", COPPER_K, &out->k) ||
            !input_f(res, params, "roughness", 0.01f, &out->roughness))
            return SL_ERROR;
        /* uroughness / vroughness replace roughness only when given. */
        if (params_find(params, "uroughness") &&
            !input_f(res, params, "uroughness", 0.01f, &out->uroughness))
            return SL_ERROR;
        if (params_find(params, "vroughness") &&
            !input_f(res, params, "vroughness", 0.01f, &out->vroughness))
            return SL_ERROR;
        out->remap_roughness = params_get_bool(params, "remaproughness", true);
        warn_bumpmap(params, type);
    } else {
        return substitute(type, params, loc, res, out);
    }

    char what[128];
    snprintf(what, sizeof what, "Material \"%s\"", type);
    params_report_unused(params, what);
    return SL_OK;
}

static bool mat_valid(const scene *s, int m)
{
    return s && m >= 0 && m < s->nmaterials;
}

static vec3 clamp0(vec3 c)
{
    /* fmaxf also turns NaN into 0. */
    return v3(fmaxf(c.x, 0.0f), fmaxf(c.y, 0.0f), fmaxf(c.z, 0.0f));
}

static float alpha_of(float roughness, bool remap)
{
    return remap ? bsdf_roughness_to_alpha(roughness) : roughness;
}

bool materials_bsdf(const scene *s, int m, const surface_ctx *sc, bsdf *b)
{
    bsdf_init(b, sc->ns, sc->dpdu, sc->ng);
    if (!mat_valid(s, m))
        return false;
    const material *mt = &s->materials[m];
    texture_ctx tc = {.uv = sc->uv, .p = sc->p, .dpdu = sc->dpdu, .dpdv = sc->dpdv, .footprint = sc->footprint};

    switch (mt->kind) {
    case MAT_NONE:
        return false;
    case MAT_MATTE: {
        vec3 kd = clamp0(textures_eval(s, mt->Kd, &tc));
        float sigma = sl_clampf(textures_eval_float(s, mt->sigma, &tc), 0.0f, 90.0f);
        if (sigma == 0.0f)
            bsdf_add_lambert(b, kd);
        else
            bsdf_add_oren_nayar(b, kd, sigma);
        return true;
    }
    case MAT_PLASTIC: {
        bsdf_add_lambert(b, clamp0(textures_eval(s, mt->Kd, &tc)));
        vec3 ks = clamp0(textures_eval(s, mt->Ks, &tc));
        if (!v3_is_black(ks)) {
            float a = alpha_of(textures_eval_float(s, mt->roughness, &tc), mt->remap_roughness);
            bsdf_add_microfacet_reflection(b, ks, a, a,
                                           bsdf_fresnel_dielectric(PLASTIC_ETA_I, PLASTIC_ETA_T));
        }
        return true;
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
        return true;
    }
    case MAT_MIRROR: {
        fresnel one = {.kind = FRESNEL_ONE, .eta_i = 1.0f, .eta_t = 1.0f};
        bsdf_add_specular_reflection(b, clamp0(textures_eval(s, mt->Kr, &tc)), one);
        return true;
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
        return true;
    }
    }
    return false;
}

/* True if texture tex is a constant 0 everywhere. */
static bool const_zero(const scene *s, int tex)
{
    vec3 v;
    return textures_is_constant(s, tex, &v) && v.x == 0.0f;
}

bool materials_is_specular(const scene *s, int m)
{
    if (!mat_valid(s, m))
        return false;
    const material *mt = &s->materials[m];
    switch (mt->kind) {
    case MAT_MIRROR:
        return true;
    case MAT_GLASS:
        return const_zero(s, mt->uroughness) && const_zero(s, mt->vroughness);
    default:
        return false;
    }
}
