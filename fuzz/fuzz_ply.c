/* The PLY reader, ascii and both binary byte orders (the seeds hold all
 * three; the format line is a few mutations from any of them). */
#include "fuzz.h"
#include "scene/ply.h"

int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    (void)argc;
    (void)argv;
    fuzz_setup();
    return 0;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    const char *path = fuzz_input("in.ply", data, size);
    int errors = error_error_count();
    ply_mesh m;
    sl_status st = ply_read(path, &m);
    fuzz_reported(st, errors);
    if (st == SL_OK) {
        /* The contract: every index is a vertex. */
        for (size_t i = 0; i < 3 * m.ntris; i++)
            if (m.indices[i] >= m.nverts)
                abort();
        ply_mesh_free(&m);
    }
    return 0;
}
