/* Shadow layers: the configuration and its errors.
 *
 * Unknown casters, catchers, no-self-shadow casters and references, skip
 * settings out of range, from the command line and from the scene, fail
 * with an error (and the valid counterparts render); misspelt parameters of
 * Integrator "shadow" are reported with their location at load time. */
#include "check_layers.h"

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
    layers_test_begin();
    test_errors();
    return layers_test_end("test_layers_config");
}
