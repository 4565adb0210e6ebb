#include "load/builder.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "shading/lights.h"
#include "shading/materials.h"
#include "shading/medium.h"
#include "shading/surface.h"
#include "pbrt/params.h"
#include "pbrt/parser.h"
#include "scene/ply.h"
#include "scene/shapes.h"
#include "shading/textures.h"

#define MAX_STACK 256
/* Mix materials visited per shading point at most (a mix of mixes is a tree
 * walk, so reusing a material at every level would cost 2^depth). */
#define BUILDER_MAX_MIX_COST 1024

/* The part of the graphics state that AttributeBegin saves. */
typedef struct gstate {
    transform ctm;
    bool reverse;
    int material;        /* index into the scene's materials */
    int material_object; /* object id named by the material (identifier or named material) */
    bool area;           /* an AreaLightSource is active */
    vec3 area_L;
    bool area_twosided;
    src_loc area_loc;
    bool end_time_only; /* ActiveTransform EndTime: the scene is static at its start time */
    int medium_inside, medium_outside; /* MediumInterface: scene.media indices, -1 vacuum */
} gstate;

typedef struct named {
    char *name;
    int index;  /* material or texture index, or coordinate-system slot */
    int object; /* named materials: the object id they give */
    bool is_float;
} named;

typedef struct named_table {
    named *items;
    int count, cap;
} named_table;

typedef struct builder {
    scene *s;
    gstate gs;
    gstate stack[MAX_STACK];
    char stack_kind[MAX_STACK];   /* 'a' attribute, 't' transform, 'o' object */
    src_loc stack_loc[MAX_STACK]; /* where each block began */
    int depth;
    bool in_world;
    int current_proto; /* inside ObjectBegin: the prototype being defined, else -1 */
    named_table materials, textures, coordsys, protos, media;
    transform *coordsys_xf;
    int ncoordsys_xf;
    int default_material;
    /* The scene's arrays use int counts; their capacities live here. */
    struct {
        int textures, materials, shapes, protos, instances, lights, objects;
    } caps;
    shapes_state shapes; /* what scene/shapes remembers between shapes (warnings given) */
    bool world_ended;
} builder;

/* ---- small growable arrays ---- */

static sl_status grow(void **items, int *cap, int need, size_t elem)
{
    if (need <= *cap)
        return SL_OK;
    int ncap = *cap ? *cap * 2 : 16;
    while (ncap < need)
        ncap *= 2;
    void *p = realloc(*items, (size_t)ncap * elem);
    if (!p)
        return error_msg("out of memory");
    memset((char *)p + (size_t)*cap * elem, 0, (size_t)(ncap - *cap) * elem);
    *items = p;
    *cap = ncap;
    return SL_OK;
}

#define PUSH(arr, count, cap)                                                                      \
    (grow((void **)&(arr), &(cap), (count) + 1, sizeof *(arr)) == SL_OK ? &(arr)[(count)++] : NULL)

static named *table_find(named_table *t, const char *name, bool is_float)
{
    for (int i = t->count - 1; i >= 0; i--)
        if (t->items[i].is_float == is_float && strcmp(t->items[i].name, name) == 0)
            return &t->items[i];
    return NULL;
}

static sl_status table_put(named_table *t, const char *name, bool is_float, int index, int object)
{
    named *n = table_find(t, name, is_float);
    if (!n) {
        char *copy = strdup(name);
        if (!copy)
            return error_msg("out of memory");
        n = PUSH(t->items, t->count, t->cap);
        if (!n) {
            free(copy);
            return SL_ERROR;
        }
        n->name = copy;
        n->is_float = is_float;
    }
    n->index = index;
    n->object = object;
    return SL_OK;
}

static void table_free(named_table *t)
{
    for (int i = 0; i < t->count; i++)
        free(t->items[i].name);
    free(t->items);
}

static int object_id(builder *b, const char *name)
{
    scene *s = b->s;
    int id = scene_find_object(s, name);
    if (id >= 0)
        return id;
    char *copy = strdup(name);
    if (!copy) {
        error_msg("out of memory");
        return -1;
    }
    char **slot = PUSH(s->objects, s->nobjects, b->caps.objects);
    if (!slot) {
        free(copy);
        return -1;
    }
    *slot = copy;
    return s->nobjects - 1;
}

/* ---- textures and materials ---- */

static int add_constant(builder *b, vec3 v, src_loc loc)
{
    texture *t = PUSH(b->s->textures, b->s->ntextures, b->caps.textures);
    if (!t)
        return -1;
    memset(t, 0, sizeof *t);
    t->kind = TEX_CONSTANT;
    t->value = v;
    t->loc = loc;
    t->tex1 = t->tex2 = t->amount = -1;
    return b->s->ntextures - 1;
}

static int resolve_input(void *user, param_list *params, const char *name, vec3 def, bool is_float)
{
    builder *b = user;
    const char *texname = params_get_texture(params, name);
    if (texname) {
        named *n = table_find(&b->textures, texname, is_float);
        if (!n) {
            param *p = params_find(params, name);
            error_at(p ? p->loc : params->loc, "no %s texture named \"%s\"",
                     is_float ? "float" : "color", texname);
            return -1;
        }
        return n->index;
    }
    vec3 v;
    if (is_float) {
        float f = params_get_float(params, name, def.x);
        v = v3s(f);
    } else {
        v = params_get_rgb(params, name, def);
    }
    src_loc loc = params->loc;
    param *p = params_find(params, name);
    if (p)
        loc = p->loc;
    return add_constant(b, v, loc);
}

static int resolve_named_material(void *user, const char *name)
{
    named *n = table_find(&((builder *)user)->materials, name, false);
    return n ? n->index : -1;
}

/* Creates a material; "identifier" (the shadow-layers paper's convention)
 * wraps `string material` and names the object. *object gets that name's
 * id, or -1. */
static int create_material(builder *b, src_loc loc, const char *type, param_list *params,
                           int *object)
{
    *object = -1;
    char inner_type[64];
    if (strcmp(type, "identifier") == 0) {
        const char *id = params_get_string(params, "identifier", NULL);
        const char *inner = params_get_string(params, "material", "matte");
        if (!id || !*id) {
            error_at(loc, "Material \"identifier\" needs \"string identifier\"");
            return -1;
        }
        *object = object_id(b, id);
        snprintf(inner_type, sizeof inner_type, "%s", inner);
        type = inner_type;
    }
    material m;
    texture_resolver res = {b, resolve_input};
    material_resolver mres = {b, resolve_named_material};
    if (materials_create_ex(type, params, loc, &res, &mres, &m) != SL_OK)
        return -1;
    if (m.kind == MAT_MIX) {
        /* Mixes are evaluated as trees, like textures: bound the work. */
        unsigned c = 1;
        const int sub[2] = {m.mix1, m.mix2};
        for (int i = 0; i < 2; i++)
            if (sub[i] >= 0 && sub[i] < b->s->nmaterials)
                c += b->s->materials[sub[i]].kind == MAT_MIX ? b->s->materials[sub[i]].mix_cost : 1;
        m.mix_cost = c;
        if (c > BUILDER_MAX_MIX_COST) {
            error_at(loc,
                     "Material \"mix\" would visit %u materials per shading point (more than %d)",
                     c, BUILDER_MAX_MIX_COST);
            return -1;
        }
    }
    material *slot = PUSH(b->s->materials, b->s->nmaterials, b->caps.materials);
    if (!slot)
        return -1;
    *slot = m;
    return b->s->nmaterials - 1;
}

/* ---- transforms ---- */

static void apply(builder *b, transform t)
{
    if (b->gs.end_time_only)
        return;
    b->gs.ctm = transform_compose(&b->gs.ctm, &t);
}

static sl_status cb_identity(void *u, src_loc loc)
{
    if (((builder *)u)->gs.end_time_only)
        return SL_OK;
    ((builder *)u)->gs.ctm = transform_identity();
    return SL_OK;
}

static sl_status cb_translate(void *u, src_loc loc, const double v[3])
{
    apply(u, transform_translate(v[0], v[1], v[2]));
    return SL_OK;
}

static sl_status cb_scale(void *u, src_loc loc, const double v[3])
{
    if (v[0] == 0 || v[1] == 0 || v[2] == 0)
        return error_at(loc, "Scale by zero makes the transform singular");
    apply(u, transform_scale(v[0], v[1], v[2]));
    return SL_OK;
}

static sl_status cb_rotate(void *u, src_loc loc, double angle, const double axis[3])
{
    if (axis[0] == 0 && axis[1] == 0 && axis[2] == 0)
        return error_at(loc, "Rotate about a zero axis");
    apply(u, transform_rotate(angle, axis[0], axis[1], axis[2]));
    return SL_OK;
}

static sl_status cb_look_at(void *u, src_loc loc, const double v[9])
{
    transform t;
    if (!transform_look_at(v, v + 3, v + 6, &t))
        return error_at(loc, "LookAt: the up vector is parallel to the viewing direction, or "
                             "eye and target coincide");
    apply(u, t);
    return SL_OK;
}

static sl_status cb_concat(void *u, src_loc loc, const double m[16])
{
    transform t;
    if (!transform_from_pbrt(m, &t))
        return error_at(loc, "ConcatTransform: the matrix is singular");
    apply(u, t);
    return SL_OK;
}

static sl_status cb_transform(void *u, src_loc loc, const double m[16])
{
    transform t;
    if (!transform_from_pbrt(m, &t))
        return error_at(loc, "Transform: the matrix is singular");
    if (!((builder *)u)->gs.end_time_only)
        ((builder *)u)->gs.ctm = t;
    return SL_OK;
}

static sl_status cb_coordinate_system(void *u, src_loc loc, const char *name)
{
    builder *b = u;
    named *n = table_find(&b->coordsys, name, false);
    int slot = n ? n->index : b->ncoordsys_xf;
    if (!n) {
        transform *grown = realloc(b->coordsys_xf, (size_t)(b->ncoordsys_xf + 1) * sizeof *grown);
        if (!grown)
            return error_msg("out of memory");
        b->coordsys_xf = grown;
        b->ncoordsys_xf++;
        if (table_put(&b->coordsys, name, false, slot, -1) != SL_OK)
            return SL_ERROR;
    }
    b->coordsys_xf[slot] = b->gs.ctm;
    return SL_OK;
}

static sl_status cb_coord_sys_transform(void *u, src_loc loc, const char *name)
{
    builder *b = u;
    named *n = table_find(&b->coordsys, name, false);
    if (!n) {
        error_warn_at(loc, "unknown coordinate system \"%s\"; ignored", name);
        return SL_OK;
    }
    b->gs.ctm = b->coordsys_xf[n->index];
    return SL_OK;
}

static sl_status cb_active_transform(void *u, src_loc loc, const char *which)
{
    builder *b = u;
    b->gs.end_time_only = strcmp(which, "EndTime") == 0;
    if (b->gs.end_time_only)
        error_warn_at(loc, "motion blur is not supported; the scene is rendered at its start "
                           "time");
    return SL_OK;
}

static sl_status cb_transform_times(void *u, src_loc loc, double start, double end)
{
    return SL_OK;
}

static sl_status cb_reverse_orientation(void *u, src_loc loc)
{
    builder *b = u;
    b->gs.reverse = !b->gs.reverse;
    return SL_OK;
}

/* ---- blocks ---- */

static sl_status push(builder *b, src_loc loc, char kind)
{
    if (b->depth == MAX_STACK)
        return error_at(loc, "too many nested blocks (more than %d)", MAX_STACK);
    b->stack[b->depth] = b->gs;
    b->stack_kind[b->depth] = kind;
    b->stack_loc[b->depth] = loc;
    b->depth++;
    return SL_OK;
}

static sl_status pop(builder *b, src_loc loc, char kind, const char *what)
{
    if (b->depth == 0 || b->stack_kind[b->depth - 1] != kind)
        return error_at(loc, "%s without a matching begin", what);
    b->depth--;
    if (kind == 't') {
        b->gs.ctm = b->stack[b->depth].ctm;
        b->gs.end_time_only = b->stack[b->depth].end_time_only;
    } else {
        b->gs = b->stack[b->depth];
    }
    return SL_OK;
}

static sl_status cb_attribute_begin(void *u, src_loc loc)
{
    return push(u, loc, 'a');
}
static sl_status cb_attribute_end(void *u, src_loc loc)
{
    return pop(u, loc, 'a', "AttributeEnd");
}
static sl_status cb_transform_begin(void *u, src_loc loc)
{
    return push(u, loc, 't');
}
static sl_status cb_transform_end(void *u, src_loc loc)
{
    return pop(u, loc, 't', "TransformEnd");
}

static sl_status cb_world_begin(void *u, src_loc loc)
{
    builder *b = u;
    if (b->in_world)
        return error_at(loc, "WorldBegin inside the world block");
    /* The CTM at the Camera directive maps world to camera. */
    b->in_world = true;
    b->gs.ctm = transform_identity();
    b->gs.end_time_only = false;
    if (cb_coordinate_system(u, loc, "world") != SL_OK)
        return SL_ERROR;
    return SL_OK;
}

static sl_status cb_world_end(void *u, src_loc loc)
{
    builder *b = u;
    /* pbrt-v3 closes them with a warning. */
    if (b->depth > 0)
        error_warn_at(loc, "WorldEnd with %d unclosed Attribute/TransformBegin blocks", b->depth);
    b->world_ended = true;
    return SL_OK;
}

/* A scene that ends inside a block, without WorldEnd (pbrt-v4 reports it
 * too): the innermost open block, where it began. */
static sl_status check_blocks_closed(const builder *b)
{
    if (b->depth == 0 || b->world_ended)
        return SL_OK;
    char k = b->stack_kind[b->depth - 1];
    const char *what = k == 'a' ? "AttributeBegin" : k == 't' ? "TransformBegin" : "ObjectBegin";
    const char *end = k == 'a' ? "AttributeEnd" : k == 't' ? "TransformEnd" : "ObjectEnd";
    return error_at(b->stack_loc[b->depth - 1], "%s without %s: the scene ends inside it", what,
                    end);
}

static sl_status cb_object_begin(void *u, src_loc loc, const char *name)
{
    builder *b = u;
    if (b->current_proto >= 0)
        return error_at(loc, "ObjectBegin \"%s\" inside ObjectBegin \"%s\"", name,
                        b->s->prototypes[b->current_proto].name);
    if (push(b, loc, 'o') != SL_OK)
        return SL_ERROR;
    prototype *p = PUSH(b->s->prototypes, b->s->nprototypes, b->caps.protos);
    if (!p)
        return SL_ERROR;
    memset(p, 0, sizeof *p);
    p->name = error_intern(name);
    p->object = object_id(b, name);
    b->current_proto = b->s->nprototypes - 1;
    return table_put(&b->protos, name, false, b->current_proto, p->object);
}

static sl_status cb_object_end(void *u, src_loc loc)
{
    builder *b = u;
    if (b->current_proto < 0)
        return error_at(loc, "ObjectEnd without ObjectBegin");
    b->current_proto = -1;
    return pop(b, loc, 'o', "ObjectEnd");
}

static sl_status cb_object_instance(void *u, src_loc loc, const char *name)
{
    builder *b = u;
    named *n = table_find(&b->protos, name, false);
    if (!n)
        return error_at(loc, "ObjectInstance of undefined object \"%s\"", name);
    if (b->current_proto >= 0)
        return error_at(loc, "ObjectInstance inside ObjectBegin is not supported");
    instance *in = PUSH(b->s->instances, b->s->ninstances, b->caps.instances);
    if (!in)
        return SL_ERROR;
    in->prototype = n->index;
    in->xf = b->gs.ctm;
    in->loc = loc;
    return SL_OK;
}

/* ---- options before the world ---- */

static sl_status need_outside_world(builder *b, src_loc loc, const char *what)
{
    if (b->in_world)
        return error_at(loc, "%s is not allowed inside the world block", what);
    return SL_OK;
}

/* Where parameter `name` was given, else `fallback` (the directive). */
static src_loc param_loc(param_list *params, const char *name, src_loc fallback)
{
    param *p = params_find(params, name);
    return p ? p->loc : fallback;
}

static sl_status cb_camera(void *u, src_loc loc, const char *type, param_list *params)
{
    builder *b = u;
    if (need_outside_world(b, loc, "Camera") != SL_OK)
        return SL_ERROR;
    camera_desc *c = &b->s->camera;
    if (strcmp(type, "perspective") != 0) {
        error_warn_at(loc, "camera \"%s\" is not supported; using \"perspective\"", type);
    }
    c->camera_to_world = transform_inverse(&b->gs.ctm);
    c->fov = params_get_float(params, "fov", 90.0f);
    c->lens_radius = params_get_float(params, "lensradius", 0.0f);
    c->focal_distance = params_get_float(params, "focaldistance", 1e6f);
    c->frame_aspect = params_get_float(params, "frameaspectratio", 0.0f);
    /* Values that would give camera rays without a direction. */
    if (!(c->fov > 0 && c->fov < 180))
        return error_at(param_loc(params, "fov", loc), "fov %g is not in (0, 180) degrees",
                        (double)c->fov);
    if (!(c->lens_radius >= 0 && isfinite(c->lens_radius)))
        return error_at(param_loc(params, "lensradius", loc), "lensradius %g is not >= 0",
                        (double)c->lens_radius);
    if (!(c->focal_distance > 0 && isfinite(c->focal_distance)))
        return error_at(param_loc(params, "focaldistance", loc), "focaldistance %g is not > 0",
                        (double)c->focal_distance);
    if (!(c->frame_aspect >= 0 && isfinite(c->frame_aspect)))
        return error_at(param_loc(params, "frameaspectratio", loc),
                        "frameaspectratio %g is not >= 0", (double)c->frame_aspect);
    param *sw = params_find(params, "screenwindow");
    c->screen_given = false;
    if (sw) {
        if (sw->count != 4 || !sw->nums)
            return error_at(sw->loc, "screenwindow needs 4 numbers");
        for (int i = 0; i < 4; i++) {
            c->screen[i] = (float)sw->nums[i];
            if (!isfinite(c->screen[i]))
                return error_at(sw->loc, "screenwindow needs finite numbers");
        }
        c->screen_given = true;
    }
    params_find(params, "shutteropen");
    params_find(params, "shutterclose");
    if (params_find(params, "halffov")) {
        /* pbrt-v3 only reads halffov when fov is absent; keep fov authoritative. */
    }
    params_report_unused(params, "Camera");
    b->s->camera_medium = b->gs.medium_outside; /* pbrt-v3's CameraMedium */
    if (cb_coordinate_system(u, loc, "camera") != SL_OK)
        return SL_ERROR;
    b->coordsys_xf[table_find(&b->coordsys, "camera", false)->index] = c->camera_to_world;
    return SL_OK;
}

static sl_status cb_film(void *u, src_loc loc, const char *type, param_list *params)
{
    builder *b = u;
    if (need_outside_world(b, loc, "Film") != SL_OK)
        return SL_ERROR;
    if (strcmp(type, "image") != 0 && strcmp(type, "rgb") != 0 && strcmp(type, "gbuffer") != 0)
        error_warn_at(loc, "film \"%s\" is not supported; using \"image\"", type);
    film_desc *f = &b->s->film;
    f->xres = params_get_int(params, "xresolution", 1280);
    f->yres = params_get_int(params, "yresolution", 720);
    if (f->xres <= 0 || f->yres <= 0 || f->xres > 65536 || f->yres > 65536)
        return error_at(loc, "film resolution %dx%d is out of range", f->xres, f->yres);
    f->filename = error_intern(params_get_string(params, "filename", "pbrt.exr"));
    param *cw = params_find(params, "cropwindow");
    f->crop[0] = 0, f->crop[1] = 1, f->crop[2] = 0, f->crop[3] = 1;
    if (cw) {
        if (cw->count != 4 || !cw->nums)
            return error_at(cw->loc, "cropwindow needs 4 numbers");
        for (int i = 0; i < 4; i++)
            f->crop[i] = sl_clampf((float)cw->nums[i], 0.0f, 1.0f);
        if (!(f->crop[0] < f->crop[1] && f->crop[2] < f->crop[3]))
            return error_at(cw->loc, "cropwindow is empty");
    }
    params_find(params, "diagonal");
    params_report_unused(params, "Film");
    return SL_OK;
}

static sl_status cb_sampler(void *u, src_loc loc, const char *type, param_list *params)
{
    builder *b = u;
    if (need_outside_world(b, loc, "Sampler") != SL_OK)
        return SL_ERROR;
    sampler_desc *d = &b->s->sampler;
    int spp = params_get_int(params, "pixelsamples", 16);
    if (strcmp(type, "random") == 0 || strcmp(type, "independent") == 0) {
        d->kind = SAMPLER_RANDOM;
    } else if (strcmp(type, "stratified") == 0) {
        d->kind = SAMPLER_STRATIFIED;
        d->xsamples = params_get_int(params, "xsamples", 4);
        d->ysamples = params_get_int(params, "ysamples", 4);
        d->jitter = params_get_bool(params, "jitter", true);
        if (d->xsamples <= 0 || d->ysamples <= 0)
            return error_at(loc, "stratified sampler needs positive xsamples and ysamples");
        spp = d->xsamples * d->ysamples;
    } else if (strcmp(type, "halton") == 0) {
        d->kind = SAMPLER_HALTON;
    } else if (strcmp(type, "sobol") == 0 || strcmp(type, "zsobol") == 0 ||
               strcmp(type, "paddedsobol") == 0 || strcmp(type, "02sequence") == 0 ||
               strcmp(type, "lowdiscrepancy") == 0) {
        /* pbrt-v3's (0,2)-sequence sampler is what "sobol" gives here. */
        d->kind = SAMPLER_SOBOL;
    } else {
        error_warn_at(loc, "sampler \"%s\" is not supported; using \"sobol\"", type);
        d->kind = SAMPLER_SOBOL;
    }
    if (spp <= 0)
        return error_at(loc, "pixelsamples must be positive");
    d->spp = (uint32_t)spp;
    params_report_unused(params, "Sampler");
    return SL_OK;
}

static sl_status cb_pixel_filter(void *u, src_loc loc, const char *type, param_list *params)
{
    builder *b = u;
    if (need_outside_world(b, loc, "PixelFilter") != SL_OK)
        return SL_ERROR;
    filter_desc *f = &b->s->filter;
    float def = 2.0f;
    if (strcmp(type, "box") == 0) {
        f->kind = FILTER_BOX;
        def = 0.5f;
    } else if (strcmp(type, "triangle") == 0) {
        f->kind = FILTER_TRIANGLE;
    } else if (strcmp(type, "gaussian") == 0) {
        f->kind = FILTER_GAUSSIAN;
    } else {
        error_warn_at(loc, "pixel filter \"%s\" is not supported; using \"gaussian\"", type);
        f->kind = FILTER_GAUSSIAN;
        params_find(params, "B");
        params_find(params, "C");
        params_find(params, "tau");
    }
    /* pbrt-v4 calls the radii xradius and yradius. */
    f->xwidth = params_get_float(params, "xwidth", params_get_float(params, "xradius", def));
    f->ywidth = params_get_float(params, "ywidth", params_get_float(params, "yradius", def));
    f->alpha = params_get_float(params, "alpha", 2.0f);
    if (!(f->xwidth > 0 && f->ywidth > 0))
        return error_at(loc, "filter widths must be positive");
    params_report_unused(params, "PixelFilter");
    return SL_OK;
}

/* A string parameter's values joined with commas into *out (NULL when
 * absent): "string casters" ["A" "B,C"] reads as the list "A,B,C". */
static sl_status joined_list(param_list *l, const char *name, char **out)
{
    *out = NULL;
    param *p = params_find(l, name);
    if (!p)
        return SL_OK;
    if (p->type != PARAM_STRING || !p->strs)
        return error_at(p->loc, "\"%s\" takes strings (object names)", name);
    size_t len = 1;
    for (size_t i = 0; i < p->count; i++)
        len += strlen(p->strs[i]) + 1;
    char *s = calloc(len, 1);
    if (!s)
        return error_msg("out of memory");
    for (size_t i = 0; i < p->count; i++) {
        if (i)
            strcat(s, ",");
        strcat(s, p->strs[i]);
    }
    *out = s;
    return SL_OK;
}

/* The shadow integrator's own parameters into the scene's shadow_desc. */
static sl_status read_shadow_params(shadow_desc *d, src_loc loc, param_list *params,
                                    bool bidirectional)
{
    d->given = true;
    d->loc = loc;
    if (joined_list(params, "casters", &d->casters) != SL_OK ||
        joined_list(params, "catchers", &d->catchers) != SL_OK ||
        joined_list(params, "noselfshadow", &d->noselfshadow) != SL_OK)
        return SL_ERROR;
    d->skip_prob = params_get_float(params, "skipprob", SHADOW_DEFAULT_SKIP_PROB);
    const char *mode = params_get_string(params, "skipmode", "random");
    d->max_skips = params_get_int(params, "maxskips", d->max_skips);
    d->split_lights = params_get_bool(params, "splitlights", false);
    d->split_direct = params_get_bool(params, "splitdirect", false);
    d->single_file = params_get_bool(params, "singlefile", SHADOW_DEFAULT_SINGLE_FILE);
    if (!(d->skip_prob >= 0 && d->skip_prob <= 1))
        return error_at(loc, "skipprob must lie in [0, 1], not %g", (double)d->skip_prob);
    if (strcmp(mode, "random") != 0 && strcmp(mode, "both") != 0)
        return error_at(loc, "skipmode must be \"random\" or \"both\", not \"%s\"", mode);
    d->skip_both = strcmp(mode, "both") == 0;
    if (!bidirectional)
        return SL_OK; /* "shadow" reports lightskipprob as unused */
    d->light_skip_prob = params_get_float(params, "lightskipprob", 0);
    const param *lp = params_find(params, "lightskipprob");
    if (!(d->light_skip_prob >= 0 && d->light_skip_prob <= 1))
        return error_at(lp ? lp->loc : loc, "lightskipprob must lie in [0, 1], not %g",
                        (double)d->light_skip_prob);
    return SL_OK;
}

static sl_status cb_integrator(void *u, src_loc loc, const char *type, param_list *params)
{
    builder *b = u;
    if (need_outside_world(b, loc, "Integrator") != SL_OK)
        return SL_ERROR;
    integrator_desc *d = &b->s->integrator;
    d->loc = loc;
    d->bidirectional = false;
    if (strcmp(type, "path") == 0) {
        d->kind = INTEGRATOR_PATH;
    } else if (strcmp(type, "directlighting") == 0) {
        d->kind = INTEGRATOR_DIRECT;
        params_find(params, "strategy");
    } else if (strcmp(type, "shadow") == 0) {
        d->kind = INTEGRATOR_SHADOW;
    } else if (strcmp(type, "bdpt") == 0) {
        /* Takes the shadow integrator's parameters too. */
        d->kind = INTEGRATOR_SHADOW;
        d->bidirectional = true;
        params_find(params, "visualizestrategies");
        params_find(params, "visualizeweights");
    } else if (strcmp(type, "volpath") == 0) {
        d->kind = INTEGRATOR_VOLPATH;
    } else {
        error_warn_at(loc, "integrator \"%s\" is not supported; using \"path\"", type);
        d->kind = INTEGRATOR_PATH;
        /* The parameters belong to an integrator we do not run. */
        for (size_t i = 0; i < params->count; i++)
            params->items[i].used = true;
    }
    d->maxdepth = params_get_int(params, "maxdepth", 5);
    d->rrthreshold = params_get_float(params, "rrthreshold", 1.0f);
    const char *strategy = params_get_string(params, "lightsamplestrategy", "spatial");
    const param *sp = params_find(params, "lightsamplestrategy");
    src_loc sloc = sp ? sp->loc : loc;
    if (strcmp(strategy, "uniform") == 0)
        error_warn_at(sloc, "lightsamplestrategy \"uniform\" is not supported; using \"power\"");
    else if (strcmp(strategy, "power") != 0 && strcmp(strategy, "spatial") != 0)
        return error_at(sloc,
                        "lightsamplestrategy must be \"spatial\", \"power\" or \"uniform\", "
                        "not \"%s\"",
                        strategy);
    d->light_power = strcmp(strategy, "spatial") != 0;
    params_find(params, "pixelbounds");
    if (d->maxdepth < 0)
        return error_at(loc, "maxdepth must not be negative");
    /* A later Integrator replaces an earlier one, shadow parameters too. */
    scene_shadow_desc_free(&b->s->shadow);
    b->s->shadow = shadow_desc_default(d->maxdepth);
    if (d->kind == INTEGRATOR_SHADOW &&
        read_shadow_params(&b->s->shadow, loc, params, d->bidirectional) != SL_OK)
        return SL_ERROR;
    params_report_unused(params, d->bidirectional               ? "Integrator \"bdpt\""
                                 : d->kind == INTEGRATOR_SHADOW ? "Integrator \"shadow\""
                                                                : "Integrator");
    return SL_OK;
}

static sl_status cb_accelerator(void *u, src_loc loc, const char *type, param_list *params)
{
    /* Embree builds the acceleration structure; these settings have no meaning here. */
    for (size_t i = 0; i < params->count; i++)
        params->items[i].used = true;
    return SL_OK;
}

/* ---- participating media ---- */

static int cap_media;

/* MakeNamedMedium: the medium is defined under the current transform (grids
 * are placed by it) and its name is an object, for casters and catchers. A
 * later definition of the same name replaces the earlier one for the
 * directives that follow, as pbrt-v3's named media do. */
static sl_status cb_make_named_medium(void *u, src_loc loc, const char *name, param_list *params)
{
    builder *b = u;
    const char *type = params_get_string(params, "type", NULL);
    if (!type)
        return error_at(loc, "MakeNamedMedium \"%s\" needs \"string type\"", name);
    if (!*name)
        return error_at(loc, "MakeNamedMedium needs a name");
    char type_copy[64];
    snprintf(type_copy, sizeof type_copy, "%s", type);
    medium m;
    if (medium_create(type_copy, params, &b->gs.ctm, loc, &m) != SL_OK)
        return SL_ERROR;
    m.name = error_intern(name);
    m.object = object_id(b, name);
    medium *slot = PUSH(b->s->media, b->s->nmedia, cap_media);
    if (!slot || m.object < 0) {
        free(m.density);
        return SL_ERROR;
    }
    *slot = m;
    return table_put(&b->media, name, false, b->s->nmedia - 1, m.object);
}

/* A medium by name: "" is vacuum (-1); an unknown name is an error. */
static sl_status medium_by_name(builder *b, src_loc loc, const char *name, int *out)
{
    *out = -1;
    if (!name || !*name)
        return SL_OK;
    named *n = table_find(&b->media, name, false);
    if (!n)
        return error_at(loc, "MediumInterface: no medium named \"%s\"", name);
    *out = n->index;
    return SL_OK;
}

static sl_status cb_medium_interface(void *u, src_loc loc, const char *in, const char *out)
{
    builder *b = u;
    int mi, mo;
    if (medium_by_name(b, loc, in, &mi) != SL_OK || medium_by_name(b, loc, out, &mo) != SL_OK)
        return SL_ERROR;
    b->gs.medium_inside = mi;
    b->gs.medium_outside = mo;
    return SL_OK;
}

/* ---- world: materials, textures, lights, shapes ---- */

static sl_status need_world(builder *b, src_loc loc, const char *what)
{
    if (!b->in_world)
        return error_at(loc, "%s must be inside WorldBegin/WorldEnd", what);
    return SL_OK;
}

static sl_status cb_material(void *u, src_loc loc, const char *type, param_list *params)
{
    builder *b = u;
    if (need_world(b, loc, "Material") != SL_OK)
        return SL_ERROR;
    int object;
    int m = create_material(b, loc, type, params, &object);
    if (m < 0)
        return SL_ERROR;
    b->gs.material = m;
    b->gs.material_object = object;
    return SL_OK;
}

static sl_status cb_make_named_material(void *u, src_loc loc, const char *name, param_list *params)
{
    builder *b = u;
    if (need_world(b, loc, "MakeNamedMaterial") != SL_OK)
        return SL_ERROR;
    const char *type = params_get_string(params, "type", NULL);
    if (!type)
        return error_at(loc, "MakeNamedMaterial \"%s\" needs \"string type\"", name);
    char type_copy[64];
    snprintf(type_copy, sizeof type_copy, "%s", type);
    int object;
    int m = create_material(b, loc, type_copy, params, &object);
    if (m < 0)
        return SL_ERROR;
    /* Named materials name their objects, unless an identifier already did. */
    if (object < 0)
        object = object_id(b, name);
    return table_put(&b->materials, name, false, m, object);
}

static sl_status cb_named_material(void *u, src_loc loc, const char *name)
{
    builder *b = u;
    named *n = table_find(&b->materials, name, false);
    if (!n)
        return error_at(loc, "no material named \"%s\"", name);
    b->gs.material = n->index;
    b->gs.material_object = n->object;
    return SL_OK;
}

static sl_status cb_texture(void *u, src_loc loc, const char *name, const char *type,
                            const char *tex_class, param_list *params)
{
    builder *b = u;
    bool is_float;
    if (strcmp(type, "float") == 0)
        is_float = true;
    else if (strcmp(type, "color") == 0 || strcmp(type, "spectrum") == 0 ||
             strcmp(type, "rgb") == 0)
        is_float = false;
    else
        return error_at(loc, "texture type must be \"float\" or \"color\", not \"%s\"", type);
    texture t;
    texture_resolver res = {b, resolve_input};
    if (textures_create_at(name, tex_class, is_float, params, loc, &b->gs.ctm, &res, &t) != SL_OK)
        return SL_ERROR;
    t.cost = textures_cost(b->s, &t);
    if (t.cost > TEXTURES_MAX_COST) {
        textures_release(&t);
        return error_at(loc,
                        "texture \"%s\" would take %u evaluations per lookup (more than %u): its "
                        "graph uses textures more than once at too many levels",
                        name, t.cost, TEXTURES_MAX_COST);
    }
    texture *slot = PUSH(b->s->textures, b->s->ntextures, b->caps.textures);
    if (!slot)
        return SL_ERROR;
    *slot = t;
    return table_put(&b->textures, name, is_float, b->s->ntextures - 1, -1);
}

static light *new_light(builder *b, light_kind kind, src_loc loc)
{
    light *l = PUSH(b->s->lights, b->s->nlights, b->caps.lights);
    if (!l)
        return NULL;
    memset(l, 0, sizeof *l);
    l->kind = kind;
    l->loc = loc;
    l->shape = -1;
    l->index = b->s->nlights - 1;
    return l;
}

static sl_status cb_light_source(void *u, src_loc loc, const char *type, param_list *params)
{
    builder *b = u;
    if (need_world(b, loc, "LightSource") != SL_OK)
        return SL_ERROR;
    light made;
    bool supported;
    if (lights_create(type, params, &b->gs.ctm, loc, &made, &supported) != SL_OK)
        return SL_ERROR;
    if (!supported)
        return SL_OK;
    light *l = new_light(b, made.kind, loc);
    if (!l)
        return SL_ERROR;
    int index = l->index;
    *l = made;
    l->index = index;
    l->shape = -1;
    if (l->kind == LIGHT_INFINITE) {
        if (b->s->infinite_light < 0)
            b->s->infinite_light = b->s->nlights - 1;
        else
            error_warn_at(loc, "more than one infinite light; only the first is seen by rays "
                               "that escape");
    }
    return SL_OK;
}

static sl_status cb_area_light_source(void *u, src_loc loc, const char *type, param_list *params)
{
    builder *b = u;
    if (need_world(b, loc, "AreaLightSource") != SL_OK)
        return SL_ERROR;
    if (strcmp(type, "diffuse") != 0 && strcmp(type, "area") != 0) {
        error_warn_at(loc, "area light \"%s\" is not supported; using \"diffuse\"", type);
    }
    vec3 scale = params_get_rgb(params, "scale", v3s(1));
    b->gs.area = true;
    b->gs.area_L = v3_mul(params_get_rgb(params, "L", v3s(1)), scale);
    b->gs.area_twosided = params_get_bool(params, "twosided", false);
    b->gs.area_loc = loc;
    params_find(params, "samples");
    params_find(params, "nsamples");
    params_report_unused(params, "AreaLightSource");
    return SL_OK;
}

/* The shape's object: identifier or named material, else the ObjectBegin name. */
static int shape_object(builder *b)
{
    if (b->gs.material_object >= 0)
        return b->gs.material_object;
    if (b->current_proto >= 0)
        return b->s->prototypes[b->current_proto].object;
    return -1;
}

static shape *new_shape(builder *b, shape_kind kind, src_loc loc)
{
    shape *sh = PUSH(b->s->shapes, b->s->nshapes, b->caps.shapes);
    if (!sh)
        return NULL;
    memset(sh, 0, sizeof *sh);
    sh->kind = kind;
    sh->loc = loc;
    sh->material = b->gs.material;
    sh->object = shape_object(b);
    sh->light = -1;
    sh->alpha = sh->shadow_alpha = -1;
    sh->prototype = b->current_proto;
    sh->xf = b->gs.ctm;
    sh->flip = b->gs.reverse != transform_swaps_handedness(&b->gs.ctm);
    sh->medium_inside = b->gs.medium_inside;
    sh->medium_outside = b->gs.medium_outside;
    return sh;
}

/* Takes a mesh in object space and moves it to the shape's space. */
static void adopt_mesh(shape *sh, ply_mesh *m)
{
    sh->nverts = m->nverts;
    sh->ntris = m->ntris;
    sh->P = m->P;
    sh->N = m->N;
    sh->uv = m->uv;
    sh->indices = m->indices;
    for (size_t i = 0; i < m->nverts; i++) {
        vec3 p = transform_point(&sh->xf, v3(m->P[3 * i], m->P[3 * i + 1], m->P[3 * i + 2]));
        m->P[3 * i] = p.x, m->P[3 * i + 1] = p.y, m->P[3 * i + 2] = p.z;
        if (m->N) {
            vec3 n = v3_norm(
                transform_normal(&sh->xf, v3(m->N[3 * i], m->N[3 * i + 1], m->N[3 * i + 2])));
            m->N[3 * i] = n.x, m->N[3 * i + 1] = n.y, m->N[3 * i + 2] = n.z;
        }
    }
    memset(m, 0, sizeof *m);
}

static sl_status cb_shape(void *u, src_loc loc, const char *type, param_list *params)
{
    builder *b = u;
    if (need_world(b, loc, "Shape") != SL_OK)
        return SL_ERROR;
    if (b->gs.material < 0)
        b->gs.material = b->default_material;
    shape_kind kind;
    ply_mesh made;
    bool have_made = false;
    if (strcmp(type, "sphere") == 0) {
        kind = SHAPE_SPHERE;
    } else if (strcmp(type, "disk") == 0) {
        kind = SHAPE_DISK;
    } else {
        kind = SHAPE_MESH;
        bool supported;
        if (shapes_create_mesh(&b->shapes, type, params, loc, &made, &supported) != SL_OK)
            return SL_ERROR;
        if (!supported) {
            error_warn_at(loc, "shape \"%s\" is not supported; ignored", type);
            for (size_t i = 0; i < params->count; i++)
                params->items[i].used = true;
            return SL_OK;
        }
        have_made = true;
    }
    shape *sh = new_shape(b, kind, loc);
    if (!sh) {
        if (have_made)
            ply_mesh_free(&made);
        return SL_ERROR;
    }
    sl_status st = SL_OK;
    if (kind == SHAPE_SPHERE) {
        st = shapes_sphere(params, loc, sh);
    } else if (kind == SHAPE_DISK) {
        st = shapes_disk(params, loc, sh);
    } else {
        /* Meshes with normals ignore ReverseOrientation; pbrt's analytic shapes do not. */
        if (made.N && b->gs.reverse && shapes_reverse_flips_normals(type))
            for (size_t i = 0; i < 3 * made.nverts; i++)
                made.N[i] = -made.N[i];
        adopt_mesh(sh, &made);
    }
    if (st != SL_OK)
        return SL_ERROR;
    /* Cut-outs: a constant 1 is the same as none. */
    for (int k = 0; k < 2; k++) {
        const char *name = k ? "shadowalpha" : "alpha";
        int *slot = k ? &sh->shadow_alpha : &sh->alpha;
        if (!params_get_texture(params, name) && params_get_float(params, name, 1.0f) == 1.0f)
            continue;
        int t = resolve_input(b, params, name, v3s(1), true);
        if (t < 0)
            return SL_ERROR;
        sh = &b->s->shapes[b->s->nshapes - 1];
        *slot = t;
    }
    if (sh->alpha >= 0 && sh->shadow_alpha < 0)
        sh->shadow_alpha = sh->alpha;
    if (b->gs.area) {
        if (b->current_proto >= 0) {
            error_warn_at(loc, "area lights inside ObjectBegin are not supported; the shape does "
                               "not emit");
        } else {
            light *l = new_light(b, LIGHT_AREA, loc);
            if (!l)
                return SL_ERROR;
            sh = &b->s->shapes[b->s->nshapes - 1];
            l->L = b->gs.area_L;
            l->twosided = b->gs.area_twosided;
            l->shape = b->s->nshapes - 1;
            sh->light = b->s->nlights - 1;
        }
    }
    if (b->current_proto >= 0) {
        prototype *p = &b->s->prototypes[b->current_proto];
        int *grown = realloc(p->shapes, (size_t)(p->nshapes + 1) * sizeof *grown);
        if (!grown)
            return error_msg("out of memory");
        p->shapes = grown;
        p->shapes[p->nshapes++] = b->s->nshapes - 1;
    }
    params_report_unused(params, "Shape");
    return SL_OK;
}

/* ---- finishing ---- */

static void grow_bounds(scene *s, vec3 p)
{
    s->bounds_min = v3_min(s->bounds_min, p);
    s->bounds_max = v3_max(s->bounds_max, p);
}

static void shape_bounds(scene *s, const shape *sh, const transform *extra)
{
    if (sh->kind == SHAPE_MESH) {
        for (size_t i = 0; i < sh->nverts; i++) {
            vec3 p = v3(sh->P[3 * i], sh->P[3 * i + 1], sh->P[3 * i + 2]);
            grow_bounds(s, extra ? transform_point(extra, p) : p);
        }
        return;
    }
    float r = sh->radius, zlo = sh->kind == SHAPE_SPHERE ? -r : sh->height;
    float zhi = sh->kind == SHAPE_SPHERE ? r : sh->height;
    for (int c = 0; c < 8; c++) {
        vec3 p = v3(c & 1 ? r : -r, c & 2 ? r : -r, c & 4 ? zhi : zlo);
        p = transform_point(&sh->xf, p);
        grow_bounds(s, extra ? transform_point(extra, p) : p);
    }
}

/* Surface area of an analytic shape in world space, by its transform's
 * scaling (exact for similarity transforms, which is what scenes use). */
static float analytic_area(const shape *sh)
{
    vec3 ax = transform_vector(&sh->xf, v3(1, 0, 0));
    vec3 ay = transform_vector(&sh->xf, v3(0, 1, 0));
    float sx = v3_len(ax), sy = v3_len(ay);
    if (sh->kind == SHAPE_SPHERE)
        return sh->phimax * sh->radius * (sh->zmax - sh->zmin) * sx * sy;
    return 0.5f * sh->phimax * (sh->radius * sh->radius - sh->inner_radius * sh->inner_radius) *
           sx * sy;
}

static sl_status finish(builder *b)
{
    scene *s = b->s;
    s->bounds_min = v3s(INFINITY);
    s->bounds_max = v3s(-INFINITY);
    for (int i = 0; i < s->nshapes; i++) {
        shape *sh = &s->shapes[i];
        if (sh->prototype < 0)
            shape_bounds(s, sh, NULL);
        sh->area = 0;
        sh->uv_unread = !materials_reads_uv(s, sh->material);
        if (sh->kind == SHAPE_MESH) {
            for (size_t t = 0; t < sh->ntris; t++)
                sh->area += shapes_triangle_area(sh, t);
            surface_prepare_mesh(sh);
        } else {
            sh->area = analytic_area(sh);
        }
    }
    for (int i = 0; i < s->ninstances; i++) {
        prototype *p = &s->prototypes[s->instances[i].prototype];
        for (int k = 0; k < p->nshapes; k++)
            shape_bounds(s, &s->shapes[p->shapes[k]], &s->instances[i].xf);
    }
    if (!(s->bounds_min.x <= s->bounds_max.x)) {
        s->bounds_min = v3s(0);
        s->bounds_max = v3s(0);
    }
    vec3 ext = v3_sub(s->bounds_max, s->bounds_min);
    float world_radius = 0.5f * v3_len(ext);
    if (!(world_radius > 0))
        world_radius = 1;

    return lights_prepare(s, world_radius);
}

static const parser_target builder_target = {
    .identity = cb_identity,
    .translate = cb_translate,
    .scale = cb_scale,
    .rotate = cb_rotate,
    .look_at = cb_look_at,
    .concat_transform = cb_concat,
    .transform = cb_transform,
    .coordinate_system = cb_coordinate_system,
    .coord_sys_transform = cb_coord_sys_transform,
    .active_transform = cb_active_transform,
    .transform_times = cb_transform_times,
    .reverse_orientation = cb_reverse_orientation,
    .world_begin = cb_world_begin,
    .world_end = cb_world_end,
    .attribute_begin = cb_attribute_begin,
    .attribute_end = cb_attribute_end,
    .transform_begin = cb_transform_begin,
    .transform_end = cb_transform_end,
    .object_begin = cb_object_begin,
    .object_end = cb_object_end,
    .object_instance = cb_object_instance,
    .camera = cb_camera,
    .film = cb_film,
    .sampler = cb_sampler,
    .pixel_filter = cb_pixel_filter,
    .integrator = cb_integrator,
    .accelerator = cb_accelerator,
    .shape = cb_shape,
    .material = cb_material,
    .light_source = cb_light_source,
    .area_light_source = cb_area_light_source,
    .make_named_medium = cb_make_named_medium,
    .make_named_material = cb_make_named_material,
    .named_material = cb_named_material,
    .texture = cb_texture,
    .medium_interface = cb_medium_interface,
};

static sl_status load(const char *path, const char *name, const char *text, scene *out)
{
    memset(out, 0, sizeof *out);
    builder b;
    memset(&b, 0, sizeof b);
    b.s = out;
    b.gs.ctm = transform_identity();
    b.gs.material_object = -1;
    b.gs.medium_inside = b.gs.medium_outside = -1;
    b.current_proto = -1;
    cap_media = 0;
    out->path = error_intern(path ? path : name);
    out->infinite_light = -1;
    out->camera_medium = -1;
    /* pbrt-v3's defaults. */
    out->camera.camera_to_world = transform_identity();
    out->camera.fov = 90;
    out->camera.focal_distance = 1e6f;
    out->film = (film_desc){1280, 720, {0, 1, 0, 1}, error_intern("pbrt.exr")};
    out->filter = (filter_desc){FILTER_BOX, 0.5f, 0.5f, 2.0f};
    out->sampler = (sampler_desc){.kind = SAMPLER_HALTON, .spp = 16, .jitter = true};
    out->integrator = (integrator_desc){INTEGRATOR_PATH, {0}, 5, 1.0f, false, false};
    out->shadow = shadow_desc_default(out->integrator.maxdepth);

    sl_status st = SL_OK;
    /* The default material: matte, Kd 0.5. */
    {
        param_list empty;
        params_init(&empty);
        int object;
        b.default_material =
            create_material(&b, (src_loc){out->path, 0, 0}, "matte", &empty, &object);
        params_free(&empty);
        if (b.default_material < 0)
            st = SL_ERROR;
    }
    b.gs.material = b.default_material;
    parser_target target = builder_target;
    target.user = &b;
    if (st == SL_OK)
        st = path ? parser_parse_file(path, &target) : parser_parse_string(name, text, &target);
    if (st == SL_OK && !b.in_world)
        st = error_at((src_loc){out->path, 0, 0}, "the scene has no WorldBegin");
    if (st == SL_OK)
        st = check_blocks_closed(&b);
    if (st == SL_OK)
        st = finish(&b);
    table_free(&b.materials);
    table_free(&b.textures);
    table_free(&b.coordsys);
    table_free(&b.protos);
    table_free(&b.media);
    free(b.coordsys_xf);
    if (st != SL_OK) {
        scene_free(out);
        memset(out, 0, sizeof *out);
    }
    return st;
}

sl_status builder_load_file(const char *path, scene *out)
{
    return load(path, NULL, NULL, out);
}

sl_status builder_load_string(const char *name, const char *text, scene *out)
{
    return load(NULL, name, text, out);
}
