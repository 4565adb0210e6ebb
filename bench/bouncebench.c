/* bouncebench: are rays past the camera worth tracing as Embree packets?
 *
 * For a W x H image at S spp it follows every sample's path for a few
 * vertices: the camera ray (as render/passes.c draws it), then at each hit a
 * cosine-weighted bounce about the geometric normal and a shadow ray to a
 * uniformly chosen light (lights_sample), from fixed random numbers. The rays
 * of vertex k of the paths still alive stay in pixel and sample order, as a
 * wavefront over each pixel's runs of 16 samples would hold them; they are
 * traced one at a time and as packets of 16 (accel_intersect_packet,
 * accel_occluded_packet), interleaved over repeats, and the answers compared.
 *
 * usage: bouncebench SCENE.pbrt [W H SPP REPEATS VERTICES]
 * prints per vertex "vertex K rays N bounce single_ns S packet_ns P speedup X
 * shadow single_ns S packet_ns P speedup X mismatches M edge_ties T" (medians;
 * a tie is the other triangle of a shared edge at the same t). */
#define _POSIX_C_SOURCE 200809L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "base/rng.h"
#include "base/sampler.h"
#include "base/sampling.h"
#include "load/builder.h"
#include "shading/camera.h"
#include "shading/filter.h"
#include "shading/lights.h"
#include "shading/surface.h"
#include "trace/accel.h"

#define PACKET 16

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

static double median(double *v, int n)
{
    qsort(v, (size_t)n, sizeof *v, cmp_double);
    return v[n / 2];
}

/* The rays of one vertex: bounces r and shadow rays sr (has_sr where a light
 * gave one; the others get a copy of the bounce, so the arrays stay dense). */
typedef struct wave {
    ray *r, *sr;
    size_t n;
} wave;

static void camera_rays(const scene *s, int w, int h, uint32_t spp, ray *out)
{
    sampler_desc sd = s->sampler;
    sampler_desc_set_spp(&sd, spp);
    sd.seed = 0;
    camera cam;
    camera_init(&cam, &s->camera, w, h);
    size_t k = 0;
    for (int py = 0; py < h; py++)
        for (int px = 0; px < w; px++)
            for (uint32_t i = 0; i < spp; i++) {
                sampler smp;
                sampler_start(&smp, &sd, px, py, i);
                vec2 uf = sampler_2d(&smp), ul = sampler_2d(&smp);
                float dx, dy;
                filter_sample(&s->filter, uf, &dx, &dy);
                camera_ray(&cam, (float)px + 0.5f + dx, (float)py + 0.5f + dy, ul, &out[k++]);
            }
}

/* Traces wave *in, and from its hits makes the next vertex's rays in *out
 * (in order; paths that escape end). */
static void next_wave(const scene *s, const accel *a, const wave *in, wave *out, rng *g)
{
    out->n = 0;
    for (size_t i = 0; i < in->n; i++) {
        hit h;
        if (!accel_intersect(a, &in->r[i], &h, NULL))
            continue;
        surface sf;
        surface_from_hit(s, &in->r[i], &h, &sf);
        vec3 n = v3_dot(sf.ng, in->r[i].d) > 0 ? v3_neg(sf.ng) : sf.ng;
        frame f = frame_from_normal(n);
        vec3 l = sampling_cosine_hemisphere(v2(rng_float(g), rng_float(g)));
        vec3 d = v3_add(v3_add(v3_scale(f.s, l.x), v3_scale(f.t, l.y)), v3_scale(f.n, l.z));
        ray b = surface_spawn(&sf, d);
        light_sample ls;
        int li = s->nlights > 0 ? (int)(rng_float(g) * (float)s->nlights) : -1;
        vec2 u = v2(rng_float(g), rng_float(g));
        bool have = li >= 0 && li < s->nlights && lights_sample(s, li, &sf, u, &ls);
        out->r[out->n] = b;
        out->sr[out->n] = have ? ls.shadow : b;
        out->n++;
    }
}

static void time_wave(const accel *a, const wave *w, int vertex, int repeats)
{
    size_t n = w->n;
    hit *h1 = calloc(n, sizeof *h1), *hp = calloc(n, sizeof *hp);
    bool *f1 = calloc(n, 1), *fp = calloc(n, 1), *o1 = calloc(n, 1), *op = calloc(n, 1);
    double *t[4];
    for (int k = 0; k < 4; k++)
        t[k] = malloc((size_t)repeats * sizeof(double));
    if (!h1 || !hp || !f1 || !fp || !o1 || !op || !t[0] || !t[1] || !t[2] || !t[3])
        exit(1);
    for (int rep = 0; rep < repeats; rep++) {
        double t0 = now();
        for (size_t i = 0; i < n; i++)
            f1[i] = accel_intersect(a, &w->r[i], &h1[i], NULL);
        t[0][rep] = now() - t0;
        t0 = now();
        for (size_t i = 0; i < n; i += PACKET) {
            int c = n - i < PACKET ? (int)(n - i) : PACKET;
            accel_intersect_packet(a, &w->r[i], c, &hp[i], &fp[i]);
        }
        t[1][rep] = now() - t0;
        t0 = now();
        for (size_t i = 0; i < n; i++)
            o1[i] = accel_occluded(a, &w->sr[i], NULL);
        t[2][rep] = now() - t0;
        t0 = now();
        for (size_t i = 0; i < n; i += PACKET) {
            int c = n - i < PACKET ? (int)(n - i) : PACKET;
            accel_occluded_packet(a, &w->sr[i], c, &op[i]);
        }
        t[3][rep] = now() - t0;
    }
    /* A tie: the same t on the same mesh, the other triangle of a shared
     * edge (both answers are right; the traversal order decides). */
    size_t bad = 0, ties = 0;
    for (size_t i = 0; i < n; i++) {
        bool same = f1[i] == fp[i] && o1[i] == op[i] &&
                    (!f1[i] || (memcmp(&h1[i].t, &hp[i].t, sizeof(float)) == 0 &&
                                h1[i].shape == hp[i].shape));
        bad += !same;
        ties += same && f1[i] && h1[i].prim != hp[i].prim;
    }
    double ns[4];
    for (int k = 0; k < 4; k++)
        ns[k] = median(t[k], repeats) / (double)n * 1e9;
    printf("vertex %d rays %zu bounce single_ns %.1f packet_ns %.1f speedup %.2f shadow single_ns "
           "%.1f packet_ns %.1f speedup %.2f mismatches %zu edge_ties %zu\n",
           vertex, n, ns[0], ns[1], ns[0] / ns[1], ns[2], ns[3], ns[2] / ns[3], bad, ties);
    fflush(stdout);
    for (int k = 0; k < 4; k++)
        free(t[k]);
    free(h1), free(hp), free(f1), free(fp), free(o1), free(op);
}

int main(int argc, char **argv)
{
    if (argc < 2) {
        fprintf(stderr, "usage: bouncebench SCENE.pbrt [W H SPP REPEATS VERTICES]\n");
        return 2;
    }
    int w = argc > 2 ? atoi(argv[2]) : 160, h = argc > 3 ? atoi(argv[3]) : 160;
    uint32_t spp = argc > 4 ? (uint32_t)atoi(argv[4]) : 16;
    int repeats = argc > 5 ? atoi(argv[5]) : 7, vertices = argc > 6 ? atoi(argv[6]) : 4;
    if (w < 1 || h < 1 || spp < 1 || repeats < 1 || vertices < 1)
        return 2;
    scene s;
    if (builder_load_file(argv[1], &s) != SL_OK)
        return 1;
    accel *a;
    if (accel_build(&s, &a) != SL_OK)
        return 1;
    size_t n = (size_t)w * (size_t)h * spp;
    wave cur = {malloc(n * sizeof(ray)), malloc(n * sizeof(ray)), n};
    wave nxt = {malloc(n * sizeof(ray)), malloc(n * sizeof(ray)), 0};
    if (!cur.r || !cur.sr || !nxt.r || !nxt.sr)
        return 1;
    camera_rays(&s, w, h, spp, cur.r);
    rng g;
    rng_seed(&g, 1, 2);
    for (int v = 1; v <= vertices && cur.n > 0; v++) {
        next_wave(&s, a, &cur, &nxt, &g);
        time_wave(a, &nxt, v, repeats);
        wave t = cur;
        cur = nxt;
        nxt = t;
    }
    free(cur.r), free(cur.sr), free(nxt.r), free(nxt.sr);
    accel_free(a);
    scene_free(&s);
    return 0;
}
