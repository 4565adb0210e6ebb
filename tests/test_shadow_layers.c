/* Shadow layers against their definitions (docs METHOD.md), statistically.
 *
 * Every layer of one layered render must agree in expectation with what it
 * stands for: Shadow.c with T_c - B_c (the invisible and black-body reference
 * renders), the main layer with a plain render, Scattered.c with I - B_c.
 * Agreement is judged per 8x8 block and over the whole image against the
 * standard error estimated from each pixel's sample variance (the renders
 * compared use different seeds, so their variances add). The identities that
 * hold sample by sample (per-light and direct/indirect splits) are checked to
 * float rounding, and a point light over a plane gives an exact direct
 * shadow in closed form. Fixed seeds throughout; SL_TEST_QUICK=1 divides the
 * sample counts by 4. SL_VERBOSE=1 prints every comparison; SL_TEST_SEED=k
 * shifts every seed (to measure how often a correct renderer would fail). */
#include <float.h>
#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "load/builder.h"
#include "shading/camera.h"
#include "check.h"
#include "check_names.h"
#include "render/render.h"

#define RES 32
#define BLOCK 8
#define MAX_TERMS 6

static bool quick, verbose;
static int spp_scale = 1;              /* divides every sample count */
static unsigned long long seed_offset; /* SL_TEST_SEED: to probe the false-alarm rate */

/* ---- scenes ---- */

#define CAMERA                                                                                     \
    "LookAt 0 -3.6 3.2  0 0.2 0.4  0 0 1\n"                                                        \
    "Camera \"perspective\" \"float fov\" [45]\n"                                                  \
    "Film \"image\" \"integer xresolution\" [32] \"integer yresolution\" [32]\n"                   \
    "Sampler \"random\" \"integer pixelsamples\" [16]\n"

#define QUAD(x0, y0, z0, x1, y1, z1, x2, y2, z2, x3, y3, z3)                                       \
    "Shape \"trianglemesh\" \"integer indices\" [0 1 2 0 2 3] \"point P\" [" #x0 " " #y0 " " #z0   \
    " " #x1 " " #y1 " " #z1 " " #x2 " " #y2 " " #z2 " " #x3 " " #y3 " " #z3 "]\n"

/* A square light of side 1.6 at height 3, emitting both ways. */
#define AREA_LIGHT(L)                                                                              \
    "AttributeBegin\n"                                                                             \
    "AreaLightSource \"diffuse\" \"rgb L\" [" L "] \"bool twosided\" \"true\"\n"                   \
    "Material \"matte\" \"rgb Kd\" [0 0 0]\n" QUAD(-0.8, -0.8, 3, 0.8, -0.8, 3, 0.8, 0.8, 3, -0.8, \
                                                   0.8, 3) "AttributeEnd\n"

#define FLOOR                                                                                      \
    "AttributeBegin\n"                                                                             \
    "Material \"identifier\" \"string identifier\" \"Floor\" \"string material\" \"matte\" "       \
    "\"rgb Kd\" [0.6 0.6 0.6]\n" QUAD(-20, -20, 0, 20, -20, 0, 20, 20, 0, -20, 20,                 \
                                      0) "AttributeEnd\n"

#define WALL                                                                                       \
    "AttributeBegin\n"                                                                             \
    "Material \"identifier\" \"string identifier\" \"Wall\" \"string material\" \"matte\" "        \
    "\"rgb Kd\" [0.5 0.6 0.4]\n" QUAD(-20, 2, 0, 20, 2, 0, 20, 2, 20, -20, 2, 20) "AttributeEnd\n"

#define SPHERE(name, material, x, y, z, r)                                                         \
    "AttributeBegin\n"                                                                             \
    "Material \"identifier\" \"string identifier\" \"" name "\" " material "\n"                    \
    "Translate " #x " " #y " " #z "\n"                                                             \
    "Shape \"sphere\" \"float radius\" [" #r "]\n"                                                 \
    "AttributeEnd\n"

#define MATTE_BALL                                                                                 \
    SPHERE("Ball", "\"string material\" \"matte\" \"rgb Kd\" [0.7 0.3 0.3]", 0, 0, 0.6, 0.6)
#define BALL_X 0.0
#define BALL_Y 0.0
#define BALL_Z 0.6
#define BALL_R 0.6

/* Matte floor and wall, a matte ball caster under an area light. */
static const char *scene_matte =
    CAMERA "Integrator \"shadow\" \"integer maxdepth\" [5] \"string casters\" [\"Ball\"]\n"
           "WorldBegin\n" AREA_LIGHT("5 5 5") FLOOR WALL MATTE_BALL;

/* A mirror wall (not a caster) behind a matte ball shows its shadow in
 * reflection; a chrome ball caster reflects both and casts its own shadow. */
static const char *scene_mirror = CAMERA
    "Integrator \"shadow\" \"integer maxdepth\" [5] \"string casters\" [\"Ball\" \"Chrome\"]\n"
    "WorldBegin\n"
    "LightSource \"infinite\" \"rgb L\" [0.3 0.3 0.3]\n" AREA_LIGHT("5 5 5") FLOOR
    "AttributeBegin\n"
    "Material \"identifier\" \"string identifier\" \"Mirror\" \"string material\" \"mirror\" "
    "\"rgb Kr\" [0.9 0.9 0.9]\n" QUAD(-3, 1.2, 0, 3, 1.2, 0, 3, 1.2, 3, -3, 1.2,
                                      3) "AttributeEnd\n" MATTE_BALL
        SPHERE("Chrome", "\"string material\" \"mirror\" \"rgb Kr\" [0.8 0.8 0.8]", -1.1, -0.5,
               0.35, 0.35);

/* A tinted glass ball: its light reaches the floor coloured. */
static const char *scene_glass = CAMERA
    "Integrator \"shadow\" \"integer maxdepth\" [6] \"string casters\" [\"Glass\"]\n"
    "WorldBegin\n"
    "LightSource \"infinite\" \"rgb L\" [0.3 0.3 0.3]\n" AREA_LIGHT("5 5 5") FLOOR WALL SPHERE(
        "Glass",
        "\"string material\" \"glass\" \"rgb Kt\" [0.95 0.6 0.25] \"rgb Kr\" [1 1 1] "
        "\"float eta\" [1.5]",
        0, 0, 0.6, 0.6);

/* A caster whose own shadow stays in the image: the object "Ball" is the
 * ball and a small sphere in its shadow from the point light. */
#define SMALL_X 0.9
#define SMALL_Y 0.3
#define SMALL_Z 0.25
#define SMALL_R 0.22
static const char *scene_noself = CAMERA
    "Integrator \"shadow\" \"integer maxdepth\" [5] \"string casters\" [\"Ball\"]\n"
    "  \"string noselfshadow\" [\"Ball\"]\n"
    "WorldBegin\n" AREA_LIGHT(
        "4 4 4") "LightSource \"point\" \"rgb I\" [4 4 4] \"point from\" [-1.8 -0.6 1.1]\n" FLOOR
        WALL MATTE_BALL SPHERE("Ball", "\"string material\" \"matte\" \"rgb Kd\" [0.7 0.3 0.3]",
                               0.9, 0.3, 0.25, 0.22);

/* Only the floor catches shadows: the ball's shadow on the wall stays in I. */
static const char *scene_catchers = CAMERA
    "Integrator \"shadow\" \"integer maxdepth\" [5] \"string casters\" [\"Ball\"]\n"
    "  \"string catchers\" [\"Floor\"]\n"
    "WorldBegin\n" AREA_LIGHT(
        "5 5 5") "LightSource \"point\" \"rgb I\" [3 3 3] \"point from\" [0 -1.5 1.2]\n" FLOOR WALL
        MATTE_BALL;

/* Two casters whose shadows overlap: the low point light lines them up, so
 * some floor points are shadowed by both (a shadow of no layer). */
static const char *scene_two = CAMERA
    "Integrator \"shadow\" \"integer maxdepth\" [5] \"string casters\" [\"Left\" \"Right\"]\n"
    "WorldBegin\n" AREA_LIGHT(
        "4 4 4") "LightSource \"point\" \"rgb I\" [4 4 4] \"point from\" [2.6 0.3 1.0]\n" FLOOR WALL
        SPHERE("Left", "\"string material\" \"matte\" \"rgb Kd\" [0.3 0.6 0.3]", -0.45, 0, 0.4, 0.4)
            SPHERE("Right",
                   "\"string material\" \"plastic\" \"rgb Kd\" [0.3 0.3 0.7] "
                   "\"rgb Ks\" [0.3 0.3 0.3] \"float roughness\" [0.1]",
                   0.45, 0.25, 0.45, 0.45);

/* Two lights (area light 0, point light 1) for the split identities. */
static const char *scene_two_lights = CAMERA
    "Integrator \"shadow\" \"integer maxdepth\" [5] \"string casters\" [\"Ball\"]\n"
    "WorldBegin\n" AREA_LIGHT(
        "5 5 5") "LightSource \"point\" \"rgb I\" [3 3 3] \"point from\" [1.5 -1 2.5]\n" FLOOR WALL
        MATTE_BALL;

/* ---- rendering ---- */

typedef struct spec {
    int spp;
    unsigned long long seed;
    bool plain;
    const char *reference;
    const char *casters, *catchers, *noself;
    float skip;
    const char *skip_mode;
    int split_lights, split_direct, scattered;
} spec;

static spec spec_make(int spp, unsigned long long seed)
{
    spec s = {0};
    s.spp = spp / spp_scale > 1 ? spp / spp_scale : 2;
    s.seed = seed + seed_offset;
    s.skip = -1;
    s.split_lights = s.split_direct = -1;
    return s;
}

static double render_seconds;

static sl_status render(const scene *s, spec sp, render_result *r)
{
    render_options o = render_options_default();
    o.quiet = true;
    o.threads = 2;
    o.spp = sp.spp;
    o.seed = sp.seed;
    o.squares = true;
    o.previews = false;
    o.plain = sp.plain;
    o.shadow.reference = sp.reference;
    o.shadow.casters = sp.casters;
    o.shadow.catchers = sp.catchers;
    o.shadow.noselfshadow = sp.noself;
    o.shadow.skip_prob = sp.skip;
    o.shadow.skip_mode = sp.skip_mode;
    o.shadow.split_lights = sp.split_lights;
    o.shadow.split_direct = sp.split_direct;
    o.shadow.scattered = sp.scattered;
    sl_status st = render_scene(s, &o, r);
    if (st == SL_OK)
        render_seconds += r->seconds;
    return st;
}

/* Renders or records a failure (r is then zeroed and has no layers). */
static bool render_ok(const scene *s, spec sp, render_result *r, const char *what)
{
    if (render(s, sp, r) != SL_OK) {
        fprintf(stderr, "render failed: %s\n", what);
        CHECK(!"render failed");
        memset(r, 0, sizeof *r);
        return false;
    }
    return true;
}

static bool load(const char *name, const char *text, scene *s)
{
    if (builder_load_string(name, text, s) != SL_OK) {
        fprintf(stderr, "scene %s does not load\n", name);
        CHECK(!"scene loads");
        return false;
    }
    return true;
}

static int layer_of(const render_result *r, const char *name)
{
    int l = film_find_layer(&r->film, name);
    if (l < 0) {
        fprintf(stderr, "no layer \"%s\"\n", name);
        CHECK(!"layer exists");
    }
    return l;
}

/* ---- statistics ---- */

/* A layer times a coefficient. Layers of the same film are correlated, so
 * their standard errors add linearly (a bound); different films are
 * independent renders and their variances add. */
typedef struct term {
    const film *f;
    int layer;
    double k;
} term;

typedef struct expr {
    term t[MAX_TERMS];
    int n;
    const double *expected; /* subtracted, per pixel RGB (W*H*3); NULL: 0 */
    const bool *mask;       /* pixels taken; NULL: all */
} expr;

static void pixel_stats(const expr *e, int x, int y, int c, double *value, double *var,
                        double *scale)
{
    const film *f0 = e->t[0].f;
    double v = 0, a = 0, vtot = 0;
    bool done[MAX_TERMS] = {false};
    for (int i = 0; i < e->n; i++) {
        if (done[i])
            continue;
        double sd = 0; /* the film's terms, added linearly */
        for (int j = i; j < e->n; j++) {
            if (e->t[j].f != e->t[i].f)
                continue;
            done[j] = true;
            double val = (double)v3_get(film_value(e->t[j].f, e->t[j].layer, x, y), c);
            double vv = (double)v3_get(film_variance(e->t[j].f, e->t[j].layer, x, y), c);
            /* The film's float sums of squares lose the variance of a pixel
             * whose samples barely differ (it comes out 0): its estimate is
             * only good to about FLT_EPSILON * mean^2. */
            vv += (double)FLT_EPSILON * val * val;
            v += e->t[j].k * val;
            a += fabs(e->t[j].k * val);
            sd += fabs(e->t[j].k) * sqrt(vv);
        }
        vtot += sd * sd;
    }
    if (e->expected) {
        double ex = e->expected[((size_t)y * (size_t)f0->width + (size_t)x) * 3 + (size_t)c];
        v -= ex;
        a += fabs(ex);
    }
    *value = v;
    *var = vtot;
    *scale = a;
}

/* Float rounding of the film's sums, and zero-variance pixels. */
static double tiny(double scale)
{
    return 1e-6 + 2e-5 * scale;
}

typedef struct zstats {
    double mean[3], sigma[3], scale[3]; /* over the whole (masked) image */
    double max_z;                       /* over blocks and channels */
    int beyond3, nblocks;               /* blocks beyond 3 sigma in some channel, of all */
    bool block_fail;                    /* some block beyond 5 sigma */
} zstats;

static zstats expr_stats(const expr *e)
{
    zstats z = {0};
    const film *f = e->t[0].f;
    int W = f->width, H = f->height;
    double tv[3] = {0}, tvar[3] = {0}, ts[3] = {0};
    int tn = 0;
    for (int by = 0; by < H; by += BLOCK)
        for (int bx = 0; bx < W; bx += BLOCK) {
            double bv[3] = {0}, bvar[3] = {0}, bs[3] = {0};
            int n = 0;
            for (int y = by; y < by + BLOCK && y < H; y++)
                for (int x = bx; x < bx + BLOCK && x < W; x++) {
                    if (e->mask && !e->mask[y * W + x])
                        continue;
                    n++;
                    for (int c = 0; c < 3; c++) {
                        double v, var, s;
                        pixel_stats(e, x, y, c, &v, &var, &s);
                        bv[c] += v, bvar[c] += var, bs[c] += s;
                    }
                }
            if (n == 0)
                continue;
            tn += n;
            z.nblocks++;
            double bz = 0;
            for (int c = 0; c < 3; c++) {
                tv[c] += bv[c], tvar[c] += bvar[c], ts[c] += bs[c];
                double m = bv[c] / n, sd = sqrt(bvar[c]) / n, s = bs[c] / n;
                double d = fabs(m) - tiny(s);
                double zz = d <= 0 ? 0 : sd > 0 ? d / sd : (double)INFINITY;
                if (zz > bz)
                    bz = zz;
                if (zz > 5)
                    z.block_fail = true;
            }
            /* Channels share their paths: count blocks, not channels. */
            if (bz > 3)
                z.beyond3++;
            if (bz > z.max_z)
                z.max_z = bz;
        }
    for (int c = 0; c < 3; c++) {
        z.mean[c] = tn ? tv[c] / tn : 0;
        z.sigma[c] = tn ? sqrt(tvar[c]) / tn : 0;
        z.scale[c] = tn ? ts[c] / tn : 0;
    }
    return z;
}

/* The expression is 0 in expectation: no block beyond 5 sigma in any
 * channel (a Bonferroni-style bound for the thousand-odd block-channel pairs
 * of the suite), at most 2 + n/25 of the n blocks beyond 3 sigma (a correct
 * renderer has 0.3 to 0.8% of them there), and the image total within 4
 * sigma. */
static void check_zero(const char *label, const expr *e)
{
    for (int i = 0; i < e->n; i++)
        if (!e->t[i].f || e->t[i].layer < 0) {
            fprintf(stderr, "%s: missing render or layer\n", label);
            CHECK(!"expression complete");
            return;
        }
    zstats z = expr_stats(e);
    bool total_ok = true;
    double worst = 0;
    int wc = 0;
    for (int c = 0; c < 3; c++) {
        double d = fabs(z.mean[c]) - tiny(z.scale[c]);
        double zz = d <= 0 ? 0 : z.sigma[c] > 0 ? d / z.sigma[c] : (double)INFINITY;
        if (zz > 4)
            total_ok = false;
        if (zz >= worst)
            worst = zz, wc = c;
    }
    int allowed = 2 + z.nblocks / 25;
    bool ok = total_ok && !z.block_fail && z.beyond3 <= allowed;
    if (verbose || !ok)
        fprintf(ok ? stdout : stderr,
                "%-44s %s total diff %+.5f +- %.5f (ch %d, %.2f sigma; |terms| %.4f) blocks: "
                "max %.2f sigma, %d/%d beyond 3\n",
                label, ok ? "ok  " : "FAIL", z.mean[wc], z.sigma[wc], wc, worst, z.scale[wc],
                z.max_z, z.beyond3, z.nblocks);
    CHECK(total_ok);
    CHECK(!z.block_fail);
    CHECK(z.beyond3 <= allowed);
}

/* The layer is clearly non-zero: its image mean exceeds nsigma standard
 * errors in some channel (so that the comparisons above can fail). */
static void check_signal(const char *label, const film *f, int layer, const bool *mask,
                         double nsigma)
{
    if (!f || layer < 0)
        return;
    expr e = {{{f, layer, 1}}, 1, NULL, mask};
    zstats z = expr_stats(&e);
    double best = 0;
    for (int c = 0; c < 3; c++)
        if (z.sigma[c] > 0 && z.mean[c] / z.sigma[c] > best)
            best = z.mean[c] / z.sigma[c];
    if (verbose || !(best > nsigma))
        printf("%-44s signal: mean %.5f %.5f %.5f, %.1f sigma\n", label, z.mean[0], z.mean[1],
               z.mean[2], best);
    CHECK(best > nsigma);
}

/* ---- unbiasedness on small scenes ---- */

static bool hits_sphere(vec3 o, vec3 d, double cx, double cy, double cz, double r)
{
    double ox = (double)o.x - cx, oy = (double)o.y - cy, oz = (double)o.z - cz;
    double dx = (double)d.x, dy = (double)d.y, dz = (double)d.z;
    double b = ox * dx + oy * dy + oz * dz, c = ox * ox + oy * oy + oz * oz - r * r;
    double a = dx * dx + dy * dy + dz * dz;
    double disc = b * b - a * c;
    return disc > 0 && (-b + sqrt(disc)) > 0;
}

typedef struct sphere_geo {
    double x, y, z, r;
} sphere_geo;

static const sphere_geo ball_geo[] = {{BALL_X, BALL_Y, BALL_Z, BALL_R}};
static const sphere_geo noself_geo[] = {{BALL_X, BALL_Y, BALL_Z, BALL_R},
                                        {SMALL_X, SMALL_Y, SMALL_Z, SMALL_R}};

/* Pixels all of whose sub-pixel rays hit one of the spheres (shrunk by a
 * margin); the spheres must lie in front of everything else. */
static int ball_pixels(const scene *s, int W, int H, const sphere_geo *g, int ng, bool *mask)
{
    camera cam;
    camera_init(&cam, &s->camera, W, H);
    int n = 0;
    for (int y = 0; y < H; y++)
        for (int x = 0; x < W; x++) {
            bool all = true;
            for (int j = 0; j <= 8 && all; j++)
                for (int i = 0; i <= 8 && all; i++) {
                    ray r;
                    camera_ray(&cam, (float)x + (float)i / 8, (float)y + (float)j / 8,
                               v2(0.5f, 0.5f), &r);
                    bool any = false;
                    for (int k = 0; k < ng; k++)
                        any |= hits_sphere(r.o, r.d, g[k].x, g[k].y, g[k].z, g[k].r - 0.02);
                    all = any;
                }
            mask[y * W + x] = all;
            n += all;
        }
    return n;
}

typedef struct scene_test {
    const char *name, *text;
    const char *const *casters;
    int ncasters;
    bool scattered;    /* also Scattered.c == I - B_c */
    bool tinted;       /* the scattered light is redder than blue */
    const bool *focus; /* pixels compared again on their own (small effects there) */
} scene_test;

/* The expression is 0 pixel by pixel up to float rounding (its terms sum the
 * same samples in another order): |sum| <= 1e-4 sum |terms| + abs_tol. */
static void check_exact(const char *label, const expr *e, double abs_tol)
{
    for (int i = 0; i < e->n; i++)
        if (e->t[i].layer < 0)
            return;
    const film *f0 = e->t[0].f;
    int bad = 0;
    double worst = 0, sum_first = 0;
    for (int y = 0; y < f0->height; y++)
        for (int x = 0; x < f0->width; x++)
            for (int c = 0; c < 3; c++) {
                double s = 0, a = 0;
                for (int i = 0; i < e->n; i++) {
                    double v =
                        e->t[i].k * (double)v3_get(film_value(e->t[i].f, e->t[i].layer, x, y), c);
                    s += v;
                    a += fabs(v);
                    if (i == 0)
                        sum_first += v;
                }
                if (fabs(s) > 1e-4 * a + abs_tol)
                    bad++;
                worst = fabs(s) > worst ? fabs(s) : worst;
            }
    if (verbose || bad)
        printf("%-44s %d pixel-channels off, worst %.3g (layer sum %.4f)\n", label, bad, worst,
               sum_first);
    CHECK(bad == 0);
    CHECK(sum_first > 0); /* not vacuous */
}

/* Skip mode "both" follows both outcomes of every skip decision with the
 * same sample values, so each Shadow.c is exactly the naive T_c - B_c of the
 * same seed, and the main layer is still an ordinary render. */
static void test_skip_both(const scene_test *ts, const scene *s, const render_result *P, bool okp,
                           int spp)
{
    char label[128], ref[128], layer[128];
    render_result L;
    /* Half the samples: the identity is exact, and I - plain stays sensitive. */
    spec sl = spec_make(spp / 2, 44);
    sl.skip_mode = "both";
    if (!render_ok(s, sl, &L, ts->name))
        return;
    CHECK(L.has_shadow && L.shadow.skip_both);
    if (okp) {
        expr e = {{{&L.film, 0, 1}, {&P->film, 0, -1}}, 2, NULL, NULL};
        snprintf(label, sizeof label, "%s: both: I - plain", ts->name);
        check_zero(label, &e);
    }
    for (int c = 0; c < ts->ncasters; c++) {
        render_result T, B;
        spec st = spec_make(spp / 2, 44), sb = spec_make(spp / 2, 44);
        snprintf(ref, sizeof ref, "invisible:%s", ts->casters[c]);
        st.reference = ref;
        bool okt = render_ok(s, st, &T, ref);
        char ref_b[128];
        snprintf(ref_b, sizeof ref_b, "blackbody:%s", ts->casters[c]);
        sb.reference = ref_b;
        bool okb = render_ok(s, sb, &B, ref_b);
        snprintf(layer, sizeof layer, "Shadow.%s", ts->casters[c]);
        int ls = layer_of(&L, layer);
        if (okt && okb && ls >= 0) {
            snprintf(label, sizeof label, "%s: both: %s == T - B, same seed", ts->name,
                     ts->casters[c]);
            expr e = {{{&L.film, ls, 1}, {&T.film, 0, -1}, {&B.film, 0, 1}}, 3, NULL, NULL};
            check_exact(label, &e, 1e-6);
        }
        render_result_free(&T);
        render_result_free(&B);
    }
    render_result_free(&L);
}

/* For each caster: Shadow.c == T_c - B_c; the main layer == a plain render;
 * with scattered, Scattered.c == I - B_c. */
static void test_scene(const scene_test *ts, int spp)
{
    const char *name = ts->name, *const *casters = ts->casters;
    bool scattered = ts->scattered, tinted = ts->tinted;
    int ncasters = ts->ncasters;
    const char *text = ts->text;
    scene s;
    if (!load(name, text, &s))
        return;
    char label[128];
    render_result L, P;
    spec sl = spec_make(spp, 11);
    sl.scattered = scattered;
    bool okl = render_ok(&s, sl, &L, name);
    spec sp = spec_make(spp, 22);
    sp.plain = true;
    bool okp = render_ok(&s, sp, &P, name);
    if (okl && okp) {
        expr e = {{{&L.film, 0, 1}, {&P.film, 0, -1}}, 2, NULL, NULL};
        snprintf(label, sizeof label, "%s: I - plain", name);
        check_zero(label, &e);
    }
    for (int c = 0; c < ncasters; c++) {
        char ref[128], layer[128];
        render_result T, B;
        snprintf(ref, sizeof ref, "invisible:%s", casters[c]);
        spec st = spec_make(spp, 33 + 10 * (unsigned long long)c);
        st.reference = ref;
        bool okt = render_ok(&s, st, &T, ref);
        snprintf(ref, sizeof ref, "blackbody:%s", casters[c]);
        spec sb = spec_make(spp, 34 + 10 * (unsigned long long)c);
        sb.reference = ref;
        bool okb = render_ok(&s, sb, &B, ref);
        if (okl && okt && okb) {
            snprintf(layer, sizeof layer, "Shadow.%s", casters[c]);
            int ls = layer_of(&L, layer);
            expr e = {{{&L.film, ls, 1}, {&T.film, 0, -1}, {&B.film, 0, 1}}, 3, NULL, NULL};
            snprintf(label, sizeof label, "%s: Shadow.%s - (T - B)", name, casters[c]);
            check_zero(label, &e);
            check_signal(label, &L.film, ls, NULL, quick ? 8 : 15);
            if (ts->focus) {
                e.mask = ts->focus;
                snprintf(label, sizeof label, "%s: Shadow.%s - (T - B) on the caster", name,
                         casters[c]);
                check_zero(label, &e);
            }
            if (scattered && okp) {
                snprintf(layer, sizeof layer, "Scattered.%s", casters[c]);
                int lc = layer_of(&L, layer);
                expr e2 = {{{&L.film, lc, 1}, {&P.film, 0, -1}, {&B.film, 0, 1}}, 3, NULL, NULL};
                snprintf(label, sizeof label, "%s: Scattered.%s - (I - B)", name, casters[c]);
                check_zero(label, &e2);
                check_signal(label, &L.film, lc, NULL, quick ? 8 : 15);
                if (tinted && lc >= 0) {
                    /* Light through the tinted glass: red well above blue. */
                    expr e3 = {{{&L.film, lc, 1}}, 1, NULL, NULL};
                    zstats z = expr_stats(&e3);
                    double d = z.mean[0] - z.mean[2], sd = z.sigma[0] + z.sigma[2];
                    if (verbose || !(d > 10 * sd))
                        printf("%-44s red - blue %.5f +- %.5f\n", label, d, sd);
                    CHECK(d > 10 * sd);
                }
            }
        }
        render_result_free(&T);
        render_result_free(&B);
    }
    test_skip_both(ts, &s, &P, okp, spp);
    render_result_free(&L);
    render_result_free(&P);
    scene_free(&s);
}

/* ---- identities ---- */

/* Each sample adds the same value to the total and to one part. */
static void check_sum_exact(const char *label, const film *f, int total, const int *parts,
                            int nparts)
{
    expr e = {{{f, total, 1}}, 1, NULL, NULL};
    for (int i = 0; i < nparts && e.n < MAX_TERMS; i++)
        e.t[e.n++] = (term){f, parts[i], -1};
    check_exact(label, &e, 1e-7);
}

static void test_identities(int spp)
{
    scene s;
    if (!load("two_lights", scene_two_lights, &s))
        return;
    render_result R;
    spec sp = spec_make(spp, 101);
    sp.split_lights = 1;
    sp.split_direct = 1;
    if (render_ok(&s, sp, &R, "split lights")) {
        int total = layer_of(&R, "Shadow.Ball");
        int l[2] = {layer_of(&R, check_layer(LAYER_SHADOW, "Ball", 0, LAYER_PART_ALL)),
                    layer_of(&R, check_layer(LAYER_SHADOW, "Ball", 1, LAYER_PART_ALL))};
        check_sum_exact("two lights: Light0 + Light1 == Shadow", &R.film, total, l, 2);
        for (int i = 0; i < 2; i++) {
            char label[96];
            int parts[2] = {
                layer_of(&R, check_layer(LAYER_SHADOW, "Ball", i, LAYER_PART_DIRECT)),
                layer_of(&R, check_layer(LAYER_SHADOW, "Ball", i, LAYER_PART_INDIRECT))};
            snprintf(label, sizeof label, "two lights: Light%d Direct + Indirect", i);
            check_sum_exact(label, &R.film, l[i], parts, 2);
        }
        /* Both lights shadow the floor: neither part is empty. */
        check_signal("two lights: Shadow.Ball.Light0", &R.film, l[0], NULL, 10);
        check_signal("two lights: Shadow.Ball.Light1", &R.film, l[1], NULL, 10);
        check_signal(
            "two lights: Shadow.Ball.Light0.Indirect", &R.film,
            film_find_layer(&R.film, check_layer(LAYER_SHADOW, "Ball", 0, LAYER_PART_INDIRECT)),
            NULL, 5);
        CHECK(film_find_layer(&R.film, check_layer(LAYER_SHADOW, "Ball", 2, LAYER_PART_ALL)) < 0);
    }
    /* Per light, statistically: light i's part is the shadow layer of the
     * scene with light i alone. */
    static const char *const alone[2] = {
        CAMERA "Integrator \"shadow\" \"integer maxdepth\" [5] \"string casters\" [\"Ball\"]\n"
               "WorldBegin\n" AREA_LIGHT("5 5 5") FLOOR WALL MATTE_BALL,
        CAMERA "Integrator \"shadow\" \"integer maxdepth\" [5] \"string casters\" [\"Ball\"]\n"
               "WorldBegin\n"
               "LightSource \"point\" \"rgb I\" [3 3 3] \"point from\" [1.5 -1 2.5]\n" FLOOR WALL
                   MATTE_BALL,
    };
    for (int i = 0; i < 2 && R.film.nlayers > 0; i++) {
        scene one;
        render_result O;
        if (!load("one light", alone[i], &one))
            continue;
        if (render_ok(&one, spec_make(spp, 110 + (unsigned long long)i), &O, "one light")) {
            char label[128], name[32];
            snprintf(name, sizeof name, "%s", check_layer(LAYER_SHADOW, "Ball", i, LAYER_PART_ALL));
            snprintf(label, sizeof label, "two lights: %s - Shadow of light %d alone", name, i);
            int lr = layer_of(&R, name), lo = layer_of(&O, "Shadow.Ball");
            expr e = {{{&R.film, lr, 1}, {&O.film, lo, -1}}, 2, NULL, NULL};
            check_zero(label, &e);
        }
        render_result_free(&O);
        scene_free(&one);
    }
    render_result_free(&R);

    render_result D;
    sp = spec_make(spp, 102);
    sp.split_direct = 1;
    if (render_ok(&s, sp, &D, "split direct")) {
        int total = layer_of(&D, "Shadow.Ball");
        int parts[2] = {layer_of(&D, check_layer(LAYER_SHADOW, "Ball", -1, LAYER_PART_DIRECT)),
                        layer_of(&D, check_layer(LAYER_SHADOW, "Ball", -1, LAYER_PART_INDIRECT))};
        check_sum_exact("two lights: Direct + Indirect == Shadow", &D.film, total, parts, 2);
        check_signal("two lights: Shadow.Ball.Indirect", &D.film, parts[1], NULL, 5);
        CHECK(film_find_layer(&D.film, check_layer(LAYER_SHADOW, "Ball", 0, LAYER_PART_ALL)) < 0);
    }
    render_result_free(&D);

    /* The skip probability moves noise between layers, not their means. */
    render_result A, Bq;
    spec sa = spec_make(spp, 103), sb = spec_make(spp, 104);
    sa.skip = 0.25f;
    sb.skip = 0.75f;
    if (render_ok(&s, sa, &A, "skip 0.25") && render_ok(&s, sb, &Bq, "skip 0.75")) {
        expr e = {{{&A.film, 0, 1}, {&Bq.film, 0, -1}}, 2, NULL, NULL};
        check_zero("skipprob 0.25 vs 0.75: I", &e);
        int la = layer_of(&A, "Shadow.Ball"), lb = layer_of(&Bq, "Shadow.Ball");
        expr e2 = {{{&A.film, la, 1}, {&Bq.film, lb, -1}}, 2, NULL, NULL};
        check_zero("skipprob 0.25 vs 0.75: Shadow.Ball", &e2);
        CHECK(A.has_shadow && fabsf(A.shadow.skip_prob - 0.25f) < 1e-6f);
    }
    render_result_free(&A);
    render_result_free(&Bq);

    /* No casters: the main layer is the plain render of the same seed. */
    render_result N, P;
    spec sn = spec_make(spp / 4, 105), sq = spec_make(spp / 4, 105);
    sn.casters = "";
    sq.plain = true;
    if (render_ok(&s, sn, &N, "no casters") && render_ok(&s, sq, &P, "plain")) {
        CHECK(N.film.nlayers == 1);
        int diff = 0;
        double sum = 0;
        for (int y = 0; y < N.film.height; y++)
            for (int x = 0; x < N.film.width; x++) {
                vec3 a = film_value(&N.film, 0, x, y), b = film_value(&P.film, 0, x, y);
                if (memcmp(&a, &b, sizeof a) != 0)
                    diff++;
                sum += (double)v3_avg(a);
            }
        if (verbose || diff)
            printf("no casters vs plain, same seed: %d pixels differ\n", diff);
        CHECK(diff == 0);
        CHECK(sum > 0);
    }
    render_result_free(&N);
    render_result_free(&P);
    scene_free(&s);

    /* The same with a shadow integrator that names no caster. */
    static const char *no_casters = CAMERA "Integrator \"shadow\" \"integer maxdepth\" [5]\n"
                                           "WorldBegin\n" AREA_LIGHT("5 5 5") FLOOR WALL MATTE_BALL;
    if (!load("no_casters", no_casters, &s))
        return;
    sn = spec_make(spp / 4, 106), sq = spec_make(spp / 4, 106);
    sq.plain = true;
    if (render_ok(&s, sn, &N, "no casters") && render_ok(&s, sq, &P, "plain")) {
        int diff = 0;
        for (int y = 0; y < N.film.height; y++)
            for (int x = 0; x < N.film.width; x++) {
                vec3 a = film_value(&N.film, 0, x, y), b = film_value(&P.film, 0, x, y);
                diff += memcmp(&a, &b, sizeof a) != 0;
            }
        CHECK(diff == 0);
        CHECK(N.film.nlayers == 1);
    }
    render_result_free(&N);
    render_result_free(&P);
    scene_free(&s);
}

/* ---- no-self-shadow: the caster's own surface gets no shadow layer ---- */

static void test_noself(int spp)
{
    scene s;
    if (!load("noself", scene_noself, &s))
        return;
    render_result R, F;
    bool mask[RES * RES];
    int n = ball_pixels(&s, RES, RES, noself_geo, 2, mask);
    CHECK(n >= 20);
    spec sp = spec_make(spp, 201);
    spec sf = spec_make(spp, 202);
    sf.noself = ""; /* the same scene with the self-shadow separated */
    if (render_ok(&s, sp, &R, "noself") && render_ok(&s, sf, &F, "self")) {
        int l = layer_of(&R, "Shadow.Ball"), lf = layer_of(&F, "Shadow.Ball");
        int nonzero = 0;
        for (int i = 0; i < RES * RES; i++)
            if (mask[i] && l >= 0 && !v3_is_black(film_value(&R.film, l, i % RES, i / RES)))
                nonzero++;
        if (verbose || nonzero)
            printf("noself: %d of %d ball pixels with a non-zero Shadow.Ball\n", nonzero, n);
        CHECK(nonzero == 0);
        /* Separated, the ball's shadow on itself (the point light's terminator
         * and the area light hidden by the ball's upper half) is there. */
        check_signal("self shadow: Shadow.Ball on the ball", &F.film, lf, mask, 5);
    }
    render_result_free(&R);
    render_result_free(&F);
    scene_free(&s);
}

/* ---- custom catchers: no shadow layer on what is not a catcher ---- */

/* Whether the ray meets the wall plane y = 2 (z > 0) before the floor, and
 * misses the ball (grown by a margin). */
static bool sees_wall(ray r)
{
    if (hits_sphere(r.o, r.d, BALL_X, BALL_Y, BALL_Z, BALL_R + 0.02))
        return false;
    if (!(r.d.y > 0))
        return false;
    double t = (2.0 - (double)r.o.y) / (double)r.d.y;
    return (double)r.o.z + t * (double)r.d.z > 0.02;
}

static void test_catcher_rule(int spp)
{
    /* Direct lighting only: a camera path that starts on the wall or the
     * ball never reaches a catcher, so it adds nothing to Shadow.Ball. */
    static const char *text = CAMERA
        "Integrator \"shadow\" \"integer maxdepth\" [1] \"string casters\" [\"Ball\"]\n"
        "  \"string catchers\" [\"Floor\"]\n"
        "WorldBegin\n" AREA_LIGHT(
            "5 5 5") "LightSource \"point\" \"rgb I\" [3 3 3] \"point from\" [0 -1.5 1.2]\n" FLOOR
            WALL MATTE_BALL;
    scene s;
    if (!load("catcher rule", text, &s))
        return;
    bool wall[RES * RES], ball[RES * RES];
    int nwall = 0;
    camera cam;
    camera_init(&cam, &s.camera, RES, RES);
    for (int y = 0; y < RES; y++)
        for (int x = 0; x < RES; x++) {
            bool all = true;
            for (int j = 0; j <= 8 && all; j++)
                for (int i = 0; i <= 8 && all; i++) {
                    ray r;
                    camera_ray(&cam, (float)x + (float)i / 8, (float)y + (float)j / 8,
                               v2(0.5f, 0.5f), &r);
                    all = sees_wall(r);
                }
            wall[y * RES + x] = all;
            nwall += all;
        }
    int nball = ball_pixels(&s, RES, RES, ball_geo, 1, ball);
    CHECK(nwall >= 100 && nball >= 20);
    render_result R, A;
    spec sa = spec_make(spp, 401);
    sa.catchers = ""; /* every surface catches */
    if (render_ok(&s, spec_make(spp, 400), &R, "catchers Floor") &&
        render_ok(&s, sa, &A, "all catchers")) {
        int l = layer_of(&R, "Shadow.Ball"), la = layer_of(&A, "Shadow.Ball");
        int nonzero = 0;
        for (int i = 0; i < RES * RES && l >= 0; i++)
            if ((wall[i] || ball[i]) && !v3_is_black(film_value(&R.film, l, i % RES, i / RES)))
                nonzero++;
        if (verbose || nonzero)
            printf("catchers Floor: %d of %d wall and ball pixels with a non-zero Shadow.Ball\n",
                   nonzero, nwall + nball);
        CHECK(nonzero == 0);
        /* With every surface a catcher the ball's shadow on the wall is there. */
        check_signal("all catchers: Shadow.Ball on the wall", &A.film, la, wall, 10);
        /* And the floor keeps its shadow either way. */
        check_signal("catchers Floor: Shadow.Ball", &R.film, l, NULL, 10);
    }
    render_result_free(&R);
    render_result_free(&A);
    scene_free(&s);
}

/* ---- an exact direct shadow ---- */

/* Camera at height EX_H looking straight down (up = +y), a point light at
 * (EX_LX, EX_LY, EX_LH), a sphere at (0, 0, EX_SZ), a plane z = 0 of albedo
 * EX_A, maxdepth 1. The plane's radiance without the sphere is
 * a/pi * I * cos(theta) / d^2 = a I h / (pi d^3). */
#define EX_RES 48
#define EX_H 10.0
#define EX_FOV 40.0
#define EX_LX 0.8
#define EX_LY 0.5
#define EX_LH 4.0
#define EX_I 10.0
#define EX_SZ 2.0
#define EX_SR 0.5
static const double ex_albedo[3] = {0.5, 0.3, 0.2};

static const char *scene_exact =
    "LookAt 0 0 10  0 0 0  0 1 0\n"
    "Camera \"perspective\" \"float fov\" [40]\n"
    "Film \"image\" \"integer xresolution\" [48] \"integer yresolution\" [48]\n"
    "Sampler \"random\" \"integer pixelsamples\" [16]\n"
    "Integrator \"shadow\" \"integer maxdepth\" [1] \"string casters\" [\"Sphere\"]\n"
    "WorldBegin\n"
    "LightSource \"point\" \"rgb I\" [10 10 10] \"point from\" [0.8 0.5 4]\n"
    "AttributeBegin\n"
    "Material \"identifier\" \"string identifier\" \"Plane\" \"string material\" \"matte\" "
    "\"rgb Kd\" [0.5 0.3 0.2]\n" QUAD(
        -100, -100, 0, 100, -100, 0, 100, 100, 0, -100, 100,
        0) "AttributeEnd\n" SPHERE("Sphere",
                                   "\"string material\" \"matte\" \"rgb Kd\" [0.8 0.8 0.8]", 0, 0,
                                   2, 0.5);

/* The plane point seen at raster position (x, y): pbrt's perspective camera
 * maps raster x to world -x and raster y (down) to world -y here. */
static void ex_plane_point(double x, double y, double *px, double *py)
{
    double t = tan(EX_FOV * 0.5 * M_PI / 180.0);
    double sx = -1 + 2 * x / EX_RES, sy = 1 - 2 * y / EX_RES;
    *px = -sx * t * EX_H;
    *py = sy * t * EX_H;
}

/* Whether the segment from plane point (px, py, 0) to the light meets the
 * sphere of radius r. */
static bool ex_shadowed_by(double px, double py, const sphere_geo *g, double r)
{
    double dx = EX_LX - px, dy = EX_LY - py, dz = EX_LH;
    double ox = px - g->x, oy = py - g->y, oz = -g->z;
    double a = dx * dx + dy * dy + dz * dz, b = ox * dx + oy * dy + oz * dz;
    double c = ox * ox + oy * oy + oz * oz - r * r;
    double disc = b * b - a * c;
    if (disc <= 0)
        return false;
    double t0 = (-b - sqrt(disc)) / a, t1 = (-b + sqrt(disc)) / a;
    return t1 > 0 && t0 < 1;
}

/* Whether the camera ray to plane point (px, py) meets the sphere g, radius r. */
static bool ex_sees(double px, double py, const sphere_geo *g, double r)
{
    vec3 o = v3(0, 0, (float)EX_H);
    vec3 d = v3((float)px, (float)py, (float)-EX_H);
    return hits_sphere(o, d, g->x, g->y, g->z, r);
}

static const sphere_geo ex_sphere = {0, 0, EX_SZ, EX_SR};

static bool ex_shadowed(double px, double py, double r)
{
    return ex_shadowed_by(px, py, &ex_sphere, r);
}

static bool ex_sees_sphere(double px, double py, double r)
{
    return ex_sees(px, py, &ex_sphere, r);
}

static double ex_radiance(double px, double py, int c)
{
    double dx = px - EX_LX, dy = py - EX_LY;
    double d = sqrt(dx * dx + dy * dy + EX_LH * EX_LH);
    return ex_albedo[c] / M_PI * EX_I * EX_LH / (d * d * d);
}

/* The closed form's mean over pixel (x, y), by the midpoint rule. */
static void ex_pixel_mean(int x, int y, double out[3])
{
    double sum[3] = {0};
    for (int j = 0; j < 16; j++)
        for (int k = 0; k < 16; k++) {
            double px, py;
            ex_plane_point(x + (k + 0.5) / 16, y + (j + 0.5) / 16, &px, &py);
            for (int c = 0; c < 3; c++)
                sum[c] += ex_radiance(px, py, c);
        }
    for (int c = 0; c < 3; c++)
        out[c] = sum[c] / 256;
}

static void test_exact(int spp)
{
    enum { N = EX_RES * EX_RES };
    static double expected[N * 3], zero[N * 3];
    static bool visible[N], umbra[N], lit[N], sphere[N];
    int nvis = 0, numbra = 0, nlit = 0, nsphere = 0;
    for (int y = 0; y < EX_RES; y++)
        for (int x = 0; x < EX_RES; x++) {
            int i = y * EX_RES + x;
            bool sees = false, all_sphere = true, all_dark = true, any_dark = false;
            for (int j = 0; j <= 8; j++)
                for (int k = 0; k <= 8; k++) {
                    double px, py;
                    ex_plane_point(x + k / 8.0, y + j / 8.0, &px, &py);
                    sees |= ex_sees_sphere(px, py, EX_SR + 0.02);
                    all_sphere &= ex_sees_sphere(px, py, EX_SR - 0.02);
                    all_dark &= ex_shadowed(px, py, EX_SR - 0.02);
                    any_dark |= ex_shadowed(px, py, EX_SR + 0.02);
                }
            visible[i] = !sees;
            sphere[i] = all_sphere;
            nsphere += all_sphere;
            umbra[i] = !sees && all_dark;
            lit[i] = !sees && !any_dark;
            nvis += visible[i], numbra += umbra[i], nlit += lit[i];
            ex_pixel_mean(x, y, &expected[i * 3]);
        }
    if (verbose)
        printf("exact: %d visible plane pixels, %d in umbra, %d lit\n", nvis, numbra, nlit);
    CHECK(numbra >= 60 && nlit >= 1000 && nsphere >= 20);

    scene s;
    if (!load("exact", scene_exact, &s))
        return;
    render_result R;
    spec sp = spec_make(spp, 301);
    sp.split_direct = 1;
    if (!render_ok(&s, sp, &R, "exact")) {
        scene_free(&s);
        return;
    }
    int ls = layer_of(&R, "Shadow.Sphere");
    if (ls >= 0) {
        /* I + S is the image without the sphere, wherever the plane is seen. */
        expr e = {{{&R.film, 0, 1}, {&R.film, ls, 1}}, 2, expected, visible};
        check_zero("exact: I + Shadow == closed form", &e);
        /* Each pixel too, against a looser bound (thousands of pixels). */
        int bad = 0, wi = 0, wc = 0;
        double worst = 0, wv = 0, wsd = 0;
        for (int i = 0; i < N; i++) {
            if (!visible[i])
                continue;
            for (int c = 0; c < 3; c++) {
                double v, var, sc;
                pixel_stats(&e, i % EX_RES, i / EX_RES, c, &v, &var, &sc);
                double z = (fabs(v) - tiny(sc)) / sqrt(var > 0 ? var : 1e-30);
                if (z > worst)
                    worst = z, wi = i, wc = c, wv = v, wsd = sqrt(var);
                if (z > 6)
                    bad++;
            }
        }
        if (verbose || bad)
            printf("exact: %d pixel-channels of I + S beyond 6 sigma (worst %.2f at (%d, %d) "
                   "ch %d: diff %.3g +- %.3g, expected %.6g)\n",
                   bad, worst, wi % EX_RES, wi / EX_RES, wc, wv, wsd, expected[wi * 3 + wc]);
        CHECK(bad == 0);

        /* Lit: I is the closed form and S is exactly 0; umbra: I is exactly
         * 0 and S the closed form. */
        expr el = {{{&R.film, 0, 1}}, 1, expected, lit};
        check_zero("exact: lit I == closed form", &el);
        expr eu = {{{&R.film, ls, 1}}, 1, expected, umbra};
        check_zero("exact: umbra Shadow == closed form", &eu);
        int lit_s = 0, umbra_i = 0, sphere_s = 0;
        for (int i = 0; i < N; i++) {
            /* The camera ray is never altered: the camera sees the sphere,
             * whose lit side is unshadowed and whose dark side has f = 0. */
            if (sphere[i] && !v3_is_black(film_value(&R.film, ls, i % EX_RES, i / EX_RES)))
                sphere_s++;
            if (lit[i] && !v3_is_black(film_value(&R.film, ls, i % EX_RES, i / EX_RES)))
                lit_s++;
            if (umbra[i] && !v3_is_black(film_value(&R.film, 0, i % EX_RES, i / EX_RES)))
                umbra_i++;
        }
        if (verbose || lit_s || umbra_i)
            printf("exact: %d lit pixels with S != 0, %d umbra pixels with I != 0\n", lit_s,
                   umbra_i);
        if (verbose || sphere_s)
            printf("exact: %d of %d sphere pixels with S != 0\n", sphere_s, nsphere);
        CHECK(sphere_s == 0);
        CHECK(lit_s == 0);
        CHECK(umbra_i == 0);
        /* One bounce: every shadow is direct. */
        int ld = layer_of(&R, check_layer(LAYER_SHADOW, "Sphere", -1, LAYER_PART_DIRECT)),
            li = layer_of(&R, check_layer(LAYER_SHADOW, "Sphere", -1, LAYER_PART_INDIRECT));
        int off = 0;
        for (int i = 0; i < N && ld >= 0 && li >= 0; i++) {
            vec3 t = film_value(&R.film, ls, i % EX_RES, i / EX_RES);
            vec3 d = film_value(&R.film, ld, i % EX_RES, i / EX_RES);
            vec3 n = film_value(&R.film, li, i % EX_RES, i / EX_RES);
            off += memcmp(&t, &d, sizeof t) != 0 || !v3_is_black(n);
        }
        if (verbose || off)
            printf("exact: %d pixels where Direct != Shadow or Indirect != 0\n", off);
        CHECK(off == 0);
        /* The expected image is not 0 where it matters. */
        expr ez = {{{&R.film, ls, 1}}, 1, zero, umbra};
        zstats z = expr_stats(&ez);
        CHECK(z.mean[0] > 0.05);
    }
    render_result_free(&R);
    scene_free(&s);
}

/* Two spheres between the point light and the plane, their shadows
 * overlapping: where both block the light, no layer holds it (I, S1 and S2
 * are exactly 0); elsewhere I + S1 + S2 is the closed form. */
static const char *scene_exact_two =
    "LookAt 0 0 10  0 0 0  0 1 0\n"
    "Camera \"perspective\" \"float fov\" [40]\n"
    "Film \"image\" \"integer xresolution\" [48] \"integer yresolution\" [48]\n"
    "Sampler \"random\" \"integer pixelsamples\" [16]\n"
    "Integrator \"shadow\" \"integer maxdepth\" [1] \"string casters\" [\"Sphere\" \"Top\"]\n"
    "WorldBegin\n"
    "LightSource \"point\" \"rgb I\" [10 10 10] \"point from\" [0.8 0.5 4]\n"
    "AttributeBegin\n"
    "Material \"identifier\" \"string identifier\" \"Plane\" \"string material\" \"matte\" "
    "\"rgb Kd\" [0.5 0.3 0.2]\n" QUAD(
        -100, -100, 0, 100, -100, 0, 100, 100, 0, -100, 100,
        0) "AttributeEnd\n" SPHERE("Sphere",
                                   "\"string material\" \"matte\" \"rgb Kd\" [0.8 0.8 0.8]", 0, 0,
                                   2, 0.5)
        SPHERE("Top", "\"string material\" \"matte\" \"rgb Kd\" [0.8 0.8 0.8]", 0.52, 0.25, 3,
               0.25);

static void test_exact_two(int spp)
{
    enum { N = EX_RES * EX_RES };
    static const sphere_geo g[2] = {{0, 0, EX_SZ, EX_SR}, {0.52, 0.25, 3, 0.25}};
    static double expected[N * 3];
    static bool joint[N], single[N];
    int njoint = 0, nsingle = 0;
    for (int y = 0; y < EX_RES; y++)
        for (int x = 0; x < EX_RES; x++) {
            int i = y * EX_RES + x;
            bool sees = false, all_joint = true, any_joint = false;
            for (int j = 0; j <= 8; j++)
                for (int k = 0; k <= 8; k++) {
                    double px, py;
                    ex_plane_point(x + k / 8.0, y + j / 8.0, &px, &py);
                    for (int q = 0; q < 2; q++)
                        sees |= ex_sees(px, py, &g[q], g[q].r + 0.02);
                    all_joint &= ex_shadowed_by(px, py, &g[0], g[0].r - 0.02) &&
                                 ex_shadowed_by(px, py, &g[1], g[1].r - 0.02);
                    any_joint |= ex_shadowed_by(px, py, &g[0], g[0].r + 0.02) &&
                                 ex_shadowed_by(px, py, &g[1], g[1].r + 0.02);
                }
            joint[i] = !sees && all_joint;
            single[i] = !sees && !any_joint;
            njoint += joint[i], nsingle += single[i];
            ex_pixel_mean(x, y, &expected[i * 3]);
        }
    if (verbose)
        printf("exact two: %d pixels in the joint umbra, %d outside the joint shadow\n", njoint,
               nsingle);
    CHECK(njoint >= 20 && nsingle >= 1000);
    scene s;
    if (!load("exact two", scene_exact_two, &s))
        return;
    render_result R;
    if (render_ok(&s, spec_make(spp, 311), &R, "exact two")) {
        int l1 = layer_of(&R, "Shadow.Sphere"), l2 = layer_of(&R, "Shadow.Top");
        if (l1 >= 0 && l2 >= 0) {
            int lit = 0;
            for (int i = 0; i < N; i++)
                if (joint[i])
                    for (int l = 0; l < 3; l++)
                        lit += !v3_is_black(film_value(&R.film,
                                                       l == 0   ? 0
                                                       : l == 1 ? l1
                                                                : l2,
                                                       i % EX_RES, i / EX_RES));
            if (verbose || lit)
                printf("exact two: %d non-zero layer values in the joint umbra\n", lit);
            CHECK(lit == 0);
            expr e = {{{&R.film, 0, 1}, {&R.film, l1, 1}, {&R.film, l2, 1}}, 3, expected, single};
            check_zero("exact two: I + S1 + S2 == closed form", &e);
            check_signal("exact two: Shadow.Top", &R.film, l2, single, 20);
        }
    }
    render_result_free(&R);
    scene_free(&s);
}

/* ---- errors ---- */

/* The render must fail (and leave nothing to free). */
static bool render_fails(const scene *s, spec sp)
{
    render_result r;
    if (render(s, sp, &r) != SL_OK)
        return true;
    render_result_free(&r);
    return false;
}

static void test_errors(void)
{
    scene s;
    render_result r;
    if (load("matte", scene_matte, &s)) {
        spec sp = spec_make(4, 1);
        sp.casters = "Nope";
        CHECK(render_fails(&s, sp));
        sp = spec_make(4, 1);
        sp.casters = "Ball,Nope";
        CHECK(render_fails(&s, sp));
        sp = spec_make(4, 1);
        sp.reference = "invisible:Nope";
        CHECK(render_fails(&s, sp));
        sp = spec_make(4, 1);
        sp.reference = "transparent:Ball";
        CHECK(render_fails(&s, sp));
        sp = spec_make(4, 1);
        sp.skip = 1.5f;
        CHECK(render_fails(&s, sp));
        sp = spec_make(4, 1);
        sp.skip_mode = "sometimes";
        CHECK(render_fails(&s, sp));
        sp = spec_make(4, 1);
        sp.noself = "Nope";
        CHECK(render_fails(&s, sp));
        sp = spec_make(4, 1);
        sp.catchers = "Nope";
        CHECK(render_fails(&s, sp));
        /* The valid counterpart renders. */
        sp = spec_make(4, 1);
        sp.casters = "Ball,Wall";
        CHECK(render(&s, sp, &r) == SL_OK);
        CHECK(film_find_layer(&r.film, "Shadow.Wall") > 0);
        render_result_free(&r);
        scene_free(&s);
    }
    static const char *const bad[] = {
        CAMERA "Integrator \"shadow\" \"string casters\" [\"Nope\"]\n"
               "WorldBegin\n" AREA_LIGHT("5 5 5") FLOOR MATTE_BALL,
        CAMERA "Integrator \"shadow\" \"string casters\" [\"Ball\"] \"float skipprob\" [1.5]\n"
               "WorldBegin\n" AREA_LIGHT("5 5 5") FLOOR MATTE_BALL,
        CAMERA "Integrator \"shadow\" \"string casters\" [\"Ball\"] \"float skipprob\" [-0.25]\n"
               "WorldBegin\n" AREA_LIGHT("5 5 5") FLOOR MATTE_BALL,
        CAMERA "Integrator \"shadow\" \"string casters\" [\"Ball\"] \"string skipmode\" [\"all\"]\n"
               "WorldBegin\n" AREA_LIGHT("5 5 5") FLOOR MATTE_BALL,
        CAMERA "Integrator \"shadow\" \"string casters\" [\"Ball\"]\n"
               "  \"string catchers\" [\"Nope\"]\n"
               "WorldBegin\n" AREA_LIGHT("5 5 5") FLOOR MATTE_BALL,
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        /* Failing at load time or at render time are both fine. */
        if (builder_load_string("bad", bad[i], &s) != SL_OK)
            continue;
        bool failed = render_fails(&s, spec_make(4, 1));
        if (!failed)
            fprintf(stderr, "bad scene %zu rendered\n", i);
        CHECK(failed);
        scene_free(&s);
    }
    /* The boundaries of [0, 1] are valid. */
    static const char *const good[] = {
        CAMERA "Integrator \"shadow\" \"string casters\" [\"Ball\"] \"float skipprob\" [0]\n"
               "WorldBegin\n" AREA_LIGHT("5 5 5") FLOOR MATTE_BALL,
        CAMERA "Integrator \"shadow\" \"string casters\" [\"Ball\"] \"float skipprob\" [1]\n"
               "WorldBegin\n" AREA_LIGHT("5 5 5") FLOOR MATTE_BALL,
    };
    for (size_t i = 0; i < sizeof good / sizeof good[0]; i++) {
        if (!load("good", good[i], &s))
            continue;
        CHECK(render(&s, spec_make(4, 1), &r) == SL_OK);
        render_result_free(&r);
        scene_free(&s);
    }
}

int main(void)
{
    static bool noself_mask[RES * RES];
    quick = getenv("SL_TEST_QUICK") && atoi(getenv("SL_TEST_QUICK")) != 0;
    verbose = getenv("SL_VERBOSE") && atoi(getenv("SL_VERBOSE")) != 0;
    spp_scale = quick ? 4 : 1;
    if (getenv("SL_TEST_SEED"))
        seed_offset = strtoull(getenv("SL_TEST_SEED"), NULL, 10) * 1000;
    struct timespec t0;
    clock_gettime(CLOCK_MONOTONIC, &t0);

    test_errors();
    test_exact(quick ? 512 : 128); /* cheap; per-pixel checks need many samples */
    test_exact_two(quick ? 256 : 64);
    static const char *const ball[] = {"Ball"};
    static const char *const mirror[] = {"Ball", "Chrome"};
    static const char *const glass[] = {"Glass"};
    static const char *const two[] = {"Left", "Right"};
    scene_test tests[] = {
        {"matte", scene_matte, ball, 1, true, false, NULL},
        {"mirror", scene_mirror, mirror, 2, false, false, NULL},
        {"glass", scene_glass, glass, 1, true, true, NULL},
        {"noself", scene_noself, ball, 1, false, false, noself_mask},
        {"catchers", scene_catchers, ball, 1, false, false, NULL},
        {"two casters", scene_two, two, 2, false, false, NULL},
    };
    scene s;
    if (load("noself", scene_noself, &s)) {
        int n = ball_pixels(&s, RES, RES, noself_geo, 2, noself_mask);
        if (verbose)
            printf("noself: %d pixels see the caster only\n", n);
        CHECK(n >= 40);
        scene_free(&s);
    }
    for (size_t i = 0; i < sizeof tests / sizeof tests[0]; i++)
        test_scene(&tests[i], 512);
    test_identities(quick ? 512 : 256); /* rare point-light shadows need the samples */
    test_noself(512);
    test_catcher_rule(64);

    struct timespec t1;
    clock_gettime(CLOCK_MONOTONIC, &t1);
    printf("rendering %.1f s, total %.1f s\n", render_seconds,
           (double)(t1.tv_sec - t0.tv_sec) + 1e-9 * (double)(t1.tv_nsec - t0.tv_nsec));
    return check_done("test_shadow_layers");
}
