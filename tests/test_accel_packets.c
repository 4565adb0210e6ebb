/* Tests of accel_intersect_packet and accel_occluded_packet: for every packet
 * size 1..16 and rays that are coherent (a pixel's camera rays) or not (any
 * origin and direction, misses, bounded segments), the hits are bitwise those
 * of accel_intersect and the answers those of accel_occluded, on meshes,
 * whole and partial spheres and disks; rays Embree cannot trace (NaN or
 * huge coordinates) hit nothing and are blocked, alone or among good lanes;
 * and accel_packets_ok refuses the scenes the packet path does not handle. */
#include <math.h>
#include <string.h>

#include "check.h"
#include "base/error.h"
#include "base/rng.h"
#include "load/builder.h"
#include "trace/accel.h"

static const char *shapes_scene =
    "WorldBegin\n"
    "Material \"matte\"\n"
    "Shape \"trianglemesh\" \"integer indices\" [0 1 2 0 2 3] "
    "\"point P\" [-4 -1 -4 4 -1 -4 4 -1 4 -4 -1 4]\n"
    "Shape \"trianglemesh\" \"integer indices\" [0 1 2 0 2 3 4 5 6 4 6 7] "
    "\"point P\" [-2 -1 -1 -1 -1 -1 -1 1 -1 -2 1 -1 1 -1 -2 2 -1 -2 2 1 -2 1 1 -2]\n"
    "AttributeBegin Translate 0 0 0 Shape \"sphere\" \"float radius\" 0.6 AttributeEnd\n"
    "AttributeBegin Translate 1.5 0.2 0.5 Shape \"sphere\" \"float radius\" 0.5 "
    "\"float zmin\" -0.2 \"float zmax\" 0.35 \"float phimax\" 250 AttributeEnd\n"
    "AttributeBegin Translate -1.5 0.3 0.5 Rotate 30 1 0 0 Shape \"disk\" \"float radius\" 0.5 "
    "\"float innerradius\" 0.1 \"float phimax\" 300 AttributeEnd\n"
    "WorldEnd\n";

static bool same_hit(bool fa, const hit *a, bool fb, const hit *b)
{
    if (fa != fb)
        return false;
    return !fa ||
           (memcmp(&a->t, &b->t, sizeof a->t) == 0 && a->shape == b->shape &&
            a->instance == b->instance && a->prim == b->prim &&
            memcmp(&a->u, &b->u, sizeof a->u) == 0 && memcmp(&a->v, &b->v, sizeof a->v) == 0);
}

/* Rays of kind 0: a bundle from one point around one direction (camera
 * rays of a pixel); kind 1: anywhere, any direction, some bounded. */
static void make_rays(rng *r, int kind, ray *out, int n)
{
    vec3 o = v3(0.1f, 0.2f, 6.0f);
    vec3 d0 = v3(4.0f * rng_float(r) - 2.0f, 2.0f * rng_float(r) - 1.2f, -6.0f);
    for (int i = 0; i < n; i++) {
        if (kind == 0) {
            vec3 d = v3_add(d0, v3(0.02f * rng_float(r), 0.02f * rng_float(r), 0));
            out[i] = (ray){o, v3_norm(d), 0.0f, INFINITY};
            continue;
        }
        vec3 p =
            v3(6.0f * rng_float(r) - 3.0f, 3.0f * rng_float(r) - 1.0f, 6.0f * rng_float(r) - 3.0f);
        float z = 1.0f - 2.0f * rng_float(r), phi = 6.2831853f * rng_float(r);
        float s = sqrtf(fmaxf(0.0f, 1.0f - z * z));
        float tmax = rng_float(r) < 0.3f ? 2.0f * rng_float(r) : INFINITY;
        out[i] = (ray){p, v3(s * cosf(phi), s * sinf(phi), z), 0.01f * rng_float(r), tmax};
    }
}

/* The shapes scene and its accel; NULL (with a failed check) if either fails. */
static accel *load_shapes(scene *s)
{
    accel *a = NULL;
    if (builder_load_string("packets.pbrt", shapes_scene, s) != SL_OK) {
        CHECK(!"the scene loads");
        return NULL;
    }
    CHECK(accel_build(s, &a) == SL_OK);
    if (!a)
        scene_free(s);
    return a;
}

static void test_identical(void)
{
    scene s;
    accel *a = load_shapes(&s);
    if (!a)
        return;
    CHECK(accel_packets_ok(a));
    rng r;
    rng_seed(&r, 17, 5);
    int rays = 0, hits = 0, bad = 0, shapes_hit[8] = {0};
    for (int round = 0; round < 400; round++) {
        for (int n = 1; n <= 16; n++) {
            ray q[16];
            make_rays(&r, round & 1, q, n);
            hit hp[16], h1;
            bool fp[16];
            accel_intersect_packet(a, q, n, hp, fp);
            for (int i = 0; i < n; i++) {
                bool f1 = accel_intersect(a, &q[i], &h1, NULL);
                bad += !same_hit(f1, &h1, fp[i], &hp[i]);
                rays++;
                hits += f1;
                if (f1 && h1.shape >= 0 && h1.shape < 8)
                    shapes_hit[h1.shape]++;
            }
        }
    }
    CHECK(bad == 0);
    /* The test means something: many rays hit, and every shape was hit. */
    CHECK(hits > rays / 4 && hits < rays);
    for (int i = 0; i < s.nshapes && i < 8; i++)
        CHECK(shapes_hit[i] > 20);
    accel_free(a);
    scene_free(&s);
}

/* Occlusion packets: each answer as accel_occluded's, with the spheres and
 * disks (lane by lane) among the occluders. */
static void test_occluded(void)
{
    scene s;
    accel *a = load_shapes(&s);
    if (!a)
        return;
    rng r;
    rng_seed(&r, 23, 9);
    int rays = 0, occluded = 0, bad = 0, by_analytic = 0;
    for (int round = 0; round < 400; round++) {
        for (int n = 1; n <= 16; n++) {
            ray q[16];
            make_rays(&r, round & 1, q, n);
            bool op[16];
            accel_occluded_packet(a, q, n, op);
            for (int i = 0; i < n; i++) {
                bool o1 = accel_occluded(a, &q[i], NULL);
                bad += o1 != op[i];
                rays++;
                occluded += o1;
                hit h;
                by_analytic += o1 && accel_intersect(a, &q[i], &h, NULL) && h.shape >= 2;
            }
        }
    }
    CHECK(bad == 0);
    CHECK(occluded > rays / 4 && occluded < rays);
    CHECK(by_analytic > 100);
    accel_free(a);
    scene_free(&s);
}

/* Embree asserts on such rays: the accel must not pass them on. */
static void test_untraceable(void)
{
    scene s;
    accel *a = load_shapes(&s);
    if (!a)
        return;
    vec3 o = v3(0.1f, 0.2f, 6.0f), d = v3(0, 0, -1);
    ray bad[5] = {{v3(NAN, 0, 6), d, 0, INFINITY},
                  {o, v3(0, NAN, -1), 0, INFINITY},
                  {v3(0, 0, 1e19f), d, 0, INFINITY},
                  {o, v3(0, 0, -INFINITY), 0, INFINITY},
                  {o, d, 0, NAN}};
    ray good = {o, d, 0, INFINITY}, miss = {o, v3(0, 1, 0), 0, INFINITY};
    hit h, hg;
    CHECK(accel_intersect(a, &good, &hg, NULL)); /* the sphere at the origin */
    CHECK(!accel_occluded(a, &miss, NULL));
    for (int i = 0; i < 5; i++) {
        CHECK(!accel_intersect(a, &bad[i], &h, NULL));
        CHECK(accel_occluded(a, &bad[i], NULL));
        ray q[3] = {good, bad[i], miss};
        hit hp[3];
        bool fp[3], op[3];
        accel_intersect_packet(a, q, 3, hp, fp);
        CHECK(same_hit(true, &hg, fp[0], &hp[0]) && !fp[1] && !fp[2]);
        accel_occluded_packet(a, q, 3, op);
        CHECK(op[0] && op[1] && !op[2]);
    }
    accel_free(a);
    scene_free(&s);
}

static bool packets_ok(const char *text)
{
    scene s;
    accel *a = NULL;
    if (builder_load_string("packets.pbrt", text, &s) != SL_OK)
        return true;
    bool ok = accel_build(&s, &a) == SL_OK && accel_packets_ok(a);
    accel_free(a);
    scene_free(&s);
    return ok;
}

static void test_refused(void)
{
    CHECK(packets_ok("WorldBegin Shape \"sphere\" WorldEnd\n"));
    /* Alpha cut-outs are filters of the single-ray queries. */
    CHECK(!packets_ok("WorldBegin Texture \"a\" \"float\" \"checkerboard\" "
                      "Shape \"sphere\" \"texture alpha\" \"a\" WorldEnd\n"));
    CHECK(!packets_ok("WorldBegin ObjectBegin \"o\" Shape \"sphere\" ObjectEnd "
                      "ObjectInstance \"o\" WorldEnd\n"));
    /* Medium boundaries are a scene of their own. */
    CHECK(!packets_ok("WorldBegin MakeNamedMedium \"m\" \"string type\" \"homogeneous\" "
                      "MediumInterface \"m\" \"\" Material \"\" Shape \"sphere\" WorldEnd\n"));
}

int main(void)
{
    error_set_quiet(true);
    test_identical();
    test_occluded();
    test_untraceable();
    test_refused();
    return check_done("test_accel_packets");
}
