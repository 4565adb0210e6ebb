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
 *
 * Replay (the render's own ray mix):
 *   embree_raw SCENE.pbrt --replay FILE [MAX_THREADS [REPEATS]]
 *              [--no-check] [--subsets] [--shuffle]
 * traces the queries a render made, recorded by bench/raylog.c, in their
 * order, with their kind (closest, any-hit, medium boundary, packet) and,
 * where the render's query had a context filter, a filter that gives the
 * recorded decisions (so the traversal is the render's). First every answer
 * is checked against the recorded one (unless --no-check); then all rays are
 * traced REPEATS times (default 5) with 1..MAX_THREADS threads (default 2)
 * taking chunks of the recorded order in turn, and with --subsets each subset
 * on its own with 1 thread (--shuffle: in a random order, after the check;
 * not for logs with packets or filter decisions). Prints
 * "replay rays N closest C anyhit A boundary B packets P lanes L filtered F decisions D
 * mismatches M" (packets: camera rays the render traced as Embree packets, replayed as such),
 * "replay threads N M_rays_per_s R seconds S" (medians), and
 * "replay subset camera|bounce|shadow|boundary rays N threads 1 M_rays_per_s R hitfrac F"
 * (camera: closest rays from the first query's origin, a pinhole's eye).
 */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "trace/accel.h"
#include "load/builder.h"
#include "shading/camera.h"
#include "base/rng.h"
#include "raylog.h"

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

/* ---- replay of recorded render rays ---- */

/* Kinds of query; a packet is traced at its first lane (K_PACKET), its other
 * lanes (K_LANE) follow it in the log. */
enum { K_CLOSEST, K_ANY, K_BOUNDARY, K_FILTER = 4, K_PACKET = 8, K_LANE = 16, CHUNK = 4096 };

typedef struct replay_log {
    size_t n, cap;
    ray *rays;
    unsigned char *kind;  /* K_CLOSEST..K_BOUNDARY, | K_FILTER, K_PACKET, K_LANE */
    unsigned char *lanes; /* a packet's lanes, at its first */
    float *t_out;
    unsigned *prim_out, *geom_out;
    size_t *dec_off; /* n + 1 offsets into dec */
    unsigned char *dec;
    size_t ndec, capdec;
} replay_log;

static void log_free(replay_log *L)
{
    free(L->rays);
    free(L->kind);
    free(L->lanes);
    free(L->t_out);
    free(L->prim_out);
    free(L->geom_out);
    free(L->dec_off);
    free(L->dec);
}

static bool log_grow(replay_log *L)
{
    size_t cap = L->cap ? 2 * L->cap : 1 << 16;
    void *p[7] = {realloc(L->rays, cap * sizeof *L->rays),
                  realloc(L->kind, cap),
                  realloc(L->lanes, cap),
                  realloc(L->t_out, cap * sizeof *L->t_out),
                  realloc(L->prim_out, cap * sizeof *L->prim_out),
                  realloc(L->geom_out, cap * sizeof *L->geom_out),
                  realloc(L->dec_off, (cap + 1) * sizeof *L->dec_off)};
    /* Each pointer is kept whether or not its neighbours grew, so none leaks. */
    if (p[0])
        L->rays = p[0];
    if (p[1])
        L->kind = p[1];
    if (p[2])
        L->lanes = p[2];
    if (p[3])
        L->t_out = p[3];
    if (p[4])
        L->prim_out = p[4];
    if (p[5])
        L->geom_out = p[5];
    if (p[6])
        L->dec_off = p[6];
    for (int k = 0; k < 7; k++)
        if (!p[k])
            return false;
    L->cap = cap;
    return true;
}

static bool read_decisions(FILE *f, replay_log *L, size_t nd)
{
    if (L->ndec + nd > L->capdec) {
        size_t cap = L->capdec ? L->capdec : 1 << 16;
        while (cap < L->ndec + nd)
            cap *= 2;
        unsigned char *d = realloc(L->dec, cap);
        if (!d)
            return false;
        L->dec = d, L->capdec = cap;
    }
    if (nd && fread(L->dec + L->ndec, 1, nd, f) != nd)
        return false;
    L->ndec += nd;
    return true;
}

/* Reads a raylog file; world and boundaries are the scene numbers (in
 * rtcNewScene order) of the accel's world and medium-boundary scenes. */
static bool log_read(const char *path, unsigned world, unsigned boundaries, replay_log *L)
{
    memset(L, 0, sizeof *L);
    FILE *f = fopen(path, "rb");
    raylog_header hd;
    if (!f || fread(&hd, sizeof hd, 1, f) != 1 || hd.magic != RAYLOG_MAGIC ||
        hd.record_size != sizeof(raylog_rec)) {
        fprintf(stderr, "embree_raw: %s is not a ray log\n", path);
        if (f)
            fclose(f);
        return false;
    }
    raylog_rec rc;
    bool ok = true;
    unsigned lanes_left = 0; /* of the packet being read */
    while (ok && fread(&rc, sizeof rc, 1, f) == 1) {
        if (L->n == L->cap && !log_grow(L)) {
            ok = false;
            break;
        }
        unsigned sc = rc.flags >> RAYLOG_SCENE_SHIFT;
        unsigned char k = rc.flags & RAYLOG_ANY ? K_ANY : sc == world ? K_CLOSEST : K_BOUNDARY;
        unsigned lanes = rc.flags >> RAYLOG_LANES_SHIFT & RAYLOG_LANES_MASK;
        bool pk = rc.flags & RAYLOG_PACKET;
        if ((sc != world && sc != boundaries) || (k == K_BOUNDARY && (rc.flags & RAYLOG_FILTER)) ||
            (pk && (k != K_CLOSEST || (rc.flags & RAYLOG_FILTER) || lanes < 1 || lanes > 16))) {
            fprintf(stderr, "embree_raw: query %zu (scene %u, world %u, flags %x) not replayed\n",
                    L->n, sc, world, rc.flags);
            ok = false;
            break;
        }
        if (pk)
            k |= lanes_left ? K_LANE : K_PACKET;
        lanes_left = pk ? (lanes_left ? lanes_left : lanes) - 1 : 0;
        size_t i = L->n++;
        L->lanes[i] = (unsigned char)lanes;
        L->rays[i] = (ray){v3(rc.org[0], rc.org[1], rc.org[2]), v3(rc.dir[0], rc.dir[1], rc.dir[2]),
                           rc.tnear, rc.tfar};
        L->kind[i] = (unsigned char)(k | (rc.flags & RAYLOG_FILTER ? K_FILTER : 0));
        L->t_out[i] = rc.t_out;
        L->prim_out[i] = rc.prim_out;
        L->geom_out[i] = rc.geom_out;
        L->dec_off[i] = L->ndec;
        ok = read_decisions(f, L, rc.ndecisions);
    }
    if (L->dec_off)
        L->dec_off[L->n] = L->ndec;
    fclose(f);
    if (!ok || L->n == 0)
        fprintf(stderr, "embree_raw: could not read %s\n", path);
    return ok && L->n > 0;
}

/* A filter that answers as the render's did, in the recorded order. */
typedef struct cursor {
    const unsigned char *d;
    size_t k, end;
} cursor;

static bool accept_recorded(void *user, int shape_idx, int inst_idx, float t)
{
    cursor *c = user;
    return c->k < c->end ? c->d[c->k++] != 0 : true;
}

/* Traces query i, a whole packet at its first lane; returns how many of its
 * rays found a surface, with h[] and found[] (16 each) per ray. */
static int trace_one(const accel *a, const replay_log *L, size_t i, hit *h, bool *found, cursor *c)
{
    accel_filter f = {accept_recorded, c};
    const accel_filter *pf = NULL;
    if (L->kind[i] & K_FILTER) {
        *c = (cursor){L->dec, L->dec_off[i], L->dec_off[i + 1]};
        pf = &f;
    }
    if (L->kind[i] & K_PACKET) {
        int n = L->lanes[i], hits = 0;
        accel_intersect_packet(a, &L->rays[i], n, h, found);
        for (int k = 0; k < n; k++)
            hits += found[k];
        return hits;
    }
    switch (L->kind[i] & 3) {
    case K_ANY:
        found[0] = accel_occluded(a, &L->rays[i], pf);
        break;
    case K_CLOSEST:
        found[0] = accel_intersect_surface(a, &L->rays[i], h, pf);
        break;
    default:
        found[0] = accel_intersect_boundary(a, &L->rays[i], h);
    }
    return found[0];
}

/* Queries whose answer differs from the recorded one (hit or not, t and
 * primID of a closest hit, every filter decision used). */
static size_t log_check(const accel *a, const replay_log *L)
{
    size_t bad = 0;
    for (size_t i = 0; i < L->n; i++) {
        if (L->kind[i] & K_LANE)
            continue;
        hit h[16];
        bool found[16];
        cursor c = {0};
        trace_one(a, L, i, h, found, &c);
        int n = L->kind[i] & K_PACKET ? L->lanes[i] : 1;
        for (int k = 0; k < n; k++) {
            size_t q = i + (size_t)k;
            bool same = c.k == c.end;
            if ((L->kind[q] & 3) == K_ANY)
                same = same && found[k] == (L->t_out[q] == -INFINITY);
            else if (found[k])
                same = same && L->geom_out[q] != RAYLOG_NO_HIT &&
                       memcmp(&h[k].t, &L->t_out[q], sizeof h[k].t) == 0 &&
                       h[k].prim == L->prim_out[q];
            else
                same = same && L->geom_out[q] == RAYLOG_NO_HIT;
            bad += !same;
        }
    }
    return bad;
}

typedef struct replay_job {
    const accel *a;
    const replay_log *L;
    const unsigned char *subset; /* per ray, 1 to trace; NULL for all */
    atomic_size_t next;
    atomic_long hits;
} replay_job;

/* Traces chunks of the recorded order, taking the next free chunk each time. */
static void *replay_worker(void *p)
{
    replay_job *j = p;
    const replay_log *L = j->L;
    long hits = 0;
    for (;;) {
        size_t b = atomic_fetch_add(&j->next, CHUNK);
        if (b >= L->n)
            break;
        size_t e = b + CHUNK < L->n ? b + CHUNK : L->n;
        for (size_t i = b; i < e; i++) {
            if ((L->kind[i] & K_LANE) || (j->subset && !j->subset[i]))
                continue;
            hit h[16];
            bool found[16];
            cursor c;
            hits += trace_one(j->a, L, i, h, found, &c);
        }
    }
    atomic_fetch_add(&j->hits, hits);
    return NULL;
}

/* Seconds to trace the log (or a subset of it) once with n threads; *hits
 * (if not NULL) counts the queries that found a surface. */
static double replay_once(const accel *a, const replay_log *L, const unsigned char *subset, int n,
                          long *hits)
{
    replay_job j = {.a = a, .L = L, .subset = subset};
    atomic_init(&j.next, 0);
    atomic_init(&j.hits, 0);
    pthread_t tid[64];
    double t0 = now();
    int started = 0;
    while (started < n && pthread_create(&tid[started], NULL, replay_worker, &j) == 0)
        started++;
    if (started == 0)
        replay_worker(&j);
    for (int k = 0; k < started; k++)
        pthread_join(tid[k], NULL);
    double t = now() - t0;
    if (hits)
        *hits = atomic_load(&j.hits);
    return t;
}

static double median_of(double *v, int n)
{
    for (int i = 1; i < n; i++)
        for (int k = i; k > 0 && v[k - 1] > v[k]; k--) {
            double t = v[k];
            v[k] = v[k - 1];
            v[k - 1] = t;
        }
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

/* Subset s of each ray: 0 camera, 1 other closest, 2 any-hit, 3 boundary. */
static int subset_of(const replay_log *L, size_t i)
{
    int k = L->kind[i] & 3;
    if (k != K_CLOSEST)
        return k == K_ANY ? 2 : 3;
    vec3 o = L->rays[i].o, e = L->rays[0].o;
    return o.x == e.x && o.y == e.y && o.z == e.z ? 0 : 1;
}

static void replay_subsets(const accel *a, const replay_log *L, int repeats)
{
    static const char *names[4] = {"camera", "bounce", "shadow", "boundary"};
    unsigned char *sub = malloc(L->n);
    if (!sub)
        return;
    for (int s = 0; s < 4; s++) {
        size_t cnt = 0;
        for (size_t i = 0; i < L->n; i++)
            cnt += (sub[i] = subset_of(L, i) == s);
        if (cnt == 0)
            continue;
        double sec[64];
        long hits = 0;
        for (int r = 0; r < repeats; r++)
            sec[r] = replay_once(a, L, sub, 1, &hits);
        printf("replay subset %s rays %zu threads 1 M_rays_per_s %.3f hitfrac %.3f\n", names[s],
               cnt, 1e-6 * (double)cnt / median_of(sec, repeats), (double)hits / (double)cnt);
        fflush(stdout);
    }
    free(sub);
}

typedef struct replay_opts {
    const char *path;
    int maxt, repeats;
    bool check, subsets, shuffle;
} replay_opts;

/* The same queries in a random order (logs without filter decisions): what
 * the render's order is worth to Embree (coherence, caches). */
static void log_shuffle(replay_log *L)
{
    rng r;
    rng_seed(&r, 99u, 3u);
    for (size_t i = L->n - 1; i > 0; i--) {
        size_t k = (size_t)(rng_float(&r) * (float)(i + 1));
        if (k > i)
            k = i;
        ray tr = L->rays[i];
        L->rays[i] = L->rays[k], L->rays[k] = tr;
        unsigned char tk = L->kind[i];
        L->kind[i] = L->kind[k], L->kind[k] = tk;
    }
}

/* The arguments after --replay RAYLOG: numbers in order, flags anywhere. */
static bool replay_args(int argc, char **argv, replay_opts *o)
{
    int pos = 0;
    for (int i = 0; i < argc; i++) {
        if (strcmp(argv[i], "--no-check") == 0)
            o->check = false;
        else if (strcmp(argv[i], "--subsets") == 0)
            o->subsets = true;
        else if (strcmp(argv[i], "--shuffle") == 0)
            o->shuffle = true;
        else if (pos == 0 && (o->maxt = atoi(argv[i])) >= 1 && o->maxt <= 64)
            pos++;
        else if (pos == 1 && (o->repeats = atoi(argv[i])) >= 1 && o->repeats <= 64)
            pos++;
        else
            return false;
    }
    return true;
}

static int replay_main(const scene *s, const accel *a, const replay_opts *o)
{
    replay_log L;
    unsigned world = (unsigned)s->nprototypes;
    if (!log_read(o->path, world, accel_has_boundaries(a) ? world + 1 : world, &L)) {
        log_free(&L);
        return 1;
    }
    size_t cnt[3] = {0}, nf = 0, npk = 0, nlanes = 0;
    for (size_t i = 0; i < L.n; i++) {
        cnt[L.kind[i] & 3]++;
        nf += (L.kind[i] & K_FILTER) != 0;
        npk += (L.kind[i] & K_PACKET) != 0;
        nlanes += (L.kind[i] & (K_PACKET | K_LANE)) != 0;
    }
    printf("replay rays %zu closest %zu anyhit %zu boundary %zu packets %zu lanes %zu filtered %zu "
           "decisions %zu mismatches ",
           L.n, cnt[K_CLOSEST], cnt[K_ANY], cnt[K_BOUNDARY], npk, nlanes, nf, L.ndec);
    /* The check is also the warm-up: a first pass right after loading ran
     * 1.3-1.9x slower than the next ones (shadow.pbrt, Cornell box, 1 thread),
     * so without the check an untimed pass takes its place. */
    if (o->check) {
        printf("%zu\n", log_check(a, &L));
    } else {
        printf("unchecked\n");
        replay_once(a, &L, NULL, 1, NULL);
    }
    fflush(stdout);
    if (o->shuffle && L.ndec == 0 && nf == 0 && npk == 0) {
        log_shuffle(&L);
        printf("replay shuffled\n");
    }
    double sec[64][64];
    for (int r = 0; r < o->repeats; r++)
        for (int n = 1; n <= o->maxt; n++)
            sec[n - 1][r] = replay_once(a, &L, NULL, n, NULL);
    for (int n = 1; n <= o->maxt; n++) {
        double m = median_of(sec[n - 1], o->repeats);
        printf("replay threads %d M_rays_per_s %.3f seconds %.4f\n", n, 1e-6 * (double)L.n / m, m);
    }
    fflush(stdout);
    if (o->subsets)
        replay_subsets(a, &L, o->repeats);
    log_free(&L);
    return 0;
}

int main(int argc, char **argv)
{
    replay_opts ro = {.maxt = 2, .repeats = 5, .check = true};
    bool replay = argc > 3 && strcmp(argv[2], "--replay") == 0;
    if (argc < 2 || (replay && !replay_args(argc - 4, argv + 4, &ro))) {
        fprintf(stderr, "usage: embree_raw SCENE.pbrt [SECONDS] [MAX_THREADS]\n"
                        "       embree_raw SCENE.pbrt --replay RAYLOG [MAX_THREADS [REPEATS]] "
                        "[--no-check] [--subsets] [--shuffle]\n");
        return 2;
    }
    ro.path = replay ? argv[3] : NULL;
    double seconds = argc > 2 && !replay ? atof(argv[2]) : 1.0;
    int maxt = argc > 3 && !replay ? atoi(argv[3]) : 2;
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
    if (replay) {
        int rc = replay_main(&s, a, &ro);
        accel_free(a);
        scene_free(&s);
        return rc;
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
