/* Tests of textures: creation from parameters through a small fake resolver
 * (standing in for the builder), evaluation at known (u, v), constness, and
 * the warnings and errors of bad input. */
#include <stdlib.h>
#include <string.h>

#include "check.h"
#define CHECK_PARAMS_FILE "test.pbrt"
#include "check_params.h"
#include "shading/textures.h"

/* ---- a fake builder: a scene's texture array plus the names of named ones ---- */

#define FAKE_MAX 64

typedef struct fake {
    scene s;
    texture tex[FAKE_MAX];
    const char *names[FAKE_MAX]; /* NULL for anonymous constants */
    bool is_float[FAKE_MAX];
} fake;

static int fake_add(fake *f, const texture *t, const char *name, bool is_float)
{
    if (f->s.ntextures >= FAKE_MAX)
        return -1;
    int i = f->s.ntextures++;
    f->tex[i] = *t;
    f->names[i] = name;
    f->is_float[i] = is_float;
    return i;
}

static int fake_input(void *user, param_list *params, const char *name, vec3 def, bool is_float)
{
    fake *f = user;
    const char *tn = params_get_texture(params, name);
    if (tn) {
        param *p = params_find(params, name);
        for (int i = f->s.ntextures - 1; i >= 0; i--)
            if (f->names[i] && strcmp(f->names[i], tn) == 0 && f->is_float[i] == is_float)
                return i;
        error_at(p->loc, "no %s texture named \"%s\"", is_float ? "float" : "spectrum", tn);
        return -1;
    }
    texture t = {
        .kind = TEX_CONSTANT, .tex1 = -1, .tex2 = -1, .amount = -1, .su = 1.0f, .sv = 1.0f};
    t.value =
        is_float ? v3s(params_get_float(params, name, def.x)) : params_get_rgb(params, name, def);
    return fake_add(f, &t, NULL, is_float);
}

static fake F;
static texture_resolver R = {&F, fake_input};

/* Creates a named texture from l (freed here); returns its index or -1. */
static int make(const char *name, const char *cls, bool is_float, param_list *l)
{
    texture t;
    sl_status st = textures_create(name, cls, is_float, l, test_loc(1), &R, &t);
    params_free(l);
    if (st != SL_OK)
        return -1;
    return fake_add(&F, &t, name, is_float);
}

static vec3 at(int tex, float u, float v)
{
    texture_ctx c = {.uv = v2(u, v), .p = v3s(0.0f)};
    return textures_eval(&F.s, tex, &c);
}

#define CHECK_V3(a, r, g, b, tol)                                                                  \
    do {                                                                                           \
        vec3 check_v_ = (a);                                                                       \
        CHECK_NEAR(check_v_.x, r, tol);                                                            \
        CHECK_NEAR(check_v_.y, g, tol);                                                            \
        CHECK_NEAR(check_v_.z, b, tol);                                                            \
    } while (0)

static void test_constant(void)
{
    param_list l;
    params_init(&l);
    add_float(&l, "value", 0.3);
    int f = make("c_float", "constant", true, &l);
    CHECK(f >= 0);
    CHECK_V3(at(f, 0.2f, 0.7f), 0.3f, 0.3f, 0.3f, 1e-6);
    texture_ctx c = {.uv = v2(0.0f, 0.0f)};
    CHECK_NEAR(textures_eval_float(&F.s, f, &c), 0.3f, 1e-6);

    params_init(&l);
    add_rgb(&l, "value", 0.1, 0.2, 0.3);
    int s = make("c_rgb", "constant", false, &l);
    CHECK_V3(at(s, 5.0f, -3.0f), 0.1f, 0.2f, 0.3f, 1e-6);

    params_init(&l);
    int d = make("c_def", "constant", false, &l);
    CHECK_V3(at(d, 0.0f, 0.0f), 1.0f, 1.0f, 1.0f, 0.0);

    vec3 v = v3s(-1.0f);
    CHECK(textures_is_constant(&F.s, s, &v));
    CHECK_NEAR(v.y, 0.2f, 1e-6);
}

static void test_scale_mix(void)
{
    param_list l;
    params_init(&l);
    add_rgb(&l, "tex1", 0.5, 1.0, 2.0);
    add_rgb(&l, "tex2", 2.0, 2.0, 0.25);
    int sc = make("sc", "scale", false, &l);
    CHECK(sc >= 0);
    CHECK_V3(at(sc, 0.0f, 0.0f), 1.0f, 2.0f, 0.5f, 1e-6);
    vec3 v;
    CHECK(textures_is_constant(&F.s, sc, &v));
    CHECK_NEAR(v.x, 1.0f, 1e-6);

    /* tex2 defaults to 1 */
    params_init(&l);
    add_rgb(&l, "tex1", 0.4, 0.5, 0.6);
    int sc1 = make("sc1", "scale", false, &l);
    CHECK_V3(at(sc1, 0.0f, 0.0f), 0.4f, 0.5f, 0.6f, 1e-6);

    params_init(&l);
    add_rgb(&l, "tex1", 0.0, 1.0, 0.2);
    add_rgb(&l, "tex2", 1.0, 0.0, 0.6);
    add_float(&l, "amount", 0.25);
    int mx = make("mx", "mix", false, &l);
    CHECK_V3(at(mx, 0.0f, 0.0f), 0.25f, 0.75f, 0.3f, 1e-6);

    /* defaults: lerp(0.5, 0, 1) */
    params_init(&l);
    int md = make("md", "mix", true, &l);
    CHECK_V3(at(md, 0.0f, 0.0f), 0.5f, 0.5f, 0.5f, 1e-6);
}

static void test_checkerboard(void)
{
    param_list l;
    params_init(&l);
    add_rgb(&l, "tex1", 1.0, 0.0, 0.0);
    add_rgb(&l, "tex2", 0.0, 0.0, 1.0);
    add_float(&l, "uscale", 2.0);
    add_float(&l, "udelta", 0.5);
    add_float(&l, "vscale", 1.0);
    int before = error_warning_count();
    int cb = make("cb", "checkerboard", false, &l);
    CHECK(cb >= 0);
    CHECK(error_warning_count() == before);
    /* s = 2u + 0.5, t = v */
    CHECK_V3(at(cb, 0.1f, 0.1f), 1.0f, 0.0f, 0.0f, 0.0);   /* s 0.7, t 0.1: even */
    CHECK_V3(at(cb, 0.3f, 0.1f), 0.0f, 0.0f, 1.0f, 0.0);   /* s 1.1: odd */
    CHECK_V3(at(cb, 0.3f, 1.2f), 1.0f, 0.0f, 0.0f, 0.0);   /* 1 + 1: even */
    CHECK_V3(at(cb, 0.1f, 1.2f), 0.0f, 0.0f, 1.0f, 0.0);   /* 0 + 1: odd */
    CHECK_V3(at(cb, -0.1f, 0.1f), 1.0f, 0.0f, 0.0f, 0.0);  /* s 0.3 */
    CHECK_V3(at(cb, -0.3f, 0.1f), 0.0f, 0.0f, 1.0f, 0.0);  /* s -0.1: floor -1, odd */
    CHECK_V3(at(cb, -0.3f, -0.5f), 1.0f, 0.0f, 0.0f, 0.0); /* -1 + -1: even */
    CHECK(!textures_is_constant(&F.s, cb, NULL));

    /* vdelta and defaults tex1 = 1, tex2 = 0 */
    params_init(&l);
    add_float(&l, "vdelta", 1.0);
    add_float(&l, "vscale", 4.0);
    int cd = make("cd", "checkerboard", true, &l);
    CHECK_V3(at(cd, 0.5f, 0.1f), 0.0f, 0.0f, 0.0f, 0.0); /* t = 1.4: odd */
    CHECK_V3(at(cd, 0.5f, 0.3f), 1.0f, 1.0f, 1.0f, 0.0); /* t = 2.2: even */

    /* dimension 3 and unknown mappings: one warning each, still a 2D uv checkerboard */
    params_init(&l);
    add_int(&l, "dimension", 3);
    before = error_warning_count();
    int c3 = make("c3", "checkerboard", false, &l);
    CHECK(c3 >= 0);
    CHECK(error_warning_count() == before + 1);
    CHECK_V3(at(c3, 1.5f, 0.5f), 0.0f, 0.0f, 0.0f, 0.0);

    params_init(&l);
    add_str(&l, PARAM_STRING, "mapping", "bogus");
    before = error_warning_count();
    int cm = make("cm", "checkerboard", false, &l);
    CHECK(cm >= 0);
    CHECK(error_warning_count() == before + 1);
    CHECK_V3(at(cm, 0.5f, 0.5f), 1.0f, 1.0f, 1.0f, 0.0);
}

static void test_named(void)
{
    /* a float checkerboard drives the amount of a colour mix of two named textures */
    param_list l;
    params_init(&l);
    add_float(&l, "uscale", 4.0);
    int amt = make("amt", "checkerboard", true, &l);
    params_init(&l);
    add_rgb(&l, "value", 0.2, 0.4, 0.6);
    int a = make("a", "constant", false, &l);
    params_init(&l);
    add_str(&l, PARAM_TEXTURE, "tex1", "a");
    add_rgb(&l, "tex2", 1.0, 1.0, 1.0);
    add_str(&l, PARAM_TEXTURE, "amount", "amt");
    int mx = make("mx2", "mix", false, &l);
    CHECK(amt >= 0 && a >= 0 && mx >= 0);
    CHECK(F.tex[mx].tex1 == a);
    CHECK(F.tex[mx].amount == amt);
    CHECK_V3(at(mx, 0.1f, 0.0f), 1.0f, 1.0f, 1.0f, 1e-6); /* amount 1: tex2 */
    CHECK_V3(at(mx, 0.3f, 0.0f), 0.2f, 0.4f, 0.6f, 1e-6); /* amount 0: tex1 */

    /* a missing name and a name of the other namespace are errors */
    int errs = error_error_count();
    params_init(&l);
    add_str(&l, PARAM_TEXTURE, "tex1", "nosuch");
    CHECK(make("bad", "scale", false, &l) == -1);
    CHECK(error_error_count() == errs + 1);
    params_init(&l);
    add_str(&l, PARAM_TEXTURE, "tex1", "amt"); /* float texture used as a colour */
    CHECK(make("bad2", "scale", false, &l) == -1);
    CHECK(error_error_count() == errs + 2);
}

static void test_unsupported(void)
{
    param_list l;
    params_init(&l);
    add_str(&l, PARAM_STRING, "filename", "wood.png");
    int before = error_warning_count();
    int im = make("img", "imagemap", false, &l);
    CHECK(im >= 0);
    CHECK(error_warning_count() == before + 1);
    CHECK_V3(at(im, 0.3f, 0.3f), 0.5f, 0.5f, 0.5f, 0.0);

    /* an unused parameter of a supported class is reported */
    params_init(&l);
    add_float(&l, "value", 0.5);
    add_float(&l, "bogus", 2.0);
    before = error_warning_count();
    CHECK(make("cu", "constant", true, &l) >= 0);
    CHECK(error_warning_count() == before + 1);

    /* invalid indices evaluate to black instead of crashing */
    CHECK_V3(at(-1, 0.0f, 0.0f), 0.0f, 0.0f, 0.0f, 0.0);
    CHECK_V3(at(F.s.ntextures + 5, 0.0f, 0.0f), 0.0f, 0.0f, 0.0f, 0.0);
    CHECK(!textures_is_constant(&F.s, -1, NULL));
}

int main(void)
{
    error_set_quiet(true);
    F.s.textures = F.tex;
    test_constant();
    test_scale_mix();
    test_checkerboard();
    test_named();
    test_unsupported();
    return check_done("test_textures");
}
