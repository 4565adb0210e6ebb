#include "lights.h"

#include <string.h>

#include "sampling.h"

sl_status lights_create(const char *type, param_list *params, const transform *ctm, src_loc loc,
                        light *l, bool *supported)
{
    memset(l, 0, sizeof *l);
    l->loc = loc;
    l->shape = -1;
    *supported = true;
    vec3 scale = params_get_rgb(params, "scale", v3s(1));
    if (strcmp(type, "point") == 0) {
        l->kind = LIGHT_POINT;
        l->L = v3_mul(params_get_rgb(params, "I", v3s(1)), scale);
        l->pos = transform_point(ctm, params_get_point3(params, "from", v3s(0)));
    } else if (strcmp(type, "spot") == 0) {
        vec3 from = params_get_point3(params, "from", v3s(0));
        vec3 to = params_get_point3(params, "to", v3(0, 0, 1));
        float cone = params_get_float(params, "coneangle", 30.0f);
        float delta = params_get_float(params, "conedelta", 5.0f);
        l->kind = LIGHT_SPOT;
        l->L = v3_mul(params_get_rgb(params, "I", v3s(1)), scale);
        l->pos = transform_point(ctm, from);
        l->dir = v3_norm(transform_vector(ctm, v3_sub(to, from)));
        l->cos_total = cosf(sl_radians(cone));
        l->cos_falloff = cosf(sl_radians(cone - delta));
    } else if (strcmp(type, "distant") == 0) {
        vec3 from = params_get_point3(params, "from", v3s(0));
        vec3 to = params_get_point3(params, "to", v3(0, 0, 1));
        l->kind = LIGHT_DISTANT;
        l->L = v3_mul(params_get_rgb(params, "L", v3s(1)), scale);
        l->dir = v3_norm(transform_vector(ctm, v3_sub(to, from)));
    } else if (strcmp(type, "infinite") == 0) {
        vec3 L = v3_mul(params_get_rgb(params, "L", v3s(1)), scale);
        const char *map = params_get_string(params, "mapname", NULL);
        params_find(params, "samples");
        if (map)
            error_warn_at(loc, "environment maps are not supported yet; \"%s\" is replaced by a "
                               "constant radiance of 0.5 times L",
                          map);
        l->kind = LIGHT_INFINITE;
        l->L = map ? v3_scale(L, 0.5f) : L;
    } else {
        error_warn_at(loc, "light \"%s\" is not supported; ignored", type);
        for (size_t i = 0; i < params->count; i++)
            params->items[i].used = true;
        *supported = false;
        return SL_OK;
    }
    params_report_unused(params, "LightSource");
    return SL_OK;
}

float lights_select_pdf(const scene *s, int l)
{
    return s->nlights ? distrib1d_discrete_pdf(&s->light_select, l) : 0.0f;
}

int lights_select(const scene *s, float u, float *pdf)
{
    if (s->nlights == 0 || s->light_select.integral <= 0)
        return -1;
    return distrib1d_sample_discrete(&s->light_select, u, pdf, NULL);
}

vec3 lights_area_le(const scene *s, int l, vec3 n, vec3 w)
{
    const light *li = &s->lights[l];
    if (li->twosided || v3_dot(n, w) > 0)
        return li->L;
    return v3s(0);
}

vec3 lights_escaped(const scene *s, vec3 d)
{
    if (s->infinite_light < 0)
        return v3s(0);
    return s->lights[s->infinite_light].L;
}

float lights_infinite_pdf(const scene *s, vec3 d) { return SL_INV_4PI; }

/* A point on an area light, uniform by area, with its outside normal. */
static void sample_area_point(const scene *s, const light *li, vec2 u, vec3 *p, vec3 *n)
{
    const shape *sh = &s->shapes[li->shape];
    if (sh->kind == SHAPE_MESH) {
        float pdf, ur;
        int t = distrib1d_sample_discrete(&li->tris, u.x, &pdf, &ur);
        vec2 b = sampling_uniform_triangle(v2(ur, u.y));
        const uint32_t *idx = &sh->indices[3 * t];
        float b0 = b.x, b1 = b.y, b2 = 1 - b.x - b.y;
        vec3 p0 = v3(sh->P[3 * idx[0]], sh->P[3 * idx[0] + 1], sh->P[3 * idx[0] + 2]);
        vec3 p1 = v3(sh->P[3 * idx[1]], sh->P[3 * idx[1] + 1], sh->P[3 * idx[1] + 2]);
        vec3 p2 = v3(sh->P[3 * idx[2]], sh->P[3 * idx[2] + 1], sh->P[3 * idx[2] + 2]);
        *p = v3_add(v3_add(v3_scale(p0, b0), v3_scale(p1, b1)), v3_scale(p2, b2));
        *n = surface_triangle_normal(sh, (size_t)t, b1, b2, NULL);
        return;
    }
    vec3 po, no;
    float phi = u.y * sh->phimax;
    if (sh->kind == SHAPE_SPHERE) {
        /* Uniform in z is uniform in area on a sphere (Archimedes). */
        float z = sh->zmin + u.x * (sh->zmax - sh->zmin);
        float rxy = sqrtf(fmaxf(0.0f, sh->radius * sh->radius - z * z));
        po = v3(rxy * cosf(phi), rxy * sinf(phi), z);
        no = v3_scale(po, 1.0f / sh->radius);
    } else {
        float r2 = sh->inner_radius * sh->inner_radius;
        float dr = sqrtf(r2 + (sh->radius * sh->radius - r2) * u.x);
        po = v3(dr * cosf(phi), dr * sinf(phi), sh->height);
        no = v3(0, 0, 1);
    }
    *p = transform_point(&sh->xf, po);
    *n = v3_norm(transform_normal(&sh->xf, no));
    if (sh->flip)
        *n = v3_neg(*n);
}

float lights_area_pdf(const scene *s, int l, vec3 p, vec3 on, vec3 n)
{
    const shape *sh = &s->shapes[s->lights[l].shape];
    vec3 d = v3_sub(on, p);
    float dist2 = v3_len2(d);
    float cos_l = fabsf(v3_dot(n, d)) / sqrtf(dist2);
    if (!(cos_l > 0) || !(sh->area > 0))
        return 0;
    return dist2 / (cos_l * sh->area);
}

bool lights_sample(const scene *s, int l, const surface *sf, vec2 u, light_sample *out)
{
    const light *li = &s->lights[l];
    switch (li->kind) {
    case LIGHT_POINT:
    case LIGHT_SPOT: {
        vec3 d = v3_sub(li->pos, sf->p);
        float dist2 = v3_len2(d);
        if (!(dist2 > 0))
            return false;
        out->wi = v3_scale(d, 1.0f / sqrtf(dist2));
        out->L = v3_scale(li->L, 1.0f / dist2);
        if (li->kind == LIGHT_SPOT) {
            float c = v3_dot(v3_neg(out->wi), li->dir);
            float fall;
            if (c < li->cos_total)
                fall = 0;
            else if (c >= li->cos_falloff)
                fall = 1;
            else {
                float delta = (c - li->cos_total) / (li->cos_falloff - li->cos_total);
                fall = (delta * delta) * (delta * delta);
            }
            if (fall == 0)
                return false;
            out->L = v3_scale(out->L, fall);
        }
        out->pdf = 1;
        out->delta = true;
        out->shadow = surface_spawn_to(sf, li->pos, v3s(0));
        return true;
    }
    case LIGHT_DISTANT: {
        out->wi = v3_neg(li->dir);
        out->L = li->L;
        out->pdf = 1;
        out->delta = true;
        out->shadow = surface_spawn_inf(sf, out->wi, INFINITY);
        return true;
    }
    case LIGHT_INFINITE: {
        out->wi = sampling_uniform_sphere(u);
        out->L = li->L;
        out->pdf = SL_INV_4PI;
        out->delta = false;
        out->shadow = surface_spawn_inf(sf, out->wi, INFINITY);
        return true;
    }
    case LIGHT_AREA: {
        vec3 p, n;
        sample_area_point(s, li, u, &p, &n);
        vec3 d = v3_sub(p, sf->p);
        float dist2 = v3_len2(d);
        if (!(dist2 > 0))
            return false;
        out->wi = v3_scale(d, 1.0f / sqrtf(dist2));
        out->L = lights_area_le(s, l, n, v3_neg(out->wi));
        if (v3_is_black(out->L))
            return false;
        out->pdf = lights_area_pdf(s, l, sf->p, p, n);
        if (!(out->pdf > 0) || !isfinite(out->pdf))
            return false;
        out->delta = false;
        out->shadow = surface_spawn_to(sf, p, n);
        return true;
    }
    }
    return false;
}
