#include "render/integrator.h"

#include "render/volume.h"
#include "shading/lights.h"
#include "shading/materials.h"
#include "shading/medium.h"
#include "shading/surface.h"

/* Everything a path carries from vertex to vertex. */
typedef struct path {
    vec3 beta; /* throughput */
    int depth;
    bool specular;  /* the last bounce was specular: no MIS for emission */
    float bsdf_pdf; /* solid-angle pdf of the last bounce, for MIS */
    vec3 prev_p;    /* the last scattering point */
    float cone;     /* ray-cone width at the last vertex (world units) */
    shadow_path sl;
    int medium;                    /* the medium the current ray travels in, -1 vacuum */
    rng *mrng;                     /* the media's own random stream (unbounded tracking loops) */
    const integrator_first *first; /* the camera ray's hit if found beforehand, until used */
} path;

static bool has_media(const integrator *it)
{
    return it->s->nmedia > 0;
}

/* Skip branches waiting to be traced (skipmode "both"): the path as it was at
 * the caster, with its ray and sampler. When full, decisions fall back to
 * the random choice, which is just as unbiased. */
#define MAX_BRANCHES 8

typedef struct branch {
    path pa;
    ray r;
    sampler smp;
} branch;

typedef struct branches {
    branch b[MAX_BRANCHES];
    int n;
} branches;

/* Stage: the closest surface along the continuation ray, with the skip
 * decision when it is a caster. */
static bool intersect_closest(const integrator *it, path *pa, const ray *r, hit *h,
                              const sampler *smp, rng *skip_rng, branches *br, integrator_stats *st)
{
    st->rays++;
    accel_filter f;
    shadow_filter_data d;
    shadow_path_segment(&pa->sl);
    const accel_filter *pf = shadow_continuation_filter(it->shadow, &pa->sl, &f, &d);
    const integrator_first *first = pf ? NULL : pa->first;
    pa->first = NULL;
    if (first ? !first->found : !accel_intersect(it->a, r, h, pf))
        return false;
    if (first)
        *h = first->h;
    switch (
        shadow_path_hit(it->shadow, &pa->sl, h->shape, skip_rng, br->n < MAX_BRANCHES, &pa->beta)) {
    case SHADOW_HIT_SCATTER:
        return true;
    case SHADOW_HIT_BOTH: {
        branch *b = &br->b[br->n++];
        *b = (branch){*pa, *r, *smp};
        shadow_path_branch(it->shadow, &b->pa.sl, h->shape);
        return true;
    }
    case SHADOW_HIT_SKIP:
        break;
    }
    /* Skipped: the same ray again, now passing all of the caster's surfaces. */
    st->rays++;
    pf = shadow_continuation_filter(it->shadow, &pa->sl, &f, &d);
    return accel_intersect(it->a, r, h, pf);
}

/* A light connection in a scene with media: the transmittance of the shadow
 * ray from medium m, per shadow-layer class, and the media's routing. */
static void route_through_media(const integrator *it, const path *pa, int m, const ray *shadow,
                                film_sample *fs, shadow_dest dest, int light_idx, vec3 L)
{
    vec3 tr[MEDIA_LAYERS_CLASSES];
    volume_transmittance_split(it->s, it->a, it->shadow, m, *shadow, pa->mrng, tr);
    media_layers_route(it->shadow, &pa->sl, fs, dest, light_idx, L, tr);
}

/* Emission found by a continuation ray: with a medium caster assigned, only
 * the part its extinction removes belongs to its layer. */
static vec3 found_emission(const integrator *it, const path *pa, vec3 L)
{
    return has_media(it) ? media_layers_emission(it->shadow, &pa->sl, L) : L;
}

/* Stage: a ray that left the scene sees the infinite light. */
static void shade_background(const integrator *it, const path *pa, const ray *r, film_sample *fs)
{
    const scene *s = it->s;
    if (s->infinite_light < 0)
        return;
    vec3 L = lights_escaped(s, r->d);
    if (v3_is_black(L))
        return;
    float w = 1;
    if (pa->depth > 0 && !pa->specular) {
        float lp = light_grid_pdf(it->lights, s, pa->prev_p, s->infinite_light) *
                   lights_infinite_pdf(s, r->d);
        w = sampling_power_heuristic(1, pa->bsdf_pdf, 1, lp);
    }
    shadow_route(it->shadow, &pa->sl, fs, shadow_emission_dest(it->shadow, &pa->sl),
                 s->lights[s->infinite_light].index,
                 found_emission(it, pa, v3_scale(v3_mul(pa->beta, L), w)));
}

/* Stage: emission of an area light that the path hits. */
static void shade_emission(const integrator *it, const path *pa, const surface *sf, const ray *r,
                           film_sample *fs)
{
    const scene *s = it->s;
    if (sf->light < 0 || (it->direct_only && pa->depth > 0 && !pa->specular))
        return;
    vec3 L = lights_area_le(s, sf->light, sf->ng, v3_neg(r->d));
    if (v3_is_black(L))
        return;
    float w = 1;
    if (pa->depth > 0 && !pa->specular) {
        /* The selection pdf next-event estimation had at the last vertex. */
        float lp = light_grid_pdf(it->lights, s, pa->prev_p, sf->light) *
                   lights_area_pdf(s, sf->light, pa->prev_p, sf->p, sf->ng);
        w = sampling_power_heuristic(1, pa->bsdf_pdf, 1, lp);
    }
    shadow_route(it->shadow, &pa->sl, fs, shadow_emission_dest(it->shadow, &pa->sl),
                 s->lights[sf->light].index,
                 found_emission(it, pa, v3_scale(v3_mul(pa->beta, L), w)));
}

/* Stage: next-event estimation, one light chosen for the shading point
 * (light_grid) with ul, a point on it with u, with MIS. */
static inline void connect_light(const integrator *it, const path *pa, const surface *sf,
                                 const bsdf *b, vec3 wo, float ul, vec2 u, film_sample *fs,
                                 integrator_stats *st)
{
    const scene *s = it->s;
    float sel;
    int l = light_grid_select(it->lights, s, sf->p, ul, &sel);
    if (l < 0 || !(sel > 0))
        return;
    light_sample ls;
    if (!lights_sample(s, l, sf, u, &ls))
        return;
    vec3 f = v3_scale(bsdf_f(b, wo, ls.wi), v3_absdot(ls.wi, sf->ns));
    if (v3_is_black(f))
        return;
    st->shadow_rays++;
    shadow_dest dest = shadow_connection_dest(it->shadow, &pa->sl, it->a, &ls.shadow);
    if (dest.layer == SL_NONE) {
        st->zero_connections++;
        return;
    }
    float w = 1;
    if (!ls.delta && !it->direct_only)
        w = sampling_power_heuristic(1, ls.pdf * sel, 1, bsdf_pdf(b, wo, ls.wi));
    vec3 L = v3_scale(v3_mul(v3_mul(pa->beta, f), ls.L), w / (ls.pdf * sel));
    if (has_media(it))
        route_through_media(it, pa, volume_medium_after(s, sf, ls.wi, pa->medium), &ls.shadow, fs,
                            dest, s->lights[l].index, L);
    else
        shadow_route(it->shadow, &pa->sl, fs, dest, s->lights[l].index, L);
}

/* connect_light with the sampler's next values. */
static inline void shade_direct(const integrator *it, const path *pa, const surface *sf,
                                const bsdf *b, vec3 wo, sampler *smp, film_sample *fs,
                                integrator_stats *st)
{
    float ul = sampler_1d(smp);
    vec2 u = sampler_2d(smp);
    connect_light(it, pa, sf, b, wo, ul, u, fs, st);
}

/* Stage: the next direction, by BSDF sampling, in two steps: drawing it
 * (false ends the path) and taking it (false ends the path too). */
static inline bool draw_continuation(const integrator *it, const bsdf *b, vec3 wo, sampler *smp,
                                     bsdf_sample *bs)
{
    float ul = sampler_1d(smp);
    vec2 u = sampler_2d(smp);
    if (!bsdf_sample_f(b, wo, ul, u, bs))
        return false;
    return !(it->direct_only && !bs->specular);
}

static inline bool take_continuation(path *pa, const surface *sf, const bsdf_sample *bs, ray *r)
{
    pa->beta = v3_scale(v3_mul(pa->beta, bs->f), v3_absdot(bs->wi, sf->ns) / bs->pdf);
    pa->specular = bs->specular;
    pa->bsdf_pdf = bs->pdf;
    pa->prev_p = sf->p;
    *r = surface_spawn(sf, bs->wi);
    return v3_is_finite(pa->beta) && !v3_is_black(pa->beta);
}

static inline bool sample_continuation(const integrator *it, path *pa, const surface *sf,
                                       const bsdf *b, vec3 wo, sampler *smp, ray *r)
{
    bsdf_sample bs;
    return draw_continuation(it, b, wo, smp, &bs) && take_continuation(pa, sf, &bs, r);
}

/* Stages: the light connection (at a vertex with a non-specular lobe) and
 * the next direction; false ends the path. The sample values are drawn in
 * the stages' order, but the direction is computed first: its chain of
 * divisions and square roots then overlaps the connection's work instead of
 * waiting for it (the connection reads nothing that taking the direction
 * changes). Cornell box: 5% less time for the same instructions. */
static inline bool scatter(const integrator *it, path *pa, const surface *sf, const bsdf *b,
                           vec3 wo, sampler *smp, ray *r, film_sample *fs, integrator_stats *st)
{
    bool direct = bsdf_has_nonspecular(b);
    float ul = 0.0f;
    vec2 u = v2(0.0f, 0.0f);
    if (direct) {
        ul = sampler_1d(smp);
        u = sampler_2d(smp);
    }
    bsdf_sample bs;
    bool go = draw_continuation(it, b, wo, smp, &bs);
    if (direct)
        connect_light(it, pa, sf, b, wo, ul, u, fs, st);
    return go && take_continuation(pa, sf, &bs, r);
}

/* ---- volumetric stages (scenes with media) ---- */

/* What the continuation ray met. */
typedef enum segment_event {
    EVENT_ESCAPED, /* left the scene */
    EVENT_SURFACE, /* the closest surface, after its skip decision */
    EVENT_MEDIUM,  /* a scattering point in the medium before any surface */
    EVENT_ABSORBED /* the medium took the path */
} segment_event;

/* The segment of r up to tmax in the path's medium, as the shadow layers
 * see that medium (media_layers: the skip decision is made here): true with
 * *t at a scattering event. */
static bool sample_segment(const integrator *it, path *pa, const ray *r, float tmax, float *t,
                           rng *skip_rng)
{
    const medium *m = &it->s->media[pa->medium];
    ray seg = *r;
    seg.tmax = tmax;
    switch (media_layers_segment(it->shadow, &pa->sl, pa->medium, skip_rng, &pa->beta)) {
    case MEDIA_REAL:
        return medium_sample(m, &seg, pa->mrng, &pa->beta, t);
    case MEDIA_VACUUM:
        return false;
    case MEDIA_ASSIGNED:
        media_layers_carry(&pa->sl, medium_transmittance(m, &seg, pa->mrng));
        return false;
    case MEDIA_ABSORBING:
        pa->beta = v3_mul(pa->beta, medium_transmittance(m, &seg, pa->mrng));
        return false;
    }
    return false;
}

/* Stage (media): the continuation ray through the current medium. Distance
 * sampling runs up to the closest surface before that surface's skip
 * decision, so a ray that scatters in the medium first never decides on a
 * caster it does not reach; after a skip the medium is sampled on from the
 * skipped hit. *t is the medium event's ray parameter. */
static segment_event intersect_volume(const integrator *it, path *pa, ray *r, hit *h, float *t,
                                      const sampler *smp, rng *skip_rng, branches *br,
                                      integrator_stats *st)
{
    shadow_path_segment(&pa->sl);
    for (;;) {
        st->rays++;
        accel_filter f;
        shadow_filter_data d;
        const accel_filter *pf = shadow_continuation_filter(it->shadow, &pa->sl, &f, &d);
        bool found = accel_intersect(it->a, r, h, pf);
        if (pa->medium >= 0 && sample_segment(it, pa, r, found ? h->t : INFINITY, t, skip_rng))
            return v3_is_black(pa->beta) ? EVENT_ABSORBED : EVENT_MEDIUM;
        if (v3_is_black(pa->beta))
            return EVENT_ABSORBED;
        if (!found)
            return EVENT_ESCAPED;
        switch (shadow_path_hit(it->shadow, &pa->sl, h->shape, skip_rng, br->n < MAX_BRANCHES,
                                &pa->beta)) {
        case SHADOW_HIT_SCATTER:
            return EVENT_SURFACE;
        case SHADOW_HIT_BOTH: {
            branch *b = &br->b[br->n++];
            *b = (branch){*pa, *r, *smp};
            b->r.tmin = h->t; /* the medium before the hit is already accounted for */
            shadow_path_branch(it->shadow, &b->pa.sl, h->shape);
            return EVENT_SURFACE;
        }
        case SHADOW_HIT_SKIP:
            break;
        }
        /* Skipped: on along the same ray, passing the caster's surfaces. */
        r->tmin = h->t;
    }
}

/* Stage (media): next-event estimation from a point in a medium, the phase
 * function in place of the BSDF, MIS with phase sampling. */
static void shade_medium_direct(const integrator *it, const path *pa, vec3 p, vec3 d_in, float g,
                                sampler *smp, film_sample *fs, integrator_stats *st)
{
    const scene *s = it->s;
    float ul = sampler_1d(smp);
    vec2 u = sampler_2d(smp);
    float sel;
    int l = light_grid_select(it->lights, s, p, ul, &sel);
    if (l < 0 || !(sel > 0))
        return;
    surface at = {.p = p, .shape = -1, .material = -1, .object = -1, .light = -1};
    light_sample ls;
    if (!lights_sample(s, l, &at, u, &ls))
        return;
    float ph = medium_hg(g, v3_dot(d_in, ls.wi));
    if (!(ph > 0))
        return;
    st->shadow_rays++;
    shadow_dest dest = shadow_connection_dest(it->shadow, &pa->sl, it->a, &ls.shadow);
    if (dest.layer == SL_NONE) {
        st->zero_connections++;
        return;
    }
    float w = ls.delta || it->direct_only ? 1 : sampling_power_heuristic(1, ls.pdf * sel, 1, ph);
    vec3 L = v3_scale(v3_mul(pa->beta, ls.L), ph * w / (ls.pdf * sel));
    route_through_media(it, pa, pa->medium, &ls.shadow, fs, dest, s->lights[l].index, L);
}

/* Stage (media): the next direction at a medium vertex, by the phase function
 * (its value equals its pdf, so the throughput does not change). */
static void sample_phase(path *pa, vec3 p, vec3 d_in, float g, sampler *smp, ray *r)
{
    float pdf;
    vec3 wi = medium_hg_sample(g, d_in, sampler_2d(smp), &pdf);
    pa->specular = false;
    pa->bsdf_pdf = pdf;
    pa->prev_p = p;
    *r = (ray){p, wi, 0.0f, INFINITY};
}

/* Stage: Russian roulette past depth 2, where max(beta) is below rrthreshold
 * (pbrt-v3's parameter). A path survives with probability min(1, 2 max(beta))
 * (at least 5% end, against lossless loops), so survivors weigh about 0.5 or
 * more. pbrt-v3 starts after depth 3 with survival max(beta); on the Cornell
 * box at 16 spp this rule has 5% less MSE (13% without light edges) for 1%
 * fewer instructions (docs/BENCHMARKS.md, seventh session). */
static bool survive_roulette(const integrator *it, path *pa, sampler *smp)
{
    float u = sampler_1d(smp);
    float m = v3_max_comp(pa->beta);
    if (pa->depth <= 2 || !(m < it->rrthreshold))
        return true;
    float q = sl_maxf(0.05f, 1 - 2 * m);
    if (u < q)
        return false;
    pa->beta = v3_scale(pa->beta, 1 / (1 - q));
    return true;
}

/* Surfaces without material a path may cross, against loops. */
#define MAX_PASSTHROUGH 64

/* Follows one path through a scene with media (the camera's or a skip
 * branch) to its end: trace_path's stages, with medium vertices between
 * surfaces. Medium boundaries (surfaces without material) are passed without
 * counting as bounces at any depth, as pbrt-v3 documents. */
static void trace_volume_path(const integrator *it, path *pa, ray r, sampler *smp, rng *skip_rng,
                              branches *br, film_sample *fs, integrator_stats *st)
{
    const scene *s = it->s;
    int passes = 0; /* medium boundaries crossed */
    for (;;) {
        hit h;
        float t;
        segment_event ev = intersect_volume(it, pa, &r, &h, &t, smp, skip_rng, br, st);
        if (ev == EVENT_ABSORBED)
            break;
        if (ev == EVENT_ESCAPED) {
            shade_background(it, pa, &r, fs);
            break;
        }
        if (ev == EVENT_MEDIUM) {
            if (pa->depth >= it->maxdepth)
                break;
            const medium *m = &s->media[pa->medium];
            vec3 p = v3_madd(r.o, r.d, t), d_in = v3_norm(r.d);
            pa->cone += it->pixel_spread * t * v3_len(r.d);
            shadow_path_medium_vertex(it->shadow, &pa->sl, m->object);
            shade_medium_direct(it, pa, p, d_in, m->g, smp, fs, st);
            if (it->direct_only)
                break;
            sample_phase(pa, p, d_in, m->g, smp, &r);
            pa->depth++;
            if (!survive_roulette(it, pa, smp))
                break;
            continue;
        }
        if (shadow_path_absorbed(&pa->sl))
            break; /* blackbody reference: the caster takes the path */
        surface sf;
        surface_from_hit_shading(s, &r, &h, &sf);
        shade_emission(it, pa, &sf, &r, fs);
        pa->cone += it->pixel_spread * h.t;
        bsdf b;
        vec3 wo = v3_neg(r.d);
        if (!materials_bsdf_at(s, &sf, pa->cone, &b)) {
            if (++passes > MAX_PASSTHROUGH)
                break;
            pa->medium = volume_medium_after(s, &sf, r.d, pa->medium);
            r = surface_spawn(&sf, r.d);
            continue;
        }
        if (pa->depth >= it->maxdepth)
            break;
        shadow_path_vertex(it->shadow, &pa->sl, sf.shape);
        if (bsdf_has_nonspecular(&b))
            shade_direct(it, pa, &sf, &b, wo, smp, fs, st);
        if (!sample_continuation(it, pa, &sf, &b, wo, smp, &r))
            break;
        pa->medium = volume_medium_after(s, &sf, r.d, pa->medium);
        pa->depth++;
        if (!survive_roulette(it, pa, smp))
            break;
    }
}

/* Follows one path (the camera's or a skip branch) to its end. */
static void trace_path(const integrator *it, path *pa, ray r, sampler *smp, rng *skip_rng,
                       branches *br, film_sample *fs, integrator_stats *st)
{
    if (has_media(it)) {
        trace_volume_path(it, pa, r, smp, skip_rng, br, fs, st);
        return;
    }
    const scene *s = it->s;
    int passes = 0; /* surfaces without material crossed */
    for (;;) {
        hit h;
        if (!intersect_closest(it, pa, &r, &h, smp, skip_rng, br, st)) {
            shade_background(it, pa, &r, fs);
            break;
        }
        if (shadow_path_absorbed(&pa->sl))
            break; /* blackbody reference: the caster takes the path */
        surface sf;
        surface_from_hit_shading(s, &r, &h, &sf);
        if (sf.light >= 0) /* tested here: the call is not inlined */
            shade_emission(it, pa, &sf, &r, fs);
        if (pa->depth >= it->maxdepth)
            break;
        bsdf b;
        vec3 wo = v3_neg(r.d);
        /* A ray cone grows by the pixel's spread along every segment; enough for
         * texture filtering without full ray differentials. */
        pa->cone += it->pixel_spread * h.t;
        if (!materials_bsdf_at(s, &sf, pa->cone, &b)) {
            if (++passes > MAX_PASSTHROUGH)
                break;
            r = surface_spawn(&sf, r.d);
            continue;
        }
        shadow_path_vertex(it->shadow, &pa->sl, sf.shape);
        if (!scatter(it, pa, &sf, &b, wo, smp, &r, fs, st))
            break;
        pa->depth++;
        if (!survive_roulette(it, pa, smp))
            break;
    }
}

void integrator_trace(const integrator *it, ray r, float w, const integrator_first *first,
                      sampler *smp, rng *skip_rng, film_sample *fs, integrator_stats *st)
{
    path pa = {.beta = v3s(w), .depth = 0, .specular = false, .bsdf_pdf = 0};
    shadow_path_init(&pa.sl);
    /* The media's stream is seeded from the skip stream's state without
     * advancing it, on a sequence of its own. */
    rng mrng = {0, 1};
    if (has_media(it))
        rng_seed(&mrng, skip_rng->inc ^ 0x6d656469756d73ull, skip_rng->state);
    pa.medium = it->s->camera_medium;
    pa.mrng = &mrng;
    pa.first = has_media(it) ? NULL : first;
    st->paths++;
    branches br;
    br.n = 0;
    trace_path(it, &pa, r, smp, skip_rng, &br, fs, st);
    st->length_hist[pa.depth < INTEGRATOR_LENGTH_BINS - 1 ? pa.depth
                                                          : INTEGRATOR_LENGTH_BINS - 1]++;
    /* Skip branches, last first; they may not branch again (they have a caster
     * assigned), so this ends. */
    while (br.n > 0) {
        branch *b = &br.b[--br.n];
        path bp = b->pa;
        sampler bs = b->smp;
        trace_path(it, &bp, b->r, &bs, skip_rng, &br, fs, st);
    }
}
