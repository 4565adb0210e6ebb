#include "textures.h"

#include <stdio.h>
#include <string.h>

/* Textures only refer to earlier ones, so chains are short; the bound only
 * keeps a corrupted record from recursing without end. */
#define TEX_MAX_DEPTH 64

static bool tex_valid(const scene *s, int tex)
{
    return s && tex >= 0 && tex < s->ntextures;
}

/* True where (floor(s) + floor(t)) is even. Parity is taken on each floor
 * separately so that huge coordinates need no integer conversion. */
static bool checker_even(float s, float t)
{
    bool odd_s = fmodf(floorf(s), 2.0f) != 0.0f;
    bool odd_t = fmodf(floorf(t), 2.0f) != 0.0f;
    return odd_s == odd_t;
}

static vec3 eval_rec(const scene *s, int tex, const texture_ctx *ctx, int depth)
{
    if (!tex_valid(s, tex) || depth > TEX_MAX_DEPTH)
        return v3s(0.0f);
    const texture *t = &s->textures[tex];
    switch (t->kind) {
    case TEX_CONSTANT:
        return t->value;
    case TEX_SCALE:
        return v3_mul(eval_rec(s, t->tex1, ctx, depth + 1), eval_rec(s, t->tex2, ctx, depth + 1));
    case TEX_MIX: {
        float amt = eval_rec(s, t->amount, ctx, depth + 1).x;
        vec3 a = eval_rec(s, t->tex1, ctx, depth + 1);
        vec3 b = eval_rec(s, t->tex2, ctx, depth + 1);
        return v3_lerp(a, b, amt);
    }
    case TEX_CHECKERBOARD: {
        float ss = t->su * ctx->uv.x + t->du;
        float tt = t->sv * ctx->uv.y + t->dv;
        return eval_rec(s, checker_even(ss, tt) ? t->tex1 : t->tex2, ctx, depth + 1);
    }
    }
    return v3s(0.0f);
}

vec3 textures_eval(const scene *s, int tex, const texture_ctx *ctx)
{
    return eval_rec(s, tex, ctx, 0);
}

float textures_eval_float(const scene *s, int tex, const texture_ctx *ctx)
{
    return eval_rec(s, tex, ctx, 0).x;
}

static bool const_rec(const scene *s, int tex, vec3 *value, int depth)
{
    if (!tex_valid(s, tex) || depth > TEX_MAX_DEPTH)
        return false;
    const texture *t = &s->textures[tex];
    vec3 a, b, m;
    switch (t->kind) {
    case TEX_CONSTANT:
        *value = t->value;
        return true;
    case TEX_SCALE:
        if (!const_rec(s, t->tex1, &a, depth + 1) || !const_rec(s, t->tex2, &b, depth + 1))
            return false;
        *value = v3_mul(a, b);
        return true;
    case TEX_MIX:
        if (!const_rec(s, t->amount, &m, depth + 1) || !const_rec(s, t->tex1, &a, depth + 1) ||
            !const_rec(s, t->tex2, &b, depth + 1))
            return false;
        *value = v3_lerp(a, b, m.x);
        return true;
    case TEX_CHECKERBOARD:
        if (!const_rec(s, t->tex1, &a, depth + 1) || !const_rec(s, t->tex2, &b, depth + 1))
            return false;
        if (a.x != b.x || a.y != b.y || a.z != b.z)
            return false;
        *value = a;
        return true;
    }
    return false;
}

bool textures_is_constant(const scene *s, int tex, vec3 *value)
{
    vec3 v;
    if (!const_rec(s, tex, &v, 0))
        return false;
    if (value)
        *value = v;
    return true;
}

static void init_record(texture *out, texture_kind kind, src_loc loc)
{
    memset(out, 0, sizeof *out);
    out->kind = kind;
    out->loc = loc;
    out->tex1 = out->tex2 = out->amount = -1;
    out->su = out->sv = 1.0f;
    out->du = out->dv = 0.0f;
}

static sl_status resolve(const texture_resolver *res, param_list *params, const char *name,
                         float def, bool is_float, int *out)
{
    *out = res->input(res->user, params, name, v3s(def), is_float);
    return *out < 0 ? SL_ERROR : SL_OK;
}

/* The 2D (s, t) mapping of pbrt-v3 texture classes that have one. */
static void read_mapping(param_list *params, src_loc loc, texture *out)
{
    const char *mapping = params_get_string(params, "mapping", "uv");
    if (strcmp(mapping, "uv") != 0) {
        param *p = params_find(params, "mapping");
        error_warn_at(p ? p->loc : loc, "texture mapping \"%s\" is not supported; using \"uv\"",
                      mapping);
    }
    out->su = params_get_float(params, "uscale", 1.0f);
    out->sv = params_get_float(params, "vscale", 1.0f);
    out->du = params_get_float(params, "udelta", 0.0f);
    out->dv = params_get_float(params, "vdelta", 0.0f);
}

sl_status textures_create(const char *name, const char *tex_class, bool is_float,
                          param_list *params, src_loc loc, const texture_resolver *res,
                          texture *out)
{
    if (!tex_class)
        tex_class = "";
    if (strcmp(tex_class, "constant") == 0) {
        init_record(out, TEX_CONSTANT, loc);
        out->value = is_float ? v3s(params_get_float(params, "value", 1.0f))
                              : params_get_rgb(params, "value", v3s(1.0f));
    } else if (strcmp(tex_class, "scale") == 0) {
        init_record(out, TEX_SCALE, loc);
        if (resolve(res, params, "tex1", 1.0f, is_float, &out->tex1) ||
            resolve(res, params, "tex2", 1.0f, is_float, &out->tex2))
            return SL_ERROR;
    } else if (strcmp(tex_class, "mix") == 0) {
        init_record(out, TEX_MIX, loc);
        if (resolve(res, params, "tex1", 0.0f, is_float, &out->tex1) ||
            resolve(res, params, "tex2", 1.0f, is_float, &out->tex2) ||
            resolve(res, params, "amount", 0.5f, true, &out->amount))
            return SL_ERROR;
    } else if (strcmp(tex_class, "checkerboard") == 0) {
        init_record(out, TEX_CHECKERBOARD, loc);
        int dim = params_get_int(params, "dimension", 2);
        if (dim != 2) {
            param *p = params_find(params, "dimension");
            error_warn_at(p ? p->loc : loc,
                          "%d-dimensional checkerboard texture \"%s\" is not supported; "
                          "treated as 2D",
                          dim, name ? name : "");
        }
        /* Point-sampled: the filtering modes need ray differentials. */
        (void)params_get_string(params, "aamode", "closedform");
        read_mapping(params, loc, out);
        if (resolve(res, params, "tex1", 1.0f, is_float, &out->tex1) ||
            resolve(res, params, "tex2", 0.0f, is_float, &out->tex2))
            return SL_ERROR;
    } else {
        /* Unsupported classes (imagemap, fbm, marble...) become mid-grey so the
         * render goes on; their parameters are not reported one by one. */
        error_warn_at(loc,
                      "texture class \"%s\" is not supported; texture \"%s\" is a constant 0.5",
                      tex_class, name ? name : "");
        init_record(out, TEX_CONSTANT, loc);
        out->value = v3s(0.5f);
        return SL_OK;
    }

    char what[256];
    snprintf(what, sizeof what, "Texture \"%s\"", name ? name : "");
    params_report_unused(params, what);
    return SL_OK;
}
