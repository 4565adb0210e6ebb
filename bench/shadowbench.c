/* shadowbench: first-vertex shadow rays one at a time against Embree packets.
 *
 * Builds the renderer's accel and light grid for a scene and, for a W x H
 * image at S spp, the render's own shadow rays of the first vertex: camera
 * ray (as render/passes.c's start_sample), its closest hit, the surface and
 * BSDF, and the light sample as render/integrator.c's shade_direct draws it
 * (one light by light_grid, lights_sample, skipped where the BSDF is black).
 * Then times, interleaved over repeats, accel_occluded on each ray against
 * accel_occluded_packet on each pixel's runs of 16 samples (the rays of the
 * run that have a shadow ray), and checks the answers are identical.
 *
 * usage: shadowbench SCENE.pbrt [W H SPP REPEATS]
 * prints "K k rays N single_ns S packet_ns P speedup X mismatches M" */
#define _POSIX_C_SOURCE 200809L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "trace/accel.h"
#include "load/builder.h"
#include "shading/camera.h"
#include "shading/filter.h"
#include "shading/light_grid.h"
#include "shading/lights.h"
#include "shading/materials.h"
#include "shading/surface.h"
#include "base/sampler.h"

static double now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* Sample i of pixel (px, py): its first-vertex shadow ray, if it has one. */
static bool shadow_ray_of(const scene *s, const accel *a, light_grid *g, const camera *cam,
                          const sampler_desc *sd, float spread, int px, int py, uint32_t i,
                          ray *out)
{
    sampler smp;
    sampler_start(&smp, sd, px, py, i);
    vec2 uf = sampler_2d(&smp);
    vec2 ul = sampler_2d(&smp);
    float dx, dy;
    if (!(filter_sample(&s->filter, uf, &dx, &dy) > 0))
        return false;
    ray r;
    if (!(camera_ray(cam, (float)px + 0.5f + dx, (float)py + 0.5f + dy, ul, &r) > 0))
        return false;
    hit h;
    if (!accel_intersect(a, &r, &h, NULL))
        return false;
    surface sf;
    surface_from_hit_shading(s, &r, &h, &sf);
    bsdf b;
    surface_ctx sc = {sf.p, sf.ng, sf.ns, sf.dpdu, sf.uv, sf.dpdv, spread * h.t};
    if (!materials_bsdf(s, sf.material, &sc, &b) || !bsdf_has_nonspecular(&b))
        return false;
    float u1 = sampler_1d(&smp);
    vec2 u = sampler_2d(&smp);
    float sel;
    int l = light_grid_select(g, s, sf.p, u1, &sel);
    light_sample ls;
    if (l < 0 || !(sel > 0) || !lights_sample(s, l, &sf, u, &ls))
        return false;
    if (v3_is_black(v3_scale(bsdf_f(&b, v3_neg(r.d), ls.wi), v3_absdot(ls.wi, sf.ns))))
        return false;
    *out = ls.shadow;
    return true;
}

int main(int argc, char **argv)
{
    if (argc < 2) {
        fprintf(stderr, "usage: shadowbench SCENE.pbrt [W H SPP REPEATS]\n");
        return 2;
    }
    int w = argc > 2 ? atoi(argv[2]) : 160, hgt = argc > 3 ? atoi(argv[3]) : 160;
    uint32_t spp = argc > 4 ? (uint32_t)atoi(argv[4]) : 64;
    int repeats = argc > 5 ? atoi(argv[5]) : 7;
    const int k = 16;
    if (w < 1 || hgt < 1 || spp < 1 || repeats < 1)
        return 2;
    scene s;
    accel *a;
    light_grid *g;
    if (builder_load_file(argv[1], &s) != SL_OK || accel_build(&s, &a) != SL_OK ||
        light_grid_create(&s, &g) != SL_OK)
        return 1;
    if (!accel_packets_ok(a))
        fprintf(stderr, "note: the renderer would not use packets on this scene\n");
    sampler_desc sd = s.sampler;
    sampler_desc_set_spp(&sd, spp);
    sd.seed = 0;
    camera cam;
    camera_init(&cam, &s.camera, w, hgt);
    float spread = cam.tan_half * (cam.screen[3] - cam.screen[2]) / (float)hgt;
    size_t cap = (size_t)w * (size_t)hgt * spp, n = 0, ngroups = 0;
    ray *r = malloc(cap * sizeof *r);
    size_t *start = malloc((cap / (size_t)k + (size_t)w * (size_t)hgt + 1) * sizeof *start);
    bool *o1 = calloc(cap, 1), *op = calloc(cap, 1);
    double *ts = malloc((size_t)repeats * sizeof(double)),
           *tp = malloc((size_t)repeats * sizeof(double));
    if (!r || !start || !o1 || !op || !ts || !tp)
        return 1;
    for (int py = 0; py < hgt; py++)
        for (int px = 0; px < w; px++)
            for (uint32_t c = 0; c < spp; c += (uint32_t)k) {
                start[ngroups++] = n;
                for (uint32_t i = c; i < c + (uint32_t)k && i < spp; i++)
                    n += shadow_ray_of(&s, a, g, &cam, &sd, spread, px, py, i, &r[n]);
            }
    start[ngroups] = n;
    for (int rep = 0; rep < repeats; rep++) {
        double t0 = now();
        for (size_t i = 0; i < n; i++)
            o1[i] = accel_occluded(a, &r[i], NULL);
        double t1 = now();
        for (size_t q = 0; q < ngroups; q++)
            if (start[q + 1] > start[q])
                accel_occluded_packet(a, &r[start[q]], (int)(start[q + 1] - start[q]),
                                      &op[start[q]]);
        double t2 = now();
        ts[rep] = t1 - t0;
        tp[rep] = t2 - t1;
    }
    size_t bad = 0, occ = 0;
    for (size_t i = 0; i < n; i++)
        bad += o1[i] != op[i], occ += o1[i];
    qsort(ts, (size_t)repeats, sizeof(double), cmp_double);
    qsort(tp, (size_t)repeats, sizeof(double), cmp_double);
    double s1 = ts[repeats / 2] / (double)n * 1e9, sp = tp[repeats / 2] / (double)n * 1e9;
    printf("K %d rays %zu (%.3f per sample, %zu occluded) single_ns %.1f (%.1f-%.1f) packet_ns "
           "%.1f (%.1f-%.1f) speedup %.3f mismatches %zu\n",
           k, n, (double)n / (double)cap, occ, s1, ts[0] / (double)n * 1e9,
           ts[repeats - 1] / (double)n * 1e9, sp, tp[0] / (double)n * 1e9,
           tp[repeats - 1] / (double)n * 1e9, s1 / sp, bad);
    free(r), free(start), free(o1), free(op), free(ts), free(tp);
    light_grid_free(g);
    accel_free(a);
    scene_free(&s);
    return 0;
}
