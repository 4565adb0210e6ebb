/* embree_raw: the raw incoherent ray rate of Embree on a scene's geometry.
 *
 * Loads a pbrt-v3 scene with the renderer's own loader and accel (so the
 * geometry, Embree build flags and exact spheres are those a render traces),
 * then casts batches of random rays: origins uniform in the scene bounds,
 * directions uniform on the sphere, unbounded. Closest-hit (accel_intersect)
 * and any-hit (accel_occluded) rates are measured separately, with 1..T
 * threads; the rays are generated before the clock starts. "box" rays start
 * anywhere in the bounds, "secondary" rays where camera rays hit.
 *
 * usage: embree_raw SCENE.pbrt [SECONDS_PER_MEASURE] [MAX_THREADS]
 * prints lines "rays box|secondary threads N closest M_rays_per_s occluded M_rays_per_s hitfrac F"
 */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "trace/accel.h"
#include "load/builder.h"
#include "shading/camera.h"
#include "base/rng.h"

enum { BATCH = 1 << 16 };

typedef struct worker_arg {
    const accel *a;
    const ray *rays;
    int occluded;
    double seconds;
    long traced, hits;
} worker_arg;

static double now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

/* Traces the batch over and over until the time is spent. */
static void *worker(void *p)
{
    worker_arg *w = p;
    double t0 = now();
    long traced = 0, hits = 0;
    do {
        for (int i = 0; i < BATCH; i++) {
            if (w->occluded) {
                hits += accel_occluded(w->a, &w->rays[i], NULL);
            } else {
                hit h;
                hits += accel_intersect(w->a, &w->rays[i], &h, NULL);
            }
        }
        traced += BATCH;
    } while (now() - t0 < w->seconds);
    w->seconds = now() - t0;
    w->traced = traced;
    w->hits = hits;
    return NULL;
}

/* Random rays: from the bounds ("box"), or ("secondary") leaving the point
 * that a random camera ray sees (camera rays that see nothing are retried),
 * like the bounces of a path tracer. */
static void make_rays(const scene *s, const accel *a, int secondary, uint64_t seed, ray *rays)
{
    rng r;
    rng_seed(&r, seed, 7u);
    vec3 lo = s->bounds_min, hi = s->bounds_max;
    camera cam;
    camera_init(&cam, &s->camera, s->film.xres, s->film.yres);
    int tries = 0;
    for (int i = 0; i < BATCH; i++) {
        float z = 1.0f - 2.0f * rng_float(&r), phi = 6.2831853f * rng_float(&r);
        float sr = sqrtf(fmaxf(0.0f, 1.0f - z * z));
        ray *q = &rays[i];
        if (secondary) {
            float x = (float)s->film.xres * rng_float(&r), y = (float)s->film.yres * rng_float(&r);
            camera_ray(&cam, x, y, v2(rng_float(&r), rng_float(&r)), q);
            hit h;
            bool found = accel_intersect(a, q, &h, NULL);
            if (!found && ++tries < 100 * BATCH) {
                i--; /* retry */
                continue;
            }
            if (found)
                q->o = v3_add(q->o, v3_scale(q->d, h.t * 0.9999f));
        } else {
            q->o.x = lo.x + (hi.x - lo.x) * rng_float(&r);
            q->o.y = lo.y + (hi.y - lo.y) * rng_float(&r);
            q->o.z = lo.z + (hi.z - lo.z) * rng_float(&r);
        }
        q->d = v3(sr * cosf(phi), sr * sinf(phi), z);
        q->tmin = 0.0f;
        q->tmax = INFINITY;
    }
}

/* Million rays per second with n threads, each on its own batch. */
static double measure(const accel *a, ray *const *rays, int n, int occluded, double seconds,
                      double *hitfrac)
{
    pthread_t tid[64];
    worker_arg args[64];
    for (int k = 0; k < n; k++) {
        args[k] = (worker_arg){.a = a, .rays = rays[k], .occluded = occluded, .seconds = seconds};
        if (pthread_create(&tid[k], NULL, worker, &args[k]) != 0)
            return 0.0;
    }
    double rate = 0.0, tr = 0.0, hs = 0.0;
    for (int k = 0; k < n; k++) {
        pthread_join(tid[k], NULL);
        rate += (double)args[k].traced / args[k].seconds;
        tr += (double)args[k].traced;
        hs += (double)args[k].hits;
    }
    *hitfrac = tr > 0.0 ? hs / tr : 0.0;
    return rate * 1e-6;
}

int main(int argc, char **argv)
{
    if (argc < 2) {
        fprintf(stderr, "usage: embree_raw SCENE.pbrt [SECONDS] [MAX_THREADS]\n");
        return 2;
    }
    double seconds = argc > 2 ? atof(argv[2]) : 1.0;
    int maxt = argc > 3 ? atoi(argv[3]) : 2;
    if (!(seconds > 0.0))
        seconds = 1.0;
    if (maxt < 1 || maxt > 64)
        maxt = 2;
    scene s;
    if (builder_load_file(argv[1], &s) != SL_OK)
        return 1;
    accel *a;
    if (accel_build(&s, &a) != SL_OK) {
        scene_free(&s);
        return 1;
    }
    ray *rays[64];
    static const char *kinds[2] = {"box", "secondary"};
    for (int kind = 0; kind < 2; kind++) {
        for (int k = 0; k < maxt; k++) {
            rays[k] = malloc(sizeof(ray) * BATCH);
            if (!rays[k])
                return 1;
            make_rays(&s, a, kind, 1234u + (uint64_t)k, rays[k]);
        }
        for (int n = 1; n <= maxt; n++) {
            double hf, hf2;
            double c = measure(a, rays, n, 0, seconds, &hf);
            double o = measure(a, rays, n, 1, seconds, &hf2);
            printf("rays %s threads %d closest %.3f occluded %.3f hitfrac %.3f\n", kinds[kind], n,
                   c, o, hf);
            fflush(stdout);
        }
        for (int k = 0; k < maxt; k++)
            free(rays[k]);
    }
    accel_free(a);
    scene_free(&s);
    return 0;
}
