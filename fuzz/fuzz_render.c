/* A tiny render (3x2 pixels, 1 sample, one thread) of every scene that
 * loads, so that lights, cameras, materials and textures are evaluated. The
 * path depth is capped at 8 here: a scene may ask for any depth, which is
 * slow by request, not a defect. */
#include "fuzz.h"
#include "load/builder.h"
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
    const char *path = fuzz_input("scene.pbrt", data, size);
    int errors = error_error_count();
    scene s;
    sl_status st = builder_load_file(path, &s);
    fuzz_reported(st, errors);
    if (st != SL_OK)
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
    errors = error_error_count();
    st = render_scene(&s, &o, &r);
    fuzz_reported(st, errors);
    if (st == SL_OK)
        render_result_free(&r);
    scene_free(&s);
    return 0;
}
