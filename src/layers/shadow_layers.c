#include "layers/shadow_layers.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ---- configuration ---- */

/* Splits a list of names: commas on the command line, and also separate
 * strings of a scene parameter; returns the number of items. */
static int split_list(const char *text, char items[][256], int max)
{
    int n = 0;
    const char *p = text;
    while (p && *p && n < max) {
        while (*p == ',' || *p == ' ')
            p++;
        if (!*p)
            break;
        const char *end = strchr(p, ',');
        size_t len = end ? (size_t)(end - p) : strlen(p);
        while (len > 0 && p[len - 1] == ' ')
            len--;
        if (len >= 256)
            len = 255;
        memcpy(items[n], p, len);
        items[n][len] = '\0';
        n++;
        p = end ? end + 1 : NULL;
    }
    return n;
}

/* A scene string-array parameter joined with commas. */
static char *param_joined(param_list *l, const char *name)
{
    param *p = l ? params_find(l, name) : NULL;
    if (!p || !p->strs)
        return NULL;
    size_t len = 1;
    for (size_t i = 0; i < p->count; i++)
        len += strlen(p->strs[i]) + 1;
    char *out = calloc(len, 1);
    if (!out)
        return NULL;
    for (size_t i = 0; i < p->count; i++) {
        if (i)
            strcat(out, ",");
        strcat(out, p->strs[i]);
    }
    return out;
}

static sl_status unknown_object(const scene *s, src_loc loc, const char *what, const char *name)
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
    if (loc.file)
        return error_at(loc, "%s \"%s\" is not an object of the scene; objects: %s", what, name,
                        list);
    return error_msg("%s \"%s\" is not an object of the scene; objects: %s", what, name, list);
}

static int find_caster(const shadow_config *c, const char *name)
{
    for (int i = 0; i < c->ncasters; i++)
        if (strcmp(c->caster_names[i], name) == 0)
            return i;
    int obj = scene_find_object(c->s, name);
    return obj >= 0 ? c->object_caster[obj] : -1;
}

static sl_status add_casters(shadow_config *c, const scene *s, const char *list, src_loc loc)
{
    static char items[SL_MAX_CASTERS + 1][256];
    int n = split_list(list, items, SL_MAX_CASTERS + 1);
    if (n > SL_MAX_CASTERS)
        return error_msg("at most %d casters are supported", SL_MAX_CASTERS);
    for (int i = 0; i < n; i++) {
        char *item = items[i];
        char *eq = strchr(item, '=');
        const char *members = item;
        const char *name = item;
        if (eq) {
            *eq = '\0';
            members = eq + 1;
        }
        int ci = c->ncasters;
        for (int k = 0; k < ci; k++)
            if (strcmp(c->caster_names[k], name) == 0)
                return error_msg("caster \"%s\" is named twice", name);
        c->caster_names[ci] = strdup(name);
        c->ncasters++;
        char buf[256];
        size_t ml = strlen(members);
        if (ml >= sizeof buf)
            ml = sizeof buf - 1;
        memcpy(buf, members, ml);
        buf[ml] = '\0';
        char *save = NULL;
        for (char *tok = strtok_r(buf, "+", &save); tok; tok = strtok_r(NULL, "+", &save)) {
            int obj = scene_find_object(s, tok);
            if (obj < 0)
                return unknown_object(s, loc, "caster", tok);
            if (c->object_caster[obj] >= 0 && c->object_caster[obj] != ci)
                return error_msg("object \"%s\" belongs to two casters", tok);
            c->object_caster[obj] = ci;
        }
    }
    return SL_OK;
}

sl_status shadow_config_init(shadow_config *c, const scene *s, const shadow_options *o)
{
    memset(c, 0, sizeof *c);
    c->s = s;
    c->reference_caster = -1;
    c->nlights = s->nlights;
    param_list *ip = s->integrator_params;
    src_loc loc = s->integrator.loc;
    int n = s->nobjects ? s->nobjects : 1;
    c->object_caster = malloc((size_t)n * sizeof *c->object_caster);
    c->object_catcher = calloc((size_t)n, sizeof *c->object_catcher);
    if (!c->object_caster || !c->object_catcher)
        return error_msg("out of memory");
    for (int i = 0; i < n; i++)
        c->object_caster[i] = -1;

    bool from_scene = s->integrator.kind == INTEGRATOR_SHADOW;
    char *scene_casters = from_scene ? param_joined(ip, "casters") : NULL;
    char *scene_catchers = from_scene ? param_joined(ip, "catchers") : NULL;
    char *scene_noself = from_scene ? param_joined(ip, "noselfshadow") : NULL;
    float skip = from_scene && ip ? params_get_float(ip, "skipprob", 0.5f) : 0.5f;
    const char *skip_mode =
        from_scene && ip ? params_get_string(ip, "skipmode", "random") : "random";
    int maxskips = from_scene && ip ? params_get_int(ip, "maxskips", s->integrator.maxdepth)
                                    : s->integrator.maxdepth;
    bool split_lights = from_scene && ip ? params_get_bool(ip, "splitlights", false) : false;
    bool split_direct = from_scene && ip ? params_get_bool(ip, "splitdirect", false) : false;
    bool single = from_scene && ip ? params_get_bool(ip, "singlefile", true) : true;
    if (from_scene && ip)
        params_report_unused(ip, "Integrator \"shadow\"");
    if (!(skip >= 0 && skip <= 1)) {
        free(scene_casters), free(scene_catchers), free(scene_noself);
        return error_at(loc, "skipprob must lie in [0, 1], not %g", (double)skip);
    }
    if (strcmp(skip_mode, "random") != 0 && strcmp(skip_mode, "both") != 0) {
        free(scene_casters), free(scene_catchers), free(scene_noself);
        return error_at(loc, "skipmode must be \"random\" or \"both\", not \"%s\"", skip_mode);
    }
    /* The command line overrides the scene. */
    const char *casters = o->casters ? o->casters : scene_casters;
    const char *catchers = o->catchers ? o->catchers : scene_catchers;
    const char *noself = o->noselfshadow ? o->noselfshadow : scene_noself;
    c->skip_prob = o->skip_prob >= 0 ? o->skip_prob : skip;
    c->skip_both = strcmp(o->skip_mode ? o->skip_mode : skip_mode, "both") == 0;
    c->max_skips = o->max_skips >= 0 ? o->max_skips : maxskips;
    c->split_lights = o->split_lights >= 0 ? o->split_lights : split_lights;
    c->split_direct = o->split_direct >= 0 ? o->split_direct : split_direct;
    c->single_file = o->single_file >= 0 ? o->single_file : single;
    c->channel_names = o->channel_names;
    c->scattered = o->scattered > 0;
    src_loc cl_loc = o->casters ? (src_loc){0} : loc;

    sl_status st = SL_OK;
    if (!(c->skip_prob >= 0 && c->skip_prob <= 1))
        st = error_msg("--skip-prob must lie in [0, 1], not %g", (double)c->skip_prob);
    if (st == SL_OK && o->skip_mode && strcmp(o->skip_mode, "random") != 0 &&
        strcmp(o->skip_mode, "both") != 0)
        st = error_msg("--skip-mode must be \"random\" or \"both\", not \"%s\"", o->skip_mode);
    if (st == SL_OK && casters)
        st = add_casters(c, s, casters, cl_loc);

    /* Catchers: objects; empty means every surface. */
    static char items[1024][256];
    c->all_catchers = true;
    if (st == SL_OK && catchers && *catchers) {
        int k = split_list(catchers, items, 1024);
        for (int i = 0; i < k && st == SL_OK; i++) {
            if (strcmp(items[i], "*") == 0)
                continue;
            int obj = scene_find_object(s, items[i]);
            if (obj < 0) {
                /* A caster group's name stands for its members. */
                int cg = -1;
                for (int g = 0; g < c->ncasters; g++)
                    if (strcmp(c->caster_names[g], items[i]) == 0)
                        cg = g;
                if (cg < 0) {
                    st = unknown_object(s, o->catchers ? (src_loc){0} : loc, "catcher", items[i]);
                    break;
                }
                for (int ob = 0; ob < s->nobjects; ob++)
                    if (c->object_caster[ob] == cg)
                        c->object_catcher[ob] = true;
            } else {
                c->object_catcher[obj] = true;
            }
            c->all_catchers = false;
        }
    }
    if (st == SL_OK && noself && *noself) {
        int k = split_list(noself, items, 1024);
        for (int i = 0; i < k && st == SL_OK; i++) {
            if (strcmp(items[i], "*") == 0) {
                c->noself = c->ncasters >= 64 ? ~0ull : ((1ull << c->ncasters) - 1);
                continue;
            }
            int ci = find_caster(c, items[i]);
            if (ci < 0) {
                if (scene_find_object(s, items[i]) >= 0) {
                    /* Casters chosen on the command line may leave the scene's list behind. */
                    error_warn("no-self-shadow object \"%s\" is not a caster; ignored", items[i]);
                    continue;
                }
                st = unknown_object(s, o->noselfshadow ? (src_loc){0} : loc,
                                    "no-self-shadow caster", items[i]);
                break;
            }
            c->noself |= 1ull << ci;
        }
    }
    if (st == SL_OK && o->reference) {
        const char *colon = strchr(o->reference, ':');
        if (!colon)
            st = error_msg("--reference takes invisible:NAME or blackbody:NAME, not \"%s\"",
                           o->reference);
        else if (strncmp(o->reference, "invisible", (size_t)(colon - o->reference)) == 0)
            c->reference = REFERENCE_INVISIBLE;
        else if (strncmp(o->reference, "blackbody", (size_t)(colon - o->reference)) == 0)
            c->reference = REFERENCE_BLACKBODY;
        else
            st = error_msg("--reference takes invisible:NAME or blackbody:NAME, not \"%s\"",
                           o->reference);
        if (st == SL_OK) {
            c->reference_caster = find_caster(c, colon + 1);
            if (c->reference_caster < 0) {
                /* Not among the casters: make it the only one. */
                int before = c->ncasters;
                st = add_casters(c, s, colon + 1, (src_loc){0});
                c->reference_caster = before;
            }
        }
    }
    free(scene_casters), free(scene_catchers), free(scene_noself);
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
    int obj = c->s->shapes[shape_idx].object;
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
    const shadow_filter_data *d = user;
    return shadow_caster_of_shape(d->c, d->c->s, shape_idx) != d->pass;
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
    int pass = passed_caster(c, p);
    if (pass < 0)
        return NULL;
    data->c = c;
    data->pass = pass;
    storage->accept = accept_not_passed;
    storage->user = data;
    return storage;
}

shadow_hit shadow_path_hit(const shadow_config *c, shadow_path *p, int shape_idx, rng *skip_rng,
                           bool can_branch, vec3 *beta)
{
    if (!p->altered)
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

int shadow_connect(const shadow_config *c, const shadow_path *p, const accel *a, const ray *r,
                   bool *direct)
{
    *direct = false;
    if (!p->altered || c->reference == REFERENCE_BLACKBODY)
        return accel_occluded(a, r, NULL) ? SL_NONE : SL_MAIN;
    shadow_filter_data d = {c, -1, p->encountered, 0, false};
    accel_filter f;
    int pass = passed_caster(c, p);
    if (pass >= 0 || c->reference != REFERENCE_NONE) {
        const accel_filter *pf = shadow_continuation_filter(c, p, &f, &d);
        if (accel_occluded(a, r, pf))
            return SL_NONE;
        return c->reference != REFERENCE_NONE ? SL_MAIN : pass;
    }
    f.accept = accept_blocker;
    f.user = &d;
    if (accel_occluded(a, r, &f))
        return SL_NONE;
    if (!d.crossed)
        return SL_MAIN;
    *direct = true;
    return __builtin_ctzll(d.crossed);
}

void shadow_route(const shadow_config *c, const shadow_path *p, film_sample *fs, int caster,
                  int light_idx, bool direct, vec3 L)
{
    if (caster == SL_MAIN) {
        film_sample_add(fs, 0, L);
        if (c->scattered && c->reference == REFERENCE_NONE)
            for (uint64_t m = p->scattered; m; m &= m - 1)
                film_sample_add(fs, c->layer_scattered[__builtin_ctzll(m)], L);
        return;
    }
    film_sample_add(fs, c->layer_shadow[caster], L);
    if (!c->split_lights && !c->split_direct)
        return;
    int nl = c->split_lights ? (c->nlights ? c->nlights : 1) : 1;
    int li = c->split_lights ? light_idx : 0;
    if (li < 0 || li >= nl)
        return;
    const int *sp = &c->layer_split[((size_t)caster * (size_t)nl + (size_t)li) * 3];
    if (sp[0] >= 0)
        film_sample_add(fs, sp[0], L);
    if (c->split_direct)
        film_sample_add(fs, sp[direct ? 1 : 2], L);
}
