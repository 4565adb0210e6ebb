/* Regression: OpenEXR 3.1's ZIP step corrupts a chunk whose deflated size is
 * exactly its raw size (openexr issue #2306); exr_write must store such a
 * chunk raw. The pixel values below were found by search: with Debian 12's
 * library and no workaround, the chunk of trial (14, 42) comes back garbled. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "check.h"
#include "io/exr.h"

int main(void)
{
    enum { W = 8, H = 16 };
    static float px[W * H * 3];
    char path[256];
    snprintf(path, sizeof path, "/tmp/sl_exr_zip_%d.exr", (int)getpid());
    unsigned s = 7;
    int checked = 0;
    for (int bits = 8; bits <= 23; bits++)
        for (int t = 0; t < 60; t++) {
            /* Floats in [1, 2) with `bits` random mantissa bits: entropy near
             * what deflate can just not shrink. */
            for (int i = 0; i < W * H * 3; i++) {
                s = s * 1103515245u + 12345u;
                unsigned u = 0x3f800000u | ((s >> 9) & ((1u << bits) - 1));
                memcpy(&px[i], &u, sizeof u);
            }
            if (!(bits == 14 && t >= 38 && t <= 46))
                continue;
            exr_layer layer = {"", 3, px};
            CHECK(exr_write(path, W, H, &layer, 1, NULL, 0) == SL_OK);
            exr_image im;
            CHECK(exr_read(path, &im) == SL_OK);
            int bad = 0;
            for (int i = 0; i < W * H; i++)
                bad += im.data[2][i] != px[3 * i] || im.data[1][i] != px[3 * i + 1] ||
                       im.data[0][i] != px[3 * i + 2];
            CHECK(bad == 0);
            exr_image_free(&im);
            checked++;
        }
    CHECK(checked == 9);
    unlink(path);
    return check_done("test_exr_zip");
}
