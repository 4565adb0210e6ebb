/* light_grid: per-voxel light selection distributions (see light_grid.h). */
#include "shading/light_grid.h"

#include <math.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <string.h>

#include "base/sampling.h"
#include "shading/lights.h"

/* Voxels along the longest side (pbrt-v3's 64) and points per voxel: pbrt-v3
 * takes 128; 32 gave the same median pixel error on shadow.pbrt (0.000667 against
 * 0.000666, 64 spp, 8 seeds) at a quarter of the build cost (6% of a 192x108
 * 16-spp render's instructions with 128). */
#define GRID_MAX_RES 64
#define GRID_POINTS 32
/* Memory bound: voxels times lights at most this (each voxel holds two
 * floats per light once built); past it the grid gets coarser. */
#define GRID_MAX_ENTRIES (1u << 26)

struct light_grid {
    int res[3];
    vec3 lo, size; /* the grid's corner and a voxel's extent */
    vec3 inv_size;
    /* The fixed points (offsets in a voxel, in [0,1)^3) and light samples. */
    vec3 off[GRID_POINTS];
    vec2 u[GRID_POINTS];
    /* Area lights: the point (and normal) each light sample u[i] picks on
     * light l, at [l * GRID_POINTS + i]; the same in every voxel. */
    vec3 *lp, *ln;
    /* Per built voxel one block: the cdf over the lights (n + 1 entries)
     * and each light's probability (n), as distrib1d has them. */
    _Atomic(float *) *cells;
};

static int axis_res(float extent, float longest, int maxres)
{
    if (!(longest > 0))
        return 1;
    int r = (int)lroundf(extent / longest * (float)maxres);
    return r < 1 ? 1 : r > maxres ? maxres : r;
}

/* Radical inverse of i in base b (the points inside a voxel). */
static float radical_inverse(uint32_t i, uint32_t b)
{
    double inv = 1.0 / b, f = inv, r = 0;
    while (i) {
        r += (double)(i % b) * f;
        i /= b;
        f *= inv;
    }
    return (float)r;
}

sl_status light_grid_create(const scene *s, light_grid **out)
{
    *out = NULL;
    if (s->nlights < 2)
        return SL_OK;
    light_grid *g = calloc(1, sizeof *g);
    if (!g)
        return error_msg("out of memory");
    vec3 lo = s->bounds_min, hi = s->bounds_max;
    if (!v3_is_finite(lo) || !v3_is_finite(hi) || lo.x > hi.x || lo.y > hi.y || lo.z > hi.z)
        lo = hi = v3s(0);
    vec3 d = v3_sub(hi, lo);
    float longest = sl_maxf(d.x, sl_maxf(d.y, d.z));
    int maxres = GRID_MAX_RES;
    for (;;) {
        g->res[0] = axis_res(d.x, longest, maxres);
        g->res[1] = axis_res(d.y, longest, maxres);
        g->res[2] = axis_res(d.z, longest, maxres);
        size_t cells = (size_t)g->res[0] * (size_t)g->res[1] * (size_t)g->res[2];
        if (maxres == 1 || cells * (size_t)s->nlights <= GRID_MAX_ENTRIES)
            break;
        maxres /= 2;
    }
    /* A flat or empty scene still gets voxels of some size. */
    float pad = sl_maxf(longest, 1.0f) * 1e-3f;
    g->lo = v3_sub(lo, v3s(pad));
    vec3 ext = v3_add(d, v3s(2 * pad));
    g->size = v3(ext.x / (float)g->res[0], ext.y / (float)g->res[1], ext.z / (float)g->res[2]);
    g->inv_size = v3(1 / g->size.x, 1 / g->size.y, 1 / g->size.z);
    size_t n = (size_t)g->res[0] * (size_t)g->res[1] * (size_t)g->res[2];
    g->cells = calloc(n, sizeof *g->cells);
    if (!g->cells) {
        free(g);
        return error_msg("out of memory");
    }
    for (size_t i = 0; i < n; i++)
        atomic_init(&g->cells[i], NULL);
    for (uint32_t i = 0; i < GRID_POINTS; i++) {
        g->off[i] = v3(radical_inverse(i, 2), radical_inverse(i, 3), radical_inverse(i, 5));
        g->u[i] = v2(radical_inverse(i, 7), radical_inverse(i, 11));
    }
    size_t npts = (size_t)s->nlights * GRID_POINTS;
    g->lp = malloc(npts * sizeof *g->lp);
    g->ln = malloc(npts * sizeof *g->ln);
    if (!g->lp || !g->ln) {
        light_grid_free(g);
        return error_msg("out of memory");
    }
    for (int l = 0; l < s->nlights; l++)
        if (s->lights[l].kind == LIGHT_AREA)
            for (uint32_t i = 0; i < GRID_POINTS; i++)
                lights_area_point(s, l, g->u[i], &g->lp[l * GRID_POINTS + i],
                                  &g->ln[l * GRID_POINTS + i]);
    *out = g;
    return SL_OK;
}

void light_grid_free(light_grid *g)
{
    if (!g)
        return;
    size_t n = (size_t)g->res[0] * (size_t)g->res[1] * (size_t)g->res[2];
    if (g->cells)
        for (size_t i = 0; i < n; i++)
            free(atomic_load_explicit(&g->cells[i], memory_order_relaxed));
    free(g->cells);
    free(g->lp);
    free(g->ln);
    free(g);
}

/* The voxel index along one axis; NaN and points outside go to the edge. */
static int axis_index(float x, float lo, float inv, int res)
{
    float f = (x - lo) * inv;
    if (!(f >= 0))
        return 0;
    if (f >= (float)res)
        return res - 1;
    return (int)f;
}

/* The sum of light l's unoccluded incident radiance over its pdf at the
 * voxel's points, each with its light sample. */
static double light_sum(const light_grid *g, const scene *s, int l, const vec3 *at)
{
    if (s->lights[l].kind == LIGHT_AREA)
        return lights_area_weight_sum(s, l, at, &g->lp[l * GRID_POINTS], &g->ln[l * GRID_POINTS],
                                      GRID_POINTS);
    double sum = 0;
    for (uint32_t i = 0; i < GRID_POINTS; i++) {
        light_sample ls;
        if (!lights_sample_unshadowed(s, l, at[i], g->u[i], &ls))
            continue;
        double v = (double)v3_avg(ls.L) / (double)ls.pdf;
        if (isfinite(v) && v > 0)
            sum += v;
    }
    return sum;
}

/* Each light's mean unoccluded incident radiance over its pdf in voxel
 * (x, y, z), as the voxel's block; NULL when out of memory. */
static float *build_voxel(const light_grid *g, const scene *s, int x, int y, int z)
{
    int n = s->nlights;
    float *c = calloc((size_t)n, sizeof *c);
    float *block = malloc((2 * (size_t)n + 1) * sizeof *block);
    if (!c || !block) {
        free(c);
        free(block);
        return NULL;
    }
    vec3 corner = v3(g->lo.x + (float)x * g->size.x, g->lo.y + (float)y * g->size.y,
                     g->lo.z + (float)z * g->size.z);
    vec3 at[GRID_POINTS];
    for (uint32_t i = 0; i < GRID_POINTS; i++)
        at[i] = v3_add(corner, v3_mul(g->off[i], g->size));
    double total = 0;
    for (int l = 0; l < n; l++) {
        double mean = light_sum(g, s, l, at) / GRID_POINTS;
        c[l] = (float)(mean < 1e30 ? mean : 1e30);
        total += (double)c[l];
    }
    /* No light starves (pbrt-v3: at least 1/1000 of the mean; uniform when
     * nothing reaches the voxel). */
    float floor_c = total > 0 ? (float)(1e-3 * total / n) : 1.0f;
    for (int l = 0; l < n; l++)
        if (!(c[l] >= floor_c))
            c[l] = floor_c;
    distrib1d d;
    sl_status st = distrib1d_init(&d, c, n);
    free(c);
    if (st != SL_OK) {
        free(block);
        return NULL;
    }
    memcpy(block, d.cdf, ((size_t)n + 1) * sizeof *block);
    for (int l = 0; l < n; l++)
        block[n + 1 + l] = distrib1d_discrete_pdf(&d, l);
    distrib1d_free(&d);
    return block;
}

/* The block at p, built on first use; NULL (choose by power) only when out
 * of memory. */
static const float *voxel_at(light_grid *g, const scene *s, vec3 p)
{
    int x = axis_index(p.x, g->lo.x, g->inv_size.x, g->res[0]);
    int y = axis_index(p.y, g->lo.y, g->inv_size.y, g->res[1]);
    int z = axis_index(p.z, g->lo.z, g->inv_size.z, g->res[2]);
    size_t i = ((size_t)z * (size_t)g->res[1] + (size_t)y) * (size_t)g->res[0] + (size_t)x;
    float *d = atomic_load_explicit(&g->cells[i], memory_order_acquire);
    if (d)
        return d;
    float *mine = build_voxel(g, s, x, y, z);
    if (!mine)
        return NULL;
    float *expected = NULL;
    if (atomic_compare_exchange_strong_explicit(&g->cells[i], &expected, mine, memory_order_acq_rel,
                                                memory_order_acquire))
        return mine;
    /* Another thread built the same voxel (the same values) first. */
    free(mine);
    return expected;
}

int light_grid_select_any(light_grid *g, const scene *s, vec3 p, float u, float *pdf)
{
    const float *d = g ? voxel_at(g, s, p) : NULL;
    if (!d)
        return lights_select(s, u, pdf);
    int o = distrib1d_find(d, s->nlights, u);
    *pdf = d[s->nlights + 1 + o];
    return o;
}

float light_grid_pdf(light_grid *g, const scene *s, vec3 p, int l)
{
    const float *d = g ? voxel_at(g, s, p) : NULL;
    if (!d)
        return lights_select_pdf(s, l);
    return l >= 0 && l < s->nlights ? d[s->nlights + 1 + l] : 0.0f;
}
