/* OpenImageIO's oiiotool (Debian's openimageio-tools, installed by `make
 * deps-compositors`) extracts each layer of a render by its channel names,
 * bit for bit, and I + (1 - k) S computed by oiiotool equals `composite
 * --strength C=k` (max abs difference under 1e-6). Skips (77) only when
 * oiiotool is absent. */
#include "check.h"
#include "check_compositors.h"
#include "layers/layer_names.h"

int main(void)
{
    if (!cc_have("oiiotool")) {
        printf("oiiotool is not installed (make deps-compositors); skipped\n");
        return 77;
    }
    if (!cc_setup("oiio"))
        return 77;
    exr_image src = {0};
    CHECK(cc_render("cn.exr", "compositor"));
    if (!cc_read("cn.exr", &src)) {
        CHECK(!"render");
        return check_done("test_oiio");
    }
    size_t n = (size_t)src.width * (size_t)src.height;
    static const char *const rgb[3] = {"R", "G", "B"};
    /* Every shadow and scattered layer by name, renamed to R, G, B, in one
     * oiiotool run (--dup copies the input, -o writes, --pop drops). */
    static char names[64][LAYER_NAMES_MAX];
    int layers = 0, same = 0;
    static char cmd[65536];
    size_t off = (size_t)snprintf(cmd, sizeof cmd, "oiiotool -i cn.exr");
    for (int i = 0; i < src.nchannels && layers < 64; i++) {
        char layer[LAYER_NAMES_MAX], comp[LAYER_NAMES_MAX];
        layer_id id;
        layer_kind k =
            layer_names_parse_channel(src.names[i], LAYER_NAMES_COMPOSITOR, &id, layer, comp);
        if ((k != LAYER_SHADOW && k != LAYER_SCATTERED) || strcmp(comp, "R") != 0)
            continue;
        memcpy(names[layers], layer, sizeof layer);
        off += (size_t)snprintf(cmd + off, sizeof cmd - off,
                                " --dup --ch '%s.R,%s.G,%s.B' --chnames R,G,B -d float -o "
                                "layer%d.exr --pop",
                                layer, layer, layer, layers);
        layers++;
    }
    snprintf(cmd + off, sizeof cmd - off, " >/dev/null 2>&1");
    CHECK(off < sizeof cmd - 32 && cc_sh(cmd) == 0);
    for (int l = 0; l < layers; l++) {
        char file[64];
        snprintf(file, sizeof file, "layer%d.exr", l);
        exr_image one = {0};
        bool ok = cc_read(file, &one) && one.nchannels == 3;
        for (int c = 0; c < 3 && ok; c++) {
            char full[2 * LAYER_NAMES_MAX];
            size_t len = strlen(names[l]);
            memcpy(full, names[l], len);
            full[len] = '.', full[len + 1] = rgb[c][0], full[len + 2] = '\0';
            const float *x = exr_image_channel(&src, full), *y = exr_image_channel(&one, rgb[c]);
            ok = x && y && memcmp(x, y, n * sizeof *x) == 0;
        }
        if (!ok)
            printf("oiiotool: layer %s differs\n", names[l]);
        same += ok;
        exr_image_free(&one);
    }
    CHECK(layers == 14 + 2 && same == layers);

    /* I + (1 - k) S by oiiotool against composite, for a caster and a sub-layer. */
    static const char *const edits[2][2] = {{"Shadow.Glass_001", "0.25"},
                                            {"Shadow.Ball_Light1_Direct", "1.75"}};
    for (int e = 0; e < 2; e++) {
        const char *l = edits[e][0];
        double k = atof(edits[e][1]);
        snprintf(cmd, sizeof cmd,
                 "oiiotool cn.exr --ch R,G,B cn.exr --ch '%s.R,%s.G,%s.B' --chnames R,G,B "
                 "--mulc %.9g --add -d float -o oiio.exr >/dev/null 2>&1 && "
                 "%s composite cn.exr -o comp.exr --strength %s=%s",
                 l, l, l, 1.0 - k, cc_binary, l + strlen("Shadow."), edits[e][1]);
        CHECK(cc_sh(cmd) == 0);
        exr_image a = {0}, b = {0};
        if (cc_read("oiio.exr", &a) && cc_read("comp.exr", &b)) {
            double d = cc_max_diff_rgb(&a, &b), moved = cc_max_diff_rgb(&a, &src);
            printf("%s, k = %g: oiiotool vs composite max abs difference %.3g (edit moves "
                   "pixels by up to %.3g)\n",
                   l, k, d, moved);
            CHECK(d < 1e-6 && moved > 1e-4);
        } else {
            CHECK(!"outputs");
        }
        exr_image_free(&a), exr_image_free(&b);
    }
    exr_image_free(&src);
    cc_cleanup(check_failures);
    return check_done("test_oiio");
}
