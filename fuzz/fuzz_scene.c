/* The scene loader: lexer, parser and builder on the input as a scene file
 * (Include, PLY and texture names resolve in the scratch directory), then
 * the Embree scene build of what loads. */
#include "fuzz.h"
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
    scene s;
    if (fuzz_load_scene(data, size, &s) != SL_OK)
        return 0;
    accel *a = NULL;
    int errors = error_error_count();
    sl_status st = accel_build(&s, &a);
    fuzz_reported(st, errors);
    if (st == SL_OK)
        accel_free(a);
    scene_free(&s);
    return 0;
}
