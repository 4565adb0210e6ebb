#include "shading/textures.h"

#include <errno.h>
#include <limits.h>
#include <pthread.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "base/fileio.h"
#include "io/image.h"
#include "io/image_cache.h"

/* Textures only refer to earlier ones, so chains are short; the bound only
 * keeps a corrupted record from recursing without end. */
#define TEX_MAX_DEPTH 64
/* More octaves than this add nothing visible (1.99^32 > 1e9) and would only
 * cost time. */
#define TEX_MAX_OCTAVES 32

static bool tex_valid(const scene *s, int tex)
{
    return s && tex >= 0 && tex < s->ntextures;
}

/* ---- Perlin noise (pbrt-v3, 10.6.1) ---- */

static int perm[512];
static pthread_once_t perm_once = PTHREAD_ONCE_INIT;

static uint64_t splitmix64(uint64_t *x)
{
    uint64_t z = (*x += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
}

/* A fixed-seed Fisher-Yates shuffle of 0..255, repeated once so that the
 * nested lookups perm[perm[perm[x] + y] + z] need no wrapping. */
static void perm_init(void)
{
    uint64_t seed = 0x5eed5eed2019ull;
    for (int i = 0; i < 256; i++)
        perm[i] = i;
    for (int i = 255; i > 0; i--) {
        int j = (int)(splitmix64(&seed) % (uint64_t)(i + 1));
        int tmp = perm[i];
        perm[i] = perm[j];
        perm[j] = tmp;
    }
    for (int i = 0; i < 256; i++)
        perm[256 + i] = perm[i];
}

/* Dot product of the offset with one of Perlin's 12 cube-edge gradients
 * (16 entries with 4 repeated), chosen by hashing the lattice point. */
static float grad(int x, int y, int z, float dx, float dy, float dz)
{
    int h = perm[perm[perm[x] + y] + z] & 15;
    float u = h < 8 || h == 12 || h == 13 ? dx : dy;
    float v = h < 4 || h == 12 || h == 13 ? dy : dz;
    return ((h & 1) ? -u : u) + ((h & 2) ? -v : v);
}

static float noise_weight(float t)
{
    float t3 = t * t * t;
    return t3 * (t * (6.0f * t - 15.0f) + 10.0f);
}

static float lerpf(float t, float a, float b)
{
    return a + t * (b - a);
}

/* Lattice cell (mod 256) and offset of one coordinate; huge or non-finite
 * coordinates get offset 0 instead of an overflowing conversion. */
static int cell(float v, float *d)
{
    float f = floorf(v);
    if (!isfinite(f)) {
        *d = 0.0f;
        return 0;
    }
    *d = v - f;
    int c = (int)fmodf(f, 256.0f);
    return c < 0 ? c + 256 : c;
}

static float noise3(float x, float y, float z)
{
    float dx, dy, dz;
    int ix = cell(x, &dx), iy = cell(y, &dy), iz = cell(z, &dz);
    if (!(dx >= 0.0f && dx < 1.0f && dy >= 0.0f && dy < 1.0f && dz >= 0.0f && dz < 1.0f))
        return 0.0f; /* NaN input */
    float w000 = grad(ix, iy, iz, dx, dy, dz);
    float w100 = grad(ix + 1, iy, iz, dx - 1, dy, dz);
    float w010 = grad(ix, iy + 1, iz, dx, dy - 1, dz);
    float w110 = grad(ix + 1, iy + 1, iz, dx - 1, dy - 1, dz);
    float w001 = grad(ix, iy, iz + 1, dx, dy, dz - 1);
    float w101 = grad(ix + 1, iy, iz + 1, dx - 1, dy, dz - 1);
    float w011 = grad(ix, iy + 1, iz + 1, dx, dy - 1, dz - 1);
    float w111 = grad(ix + 1, iy + 1, iz + 1, dx - 1, dy - 1, dz - 1);
    float wx = noise_weight(dx), wy = noise_weight(dy), wz = noise_weight(dz);
    float y0 = lerpf(wy, lerpf(wx, w000, w100), lerpf(wx, w010, w110));
    float y1 = lerpf(wy, lerpf(wx, w001, w101), lerpf(wx, w011, w111));
    return lerpf(wz, y0, y1);
}

float textures_noise(vec3 p)
{
    pthread_once(&perm_once, perm_init);
    return noise3(p.x, p.y, p.z);
}

static float smooth_step(float lo, float hi, float v)
{
    float t = sl_clampf((v - lo) / (hi - lo), 0.0f, 1.0f);
    return t * t * (3.0f - 2.0f * t);
}

/* Octaves the footprint allows: one per halving of the largest footprint
 * length below 1/2 (pbrt-v3); all of them without a footprint. */
static float octaves_for(vec3 dpdx, vec3 dpdy, int octaves)
{
    float len2 = sl_maxf(v3_len2(dpdx), v3_len2(dpdy));
    float n = len2 > 0.0f ? -1.0f - 0.5f * log2f(len2) : (float)octaves;
    return sl_clampf(n, 0.0f, (float)octaves);
}

float textures_fbm(vec3 p, vec3 dpdx, vec3 dpdy, float omega, int octaves)
{
    pthread_once(&perm_once, perm_init);
    float n = octaves_for(dpdx, dpdy, octaves);
    int ni = (int)floorf(n);
    float sum = 0.0f, lambda = 1.0f, o = 1.0f;
    for (int i = 0; i < ni; i++) {
        sum += o * noise3(lambda * p.x, lambda * p.y, lambda * p.z);
        lambda *= 1.99f;
        o *= omega;
    }
    sum += o * smooth_step(0.3f, 0.7f, n - (float)ni) *
           noise3(lambda * p.x, lambda * p.y, lambda * p.z);
    return sum;
}

float textures_turbulence(vec3 p, vec3 dpdx, vec3 dpdy, float omega, int octaves)
{
    pthread_once(&perm_once, perm_init);
    float n = octaves_for(dpdx, dpdy, octaves);
    int ni = (int)floorf(n);
    float sum = 0.0f, lambda = 1.0f, o = 1.0f;
    for (int i = 0; i < ni; i++) {
        sum += o * fabsf(noise3(lambda * p.x, lambda * p.y, lambda * p.z));
        lambda *= 1.99f;
        o *= omega;
    }
    /* Octaves cut by the footprint count as their average |noise|, 0.2. */
    sum += o * lerpf(smooth_step(0.3f, 0.7f, n - (float)ni), 0.2f,
                     fabsf(noise3(lambda * p.x, lambda * p.y, lambda * p.z)));
    for (int i = ni; i < octaves; i++) {
        sum += o * 0.2f;
        o *= omega;
    }
    return sum;
}

/* ---- mappings ---- */

/* Unit steps across the surface along the tangents, footprint long: the
 * ray-cone stand-ins for pbrt's dp/dx and dp/dy. Zero without a footprint. */
static void footprint_steps(const texture_ctx *c, vec3 *dx, vec3 *dy)
{
    float fp = isfinite(c->footprint) && c->footprint > 0.0f ? c->footprint : 0.0f;
    float lu = v3_len(c->dpdu), lv = v3_len(c->dpdv);
    *dx = lu > 0.0f ? v3_scale(c->dpdu, fp / lu) : v3s(0.0f);
    *dy = lv > 0.0f ? v3_scale(c->dpdv, fp / lv) : v3s(0.0f);
    if (!v3_is_finite(*dx))
        *dx = v3s(0.0f);
    if (!v3_is_finite(*dy))
        *dy = v3s(0.0f);
}

static vec2 sphere_st(const texture *t, vec3 p)
{
    vec3 v = v3_norm(transform_point_inv(&t->xf, p));
    float theta = acosf(sl_clampf(v.z, -1.0f, 1.0f));
    float phi = atan2f(v.y, v.x);
    if (phi < 0.0f)
        phi += 2.0f * SL_PI;
    return v2(theta * SL_INV_PI, phi * SL_INV_2PI);
}

static vec2 cylinder_st(const texture *t, vec3 p)
{
    vec3 v = v3_norm(transform_point_inv(&t->xf, p));
    return v2((SL_PI + atan2f(v.y, v.x)) * SL_INV_2PI, v.z);
}

/* The change of t across the 0/1 seam of the angle is the short way round. */
static float seam(float d)
{
    if (d > 0.5f)
        return 1.0f - d;
    if (d < -0.5f)
        return -(d + 1.0f);
    return d;
}

static float max_abs4(vec2 a, vec2 b)
{
    return sl_maxf(sl_maxf(fabsf(a.x), fabsf(a.y)), sl_maxf(fabsf(b.x), fabsf(b.y)));
}

/* (s, t) of a 2D-mapped texture at ctx and, if width is not NULL, the
 * trilinear filter width 2 * max |d(s,t)| (pbrt-v3's MIPMap rule). */
static vec2 map2d(const texture *t, const texture_ctx *c, float *width)
{
    vec2 st;
    vec3 dx, dy;
    switch (t->mapping) {
    case TEXMAP_SPHERICAL:
    case TEXMAP_CYLINDRICAL: {
        bool sph = t->mapping == TEXMAP_SPHERICAL;
        st = sph ? sphere_st(t, c->p) : cylinder_st(t, c->p);
        if (width) {
            /* Finite differences with pbrt-v3's step fractions. */
            const float delta = sph ? 0.1f : 0.01f;
            footprint_steps(c, &dx, &dy);
            vec2 a = sph ? sphere_st(t, v3_madd(c->p, dx, delta))
                         : cylinder_st(t, v3_madd(c->p, dx, delta));
            vec2 b = sph ? sphere_st(t, v3_madd(c->p, dy, delta))
                         : cylinder_st(t, v3_madd(c->p, dy, delta));
            vec2 da = v2((a.x - st.x) / delta, (a.y - st.y) / delta);
            vec2 db = v2((b.x - st.x) / delta, (b.y - st.y) / delta);
            /* The angle (t of the sphere, s of the cylinder) wraps at its
             * seam; pbrt-v3 fixes t for both, here the angle is fixed. */
            if (sph) {
                da.y = seam(da.y);
                db.y = seam(db.y);
            } else {
                da.x = seam(da.x);
                db.x = seam(db.x);
            }
            *width = 2.0f * max_abs4(da, db);
        }
        break;
    }
    case TEXMAP_PLANAR:
        st = v2(t->du + v3_dot(c->p, t->v1), t->dv + v3_dot(c->p, t->v2));
        if (width) {
            footprint_steps(c, &dx, &dy);
            *width = 2.0f * max_abs4(v2(v3_dot(dx, t->v1), v3_dot(dx, t->v2)),
                                     v2(v3_dot(dy, t->v1), v3_dot(dy, t->v2)));
        }
        break;
    case TEXMAP_UV:
    default:
        st = v2(t->su * c->uv.x + t->du, t->sv * c->uv.y + t->dv);
        if (width) {
            float fp = isfinite(c->footprint) && c->footprint > 0.0f ? c->footprint : 0.0f;
            float lu = v3_len(c->dpdu), lv = v3_len(c->dpdv);
            float ds = lu > 0.0f ? fabsf(t->su) * fp / lu : 0.0f;
            float dt = lv > 0.0f ? fabsf(t->sv) * fp / lv : 0.0f;
            *width = 2.0f * sl_maxf(ds, dt);
        }
        break;
    }
    if (width && !isfinite(*width))
        *width = 0.0f;
    return st;
}

/* The point and footprint vectors of a 3D texture in its space. pbrt-v3
 * hands its IdentityMapping3D the texture-to-world matrix (the CTM) as the
 * world-to-texture one; scenes written for it expect that, so it is kept. */
static vec3 map3d(const texture *t, const texture_ctx *c, vec3 *dpdx, vec3 *dpdy)
{
    vec3 dx, dy;
    footprint_steps(c, &dx, &dy);
    *dpdx = transform_vector(&t->xf, dx);
    *dpdy = transform_vector(&t->xf, dy);
    return transform_point(&t->xf, c->p);
}

/* ---- evaluation ---- */

/* True where (floor(s) + floor(t)) is even. Parity is taken on each floor
 * separately so that huge coordinates need no integer conversion. */
static bool checker_even(float s, float t)
{
    /* Parity of floor(x) without fmodf: the fraction of x / 2 is >= 1/2. */
    float hs = 0.5f * s, ht = 0.5f * t;
    bool odd_s = hs - floorf(hs) >= 0.5f;
    bool odd_t = ht - floorf(ht) >= 0.5f;
    return odd_s == odd_t;
}

static bool inside_dot(vec2 st)
{
    float sc = floorf(st.x + 0.5f), tc = floorf(st.y + 0.5f);
    if (!(noise3(sc + 0.5f, tc + 0.5f, 0.5f) > 0.0f))
        return false;
    const float radius = 0.35f, max_shift = 0.5f - radius;
    float s0 = sc + max_shift * noise3(sc + 1.5f, tc + 2.8f, 0.5f);
    float t0 = tc + max_shift * noise3(sc + 4.5f, tc + 9.8f, 0.5f);
    float ds = st.x - s0, dt = st.y - t0;
    return ds * ds + dt * dt < radius * radius;
}

static vec3 marble_colour(float t)
{
    /* pbrt-v3's spline control points; a cubic Bezier over 6 segments. */
    static const float c[9][3] = {
        {0.58f, 0.58f, 0.6f}, {0.58f, 0.58f, 0.6f}, {0.58f, 0.58f, 0.6f},
        {0.5f, 0.5f, 0.5f},   {0.6f, 0.59f, 0.58f}, {0.58f, 0.58f, 0.6f},
        {0.58f, 0.58f, 0.6f}, {0.2f, 0.2f, 0.33f},  {0.58f, 0.58f, 0.6f},
    };
    const int nseg = 6;
    t = sl_clampf(t, 0.0f, 1.0f);
    int first = (int)floorf(t * (float)nseg);
    if (first > nseg - 1)
        first = nseg - 1;
    t = t * (float)nseg - (float)first;
    vec3 p[4];
    for (int i = 0; i < 4; i++)
        p[i] = v3(c[first + i][0], c[first + i][1], c[first + i][2]);
    /* de Casteljau */
    for (int n = 3; n > 0; n--)
        for (int i = 0; i < n; i++)
            p[i] = v3_lerp(p[i], p[i + 1], t);
    return v3_scale(p[0], 1.5f); /* pbrt-v3's extra contrast */
}

static vec3 eval_imagemap(const texture *t, const texture_ctx *c)
{
    const image_mip *m = t->mip;
    if (!m || m->nlevels <= 0)
        return v3s(0.0f);
    float width = 0.0f;
    vec2 st = map2d(t, c, t->filter == TEXFILTER_TRILINEAR ? &width : NULL);
    vec3 v;
    if (t->filter == TEXFILTER_POINT) {
        float fs = floorf(st.x * (float)m->levels[0].width);
        float ft = floorf(st.y * (float)m->levels[0].height);
        int s = fabsf(fs) < 1e9f ? (int)fs : 0, tt = fabsf(ft) < 1e9f ? (int)ft : 0;
        v = image_mip_texel(m, 0, s, tt);
    } else if (t->filter == TEXFILTER_BILINEAR) {
        v = image_mip_bilinear(m, 0, st);
    } else {
        v = image_mip_lookup(m, st, width);
    }
    v = v3_scale(v, t->scale);
    if (t->invert)
        v = v3_max(v3_sub(v3s(1.0f), v), v3s(0.0f));
    return v;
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
        vec2 st = map2d(t, ctx, NULL);
        return eval_rec(s, checker_even(st.x, st.y) ? t->tex1 : t->tex2, ctx, depth + 1);
    }
    case TEX_IMAGEMAP:
        return eval_imagemap(t, ctx);
    case TEX_BILERP: {
        vec2 st = map2d(t, ctx, NULL);
        vec3 a = v3_lerp(t->v00, t->v01, st.y), b = v3_lerp(t->v10, t->v11, st.y);
        return v3_lerp(a, b, st.x);
    }
    case TEX_UV: {
        vec2 st = map2d(t, ctx, NULL);
        return v3(st.x - floorf(st.x), st.y - floorf(st.y), 0.0f);
    }
    case TEX_DOTS: {
        pthread_once(&perm_once, perm_init);
        vec2 st = map2d(t, ctx, NULL);
        return eval_rec(s, inside_dot(st) ? t->tex1 : t->tex2, ctx, depth + 1);
    }
    case TEX_FBM:
    case TEX_WRINKLED: {
        vec3 dx, dy, p = map3d(t, ctx, &dx, &dy);
        return v3s(t->kind == TEX_FBM ? textures_fbm(p, dx, dy, t->omega, t->octaves)
                                      : textures_turbulence(p, dx, dy, t->omega, t->octaves));
    }
    case TEX_WINDY: {
        vec3 dx, dy, p = map3d(t, ctx, &dx, &dy);
        float wind =
            textures_fbm(v3_scale(p, 0.1f), v3_scale(dx, 0.1f), v3_scale(dy, 0.1f), 0.5f, 3);
        float wave = textures_fbm(p, dx, dy, 0.5f, 6);
        return v3s(fabsf(wind) * wave);
    }
    case TEX_MARBLE: {
        vec3 dx, dy, p = map3d(t, ctx, &dx, &dy);
        p = v3_scale(p, t->scale);
        float m = p.y + t->variation * textures_fbm(p, v3_scale(dx, t->scale),
                                                    v3_scale(dy, t->scale), t->omega, t->octaves);
        return marble_colour(0.5f + 0.5f * sinf(m));
    }
    }
    return v3s(0.0f);
}

vec3 textures_eval_graph(const scene *s, int tex, const texture_ctx *ctx)
{
    return eval_rec(s, tex, ctx, 0);
}

static bool same(vec3 a, vec3 b)
{
    return a.x == b.x && a.y == b.y && a.z == b.z;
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
    case TEX_DOTS:
        if (!const_rec(s, t->tex1, &a, depth + 1) || !const_rec(s, t->tex2, &b, depth + 1))
            return false;
        if (!same(a, b))
            return false;
        *value = a;
        return true;
    case TEX_BILERP:
        if (!same(t->v00, t->v01) || !same(t->v00, t->v10) || !same(t->v00, t->v11))
            return false;
        *value = t->v00;
        return true;
    case TEX_IMAGEMAP:
    case TEX_UV:
    case TEX_FBM:
    case TEX_WRINKLED:
    case TEX_WINDY:
    case TEX_MARBLE:
        return false;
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

/* ---- cost ---- */

static unsigned sub_cost(const scene *s, int tex)
{
    if (!tex_valid(s, tex))
        return 0;
    unsigned c = s->textures[tex].cost;
    return c ? c : 1;
}

static unsigned add_sat(unsigned a, unsigned b)
{
    return a > UINT_MAX - b ? UINT_MAX : a + b;
}

unsigned textures_cost(const scene *s, const texture *t)
{
    unsigned a = sub_cost(s, t->tex1), b = sub_cost(s, t->tex2);
    switch (t->kind) {
    case TEX_SCALE:
        return add_sat(1, add_sat(a, b));
    case TEX_MIX:
        return add_sat(1, add_sat(sub_cost(s, t->amount), add_sat(a, b)));
    case TEX_CHECKERBOARD:
    case TEX_DOTS:
        return add_sat(1, a > b ? a : b);
    case TEX_FBM:
    case TEX_WRINKLED:
    case TEX_MARBLE:
        return 1 + (unsigned)(t->octaves > 0 ? t->octaves : 0);
    case TEX_WINDY:
        return 10;
    default:
        return 1;
    }
}

/* ---- creation ---- */

static void init_record(texture *out, texture_kind kind, src_loc loc, const transform *ctm)
{
    memset(out, 0, sizeof *out);
    out->kind = kind;
    out->loc = loc;
    out->tex1 = out->tex2 = out->amount = -1;
    out->mapping = TEXMAP_UV;
    out->su = out->sv = 1.0f;
    out->du = out->dv = 0.0f;
    out->v1 = v3(1.0f, 0.0f, 0.0f);
    out->v2 = v3(0.0f, 1.0f, 0.0f);
    out->xf = ctm ? *ctm : transform_identity();
    out->octaves = 8;
    out->omega = 0.5f;
    out->scale = 1.0f;
    out->variation = 0.2f;
    out->filter = TEXFILTER_TRILINEAR;
}

static sl_status resolve(const texture_resolver *res, param_list *params, const char *name,
                         float def, bool is_float, int *out)
{
    *out = res->input(res->user, params, name, v3s(def), is_float);
    return *out < 0 ? SL_ERROR : SL_OK;
}

static src_loc param_loc(param_list *params, const char *name, src_loc def)
{
    param *p = params_find(params, name);
    return p ? p->loc : def;
}

/* The 2D (s, t) mapping of pbrt-v3 texture classes that have one; only the
 * chosen mapping's parameters are looked up (as pbrt-v3), so the others are
 * reported unused. */
static void read_mapping(param_list *params, src_loc loc, texture *out)
{
    const char *mapping = params_get_string(params, "mapping", "uv");
    if (strcmp(mapping, "spherical") == 0) {
        out->mapping = TEXMAP_SPHERICAL;
        return;
    }
    if (strcmp(mapping, "cylindrical") == 0) {
        out->mapping = TEXMAP_CYLINDRICAL;
        return;
    }
    if (strcmp(mapping, "planar") == 0) {
        out->mapping = TEXMAP_PLANAR;
        out->v1 = params_get_point3(params, "v1", v3(1.0f, 0.0f, 0.0f));
        out->v2 = params_get_point3(params, "v2", v3(0.0f, 1.0f, 0.0f));
        out->du = params_get_float(params, "udelta", 0.0f);
        out->dv = params_get_float(params, "vdelta", 0.0f);
        return;
    }
    if (strcmp(mapping, "uv") != 0)
        error_warn_at(param_loc(params, "mapping", loc),
                      "texture mapping \"%s\" is not supported; using \"uv\"", mapping);
    out->mapping = TEXMAP_UV;
    out->su = params_get_float(params, "uscale", 1.0f);
    out->sv = params_get_float(params, "vscale", 1.0f);
    out->du = params_get_float(params, "udelta", 0.0f);
    out->dv = params_get_float(params, "vdelta", 0.0f);
}

static void read_noise(param_list *params, src_loc loc, texture *out)
{
    int oct = params_get_int(params, "octaves", 8);
    if (oct < 0 || oct > TEX_MAX_OCTAVES) {
        error_warn_at(param_loc(params, "octaves", loc), "%d octaves clamped to [0, %d]", oct,
                      TEX_MAX_OCTAVES);
        oct = oct < 0 ? 0 : TEX_MAX_OCTAVES;
    }
    out->octaves = oct;
    out->omega = params_get_float(params, "roughness", 0.5f);
}

static bool ends_with(const char *s, const char *ext)
{
    size_t n = strlen(s), e = strlen(ext);
    return n >= e && strcasecmp(s + n - e, ext) == 0;
}

/* The image texture; an unreadable image leaves a constant 0.5 (with a
 * warning) so the render goes on. */
static void create_imagemap(const char *name, bool is_float, param_list *params, src_loc loc,
                            texture *out)
{
    read_mapping(params, loc, out);
    const char *file = params_get_string(params, "filename", "");
    out->scale = params_get_float(params, "scale", 1.0f);
    out->invert = params_get_bool(params, "invert", false);
    bool gamma = ends_with(file, ".png") || ends_with(file, ".tga");
    const char *enc = params_get_string(params, "encoding", NULL);
    if (enc) {
        if (strcasecmp(enc, "srgb") == 0)
            gamma = true;
        else if (strcmp(enc, "linear") == 0)
            gamma = false;
        else
            error_warn_at(param_loc(params, "encoding", loc),
                          "image encoding \"%s\" is not supported; using the default", enc);
    }
    gamma = params_get_bool(params, "gamma", gamma);
    const char *wrap_name = params_get_string(params, "wrap", "repeat");
    image_wrap wrap = IMAGE_WRAP_REPEAT;
    if (!image_wrap_from_name(wrap_name, &wrap))
        error_warn_at(param_loc(params, "wrap", loc),
                      "wrap mode \"%s\" is not supported; using \"repeat\"", wrap_name);
    const char *filter = params_get_string(params, "filter", "trilinear");
    if (strcmp(filter, "point") == 0)
        out->filter = TEXFILTER_POINT;
    else if (strcmp(filter, "bilinear") == 0)
        out->filter = TEXFILTER_BILINEAR;
    else if (strcmp(filter, "trilinear") != 0 && strcasecmp(filter, "ewa") != 0)
        error_warn_at(param_loc(params, "filter", loc),
                      "texture filter \"%s\" is not supported; using \"trilinear\"", filter);
    /* pbrt-v3's EWA switches: accepted, the lookup is trilinear anyway. */
    (void)params_get_bool(params, "trilinear", false);
    (void)params_get_float(params, "maxanisotropy", 8.0f);

    const char *why = NULL;
    char *path = NULL;
    if (!*file)
        why = "no \"string filename\"";
    else if (!(path = fileio_resolve(loc.file, file)))
        why = "out of memory";
    /* Checked here so that the reason comes with the directive's line. */
    if (!why)
        why = fileio_why_not_regular(path);
    if (!why && !(out->mip = image_cache_get(path, is_float, gamma, wrap)))
        why = "unreadable image";
    if (why) {
        error_warn_at(loc, "image texture \"%s\" (%s): %s; it is a constant 0.5", name ? name : "",
                      path ? path : file, why);
        texture keep = *out;
        init_record(out, TEX_CONSTANT, loc, &keep.xf);
        out->value = v3s(0.5f);
    }
    free(path);
}

sl_status textures_create_at(const char *name, const char *tex_class, bool is_float,
                             param_list *params, src_loc loc, const transform *ctm,
                             const texture_resolver *res, texture *out)
{
    if (!tex_class)
        tex_class = "";
    if (strcmp(tex_class, "constant") == 0) {
        init_record(out, TEX_CONSTANT, loc, ctm);
        out->value = is_float ? v3s(params_get_float(params, "value", 1.0f))
                              : params_get_rgb(params, "value", v3s(1.0f));
    } else if (strcmp(tex_class, "scale") == 0) {
        init_record(out, TEX_SCALE, loc, ctm);
        if (resolve(res, params, "tex1", 1.0f, is_float, &out->tex1) ||
            resolve(res, params, "tex2", 1.0f, is_float, &out->tex2))
            return SL_ERROR;
    } else if (strcmp(tex_class, "mix") == 0) {
        init_record(out, TEX_MIX, loc, ctm);
        if (resolve(res, params, "tex1", 0.0f, is_float, &out->tex1) ||
            resolve(res, params, "tex2", 1.0f, is_float, &out->tex2) ||
            resolve(res, params, "amount", 0.5f, true, &out->amount))
            return SL_ERROR;
    } else if (strcmp(tex_class, "checkerboard") == 0) {
        init_record(out, TEX_CHECKERBOARD, loc, ctm);
        int dim = params_get_int(params, "dimension", 2);
        if (dim != 2)
            error_warn_at(param_loc(params, "dimension", loc),
                          "%d-dimensional checkerboard texture \"%s\" is not supported; "
                          "treated as 2D",
                          dim, name ? name : "");
        /* Point-sampled: no closed-form box filtering. */
        (void)params_get_string(params, "aamode", "closedform");
        read_mapping(params, loc, out);
        if (resolve(res, params, "tex1", 1.0f, is_float, &out->tex1) ||
            resolve(res, params, "tex2", 0.0f, is_float, &out->tex2))
            return SL_ERROR;
    } else if (strcmp(tex_class, "imagemap") == 0) {
        init_record(out, TEX_IMAGEMAP, loc, ctm);
        create_imagemap(name, is_float, params, loc, out);
    } else if (strcmp(tex_class, "bilerp") == 0) {
        init_record(out, TEX_BILERP, loc, ctm);
        read_mapping(params, loc, out);
        const char *nm[4] = {"v00", "v01", "v10", "v11"};
        const float def[4] = {0.0f, 1.0f, 0.0f, 1.0f};
        vec3 *dst[4] = {&out->v00, &out->v01, &out->v10, &out->v11};
        for (int i = 0; i < 4; i++)
            *dst[i] = is_float ? v3s(params_get_float(params, nm[i], def[i]))
                               : params_get_rgb(params, nm[i], v3s(def[i]));
    } else if (strcmp(tex_class, "uv") == 0 || strcmp(tex_class, "marble") == 0) {
        bool uv = tex_class[0] == 'u';
        init_record(out, uv ? TEX_UV : TEX_MARBLE, loc, ctm);
        if (is_float)
            error_warn_at(loc,
                          "pbrt-v3 has no float \"%s\" texture; \"%s\" gives its red "
                          "component",
                          tex_class, name ? name : "");
        if (uv) {
            read_mapping(params, loc, out);
        } else {
            read_noise(params, loc, out);
            out->scale = params_get_float(params, "scale", 1.0f);
            out->variation = params_get_float(params, "variation", 0.2f);
        }
    } else if (strcmp(tex_class, "dots") == 0) {
        init_record(out, TEX_DOTS, loc, ctm);
        read_mapping(params, loc, out);
        if (resolve(res, params, "inside", 1.0f, is_float, &out->tex1) ||
            resolve(res, params, "outside", 0.0f, is_float, &out->tex2))
            return SL_ERROR;
    } else if (strcmp(tex_class, "fbm") == 0 || strcmp(tex_class, "wrinkled") == 0) {
        init_record(out, tex_class[0] == 'f' ? TEX_FBM : TEX_WRINKLED, loc, ctm);
        read_noise(params, loc, out);
    } else if (strcmp(tex_class, "windy") == 0) {
        init_record(out, TEX_WINDY, loc, ctm);
    } else {
        /* Unsupported classes (ptex...) become mid-grey so the render goes
         * on; their parameters are not reported one by one. */
        error_warn_at(loc,
                      "texture class \"%s\" is not supported; texture \"%s\" is a constant 0.5",
                      tex_class, name ? name : "");
        init_record(out, TEX_CONSTANT, loc, ctm);
        out->value = v3s(0.5f);
        return SL_OK;
    }

    char what[256];
    snprintf(what, sizeof what, "Texture \"%s\"", name ? name : "");
    params_report_unused(params, what);
    return SL_OK;
}

sl_status textures_create(const char *name, const char *tex_class, bool is_float,
                          param_list *params, src_loc loc, const texture_resolver *res,
                          texture *out)
{
    transform id = transform_identity();
    return textures_create_at(name, tex_class, is_float, params, loc, &id, res, out);
}

void textures_release(texture *t)
{
    if (!t || t->kind != TEX_IMAGEMAP || !t->mip)
        return;
    image_cache_release(t->mip);
    t->mip = NULL;
}
