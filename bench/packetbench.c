/* packetbench: camera rays one at a time against Embree packets.
 *
 * Builds the renderer's accel for a scene and the render's own camera rays
 * (sampler, filter and lens draws as render/passes.c's render_sample) for a
 * W x H image at S spp, then times, interleaved over repeats, accel_intersect
 * on each ray against accel_intersect_packet on groups of K rays: K
 * consecutive samples of one pixel, or K/(bw*bh) samples of each pixel of a
 * bw x bh block. Both trace the rays in the same order. Also checks that the
 * hits (t, shape, prim, u, v) are bitwise those of the single-ray queries.
 *
 * usage: packetbench SCENE.pbrt [W H SPP REPEATS]
 * prints "layout BWxBH K k single_ns S packet_ns P speedup X mismatches M of N" */
#define _POSIX_C_SOURCE 200809L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "trace/accel.h"
#include "load/builder.h"
#include "shading/camera.h"
#include "shading/filter.h"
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

/* The camera rays of an image, ordered by blocks of bw x bh pixels, m
 * samples of each pixel in turn. */
static void make_rays(const scene *s, const sampler_desc *sd, int w, int h, int bw, int bh, int m,
                      ray *out)
{
    camera cam;
    camera_init(&cam, &s->camera, w, h);
    uint32_t spp = sd->spp;
    size_t n = 0;
    for (int by = 0; by < h; by += bh)
        for (int bx = 0; bx < w; bx += bw)
            for (uint32_t c = 0; c < spp; c += (uint32_t)m)
                for (int py = by; py < by + bh; py++)
                    for (int px = bx; px < bx + bw; px++)
                        for (uint32_t i = c; i < c + (uint32_t)m && i < spp; i++) {
                            sampler smp;
                            sampler_start(&smp, sd, px, py, i);
                            vec2 uf = sampler_2d(&smp);
                            vec2 ul = sampler_2d(&smp);
                            float dx, dy;
                            filter_sample(&s->filter, uf, &dx, &dy);
                            camera_ray(&cam, (float)px + 0.5f + dx, (float)py + 0.5f + dy, ul,
                                       &out[n++]);
                        }
}

static double time_single(const accel *a, const ray *r, size_t n, hit *h, bool *found)
{
    double t0 = now();
    for (size_t i = 0; i < n; i++)
        found[i] = accel_intersect(a, &r[i], &h[i], NULL);
    return now() - t0;
}

static double time_packets(const accel *a, const ray *r, size_t n, int k, hit *h, bool *found)
{
    double t0 = now();
    for (size_t i = 0; i < n; i += (size_t)k) {
        int c = n - i < (size_t)k ? (int)(n - i) : k;
        accel_intersect_packet(a, &r[i], c, &h[i], &found[i]);
    }
    return now() - t0;
}

static size_t mismatches(const hit *a, const bool *fa, const hit *b, const bool *fb, size_t n)
{
    size_t bad = 0;
    for (size_t i = 0; i < n; i++) {
        if (fa[i] != fb[i]) {
            bad++;
            continue;
        }
        if (!fa[i])
            continue;
        bad += memcmp(&a[i].t, &b[i].t, sizeof(float)) != 0 || a[i].shape != b[i].shape ||
               a[i].prim != b[i].prim || memcmp(&a[i].u, &b[i].u, sizeof(float)) != 0 ||
               memcmp(&a[i].v, &b[i].v, sizeof(float)) != 0;
    }
    return bad;
}

/* One layout and width: medians of the interleaved repeats. */
static void run(const accel *a, const scene *s, const sampler_desc *sd, int w, int h, int bw,
                int bh, int k, int repeats)
{
    int m = k / (bw * bh);
    size_t n = (size_t)w * (size_t)h * sd->spp;
    ray *r = malloc(n * sizeof *r);
    hit *h1 = calloc(n, sizeof *h1), *hp = calloc(n, sizeof *hp);
    bool *f1 = calloc(n, 1), *fp = calloc(n, 1);
    double *ts = malloc((size_t)repeats * sizeof(double)),
           *tp = malloc((size_t)repeats * sizeof(double));
    if (!r || !h1 || !hp || !f1 || !fp || !ts || !tp || m < 1)
        exit(1);
    make_rays(s, sd, w, h, bw, bh, m, r);
    for (int rep = 0; rep < repeats; rep++) {
        ts[rep] = time_single(a, r, n, h1, f1);
        tp[rep] = time_packets(a, r, n, k, hp, fp);
    }
    size_t bad = mismatches(h1, f1, hp, fp, n);
    qsort(ts, (size_t)repeats, sizeof(double), cmp_double);
    qsort(tp, (size_t)repeats, sizeof(double), cmp_double);
    double s1 = ts[repeats / 2] / (double)n * 1e9, sp = tp[repeats / 2] / (double)n * 1e9;
    printf("layout %dx%d K %d single_ns %.1f (%.1f-%.1f) packet_ns %.1f (%.1f-%.1f) speedup %.3f "
           "mismatches %zu of %zu\n",
           bw, bh, k, s1, ts[0] / (double)n * 1e9, ts[repeats - 1] / (double)n * 1e9, sp,
           tp[0] / (double)n * 1e9, tp[repeats - 1] / (double)n * 1e9, s1 / sp, bad, n);
    fflush(stdout);
    free(r), free(h1), free(hp), free(f1), free(fp), free(ts), free(tp);
}

int main(int argc, char **argv)
{
    if (argc < 2) {
        fprintf(stderr, "usage: packetbench SCENE.pbrt [W H SPP REPEATS]\n");
        return 2;
    }
    int w = argc > 2 ? atoi(argv[2]) : 160, h = argc > 3 ? atoi(argv[3]) : 160;
    uint32_t spp = argc > 4 ? (uint32_t)atoi(argv[4]) : 16;
    int repeats = argc > 5 ? atoi(argv[5]) : 7;
    if (w < 4 || h < 4 || spp < 1 || repeats < 1)
        return 2;
    scene s;
    if (builder_load_file(argv[1], &s) != SL_OK)
        return 1;
    accel *a;
    if (accel_build(&s, &a) != SL_OK)
        return 1;
    if (!accel_packets_ok(a))
        fprintf(stderr, "note: the renderer would not use packets on this scene\n");
    sampler_desc sd = s.sampler;
    sampler_desc_set_spp(&sd, spp);
    sd.seed = 0;
    static const int layouts[][3] = {{1, 1, 4},  {1, 1, 8},  {1, 1, 16}, {2, 2, 4},
                                     {2, 2, 8},  {2, 2, 16}, {4, 2, 8},  {4, 2, 16},
                                     {4, 4, 16}, {4, 1, 4},  {8, 1, 8},  {16, 1, 16}};
    for (size_t i = 0; i < sizeof layouts / sizeof layouts[0]; i++)
        if ((uint32_t)(layouts[i][2] / (layouts[i][0] * layouts[i][1])) <= spp)
            run(a, &s, &sd, w, h, layouts[i][0], layouts[i][1], layouts[i][2], repeats);
    accel_free(a);
    scene_free(&s);
    return 0;
}
