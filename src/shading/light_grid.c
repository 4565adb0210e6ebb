/* light_grid: per-voxel light selection distributions (see light_grid.h). */
#include "shading/light_grid.h"

#include <math.h>
#include <stdatomic.h>
#include <stdlib.h>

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
    _Atomic(distrib1d *) *cells;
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
    *out = g;
    return SL_OK;
}

void light_grid_free(light_grid *g)
{
    if (!g)
        return;
    size_t n = (size_t)g->res[0] * (size_t)g->res[1] * (size_t)g->res[2];
    for (size_t i = 0; i < n; i++) {
        distrib1d *d = atomic_load_explicit(&g->cells[i], memory_order_relaxed);
        if (d) {
            distrib1d_free(d);
            free(d);
        }
    }
    free(g->cells);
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

/* Each light's mean unoccluded incident radiance over its pdf in voxel
 * (x, y, z), as the voxel's distribution; NULL when out of memory. */
static distrib1d *build_voxel(const light_grid *g, const scene *s, int x, int y, int z)
{
    float *c = calloc((size_t)s->nlights, sizeof *c);
    distrib1d *d = malloc(sizeof *d);
    if (!c || !d) {
        free(c);
        free(d);
        return NULL;
    }
    vec3 corner = v3(g->lo.x + (float)x * g->size.x, g->lo.y + (float)y * g->size.y,
                     g->lo.z + (float)z * g->size.z);
    double total = 0;
    for (int l = 0; l < s->nlights; l++) {
        double sum = 0;
        for (uint32_t i = 0; i < GRID_POINTS; i++) {
            vec3 at = v3_add(corner, v3_mul(g->off[i], g->size));
            light_sample ls;
            if (!lights_sample_unshadowed(s, l, at, g->u[i], &ls))
                continue;
            double v = (double)v3_avg(ls.L) / (double)ls.pdf;
            if (isfinite(v) && v > 0)
                sum += v;
        }
        double mean = sum / GRID_POINTS;
        c[l] = (float)(mean < 1e30 ? mean : 1e30);
        total += (double)c[l];
    }
    /* No light starves (pbrt-v3: at least 1/1000 of the mean; uniform when
     * nothing reaches the voxel). */
    float floor_c = total > 0 ? (float)(1e-3 * total / s->nlights) : 1.0f;
    for (int l = 0; l < s->nlights; l++)
        if (!(c[l] >= floor_c))
            c[l] = floor_c;
    sl_status st = distrib1d_init(d, c, s->nlights);
    free(c);
    if (st != SL_OK) {
        free(d);
        return NULL;
    }
    return d;
}

/* The distribution at p, built on first use; NULL (choose by power) only
 * when out of memory. */
static const distrib1d *voxel_at(light_grid *g, const scene *s, vec3 p)
{
    int x = axis_index(p.x, g->lo.x, g->inv_size.x, g->res[0]);
    int y = axis_index(p.y, g->lo.y, g->inv_size.y, g->res[1]);
    int z = axis_index(p.z, g->lo.z, g->inv_size.z, g->res[2]);
    size_t i = ((size_t)z * (size_t)g->res[1] + (size_t)y) * (size_t)g->res[0] + (size_t)x;
    distrib1d *d = atomic_load_explicit(&g->cells[i], memory_order_acquire);
    if (d)
        return d;
    distrib1d *mine = build_voxel(g, s, x, y, z);
    if (!mine)
        return NULL;
    distrib1d *expected = NULL;
    if (atomic_compare_exchange_strong_explicit(&g->cells[i], &expected, mine, memory_order_acq_rel,
                                                memory_order_acquire))
        return mine;
    /* Another thread built the same voxel (the same values) first. */
    distrib1d_free(mine);
    free(mine);
    return expected;
}

int light_grid_select(light_grid *g, const scene *s, vec3 p, float u, float *pdf)
{
    const distrib1d *d = g ? voxel_at(g, s, p) : NULL;
    if (!d)
        return lights_select(s, u, pdf);
    if (s->nlights == 0)
        return -1;
    return distrib1d_sample_discrete(d, u, pdf, NULL);
}

float light_grid_pdf(light_grid *g, const scene *s, vec3 p, int l)
{
    const distrib1d *d = g ? voxel_at(g, s, p) : NULL;
    if (!d)
        return lights_select_pdf(s, l);
    return distrib1d_discrete_pdf(d, l);
}
