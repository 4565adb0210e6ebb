/* The scene loader: lexer, parser and builder on the input as a scene file
 * (Include, PLY and texture names resolve in the scratch directory), then
 * the Embree scene build of what loads. */
#include "fuzz.h"
#include "load/builder.h"
#include "trace/accel.h"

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
    accel *a = NULL;
    errors = error_error_count();
    st = accel_build(&s, &a);
    fuzz_reported(st, errors);
    if (st == SL_OK)
        accel_free(a);
    scene_free(&s);
    return 0;
}
