/* The image reader on a .tga file as an image texture reads it (fuzz.h,
 * fuzz_texture). */
#include "fuzz.h"

int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    (void)argc;
    (void)argv;
    fuzz_setup();
    return 0;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    const char *path = fuzz_input("in.tga", data, size);
    fuzz_texture(path);
    return 0;
}
