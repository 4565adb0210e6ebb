/* Volumetric path tracing against closed forms (random sampler, box filter,
 * per-pixel variances from the film's sums of squares).
 *
 * - White furnace: a sphere of albedo-1 medium (a medium boundary: no
 *   material) under a uniform infinite light L = 1; every pixel is exactly L,
 *   whatever the medium's density field, phase function or chromatic sigma.
 *   Run with a chromatic homogeneous medium (volpath), a heterogeneous grid
 *   (path) and a grey medium (shadow, no casters).
 * - Single scattering: a slab 0 > z > -D of a thin chromatic medium under a
 *   distant light at theta = 60 degrees, seen straight down with maxdepth 1:
 *   L = sigma_s p E (1 - exp(-sigma_t D k)) / (sigma_t k), k = 1 + 1/cos(theta),
 *   p the Henyey-Greenstein value at the scattering angle. A constant-density
 *   grid filling the slab's cross-section gives the same.
 * - An absorbing sphere of medium between a distant light and a matte floor
 *   (plain, and as the caster of a layered render, whose Shadow.smoke holds
 *   the rest of the open radiance):
 *   the floor's radiance is exp(-sigma_t chord) times the open radiance
 *   Kd/pi E, the chord 2 sqrt(R^2 - r^2) of the vertical line through the
 *   floor point, averaged over each pixel's footprint. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "load/builder.h"
#include "render/render.h"

static bool quick;

static bool render_text(const char *name, const char *text, int spp, render_result *r)
{
    scene s;
    if (builder_load_string(name, text, &s) != SL_OK) {
        CHECK(!"scene failed to load");
        return false;
    }
    render_options o = render_options_default();
    o.quiet = true;
    o.threads = 2;
    o.spp = spp;
    o.seed = 7;
    o.squares = true;
    o.previews = false;
    sl_status st = render_scene(&s, &o, r);
    scene_free(&s);
    CHECK(st == SL_OK);
    if (st != SL_OK)
        return false;
    CHECK(r->film.dropped == 0);
    return true;
}

/* The image mean per channel against `expect`, within 4.5 standard errors
 * (pixels are independent) plus a float allowance. */
static void check_image_mean(const char *what, const render_result *r, const double expect[3])
{
    int w = r->film.width, h = r->film.height;
    for (int c = 0; c < 3; c++) {
        double sum = 0, var = 0;
        for (int y = 0; y < h; y++)
            for (int x = 0; x < w; x++) {
                sum += (double)v3_get(film_value(&r->film, 0, x, y), c);
                var += (double)v3_get(film_variance(&r->film, 0, x, y), c);
            }
        double n = (double)w * h, mean = sum / n, se = sqrt(var) / n;
        double tol = 4.5 * se + 1e-4 * fabs(expect[c]);
        printf("%s, channel %d: %.5f, expected %.5f (se %.2g)\n", what, c, mean, expect[c], se);
        CHECK(se < 0.05 * fabs(expect[c]) + 1e-3); /* the test can see a bias */
        check_total++;
        if (!(fabs(mean - expect[c]) <= tol)) {
            check_failures++;
            fprintf(stderr, "%s, channel %d: %.6f, expected %.6f, tolerance %.3g\n", what, c, mean,
                    expect[c], tol);
        }
    }
}

/* Media are placed by the CTM of MakeNamedMedium (pbrt-v3), so they come before LookAt. */
static const char *furnace_fmt =
    "MakeNamedMedium \"fog\" %s\n"
    "LookAt 0 0 4  0 0 0  0 1 0\n"
    "Camera \"perspective\" \"float fov\" 35\n"
    "Sampler \"random\" \"integer pixelsamples\" 1\n"
    "Film \"image\" \"integer xresolution\" 24 \"integer yresolution\" 24\n"
    "PixelFilter \"box\"\n"
    "Integrator \"%s\" \"integer maxdepth\" 1000\n"
    "WorldBegin\n"
    "LightSource \"infinite\" \"rgb L\" [1 1 1]\n"
    "AttributeBegin\n"
    "MediumInterface \"fog\" \"\"\n"
    "Material \"none\"\n"
    "Shape \"sphere\" \"float radius\" 1\n"
    "AttributeEnd\n"
    "WorldEnd\n";

static void test_furnace(void)
{
    const char *media[3][2] = {
        {"volpath", "\"string type\" \"homogeneous\" \"rgb sigma_a\" [0 0 0] \"rgb sigma_s\" "
                    "[0.5 1.5 3] \"float g\" 0.6"},
        {"path", "\"string type\" \"heterogeneous\" \"rgb sigma_a\" [0 0 0] \"rgb sigma_s\" "
                 "[2 1 3] \"float g\" -0.3 \"integer nx\" 2 \"integer ny\" 2 \"integer nz\" 2 "
                 "\"float density\" [0.2 1 0.5 0.9 1 0.1 0.7 0.3] \"point p0\" [-1 -1 -1] "
                 "\"point p1\" [1 1 1]"},
        {"shadow", "\"string type\" \"homogeneous\" \"rgb sigma_a\" [0 0 0] \"rgb sigma_s\" "
                   "[2 2 2] \"float g\" 0"},
    };
    for (int i = 0; i < 3; i++) {
        char text[4096];
        snprintf(text, sizeof text, furnace_fmt, media[i][1], media[i][0]);
        render_result r;
        if (!render_text("furnace.pbrt", text, quick ? 16 : 64, &r))
            continue;
        char what[64];
        snprintf(what, sizeof what, "furnace (%s)", media[i][0]);
        double one[3] = {1, 1, 1};
        check_image_mean(what, &r, one);
        render_result_free(&r);
    }
}

/* A slab z in [-D, 0], laterally +-1000, its faces' normals outwards. */
#define SLAB_D 1.5
static const char *slab_fmt =
    "MakeNamedMedium \"thin\" %s\n"
    "LookAt 0 0 1  0 0 -1  0 1 0\n"
    "Camera \"perspective\" \"float fov\" 2\n"
    "Sampler \"random\" \"integer pixelsamples\" 1\n"
    "Film \"image\" \"integer xresolution\" 16 \"integer yresolution\" 16\n"
    "PixelFilter \"box\"\n"
    "Integrator \"volpath\" \"integer maxdepth\" 1\n"
    "WorldBegin\n"
    "LightSource \"distant\" \"point from\" [0.8660254 0 0.5] \"point to\" [0 0 0] "
    "\"rgb L\" [3 2 1]\n"
    "AttributeBegin\n"
    "MediumInterface \"thin\" \"\"\n"
    "Material \"none\"\n"
    "Shape \"trianglemesh\" \"integer indices\" [0 1 2 0 2 3]\n"
    "  \"point P\" [-1000 -1000 0 1000 -1000 0 1000 1000 0 -1000 1000 0]\n"
    "  \"normal N\" [0 0 1 0 0 1 0 0 1 0 0 1]\n"
    "Shape \"trianglemesh\" \"integer indices\" [0 1 2 0 2 3]\n"
    "  \"point P\" [-1000 -1000 -1.5 1000 -1000 -1.5 1000 1000 -1.5 -1000 1000 -1.5]\n"
    "  \"normal N\" [0 0 -1 0 0 -1 0 0 -1 0 0 -1]\n"
    "AttributeEnd\n"
    "WorldEnd\n";

static double hg(double g, double c)
{
    double d = 1 + g * g - 2 * g * c;
    return (1 - g * g) / (4 * M_PI * d * sqrt(d));
}

static void test_single_scattering(void)
{
    const double sa[3] = {0.05, 0.1, 0.02}, ss[3] = {0.2, 0.1, 0.3}, E[3] = {3, 2, 1}, g = 0.3;
    const double cos_l = 0.5, k = 1 + 1 / cos_l;
    double expect[3];
    for (int c = 0; c < 3; c++) {
        double st = sa[c] + ss[c];
        /* the light travels along -(sin, 0, cos); it leaves towards +z: cos = -cos_l */
        expect[c] = ss[c] * hg(g, -cos_l) * E[c] * (1 - exp(-st * SLAB_D * k)) / (st * k);
    }
    const char *media[2] = {
        "\"string type\" \"homogeneous\" \"rgb sigma_a\" [0.05 0.1 0.02] \"rgb sigma_s\" "
        "[0.2 0.1 0.3] \"float g\" 0.3",
        /* density 1 everywhere in z; the box reaches beyond the slab so that the
         * lookup is constant along the light's path inside it */
        "\"string type\" \"heterogeneous\" \"rgb sigma_a\" [0.05 0.1 0.02] \"rgb sigma_s\" "
        "[0.2 0.1 0.3] \"float g\" 0.3 \"integer nx\" 1 \"integer ny\" 1 \"integer nz\" 3 "
        "\"float density\" [1 1 1] \"point p0\" [-1000 -1000 -6] \"point p1\" [1000 1000 3]",
    };
    for (int i = 0; i < 2; i++) {
        char text[4096];
        snprintf(text, sizeof text, slab_fmt, media[i]);
        render_result r;
        if (!render_text("slab.pbrt", text, quick ? 64 : 256, &r))
            continue;
        check_image_mean(i ? "single scattering (grid)" : "single scattering (homogeneous)", &r,
                         expect);
        render_result_free(&r);
    }
}

#define ARES 32
#define BALL_R 0.8
static const char *ball_fmt =
    "LookAt 0 0 1  0 0 0  0 1 0\n"
    "Camera \"perspective\" \"float fov\" 90\n"
    "Sampler \"random\" \"integer pixelsamples\" 1\n"
    "Film \"image\" \"integer xresolution\" 32 \"integer yresolution\" 32\n"
    "PixelFilter \"box\"\n"
    "Integrator %s \"integer maxdepth\" 1\n"
    "MakeNamedMedium \"smoke\" \"string type\" \"homogeneous\" \"rgb sigma_a\" [0.5 1 2.5]\n"
    "  \"rgb sigma_s\" [0 0 0]\n"
    "WorldBegin\n"
    "LightSource \"distant\" \"point from\" [0 0 1] \"point to\" [0 0 0] "
    "\"rgb L\" [3.14159265 3.14159265 3.14159265]\n"
    "Material \"matte\" \"rgb Kd\" [0.5 0.5 0.5]\n"
    "Shape \"trianglemesh\" \"integer indices\" [0 1 2 0 2 3]\n"
    "  \"point P\" [-10 -10 0 10 -10 0 10 10 0 -10 10 0]\n"
    "AttributeBegin\n"
    "MediumInterface \"smoke\" \"\"\n"
    "Material \"none\"\n"
    "Translate 0 0 3\n"
    "Shape \"sphere\" \"float radius\" 0.8\n"
    "AttributeEnd\n"
    "WorldEnd\n";

/* exp(-sigma chord) at floor point (x, y) under the ball centred above the origin. */
static double ball_transmittance(double x, double y, double sigma)
{
    double r2 = x * x + y * y;
    if (r2 >= BALL_R * BALL_R)
        return 1;
    return exp(-sigma * 2 * sqrt(BALL_R * BALL_R - r2));
}

/* With the ball as caster (layered), Shadow.smoke is the rest of the open
 * radiance: (1 - exp(-sigma_t chord)) Kd/pi E. */
static void test_absorbing_ball(bool layered)
{
    const double sigma[3] = {0.5, 1, 2.5};
    render_result r;
    int spp = quick ? 16 : 64;
    char text[4096];
    snprintf(text, sizeof text, ball_fmt,
             layered ? "\"shadow\" \"string casters\" [\"smoke\"]" : "\"path\"");
    if (!render_text("ball.pbrt", text, spp, &r))
        return;
    int ls = layered ? film_find_layer(&r.film, "Shadow.smoke") : -1;
    if (layered)
        CHECK(ls >= 0);
    /* the floor at distance 1 below a 90-degree camera: raster maps linearly onto
     * [-1, 1]^2 (the shadow is symmetric, so the axes' signs do not matter) */
    int bad = 0, shadowed = 0;
    double diff[3] = {0}, var[3] = {0}, sdiff[3] = {0};
    for (int y = 0; y < ARES; y++)
        for (int x = 0; x < ARES; x++) {
            double e[3] = {0, 0, 0}, e2[3] = {0, 0, 0};
            enum { SUB = 16 };
            for (int j = 0; j < SUB; j++)
                for (int i = 0; i < SUB; i++) {
                    double fx = 2 * (x + (i + 0.5) / SUB) / ARES - 1;
                    double fy = 2 * (y + (j + 0.5) / SUB) / ARES - 1;
                    for (int c = 0; c < 3; c++) {
                        double v = 0.5 * ball_transmittance(fx, fy, sigma[c]);
                        e[c] += v / (SUB * SUB);
                        e2[c] += v * v / (SUB * SUB);
                    }
                }
            vec3 v = film_value(&r.film, 0, x, y), s2 = film_variance(&r.film, 0, x, y);
            shadowed += e[2] < 0.49;
            vec3 sv = ls >= 0 ? film_value(&r.film, ls, x, y) : v3s(0);
            for (int c = 0; c < 3; c++) {
                double d = (double)v3_get(v, c) - e[c];
                /* the exact variance over the footprint: a pixel's samples may all miss
                 * a sliver of shadow, and then their own variance is 0 */
                double var_exact = fmax(e2[c] - e[c] * e[c], 0) / spp;
                double tol = 5 * sqrt(var_exact) + 1e-4 * e[c] + 1e-5;
                if (!(fabs(d) <= tol)) {
                    if (bad++ < 5)
                        fprintf(stderr, "ball: pixel %d %d channel %d: %.5f, expected %.5f\n", x, y,
                                c, (double)v3_get(v, c), e[c]);
                }
                /* I + Shadow.smoke is the open radiance, sample by sample */
                double ds = (double)v3_get(sv, c) - (0.5 - e[c]);
                if (ls >= 0 && !(fabs(ds) <= tol)) {
                    if (bad++ < 5)
                        fprintf(stderr,
                                "ball: Shadow.smoke at %d %d channel %d: %.5f, expected "
                                "%.5f\n",
                                x, y, c, (double)v3_get(sv, c), 0.5 - e[c]);
                }
                sdiff[c] += ds;
                diff[c] += d;
                var[c] += (double)v3_get(s2, c);
            }
        }
    CHECK(bad == 0);
    CHECK(shadowed > 100); /* the shadow covers a good part of the image */
    for (int c = 0; c < 3; c++) {
        double n = ARES * ARES;
        printf("absorbing ball, channel %d: mean difference %.2g (se %.2g)\n", c, diff[c] / n,
               sqrt(var[c]) / n);
        CHECK(fabs(diff[c] / n) <= 4.5 * sqrt(var[c]) / n + 1e-4);
        if (layered)
            CHECK(fabs(sdiff[c] / n) <= 4.5 * sqrt(var[c]) / n + 1e-4);
    }
    render_result_free(&r);
}

int main(void)
{
    quick = getenv("SL_TEST_QUICK") != NULL;
    error_set_quiet(true);
    test_furnace();
    test_single_scattering();
    test_absorbing_ball(false);
    test_absorbing_ball(true);
    return check_done("test_media_render");
}
