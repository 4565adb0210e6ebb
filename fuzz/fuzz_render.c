/* A tiny render (3x2 pixels, 1 sample, one thread) of every scene that
 * loads, so that lights, cameras, materials and textures are evaluated. The
 * path depth is capped at 8 here: a scene may ask for any depth, which is
 * slow by request, not a defect. */
#include "fuzz.h"
#include "render/render.h"

int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    (void)argc;
    (void)argv;
    fuzz_setup();
    return 0;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    scene s;
    if (fuzz_load_scene(data, size, &s) != SL_OK)
        return 0;
    if (s.integrator.maxdepth > 8)
        s.integrator.maxdepth = 8;
    render_options o = render_options_default();
    o.width = 3;
    o.height = 2;
    o.spp = 1;
    o.threads = 1;
    o.quiet = true;
    o.previews = false;
    render_result r;
    int errors = error_error_count();
    sl_status st = render_scene(&s, &o, &r);
    fuzz_reported(st, errors);
    if (st == SL_OK)
        render_result_free(&r);
    scene_free(&s);
    return 0;
}
