/* Shadow layers against their definitions (docs METHOD.md), statistically.
 *
 * Every layer of one layered render must agree in expectation with what it
 * stands for: Shadow.c with T_c - B_c (the invisible and black-body reference
 * renders), the main layer with a plain render, Scattered.c with I - B_c; and
 * with skip mode "both", Shadow.c equals T_c - B_c of the same seed exactly.
 * The comparisons are in check_layers.h. */
#include "check_layers.h"

typedef struct scene_test {
    const char *name, *text;
    const char *const *casters;
    int ncasters;
    bool scattered;    /* also Scattered.c == I - B_c */
    bool tinted;       /* the scattered light is redder than blue */
    const bool *focus; /* pixels compared again on their own (small effects there) */
} scene_test;

/* Skip mode "both" follows both outcomes of every skip decision with the
 * same sample values, so each Shadow.c is exactly the naive T_c - B_c of the
 * same seed, and the main layer is still an ordinary render. */
static void test_skip_both(const scene_test *ts, const scene *s, const render_result *P, bool okp,
                           int spp)
{
    char label[128], ref[128], layer[128];
    render_result L;
    /* Half the samples: the identity is exact, and I - plain stays sensitive. */
    spec sl = spec_make(spp / 2, 44);
    sl.skip_mode = "both";
    if (!render_ok(s, sl, &L, ts->name))
        return;
    CHECK(L.has_shadow && L.shadow.skip_both);
    if (okp) {
        expr e = {{{&L.film, 0, 1}, {&P->film, 0, -1}}, 2, NULL, NULL};
        snprintf(label, sizeof label, "%s: both: I - plain", ts->name);
        check_zero(label, &e);
    }
    for (int c = 0; c < ts->ncasters; c++) {
        render_result T, B;
        spec st = spec_make(spp / 2, 44), sb = spec_make(spp / 2, 44);
        snprintf(ref, sizeof ref, "invisible:%s", ts->casters[c]);
        st.reference = ref;
        bool okt = render_ok(s, st, &T, ref);
        char ref_b[128];
        snprintf(ref_b, sizeof ref_b, "blackbody:%s", ts->casters[c]);
        sb.reference = ref_b;
        bool okb = render_ok(s, sb, &B, ref_b);
        snprintf(layer, sizeof layer, "Shadow.%s", ts->casters[c]);
        int ls = layer_of(&L, layer);
        if (okt && okb && ls >= 0) {
            snprintf(label, sizeof label, "%s: both: %s == T - B, same seed", ts->name,
                     ts->casters[c]);
            expr e = {{{&L.film, ls, 1}, {&T.film, 0, -1}, {&B.film, 0, 1}}, 3, NULL, NULL};
            check_exact(label, &e, 1e-6);
        }
        render_result_free(&T);
        render_result_free(&B);
    }
    render_result_free(&L);
}

/* For each caster: Shadow.c == T_c - B_c; the main layer == a plain render;
 * with scattered, Scattered.c == I - B_c. */
static void test_scene(const scene_test *ts, int spp)
{
    const char *name = ts->name, *const *casters = ts->casters;
    bool scattered = ts->scattered, tinted = ts->tinted;
    int ncasters = ts->ncasters;
    const char *text = ts->text;
    scene s;
    if (!load(name, text, &s))
        return;
    char label[128];
    render_result L, P;
    spec sl = spec_make(spp, 11);
    sl.scattered = scattered;
    bool okl = render_ok(&s, sl, &L, name);
    spec sp = spec_make(spp, 22);
    sp.plain = true;
    bool okp = render_ok(&s, sp, &P, name);
    if (okl && okp) {
        expr e = {{{&L.film, 0, 1}, {&P.film, 0, -1}}, 2, NULL, NULL};
        snprintf(label, sizeof label, "%s: I - plain", name);
        check_zero(label, &e);
    }
    for (int c = 0; c < ncasters; c++) {
        char ref[128], layer[128];
        render_result T, B;
        snprintf(ref, sizeof ref, "invisible:%s", casters[c]);
        spec st = spec_make(spp, 33 + 10 * (unsigned long long)c);
        st.reference = ref;
        bool okt = render_ok(&s, st, &T, ref);
        snprintf(ref, sizeof ref, "blackbody:%s", casters[c]);
        spec sb = spec_make(spp, 34 + 10 * (unsigned long long)c);
        sb.reference = ref;
        bool okb = render_ok(&s, sb, &B, ref);
        if (okl && okt && okb) {
            snprintf(layer, sizeof layer, "Shadow.%s", casters[c]);
            int ls = layer_of(&L, layer);
            expr e = {{{&L.film, ls, 1}, {&T.film, 0, -1}, {&B.film, 0, 1}}, 3, NULL, NULL};
            snprintf(label, sizeof label, "%s: Shadow.%s - (T - B)", name, casters[c]);
            check_zero(label, &e);
            check_signal(label, &L.film, ls, NULL, quick ? 8 : 15);
            if (ts->focus) {
                e.mask = ts->focus;
                snprintf(label, sizeof label, "%s: Shadow.%s - (T - B) on the caster", name,
                         casters[c]);
                check_zero(label, &e);
            }
            if (scattered && okp) {
                snprintf(layer, sizeof layer, "Scattered.%s", casters[c]);
                int lc = layer_of(&L, layer);
                expr e2 = {{{&L.film, lc, 1}, {&P.film, 0, -1}, {&B.film, 0, 1}}, 3, NULL, NULL};
                snprintf(label, sizeof label, "%s: Scattered.%s - (I - B)", name, casters[c]);
                check_zero(label, &e2);
                check_signal(label, &L.film, lc, NULL, quick ? 8 : 15);
                if (tinted && lc >= 0) {
                    /* Light through the tinted glass: red well above blue. */
                    expr e3 = {{{&L.film, lc, 1}}, 1, NULL, NULL};
                    zstats z = expr_stats(&e3);
                    double d = z.mean[0] - z.mean[2], sd = z.sigma[0] + z.sigma[2];
                    if (verbose || !(d > 10 * sd))
                        printf("%-44s red - blue %.5f +- %.5f\n", label, d, sd);
                    CHECK(d > 10 * sd);
                }
            }
        }
        render_result_free(&T);
        render_result_free(&B);
    }
    test_skip_both(ts, &s, &P, okp, spp);
    render_result_free(&L);
    render_result_free(&P);
    scene_free(&s);
}

int main(void)
{
    static bool noself_mask[RES * RES];
    layers_test_begin();
    static const char *const ball[] = {"Ball"};
    static const char *const mirror[] = {"Ball", "Chrome"};
    static const char *const glass[] = {"Glass"};
    static const char *const two[] = {"Left", "Right"};
    scene_test tests[] = {
        {"matte", scene_matte, ball, 1, true, false, NULL},
        {"mirror", scene_mirror, mirror, 2, false, false, NULL},
        {"glass", scene_glass, glass, 1, true, true, NULL},
        {"noself", scene_noself, ball, 1, false, false, noself_mask},
        {"catchers", scene_catchers, ball, 1, false, false, NULL},
        {"two casters", scene_two, two, 2, false, false, NULL},
    };
    scene s;
    if (load("noself", scene_noself, &s)) {
        int n = ball_pixels(&s, RES, RES, noself_geo, 2, noself_mask);
        if (verbose)
            printf("noself: %d pixels see the caster only\n", n);
        CHECK(n >= 40);
        scene_free(&s);
    }
    for (size_t i = 0; i < sizeof tests / sizeof tests[0]; i++)
        test_scene(&tests[i], 512);
    return layers_test_end("test_layers_statistics");
}
