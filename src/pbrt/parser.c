#include "pbrt/parser.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "base/fileio.h"
#include "pbrt/lexer.h"

#define MAX_INCLUDE_DEPTH 64
/* A file may be included many times (that is no cycle), so a few files that
 * each include the next twice would make the work grow as 2^depth: all the
 * files read for one scene together are bounded like one file is. */
#define MAX_INCLUDES 100000
#define MAX_TOTAL_BYTES LEXER_MAX_BYTES

/* What all the files of one scene may still use. */
typedef struct parse_budget {
    long includes;
    size_t bytes;
} parse_budget;

/* The files being parsed, innermost first, to detect Include cycles. */
typedef struct open_file {
    const char *real; /* realpath, or NULL for text in memory */
    const struct open_file *up;
    parse_budget *budget;
} open_file;

/* The state of parsing one file. */
typedef struct pfile {
    const parser_target *t;
    lexer lx;
    token ahead;
    bool has_ahead;
    const char *path; /* this file, against which Include names resolve; NULL for a string */
    int depth;
    const open_file *chain;
} pfile;

static sl_status next(pfile *f, token *t)
{
    if (f->has_ahead) {
        *t = f->ahead;
        f->has_ahead = false;
        return SL_OK;
    }
    return lexer_next(&f->lx, t);
}

static sl_status peek(pfile *f, token *t)
{
    if (!f->has_ahead) {
        if (lexer_next(&f->lx, &f->ahead) != SL_OK)
            return SL_ERROR;
        f->has_ahead = true;
    }
    *t = f->ahead;
    return SL_OK;
}

#define DESC(tok) lexer_describe(&(tok), desc, sizeof desc)

/* ---- Directive arguments ----------------------------------------------- */

/* `n` numbers, bracketed or not. */
static sl_status read_numbers(pfile *f, const char *dname, size_t n, double *out)
{
    token t, open;
    char desc[96];
    if (peek(f, &open) != SL_OK)
        return SL_ERROR;
    bool bracket = open.kind == TOK_LBRACKET;
    if (bracket)
        next(f, &open);
    for (size_t i = 0; i < n; i++) {
        if (next(f, &t) != SL_OK)
            return SL_ERROR;
        if (t.kind != TOK_NUMBER) {
            if (bracket && t.kind == TOK_EOF)
                return error_at(open.loc, "unterminated '[' for %s", dname);
            return error_at(t.loc, "%s needs %zu numbers, got %s after %zu", dname, n, DESC(t), i);
        }
        out[i] = t.num;
    }
    if (bracket) {
        if (next(f, &t) != SL_OK)
            return SL_ERROR;
        if (t.kind == TOK_EOF)
            return error_at(open.loc, "unterminated '[' for %s", dname);
        if (t.kind != TOK_RBRACKET)
            return error_at(t.loc, "%s needs %zu numbers, expected ']', got %s", dname, n, DESC(t));
    }
    return SL_OK;
}

static sl_status read_string(pfile *f, const char *dname, const char *what, token *t)
{
    char desc[96];
    if (next(f, t) != SL_OK)
        return SL_ERROR;
    if (t->kind != TOK_STRING)
        return error_at(t->loc, "expected a string (%s) after %s, got %s", what, dname, DESC(*t));
    return SL_OK;
}

/* ---- Parameter lists ----------------------------------------------------- */

/* Growing value arrays of one parameter. */
typedef struct values {
    double *nums;
    char **strs;
    size_t n, cap;
} values;

static void values_free(values *v)
{
    if (v->strs)
        for (size_t i = 0; i < v->n; i++)
            free(v->strs[i]);
    free(v->strs);
    free(v->nums);
    memset(v, 0, sizeof *v);
}

static bool values_grow(values *v, bool strings)
{
    if (v->n < v->cap)
        return true;
    size_t cap = v->cap ? 2 * v->cap : 16;
    if (strings) {
        char **g = realloc(v->strs, cap * sizeof *g);
        if (!g)
            return false;
        v->strs = g;
    } else {
        double *g = realloc(v->nums, cap * sizeof *g);
        if (!g)
            return false;
        v->nums = g;
    }
    v->cap = cap;
    return true;
}

/* Adds one value token to v, checking it against the declared type. */
static sl_status add_value(param_type type, const char *decl, const token *t, values *v)
{
    char desc[96];
    bool want_string = type == PARAM_STRING || type == PARAM_TEXTURE;
    if (type == PARAM_SPECTRUM) {
        /* Either (lambda, value) pairs or a single file or spectrum name. */
        if (t->kind == TOK_STRING && v->n == 0 && !v->strs) {
            want_string = true;
        } else if (v->strs) {
            return error_at(t->loc,
                            "parameter \"%s\": a spectrum is one file or spectrum name or "
                            "(lambda, value) pairs, got a second value %s",
                            decl, DESC(*t));
        }
    }
    if (type == PARAM_BOOL) {
        bool val;
        if ((t->kind == TOK_STRING && strcmp(t->text, "true") == 0) || lexer_token_is(t, "true"))
            val = true;
        else if ((t->kind == TOK_STRING && strcmp(t->text, "false") == 0) ||
                 lexer_token_is(t, "false"))
            val = false;
        else
            return error_at(t->loc, "expected true or false for parameter \"%s\", got %s", decl,
                            DESC(*t));
        if (!values_grow(v, false))
            return error_at(t->loc, "out of memory");
        v->nums[v->n++] = val ? 1.0 : 0.0;
        return SL_OK;
    }
    if (want_string) {
        if (t->kind != TOK_STRING)
            return error_at(t->loc, "expected a string for parameter \"%s\", got %s", decl,
                            DESC(*t));
        if (!values_grow(v, true))
            return error_at(t->loc, "out of memory");
        char *s = strdup(t->text);
        if (!s)
            return error_at(t->loc, "out of memory");
        v->strs[v->n++] = s;
        return SL_OK;
    }
    if (t->kind != TOK_NUMBER)
        return error_at(t->loc, "expected a number for parameter \"%s\", got %s", decl, DESC(*t));
    if (type == PARAM_INTEGER && (t->num != floor(t->num) || fabs(t->num) > 2147483647.0))
        return error_at(t->loc, "parameter \"%s\" needs integers, got %.*s", decl, (int)t->len,
                        t->text);
    if (!values_grow(v, false))
        return error_at(t->loc, "out of memory");
    v->nums[v->n++] = t->num;
    return SL_OK;
}

static bool is_value_token(const token *t)
{
    return t->kind == TOK_NUMBER || t->kind == TOK_STRING || lexer_token_is(t, "true") ||
           lexer_token_is(t, "false");
}

/* Splits "type name" into its two words. */
static sl_status parse_decl(const token *t, param_type *type, const char **name, size_t *nlen)
{
    const char *s = t->text, *w1, *w2;
    size_t l1, l2;
    while (*s == ' ' || *s == '\t')
        s++;
    w1 = s;
    while (*s && *s != ' ' && *s != '\t')
        s++;
    l1 = (size_t)(s - w1);
    while (*s == ' ' || *s == '\t')
        s++;
    w2 = s;
    while (*s && *s != ' ' && *s != '\t')
        s++;
    l2 = (size_t)(s - w2);
    while (*s == ' ' || *s == '\t')
        s++;
    if (l1 == 0 || l2 == 0 || *s)
        return error_at(t->loc, "malformed parameter declaration \"%s\" (expected \"type name\")",
                        t->text);
    if (!params_type_from_name(w1, l1, type))
        return error_at(t->loc, "unknown parameter type \"%.*s\" in \"%s\"", (int)l1, w1, t->text);
    *name = w2;
    *nlen = l2;
    return SL_OK;
}

/* Values needed in multiples of: */
static size_t value_multiple(param_type t)
{
    switch (t) {
    case PARAM_POINT2:
    case PARAM_VECTOR2:
        return 2;
    case PARAM_POINT3:
    case PARAM_VECTOR3:
    case PARAM_NORMAL:
    case PARAM_RGB:
    case PARAM_XYZ:
        return 3;
    default:
        return 1;
    }
}

/* One `"type name" value(s)` entry; decl is the already read declaration. */
static sl_status parse_param(pfile *f, const token *decl, param_list *list)
{
    param_type type = PARAM_FLOAT;
    const char *wname = NULL;
    size_t nlen = 0;
    if (parse_decl(decl, &type, &wname, &nlen) != SL_OK)
        return SL_ERROR;
    const char *dtext = decl->text;
    values v = {0};
    token t;
    char desc[96];
    if (peek(f, &t) != SL_OK)
        return SL_ERROR;
    if (t.kind == TOK_LBRACKET) {
        token open = t;
        next(f, &t);
        for (;;) {
            if (next(f, &t) != SL_OK)
                goto fail;
            if (t.kind == TOK_RBRACKET)
                break;
            if (t.kind == TOK_EOF) {
                error_at(open.loc, "unterminated '[' for parameter \"%s\"", dtext);
                goto fail;
            }
            if (!is_value_token(&t)) {
                error_at(t.loc,
                         "expected a value or ']' for parameter \"%s\" ('[' at %d:%d), got %s",
                         dtext, open.loc.line, open.loc.col, DESC(t));
                goto fail;
            }
            if (add_value(type, dtext, &t, &v) != SL_OK)
                goto fail;
        }
    } else if (is_value_token(&t)) {
        next(f, &t);
        if (add_value(type, dtext, &t, &v) != SL_OK)
            goto fail;
    } else {
        error_at(decl->loc, "missing value for parameter \"%s\" (got %s)", dtext, DESC(t));
        goto fail;
    }

    if (v.n == 0) {
        error_warn_at(decl->loc, "parameter \"%s\" has no values; ignored", dtext);
        values_free(&v);
        return SL_OK;
    }
    size_t m = value_multiple(type);
    bool numeric_spectrum = type == PARAM_SPECTRUM && !v.strs;
    if (numeric_spectrum)
        m = 2;
    if (v.n % m != 0) {
        error_at(decl->loc, "parameter \"%s\" needs a multiple of %zu values, got %zu", dtext, m,
                 v.n);
        goto fail;
    }
    if (type == PARAM_BLACKBODY && v.n != 1 && v.n % 2 != 0) {
        error_at(decl->loc,
                 "parameter \"%s\" needs one temperature or (temperature, scale) pairs, got %zu "
                 "values",
                 dtext, v.n);
        goto fail;
    }

    param p = {0};
    p.type = type;
    p.loc = decl->loc;
    p.count = v.n;
    p.nums = v.nums;
    p.strs = v.strs;
    p.name = strndup(wname, nlen);
    if (!p.name) {
        values_free(&v);
        return error_at(decl->loc, "out of memory");
    }
    return params_add(list, &p);
fail:
    values_free(&v);
    return SL_ERROR;
}

/* Every `"type name" value` that follows. */
static sl_status parse_params(pfile *f, param_list *list)
{
    token t;
    for (;;) {
        if (peek(f, &t) != SL_OK)
            return SL_ERROR;
        if (t.kind != TOK_STRING)
            return SL_OK;
        next(f, &t);
        if (parse_param(f, &t, list) != SL_OK)
            return SL_ERROR;
    }
}

/* ---- Directives ----------------------------------------------------------- */

typedef sl_status (*entity_fn)(void *user, src_loc loc, const char *type, param_list *params);

/* Directive "string" params..., what names the string in messages. */
static sl_status entity(pfile *f, const token *dir, const char *dname, const char *what,
                        entity_fn fn)
{
    token name;
    if (read_string(f, dname, what, &name) != SL_OK)
        return SL_ERROR;
    param_list pl;
    params_init(&pl);
    pl.loc = dir->loc;
    sl_status st = parse_params(f, &pl);
    if (st == SL_OK && fn)
        st = fn(f->t->user, dir->loc, name.text, &pl);
    params_free(&pl);
    return st;
}

static sl_status texture(pfile *f, const token *dir)
{
    token name, type, cls;
    if (read_string(f, "Texture", "the texture name", &name) != SL_OK ||
        read_string(f, "Texture", "the texture type", &type) != SL_OK ||
        read_string(f, "Texture", "the texture class", &cls) != SL_OK)
        return SL_ERROR;
    param_list pl;
    params_init(&pl);
    pl.loc = dir->loc;
    sl_status st = parse_params(f, &pl);
    if (st == SL_OK && f->t->texture)
        st = f->t->texture(f->t->user, dir->loc, name.text, type.text, cls.text, &pl);
    params_free(&pl);
    return st;
}

/* pbrt-v4 directives that take parameters but mean nothing to pbrt-v3 scenes. */
static sl_status ignored_v4(pfile *f, const token *dir, const char *dname, bool has_string,
                            bool one_param)
{
    token t;
    if (has_string && read_string(f, dname, "the argument", &t) != SL_OK)
        return SL_ERROR;
    param_list pl;
    params_init(&pl);
    pl.loc = dir->loc;
    sl_status st = SL_OK;
    if (one_param) {
        char desc[96];
        if (next(f, &t) != SL_OK)
            return SL_ERROR;
        if (t.kind != TOK_STRING)
            return error_at(t.loc, "expected a \"type name\" string after %s, got %s", dname,
                            DESC(t));
        st = parse_param(f, &t, &pl);
    } else {
        st = parse_params(f, &pl);
    }
    params_free(&pl);
    if (st == SL_OK)
        error_warn_at(dir->loc, "%s is a pbrt-v4 directive; ignored", dname);
    return st;
}

static sl_status parse_file_at(const parser_target *t, const char *path, src_loc where, int depth,
                               const open_file *chain, parse_budget *budget);

static sl_status include(pfile *f, const token *dir, const char *dname)
{
    token name;
    if (read_string(f, dname, "the file name", &name) != SL_OK)
        return SL_ERROR;
    if (f->depth + 1 > MAX_INCLUDE_DEPTH)
        return error_at(dir->loc, "%s nested deeper than %d files (an include cycle?)", dname,
                        MAX_INCLUDE_DEPTH);
    char *path = fileio_resolve(f->path, name.text);
    if (!path)
        return SL_ERROR;
    sl_status st = parse_file_at(f->t, path, dir->loc, f->depth + 1, f->chain, f->chain->budget);
    free(path);
    return st;
}

static sl_status active_transform(pfile *f, const token *dir)
{
    static const char *const which[] = {"StartTime", "EndTime", "All"};
    token t;
    char desc[96];
    if (next(f, &t) != SL_OK)
        return SL_ERROR;
    for (int i = 0; i < 3; i++)
        if (lexer_token_is(&t, which[i]) || (t.kind == TOK_STRING && !strcmp(t.text, which[i])))
            return f->t->active_transform ? f->t->active_transform(f->t->user, dir->loc, which[i])
                                          : SL_OK;
    return error_at(t.loc, "ActiveTransform needs StartTime, EndTime or All, got %s", DESC(t));
}

typedef enum dkind {
    D_IDENTITY,
    D_TRANSLATE,
    D_SCALE,
    D_ROTATE,
    D_LOOKAT,
    D_CONCAT,
    D_TRANSFORM,
    D_COORDSYS,
    D_COORDSYSXF,
    D_ACTIVEXF,
    D_TIMES,
    D_REVERSE,
    D_WORLDBEGIN,
    D_WORLDEND,
    D_ATTRBEGIN,
    D_ATTREND,
    D_XFBEGIN,
    D_XFEND,
    D_OBJBEGIN,
    D_OBJEND,
    D_OBJINST,
    D_CAMERA,
    D_FILM,
    D_SAMPLER,
    D_FILTER,
    D_INTEGRATOR,
    D_ACCEL,
    D_SHAPE,
    D_MATERIAL,
    D_LIGHT,
    D_AREALIGHT,
    D_MEDIUM,
    D_NAMEDMAT_MAKE,
    D_NAMEDMAT,
    D_TEXTURE,
    D_MEDIUMIF,
    D_INCLUDE,
    D_IMPORT,
    D_OPTION,
    D_COLORSPACE,
    D_ATTRIBUTE
} dkind;

static const struct {
    const char *name;
    dkind kind;
} directives[] = {
    {"Identity", D_IDENTITY},
    {"Translate", D_TRANSLATE},
    {"Scale", D_SCALE},
    {"Rotate", D_ROTATE},
    {"LookAt", D_LOOKAT},
    {"ConcatTransform", D_CONCAT},
    {"Transform", D_TRANSFORM},
    {"CoordinateSystem", D_COORDSYS},
    {"CoordSysTransform", D_COORDSYSXF},
    {"ActiveTransform", D_ACTIVEXF},
    {"TransformTimes", D_TIMES},
    {"ReverseOrientation", D_REVERSE},
    {"WorldBegin", D_WORLDBEGIN},
    {"WorldEnd", D_WORLDEND},
    {"AttributeBegin", D_ATTRBEGIN},
    {"AttributeEnd", D_ATTREND},
    {"TransformBegin", D_XFBEGIN},
    {"TransformEnd", D_XFEND},
    {"ObjectBegin", D_OBJBEGIN},
    {"ObjectEnd", D_OBJEND},
    {"ObjectInstance", D_OBJINST},
    {"Camera", D_CAMERA},
    {"Film", D_FILM},
    {"Sampler", D_SAMPLER},
    {"PixelFilter", D_FILTER},
    {"Integrator", D_INTEGRATOR},
    {"Accelerator", D_ACCEL},
    {"Shape", D_SHAPE},
    {"Material", D_MATERIAL},
    {"LightSource", D_LIGHT},
    {"AreaLightSource", D_AREALIGHT},
    {"MakeNamedMedium", D_MEDIUM},
    {"MakeNamedMaterial", D_NAMEDMAT_MAKE},
    {"NamedMaterial", D_NAMEDMAT},
    {"Texture", D_TEXTURE},
    {"MediumInterface", D_MEDIUMIF},
    {"Include", D_INCLUDE},
    {"Import", D_IMPORT},
    {"Option", D_OPTION},
    {"ColorSpace", D_COLORSPACE},
    {"Attribute", D_ATTRIBUTE},
};

/* Calls a location-only callback if present. */
#define SIMPLE(fn) (t->fn ? t->fn(t->user, loc) : SL_OK)

/* One directive's arguments, read and handed to the target. Longer than 100
 * lines because it is one short case per pbrt directive (about 40): split,
 * the cases would only move into as many two-line functions. */
static sl_status directive(pfile *f, const token *dir, dkind k)
{
    const parser_target *t = f->t;
    src_loc loc = dir->loc;
    double v[16];
    token s;
    switch (k) {
    case D_IDENTITY:
        return SIMPLE(identity);
    case D_TRANSLATE:
        if (read_numbers(f, "Translate", 3, v) != SL_OK)
            return SL_ERROR;
        return t->translate ? t->translate(t->user, loc, v) : SL_OK;
    case D_SCALE:
        if (read_numbers(f, "Scale", 3, v) != SL_OK)
            return SL_ERROR;
        return t->scale ? t->scale(t->user, loc, v) : SL_OK;
    case D_ROTATE:
        if (read_numbers(f, "Rotate", 4, v) != SL_OK)
            return SL_ERROR;
        return t->rotate ? t->rotate(t->user, loc, v[0], v + 1) : SL_OK;
    case D_LOOKAT:
        if (read_numbers(f, "LookAt", 9, v) != SL_OK)
            return SL_ERROR;
        return t->look_at ? t->look_at(t->user, loc, v) : SL_OK;
    case D_CONCAT:
        if (read_numbers(f, "ConcatTransform", 16, v) != SL_OK)
            return SL_ERROR;
        return t->concat_transform ? t->concat_transform(t->user, loc, v) : SL_OK;
    case D_TRANSFORM:
        if (read_numbers(f, "Transform", 16, v) != SL_OK)
            return SL_ERROR;
        return t->transform ? t->transform(t->user, loc, v) : SL_OK;
    case D_COORDSYS:
        if (read_string(f, "CoordinateSystem", "the name", &s) != SL_OK)
            return SL_ERROR;
        return t->coordinate_system ? t->coordinate_system(t->user, loc, s.text) : SL_OK;
    case D_COORDSYSXF:
        if (read_string(f, "CoordSysTransform", "the name", &s) != SL_OK)
            return SL_ERROR;
        return t->coord_sys_transform ? t->coord_sys_transform(t->user, loc, s.text) : SL_OK;
    case D_ACTIVEXF:
        return active_transform(f, dir);
    case D_TIMES:
        if (read_numbers(f, "TransformTimes", 2, v) != SL_OK)
            return SL_ERROR;
        return t->transform_times ? t->transform_times(t->user, loc, v[0], v[1]) : SL_OK;
    case D_REVERSE:
        return SIMPLE(reverse_orientation);
    case D_WORLDBEGIN:
        return SIMPLE(world_begin);
    case D_WORLDEND:
        return SIMPLE(world_end);
    case D_ATTRBEGIN:
        return SIMPLE(attribute_begin);
    case D_ATTREND:
        return SIMPLE(attribute_end);
    case D_XFBEGIN:
        return SIMPLE(transform_begin);
    case D_XFEND:
        return SIMPLE(transform_end);
    case D_OBJBEGIN:
        if (read_string(f, "ObjectBegin", "the object name", &s) != SL_OK)
            return SL_ERROR;
        return t->object_begin ? t->object_begin(t->user, loc, s.text) : SL_OK;
    case D_OBJEND:
        return SIMPLE(object_end);
    case D_OBJINST:
        if (read_string(f, "ObjectInstance", "the object name", &s) != SL_OK)
            return SL_ERROR;
        return t->object_instance ? t->object_instance(t->user, loc, s.text) : SL_OK;
    case D_CAMERA:
        return entity(f, dir, "Camera", "the camera type", t->camera);
    case D_FILM:
        return entity(f, dir, "Film", "the film type", t->film);
    case D_SAMPLER:
        return entity(f, dir, "Sampler", "the sampler type", t->sampler);
    case D_FILTER:
        return entity(f, dir, "PixelFilter", "the filter type", t->pixel_filter);
    case D_INTEGRATOR:
        return entity(f, dir, "Integrator", "the integrator type", t->integrator);
    case D_ACCEL:
        return entity(f, dir, "Accelerator", "the accelerator type", t->accelerator);
    case D_SHAPE:
        return entity(f, dir, "Shape", "the shape type", t->shape);
    case D_MATERIAL:
        return entity(f, dir, "Material", "the material type", t->material);
    case D_LIGHT:
        return entity(f, dir, "LightSource", "the light type", t->light_source);
    case D_AREALIGHT:
        return entity(f, dir, "AreaLightSource", "the area light type", t->area_light_source);
    case D_MEDIUM:
        return entity(f, dir, "MakeNamedMedium", "the medium name", t->make_named_medium);
    case D_NAMEDMAT_MAKE:
        return entity(f, dir, "MakeNamedMaterial", "the material name", t->make_named_material);
    case D_NAMEDMAT:
        if (read_string(f, "NamedMaterial", "the material name", &s) != SL_OK)
            return SL_ERROR;
        return t->named_material ? t->named_material(t->user, loc, s.text) : SL_OK;
    case D_TEXTURE:
        return texture(f, dir);
    case D_MEDIUMIF: {
        token out;
        if (read_string(f, "MediumInterface", "the inside medium", &s) != SL_OK ||
            peek(f, &out) != SL_OK)
            return SL_ERROR;
        if (out.kind == TOK_STRING)
            next(f, &out);
        else
            out = s;
        return t->medium_interface ? t->medium_interface(t->user, loc, s.text, out.text) : SL_OK;
    }
    case D_INCLUDE:
        return include(f, dir, "Include");
    case D_IMPORT:
        return include(f, dir, "Import");
    case D_OPTION:
        return ignored_v4(f, dir, "Option", false, true);
    case D_COLORSPACE:
        return ignored_v4(f, dir, "ColorSpace", true, false);
    case D_ATTRIBUTE:
        return ignored_v4(f, dir, "Attribute", true, false);
    }
    return SL_ERROR;
}

static sl_status parse_tokens(pfile *f)
{
    token t;
    char desc[96];
    for (;;) {
        if (next(f, &t) != SL_OK)
            return SL_ERROR;
        if (t.kind == TOK_EOF)
            return SL_OK;
        if (t.kind != TOK_IDENT)
            return error_at(t.loc, "expected a directive, got %s", DESC(t));
        size_t i = 0, n = sizeof directives / sizeof directives[0];
        while (i < n && !lexer_token_is(&t, directives[i].name))
            i++;
        if (i == n)
            return error_at(t.loc, "unknown directive %s", DESC(t));
        if (directive(f, &t, directives[i].kind) != SL_OK)
            return SL_ERROR;
    }
}

static sl_status parse_file_at(const parser_target *t, const char *path, src_loc where, int depth,
                               const open_file *chain, parse_budget *budget)
{
    pfile f = {0};
    f.t = t;
    f.depth = depth;
    if (depth > 0 && --budget->includes < 0)
        return error_at(where, "more than %d Include and Import directives in one scene",
                        MAX_INCLUDES);
    if (lexer_init_file(&f.lx, path, where) != SL_OK)
        return SL_ERROR;
    if (f.lx.len > budget->bytes) {
        lexer_free(&f.lx);
        return error_at(where, "\"%s\": the scene's files together exceed %zu bytes", path,
                        (size_t)MAX_TOTAL_BYTES);
    }
    budget->bytes -= f.lx.len;
    char *real = realpath(path, NULL);
    for (const open_file *o = chain; real && o; o = o->up)
        if (o->real && strcmp(o->real, real) == 0) {
            free(real);
            lexer_free(&f.lx);
            return error_at(where, "include cycle: \"%s\" is already being parsed", path);
        }
    open_file me = {real, chain, budget};
    f.chain = &me;
    f.path = path;
    sl_status st = parse_tokens(&f);
    free(real);
    lexer_free(&f.lx);
    return st;
}

sl_status parser_parse_file(const char *path, const parser_target *target)
{
    parse_budget budget = {MAX_INCLUDES, MAX_TOTAL_BYTES};
    return parse_file_at(target, path, (src_loc){error_intern(path), 0, 0}, 0, NULL, &budget);
}

sl_status parser_parse_string(const char *name, const char *text, const parser_target *target)
{
    pfile f = {0};
    f.t = target;
    parse_budget budget = {MAX_INCLUDES, MAX_TOTAL_BYTES};
    open_file me = {NULL, NULL, &budget};
    f.chain = &me;
    if (lexer_init_string(&f.lx, name, text) != SL_OK)
        return SL_ERROR;
    sl_status st = parse_tokens(&f);
    lexer_free(&f.lx);
    return st;
}
