/* The same seed, spp and resolution give bit-identical films (every layer,
 * sums of squares and weights included) whatever the number of threads; a
 * different seed gives a different image. The scene has a shadow caster, two
 * lights and split layers, so the shadow-layer bookkeeping (and its own skip
 * random stream) is covered too. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "load/builder.h"
#include "check.h"
#include "check_names.h"
#include "render/render.h"

static const char *scene_text =
    "LookAt 0 3 6  0 0.5 0  0 1 0\n"
    "Camera \"perspective\" \"float fov\" 40\n"
    "Film \"image\" \"integer xresolution\" 32 \"integer yresolution\" 32\n"
    "Sampler \"sobol\" \"integer pixelsamples\" 16\n"
    "Integrator \"shadow\" \"integer maxdepth\" 5 \"string casters\" [\"Ball\"]\n"
    "WorldBegin\n"
    "MakeNamedMaterial \"Floor\" \"string type\" \"matte\" \"rgb Kd\" [0.6 0.6 0.6]\n"
    "MakeNamedMaterial \"Ball\" \"string type\" \"matte\" \"rgb Kd\" [0.7 0.3 0.2]\n"
    "MakeNamedMaterial \"Lamp\" \"string type\" \"matte\" \"rgb Kd\" [0 0 0]\n"
    "LightSource \"point\" \"rgb I\" [4 4 4] \"point from\" [-2 3 1]\n"
    "AttributeBegin\n"
    "  AreaLightSource \"diffuse\" \"rgb L\" [8 7 6]\n"
    "  NamedMaterial \"Lamp\"\n"
    "  Shape \"trianglemesh\" \"integer indices\" [0 1 2 0 2 3]\n"
    "      \"point P\" [0.5 3 -0.5  1.5 3 -0.5  1.5 3 0.5  0.5 3 0.5]\n"
    "AttributeEnd\n"
    "NamedMaterial \"Floor\"\n"
    "Shape \"trianglemesh\" \"integer indices\" [0 1 2 0 2 3]\n"
    "    \"point P\" [-5 0 -5  5 0 -5  5 0 5  -5 0 5]\n"
    /* a wall behind the ball: light bounced off it makes indirect shadows */
    "Shape \"trianglemesh\" \"integer indices\" [0 1 2 0 2 3]\n"
    "    \"point P\" [-5 0 -1.5  5 0 -1.5  5 4 -1.5  -5 4 -1.5]\n"
    "AttributeBegin\n"
    "  NamedMaterial \"Ball\"\n"
    "  Translate 0 0.8 0\n"
    "  Shape \"sphere\" \"float radius\" 0.8\n"
    "AttributeEnd\n"
    "WorldEnd\n";

static bool render(const scene *s, int threads, unsigned long long seed, render_result *r)
{
    render_options o = render_options_default();
    o.quiet = true;
    o.previews = false;
    o.squares = true;
    o.threads = threads;
    o.seed = seed;
    o.shadow.split_lights = 1;
    o.shadow.split_direct = 1;
    o.shadow.scattered = 1;
    sl_status st = render_scene(s, &o, r);
    CHECK(st == SL_OK);
    return st == SL_OK;
}

static bool same_film(const film *a, const film *b)
{
    if (a->width != b->width || a->height != b->height || a->nlayers != b->nlayers ||
        a->stride != b->stride || a->squares != b->squares || a->dropped != b->dropped)
        return false;
    for (int l = 0; l < a->nlayers; l++)
        if (strcmp(a->names[l], b->names[l]) != 0)
            return false;
    size_t n = (size_t)a->width * (size_t)a->height * a->stride;
    return memcmp(a->data, b->data, n * sizeof(float)) == 0;
}

static double layer_sum(const film *f, int layer)
{
    double s = 0;
    for (int y = 0; y < f->height; y++)
        for (int x = 0; x < f->width; x++) {
            vec3 v = film_value(f, layer, x, y);
            s += (double)(v.x + v.y + v.z);
        }
    return s;
}

int main(void)
{
    scene s;
    if (builder_load_string("determinism", scene_text, &s) != SL_OK) {
        CHECK(!"scene failed to load");
        return check_done("test_determinism");
    }
    render_result r1, r2, r4, other;
    bool ok1 = render(&s, 1, 42, &r1), ok2 = render(&s, 2, 42, &r2), ok4 = render(&s, 4, 42, &r4);
    bool oko = render(&s, 2, 43, &other);
    if (ok1 && ok2 && ok4 && oko) {
        const film *f = &r1.film;
        printf("%dx%d, %d layers:", f->width, f->height, f->nlayers);
        for (int l = 0; l < f->nlayers; l++)
            printf(" \"%s\"", f->names[l]);
        printf("\n");
        int shadow = film_find_layer(f, "Shadow.Ball");
        CHECK(shadow > 0);
        CHECK(film_find_layer(f, check_layer(LAYER_SHADOW, "Ball", 0, LAYER_PART_ALL)) > 0);
        CHECK(film_find_layer(f, check_layer(LAYER_SHADOW, "Ball", 1, LAYER_PART_DIRECT)) > 0);
        CHECK(film_find_layer(f, "Scattered.Ball") > 0);
        CHECK(f->nlayers >= 9);
        /* Layers that are all zero would make the comparison vacuous for them. */
        int empty = 0;
        for (int l = 0; l < f->nlayers; l++)
            if (!(layer_sum(f, l) != 0)) {
                printf("layer \"%s\" is all zero\n", f->names[l]);
                empty++;
            }
        CHECK(empty == 0);
        CHECK(shadow > 0 && layer_sum(f, shadow) != 0);
        CHECK(same_film(&r1.film, &r2.film));
        CHECK(same_film(&r1.film, &r4.film));
        CHECK(r1.samples == r2.samples && r1.rays == r2.rays);

        /* Another seed: a different image in most pixels, same layers. */
        CHECK(!same_film(&r1.film, &other.film));
        int differ = 0;
        for (int y = 0; y < f->height; y++)
            for (int x = 0; x < f->width; x++) {
                vec3 a = film_value(f, 0, x, y), b = film_value(&other.film, 0, x, y);
                if (a.x != b.x || a.y != b.y || a.z != b.z)
                    differ++;
            }
        printf("seed 43 vs 42: %d of %d main-layer pixels differ\n", differ, f->width * f->height);
        CHECK(differ > f->width * f->height / 4);
    }
    if (ok1)
        render_result_free(&r1);
    if (ok2)
        render_result_free(&r2);
    if (ok4)
        render_result_free(&r4);
    if (oko)
        render_result_free(&other);
    scene_free(&s);
    return check_done("test_determinism");
}
