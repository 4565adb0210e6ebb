/* Tests of parameter lists: lookups, conversions, colours, unused reporting. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "check.h"
#include "base/error.h"
#include "pbrt/params.h"

static int next_line = 1;

/* Adds a numeric parameter; each gets its own line so warnings never merge. */
static void add_nums(param_list *l, param_type type, const char *name, const double *v, size_t n)
{
    param p = {0};
    p.type = type;
    p.name = strdup(name);
    p.loc = (src_loc){error_intern("p.pbrt"), next_line++, 7};
    p.count = n;
    p.nums = malloc(n * sizeof *p.nums);
    memcpy(p.nums, v, n * sizeof *p.nums);
    CHECK(params_add(l, &p) == SL_OK);
}

static void add_str(param_list *l, param_type type, const char *name, const char *s)
{
    param p = {0};
    p.type = type;
    p.name = strdup(name);
    p.loc = (src_loc){error_intern("p.pbrt"), next_line++, 7};
    p.count = 1;
    p.strs = malloc(sizeof *p.strs);
    p.strs[0] = strdup(s);
    CHECK(params_add(l, &p) == SL_OK);
}

#define NUMS(l, type, name, ...)                                                                   \
    do {                                                                                           \
        static const double vals_[] = {__VA_ARGS__};                                               \
        add_nums(l, type, name, vals_, sizeof vals_ / sizeof vals_[0]);                            \
    } while (0)

static void test_lookups(void)
{
    param_list l;
    params_init(&l);
    NUMS(&l, PARAM_FLOAT, "radius", 2.5);
    NUMS(&l, PARAM_INTEGER, "maxdepth", 7);
    NUMS(&l, PARAM_FLOAT, "fdepth", 3.0);
    NUMS(&l, PARAM_FLOAT, "half", 3.5);
    NUMS(&l, PARAM_BOOL, "flag", 1);
    NUMS(&l, PARAM_NORMAL, "n", 0, 0, 1);
    NUMS(&l, PARAM_POINT3, "P", 1, 2, 3, 4, 5, 6);
    add_str(&l, PARAM_STRING, "filename", "a.ply");
    CHECK(l.count == 8);

    int w = error_warning_count();
    CHECK(params_get_float(&l, "radius", 1.0f) == 2.5f);
    CHECK(params_get_float(&l, "maxdepth", 1.0f) == 7.0f); /* an integer read as a float */
    CHECK(params_get_float(&l, "absent", 1.5f) == 1.5f);
    CHECK(params_get_int(&l, "maxdepth", 5) == 7);
    CHECK(params_get_int(&l, "fdepth", 5) == 3); /* an integral float is fine */
    CHECK(params_get_bool(&l, "flag", false) == true);
    CHECK(params_get_bool(&l, "absent", true) == true);
    vec3 n = params_get_point3(&l, "n", v3s(0.0f));
    CHECK(n.x == 0.0f && n.y == 0.0f && n.z == 1.0f);
    vec3 p = params_get_point3(&l, "P", v3s(0.0f));
    CHECK(p.x == 1.0f && p.y == 2.0f && p.z == 3.0f);
    CHECK(strcmp(params_get_string(&l, "filename", "x"), "a.ply") == 0);
    CHECK(params_get_string(&l, "absent", NULL) == NULL);
    CHECK(error_warning_count() == w);

    /* Incompatible types: a warning each and the default. */
    CHECK(params_get_int(&l, "half", 5) == 5);
    CHECK(error_warning_count() == w + 1);
    CHECK(params_get_float(&l, "filename", 4.0f) == 4.0f);
    CHECK(error_warning_count() == w + 2);
    CHECK(params_get_bool(&l, "radius", false) == false);
    CHECK(error_warning_count() == w + 3);
    CHECK(strcmp(params_get_string(&l, "radius", "d"), "d") == 0);
    CHECK(error_warning_count() == w + 4);
    vec3 d = params_get_point3(&l, "radius", v3(9, 8, 7));
    CHECK(d.x == 9.0f && d.z == 7.0f);
    CHECK(error_warning_count() == w + 5);

    /* Every lookup marked its parameter used. */
    for (size_t i = 0; i < l.count; i++)
        CHECK(l.items[i].used);
    params_free(&l);
    CHECK(l.count == 0 && l.items == NULL);
}

static void test_duplicates_and_find(void)
{
    param_list l;
    params_init(&l);
    NUMS(&l, PARAM_FLOAT, "a", 1);
    NUMS(&l, PARAM_FLOAT, "b", 2);
    int w = error_warning_count();
    NUMS(&l, PARAM_INTEGER, "a", 3);
    CHECK(error_warning_count() == w + 1);
    CHECK(l.count == 2);
    param *p = params_find(&l, "a");
    CHECK(p && p->type == PARAM_INTEGER && p->nums[0] == 3.0 && p->used);
    CHECK(!l.items[1].used);
    CHECK(params_find(&l, "zzz") == NULL);
    params_free(&l);
}

static void test_copy(void)
{
    param_list l, c;
    params_init(&l);
    l.loc = (src_loc){error_intern("p.pbrt"), 99, 1};
    NUMS(&l, PARAM_RGB, "Kd", 0.1, 0.2, 0.3);
    add_str(&l, PARAM_TEXTURE, "bump", "tex1");
    params_find(&l, "Kd");
    CHECK(params_copy(&l, &c) == SL_OK);
    CHECK(c.count == 2 && c.loc.line == 99);
    CHECK(c.items[0].used && !c.items[1].used);
    CHECK(c.items[0].nums != l.items[0].nums && c.items[0].nums[2] == 0.3);
    CHECK(c.items[1].strs != l.items[1].strs && strcmp(c.items[1].strs[0], "tex1") == 0);
    CHECK(c.items[0].name != l.items[0].name && strcmp(c.items[0].name, "Kd") == 0);
    c.items[1].strs[0][0] = 'X';
    CHECK(strcmp(l.items[1].strs[0], "tex1") == 0);
    params_free(&l);
    CHECK(strcmp(params_get_texture(&c, "bump"), "Xex1") == 0);
    params_free(&c);

    param_list e, ec;
    params_init(&e);
    CHECK(params_copy(&e, &ec) == SL_OK && ec.count == 0);
    params_free(&ec);
}

static void test_textures(void)
{
    param_list l;
    params_init(&l);
    add_str(&l, PARAM_TEXTURE, "Kd", "checks");
    NUMS(&l, PARAM_FLOAT, "roughness", 0.1);
    int w = error_warning_count();
    /* A colour lookup leaves a texture parameter alone. */
    vec3 c = params_get_rgb(&l, "Kd", v3(0.5f, 0.5f, 0.5f));
    CHECK(c.x == 0.5f && !l.items[0].used);
    CHECK(params_get_float(&l, "Kd", 2.0f) == 2.0f && !l.items[0].used);
    CHECK(error_warning_count() == w);
    CHECK(params_get_texture(&l, "roughness") == NULL && !l.items[1].used);
    CHECK(params_get_texture(&l, "absent") == NULL);
    const char *t = params_get_texture(&l, "Kd");
    CHECK(t && strcmp(t, "checks") == 0 && l.items[0].used);
    params_free(&l);
}

static vec3 rgb_of(param_type type, const double *v, size_t n)
{
    param_list l;
    params_init(&l);
    add_nums(&l, type, "c", v, n);
    vec3 c = params_get_rgb(&l, "c", v3(-1, -1, -1));
    params_free(&l);
    return c;
}

static void test_colours(void)
{
    static const double rgb[] = {0.25, 0.5, 0.75};
    vec3 c = rgb_of(PARAM_RGB, rgb, 3);
    CHECK(c.x == 0.25f && c.y == 0.5f && c.z == 0.75f);

    /* The D65 white point in XYZ is sRGB white. */
    static const double d65[] = {0.95047, 1.0, 1.08883};
    c = rgb_of(PARAM_XYZ, d65, 3);
    CHECK_NEAR(c.x, 1.0, 1e-3);
    CHECK_NEAR(c.y, 1.0, 1e-3);
    CHECK_NEAR(c.z, 1.0, 1e-3);

    static const double grey[] = {0.3};
    c = rgb_of(PARAM_FLOAT, grey, 1);
    CHECK(c.x == 0.3f && c.y == 0.3f && c.z == 0.3f);

    /* The matching function fit: an equal-energy spectrum has X = Y = Z
     * (CIE's normalisation; the fit holds it to about 1%). */
    static const double flat[] = {300, 1, 900, 1};
    c = rgb_of(PARAM_SPECTRUM, flat, 4);
    vec3 e = params_xyz_to_rgb((const double[3]){1, 1, 1});
    CHECK_NEAR(c.x, e.x, 0.03);
    CHECK_NEAR(c.y, e.y, 0.03);
    CHECK_NEAR(c.z, e.z, 0.03);
    /* Y is normalised exactly; luminance of linear sRGB is Y. */
    CHECK_NEAR(v3_luminance(c), 1.0, 2e-3);
    static const double flat_half[] = {900, 0.5, 300, 0.5}; /* unsorted pairs */
    vec3 h = rgb_of(PARAM_SPECTRUM, flat_half, 4);
    CHECK_NEAR(h.x, 0.5f * c.x, 1e-4);
    CHECK_NEAR(h.z, 0.5f * c.z, 1e-4);
    /* Narrow bands land in the right channel. */
    static const double blue[] = {440, 0, 450, 1, 460, 0};
    c = rgb_of(PARAM_SPECTRUM, blue, 6);
    CHECK(c.z > 0.0f && c.z > 3.0f * c.x && c.z > 3.0f * c.y);
    static const double red[] = {600, 0, 610, 1, 620, 0};
    c = rgb_of(PARAM_SPECTRUM, red, 6);
    CHECK(c.x > 0.0f && c.x > 3.0f * c.y && c.x > 3.0f * c.z);
    static const double green[] = {520, 0, 530, 1, 540, 0};
    c = rgb_of(PARAM_SPECTRUM, green, 6);
    CHECK(c.y > 2.0f * c.x && c.y > 2.0f * c.z);

    /* Blackbody: 6500 K is near white, normalised to a largest component of 1. */
    static const double bb6500[] = {6500};
    c = rgb_of(PARAM_BLACKBODY, bb6500, 1);
    CHECK_NEAR(v3_max_comp(c), 1.0, 1e-6);
    CHECK(fminf(c.x, fminf(c.y, c.z)) > 0.85f);
    static const double bb6500s[] = {6500, 3, 2700, 1};
    vec3 s = rgb_of(PARAM_BLACKBODY, bb6500s, 4);
    CHECK_NEAR(s.x, 3.0f * c.x, 1e-5);
    CHECK_NEAR(s.y, 3.0f * c.y, 1e-5);
    /* Warm light is red > green > blue, cold light blue-dominant. */
    static const double bb2700[] = {2700, 1};
    c = rgb_of(PARAM_BLACKBODY, bb2700, 2);
    CHECK_NEAR(c.x, 1.0, 1e-6);
    CHECK(c.y < 0.6f && c.y > 0.3f && c.z < 0.6f * c.y);
    c = params_blackbody_rgb(20000);
    CHECK_NEAR(c.z, 1.0, 1e-6);
    CHECK(c.x < 0.6f && c.x < c.y);
    c = params_blackbody_rgb(-5);
    CHECK(v3_is_black(c));

    /* A spectrum by name is not supported: a warning and the default. */
    param_list l;
    params_init(&l);
    add_str(&l, PARAM_SPECTRUM, "eta", "metal-Cu-eta");
    add_str(&l, PARAM_STRING, "s", "x");
    int w = error_warning_count();
    c = params_get_rgb(&l, "eta", v3(1, 2, 3));
    CHECK(c.x == 1.0f && c.y == 2.0f && c.z == 3.0f);
    CHECK(error_warning_count() == w + 1);
    c = params_get_rgb(&l, "s", v3(4, 5, 6));
    CHECK(c.x == 4.0f && error_warning_count() == w + 2);
    c = params_get_rgb(&l, "absent", v3(7, 8, 9));
    CHECK(c.x == 7.0f && error_warning_count() == w + 2);
    params_free(&l);
}

/* Runs params_report_unused with warnings printed to a temporary file. */
static void report_captured(const param_list *l, const char *what, char *out, size_t size)
{
    fflush(stderr);
    FILE *tmp = tmpfile();
    int saved = dup(fileno(stderr));
    dup2(fileno(tmp), fileno(stderr));
    error_set_quiet(false);
    params_report_unused(l, what);
    error_set_quiet(true);
    fflush(stderr);
    dup2(saved, fileno(stderr));
    close(saved);
    rewind(tmp);
    size_t n = fread(out, 1, size - 1, tmp);
    out[n] = '\0';
    fclose(tmp);
}

static void test_unused(void)
{
    param_list l;
    params_init(&l);
    int line0 = next_line;
    NUMS(&l, PARAM_FLOAT, "foo", 1);
    NUMS(&l, PARAM_FLOAT, "radius", 1);
    NUMS(&l, PARAM_RGB, "Kd", 1, 1, 1);
    params_get_float(&l, "radius", 0.0f);
    int w = error_warning_count();
    char out[1024], want[256];
    report_captured(&l, "Shape \"sphere\"", out, sizeof out);
    CHECK(error_warning_count() == w + 2);
    snprintf(want, sizeof want,
             "p.pbrt:%d:7: warning: unused parameter \"float foo\" in Shape \"sphere\"\n"
             "p.pbrt:%d:7: warning: unused parameter \"rgb Kd\" in Shape \"sphere\"\n",
             line0, line0 + 2);
    CHECK(strcmp(out, want) == 0);
    if (strcmp(out, want) != 0)
        fprintf(stderr, "got:\n%swant:\n%s", out, want);
    params_get_rgb(&l, "Kd", v3s(0.0f));
    params_find(&l, "foo");
    w = error_warning_count();
    params_report_unused(&l, "Shape \"sphere\"");
    CHECK(error_warning_count() == w);
    params_free(&l);
}

static void test_type_names(void)
{
    for (int t = PARAM_INTEGER; t <= PARAM_TEXTURE; t++) {
        const char *n = params_type_name((param_type)t);
        param_type back;
        CHECK(params_type_from_name(n, strlen(n), &back) && back == (param_type)t);
    }
    param_type t;
    CHECK(params_type_from_name("color", 5, &t) && t == PARAM_RGB);
    CHECK(params_type_from_name("point", 5, &t) && t == PARAM_POINT3);
    CHECK(params_type_from_name("vector", 6, &t) && t == PARAM_VECTOR3);
    CHECK(params_type_from_name("normal3", 7, &t) && t == PARAM_NORMAL);
    CHECK(!params_type_from_name("flaot", 5, &t));
    CHECK(!params_type_from_name("point22", 7, &t));
    CHECK(!params_type_from_name("poin", 4, &t));
    CHECK(strcmp(params_type_name(PARAM_FLOAT), "float") == 0);
    CHECK(strcmp(params_type_name(PARAM_RGB), "rgb") == 0);
}

int main(void)
{
    error_set_quiet(true);
    test_lookups();
    test_duplicates_and_find();
    test_copy();
    test_textures();
    test_colours();
    test_unused();
    test_type_names();
    return check_done("test_params");
}
