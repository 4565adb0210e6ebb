/* Tests of the scene parser: every directive through a recording target,
 * parameter syntax, Include, error locations, the shared scenes, and
 * truncated input. */
#include <dirent.h>
#include <fcntl.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "check.h"
#include "base/error.h"
#include "pbrt/parser.h"

/* ---- A target that records every call as a line of text ---------------- */

typedef struct rec {
    char *buf;
    size_t len, cap;
    int calls;
    int fail_at; /* the call number that returns SL_ERROR, or 0 */
    bool with_file;
} rec;

static void rec_printf(rec *r, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
static void rec_printf(rec *r, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    int n = vsnprintf(NULL, 0, fmt, ap);
    va_end(ap);
    if (r->len + (size_t)n + 1 > r->cap) {
        r->cap = (r->len + (size_t)n + 1) * 2;
        r->buf = realloc(r->buf, r->cap);
    }
    va_start(ap, fmt);
    vsnprintf(r->buf + r->len, r->cap - r->len, fmt, ap);
    va_end(ap);
    r->len += (size_t)n;
}

/* Starts a line "line:col Name" and counts the call. */
static sl_status rec_start(void *user, src_loc loc, const char *name)
{
    rec *r = user;
    r->calls++;
    if (r->with_file) {
        const char *slash = strrchr(loc.file, '/');
        rec_printf(r, "%s:", slash ? slash + 1 : loc.file);
    }
    rec_printf(r, "%d:%d %s", loc.line, loc.col, name);
    return r->fail_at && r->calls == r->fail_at ? SL_ERROR : SL_OK;
}

static void rec_nums(rec *r, const double *v, int n)
{
    for (int i = 0; i < n; i++)
        rec_printf(r, " %g", v[i]);
}

static void rec_params(rec *r, const param_list *pl)
{
    for (size_t i = 0; i < pl->count; i++) {
        const param *p = &pl->items[i];
        rec_printf(r, " %s %s=[", params_type_name(p->type), p->name);
        for (size_t k = 0; k < p->count; k++) {
            if (k)
                rec_printf(r, " ");
            if (p->strs)
                rec_printf(r, "\"%s\"", p->strs[k]);
            else if (p->type == PARAM_BOOL)
                rec_printf(r, "%s", p->nums[k] != 0.0 ? "true" : "false");
            else
                rec_printf(r, "%g", p->nums[k]);
        }
        rec_printf(r, "]");
    }
}

static sl_status rec_end(rec *r, sl_status st)
{
    rec_printf(r, "\n");
    return st;
}

#define SIMPLE_CB(fn, label)                                                                       \
    static sl_status fn(void *user, src_loc loc)                                                   \
    {                                                                                              \
        return rec_end(user, rec_start(user, loc, label));                                         \
    }
SIMPLE_CB(r_identity, "Identity")
SIMPLE_CB(r_reverse, "ReverseOrientation")
SIMPLE_CB(r_world_begin, "WorldBegin")
SIMPLE_CB(r_world_end, "WorldEnd")
SIMPLE_CB(r_attr_begin, "AttributeBegin")
SIMPLE_CB(r_attr_end, "AttributeEnd")
SIMPLE_CB(r_xf_begin, "TransformBegin")
SIMPLE_CB(r_xf_end, "TransformEnd")
SIMPLE_CB(r_obj_end, "ObjectEnd")

#define NUMS_CB(fn, label, n)                                                                      \
    static sl_status fn(void *user, src_loc loc, const double *v)                                  \
    {                                                                                              \
        sl_status st = rec_start(user, loc, label);                                                \
        rec_nums(user, v, n);                                                                      \
        return rec_end(user, st);                                                                  \
    }
NUMS_CB(r_translate, "Translate", 3)
NUMS_CB(r_scale, "Scale", 3)
NUMS_CB(r_look_at, "LookAt", 9)
NUMS_CB(r_concat, "ConcatTransform", 16)
NUMS_CB(r_transform, "Transform", 16)

#define NAME_CB(fn, label)                                                                         \
    static sl_status fn(void *user, src_loc loc, const char *name)                                 \
    {                                                                                              \
        sl_status st = rec_start(user, loc, label);                                                \
        rec_printf(user, " \"%s\"", name);                                                         \
        return rec_end(user, st);                                                                  \
    }
NAME_CB(r_coordsys, "CoordinateSystem")
NAME_CB(r_coordsysxf, "CoordSysTransform")
NAME_CB(r_active, "ActiveTransform")
NAME_CB(r_obj_begin, "ObjectBegin")
NAME_CB(r_obj_inst, "ObjectInstance")
NAME_CB(r_named_mat, "NamedMaterial")

#define ENTITY_CB(fn, label)                                                                       \
    static sl_status fn(void *user, src_loc loc, const char *type, param_list *pl)                 \
    {                                                                                              \
        sl_status st = rec_start(user, loc, label);                                                \
        rec_printf(user, " \"%s\"", type);                                                         \
        rec_params(user, pl);                                                                      \
        if (pl->loc.line != loc.line || pl->loc.col != loc.col)                                    \
            rec_printf(user, " BADLOC");                                                           \
        return rec_end(user, st);                                                                  \
    }
ENTITY_CB(r_camera, "Camera")
ENTITY_CB(r_film, "Film")
ENTITY_CB(r_sampler, "Sampler")
ENTITY_CB(r_filter, "PixelFilter")
ENTITY_CB(r_integrator, "Integrator")
ENTITY_CB(r_accel, "Accelerator")
ENTITY_CB(r_shape, "Shape")
ENTITY_CB(r_material, "Material")
ENTITY_CB(r_light, "LightSource")
ENTITY_CB(r_area, "AreaLightSource")
ENTITY_CB(r_medium, "MakeNamedMedium")
ENTITY_CB(r_make_mat, "MakeNamedMaterial")

static sl_status r_rotate(void *user, src_loc loc, double angle, const double axis[3])
{
    sl_status st = rec_start(user, loc, "Rotate");
    rec_printf(user, " %g", angle);
    rec_nums(user, axis, 3);
    return rec_end(user, st);
}

static sl_status r_times(void *user, src_loc loc, double start, double end)
{
    sl_status st = rec_start(user, loc, "TransformTimes");
    rec_printf(user, " %g %g", start, end);
    return rec_end(user, st);
}

static sl_status r_texture(void *user, src_loc loc, const char *name, const char *type,
                           const char *cls, param_list *pl)
{
    sl_status st = rec_start(user, loc, "Texture");
    rec_printf(user, " \"%s\" \"%s\" \"%s\"", name, type, cls);
    rec_params(user, pl);
    return rec_end(user, st);
}

static sl_status r_medium_if(void *user, src_loc loc, const char *inside, const char *outside)
{
    sl_status st = rec_start(user, loc, "MediumInterface");
    rec_printf(user, " \"%s\" \"%s\"", inside, outside);
    return rec_end(user, st);
}

static parser_target recording_target(rec *r)
{
    memset(r, 0, sizeof *r);
    parser_target t = {
        .user = r,
        .identity = r_identity,
        .translate = r_translate,
        .scale = r_scale,
        .rotate = r_rotate,
        .look_at = r_look_at,
        .concat_transform = r_concat,
        .transform = r_transform,
        .coordinate_system = r_coordsys,
        .coord_sys_transform = r_coordsysxf,
        .active_transform = r_active,
        .transform_times = r_times,
        .reverse_orientation = r_reverse,
        .world_begin = r_world_begin,
        .world_end = r_world_end,
        .attribute_begin = r_attr_begin,
        .attribute_end = r_attr_end,
        .transform_begin = r_xf_begin,
        .transform_end = r_xf_end,
        .object_begin = r_obj_begin,
        .object_end = r_obj_end,
        .object_instance = r_obj_inst,
        .camera = r_camera,
        .film = r_film,
        .sampler = r_sampler,
        .pixel_filter = r_filter,
        .integrator = r_integrator,
        .accelerator = r_accel,
        .shape = r_shape,
        .material = r_material,
        .light_source = r_light,
        .area_light_source = r_area,
        .make_named_medium = r_medium,
        .make_named_material = r_make_mat,
        .named_material = r_named_mat,
        .texture = r_texture,
        .medium_interface = r_medium_if,
    };
    return t;
}

static void check_log(const rec *r, const char *want)
{
    const char *got = r->buf ? r->buf : "";
    if (strcmp(got, want) != 0) {
        CHECK(!"log differs");
        /* Show the first differing line. */
        const char *g = got, *w = want;
        while (*g && *g == *w)
            g++, w++;
        while (g > got && g[-1] != '\n')
            g--;
        while (w > want && w[-1] != '\n')
            w--;
        fprintf(stderr, "got:  %.*s\nwant: %.*s\n", (int)strcspn(g, "\n"), g, (int)strcspn(w, "\n"),
                w);
    } else {
        CHECK(1);
    }
}

/* ---- Every directive --------------------------------------------------- */

static const char *const full_scene =
    "# every directive\n"
    "Option \"bool disablepixeljitter\" true\n"
    "LookAt 0 0 5  0 0 0\n"
    "       0 1 0\n"
    "Camera \"perspective\" \"float fov\" 45\n"
    "Film \"image\" \"integer xresolution\" [ 64 ] \"integer yresolution\" 32\n"
    "\t\"string filename\" \"out.exr\"\n"
    "Sampler \"halton\" \"integer pixelsamples\" [4]\n"
    "PixelFilter \"box\"\n"
    "Integrator \"path\" \"integer maxdepth\" [5] # a comment\n"
    "Accelerator \"bvh\"\n"
    "TransformTimes 0 1\n"
    "ActiveTransform EndTime\n"
    "Translate 1 2 3\n"
    "ActiveTransform All\n"
    "ActiveTransform StartTime\n"
    "WorldBegin\n"
    "Identity\n"
    "Scale [2 2 2]\n"
    "Rotate 90 0 0 1\n"
    "ConcatTransform [1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1]\n"
    "Transform 1 0 0 0 0 1 0 0 0 0 1 0 5 6 7 1\n"
    "CoordinateSystem \"mine\"\n"
    "CoordSysTransform \"camera\"\n"
    "ReverseOrientation\n"
    "AttributeBegin\n"
    "  TransformBegin\n"
    "  TransformEnd\n"
    "AttributeEnd\n"
    "MakeNamedMedium \"fog\" \"string type\" \"homogeneous\" \"rgb sigma_a\" [0.1 0.2 0.3]\n"
    "MediumInterface \"fog\"\n"
    "MediumInterface \"\" \"fog\"\n"
    "Texture \"checks\" \"spectrum\" \"checkerboard\" \"float uscale\" [4] \"color tex1\" [1 1 1]\n"
    "MakeNamedMaterial \"red\" \"string type\" \"matte\" \"texture Kd\" \"checks\"\n"
    "NamedMaterial \"red\"\n"
    "Material \"plastic\" \"color Ks\" [.3 .3 .3] \"bool remaproughness\" \"false\"\n"
    "  \"bool b2\" [true] \"bool b3\" false \"bool b4\" [\"true\" false]\n"
    "LightSource \"point\" \"point from\" [0 1 0] \"blackbody I\" [6500 1]\n"
    "AreaLightSource \"diffuse\" \"spectrum L\" [400 1 700 1]\n"
    "ObjectBegin \"thing\"\n"
    "  Shape \"sphere\" \"float radius\" -0.5\n"
    "ObjectEnd\n"
    "ObjectInstance \"thing\"\n"
    "Shape \"trianglemesh\" \"point3 P\" [0 0 0 1 0 0 0 1 0] \"integer indices\" [0 1 2]\n"
    "  \"normal N\" [0 0 1 0 0 1 0 0 1] \"vector2 v\" [1 2] \"point2 uv\" [0 0 1 0 0 1]\n"
    "  \"xyz c\" [0.9 1 1.1] \"spectrum eta\" \"metal-Cu-eta\" \"vector3 dir\" [1 0 0]\n"
    "  \"normal3 n3\" [0 1 0] \"point p1\" [1 1 1] \"vector w\" [2 2 2]"
    " \"string names\" [\"a\" \"b\"]\n"
    "  \"float radius\" 1 \"float radius\" 2\n"
    "WorldEnd\n";

static const char *const full_log =
    "3:1 LookAt 0 0 5 0 0 0 0 1 0\n"
    "5:1 Camera \"perspective\" float fov=[45]\n"
    "6:1 Film \"image\" integer xresolution=[64] integer yresolution=[32]"
    " string filename=[\"out.exr\"]\n"
    "8:1 Sampler \"halton\" integer pixelsamples=[4]\n"
    "9:1 PixelFilter \"box\"\n"
    "10:1 Integrator \"path\" integer maxdepth=[5]\n"
    "11:1 Accelerator \"bvh\"\n"
    "12:1 TransformTimes 0 1\n"
    "13:1 ActiveTransform \"EndTime\"\n"
    "14:1 Translate 1 2 3\n"
    "15:1 ActiveTransform \"All\"\n"
    "16:1 ActiveTransform \"StartTime\"\n"
    "17:1 WorldBegin\n"
    "18:1 Identity\n"
    "19:1 Scale 2 2 2\n"
    "20:1 Rotate 90 0 0 1\n"
    "21:1 ConcatTransform 1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1\n"
    "22:1 Transform 1 0 0 0 0 1 0 0 0 0 1 0 5 6 7 1\n"
    "23:1 CoordinateSystem \"mine\"\n"
    "24:1 CoordSysTransform \"camera\"\n"
    "25:1 ReverseOrientation\n"
    "26:1 AttributeBegin\n"
    "27:3 TransformBegin\n"
    "28:3 TransformEnd\n"
    "29:1 AttributeEnd\n"
    "30:1 MakeNamedMedium \"fog\" string type=[\"homogeneous\"] rgb sigma_a=[0.1 0.2 0.3]\n"
    "31:1 MediumInterface \"fog\" \"fog\"\n"
    "32:1 MediumInterface \"\" \"fog\"\n"
    "33:1 Texture \"checks\" \"spectrum\" \"checkerboard\" float uscale=[4] rgb tex1=[1 1 1]\n"
    "34:1 MakeNamedMaterial \"red\" string type=[\"matte\"] texture Kd=[\"checks\"]\n"
    "35:1 NamedMaterial \"red\"\n"
    "36:1 Material \"plastic\" rgb Ks=[0.3 0.3 0.3] bool remaproughness=[false]"
    " bool b2=[true] bool b3=[false] bool b4=[true false]\n"
    "38:1 LightSource \"point\" point3 from=[0 1 0] blackbody I=[6500 1]\n"
    "39:1 AreaLightSource \"diffuse\" spectrum L=[400 1 700 1]\n"
    "40:1 ObjectBegin \"thing\"\n"
    "41:3 Shape \"sphere\" float radius=[-0.5]\n"
    "42:1 ObjectEnd\n"
    "43:1 ObjectInstance \"thing\"\n"
    "44:1 Shape \"trianglemesh\" point3 P=[0 0 0 1 0 0 0 1 0] integer indices=[0 1 2]"
    " normal N=[0 0 1 0 0 1 0 0 1] vector2 v=[1 2] point2 uv=[0 0 1 0 0 1]"
    " xyz c=[0.9 1 1.1] spectrum eta=[\"metal-Cu-eta\"] vector3 dir=[1 0 0]"
    " normal n3=[0 1 0] point3 p1=[1 1 1] vector3 w=[2 2 2] string names=[\"a\" \"b\"]"
    " float radius=[2]\n"
    "49:1 WorldEnd\n";

static void test_every_directive(void)
{
    rec r;
    parser_target t = recording_target(&r);
    int w = error_warning_count();
    CHECK(parser_parse_string("full.pbrt", full_scene, &t) == SL_OK);
    check_log(&r, full_log);
    /* Option is ignored with a warning; the duplicate radius warns too. */
    CHECK(error_warning_count() == w + 2);
    free(r.buf);

    /* A NULL callback accepts and ignores its directive. */
    parser_target none = {0};
    CHECK(parser_parse_string("full.pbrt", full_scene, &none) == SL_OK);

    /* A callback's error stops parsing at once. */
    t = recording_target(&r);
    r.fail_at = 5;
    int e = error_error_count();
    CHECK(parser_parse_string("full.pbrt", full_scene, &t) == SL_ERROR);
    CHECK(r.calls == 5);
    CHECK(error_error_count() == e); /* the callee reports, the parser adds nothing */
    free(r.buf);
}

/* Parameters given with unusual but legal layouts. */
static void test_param_syntax(void)
{
    rec r;
    parser_target t = recording_target(&r);
    const char *text = "Shape \"sphere\"\"float radius\"[2]\"string s\"[\"x\"]\n"
                       "Shape \"s\" \"bool a\" [ \"false\" ] \"bool b\" \"true\" \"float  f\" [ ]\n"
                       "Shape \"s\" \" integer  n \" 3\n"
                       "Transform [1 0 0 0\n 0 1 0 0\n 0 0 1 0\n 0 0 0 1]\n"
                       "TransformTimes [0.25 0.75]\n"
                       "LookAt [0 0 0 0 0 1 0 1 0]\n"
                       "Rotate [45 1 0 0]\n"
                       "Translate [+1 -1 .5]";
    int w = error_warning_count();
    CHECK(parser_parse_string("syn.pbrt", text, &t) == SL_OK);
    check_log(&r, "1:1 Shape \"sphere\" float radius=[2] string s=[\"x\"]\n"
                  "2:1 Shape \"s\" bool a=[false] bool b=[true]\n"
                  "3:1 Shape \"s\" integer n=[3]\n"
                  "4:1 Transform 1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1\n"
                  "8:1 TransformTimes 0.25 0.75\n"
                  "9:1 LookAt 0 0 0 0 0 1 0 1 0\n"
                  "10:1 Rotate 45 1 0 0\n"
                  "11:1 Translate 1 -1 0.5\n");
    CHECK(error_warning_count() == w + 1); /* the empty "float f" */
    free(r.buf);
}

/* A callback that checks the parameter locations. */
static int loc_ok;
static sl_status check_param_locs(void *user, src_loc loc, const char *type, param_list *pl)
{
    loc_ok = pl->count == 2 && pl->items[0].loc.line == 1 && pl->items[0].loc.col == 16 &&
             pl->items[1].loc.line == 2 && pl->items[1].loc.col == 3 &&
             strcmp(pl->items[0].loc.file, "locs.pbrt") == 0;
    return SL_OK;
}

static void test_param_locations(void)
{
    parser_target t = {0};
    t.shape = check_param_locs;
    loc_ok = 0;
    const char *text = "Shape \"sphere\" \"float radius\" 1\n\t\t\"rgb c\" [1 2 3]";
    CHECK(parser_parse_string("locs.pbrt", text, &t) == SL_OK);
    CHECK(loc_ok);
}

/* ---- Errors -------------------------------------------------------------- */

static char captured[8192];

/* Parses text (or the file at path when text is NULL) with stderr captured. */
static sl_status parse_captured(const char *name, const char *text, const parser_target *t)
{
    fflush(stderr);
    FILE *tmp = tmpfile();
    int saved = dup(fileno(stderr));
    dup2(fileno(tmp), fileno(stderr));
    sl_status st = text ? parser_parse_string(name, text, t) : parser_parse_file(name, t);
    fflush(stderr);
    dup2(saved, fileno(stderr));
    close(saved);
    rewind(tmp);
    size_t n = fread(captured, 1, sizeof captured - 1, tmp);
    captured[n] = '\0';
    fclose(tmp);
    return st;
}

static void expect_error(const char *text, const char *msg)
{
    rec r;
    parser_target t = recording_target(&r);
    int e = error_error_count();
    CHECK(parse_captured("bad.pbrt", text, &t) == SL_ERROR);
    CHECK(error_error_count() == e + 1); /* reported exactly once */
    if (strncmp(captured, msg, strlen(msg)) != 0) {
        CHECK(!"error message");
        fprintf(stderr, "input: %s\nwant: %s\ngot:  %s", text, msg, captured);
    }
    free(r.buf);
}

static void test_errors(void)
{
    expect_error("Shape \"sphere\" \"float radius\" [ 1",
                 "bad.pbrt:1:31: error: unterminated '[' for parameter \"float radius\"");
    expect_error("WorldBegin\nFoo 1", "bad.pbrt:2:1: error: unknown directive \"Foo\"");
    expect_error("Translate 1 2\nShape \"sphere\"",
                 "bad.pbrt:2:1: error: Translate needs 3 numbers, got \"Shape\"");
    expect_error("Rotate 1 2 3", "bad.pbrt:1:13: error: Rotate needs 4 numbers, got end of file");
    expect_error("Scale [1 2 3 4]", "bad.pbrt:1:14: error: Scale needs 3 numbers, expected ']'");
    expect_error("LookAt [1 2 3", "bad.pbrt:1:8: error: unterminated '[' for LookAt");
    expect_error("Shape \"sphere\" \"float radius\"",
                 "bad.pbrt:1:16: error: missing value for parameter \"float radius\"");
    expect_error("Shape \"sphere\" \"float radius\"\nWorldEnd",
                 "bad.pbrt:1:16: error: missing value for parameter \"float radius\"");
    expect_error("Material \"matte\"\n  \"rgb Kd\" [1 2]",
                 "bad.pbrt:2:3: error: parameter \"rgb Kd\" needs a multiple of 3 values, got 2");
    expect_error("Shape \"m\" \"point P\" [1 2 3 4]",
                 "bad.pbrt:1:11: error: parameter \"point P\" needs a multiple of 3 values");
    expect_error("Shape \"m\" \"point2 uv\" [1 2 3]",
                 "bad.pbrt:1:11: error: parameter \"point2 uv\" needs a multiple of 2 values");
    expect_error("Shape \"m\" \"spectrum s\" [400 1 500]",
                 "bad.pbrt:1:11: error: parameter \"spectrum s\" needs a multiple of 2 values");
    expect_error("Shape \"m\" \"blackbody s\" [6500 1 2]",
                 "bad.pbrt:1:11: error: parameter \"blackbody s\" needs one temperature");
    expect_error("Shape \"m\" \"spectrum s\" [\"a\" \"b\"]",
                 "bad.pbrt:1:29: error: parameter \"spectrum s\": a spectrum is one file");
    expect_error("Shape \"m\" \"spectrum s\" [400 \"b\"]",
                 "bad.pbrt:1:29: error: expected a number for parameter \"spectrum s\"");
    expect_error("Shape \"sphere\" \"flaot radius\" 1",
                 "bad.pbrt:1:16: error: unknown parameter type \"flaot\" in \"flaot radius\"");
    expect_error("Shape \"sphere\" \"floatradius\" 1",
                 "bad.pbrt:1:16: error: malformed parameter declaration \"floatradius\"");
    expect_error("Shape \"sphere\" \"float radius r\" 1",
                 "bad.pbrt:1:16: error: malformed parameter declaration");
    expect_error("Shape \"sphere\" \"float radius\" \"big\"",
                 "bad.pbrt:1:31: error: expected a number for parameter \"float radius\", got "
                 "string \"big\"");
    expect_error("Shape \"s\" \"string f\" [\"a\" 2]",
                 "bad.pbrt:1:27: error: expected a string for parameter \"string f\", "
                 "got number 2");
    expect_error("Shape \"s\" \"texture Kd\" 1",
                 "bad.pbrt:1:24: error: expected a string for parameter \"texture Kd\"");
    expect_error("Shape \"s\" \"bool b\" \"maybe\"",
                 "bad.pbrt:1:20: error: expected true or false for parameter \"bool b\"");
    expect_error("Shape \"s\" \"bool b\" 1",
                 "bad.pbrt:1:20: error: expected true or false for parameter \"bool b\", "
                 "got number 1");
    expect_error("Shape \"s\" \"float f\" true",
                 "bad.pbrt:1:21: error: expected a number for parameter \"float f\", got \"true\"");
    expect_error("Shape \"s\" \"integer n\" [1 1.5]",
                 "bad.pbrt:1:26: error: parameter \"integer n\" needs integers, got 1.5");
    expect_error("Shape 3", "bad.pbrt:1:7: error: expected a string (the shape type) after Shape");
    expect_error("Texture \"a\" \"float\"",
                 "bad.pbrt:1:20: error: expected a string (the texture class) after Texture, got "
                 "end of file");
    expect_error("WorldBegin\n  Shape \"trianglemesh\" \"integer indices\" [0 1 2\nAttributeEnd",
                 "bad.pbrt:3:1: error: expected a value or ']' for parameter \"integer indices\" "
                 "('[' at 2:42), got \"AttributeEnd\"");
    expect_error("Shape \"s\" \"float r\" [1 [ 2]",
                 "bad.pbrt:1:24: error: expected a value or ']' for parameter \"float r\"");
    expect_error("Shape \"s\" \"float r\" ] 2", "bad.pbrt:1:11: error: missing value");
    expect_error("WorldBegin ]", "bad.pbrt:1:12: error: expected a directive, got ']'");
    expect_error("WorldBegin\n  2", "bad.pbrt:2:3: error: expected a directive, got number 2");
    expect_error("\"Shape\"", "bad.pbrt:1:1: error: expected a directive, got string \"Shape\"");
    expect_error("ActiveTransform Sometimes",
                 "bad.pbrt:1:17: error: ActiveTransform needs StartTime, EndTime or All");
    expect_error("NamedMaterial red", "bad.pbrt:1:15: error: expected a string (the material");
    expect_error("MediumInterface", "bad.pbrt:1:16: error: expected a string (the inside medium)");
    expect_error("Option \"bool x\"", "bad.pbrt:1:8: error: missing value");
    expect_error("Include 3", "bad.pbrt:1:9: error: expected a string (the file name)");
    expect_error("Transform [1 2 3]", "bad.pbrt:1:17: error: Transform needs 16 numbers");
    /* Lexical errors come through the parser too. */
    expect_error("Shape \"s\" \"float r\" [1 2x]", "bad.pbrt:1:24: error: invalid number \"2x\"");
    expect_error("Shape \"s", "bad.pbrt:1:7: error: unterminated string");
}

/* ---- Include ------------------------------------------------------------- */

static void write_file(const char *dir, const char *name, const char *text)
{
    char path[1024];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    FILE *f = fopen(path, "w");
    CHECK(f != NULL);
    if (!f)
        return;
    fputs(text, f);
    fclose(f);
}

static void test_include(void)
{
    char dir[] = "/tmp/sl_parser_XXXXXX";
    if (!mkdtemp(dir)) {
        CHECK(!"mkdtemp");
        return;
    }
    char path[2048], sub[512];
    snprintf(sub, sizeof sub, "%s/sub", dir);
    CHECK(mkdir(sub, 0700) == 0);
    write_file(dir, "main.pbrt",
               "WorldBegin\n  Include \"sub/a.pbrt\"\n  Import \"sub/b.pbrt\"\nWorldEnd\n");
    /* a.pbrt includes b.pbrt relative to its own directory. */
    write_file(dir, "sub/a.pbrt", "AttributeBegin\n Include \"b.pbrt\"\nAttributeEnd\n");
    write_file(dir, "sub/b.pbrt", "\tShape \"sphere\"\n");

    rec r;
    parser_target t = recording_target(&r);
    r.with_file = true;
    snprintf(path, sizeof path, "%s/main.pbrt", dir);
    CHECK(parser_parse_file(path, &t) == SL_OK);
    check_log(&r, "main.pbrt:1:1 WorldBegin\n"
                  "a.pbrt:1:1 AttributeBegin\n"
                  "b.pbrt:1:2 Shape \"sphere\"\n"
                  "a.pbrt:3:1 AttributeEnd\n"
                  "b.pbrt:1:2 Shape \"sphere\"\n"
                  "main.pbrt:4:1 WorldEnd\n");
    free(r.buf);

    /* Text in memory includes relative to the current directory. */
    char cwd[1024];
    CHECK(getcwd(cwd, sizeof cwd) != NULL);
    CHECK(chdir(dir) == 0);
    t = recording_target(&r);
    CHECK(parser_parse_string("mem", "Include \"sub/b.pbrt\"", &t) == SL_OK);
    check_log(&r, "1:2 Shape \"sphere\"\n");
    free(r.buf);
    /* A relative top-level file name keeps its directory for includes. */
    write_file(dir, "sub/c.pbrt", "Include \"b.pbrt\"\n");
    t = recording_target(&r);
    r.with_file = true;
    CHECK(parser_parse_file("sub/c.pbrt", &t) == SL_OK);
    check_log(&r, "b.pbrt:1:2 Shape \"sphere\"\n");
    free(r.buf);
    CHECK(chdir(cwd) == 0);

    /* A missing file is an error at the Include. */
    write_file(dir, "missing.pbrt", "WorldBegin\n\n   Include \"nothere.pbrt\"\n");
    snprintf(path, sizeof path, "%s/missing.pbrt", dir);
    t = recording_target(&r);
    CHECK(parse_captured(path, NULL, &t) == SL_ERROR);
    char want[4200];
    snprintf(want, sizeof want, "%s:3:4: error: cannot read '%s/nothere.pbrt'", path, dir);
    CHECK(strncmp(captured, want, strlen(want)) == 0);
    if (strncmp(captured, want, strlen(want)) != 0)
        fprintf(stderr, "want: %s\ngot:  %s", want, captured);
    free(r.buf);

    /* A missing top-level file. */
    t = recording_target(&r);
    snprintf(path, sizeof path, "%s/none.pbrt", dir);
    CHECK(parse_captured(path, NULL, &t) == SL_ERROR && strstr(captured, "cannot read"));
    free(r.buf);

    /* Cycles: a file including itself, and two including each other. */
    write_file(dir, "self.pbrt", "Shape \"a\"\nInclude \"self.pbrt\"\n");
    snprintf(path, sizeof path, "%s/self.pbrt", dir);
    t = recording_target(&r);
    CHECK(parse_captured(path, NULL, &t) == SL_ERROR && strstr(captured, "include cycle"));
    CHECK(strstr(captured, "self.pbrt:2:1: error:") != NULL);
    CHECK(r.calls == 1);
    free(r.buf);
    write_file(dir, "c1.pbrt", "Include \"sub/../c2.pbrt\"\n");
    write_file(dir, "c2.pbrt", "Include \"c1.pbrt\"\n");
    snprintf(path, sizeof path, "%s/c1.pbrt", dir);
    t = recording_target(&r);
    CHECK(parse_captured(path, NULL, &t) == SL_ERROR && strstr(captured, "include cycle"));
    free(r.buf);

    /* Depth: a chain of distinct files; 64 levels of Include are fine, 65 not. */
    for (int i = 0; i <= 70; i++) {
        char name[32], text[64];
        snprintf(name, sizeof name, "d%d.pbrt", i);
        snprintf(text, sizeof text, "Include \"d%d.pbrt\"\n", i + 1);
        write_file(dir, name, text);
    }
    write_file(dir, "d71.pbrt", "Shape \"deep\"\n");
    t = recording_target(&r);
    snprintf(path, sizeof path, "%s/d7.pbrt", dir); /* 64 includes down to d71 */
    CHECK(parse_captured(path, NULL, &t) == SL_OK && r.calls == 1);
    free(r.buf);
    t = recording_target(&r);
    snprintf(path, sizeof path, "%s/d6.pbrt", dir);
    CHECK(parse_captured(path, NULL, &t) == SL_ERROR && strstr(captured, "deeper than 64"));
    CHECK(r.calls == 0);
    free(r.buf);

    /* Clean up the temporary directory. */
    DIR *d = opendir(sub);
    struct dirent *de;
    while (d && (de = readdir(d)))
        if (de->d_name[0] != '.') {
            snprintf(path, sizeof path, "%s/%s", sub, de->d_name);
            unlink(path);
        }
    if (d)
        closedir(d);
    rmdir(sub);
    d = opendir(dir);
    while (d && (de = readdir(d)))
        if (de->d_name[0] != '.') {
            snprintf(path, sizeof path, "%s/%s", dir, de->d_name);
            unlink(path);
        }
    if (d)
        closedir(d);
    CHECK(rmdir(dir) == 0);
}

/* ---- Large input --------------------------------------------------------- */

static size_t big_count;
static double big_sum;
static sl_status big_shape(void *user, src_loc loc, const char *type, param_list *pl)
{
    param *p = params_find(pl, "P");
    big_count = p ? p->count : 0;
    big_sum = 0;
    for (size_t i = 0; p && i < p->count; i++)
        big_sum += p->nums[i];
    return SL_OK;
}

static void test_large(void)
{
    const size_t n = 300000; /* a multiple of 3 */
    char *text = malloc(n * 8 + 64);
    size_t len = (size_t)sprintf(text, "Shape \"trianglemesh\" \"point P\" [");
    for (size_t i = 0; i < n; i++)
        len += (size_t)sprintf(text + len, " %zu", i % 10);
    strcpy(text + len, " ]\n");
    parser_target t = {0};
    t.shape = big_shape;
    clock_t c0 = clock();
    CHECK(parser_parse_string("big.pbrt", text, &t) == SL_OK);
    double secs = (double)(clock() - c0) / CLOCKS_PER_SEC;
    CHECK(big_count == n);
    CHECK(big_sum == 4.5 * (double)n);
    /* Linear time: a quadratic parser would take minutes here. */
    CHECK(secs < 5.0);
    free(text);
}

/* ---- Shared scenes and robustness -------------------------------------- */

static int counted;
static sl_status count_simple(void *user, src_loc loc)
{
    counted++;
    return SL_OK;
}
static sl_status count_entity(void *user, src_loc loc, const char *type, param_list *pl)
{
    counted++;
    return SL_OK;
}

static parser_target counting_target(void)
{
    parser_target c = {0};
    c.world_begin = count_simple;
    c.world_end = count_simple;
    c.attribute_begin = count_simple;
    c.attribute_end = count_simple;
    c.camera = count_entity;
    c.film = count_entity;
    c.sampler = count_entity;
    c.pixel_filter = count_entity;
    c.integrator = count_entity;
    c.accelerator = count_entity;
    c.shape = count_entity;
    c.material = count_entity;
    c.light_source = count_entity;
    c.area_light_source = count_entity;
    c.make_named_medium = count_entity;
    c.make_named_material = count_entity;
    return c;
}

static int parse_scenes_in(const char *dir, int *files)
{
    DIR *d = opendir(dir);
    if (!d)
        return 0;
    int failures = 0;
    struct dirent *de;
    char path[2048];
    while ((de = readdir(d))) {
        if (de->d_name[0] == '.')
            continue;
        snprintf(path, sizeof path, "%s/%s", dir, de->d_name);
        struct stat st;
        if (stat(path, &st) != 0)
            continue;
        if (S_ISDIR(st.st_mode)) {
            failures += parse_scenes_in(path, files);
            continue;
        }
        size_t l = strlen(de->d_name);
        if (l < 5 || strcmp(de->d_name + l - 5, ".pbrt") != 0)
            continue;
        parser_target t = counting_target();
        counted = 0;
        sl_status s = parser_parse_file(path, &t);
        CHECK(s == SL_OK);
        CHECK(counted > 0);
        if (s != SL_OK)
            failures++;
        (*files)++;
    }
    closedir(d);
    return failures;
}

static void test_shared_scenes(void)
{
    const char *shared = getenv("SL_SHARED_DIR");
    char dir[1024];
    snprintf(dir, sizeof dir, "%s/scenes", shared && *shared ? shared : "/work/shared");
    struct stat st;
    if (stat(dir, &st) != 0 || !S_ISDIR(st.st_mode)) {
        printf("test_parser: %s absent, shared scenes skipped\n", dir);
        return;
    }
    int files = 0;
    parse_scenes_in(dir, &files);
    printf("test_parser: parsed %d shared scene files\n", files);
    CHECK(files > 0);
}

static void test_truncation(void)
{
    size_t n = strlen(full_scene);
    char *prefix = malloc(n + 1);
    fflush(stderr);
    int saved = dup(fileno(stderr));
    int devnull = open("/dev/null", O_WRONLY);
    dup2(devnull, fileno(stderr));
    int ok = 0, failed = 0;
    for (size_t len = 0; len <= n; len++) {
        memcpy(prefix, full_scene, len);
        prefix[len] = '\0';
        rec r;
        parser_target t = recording_target(&r);
        if (parser_parse_string("cut.pbrt", prefix, &t) == SL_OK)
            ok++;
        else
            failed++;
        free(r.buf);
    }
    /* Single-byte damage anywhere: quotes, brackets, comments, escapes. */
    static const char damage[] = "\"[]#\\x\n";
    int mutated = 0;
    for (size_t pos = 0; pos < n; pos++)
        for (const char *c = damage; *c; c++) {
            memcpy(prefix, full_scene, n + 1);
            prefix[pos] = *c;
            rec r;
            parser_target t = recording_target(&r);
            parser_parse_string("mut.pbrt", prefix, &t);
            free(r.buf);
            mutated++;
        }
    fflush(stderr);
    dup2(saved, fileno(stderr));
    close(saved);
    close(devnull);
    free(prefix);
    /* Both outcomes occur; the whole scene and cuts at line ends parse. */
    CHECK(ok > 10 && failed > 10);
    CHECK(ok + failed == (int)n + 1);
    CHECK(mutated == (int)n * 7);
}

int main(void)
{
    error_set_quiet(true);
    test_every_directive();
    test_param_syntax();
    test_param_locations();
    test_errors();
    test_include();
    test_large();
    test_shared_scenes();
    test_truncation();
    return check_done("test_parser");
}
