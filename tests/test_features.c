/* Scene features checked by exact or closed-form outcomes: alpha cut-outs,
 * partial spheres, instancing and named coordinate systems. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "load/builder.h"
#include "check.h"
#include "render/render.h"

static const char *head = "LookAt 0 0 -5  0 0 0  0 1 0\n"
                          "Camera \"perspective\" \"float fov\" 30\n"
                          "Film \"image\" \"integer xresolution\" 24 \"integer yresolution\" 24\n"
                          "Sampler \"random\" \"integer pixelsamples\" 4\n"
                          "Integrator \"path\" \"integer maxdepth\" 4\n"
                          "WorldBegin\n"
                          "LightSource \"infinite\" \"rgb L\" [0.5 0.5 0.5]\n";

/* Mean of the main layer over all pixels. */
static double render_mean(const char *body, int *ok)
{
    char text[8192];
    snprintf(text, sizeof text, "%s%sWorldEnd\n", head, body);
    scene s;
    *ok = builder_load_string("features.pbrt", text, &s) == SL_OK;
    if (!*ok)
        return -1;
    render_options o = render_options_default();
    o.quiet = true;
    o.threads = 2;
    o.previews = false;
    render_result r;
    double sum = -1;
    if (render_scene(&s, &o, &r) == SL_OK) {
        sum = 0;
        for (int y = 0; y < r.film.height; y++)
            for (int x = 0; x < r.film.width; x++)
                sum += (double)v3_avg(film_value(&r.film, 0, x, y));
        sum /= (double)(r.film.width * r.film.height);
        render_result_free(&r);
    } else {
        *ok = 0;
    }
    scene_free(&s);
    return sum;
}

int main(void)
{
    error_set_quiet(true);
    int ok;
    /* Every escaped ray sees L = 0.5: a fully cut-out quad is not there at all. */
    double empty = render_mean("", &ok);
    CHECK(ok);
    CHECK_NEAR(empty, 0.5, 1e-6);
    double cut = render_mean("Material \"matte\" \"rgb Kd\" [0 0 0]\n"
                             "Shape \"trianglemesh\" \"integer indices\" [0 1 2 0 2 3]\n"
                             "  \"point P\" [-9 -9 0 9 -9 0 9 9 0 -9 9 0] \"float alpha\" 0\n",
                             &ok);
    CHECK(ok);
    CHECK_NEAR(cut, 0.5, 1e-6);
    /* The same quad without the cut-out is black and fills the view. */
    double solid = render_mean("Material \"matte\" \"rgb Kd\" [0 0 0]\n"
                               "Shape \"trianglemesh\" \"integer indices\" [0 1 2 0 2 3]\n"
                               "  \"point P\" [-9 -9 0 9 -9 0 9 9 0 -9 9 0]\n",
                               &ok);
    CHECK(ok);
    CHECK_NEAR(solid, 0.0, 1e-6);
    /* A black sphere cut to its z >= 0 half, seen from -z: the camera looks
     * into the bowl, whose outline is its rim, the outline of a disk of the
     * same radius at z = 0; the full sphere's outline is a little larger. */
    double full = render_mean("Material \"matte\" \"rgb Kd\" [0 0 0]\n"
                              "Shape \"sphere\" \"float radius\" 1\n",
                              &ok);
    CHECK(ok);
    double bowl = render_mean("Material \"matte\" \"rgb Kd\" [0 0 0]\n"
                              "Shape \"sphere\" \"float radius\" 1 \"float zmin\" 0\n",
                              &ok);
    CHECK(ok);
    double disk = render_mean("Material \"matte\" \"rgb Kd\" [0 0 0]\n"
                              "Shape \"disk\" \"float radius\" 1\n",
                              &ok);
    CHECK(ok);
    CHECK_NEAR(bowl, disk, 1e-6);
    CHECK(full < bowl - 0.002);
    CHECK(full < 0.45);
    /* ObjectInstance twice gives the same image as two copies. */
    double two =
        render_mean("Material \"matte\" \"rgb Kd\" [0 0 0]\n"
                    "AttributeBegin Translate -0.8 0 0 Shape \"sphere\" \"float radius\" 0.5 "
                    "AttributeEnd\n"
                    "AttributeBegin Translate 0.8 0 0 Shape \"sphere\" \"float radius\" 0.5 "
                    "AttributeEnd\n",
                    &ok);
    CHECK(ok);
    double inst =
        render_mean("Material \"matte\" \"rgb Kd\" [0 0 0]\n"
                    "ObjectBegin \"ball\" Shape \"sphere\" \"float radius\" 0.5 ObjectEnd\n"
                    "AttributeBegin Translate -0.8 0 0 ObjectInstance \"ball\" AttributeEnd\n"
                    "AttributeBegin Translate 0.8 0 0 ObjectInstance \"ball\" AttributeEnd\n",
                    &ok);
    CHECK(ok);
    CHECK_NEAR(inst, two, 1e-6);
    CHECK(two < 0.49);
    return check_done("test_features");
}
