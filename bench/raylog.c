/* raylog: records every Embree ray query of an unchanged renderer.
 *
 * Built as a shared object and preloaded (LD_PRELOAD) into
 * build/shadowlayers, it wraps rtcIntersect1, rtcOccluded1 and the packet
 * queries rtcIntersect4/8/16 (the binary calls them through the PLT) and rtcNewScene (to name
 * scenes by creation order), forwards each call to Embree through dlsym(RTLD_NEXT), and appends the
 * query and its answer to the file named by RAYLOG (format: raylog.h). When the query's context has
 * a filter, the filter is wrapped for the call so that its decisions are recorded too. Record with
 * --threads 1 for a deterministic order (more threads are serialised by a lock, in any order).
 *
 * build: gcc -std=c17 -O2 -shared -fPIC bench/raylog.c -ldl -o raylog.so
 * use:   RAYLOG=rays.bin LD_PRELOAD=./raylog.so build/shadowlayers render ... */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <embree3/rtcore.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "raylog.h"

enum { MAX_SCENES = 4096 };

typedef RTCScene (*new_scene_fn)(RTCDevice);
typedef void (*intersect_fn)(RTCScene, struct RTCIntersectContext *, struct RTCRayHit *);
typedef void (*occluded_fn)(RTCScene, struct RTCIntersectContext *, struct RTCRay *);
typedef void (*packet_fn)(const int *, RTCScene, struct RTCIntersectContext *, void *);

static pthread_mutex_t lock = PTHREAD_MUTEX_INITIALIZER;
static FILE *out;
static int failed;
static RTCScene scenes[MAX_SCENES];
static int nscenes;
static unsigned long long nrecords;
static new_scene_fn real_new_scene;
static intersect_fn real_intersect;
static occluded_fn real_occluded;
static packet_fn real_packet[3]; /* widths 4, 8, 16 */

/* The filter a query brought, and its decisions so far (per thread: the
 * wrapped filter runs inside that thread's query). */
static _Thread_local RTCFilterFunctionN orig_filter;
static _Thread_local unsigned char *decisions;
static _Thread_local size_t ndecisions, capdecisions;

static void *next(const char *name)
{
    void *f = dlsym(RTLD_NEXT, name);
    if (!f) {
        fprintf(stderr, "raylog: no %s after this object\n", name);
        abort();
    }
    return f;
}

/* Resolved before main, so that no query races to do it. */
__attribute__((constructor)) static void init(void)
{
    real_new_scene = (new_scene_fn)next("rtcNewScene");
    real_intersect = (intersect_fn)next("rtcIntersect1");
    real_occluded = (occluded_fn)next("rtcOccluded1");
    real_packet[0] = (packet_fn)next("rtcIntersect4");
    real_packet[1] = (packet_fn)next("rtcIntersect8");
    real_packet[2] = (packet_fn)next("rtcIntersect16");
}

static void close_log(void)
{
    if (out && fclose(out) != 0)
        failed = 1;
    out = NULL;
    if (failed)
        fprintf(stderr, "raylog: could not write the log (%llu records)\n", nrecords);
}

/* Opens the log at the first query; called under the lock. */
static FILE *log_file(void)
{
    if (out || failed)
        return out;
    const char *path = getenv("RAYLOG");
    out = path ? fopen(path, "wb") : NULL;
    if (!out) {
        fprintf(stderr, "raylog: set RAYLOG to a writable file\n");
        failed = 1;
        return NULL;
    }
    static char buf[1 << 20];
    setvbuf(out, buf, _IOFBF, sizeof buf);
    raylog_header h = {RAYLOG_MAGIC, (uint32_t)sizeof(raylog_rec)};
    if (fwrite(&h, sizeof h, 1, out) != 1)
        failed = 1;
    atexit(close_log);
    return out;
}

RTCScene rtcNewScene(RTCDevice device)
{
    RTCScene sc = real_new_scene(device);
    pthread_mutex_lock(&lock);
    if (nscenes < MAX_SCENES)
        scenes[nscenes++] = sc;
    pthread_mutex_unlock(&lock);
    return sc;
}

/* Calls the query's own filter, then notes whether it kept the candidate. */
static void recording_filter(const struct RTCFilterFunctionNArguments *args)
{
    orig_filter(args);
    if (ndecisions == capdecisions) {
        size_t cap = capdecisions ? 2 * capdecisions : 256;
        unsigned char *d = realloc(decisions, cap);
        if (!d)
            abort();
        decisions = d, capdecisions = cap;
    }
    decisions[ndecisions++] = args->valid[0] != 0;
}

/* Swaps the context's filter for the recording one; returns the flag bits. */
static uint32_t begin_query(struct RTCIntersectContext *ctx)
{
    ndecisions = 0;
    orig_filter = ctx->filter;
    if (!ctx->filter)
        return 0;
    ctx->filter = recording_filter;
    return RAYLOG_FILTER;
}

/* Writes n records (a packet's lanes, or one query) with their scene, then
 * the query's filter decisions. */
static void append(RTCScene sc, raylog_rec *rec, int n)
{
    pthread_mutex_lock(&lock);
    int id = 0;
    while (id < nscenes && scenes[id] != sc)
        id++;
    FILE *f = log_file();
    for (int i = 0; i < n; i++) {
        rec[i].flags |= (uint32_t)id << RAYLOG_SCENE_SHIFT;
        rec[i].ndecisions = i == n - 1 ? (uint32_t)ndecisions : 0;
        if (f && fwrite(&rec[i], sizeof rec[i], 1, f) != 1)
            failed = 1;
    }
    if (f && ndecisions && fwrite(decisions, 1, ndecisions, f) != ndecisions)
        failed = 1;
    nrecords += (unsigned long long)n;
    pthread_mutex_unlock(&lock);
}

static void copy_ray(const struct RTCRay *r, raylog_rec *rec)
{
    rec->org[0] = r->org_x, rec->org[1] = r->org_y, rec->org[2] = r->org_z;
    rec->dir[0] = r->dir_x, rec->dir[1] = r->dir_y, rec->dir[2] = r->dir_z;
    rec->tnear = r->tnear;
    rec->tfar = r->tfar;
}

void rtcIntersect1(RTCScene scene, struct RTCIntersectContext *context, struct RTCRayHit *rayhit)
{
    raylog_rec rec;
    memset(&rec, 0, sizeof rec);
    copy_ray(&rayhit->ray, &rec);
    rec.flags = begin_query(context);
    real_intersect(scene, context, rayhit);
    context->filter = orig_filter;
    rec.t_out = rayhit->ray.tfar;
    rec.prim_out = rayhit->hit.primID;
    rec.geom_out = rayhit->hit.geomID;
    rec.inst_out = rayhit->hit.instID[0];
    append(scene, &rec, 1);
}

void rtcOccluded1(RTCScene scene, struct RTCIntersectContext *context, struct RTCRay *ray)
{
    raylog_rec rec;
    memset(&rec, 0, sizeof rec);
    copy_ray(ray, &rec);
    rec.flags = begin_query(context) | RAYLOG_ANY;
    real_occluded(scene, context, ray);
    context->filter = orig_filter;
    rec.t_out = ray->tfar;
    append(scene, &rec, 1);
}

/* A packet query of width k (SoA, RTCRayHit4/8/16): each valid lane is one
 * record, with the count of valid lanes. Filters are not wrapped (the
 * renderer's packets carry none); a packet with one is flagged. */
static void packet(int w, int k, const int *valid, RTCScene scene,
                   struct RTCIntersectContext *context, void *rayhit)
{
    float *f = rayhit;
    const uint32_t *u = rayhit;
    raylog_rec rec[16];
    int n = 0;
    ndecisions = 0;
    for (int i = 0; i < k; i++) {
        if (!valid[i])
            continue;
        raylog_rec *r = &rec[n++];
        memset(r, 0, sizeof *r);
        for (int c = 0; c < 3; c++) {
            r->org[c] = f[c * k + i];
            r->dir[c] = f[(4 + c) * k + i];
        }
        r->tnear = f[3 * k + i];
        r->tfar = f[8 * k + i];
    }
    real_packet[w](valid, scene, context, rayhit);
    uint32_t flags = RAYLOG_PACKET | (context->filter ? RAYLOG_FILTER : 0);
    for (int i = 0, j = 0; i < k; i++) {
        if (!valid[i])
            continue;
        raylog_rec *r = &rec[j++];
        r->flags = flags | (uint32_t)n << RAYLOG_LANES_SHIFT;
        r->t_out = f[8 * k + i];
        r->prim_out = u[17 * k + i];
        r->geom_out = u[18 * k + i];
        r->inst_out = u[19 * k + i];
    }
    append(scene, rec, n);
}

void rtcIntersect4(const int *valid, RTCScene scene, struct RTCIntersectContext *context,
                   struct RTCRayHit4 *rayhit)
{
    packet(0, 4, valid, scene, context, rayhit);
}

void rtcIntersect8(const int *valid, RTCScene scene, struct RTCIntersectContext *context,
                   struct RTCRayHit8 *rayhit)
{
    packet(1, 8, valid, scene, context, rayhit);
}

void rtcIntersect16(const int *valid, RTCScene scene, struct RTCIntersectContext *context,
                    struct RTCRayHit16 *rayhit)
{
    packet(2, 16, valid, scene, context, rayhit);
}
