#include "shading/lights.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "io/image.h"
#include "base/fileio.h"
#include "base/sampling.h"
#include "scene/shapes.h"

/* ---- image maps ---- */

/* Reads "mapname" into l->map through image_read (OpenEXR, PFM, PNG, TGA).
 * As pbrt-v3's ReadImage, 8-bit values are taken as stored (no sRGB
 * decoding) and grey images are replicated. A file that cannot be read is an
 * error. Bad texels (negative, NaN, inf) become 0. */
static sl_status load_map(light *l, const char *name, src_loc loc)
{
    char *path = fileio_resolve(loc.file, name);
    if (!path)
        return SL_ERROR;
    FILE *f = fopen(path, "rb");
    if (!f) {
        sl_status st = error_at(loc, "cannot open the image \"%s\"", path);
        free(path);
        return st;
    }
    fclose(f);
    image img;
    if (image_read(path, &img) != SL_OK) {
        sl_status st = error_at(loc, "cannot read the image \"%s\"", path);
        free(path);
        return st;
    }
    free(path);
    size_t n = (size_t)img.width * (size_t)img.height;
    float *rgb = n ? malloc(n * 3 * sizeof *rgb) : NULL;
    if (!rgb) {
        image_free(&img);
        return error_at(loc, n ? "out of memory for the image \"%s\"" : "the image \"%s\" is empty",
                        name);
    }
    int nc = img.nchannels;
    bool bad = false;
    for (size_t i = 0; i < n; i++)
        for (int k = 0; k < 3; k++) {
            float v = img.data[i * (size_t)nc + (nc >= 3 ? (size_t)k : 0)];
            if (!(v >= 0) || !isfinite(v)) {
                bad = true;
                v = 0;
            }
            rgb[3 * i + (size_t)k] = v;
        }
    if (bad)
        error_warn_at(loc, "the image \"%s\" has negative or non-finite values; taken as 0", name);
    l->map = rgb;
    l->map_w = img.width;
    l->map_h = img.height;
    image_free(&img);
    return SL_OK;
}

/* Divides the map by its mean, per channel, and moves the mean into l->L, so
 * that the builder's power formulas see the light's mean emission. */
static void normalise_map(light *l)
{
    size_t n = (size_t)l->map_w * (size_t)l->map_h;
    double sum[3] = {0, 0, 0};
    for (size_t i = 0; i < n; i++)
        for (int k = 0; k < 3; k++)
            sum[k] += (double)l->map[3 * i + k];
    float mean[3], inv[3];
    for (int k = 0; k < 3; k++) {
        mean[k] = (float)(sum[k] / (double)n);
        inv[k] = mean[k] > 0 ? 1.0f / mean[k] : 0.0f;
    }
    for (size_t i = 0; i < n; i++)
        for (int k = 0; k < 3; k++)
            l->map[3 * i + k] *= inv[k];
    l->L = v3_mul(l->L, v3(mean[0], mean[1], mean[2]));
}

static vec3 texel(const light *l, int x, int y)
{
    const float *t = &l->map[3 * ((size_t)y * (size_t)l->map_w + (size_t)x)];
    return v3(t[0], t[1], t[2]);
}

static int wrap_index(int i, int n)
{
    i %= n;
    return i < 0 ? i + n : i;
}

static int clamp_index(int i, int n)
{
    return i < 0 ? 0 : i >= n ? n - 1 : i;
}

/* Bilinear lookup at st in [0,1]^2 (texel centres at (i + 0.5) / n), as
 * pbrt-v3's MIPMap at level 0. s repeats if wrap_s (the phi of spherical
 * maps), else clamps; t clamps (pbrt-v3 repeats it too, which mixes the
 * poles of a spherical map: clamping is what the image means). */
static vec3 map_lookup(const light *l, vec2 st, bool wrap_s)
{
    if (!l->map)
        return v3s(1);
    if (!isfinite(st.x) || !isfinite(st.y))
        return v3s(0);
    float x = sl_clampf(st.x, -1.0f, 2.0f) * (float)l->map_w - 0.5f;
    float y = sl_clampf(st.y, -1.0f, 2.0f) * (float)l->map_h - 0.5f;
    float fx0 = floorf(x), fy0 = floorf(y);
    float dx = x - fx0, dy = y - fy0;
    int x0 = (int)fx0, y0 = (int)fy0;
    int xa = wrap_s ? wrap_index(x0, l->map_w) : clamp_index(x0, l->map_w);
    int xb = wrap_s ? wrap_index(x0 + 1, l->map_w) : clamp_index(x0 + 1, l->map_w);
    int ya = clamp_index(y0, l->map_h), yb = clamp_index(y0 + 1, l->map_h);
    vec3 top = v3_lerp(texel(l, xa, ya), texel(l, xb, ya), dx);
    vec3 bottom = v3_lerp(texel(l, xa, yb), texel(l, xb, yb), dx);
    return v3_lerp(top, bottom, dy);
}

/* pbrt-v3's spherical coordinates of a unit light-space direction, as
 * (phi / 2pi, theta / pi). theta by atan2: acos loses digits near the poles,
 * where the pdf divides by sin(theta). */
static vec2 spherical_st(vec3 w)
{
    float theta = atan2f(sqrtf(w.x * w.x + w.y * w.y), w.z);
    float phi = atan2f(w.y, w.x);
    if (phi < 0)
        phi += 2 * SL_PI;
    return v2(phi * SL_INV_2PI, theta * SL_INV_PI);
}

/* The sampling density of an environment map: per texel cell, the mean of the
 * bilinear radiance's luminance over the cell (weights 1/8, 3/4, 1/8 along
 * each axis), times sin(theta) at the cell's centre. Being the cell mean of a
 * continuous non-negative function, it is zero only where the radiance is,
 * so light sampling alone is unbiased. */
static sl_status build_env_distribution(light *l)
{
    int w = l->map_w, h = l->map_h;
    size_t n = (size_t)w * (size_t)h;
    float *lum = malloc(n * sizeof *lum);
    float *f = malloc(n * sizeof *f);
    if (!lum || !f) {
        free(lum);
        free(f);
        return error_at(l->loc, "out of memory for the environment map");
    }
    for (size_t i = 0; i < n; i++)
        lum[i] =
            v3_luminance(v3_mul(l->L, v3(l->map[3 * i], l->map[3 * i + 1], l->map[3 * i + 2])));
    static const float wt[3] = {0.125f, 0.75f, 0.125f};
    for (int y = 0; y < h; y++) {
        float sin_theta = sinf(SL_PI * ((float)y + 0.5f) / (float)h);
        for (int x = 0; x < w; x++) {
            float sum = 0;
            for (int b = -1; b <= 1; b++) {
                int yy = clamp_index(y + b, h);
                for (int a = -1; a <= 1; a++)
                    sum += wt[a + 1] * wt[b + 1] *
                           lum[(size_t)yy * (size_t)w + (size_t)wrap_index(x + a, w)];
            }
            f[(size_t)y * (size_t)w + (size_t)x] = sl_maxf(sum, 0.0f) * sin_theta;
        }
    }
    free(lum);
    sl_status st = distrib2d_init(&l->map_distrib, f, w, h);
    free(f);
    if (st != SL_OK)
        return error_at(l->loc, "cannot build the environment map's sampling distribution");
    return SL_OK;
}

/* ---- creation ---- */

/* A rotation taking dir to +z (pbrt-v3's dirToZ for spot lights). */
static transform dir_to_z(vec3 dir)
{
    frame fr = frame_from_normal(dir);
    transform t = transform_identity();
    vec3 rows[3] = {fr.s, fr.t, fr.n};
    for (int i = 0; i < 3; i++) {
        for (int j = 0; j < 3; j++) {
            t.m[i][j] = (double)v3_get(rows[i], j);
            t.inv[j][i] = t.m[i][j];
        }
    }
    return t;
}

static sl_status create_infinite(param_list *params, const transform *ctm, src_loc loc, vec3 scale,
                                 light *l)
{
    l->kind = LIGHT_INFINITE;
    l->L = v3_mul(params_get_rgb(params, "L", v3s(1)), scale);
    l->xf = *ctm;
    params_find(params, "samples");
    params_find(params, "nsamples");
    const char *name = params_get_string(params, "mapname", NULL);
    if (!name || !name[0])
        return SL_OK;
    if (load_map(l, name, loc) != SL_OK)
        return SL_ERROR;
    normalise_map(l);
    return build_env_distribution(l);
}

static sl_status create_projection(param_list *params, const transform *ctm, src_loc loc, light *l)
{
    l->kind = LIGHT_SPOT;
    l->projection = true;
    l->xf = *ctm;
    l->pos = transform_point(ctm, v3s(0));
    l->dir = v3_norm(transform_vector(ctm, v3(0, 0, 1)));
    float fov = params_get_float(params, "fov", 45.0f);
    if (!(fov > 0 && fov < 180)) {
        error_warn_at(loc, "projection fov %g is outside (0, 180); using 45", (double)fov);
        fov = 45;
    }
    const char *name = params_get_string(params, "mapname", NULL);
    if (name && name[0]) {
        if (load_map(l, name, loc) != SL_OK)
            return SL_ERROR;
        normalise_map(l);
    }
    float aspect = l->map ? (float)l->map_w / (float)l->map_h : 1.0f;
    l->screen_x = aspect > 1 ? aspect : 1;
    l->screen_y = aspect > 1 ? 1 : 1 / aspect;
    l->tan_half_fov = tanf(sl_radians(fov) * 0.5f);
    /* pbrt-v3's cone around the frustum, used only for the power. */
    float tan_diag = l->tan_half_fov * sqrtf(1 + 1 / (aspect * aspect));
    l->cos_total = l->cos_falloff = cosf(atanf(tan_diag));
    return SL_OK;
}

sl_status lights_create(const char *type, param_list *params, const transform *ctm, src_loc loc,
                        light *l, bool *supported)
{
    memset(l, 0, sizeof *l);
    l->loc = loc;
    l->shape = -1;
    l->xf = *ctm;
    *supported = true;
    vec3 scale = params_get_rgb(params, "scale", v3s(1));
    sl_status st = SL_OK;
    if (strcmp(type, "point") == 0) {
        /* pbrt-v3: Translate(from) * CTM, so "from" is added in world space. */
        l->kind = LIGHT_POINT;
        l->L = v3_mul(params_get_rgb(params, "I", v3s(1)), scale);
        vec3 from = params_get_point3(params, "from", v3s(0));
        l->pos = v3_add(transform_point(ctm, v3s(0)), from);
    } else if (strcmp(type, "spot") == 0) {
        vec3 from = params_get_point3(params, "from", v3s(0));
        vec3 to = params_get_point3(params, "to", v3(0, 0, 1));
        float cone = params_get_float(params, "coneangle", 30.0f);
        /* pbrt-v3 reads "conedeltaangle"; "conedelta" is kept for older files of ours. */
        float delta = params_find(params, "conedeltaangle")
                          ? params_get_float(params, "conedeltaangle", 5.0f)
                          : params_get_float(params, "conedelta", 5.0f);
        vec3 axis = v3_sub(to, from);
        if (!(v3_len2(axis) > 0)) {
            error_warn_at(loc, "spot light with \"from\" equal to \"to\"; pointing along +z");
            axis = v3(0, 0, 1);
        }
        l->kind = LIGHT_SPOT;
        l->L = v3_mul(params_get_rgb(params, "I", v3s(1)), scale);
        transform tr = transform_translate(from.x, from.y, from.z);
        transform z = dir_to_z(v3_norm(axis));
        transform zinv = transform_inverse(&z);
        transform a = transform_compose(ctm, &tr);
        l->xf = transform_compose(&a, &zinv);
        l->pos = transform_point(&l->xf, v3s(0));
        l->dir = v3_norm(transform_vector(&l->xf, v3(0, 0, 1)));
        l->cos_total = cosf(sl_radians(cone));
        l->cos_falloff = cosf(sl_radians(cone - delta));
    } else if (strcmp(type, "goniometric") == 0) {
        l->kind = LIGHT_POINT;
        l->goniometric = true;
        l->L = v3_mul(params_get_rgb(params, "I", v3s(1)), scale);
        l->pos = transform_point(ctm, v3s(0));
        const char *name = params_get_string(params, "mapname", NULL);
        if (name && name[0]) {
            st = load_map(l, name, loc);
            if (st == SL_OK)
                normalise_map(l);
        }
    } else if (strcmp(type, "projection") == 0) {
        l->L = v3_mul(params_get_rgb(params, "I", v3s(1)), scale);
        st = create_projection(params, ctm, loc, l);
    } else if (strcmp(type, "distant") == 0) {
        vec3 from = params_get_point3(params, "from", v3s(0));
        vec3 to = params_get_point3(params, "to", v3(0, 0, 1));
        l->kind = LIGHT_DISTANT;
        l->L = v3_mul(params_get_rgb(params, "L", v3s(1)), scale);
        l->dir = v3_norm(transform_vector(ctm, v3_sub(to, from)));
    } else if (strcmp(type, "infinite") == 0) {
        st = create_infinite(params, ctm, loc, scale, l);
    } else {
        error_warn_at(loc, "light \"%s\" is not supported; ignored", type);
        for (size_t i = 0; i < params->count; i++)
            params->items[i].used = true;
        *supported = false;
        return SL_OK;
    }
    if (st != SL_OK) {
        scene_light_free(l);
        return st;
    }
    params_report_unused(params, "LightSource");
    return SL_OK;
}

/* ---- evaluation ---- */

/* One light: what its distribution gives (func[0] / integral is exactly 1),
 * without the search and divisions. */
float lights_select_pdf(const scene *s, int l)
{
    if (s->nlights == 1)
        return l == 0 ? 1.0f : 0.0f;
    return s->nlights ? distrib1d_discrete_pdf(&s->light_select, l) : 0.0f;
}

int lights_select(const scene *s, float u, float *pdf)
{
    if (s->nlights == 0 || s->light_select.integral <= 0)
        return -1;
    if (s->nlights == 1) {
        if (pdf)
            *pdf = 1;
        return 0;
    }
    return distrib1d_sample_discrete(&s->light_select, u, pdf, NULL);
}

vec3 lights_area_le(const scene *s, int l, vec3 n, vec3 w)
{
    const light *li = &s->lights[l];
    if (li->twosided || v3_dot(n, w) > 0)
        return li->L;
    return v3s(0);
}

/* pbrt-v3's SpotLight::Falloff: smooth (delta^4) between the two cones. */
static float spot_falloff(const light *l, vec3 w)
{
    vec3 wl = v3_norm(transform_vector_inv(&l->xf, w));
    float c = wl.z;
    if (!(c >= l->cos_total))
        return 0;
    if (c > l->cos_falloff || !(l->cos_falloff > l->cos_total))
        return 1;
    float delta = (c - l->cos_total) / (l->cos_falloff - l->cos_total);
    return (delta * delta) * (delta * delta);
}

/* pbrt-v3's GonioPhotometricLight::Scale: the map's "up" is light-space +y. */
static vec3 goniometric_scale(const light *l, vec3 w)
{
    vec3 wp = v3_norm(transform_vector_inv(&l->xf, w));
    return map_lookup(l, spherical_st(v3(wp.x, wp.z, wp.y)), true);
}

/* pbrt-v3's ProjectionLight::Projection: the perspective image plane at z = 1. */
static vec3 projection_scale(const light *l, vec3 w)
{
    vec3 wl = transform_vector_inv(&l->xf, w);
    if (!(wl.z >= 1e-3f))
        return v3s(0);
    float px = wl.x / (wl.z * l->tan_half_fov), py = wl.y / (wl.z * l->tan_half_fov);
    if (!(fabsf(px) <= l->screen_x && fabsf(py) <= l->screen_y))
        return v3s(0);
    vec2 st = v2((px + l->screen_x) / (2 * l->screen_x), (py + l->screen_y) / (2 * l->screen_y));
    return map_lookup(l, st, false);
}

vec3 lights_intensity(const light *l, vec3 w)
{
    if (l->goniometric)
        return v3_mul(l->L, goniometric_scale(l, w));
    if (l->projection)
        return v3_mul(l->L, projection_scale(l, w));
    if (l->kind == LIGHT_SPOT)
        return v3_scale(l->L, spot_falloff(l, w));
    return l->L;
}

vec3 lights_infinite_le(const light *l, vec3 d)
{
    if (!l->map)
        return l->L;
    vec3 wl = v3_norm(transform_vector_inv(&l->xf, d));
    return v3_mul(l->L, map_lookup(l, spherical_st(wl), true));
}

float lights_infinite_dir_pdf(const light *l, vec3 d)
{
    if (!l->map)
        return SL_INV_4PI;
    vec3 wl = v3_norm(transform_vector_inv(&l->xf, d));
    vec2 st = spherical_st(wl);
    float sin_theta = sqrtf(wl.x * wl.x + wl.y * wl.y);
    if (!(sin_theta > 0))
        return 0;
    return distrib2d_pdf(&l->map_distrib, st) / (2 * SL_PI * SL_PI * sin_theta);
}

vec3 lights_escaped(const scene *s, vec3 d)
{
    if (s->infinite_light < 0)
        return v3s(0);
    return lights_infinite_le(&s->lights[s->infinite_light], d);
}

float lights_infinite_pdf(const scene *s, vec3 d)
{
    if (s->infinite_light < 0)
        return 0;
    return lights_infinite_dir_pdf(&s->lights[s->infinite_light], d);
}

/* A direction towards infinite light l with its solid-angle pdf; false if none. */
static bool sample_infinite(const light *l, vec2 u, vec3 *wi, float *pdf)
{
    if (!l->map) {
        *wi = sampling_uniform_sphere(u);
        *pdf = SL_INV_4PI;
        return true;
    }
    float pdf_uv;
    vec2 st = distrib2d_sample_continuous(&l->map_distrib, u, &pdf_uv);
    float theta = st.y * SL_PI, phi = st.x * 2 * SL_PI;
    float sin_theta = sinf(theta);
    if (!(pdf_uv > 0) || !(sin_theta > 0))
        return false;
    vec3 wl = v3(sin_theta * cosf(phi), sin_theta * sinf(phi), cosf(theta));
    *wi = v3_norm(transform_vector(&l->xf, wl));
    *pdf = pdf_uv / (2 * SL_PI * SL_PI * sin_theta);
    return isfinite(*pdf);
}

bool lights_sample_infinite(const light *l, vec2 u, vec3 *wi, vec3 *L, float *pdf)
{
    if (!sample_infinite(l, u, wi, pdf))
        return false;
    *L = lights_infinite_le(l, *wi);
    return !v3_is_black(*L);
}

sl_status lights_cache_normals(light *l, const shape *sh)
{
    free(l->tri_n);
    l->tri_n = malloc((sh->ntris ? sh->ntris : 1) * sizeof *l->tri_n);
    if (!l->tri_n)
        return error_msg("out of memory");
    for (size_t t = 0; t < sh->ntris; t++) {
        /* surface_triangle_normal turns the face normal towards the
         * interpolated shading normal; that side is fixed over the triangle
         * when all three vertex normals lie on it. */
        vec3 ng = surface_triangle_normal(sh, t, 1.0f / 3, 1.0f / 3, NULL);
        bool fixed = true;
        if (sh->N) {
            const uint32_t *idx = &sh->indices[3 * t];
            int pos = 0, neg = 0;
            for (int k = 0; k < 3; k++) {
                const float *n = &sh->N[3 * idx[k]];
                float d = v3_dot(ng, v3(n[0], n[1], n[2]));
                pos += d > 0;
                neg += d < 0;
            }
            fixed = pos == 3 || neg == 3;
        }
        l->tri_n[t] = fixed ? ng : v3(NAN, 0, 0);
    }
    return SL_OK;
}

/* A point of a packed mesh light (tri_pack): no index or vertex buffer loads. */
static inline void sample_packed_point(const shape *sh, const light *li, vec2 u, vec3 *p, vec3 *n)
{
    float ur;
    int t = distrib1d_sample_discrete(&li->tris, u.x, NULL, &ur);
    vec2 b = sampling_uniform_triangle(v2(ur, u.y));
    const float *q = &li->tri_pack[12 * (size_t)t];
    float b0 = b.x, b1 = b.y, b2 = 1 - b.x - b.y;
    vec3 p0 = v3(q[0], q[1], q[2]), p1 = v3(q[3], q[4], q[5]), p2 = v3(q[6], q[7], q[8]);
    *p = v3_add(v3_add(v3_scale(p0, b0), v3_scale(p1, b1)), v3_scale(p2, b2));
    *n = q[9] == q[9] ? v3(q[9], q[10], q[11])
                      : surface_triangle_normal(sh, (size_t)t, b1, b2, NULL);
}

/* sample_area_point for lights without packed triangles: large meshes,
 * spheres and disks. */
__attribute__((noinline)) static void sample_area_point_other(const scene *s, const light *li,
                                                              vec2 u, vec3 *p, vec3 *n)
{
    const shape *sh = &s->shapes[li->shape];
    if (sh->kind == SHAPE_MESH) {
        float ur;
        int t = distrib1d_sample_discrete(&li->tris, u.x, NULL, &ur);
        vec2 b = sampling_uniform_triangle(v2(ur, u.y));
        const uint32_t *idx = &sh->indices[3 * t];
        float b0 = b.x, b1 = b.y, b2 = 1 - b.x - b.y;
        vec3 p0 = v3(sh->P[3 * idx[0]], sh->P[3 * idx[0] + 1], sh->P[3 * idx[0] + 2]);
        vec3 p1 = v3(sh->P[3 * idx[1]], sh->P[3 * idx[1] + 1], sh->P[3 * idx[1] + 2]);
        vec3 p2 = v3(sh->P[3 * idx[2]], sh->P[3 * idx[2] + 1], sh->P[3 * idx[2] + 2]);
        *p = v3_add(v3_add(v3_scale(p0, b0), v3_scale(p1, b1)), v3_scale(p2, b2));
        vec3 cached = li->tri_n ? li->tri_n[t] : v3(NAN, 0, 0);
        *n = cached.x == cached.x ? cached : surface_triangle_normal(sh, (size_t)t, b1, b2, NULL);
        return;
    }
    vec3 po, no;
    if (sh->kind == SHAPE_SPHERE) {
        no = sampling_uniform_sphere(u);
        po = v3_scale(no, sh->radius);
    } else {
        vec2 d = sampling_concentric_disk(u);
        /* Uniform on the annulus: radius from the area-preserving map. */
        float r2 = sh->inner_radius * sh->inner_radius;
        float dr = sqrtf(r2 + (sh->radius * sh->radius - r2) * (d.x * d.x + d.y * d.y));
        float len = sqrtf(d.x * d.x + d.y * d.y);
        po = len > 0 ? v3(d.x / len * dr, d.y / len * dr, sh->height) : v3(0, 0, sh->height);
        no = v3(0, 0, 1);
    }
    *p = transform_point(&sh->xf, po);
    *n = v3_norm(transform_normal(&sh->xf, no));
    if (sh->flip)
        *n = v3_neg(*n);
}

/* A point on an area light, uniform by area, with its outside normal. The
 * packed case is inline (it is on every light sample's path of the usual
 * scenes), the rest a call. */
static inline void sample_area_point(const scene *s, const light *li, vec2 u, vec3 *p, vec3 *n)
{
    if (li->tri_pack)
        sample_packed_point(&s->shapes[li->shape], li, u, p, n);
    else
        sample_area_point_other(s, li, u, p, n);
}

/* The solid-angle density of a point uniform on a light of this area, seen
 * along d (either sign) with dist2 = |d|^2 and len = |d|; 0 edge-on. */
static inline float area_density(float area, vec3 n, vec3 d, float dist2, float len)
{
    float cos_l = fabsf(v3_dot(n, d)) / len;
    if (!(cos_l > 0) || !(area > 0))
        return 0;
    return dist2 / (cos_l * area);
}

float lights_area_pdf(const scene *s, int l, vec3 p, vec3 on, vec3 n)
{
    vec3 d = v3_sub(on, p);
    float dist2 = v3_len2(d);
    return area_density(s->shapes[s->lights[l].shape].area, n, d, dist2, sqrtf(dist2));
}

void lights_area_point(const scene *s, int l, vec2 u, vec3 *p, vec3 *n)
{
    sample_area_point(s, &s->lights[l], u, p, n);
}

/* lights_area_le and lights_area_pdf with the same operations, sharing the
 * distance and its square root, all in locals before anything is written
 * (stores to *out could alias the scene for the compiler). Inlined into
 * lights_sample, which is on every shading point's path. */
static inline bool area_toward(const scene *s, int l, vec3 at, vec3 p, vec3 n, light_sample *out)
{
    const light *li = &s->lights[l];
    vec3 d = v3_sub(p, at);
    float dist2 = v3_len2(d);
    if (!(dist2 > 0))
        return false;
    float len = sqrtf(dist2);
    vec3 wi = v3_scale(d, 1.0f / len);
    if (!li->twosided && !(v3_dot(n, v3_neg(wi)) > 0))
        return false;
    vec3 L = li->L;
    if (v3_is_black(L))
        return false;
    float pdf = area_density(s->shapes[li->shape].area, n, d, dist2, len);
    if (!(pdf > 0) || !isfinite(pdf))
        return false;
    out->wi = wi;
    out->L = L;
    out->pdf = pdf;
    out->delta = false;
    out->p = p;
    out->n = n;
    return true;
}

bool lights_area_toward(const scene *s, int l, vec3 at, vec3 p, vec3 n, light_sample *out)
{
    return area_toward(s, l, at, p, n, out);
}

/* The same operations as area_toward, without writing a sample. */
static inline double area_weight(const scene *s, int l, vec3 at, vec3 p, vec3 n)
{
    vec3 d = v3_sub(p, at);
    float dist2 = v3_len2(d);
    if (!(dist2 > 0))
        return 0;
    const light *li = &s->lights[l];
    vec3 wi = v3_scale(d, 1.0f / sqrtf(dist2));
    if (!li->twosided && !(v3_dot(n, v3_neg(wi)) > 0))
        return 0;
    if (v3_is_black(li->L))
        return 0;
    float pdf = lights_area_pdf(s, l, at, p, n);
    if (!(pdf > 0) || !isfinite(pdf))
        return 0;
    return (double)v3_avg(li->L) / (double)pdf;
}

#if defined(__SSE2__)
/* Four consecutive vec3 (12 floats) as their x, y and z lanes. */
static inline void load_transposed(const vec3 *v, __m128 *x, __m128 *y, __m128 *z)
{
    _Static_assert(sizeof(vec3) == 3 * sizeof(float), "vec3 is three packed floats");
    const float *f = &v[0].x;
    __m128 a = _mm_loadu_ps(f), b = _mm_loadu_ps(f + 4), c = _mm_loadu_ps(f + 8);
    /* a = x0 y0 z0 x1, b = y1 z1 x2 y2, c = z2 x3 y3 z3 */
    __m128 xa = _mm_shuffle_ps(a, a, _MM_SHUFFLE(3, 3, 0, 0)),
           xb = _mm_shuffle_ps(b, c, _MM_SHUFFLE(1, 1, 2, 2));
    __m128 ya = _mm_shuffle_ps(a, b, _MM_SHUFFLE(0, 0, 1, 1)),
           yb = _mm_shuffle_ps(b, c, _MM_SHUFFLE(2, 2, 3, 3));
    __m128 za = _mm_shuffle_ps(a, b, _MM_SHUFFLE(1, 1, 2, 2)),
           zb = _mm_shuffle_ps(c, c, _MM_SHUFFLE(3, 3, 0, 0));
    *x = _mm_shuffle_ps(xa, xb, _MM_SHUFFLE(2, 0, 2, 0));
    *y = _mm_shuffle_ps(ya, yb, _MM_SHUFFLE(2, 0, 2, 0));
    *z = _mm_shuffle_ps(za, zb, _MM_SHUFFLE(2, 0, 2, 0));
}

/* sum plus the weights of lanes lo (0, 1) then hi (2, 3) where ok; the others
 * add +0, which leaves the sum (never -0) as it is. */
static inline double add_weights(double sum, __m128d lo, __m128d hi, __m128 ok)
{
    __m128d inf = _mm_set1_pd(INFINITY), zero = _mm_setzero_pd();
    __m128d ok_lo = _mm_castps_pd(_mm_unpacklo_ps(ok, ok)),
            ok_hi = _mm_castps_pd(_mm_unpackhi_ps(ok, ok));
    ok_lo = _mm_and_pd(ok_lo, _mm_and_pd(_mm_cmpgt_pd(lo, zero), _mm_cmplt_pd(lo, inf)));
    ok_hi = _mm_and_pd(ok_hi, _mm_and_pd(_mm_cmpgt_pd(hi, zero), _mm_cmplt_pd(hi, inf)));
    lo = _mm_and_pd(lo, ok_lo);
    hi = _mm_and_pd(hi, ok_hi);
    sum += _mm_cvtsd_f64(lo);
    sum += _mm_cvtsd_f64(_mm_unpackhi_pd(lo, lo));
    sum += _mm_cvtsd_f64(hi);
    sum += _mm_cvtsd_f64(_mm_unpackhi_pd(hi, hi));
    return sum;
}

/* area_weight for the four points i..i+3 added to sum in order of i: the
 * same operations in the same order per lane (SSE's are correctly rounded
 * like the scalar ones, under the same MXCSR), the weights in double. Lights
 * whose radiance is black or area not positive never get here. */
static inline double area_weight4(const light *li, float area, double avg, const vec3 *at,
                                  const vec3 *p, const vec3 *n, double sum)
{
    __m128 ax, ay, az, px, py, pz, nx, ny, nz;
    load_transposed(at, &ax, &ay, &az);
    load_transposed(p, &px, &py, &pz);
    load_transposed(n, &nx, &ny, &nz);
    __m128 dx = _mm_sub_ps(px, ax), dy = _mm_sub_ps(py, ay), dz = _mm_sub_ps(pz, az);
    __m128 zero = _mm_setzero_ps(), sign = _mm_set1_ps(-0.0f);
    __m128 dist2 =
        _mm_add_ps(_mm_add_ps(_mm_mul_ps(dx, dx), _mm_mul_ps(dy, dy)), _mm_mul_ps(dz, dz));
    __m128 ok = _mm_cmpgt_ps(dist2, zero);
    __m128 len = _mm_sqrt_ps(dist2);
    if (!li->twosided) {
        __m128 r = _mm_div_ps(_mm_set1_ps(1.0f), len);
        __m128 wx = _mm_xor_ps(_mm_mul_ps(dx, r), sign), wy = _mm_xor_ps(_mm_mul_ps(dy, r), sign),
               wz = _mm_xor_ps(_mm_mul_ps(dz, r), sign);
        __m128 facing =
            _mm_add_ps(_mm_add_ps(_mm_mul_ps(nx, wx), _mm_mul_ps(ny, wy)), _mm_mul_ps(nz, wz));
        ok = _mm_and_ps(ok, _mm_cmpgt_ps(facing, zero));
    }
    __m128 nd = _mm_add_ps(_mm_add_ps(_mm_mul_ps(nx, dx), _mm_mul_ps(ny, dy)), _mm_mul_ps(nz, dz));
    __m128 cos_l = _mm_div_ps(_mm_andnot_ps(sign, nd), len);
    __m128 pdf = _mm_div_ps(dist2, _mm_mul_ps(cos_l, _mm_set1_ps(area)));
    ok = _mm_and_ps(ok, _mm_cmpgt_ps(cos_l, zero));
    ok = _mm_and_ps(ok,
                    _mm_and_ps(_mm_cmpgt_ps(pdf, zero), _mm_cmplt_ps(pdf, _mm_set1_ps(INFINITY))));
    __m128d a = _mm_set1_pd(avg);
    __m128d lo = _mm_div_pd(a, _mm_cvtps_pd(pdf)),
            hi = _mm_div_pd(a, _mm_cvtps_pd(_mm_movehl_ps(pdf, pdf)));
    return add_weights(sum, lo, hi, ok);
}
#endif

double lights_area_weight_sum(const scene *s, int l, const vec3 *at, const vec3 *p, const vec3 *n,
                              int count)
{
    double sum = 0;
    int i = 0;
#if defined(__SSE2__)
    const light *li = &s->lights[l];
    float area = s->shapes[li->shape].area;
    if (v3_is_black(li->L) || !(area > 0))
        return 0; /* area_weight is 0 for every point */
    double avg = (double)v3_avg(li->L);
    for (; i + 4 <= count; i += 4)
        sum = area_weight4(li, area, avg, &at[i], &p[i], &n[i], sum);
#endif
    for (; i < count; i++) {
        double v = area_weight(s, l, at[i], p[i], n[i]);
        if (isfinite(v) && v > 0)
            sum += v;
    }
    return sum;
}

static inline bool sample_unshadowed(const scene *s, int l, vec3 at, vec2 u, light_sample *out)
{
    const light *li = &s->lights[l];
    switch (li->kind) {
    case LIGHT_POINT:
    case LIGHT_SPOT: {
        vec3 d = v3_sub(li->pos, at);
        float dist2 = v3_len2(d);
        if (!(dist2 > 0))
            return false;
        out->wi = v3_scale(d, 1.0f / sqrtf(dist2));
        out->L = v3_scale(lights_intensity(li, v3_neg(out->wi)), 1.0f / dist2);
        if (v3_is_black(out->L))
            return false;
        out->pdf = 1;
        out->delta = true;
        out->p = li->pos;
        out->n = v3s(0);
        return true;
    }
    case LIGHT_DISTANT:
        out->wi = v3_neg(li->dir);
        out->L = li->L;
        out->pdf = 1;
        out->delta = true;
        out->p = v3_add(at, v3_scale(out->wi, 2 * lights_scene_radius(s, &(vec3){0})));
        out->n = v3_neg(out->wi);
        return true;
    case LIGHT_INFINITE:
        if (!lights_sample_infinite(li, u, &out->wi, &out->L, &out->pdf))
            return false;
        out->delta = false;
        out->p = v3_add(at, v3_scale(out->wi, 2 * lights_scene_radius(s, &(vec3){0})));
        out->n = v3_neg(out->wi);
        return true;
    case LIGHT_AREA: {
        vec3 p, n;
        sample_area_point(s, li, u, &p, &n);
        return area_toward(s, l, at, p, n, out);
    }
    }
    return false;
}

bool lights_sample_unshadowed(const scene *s, int l, vec3 at, vec2 u, light_sample *out)
{
    return sample_unshadowed(s, l, at, u, out);
}

bool lights_sample(const scene *s, int l, const surface *sf, vec2 u, light_sample *out)
{
    if (!sample_unshadowed(s, l, sf->p, u, out))
        return false;
    light_kind k = s->lights[l].kind;
    if (k == LIGHT_DISTANT || k == LIGHT_INFINITE)
        out->shadow = surface_spawn_inf(sf, out->wi, INFINITY);
    else
        out->shadow = surface_spawn_to(sf, out->p, out->n);
    return true;
}

/* Lights with more triangles sample through the mesh's buffers: the copy
 * (48 bytes a triangle) would mostly duplicate a large emissive mesh. */
#define LIGHTS_PACK_MAX 4096

static sl_status pack_triangles(light *l, const shape *sh)
{
    free(l->tri_pack);
    l->tri_pack = NULL;
    if (sh->ntris == 0 || sh->ntris > LIGHTS_PACK_MAX)
        return SL_OK;
    l->tri_pack = malloc(sh->ntris * 12 * sizeof *l->tri_pack);
    if (!l->tri_pack)
        return error_msg("out of memory");
    for (size_t t = 0; t < sh->ntris; t++) {
        float *q = &l->tri_pack[12 * t];
        for (int k = 0; k < 3; k++)
            memcpy(&q[3 * k], &sh->P[3 * (size_t)sh->indices[3 * t + (size_t)k]], 3 * sizeof *q);
        q[9] = l->tri_n[t].x;
        q[10] = l->tri_n[t].y;
        q[11] = l->tri_n[t].z;
    }
    return SL_OK;
}

/* The triangle distribution by area, the cached normals and the packed
 * triangles of a mesh area light. */
static sl_status prepare_area_mesh(light *l, const shape *sh)
{
    float *areas = malloc((sh->ntris ? sh->ntris : 1) * sizeof *areas);
    if (!areas)
        return error_msg("out of memory");
    for (size_t t = 0; t < sh->ntris; t++)
        areas[t] = shapes_triangle_area(sh, t);
    sl_status st = distrib1d_init(&l->tris, areas, (int)sh->ntris);
    free(areas);
    if (st == SL_OK)
        st = lights_cache_normals(l, sh);
    if (st == SL_OK)
        st = pack_triangles(l, sh);
    return st;
}

sl_status lights_prepare(scene *s, float world_radius)
{
    float *power = malloc((size_t)(s->nlights ? s->nlights : 1) * sizeof *power);
    if (!power)
        return error_msg("out of memory");
    for (int i = 0; i < s->nlights; i++) {
        light *l = &s->lights[i];
        float lum = fmaxf(v3_avg(l->L), 0.0f);
        switch (l->kind) {
        case LIGHT_POINT:
            l->power = 4 * SL_PI * lum;
            break;
        case LIGHT_SPOT:
            l->power = 2 * SL_PI * lum * (1 - 0.5f * (l->cos_falloff + l->cos_total));
            break;
        case LIGHT_DISTANT:
        case LIGHT_INFINITE:
            l->power = SL_PI * world_radius * world_radius * lum;
            break;
        case LIGHT_AREA: {
            shape *sh = &s->shapes[l->shape];
            if (sh->kind == SHAPE_MESH && prepare_area_mesh(l, sh) != SL_OK) {
                free(power);
                return SL_ERROR;
            }
            l->power = SL_PI * (l->twosided ? 2 : 1) * sh->area * lum;
            break;
        }
        }
        power[i] = isfinite(l->power) ? l->power : 0;
    }
    sl_status st = SL_OK;
    if (s->nlights > 0)
        st = distrib1d_init(&s->light_select, power, s->nlights);
    free(power);
    return st;
}

float lights_scene_radius(const scene *s, vec3 *center)
{
    *center = v3_scale(v3_add(s->bounds_min, s->bounds_max), 0.5f);
    float r = 0.5f * v3_len(v3_sub(s->bounds_max, s->bounds_min));
    return r > 0 && isfinite(r) ? r : 1.0f;
}

/* A unit vector perpendicular to the unit vector w, and a third one. */
static void basis(vec3 w, vec3 *a, vec3 *b)
{
    frame f = frame_from_normal(w);
    *a = frame_to_world(&f, v3(1, 0, 0));
    *b = frame_to_world(&f, v3(0, 1, 0));
}

/* An origin on the disk of the scene's radius perpendicular to the travel
 * direction d, outside the scene. */
static vec3 disk_origin(const scene *s, vec3 d, vec2 u, float *pdf_pos)
{
    vec3 c, a, b;
    float r = lights_scene_radius(s, &c);
    basis(d, &a, &b);
    vec2 k = sampling_concentric_disk(u);
    *pdf_pos = 1 / (SL_PI * r * r);
    return v3_add(v3_add(c, v3_scale(d, -r)), v3_add(v3_scale(a, k.x * r), v3_scale(b, k.y * r)));
}

bool lights_sample_emission(const scene *s, int l, vec2 u_pos, vec2 u_dir, light_emission *out)
{
    const light *li = &s->lights[l];
    memset(out, 0, sizeof *out);
    switch (li->kind) {
    case LIGHT_POINT:
    case LIGHT_SPOT: {
        vec3 w;
        if (li->kind == LIGHT_SPOT) {
            w = v3_norm(transform_vector(&li->xf, sampling_uniform_cone(u_dir, li->cos_total)));
            out->pdf_dir = sampling_uniform_cone_pdf(li->cos_total);
        } else {
            w = sampling_uniform_sphere(u_dir);
            out->pdf_dir = sampling_uniform_sphere_pdf();
        }
        out->r = (ray){li->pos, w, 0, INFINITY};
        out->n = w;
        out->Le = lights_intensity(li, w);
        out->pdf_pos = 1;
        break;
    }
    case LIGHT_DISTANT: {
        vec3 d = v3_norm(li->dir);
        out->r = (ray){disk_origin(s, d, u_pos, &out->pdf_pos), d, 0, INFINITY};
        out->n = d;
        out->Le = li->L;
        out->pdf_dir = 1;
        break;
    }
    case LIGHT_INFINITE: {
        vec3 wi, L;
        float pdf;
        if (!lights_sample_infinite(li, u_dir, &wi, &L, &pdf))
            return false;
        vec3 d = v3_neg(wi);
        out->r = (ray){disk_origin(s, d, u_pos, &out->pdf_pos), d, 0, INFINITY};
        out->n = d;
        out->Le = L;
        out->pdf_dir = pdf;
        break;
    }
    case LIGHT_AREA: {
        vec3 p, n;
        sample_area_point(s, li, u_pos, &p, &n);
        const shape *sh = &s->shapes[li->shape];
        if (!(sh->area > 0))
            return false;
        float side = 1;
        vec2 u = u_dir;
        if (li->twosided) {
            /* Either side with probability 1/2, u.x reused. */
            side = u.x < 0.5f ? 1.0f : -1.0f;
            u.x = sl_minf(u.x < 0.5f ? 2 * u.x : 2 * u.x - 1, 0x1.fffffep-1f);
        }
        vec3 nn = v3_scale(n, side);
        frame f = frame_from_normal(nn);
        vec3 w = frame_to_world(&f, sampling_cosine_hemisphere(u));
        float c = v3_dot(w, nn);
        out->pdf_dir = sampling_cosine_hemisphere_pdf(c) * (li->twosided ? 0.5f : 1.0f);
        out->pdf_pos = 1 / sh->area;
        /* The origin sits on the surface: the first query skips it by offset. */
        vec3 off = v3_scale(nn, 1e-4f * (1 + fabsf(p.x) + fabsf(p.y) + fabsf(p.z)));
        out->r = (ray){v3_add(p, off), w, 0, INFINITY};
        out->n = n;
        out->Le = lights_area_le(s, l, n, w);
        break;
    }
    }
    return out->pdf_pos > 0 && out->pdf_dir > 0 && !v3_is_black(out->Le) &&
           v3_is_finite(out->r.d) && v3_is_finite(out->r.o);
}

void lights_emission_pdf(const scene *s, int l, vec3 n, vec3 w, float *pdf_pos, float *pdf_dir)
{
    const light *li = &s->lights[l];
    *pdf_pos = *pdf_dir = 0;
    vec3 c;
    float r = 0;
    switch (li->kind) {
    case LIGHT_POINT:
        *pdf_pos = 1;
        *pdf_dir = sampling_uniform_sphere_pdf();
        return;
    case LIGHT_SPOT: {
        *pdf_pos = 1;
        vec3 wl = v3_norm(transform_vector_inv(&li->xf, w));
        *pdf_dir = wl.z >= li->cos_total ? sampling_uniform_cone_pdf(li->cos_total) : 0;
        return;
    }
    case LIGHT_DISTANT:
        r = lights_scene_radius(s, &c);
        *pdf_pos = 1 / (SL_PI * r * r);
        *pdf_dir = 0;
        return;
    case LIGHT_INFINITE:
        r = lights_scene_radius(s, &c);
        *pdf_pos = 1 / (SL_PI * r * r);
        *pdf_dir = lights_infinite_dir_pdf(li, v3_neg(w));
        return;
    case LIGHT_AREA: {
        const shape *sh = &s->shapes[li->shape];
        float cw = v3_dot(n, w);
        if (!(sh->area > 0) || (!li->twosided && !(cw > 0)))
            return;
        *pdf_pos = 1 / sh->area;
        *pdf_dir = fabsf(cw) * SL_INV_PI * (li->twosided ? 0.5f : 1.0f);
        return;
    }
    }
}
