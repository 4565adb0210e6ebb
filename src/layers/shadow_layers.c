#include "layers/shadow_layers.h"

#include "layers/media_layers.h"

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ---- configuration ---- */

/* Where a name list came from: a scene parameter (loc) or a flag. Errors
 * about the list say so. */
typedef struct list_origin {
    src_loc loc;      /* the Integrator directive; file NULL for a flag */
    const char *flag; /* "--casters"... */
} list_origin;

static sl_status origin_error(list_origin o, const char *fmt, ...)
    __attribute__((format(printf, 2, 3)));

static sl_status origin_error(list_origin o, const char *fmt, ...)
{
    char msg[8192];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    if (o.loc.file)
        return error_at(o.loc, "%s", msg);
    return error_msg("%s: %s", o.flag, msg);
}

/* A list of names, each owned. */
typedef struct name_list {
    char **items;
    int n;
} name_list;

static void name_list_free(name_list *l)
{
    for (int i = 0; i < l->n; i++)
        free(l->items[i]);
    free(l->items);
    l->items = NULL;
    l->n = 0;
}

/* Splits a comma-separated list of names (spaces around them dropped, empty
 * ones skipped); at most SL_MAX_LIST_ITEMS names of SL_MAX_NAME_LEN chars. */
static sl_status split_list(const char *text, list_origin o, name_list *out)
{
    out->items = NULL;
    out->n = 0;
    int cap = 0;
    for (const char *p = text; p && *p;) {
        while (*p == ',' || *p == ' ')
            p++;
        if (!*p)
            break;
        const char *end = strchr(p, ',');
        size_t len = end ? (size_t)(end - p) : strlen(p);
        while (len > 0 && p[len - 1] == ' ')
            len--;
        if (len > SL_MAX_NAME_LEN) {
            name_list_free(out);
            return origin_error(o, "a name of %zu characters; at most %d are supported", len,
                                SL_MAX_NAME_LEN);
        }
        if (out->n == SL_MAX_LIST_ITEMS) {
            name_list_free(out);
            return origin_error(o, "more than %d names in a list", SL_MAX_LIST_ITEMS);
        }
        if (out->n == cap) {
            cap = cap ? 2 * cap : 8;
            char **grown = realloc(out->items, (size_t)cap * sizeof *grown);
            if (!grown) {
                name_list_free(out);
                return error_msg("out of memory");
            }
            out->items = grown;
        }
        char *item = strndup(p, len);
        if (!item) {
            name_list_free(out);
            return error_msg("out of memory");
        }
        out->items[out->n++] = item;
        p = end ? end + 1 : NULL;
    }
    return SL_OK;
}

static sl_status unknown_object(const scene *s, list_origin o, const char *what, const char *name)
{
    char list[4096] = "";
    size_t off = 0;
    for (int i = 0; i < s->nobjects && off < sizeof list - 64; i++)
        off +=
            (size_t)snprintf(list + off, sizeof list - off, "%s%s", i ? ", " : "", s->objects[i]);
    if (s->nobjects == 0)
        snprintf(list, sizeof list,
                 "(none: name objects with NamedMaterial, Material "
                 "\"identifier\" or ObjectBegin)");
    return origin_error(o, "%s \"%s\" is not an object of the scene; objects: %s", what, name,
                        list);
}

static int find_caster(const shadow_config *c, const char *name)
{
    for (int i = 0; i < c->ncasters; i++)
        if (strcmp(c->caster_names[i], name) == 0)
            return i;
    int obj = scene_find_object(c->s, name);
    return obj >= 0 ? c->object_caster[obj] : -1;
}

/* One caster: "Name" (an object) or "Group=A+B" (objects A and B). */
static sl_status add_caster(shadow_config *c, const scene *s, char *item, list_origin o)
{
    char *eq = strchr(item, '=');
    const char *name = item;
    char *members = item;
    if (eq) {
        *eq = '\0';
        members = eq + 1;
    }
    int ci = c->ncasters;
    if (ci == SL_MAX_CASTERS)
        return origin_error(o, "at most %d casters are supported", SL_MAX_CASTERS);
    for (int k = 0; k < ci; k++)
        if (strcmp(c->caster_names[k], name) == 0)
            return origin_error(o, "caster \"%s\" is named twice", name);
    if (!(c->caster_names[ci] = strdup(name)))
        return error_msg("out of memory");
    c->ncasters++;
    /* The name is copied: members can be split in place ("A+B" alone is a
     * caster of that name with two members). */
    char *save = NULL;
    for (char *tok = strtok_r(members, "+", &save); tok; tok = strtok_r(NULL, "+", &save)) {
        int obj = scene_find_object(s, tok);
        if (obj < 0)
            return unknown_object(s, o, "caster", tok);
        if (c->object_caster[obj] >= 0 && c->object_caster[obj] != ci)
            return origin_error(o, "object \"%s\" belongs to two casters", tok);
        c->object_caster[obj] = ci;
    }
    return SL_OK;
}

static sl_status add_casters(shadow_config *c, const scene *s, const char *list, list_origin o)
{
    name_list items;
    sl_status st = split_list(list, o, &items);
    for (int i = 0; i < items.n && st == SL_OK; i++)
        st = add_caster(c, s, items.items[i], o);
    name_list_free(&items);
    return st;
}

/* Catchers: objects, or a caster group's name for its members; "*" or an
 * empty list mean every surface. */
static sl_status add_catchers(shadow_config *c, const scene *s, const char *list, list_origin o)
{
    name_list items;
    sl_status st = split_list(list, o, &items);
    for (int i = 0; i < items.n && st == SL_OK; i++) {
        const char *name = items.items[i];
        if (strcmp(name, "*") == 0)
            continue;
        int obj = scene_find_object(s, name);
        if (obj >= 0) {
            c->object_catcher[obj] = true;
        } else {
            int cg = -1;
            for (int g = 0; g < c->ncasters; g++)
                if (strcmp(c->caster_names[g], name) == 0)
                    cg = g;
            if (cg < 0) {
                st = unknown_object(s, o, "catcher", name);
                break;
            }
            for (int ob = 0; ob < s->nobjects; ob++)
                if (c->object_caster[ob] == cg)
                    c->object_catcher[ob] = true;
        }
        c->all_catchers = false;
    }
    name_list_free(&items);
    return st;
}

static uint64_t all_casters_mask(int ncasters)
{
    return ncasters >= SL_MAX_CASTERS ? ~0ull : (1ull << ncasters) - 1;
}

/* Casters that do not separate their own shadow; "*" means all of them. */
static sl_status add_noself(shadow_config *c, const scene *s, const char *list, list_origin o)
{
    name_list items;
    sl_status st = split_list(list, o, &items);
    for (int i = 0; i < items.n && st == SL_OK; i++) {
        const char *name = items.items[i];
        if (strcmp(name, "*") == 0) {
            c->noself = all_casters_mask(c->ncasters);
            continue;
        }
        int ci = find_caster(c, name);
        if (ci >= 0) {
            c->noself |= 1ull << ci;
        } else if (scene_find_object(s, name) >= 0) {
            /* Casters chosen on the command line may leave the scene's list behind. */
            error_warn("no-self-shadow object \"%s\" is not a caster; ignored", name);
        } else {
            st = unknown_object(s, o, "no-self-shadow caster", name);
        }
    }
    name_list_free(&items);
    return st;
}

/* --reference invisible:NAME or blackbody:NAME; a NAME that is not a caster
 * becomes the only one. */
static sl_status set_reference(shadow_config *c, const scene *s, const char *ref)
{
    list_origin o = {{0}, "--reference"};
    const char *colon = strchr(ref, ':');
    size_t kind_len = colon ? (size_t)(colon - ref) : 0;
    if (colon && kind_len == strlen("invisible") && strncmp(ref, "invisible", kind_len) == 0)
        c->reference = REFERENCE_INVISIBLE;
    else if (colon && kind_len == strlen("blackbody") && strncmp(ref, "blackbody", kind_len) == 0)
        c->reference = REFERENCE_BLACKBODY;
    else
        return error_msg("--reference takes invisible:NAME or blackbody:NAME, not \"%s\"", ref);
    c->reference_caster = find_caster(c, colon + 1);
    if (c->reference_caster >= 0)
        return SL_OK;
    int before = c->ncasters;
    sl_status st = add_casters(c, s, colon + 1, o);
    c->reference_caster = before;
    return st;
}

sl_status shadow_config_init(shadow_config *c, const scene *s, const shadow_options *o)
{
    memset(c, 0, sizeof *c);
    c->s = s;
    c->reference_caster = -1;
    c->nlights = s->nlights;
    c->all_catchers = true;
    int n = s->nobjects ? s->nobjects : 1;
    c->object_caster = malloc((size_t)n * sizeof *c->object_caster);
    c->object_catcher = calloc((size_t)n, sizeof *c->object_catcher);
    if (!c->object_caster || !c->object_catcher)
        return error_msg("out of memory");
    for (int i = 0; i < n; i++)
        c->object_caster[i] = -1;

    /* The scene's description, or its defaults when the integrator is not "shadow". */
    const shadow_desc def = shadow_desc_default(s->integrator.maxdepth);
    const shadow_desc *d = s->shadow.given ? &s->shadow : &def;
    /* The command line overrides the scene. */
    c->skip_prob = o->skip_prob >= 0 ? o->skip_prob : d->skip_prob;
    c->light_skip_prob = o->light_skip_prob >= 0 ? o->light_skip_prob : d->light_skip_prob;
    c->skip_both = o->skip_mode ? strcmp(o->skip_mode, "both") == 0 : d->skip_both;
    c->max_skips = o->max_skips >= 0 ? o->max_skips : d->max_skips;
    c->split_lights = o->split_lights >= 0 ? o->split_lights : d->split_lights;
    c->split_direct = o->split_direct >= 0 ? o->split_direct : d->split_direct;
    c->single_file = o->single_file >= 0 ? o->single_file : d->single_file;
    c->channel_names = o->channel_names;
    c->scattered = o->scattered > 0;
    if (!(c->skip_prob >= 0 && c->skip_prob <= 1))
        return error_msg("--skip-prob must lie in [0, 1], not %g", (double)c->skip_prob);
    if (!(c->light_skip_prob >= 0 && c->light_skip_prob <= 1))
        return error_msg("--light-skip-prob must lie in [0, 1], not %g",
                         (double)c->light_skip_prob);
    if (o->skip_mode && strcmp(o->skip_mode, "random") != 0 && strcmp(o->skip_mode, "both") != 0)
        return error_msg("--skip-mode must be \"random\" or \"both\", not \"%s\"", o->skip_mode);

    list_origin scene_origin = {d->loc, NULL};
    sl_status st = SL_OK;
    if (o->casters || d->casters)
        st = add_casters(c, s, o->casters ? o->casters : d->casters,
                         o->casters ? (list_origin){{0}, "--casters"} : scene_origin);
    if (st == SL_OK && (o->catchers || d->catchers))
        st = add_catchers(c, s, o->catchers ? o->catchers : d->catchers,
                          o->catchers ? (list_origin){{0}, "--catchers"} : scene_origin);
    if (st == SL_OK && (o->noselfshadow || d->noselfshadow))
        st = add_noself(c, s, o->noselfshadow ? o->noselfshadow : d->noselfshadow,
                        o->noselfshadow ? (list_origin){{0}, "--noselfshadow"} : scene_origin);
    if (st == SL_OK && o->reference)
        st = set_reference(c, s, o->reference);
    if (st == SL_OK)
        st = media_layers_init(c);
    return st;
}

void shadow_config_free(shadow_config *c)
{
    for (int i = 0; i < c->ncasters; i++)
        free(c->caster_names[i]);
    free(c->object_caster);
    free(c->object_catcher);
    free(c->layer_shadow);
    free(c->layer_scattered);
    free(c->layer_split);
    memset(c, 0, sizeof *c);
}

/* Adds one layer named by layer_names; its film index, or -1. */
static int add_named(const shadow_config *c, film *f, layer_kind kind, const char *caster,
                     int light_idx, layer_part part)
{
    char name[LAYER_NAMES_MAX];
    if (layer_names_format(c->channel_names, kind, caster, light_idx, part, name, sizeof name) !=
        SL_OK)
        return -1;
    if (film_find_layer(f, name) >= 0) { /* "Glass.001" and "Glass_001" */
        error_msg("two casters give the layer name \"%s\"; rename one, or use "
                  "--channel-names paper",
                  name);
        return -1;
    }
    return film_add_layer(f, name);
}

sl_status shadow_config_add_layers(shadow_config *c, film *f)
{
    int nc = c->ncasters, nl = c->split_lights ? (c->nlights ? c->nlights : 1) : 1;
    c->layer_shadow = malloc((size_t)(nc ? nc : 1) * sizeof(int));
    c->layer_scattered = malloc((size_t)(nc ? nc : 1) * sizeof(int));
    c->layer_split = malloc((size_t)(nc ? nc : 1) * (size_t)nl * 3 * sizeof(int));
    if (!c->layer_shadow || !c->layer_scattered || !c->layer_split)
        return error_msg("out of memory");
    if (c->reference != REFERENCE_NONE)
        return SL_OK; /* references write the main layer only */
    const layer_part direct = LAYER_PART_DIRECT, indirect = LAYER_PART_INDIRECT;
    for (int k = 0; k < nc; k++) {
        const char *cn = c->caster_names[k];
        if ((c->layer_shadow[k] = add_named(c, f, LAYER_SHADOW, cn, -1, LAYER_PART_ALL)) < 0)
            return SL_ERROR;
        for (int i = 0; i < nl; i++) {
            int *sp = &c->layer_split[((size_t)k * (size_t)nl + (size_t)i) * 3];
            sp[0] = sp[1] = sp[2] = -1;
            if (c->split_lights) {
                if ((sp[0] = add_named(c, f, LAYER_SHADOW, cn, i, LAYER_PART_ALL)) < 0)
                    return SL_ERROR;
                if (c->split_direct &&
                    ((sp[1] = add_named(c, f, LAYER_SHADOW, cn, i, direct)) < 0 ||
                     (sp[2] = add_named(c, f, LAYER_SHADOW, cn, i, indirect)) < 0))
                    return SL_ERROR;
            } else if (c->split_direct) {
                if ((sp[1] = add_named(c, f, LAYER_SHADOW, cn, -1, direct)) < 0 ||
                    (sp[2] = add_named(c, f, LAYER_SHADOW, cn, -1, indirect)) < 0)
                    return SL_ERROR;
            }
        }
        c->layer_scattered[k] = -1;
        if (c->scattered &&
            (c->layer_scattered[k] = add_named(c, f, LAYER_SCATTERED, cn, -1, LAYER_PART_ALL)) < 0)
            return SL_ERROR;
    }
    return SL_OK;
}

/* ---- per path ---- */

static inline uint64_t bit(int c)
{
    return 1ull << c;
}

static bool is_catcher(const shadow_config *c, int obj)
{
    return c->all_catchers || (obj >= 0 && c->object_catcher[obj]);
}

void shadow_path_vertex(const shadow_config *c, shadow_path *p, int shape_idx)
{
    if (!c)
        return;
    shadow_path_medium_vertex(c, p, c->s->shapes[shape_idx].object);
}

void shadow_path_medium_vertex(const shadow_config *c, shadow_path *p, int obj)
{
    if (!c)
        return;
    int cs = obj >= 0 ? c->object_caster[obj] : -1;
    if (!p->altered) {
        if (is_catcher(c, obj)) {
            p->altered = true;
            /* Its own shadow on a no-self-shadow caster stays in the main layer. */
            if (cs >= 0 && (c->noself & bit(cs)))
                p->encountered |= bit(cs);
        }
    } else if (cs >= 0) {
        p->scattered |= bit(cs);
    }
}

static bool accept_not_passed(void *user, int shape_idx, int inst_idx, float t)
{
    shadow_filter_data *d = user;
    if (shadow_caster_of_shape(d->c, d->c->s, shape_idx) != d->pass)
        return true;
    if (t < d->passed_t)
        d->passed_t = t;
    return false;
}

bool shadow_catcher_of_shape(const shadow_config *c, const scene *s, int shape_idx)
{
    return shape_idx >= 0 && is_catcher(c, s->shapes[shape_idx].object);
}

/* The caster whose surfaces rays now pass through, -1 if none. */
static int passed_caster(const shadow_config *c, const shadow_path *p)
{
    if (p->assigned >= 0)
        return p->assigned;
    if (c->reference == REFERENCE_INVISIBLE && p->altered &&
        !(p->encountered & bit(c->reference_caster)))
        return c->reference_caster;
    return -1;
}

const accel_filter *shadow_continuation_filter(const shadow_config *c, const shadow_path *p,
                                               accel_filter *storage, shadow_filter_data *data)
{
    return shadow_pass_filter(c, c ? passed_caster(c, p) : -1, storage, data);
}

const accel_filter *shadow_pass_filter(const shadow_config *c, int pass, accel_filter *storage,
                                       shadow_filter_data *data)
{
    if (!c || pass < 0)
        return NULL;
    *data = (shadow_filter_data){c, pass, 0, 0, INFINITY};
    storage->accept = accept_not_passed;
    storage->user = data;
    return storage;
}

shadow_hit shadow_path_hit(const shadow_config *c, shadow_path *p, int shape_idx, rng *skip_rng,
                           bool can_branch, vec3 *beta)
{
    if (!c || !p->altered)
        return SHADOW_HIT_SCATTER;
    int cs = shadow_caster_of_shape(c, c->s, shape_idx);
    if (cs < 0)
        return SHADOW_HIT_SCATTER;
    if (c->reference == REFERENCE_BLACKBODY) {
        if (cs == c->reference_caster && !(p->encountered & bit(cs)))
            p->absorbed = true;
        return SHADOW_HIT_SCATTER;
    }
    if (c->reference != REFERENCE_NONE || p->assigned >= 0 || (p->encountered & bit(cs)))
        return SHADOW_HIT_SCATTER;
    p->encountered |= bit(cs);
    if (p->skips >= c->max_skips)
        return SHADOW_HIT_SCATTER; /* a deterministic scatter: no weight */
    if (c->skip_both && can_branch)
        return SHADOW_HIT_BOTH;
    if (rng_float(skip_rng) < c->skip_prob) {
        p->assigned = cs;
        p->skips++;
        p->skipped_here = true;
        *beta = v3_scale(*beta, 1.0f / c->skip_prob);
        return SHADOW_HIT_SKIP;
    }
    *beta = v3_scale(*beta, 1.0f / (1.0f - c->skip_prob));
    return SHADOW_HIT_SCATTER;
}

void shadow_path_branch(const shadow_config *c, shadow_path *p, int shape_idx)
{
    p->assigned = shadow_caster_of_shape(c, c->s, shape_idx);
    p->skips++;
    p->resumed = true;
}

/* Shadow rays of an altered path with no assigned caster: pass one caster
 * not yet encountered; stop on anything else. */
static bool accept_blocker(void *user, int shape_idx, int inst_idx, float t)
{
    shadow_filter_data *d = user;
    int cs = shadow_caster_of_shape(d->c, d->c->s, shape_idx);
    if (cs < 0 || (d->encountered & bit(cs)))
        return true;
    if (d->crossed && d->crossed != bit(cs))
        return true; /* two casters: no layer holds this connection */
    d->crossed = bit(cs);
    return false;
}

shadow_dest shadow_connection_dest(const shadow_config *c, const shadow_path *p, const accel *a,
                                   const ray *r)
{
    uint64_t crossed;
    return shadow_connection_dest_crossed(c, p, a, r, &crossed);
}

shadow_dest shadow_connection_dest_crossed(const shadow_config *c, const shadow_path *p,
                                           const accel *a, const ray *r, uint64_t *crossed)
{
    const shadow_dest main = {SL_MAIN, false}, none = {SL_NONE, false};
    *crossed = 0;
    if (!c || !p->altered || c->reference == REFERENCE_BLACKBODY)
        return accel_occluded(a, r, NULL) ? none : main;
    shadow_filter_data d = {c, -1, p->encountered, 0, INFINITY};
    accel_filter f;
    int pass = passed_caster(c, p);
    if (pass >= 0 || c->reference != REFERENCE_NONE) {
        /* The invisible reference's light goes to the main layer; an assigned
         * caster's is its indirect shadow. An unoccluded query has offered
         * every surface on the segment to the filter: passed_t is exact. */
        const accel_filter *pf = shadow_continuation_filter(c, p, &f, &d);
        if (accel_occluded(a, r, pf))
            return none;
        *crossed = shadow_filter_crossed(pf, &d, INFINITY);
        return c->reference != REFERENCE_NONE ? main : (shadow_dest){pass, false};
    }
    f.accept = accept_blocker;
    f.user = &d;
    if (accel_occluded(a, r, &f))
        return none;
    if (!d.crossed)
        return main;
    /* A blocker crossed by the connection itself: its direct shadow. */
    *crossed = d.crossed;
    return (shadow_dest){__builtin_ctzll(d.crossed), true};
}

shadow_dest shadow_emission_dest(const shadow_config *c, const shadow_path *p)
{
    if (!c)
        return (shadow_dest){SL_MAIN, false};
    return (shadow_dest){p->assigned >= 0 ? p->assigned : SL_MAIN, p->skipped_here};
}

int shadow_route_layers(const shadow_config *c, uint64_t scattered, shadow_dest d, int light_idx,
                        int *out)
{
    if (d.layer == SL_NONE)
        return 0;
    int n = 0;
    if (d.layer == SL_MAIN) {
        out[n++] = 0;
        if (c && c->scattered && c->reference == REFERENCE_NONE)
            for (uint64_t m = scattered; m; m &= m - 1)
                out[n++] = c->layer_scattered[__builtin_ctzll(m)];
        return n;
    }
    int caster = d.layer;
    out[n++] = c->layer_shadow[caster];
    if (!c->split_lights && !c->split_direct)
        return n;
    int nl = c->split_lights ? (c->nlights ? c->nlights : 1) : 1;
    int li = c->split_lights ? light_idx : 0;
    if (li < 0 || li >= nl)
        return n;
    const int *sp = &c->layer_split[((size_t)caster * (size_t)nl + (size_t)li) * 3];
    if (sp[0] >= 0)
        out[n++] = sp[0];
    if (c->split_direct)
        out[n++] = sp[d.direct ? 1 : 2];
    return n;
}

void shadow_route(const shadow_config *c, const shadow_path *p, film_sample *fs, shadow_dest d,
                  int light_idx, vec3 L)
{
    if (!c && d.layer == SL_MAIN) {
        /* --plain: the one layer, without the layer list. */
        film_sample_add(fs, 0, L);
        return;
    }
    int layers[SHADOW_MAX_TARGETS];
    int n = shadow_route_layers(c, p->scattered, d, light_idx, layers);
    for (int i = 0; i < n; i++)
        film_sample_add(fs, layers[i], L);
}

int shadow_splat_layers(const shadow_config *c, bool light_skips, int *out)
{
    int n = 0;
    out[n++] = 0;
    if (!c || c->reference != REFERENCE_NONE)
        return n;
    int nl = c->split_lights ? (c->nlights ? c->nlights : 1) : 1;
    for (int k = 0; k < c->ncasters; k++) {
        if (c->scattered && c->layer_scattered[k] >= 0)
            out[n++] = c->layer_scattered[k];
        if (!light_skips)
            continue;
        out[n++] = c->layer_shadow[k];
        for (int i = 0; i < nl * 3; i++) {
            int l = c->layer_split[(size_t)k * (size_t)nl * 3 + (size_t)i];
            if (l >= 0)
                out[n++] = l;
        }
    }
    return n;
}
