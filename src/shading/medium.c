#include "shading/medium.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* ---- pbrt-v3's measured media ---- */

typedef struct measured {
    const char *name;
    float sigma_prime_s[3], sigma_a[3]; /* per mm */
} measured;

/* The values of pbrt-v3's table (core/medium.cpp), which takes them from
 * Jensen et al., "A Practical Model for Subsurface Light Transport" (2001)
 * and Narasimhan et al., "Acquiring Scattering Properties of Participating
 * Media by Dilution" (2006). As in pbrt-v3, the reduced scattering
 * coefficient becomes sigma_s (with g = 0 unless given). */
static const measured presets[] = {
    {"Apple", {2.29f, 2.39f, 1.97f}, {0.0030f, 0.0034f, 0.046f}},
    {"Chicken1", {0.15f, 0.21f, 0.38f}, {0.015f, 0.077f, 0.19f}},
    {"Chicken2", {0.19f, 0.25f, 0.32f}, {0.018f, 0.088f, 0.20f}},
    {"Cream", {7.38f, 5.47f, 3.15f}, {0.0002f, 0.0028f, 0.0163f}},
    {"Ketchup", {0.18f, 0.07f, 0.03f}, {0.061f, 0.97f, 1.45f}},
    {"Marble", {2.19f, 2.62f, 3.00f}, {0.0021f, 0.0041f, 0.0071f}},
    {"Potato", {0.68f, 0.70f, 0.55f}, {0.0024f, 0.0090f, 0.12f}},
    {"Skimmilk", {0.70f, 1.22f, 1.90f}, {0.0014f, 0.0025f, 0.0142f}},
    {"Skin1", {0.74f, 0.88f, 1.01f}, {0.032f, 0.17f, 0.48f}},
    {"Skin2", {1.09f, 1.59f, 1.79f}, {0.013f, 0.070f, 0.145f}},
    {"Spectralon", {11.6f, 20.4f, 14.9f}, {0.00f, 0.00f, 0.00f}},
    {"Wholemilk", {2.55f, 3.21f, 3.77f}, {0.0011f, 0.0024f, 0.014f}},
    {"Lowfat Milk", {0.89187f, 1.5136f, 2.532f}, {0.002875f, 0.00575f, 0.0115f}},
    {"Reduced Milk", {2.4858f, 3.1669f, 4.5214f}, {0.0025556f, 0.0051111f, 0.012778f}},
    {"Regular Milk", {4.5513f, 5.8294f, 7.136f}, {0.0015333f, 0.0046f, 0.019933f}},
    {"Espresso", {0.72378f, 0.84557f, 1.0247f}, {4.7984f, 6.5751f, 8.8493f}},
    {"Mint Mocha Coffee", {0.31602f, 0.38538f, 0.48131f}, {3.772f, 5.8228f, 7.82f}},
    {"Lowfat Soy Milk", {0.30576f, 0.34233f, 0.61664f}, {0.0014375f, 0.0071875f, 0.035937f}},
    {"Regular Soy Milk", {0.59223f, 0.73866f, 1.4693f}, {0.0019167f, 0.0095833f, 0.065167f}},
    {"Lowfat Chocolate Milk", {0.64925f, 0.83916f, 1.1057f}, {0.0115f, 0.0368f, 0.1564f}},
    {"Regular Chocolate Milk", {1.4585f, 2.1289f, 2.9527f}, {0.010063f, 0.043125f, 0.14375f}},
    {"Coke", {8.9053e-05f, 8.372e-05f, 0}, {0.10014f, 0.16503f, 0.2468f}},
    {"Pepsi", {6.1697e-05f, 4.2564e-05f, 0}, {0.091641f, 0.14158f, 0.20729f}},
    {"Sprite", {6.0306e-06f, 6.4139e-06f, 6.5504e-06f}, {0.001886f, 0.0018308f, 0.0020025f}},
    {"Gatorade", {0.0024574f, 0.003007f, 0.0037325f}, {0.024794f, 0.019289f, 0.008878f}},
    {"Chardonnay", {1.7982e-05f, 1.3758e-05f, 1.2023e-05f}, {0.010782f, 0.011855f, 0.023997f}},
    {"White Zinfandel", {1.7501e-05f, 1.9069e-05f, 1.288e-05f}, {0.012072f, 0.016184f, 0.019843f}},
    {"Merlot", {2.1129e-05f, 0, 0}, {0.11632f, 0.25191f, 0.29434f}},
    {"Budweiser Beer", {2.4356e-05f, 2.4079e-05f, 1.0564e-05f}, {0.011492f, 0.024911f, 0.057786f}},
    {"Coors Light Beer", {5.0922e-05f, 4.301e-05f, 0}, {0.006164f, 0.013984f, 0.034983f}},
    {"Clorox", {0.0024035f, 0.0031373f, 0.003991f}, {0.0033542f, 0.014892f, 0.026297f}},
    {"Apple Juice", {0.00013612f, 0.00015836f, 0.000227f}, {0.012957f, 0.023741f, 0.052184f}},
    {"Cranberry Juice", {0.00010402f, 0.00011646f, 7.8139e-05f}, {0.039437f, 0.094223f, 0.12426f}},
    {"Grape Juice", {5.382e-05f, 0, 0}, {0.10404f, 0.23958f, 0.29325f}},
    {"Ruby Grapefruit Juice", {0.011002f, 0.010927f, 0.011036f}, {0.085867f, 0.18314f, 0.25262f}},
    {"White Grapefruit Juice", {0.22826f, 0.23998f, 0.32748f}, {0.0138f, 0.018831f, 0.056781f}},
    {"Shampoo", {0.0007176f, 0.0008303f, 0.0009016f}, {0.014107f, 0.045693f, 0.061717f}},
    {"Strawberry Shampoo", {0.00015671f, 0.00015947f, 1.518e-05f}, {0.01449f, 0.05796f, 0.075823f}},
    {"Head & Shoulders Shampoo",
     {0.023805f, 0.028804f, 0.034306f},
     {0.084621f, 0.15688f, 0.20365f}},
    {"Lemon Tea Powder", {0.040224f, 0.045264f, 0.051081f}, {2.4288f, 4.5757f, 7.2127f}},
    {"Orange Powder", {0.00015617f, 0.00017482f, 0.0001762f}, {0.001449f, 0.003441f, 0.007863f}},
    {"Pink Lemonade Powder",
     {0.00012103f, 0.00013073f, 0.00012528f},
     {0.001165f, 0.002366f, 0.003195f}},
    {"Cappuccino Powder", {1.8436f, 2.5851f, 2.1662f}, {35.844f, 49.547f, 61.084f}},
    {"Salt Powder", {0.027333f, 0.032451f, 0.031979f}, {0.28415f, 0.3257f, 0.34148f}},
    {"Sugar Powder", {0.00022272f, 0.00025513f, 0.000271f}, {0.012638f, 0.031051f, 0.050124f}},
    {"Suisse Mocha Powder", {2.7979f, 3.5452f, 4.3365f}, {17.502f, 27.004f, 35.433f}},
    {"Pacific Ocean Surface Water",
     {0.0001764f, 0.00032095f, 0.00019617f},
     {0.031845f, 0.031324f, 0.030147f}},
};

bool medium_preset(const char *name, vec3 *sigma_a, vec3 *sigma_s)
{
    for (size_t i = 0; i < sizeof presets / sizeof presets[0]; i++) {
        const measured *m = &presets[i];
        if (strcmp(name, m->name) == 0) {
            *sigma_a = v3(m->sigma_a[0], m->sigma_a[1], m->sigma_a[2]);
            *sigma_s = v3(m->sigma_prime_s[0], m->sigma_prime_s[1], m->sigma_prime_s[2]);
            return true;
        }
    }
    return false;
}

/* ---- records from parameters ---- */

static bool nonnegative(vec3 v)
{
    return v.x >= 0 && v.y >= 0 && v.z >= 0 && v3_is_finite(v);
}

static src_loc param_loc(param_list *params, const char *name, src_loc def)
{
    param *p = params_find(params, name);
    return p ? p->loc : def;
}

/* pbrt-v3 "heterogeneous": the grid, its box p0..p1 in medium space. */
static sl_status create_grid(param_list *params, const transform *ctm, src_loc loc, medium *m)
{
    int nx = params_get_int(params, "nx", 1), ny = params_get_int(params, "ny", 1),
        nz = params_get_int(params, "nz", 1);
    if (nx <= 0 || ny <= 0 || nz <= 0 || nx > 4096 || ny > 4096 || nz > 4096)
        return error_at(loc, "heterogeneous medium: nx, ny, nz must lie in 1..4096 (got %d %d %d)",
                        nx, ny, nz);
    param *d = params_find(params, "density");
    if (!d || !d->nums)
        return error_at(loc, "heterogeneous medium needs \"float density\"");
    size_t n = (size_t)nx * (size_t)ny * (size_t)nz;
    if (d->count != n)
        return error_at(d->loc,
                        "heterogeneous medium: %zu density values for a %dx%dx%d grid (%zu)",
                        d->count, nx, ny, nz, n);
    vec3 p0 = params_get_point3(params, "p0", v3s(0)), p1 = params_get_point3(params, "p1", v3s(1));
    vec3 ext = v3_sub(p1, p0);
    if (!(ext.x != 0 && ext.y != 0 && ext.z != 0) || !v3_is_finite(ext))
        return error_at(param_loc(params, "p1", loc),
                        "heterogeneous medium: the box p0..p1 is empty");
    m->density = malloc(n * sizeof *m->density);
    if (!m->density)
        return error_msg("out of memory");
    m->max_density = 0;
    for (size_t i = 0; i < n; i++) {
        double v = d->nums[i];
        if (!(v >= 0) || !isfinite(v)) {
            free(m->density);
            m->density = NULL;
            return error_at(d->loc, "heterogeneous medium: density %zu is %g (must be >= 0)", i, v);
        }
        m->density[i] = (float)v;
        m->max_density = sl_maxf(m->max_density, (float)v);
    }
    m->nx = nx, m->ny = ny, m->nz = nz;
    transform box = transform_translate(p0.x, p0.y, p0.z);
    transform sc = transform_scale(ext.x, ext.y, ext.z);
    box = transform_compose(&box, &sc);
    m->grid_to_world = transform_compose(ctm, &box);
    m->world_to_grid = transform_inverse(&m->grid_to_world);
    return SL_OK;
}

sl_status medium_create(const char *type, param_list *params, const transform *ctm, src_loc loc,
                        medium *out)
{
    memset(out, 0, sizeof *out);
    out->loc = loc;
    if (strcmp(type, "homogeneous") == 0)
        out->kind = MEDIUM_HOMOGENEOUS;
    else if (strcmp(type, "heterogeneous") == 0)
        out->kind = MEDIUM_GRID;
    else
        return error_at(loc, "unknown medium type \"%s\" (homogeneous, heterogeneous)", type);
    /* pbrt-v3's defaults are its whole-milk values. */
    vec3 sa = v3(0.0011f, 0.0024f, 0.014f), ss = v3(2.55f, 3.21f, 3.77f);
    const char *preset = params_get_string(params, "preset", NULL);
    if (preset && *preset && !medium_preset(preset, &sa, &ss))
        return error_at(param_loc(params, "preset", loc), "unknown medium preset \"%s\"", preset);
    float scale = params_get_float(params, "scale", 1.0f);
    out->g = params_get_float(params, "g", 0.0f);
    sa = v3_scale(params_get_rgb(params, "sigma_a", sa), scale);
    ss = v3_scale(params_get_rgb(params, "sigma_s", ss), scale);
    if (!(scale >= 0) || !isfinite(scale))
        return error_at(param_loc(params, "scale", loc), "medium scale must be >= 0");
    if (!nonnegative(sa))
        return error_at(param_loc(params, "sigma_a", loc), "sigma_a must not be negative");
    if (!nonnegative(ss))
        return error_at(param_loc(params, "sigma_s", loc), "sigma_s must not be negative");
    if (!(fabsf(out->g) < 1))
        return error_at(param_loc(params, "g", loc), "g must lie strictly between -1 and 1");
    out->sigma_a = sa;
    out->sigma_s = ss;
    out->max_density = 1;
    out->world_to_grid = out->grid_to_world = transform_identity();
    if (out->kind == MEDIUM_GRID && create_grid(params, ctm, loc, out) != SL_OK)
        return SL_ERROR;
    params_find(params, "Le"); /* pbrt-v4's emission: not in pbrt-v3 */
    params_report_unused(params, "MakeNamedMedium");
    return SL_OK;
}

/* ---- phase function ---- */

float medium_hg(float g, float cos_theta)
{
    float denom = 1 + g * g - 2 * g * cos_theta;
    return (1 - g * g) / (4 * SL_PI * denom * sqrtf(sl_maxf(denom, 1e-12f)));
}

vec3 medium_hg_sample(float g, vec3 d_in, vec2 u, float *pdf)
{
    float c;
    if (fabsf(g) < 1e-3f) {
        c = 1 - 2 * u.x;
    } else {
        float sq = (1 - g * g) / (1 - g + 2 * g * u.x);
        c = (1 + g * g - sq * sq) / (2 * g);
    }
    c = sl_clampf(c, -1, 1);
    float s = sqrtf(sl_maxf(0, 1 - c * c)), phi = 2 * SL_PI * u.y;
    frame f = frame_from_normal(d_in);
    vec3 local = v3(s * cosf(phi), s * sinf(phi), c);
    *pdf = medium_hg(g, c);
    return v3_norm(frame_to_world(&f, local));
}

/* ---- density ---- */

static float lattice(const medium *m, int x, int y, int z)
{
    if (x < 0 || y < 0 || z < 0 || x >= m->nx || y >= m->ny || z >= m->nz)
        return 0;
    return m->density[((size_t)z * (size_t)m->ny + (size_t)y) * (size_t)m->nx + (size_t)x];
}

/* pbrt-v3's lookup: samples at cell centres, trilinear, 0 beyond the grid's
 * samples and outside its box (pbrt-v3 clips rays to the box). */
static float grid_density(const medium *m, vec3 g)
{
    if (!(g.x >= 0 && g.y >= 0 && g.z >= 0 && g.x <= 1 && g.y <= 1 && g.z <= 1))
        return 0;
    float px = g.x * (float)m->nx - 0.5f, py = g.y * (float)m->ny - 0.5f,
          pz = g.z * (float)m->nz - 0.5f;
    float fx = floorf(px), fy = floorf(py), fz = floorf(pz);
    if (!(fx > -2 && fy > -2 && fz > -2 && fx <= (float)m->nx && fy <= (float)m->ny &&
          fz <= (float)m->nz))
        return 0;
    int ix = (int)fx, iy = (int)fy, iz = (int)fz;
    float dx = px - fx, dy = py - fy, dz = pz - fz;
    float v = 0;
    for (int k = 0; k < 8; k++) {
        int ox = k & 1, oy = (k >> 1) & 1, oz = (k >> 2) & 1;
        float w = (ox ? dx : 1 - dx) * (oy ? dy : 1 - dy) * (oz ? dz : 1 - dz);
        if (w > 0)
            v += w * lattice(m, ix + ox, iy + oy, iz + oz);
    }
    return v;
}

float medium_density(const medium *m, vec3 p)
{
    if (m->kind == MEDIUM_HOMOGENEOUS)
        return 1;
    return grid_density(m, transform_point(&m->world_to_grid, p));
}

vec3 medium_sigma_t(const medium *m)
{
    return v3_add(m->sigma_a, m->sigma_s);
}

float medium_majorant(const medium *m)
{
    return m->max_density * v3_max_comp(medium_sigma_t(m));
}

/* The part of [r->tmin, r->tmax] inside the grid's unit box (slab test in
 * grid space, where the ray parameter is the same). False if none. */
static bool grid_clip(const medium *m, const ray *r, float *t0, float *t1)
{
    vec3 o = transform_point(&m->world_to_grid, r->o);
    vec3 d = transform_vector(&m->world_to_grid, r->d);
    float lo = r->tmin, hi = r->tmax;
    for (int a = 0; a < 3; a++) {
        float oa = v3_get(o, a), da = v3_get(d, a);
        if (da == 0) {
            if (oa < 0 || oa > 1)
                return false;
            continue;
        }
        float ta = (0 - oa) / da, tb = (1 - oa) / da;
        if (ta > tb) {
            float x = ta;
            ta = tb;
            tb = x;
        }
        lo = sl_maxf(lo, ta);
        hi = sl_minf(hi, tb);
    }
    *t0 = lo;
    *t1 = hi;
    return lo < hi;
}

static float exp_step(rng *g, float sigma)
{
    return -logf(1 - rng_float(g)) / sigma;
}

/* ---- transmittance ---- */

static vec3 tr_homogeneous(vec3 sigma_t, float dist)
{
    vec3 tr;
    for (int c = 0; c < 3; c++) {
        float s = v3_get(sigma_t, c);
        float v = s > 0 ? expf(-s * dist) : 1; /* 0 * inf is not 0 */
        if (c == 0)
            tr.x = v;
        else if (c == 1)
            tr.y = v;
        else
            tr.z = v;
    }
    return tr;
}

vec3 medium_transmittance(const medium *m, const ray *r, rng *g)
{
    float len = v3_len(r->d);
    if (m->kind == MEDIUM_HOMOGENEOUS)
        return tr_homogeneous(medium_sigma_t(m), (r->tmax - r->tmin) * len);
    float t0, t1, maj = medium_majorant(m) * len;
    if (!(maj > 0) || !grid_clip(m, r, &t0, &t1))
        return v3s(1);
    vec3 st = medium_sigma_t(m), T = v3s(1);
    for (float t = t0;;) {
        t += exp_step(g, maj);
        if (!(t < t1))
            break;
        float dens = medium_density(m, v3_madd(r->o, r->d, t));
        /* each channel's sigma_t is at most the majorant, so the factor is in [0, 1] */
        T = v3_mul(T, v3_sub(v3s(1), v3_scale(st, dens * len / maj)));
        if (v3_is_black(T))
            break;
    }
    return T;
}

/* ---- distance sampling ---- */

static bool sample_homogeneous(const medium *m, const ray *r, rng *g, vec3 *beta, float *t)
{
    float len = v3_len(r->d);
    float bsum = beta->x + beta->y + beta->z;
    if (!(bsum > 0)) {
        *beta = v3s(0);
        return false;
    }
    vec3 st = medium_sigma_t(m);
    float u = rng_float(g) * bsum;
    int c = u < beta->x ? 0 : u < beta->x + beta->y ? 1 : 2;
    float sc = v3_get(st, c);
    float dist = sc > 0 ? exp_step(g, sc) : INFINITY;
    float dmax = (r->tmax - r->tmin) * len;
    bool scattered = dist < dmax;
    float d = scattered ? dist : dmax;
    vec3 tr = tr_homogeneous(st, d);
    /* the mixture density of the distance (scattered) or of passing (not) */
    float pdf = 0;
    for (int k = 0; k < 3; k++) {
        float q = v3_get(*beta, k) / bsum;
        pdf += q * v3_get(tr, k) * (scattered ? v3_get(st, k) : 1);
    }
    if (!(pdf > 0)) {
        *beta = v3s(0);
        return false;
    }
    vec3 w = v3_scale(scattered ? v3_mul(tr, m->sigma_s) : tr, 1 / pdf);
    *beta = v3_mul(*beta, w);
    if (scattered)
        *t = r->tmin + dist / len;
    return scattered;
}

/* Spectral tracking with history-aware probabilities (see the header). */
static bool sample_grid(const medium *m, const ray *r, rng *g, vec3 *beta, float *t)
{
    float len = v3_len(r->d);
    float t0, t1, maj = medium_majorant(m);
    if (!(maj > 0) || !grid_clip(m, r, &t0, &t1))
        return false;
    for (float tt = t0;;) {
        tt += exp_step(g, maj * len);
        if (!(tt < t1))
            return false;
        float dens = medium_density(m, v3_madd(r->o, r->d, tt));
        vec3 sa = v3_scale(m->sigma_a, dens), ss = v3_scale(m->sigma_s, dens);
        vec3 sn = v3_sub(v3s(maj), v3_add(sa, ss));
        sn = v3_max(sn, v3s(0));
        float wa = v3_avg(v3_mul(*beta, sa)), ws = v3_avg(v3_mul(*beta, ss)),
              wn = v3_avg(v3_mul(*beta, sn));
        float total = wa + ws + wn;
        if (!(total > 0)) {
            *beta = v3s(0);
            return false;
        }
        float u = rng_float(g) * total;
        if (u < wa) {
            *beta = v3s(0);
            return false;
        }
        if (u < wa + ws) {
            *beta = v3_scale(v3_mul(*beta, ss), total / (maj * ws));
            *t = tt;
            return true;
        }
        *beta = v3_scale(v3_mul(*beta, sn), total / (maj * wn));
    }
}

bool medium_sample(const medium *m, const ray *r, rng *g, vec3 *beta, float *t)
{
    if (m->kind == MEDIUM_HOMOGENEOUS)
        return sample_homogeneous(m, r, g, beta, t);
    return sample_grid(m, r, g, beta, t);
}
