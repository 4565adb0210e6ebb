/* light_grid: next-event light selection by the shading point.
 *
 * - Near one of two equal point lights 10 units apart, that light gets
 *   almost all of the probability (its I / d^2 is 100x the other's).
 * - At any point the probabilities sum to 1, light_grid_select reports the
 *   probability light_grid_pdf gives, and the frequencies of its choices
 *   over uniform u follow that pdf (4.5 standard errors).
 * - Determinism: grids whose voxels are built in different orders, or by two
 *   threads at once, give bit-identical probabilities.
 * - Two one-sided area panels facing down: below each, it gets almost all of
 *   the probability; above both (nothing reaches), the choice is uniform.
 * - A scene with one light gets no grid, and selection falls back to power. */
#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "base/rng.h"
#include "check.h"
#include "load/builder.h"
#include "shading/light_grid.h"
#include "shading/lights.h"

static const char *two_lights =
    "WorldBegin\n"
    "LightSource \"point\" \"point from\" [-5 1 0] \"rgb I\" [10 10 10]\n"
    "LightSource \"point\" \"point from\" [5 1 0] \"rgb I\" [10 10 10]\n"
    "Shape \"trianglemesh\" \"integer indices\" [0 1 2 0 2 3]\n"
    "  \"point P\" [-10 0 -10 10 0 -10 10 0 10 -10 0 10]\n"
    "WorldEnd\n";

static const char *two_panels = "WorldBegin\n"
                                "AttributeBegin\n"
                                "AreaLightSource \"diffuse\" \"rgb L\" [5 5 5]\n"
                                "Shape \"trianglemesh\" \"integer indices\" [0 2 1 0 3 2]\n"
                                "  \"point P\" [-6 2 -1 -6 2 1 -4 2 1 -4 2 -1]\n"
                                "AttributeEnd\n"
                                "AttributeBegin\n"
                                "AreaLightSource \"diffuse\" \"rgb L\" [5 5 5]\n"
                                "Shape \"trianglemesh\" \"integer indices\" [0 2 1 0 3 2]\n"
                                "  \"point P\" [4 2 -1 4 2 1 6 2 1 6 2 -1]\n"
                                "AttributeEnd\n"
                                "Shape \"trianglemesh\" \"integer indices\" [0 1 2 0 2 3]\n"
                                "  \"point P\" [-10 0 -10 10 0 -10 10 0 10 -10 0 10]\n"
                                "Shape \"trianglemesh\" \"integer indices\" [0 1 2 0 2 3]\n"
                                "  \"point P\" [-10 4 -10 10 4 -10 10 4 10 -10 4 10]\n"
                                "WorldEnd\n";

static const char *one_light = "WorldBegin\n"
                               "LightSource \"point\" \"point from\" [0 1 0] \"rgb I\" [1 1 1]\n"
                               "Shape \"sphere\" \"float radius\" 1\n"
                               "WorldEnd\n";

static void free_scene(scene *s)
{
    for (int i = 0; i < s->nlights; i++)
        scene_light_free(&s->lights[i]);
    scene_free(s);
}

#define NPTS 200

static vec3 pts[NPTS];

static void make_points(void)
{
    rng r;
    rng_seed(&r, 12345, 6789);
    for (int i = 0; i < NPTS; i++)
        pts[i] = v3(-12 + 24 * rng_float(&r), -1 + 4 * rng_float(&r), -12 + 24 * rng_float(&r));
}

typedef struct visit {
    light_grid *g;
    const scene *s;
    int from, step;
} visit;

static void *visit_points(void *arg)
{
    visit *v = arg;
    for (int k = 0; k < NPTS; k++) {
        int i = (v->from + k * v->step + NPTS) % NPTS;
        light_grid_pdf(v->g, v->s, pts[i], 0);
    }
    return NULL;
}

static void test_two_lights(void)
{
    scene s;
    CHECK(builder_load_string("two.pbrt", two_lights, &s) == SL_OK);
    CHECK(s.nlights == 2);
    light_grid *g = NULL;
    CHECK(light_grid_create(&s, &g) == SL_OK && g != NULL);
    if (!g) {
        free_scene(&s);
        return;
    }
    CHECK(light_grid_pdf(g, &s, v3(-5, 0.2f, 0), 0) > 0.9f);
    CHECK(light_grid_pdf(g, &s, v3(5, 0.2f, 0), 1) > 0.9f);
    make_points();
    rng r;
    rng_seed(&r, 99, 1);
    for (int i = 0; i < NPTS; i++) {
        float p0 = light_grid_pdf(g, &s, pts[i], 0), p1 = light_grid_pdf(g, &s, pts[i], 1);
        CHECK_NEAR(p0 + p1, 1.0, 1e-5);
        float sel;
        int l = light_grid_select(g, &s, pts[i], rng_float(&r), &sel);
        CHECK(l == 0 || l == 1);
        CHECK(sel == light_grid_pdf(g, &s, pts[i], l));
    }
    /* Choice frequencies at a point between the lights. */
    vec3 q = v3(1.5f, 0.5f, 2.0f);
    enum { N = 20000 };
    int count0 = 0;
    for (int i = 0; i < N; i++) {
        float sel;
        count0 += light_grid_select(g, &s, q, rng_float(&r), &sel) == 0;
    }
    double p0 = light_grid_pdf(g, &s, q, 0);
    CHECK(p0 > 0.01 && p0 < 0.99);
    CHECK_NEAR((double)count0 / N, p0, 4.5 * sqrt(p0 * (1 - p0) / N));
    /* The same probabilities whatever order or thread built the voxels. */
    light_grid *g2 = NULL, *g3 = NULL;
    CHECK(light_grid_create(&s, &g2) == SL_OK && g2 && light_grid_create(&s, &g3) == SL_OK && g3);
    if (g2 && g3) {
        visit back = {g2, &s, NPTS - 1, -1};
        visit_points(&back);
        visit a = {g3, &s, 0, 1}, b = {g3, &s, NPTS / 2, -1};
        pthread_t ta, tb;
        bool threads = pthread_create(&ta, NULL, visit_points, &a) == 0;
        if (threads && pthread_create(&tb, NULL, visit_points, &b) == 0) {
            pthread_join(tb, NULL);
        }
        if (threads)
            pthread_join(ta, NULL);
        int same = 0;
        for (int i = 0; i < NPTS; i++) {
            float x = light_grid_pdf(g, &s, pts[i], 0), y = light_grid_pdf(g2, &s, pts[i], 0);
            float z = light_grid_pdf(g3, &s, pts[i], 0);
            same += memcmp(&x, &y, sizeof x) == 0 && memcmp(&x, &z, sizeof x) == 0;
        }
        CHECK(same == NPTS);
    }
    light_grid_free(g3);
    light_grid_free(g2);
    light_grid_free(g);
    free_scene(&s);
}

static void test_panels(void)
{
    scene s;
    CHECK(builder_load_string("panels.pbrt", two_panels, &s) == SL_OK);
    CHECK(s.nlights == 2);
    light_grid *g = NULL;
    CHECK(light_grid_create(&s, &g) == SL_OK && g != NULL);
    if (g) {
        CHECK(light_grid_pdf(g, &s, v3(-5, 0.5f, 0), 0) > 0.9f);
        CHECK(light_grid_pdf(g, &s, v3(5, 0.5f, 0), 1) > 0.9f);
        float mid = light_grid_pdf(g, &s, v3(0, 1, 0), 0);
        CHECK(mid > 0.3f && mid < 0.7f);
        CHECK(light_grid_pdf(g, &s, v3(-5, 3.5f, 0), 0) == 0.5f);
        CHECK(light_grid_pdf(g, &s, v3(5, 3.5f, 0), 1) == 0.5f);
        float sel = 0;
        CHECK(light_grid_select(g, &s, v3(5, 0.5f, 0), 0.5f, &sel) == 1 &&
              sel == light_grid_pdf(g, &s, v3(5, 0.5f, 0), 1));
        CHECK(light_grid_pdf(g, &s, v3(5, 0.5f, 0), 2) == 0.0f);
    }
    light_grid_free(g);
    free_scene(&s);
}

static void test_one_light(void)
{
    scene s;
    CHECK(builder_load_string("one.pbrt", one_light, &s) == SL_OK);
    light_grid *g = (light_grid *)&s; /* must be overwritten */
    CHECK(light_grid_create(&s, &g) == SL_OK && g == NULL);
    float sel = 0;
    CHECK(light_grid_select(NULL, &s, v3(0, 0, 0), 0.3f, &sel) == 0 && sel == 1.0f);
    CHECK(light_grid_pdf(NULL, &s, v3(3, 0, 0), 0) == 1.0f);
    free_scene(&s);
}

int main(void)
{
    error_set_quiet(true);
    test_two_lights();
    test_panels();
    test_one_light();
    return check_done("test_light_grid");
}
