/* Shadow layers in participating media against their definitions
 * (METHOD.md, "Participating media"): every layer of one layered render
 * agrees in expectation with the reference renders, Shadow.c with T_c - B_c
 * (invisible: vacuum for a medium; blackbody: albedo 0, the same
 * extinction), Scattered.c with I - B_c, and the main layer with a plain
 * render. Scenes: a matte ball casting in fog (its volumetric shadow caught
 * by the fog's scattering vertices), a smoke cloud (a density grid) casting
 * on a floor, a chromatic ball of medium, and fog with both a surface and a
 * medium caster. The comparisons are in check_layers.h. */
#include "check_layers.h"
#include "check_names.h"

/* Fog everywhere: the camera's medium, and no shape changes it. */
#define FOG                                                                                        \
    "MakeNamedMedium \"Fog\" \"string type\" \"homogeneous\" \"rgb sigma_a\" [0.04 0.04 0.04] "    \
    "\"rgb sigma_s\" [0.12 0.14 0.16] \"float g\" 0.3\n"                                           \
    "MediumInterface \"Fog\" \"Fog\"\n"

/* A cloud over the ball's place: a 3x3x3 grid in the box [-0.7,0.7]^2 x [0.2,1.6]
 * (defined before the camera: media are placed by the CTM), in a sphere boundary. */
#define SMOKE_MEDIUM                                                                               \
    "MakeNamedMedium \"Smoke\" \"string type\" \"heterogeneous\" \"rgb sigma_a\" [0.5 0.5 0.5] "   \
    "\"rgb sigma_s\" [2 2 2] \"float g\" 0.2 \"integer nx\" 3 \"integer ny\" 3 \"integer nz\" 3 "  \
    "\"float density\" [0.2 0.5 0.2 0.5 1 0.5 0.2 0.5 0.2  0.5 1 0.5 1 1 1 0.5 1 0.5  "            \
    "0.2 0.5 0.2 0.5 1 0.5 0.2 0.5 0.2] \"point p0\" [-0.7 -0.7 0.2] \"point p1\" [0.7 0.7 1.6]\n"
#define SMOKE_BOUNDARY(inside, outside)                                                            \
    "AttributeBegin\n"                                                                             \
    "MediumInterface \"" inside "\" \"" outside "\"\n"                                             \
    "Material \"none\"\n"                                                                          \
    "Translate 0 0 0.9\n"                                                                          \
    "Shape \"sphere\" \"float radius\" [0.7]\n"                                                    \
    "AttributeEnd\n"

#define CHROMA_MEDIUM                                                                              \
    "MakeNamedMedium \"Tint\" \"string type\" \"homogeneous\" \"rgb sigma_a\" [0.2 1 2.5] "        \
    "\"rgb sigma_s\" [1.5 0.6 0.2] \"float g\" -0.2\n"

static const char *const scene_fog_ball =
    FOG CAMERA "Integrator \"shadow\" \"integer maxdepth\" [4] \"string casters\" [\"Ball\"]\n"
               "WorldBegin\n" AREA_LIGHT("5 5 5") FLOOR WALL MATTE_BALL;

static const char *const scene_smoke =
    SMOKE_MEDIUM CAMERA "Integrator \"shadow\" \"integer maxdepth\" [4] \"string casters\" "
                        "[\"Smoke\"]\n"
                        "WorldBegin\n" AREA_LIGHT("5 5 5") FLOOR WALL SMOKE_BOUNDARY("Smoke", "");

static const char *const scene_chroma =
    CHROMA_MEDIUM CAMERA "Integrator \"shadow\" \"integer maxdepth\" [4] \"string casters\" "
                         "[\"Tint\"]\n"
                         "WorldBegin\n" AREA_LIGHT("5 5 5") FLOOR WALL SMOKE_BOUNDARY("Tint", "");

/* Fog around a smoke cloud and a small ball beside it. */
static const char *const scene_both = FOG SMOKE_MEDIUM CAMERA
    "Integrator \"shadow\" \"integer maxdepth\" [4] \"string casters\" [\"Smoke\" \"Small\"]\n"
    "WorldBegin\n" AREA_LIGHT("5 5 5") FLOOR WALL SMOKE_BOUNDARY("Smoke", "Fog") SPHERE(
        "Small", "\"string material\" \"matte\" \"rgb Kd\" [0.6 0.6 0.6]", 0.9, 0.3, 0.25, 0.22);

typedef struct media_test {
    const char *name, *text;
    const char *const *casters;
    int ncasters;
} media_test;

static void test_scene(const media_test *ts, int spp)
{
    scene s;
    if (!load(ts->name, ts->text, &s))
        return;
    char label[160];
    render_result L, P;
    spec sl = spec_make(spp, 11);
    sl.scattered = 1;
    bool okl = render_ok(&s, sl, &L, ts->name);
    spec sp = spec_make(spp, 22);
    sp.plain = true;
    bool okp = render_ok(&s, sp, &P, ts->name);
    if (okl && okp) {
        expr e = {{{&L.film, 0, 1}, {&P.film, 0, -1}}, 2, NULL, NULL};
        snprintf(label, sizeof label, "%s: I - plain", ts->name);
        check_zero(label, &e);
    }
    for (int c = 0; c < ts->ncasters; c++) {
        char ref[128], layer[128];
        render_result T, B;
        snprintf(ref, sizeof ref, "invisible:%s", ts->casters[c]);
        spec st = spec_make(spp, 33 + 10 * (unsigned long long)c);
        st.reference = ref;
        bool okt = render_ok(&s, st, &T, ref);
        snprintf(ref, sizeof ref, "blackbody:%s", ts->casters[c]);
        spec sb = spec_make(spp, 34 + 10 * (unsigned long long)c);
        sb.reference = ref;
        bool okb = render_ok(&s, sb, &B, ref);
        if (okl && okt && okb) {
            snprintf(layer, sizeof layer, "Shadow.%s", ts->casters[c]);
            int ls = layer_of(&L, layer);
            expr e = {{{&L.film, ls, 1}, {&T.film, 0, -1}, {&B.film, 0, 1}}, 3, NULL, NULL};
            snprintf(label, sizeof label, "%s: Shadow.%s - (T - B)", ts->name, ts->casters[c]);
            check_zero(label, &e);
            check_signal(label, &L.film, ls, NULL, quick ? 6 : 10);
            if (okp) {
                snprintf(layer, sizeof layer, "Scattered.%s", ts->casters[c]);
                int lc = layer_of(&L, layer);
                expr e2 = {{{&L.film, lc, 1}, {&P.film, 0, -1}, {&B.film, 0, 1}}, 3, NULL, NULL};
                snprintf(label, sizeof label, "%s: Scattered.%s - (I - B)", ts->name,
                         ts->casters[c]);
                check_zero(label, &e2);
            }
        }
        render_result_free(&T);
        render_result_free(&B);
    }
    render_result_free(&L);
    render_result_free(&P);
    scene_free(&s);
}

/* Split layers of a medium caster: Light0.Direct + Light0.Indirect add up to
 * Shadow.Smoke sample by sample, and both hold light (the direct part from
 * shadow rays through the cloud, the indirect one from skipped paths). */
static void test_splits(int spp)
{
    scene s;
    if (!load("smoke", scene_smoke, &s))
        return;
    render_result R;
    spec sp = spec_make(spp, 55);
    sp.split_lights = 1;
    sp.split_direct = 1;
    if (render_ok(&s, sp, &R, "smoke splits")) {
        int total = layer_of(&R, "Shadow.Smoke");
        int parts[2] = {layer_of(&R, check_layer(LAYER_SHADOW, "Smoke", 0, LAYER_PART_DIRECT)),
                        layer_of(&R, check_layer(LAYER_SHADOW, "Smoke", 0, LAYER_PART_INDIRECT))};
        int l0 = layer_of(&R, check_layer(LAYER_SHADOW, "Smoke", 0, LAYER_PART_ALL));
        if (total >= 0 && parts[0] >= 0 && parts[1] >= 0 && l0 >= 0) {
            check_sum_exact("smoke: Direct + Indirect == Shadow", &R.film, total, parts, 2);
            check_sum_exact("smoke: Light0 == Shadow", &R.film, total, &l0, 1);
            check_signal("smoke: Direct", &R.film, parts[0], NULL, 8);
            check_signal("smoke: Indirect", &R.film, parts[1], NULL, 4);
        }
        render_result_free(&R);
    }
    scene_free(&s);
}

int main(void)
{
    layers_test_begin();
    static const char *const ball[] = {"Ball"};
    static const char *const smoke[] = {"Smoke"};
    static const char *const tint[] = {"Tint"};
    static const char *const both[] = {"Smoke", "Small"};
    media_test tests[] = {
        {"fog ball", scene_fog_ball, ball, 1},
        {"smoke", scene_smoke, smoke, 1},
        {"chromatic", scene_chroma, tint, 1},
        {"fog and smoke", scene_both, both, 2},
    };
    for (size_t i = 0; i < sizeof tests / sizeof tests[0]; i++)
        test_scene(&tests[i], 128);
    test_splits(64);
    return layers_test_end("test_layers_media");
}
