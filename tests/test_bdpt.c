/* Bidirectional path tracing without casters: equals the path tracer within
 * standard errors on six scenes (Cornell box, glossy MIS, glass caustic,
 * mirror, environment map with a distant light, spot and point lights through
 * a thin lens); each strategy (s, t) alone is unbiased; the MIS weights of all
 * strategies of a path sum to 1; images do not depend on the thread count.
 *
 * Errors: the difference image D = bdpt - path has expectation 0 in every
 * pixel when both are unbiased, so the spread of D inside an image block
 * gives the standard error of the block's mean difference. Every block and
 * the whole image must lie within Z standard errors; renders use fixed seeds.
 * The log prints the relative bias each comparison could detect. */
#include <pthread.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "check.h"
#include "check_bdpt.h"
#include "load/builder.h"
#include "render/bdpt.h"
#include "render/render.h"
#include "trace/accel.h"

static bool quick;
static const char *src_dir;

#define BLOCK 8
#define ZMAX 4.5

static bool load(const char *path, scene *s)
{
    sl_status st = builder_load_file(path, s);
    CHECK(st == SL_OK);
    return st == SL_OK;
}

static int res; /* 0: the scene's resolution */

static bool render(const scene *s, int which, int spp, unsigned long long seed, int threads,
                   int only_s, int only_t, render_result *r)
{
    render_options o = render_options_default();
    o.width = o.height = res;
    o.quiet = true;
    o.threads = threads;
    o.spp = spp;
    o.seed = seed;
    o.previews = false;
    o.plain = true;
    o.integrator = which;
    o.bdpt_s = only_s;
    o.bdpt_t = only_t;
    sl_status st = render_scene(s, &o, r);
    CHECK(st == SL_OK);
    if (st != SL_OK)
        return false;
    CHECK(r->film.dropped == 0);
    return true;
}

static double lum(vec3 v)
{
    return (double)(v.x + v.y + v.z) / 3;
}

/* Compares two films block by block; returns false on a failed check. */
static bool compare(const char *label, const film *a, const film *b)
{
    int W = a->width, H = a->height;
    double tot = 0, tot2 = 0, ma = 0, mb = 0, worst = 0;
    int n = W * H;
    bool ok = true;
    for (int by = 0; by + BLOCK <= H; by += BLOCK)
        for (int bx = 0; bx + BLOCK <= W; bx += BLOCK) {
            double s = 0, s2 = 0;
            for (int y = by; y < by + BLOCK; y++)
                for (int x = bx; x < bx + BLOCK; x++) {
                    double d = lum(film_value(a, 0, x, y)) - lum(film_value(b, 0, x, y));
                    s += d;
                    s2 += d * d;
                }
            int k = BLOCK * BLOCK;
            double mean = s / k, var = (s2 - s * s / k) / (k - 1);
            double se = sqrt(var / k) + 1e-9;
            double z = fabs(mean) / se;
            if (z > worst)
                worst = z;
            if (z > ZMAX)
                printf("  block (%d,%d): difference %.4g, standard error %.3g\n", bx, by, mean, se);
            if (z > ZMAX)
                ok = false;
        }
    for (int y = 0; y < H; y++)
        for (int x = 0; x < W; x++) {
            double va = lum(film_value(a, 0, x, y)), vb = lum(film_value(b, 0, x, y));
            double d = va - vb;
            tot += d;
            tot2 += d * d;
            ma += va;
            mb += vb;
        }
    double mean = tot / n, se = sqrt((tot2 - tot * tot / n) / (n - 1) / n) + 1e-12;
    double z = fabs(mean) / se;
    printf("%-28s mean %.5g vs %.5g, difference %.2f standard errors (detects %.2f%%), worst "
           "block %.2f\n",
           label, ma / n, mb / n, z, 100 * ZMAX * se / (mb / n), worst);
    CHECK(ok);
    CHECK(z < ZMAX);
    return ok && z < ZMAX;
}

static void versus_path(const char *label, const char *path, int spp_path, int spp_bdpt)
{
    scene s;
    if (!load(path, &s))
        return;
    render_result rp, rb;
    if (render(&s, RENDER_PATH, spp_path, 1, 2, -1, -1, &rp)) {
        if (render(&s, RENDER_BDPT, spp_bdpt, 2, 2, -1, -1, &rb)) {
            compare(label, &rb.film, &rp.film);
            render_result_free(&rb);
        }
        render_result_free(&rp);
    }
    scene_free(&s);
}

/* An environment map as a PFM: a bright patch over a dim gradient. */
static bool write_env(const char *path)
{
    FILE *f = fopen(path, "wb");
    if (!f)
        return false;
    int w = 32, h = 16;
    fprintf(f, "PF\n%d %d\n-1.0\n", w, h);
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++) {
            float v[3] = {0.2f + 0.02f * (float)y, 0.3f, 0.4f - 0.01f * (float)x};
            if (x >= 6 && x < 9 && y >= 9 && y < 12)
                v[0] = v[1] = v[2] = 40;
            fwrite(v, sizeof v, 1, f);
        }
    return fclose(f) == 0;
}

static const char *env_scene =
    "LookAt 0 1.2 -4.5  0 0.6 0  0 1 0\n"
    "Camera \"perspective\" \"float fov\" [ 45 ]\n"
    "Film \"image\" \"integer xresolution\" [ 48 ] \"integer yresolution\" [ 48 ]\n"
    "Sampler \"random\" \"integer pixelsamples\" [ 16 ]\n"
    "Integrator \"bdpt\" \"integer maxdepth\" [ 4 ]\n"
    "WorldBegin\n"
    "AttributeBegin\n"
    "  Rotate -90 1 0 0\n"
    "  LightSource \"infinite\" \"string mapname\" [ \"%s\" ]\n"
    "AttributeEnd\n"
    "LightSource \"distant\" \"point from\" [ 1 3 -1 ] \"point to\" [ 0 0 0 ] \"rgb L\" [ 1 0.8 "
    "0.6 "
    "]\n"
    "Material \"matte\" \"rgb Kd\" [ 0.6 0.6 0.6 ]\n"
    "Shape \"trianglemesh\" \"integer indices\" [ 0 1 2 0 2 3 ] \"point P\" [ -3 0 -3  3 0 -3  3 0 "
    "3  -3 0 3 ]\n"
    "AttributeBegin\n"
    "  Translate 0 0.5 0\n"
    "  Material \"plastic\" \"rgb Kd\" [ 0.2 0.4 0.2 ] \"float roughness\" [ 0.1 ]\n"
    "  Shape \"sphere\" \"float radius\" [ 0.5 ]\n"
    "AttributeEnd\n";

static void environment(void)
{
    char pfm[256], text[4096];
    snprintf(pfm, sizeof pfm, "/tmp/sl_test_bdpt_env_%d.pfm", (int)getpid());
    CHECK(write_env(pfm));
    snprintf(text, sizeof text, env_scene, pfm);
    scene s;
    sl_status st = builder_load_string("env.pbrt", text, &s);
    CHECK(st == SL_OK);
    if (st == SL_OK) {
        render_result rp, rb;
        if (render(&s, RENDER_PATH, quick ? 64 : 256, 1, 2, -1, -1, &rp)) {
            if (render(&s, RENDER_BDPT, quick ? 32 : 128, 2, 2, -1, -1, &rb)) {
                compare("environment map + distant", &rb.film, &rp.film);
                render_result_free(&rb);
            }
            render_result_free(&rp);
        }
        scene_free(&s);
    }
    remove(pfm);
}

/* Each strategy (s, t) alone, unweighted, estimates all paths of its length:
 * they must agree with one another (thin lens camera: t = 1 uses its We). */
static void strategies(void)
{
    char path[4096];
    snprintf(path, sizeof path, "%s/tests/scenes/bdpt_strategies.pbrt", src_dir);
    scene s;
    if (!load(path, &s))
        return;
    int spp = quick ? 32 : 128;
    for (int depth = 1; depth <= 2; depth++) {
        render_result ref;
        /* (1, depth + 1): next-event estimation, the least noisy here. */
        if (!render(&s, RENDER_BDPT, spp, 7, 2, 1, depth + 1, &ref))
            break;
        for (int sl = 0; sl <= depth + 1; sl++) {
            int t = depth + 2 - sl;
            if (sl == 1)
                continue;
            render_result r;
            if (!render(&s, RENDER_BDPT, sl == 0 ? 4 * spp : spp, 11 + (unsigned)sl, 2, sl, t, &r))
                continue;
            char label[64];
            snprintf(label, sizeof label, "strategy (%d,%d) vs (1,%d)", sl, t, depth + 1);
            compare(label, &r.film, &ref.film);
            render_result_free(&r);
        }
        render_result_free(&ref);
    }
    scene_free(&s);
}

/* The MIS weights of all strategies that can make a path sum to 1. */
static void mis_sum(const char *path)
{
    scene s;
    if (!load(path, &s))
        return;
    accel *a = NULL;
    CHECK(accel_build(&s, &a) == SL_OK);
    double err = 0;
    int paths = check_bdpt_mis(&s, a, NULL, 24, 3, &err);
    printf("MIS weights on %-14s %d paths, largest |sum - 1| %.3g\n", strrchr(path, '/') + 1, paths,
           err);
    CHECK(paths >= 10);
    CHECK(err < 1e-3);
    accel_free(a);
    scene_free(&s);
}

/* Splats from every thread: the same bits with 1 and 3 threads. */
static void thread_independence(const char *path)
{
    scene s;
    if (!load(path, &s))
        return;
    render_result r1, r3;
    if (render(&s, RENDER_BDPT, 4, 5, 1, -1, -1, &r1)) {
        if (render(&s, RENDER_BDPT, 4, 5, 3, -1, -1, &r3)) {
            bool same = true;
            for (int y = 0; y < r1.film.height; y++)
                for (int x = 0; x < r1.film.width; x++) {
                    vec3 a = film_value(&r1.film, 0, x, y), b = film_value(&r3.film, 0, x, y);
                    same = same && a.x == b.x && a.y == b.y && a.z == b.z;
                }
            CHECK(same);
            render_result_free(&r3);
        }
        render_result_free(&r1);
    }
    scene_free(&s);
}

static volatile sig_atomic_t stop_flag;

static void *stopper(void *arg)
{
    (void)arg;
    struct timespec ts = {0, 150 * 1000 * 1000};
    nanosleep(&ts, NULL);
    stop_flag = 1;
    return NULL;
}

/* Interrupted, checkpointed and resumed with another thread count: the same
 * bits as the uninterrupted render (the splats are in the checkpoint). */
static void resume(const char *path)
{
    scene s;
    if (!load(path, &s))
        return;
    char ck[256];
    snprintf(ck, sizeof ck, "/tmp/sl_test_bdpt_ck_%d.bin", (int)getpid());
    render_result full, part, rest;
    render_options o = render_options_default();
    o.quiet = true;
    o.previews = false;
    o.plain = true;
    o.integrator = RENDER_BDPT;
    o.spp = quick ? 8 : 32;
    o.seed = 9;
    o.threads = 2;
    if (render_scene(&s, &o, &full) != SL_OK) {
        CHECK(!"render failed");
        scene_free(&s);
        return;
    }
    render_options oi = o;
    oi.checkpoint = ck;
    oi.checkpoint_every = 0;
    stop_flag = 0;
    oi.stop = &stop_flag;
    pthread_t th;
    pthread_create(&th, NULL, stopper, NULL);
    sl_status st = render_scene(&s, &oi, &part);
    pthread_join(th, NULL);
    CHECK(st == SL_OK);
    if (st == SL_OK) {
        printf("resume: the first render was %sinterrupted (%llu samples)\n",
               part.interrupted ? "" : "not ", part.samples);
        render_result_free(&part);
        render_options orr = o;
        orr.resume = ck;
        orr.checkpoint = ck;
        orr.threads = 1;
        st = render_scene(&s, &orr, &rest);
        CHECK(st == SL_OK);
        if (st == SL_OK) {
            bool same = true;
            for (int y = 0; y < full.film.height; y++)
                for (int x = 0; x < full.film.width; x++) {
                    vec3 a = film_value(&full.film, 0, x, y), b = film_value(&rest.film, 0, x, y);
                    same = same && a.x == b.x && a.y == b.y && a.z == b.z;
                }
            CHECK(same);
            render_result_free(&rest);
        }
    }
    render_result_free(&full);
    remove(ck);
    scene_free(&s);
}

/* The command line: --integrator takes path or bdpt; bdpt renders the casters'
 * layers (test_bdpt_layers checks their values). */
static void command_line(const char *scene_path)
{
    const char *bin = getenv("SL_BINARY");
    if (!bin) {
        printf("no SL_BINARY: command-line checks skipped\n");
        return;
    }
    char cmd[8192];
    snprintf(cmd, sizeof cmd, "%s render %s --integrator bdpx -o /dev/null 2>/dev/null", bin,
             scene_path);
    int rc = system(cmd);
    CHECK(WIFEXITED(rc) && WEXITSTATUS(rc) == 2);
    char out[256];
    snprintf(out, sizeof out, "/tmp/sl_test_bdpt_cl_%d.exr", (int)getpid());
    snprintf(cmd, sizeof cmd,
             "%s render %s --integrator bdpt --casters Chrome --spp 1 --quiet -o %s && %s info %s "
             "| grep -q Shadow.Chrome",
             bin, scene_path, out, bin, out);
    rc = system(cmd);
    CHECK(WIFEXITED(rc) && WEXITSTATUS(rc) == 0);
    remove(out);
}

int main(void)
{
    quick = getenv("SL_TEST_QUICK") != NULL;
    src_dir = getenv("SL_SOURCE_DIR");
    if (!src_dir)
        src_dir = "..";
    char p[4096];
    /* Quick (sanitizers): bdpt at a quarter; the path tracer, whose caustics are
     * heavy-tailed, at half. */
    int q = quick ? 4 : 1, qp = quick ? 2 : 1;
#define SCENE(name) (snprintf(p, sizeof p, "%s/tests/scenes/%s", src_dir, name), p)
    versus_path("glossy MIS", SCENE("bdpt_glossy.pbrt"), 512 / qp, 128 / q);
    versus_path("glass caustic", SCENE("bdpt_caustic.pbrt"), 1024 / qp, 128 / q);
    versus_path("mirror", SCENE("bdpt_mirror.pbrt"), 512, 128 / q);
    versus_path("spot + point, thin lens", SCENE("bdpt_spot.pbrt"), 256 / qp, 128 / q);
    environment();
    const char *shared = getenv("SL_SHARED_DIR");
    char cb[4096];
    struct stat st;
    snprintf(cb, sizeof cb, "%s/scenes/cornell-box/scene.pbrt", shared ? shared : "");
    if (shared && stat(cb, &st) == 0) {
        res = 48;
        versus_path("Cornell box", cb, 64 / q, 16 / q);
        res = 0;
    } else {
        printf("no shared scenes: the Cornell box is skipped\n");
    }
    strategies();
    mis_sum(SCENE("bdpt_glossy.pbrt"));
    mis_sum(SCENE("bdpt_caustic.pbrt"));
    mis_sum(SCENE("bdpt_mirror.pbrt"));
    thread_independence(SCENE("bdpt_caustic.pbrt"));
    resume(SCENE("bdpt_glossy.pbrt"));
    command_line(SCENE("bdpt_glossy.pbrt"));
    return check_done("test_bdpt");
}
