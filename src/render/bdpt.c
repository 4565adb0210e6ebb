#include "render/bdpt.h"

#include <stdlib.h>
#include <string.h>

#include "base/sampling.h"
#include "layers/path_layer.h"
#include "shading/lights.h"
#include "shading/materials.h"
#include "shading/surface.h"

typedef enum vkind { VK_CAMERA, VK_LIGHT, VK_SURFACE } vkind;

/* A sub-path vertex. Densities are per unit area at the vertex (per unit
 * solid angle for distant and infinite lights, which are directions):
 * pdf_fwd as its own sub-path generated it, pdf_rev as the other direction
 * would have. */
typedef struct bdpt_vertex {
    vkind kind;
    bool delta;    /* scattered by a specular lobe */
    bool infinite; /* distant or infinite light: a direction, not a point */
    bool has_bsdf;
    int light;  /* VK_LIGHT: the light; VK_SURFACE: the surface's area light or -1 */
    vec3 p, ng; /* ng: unit geometric normal; 0 for points (camera, point lights) */
    vec3 dir;   /* infinite: unit direction from the scene towards the light */
    vec3 wo;    /* surface: unit direction towards the previous vertex of its sub-path */
    vec3 beta;
    float pdf_fwd, pdf_rev;
    int shape;    /* the surface's (an area light's), -1 */
    bool has_nee; /* camera vertex: nee_l, nee_u hold its light sample's numbers */
    float nee_l;
    vec2 nee_u;
    uint64_t cross_in; /* casters the segment to this vertex passed */
    shadow_path sl;    /* camera sub-paths: the shadow state after this vertex */
    surface sf;
    bsdf b;
} vertex;

static inline float sq(float x)
{
    return x * x;
}

static inline float remap0(float p)
{
    return p != 0 ? p : 1;
}

static bool on_surface(const vertex *v)
{
    return v3_len2(v->ng) > 0;
}

static bool is_light(const vertex *v)
{
    return v->kind == VK_LIGHT || (v->kind == VK_SURFACE && v->light >= 0);
}

static bool is_delta_light(const scene *s, const vertex *v)
{
    if (!is_light(v))
        return false;
    light_kind k = s->lights[v->light].kind;
    return k == LIGHT_POINT || k == LIGHT_SPOT || k == LIGHT_DISTANT;
}

/* Unit direction from a to b and the squared distance (1 with a direction). */
static vec3 dir_between(const vertex *a, const vertex *b, float *dist2)
{
    if (b->infinite) {
        *dist2 = 1;
        return b->dir;
    }
    if (a->infinite) {
        *dist2 = 1;
        return v3_neg(a->dir);
    }
    vec3 d = v3_sub(b->p, a->p);
    *dist2 = v3_len2(d);
    return *dist2 > 0 ? v3_scale(d, 1 / sqrtf(*dist2)) : v3s(0);
}

/* A solid-angle density at a, of the direction towards b, as a density per
 * unit area at b. */
static float convert(float pdf, const vertex *a, const vertex *b)
{
    if (b->infinite)
        return pdf;
    float d2;
    vec3 w = dir_between(a, b, &d2);
    if (!(d2 > 0))
        return 0;
    if (on_surface(b))
        pdf *= v3_absdot(b->ng, w);
    return pdf / d2;
}

/* The light's own emission densities at v towards w. */
static void emission_pdf(const scene *s, const vertex *v, vec3 w, float *pos, float *dir)
{
    lights_emission_pdf(s, v->light, v->ng, w, pos, dir);
}

/* Density of a light sub-path starting at light vertex v (towards next). */
static float pdf_light_origin(const scene *s, const vertex *v, const vertex *next)
{
    float sel = lights_select_pdf(s, v->light), pos, dir, d2;
    vec3 w = dir_between(v, next, &d2);
    emission_pdf(s, v, w, &pos, &dir);
    return sel * (v->infinite ? dir : pos);
}

/* Density at next of light v emitting towards it. */
static float pdf_light(const scene *s, const vertex *v, const vertex *next)
{
    float pos, dir, d2;
    vec3 w = dir_between(v, next, &d2);
    emission_pdf(s, v, w, &pos, &dir);
    float pdf = v->infinite ? pos : (d2 > 0 ? dir / d2 : 0);
    if (on_surface(next))
        pdf *= v3_absdot(next->ng, w);
    return pdf;
}

/* Density at next of the sub-path scattering at v, arrived from prev. */
static float pdf_scatter(const bdpt_ctx *c, const vertex *v, const vertex *prev, const vertex *next)
{
    const scene *s = c->it->s;
    if (v->kind == VK_LIGHT)
        return pdf_light(s, v, next);
    float d2;
    vec3 wn = dir_between(v, next, &d2);
    if (v->kind == VK_CAMERA) {
        float pos, dir;
        camera_pdf(c->cam, wn, &pos, &dir);
        return convert(dir, v, next);
    }
    if (!v->has_bsdf || !prev)
        return 0;
    vec3 wp = dir_between(v, prev, &d2);
    return convert(bsdf_pdf(&v->b, wp, wn), v, next);
}

/* BSDF value at surface vertex v from its sub-path's previous vertex to
 * direction wi; light sub-paths transport importance: the adjoint BSDF
 * (arguments swapped, which holds the refraction's radiance factor right)
 * with the shading-normal correction of Veach (5.19). */
static vec3 vertex_f(const vertex *v, vec3 wi, bool light_side)
{
    if (!light_side)
        return bsdf_f(&v->b, v->wo, wi);
    vec3 f = bsdf_f(&v->b, wi, v->wo);
    float den = v3_absdot(v->wo, v->ng) * v3_absdot(wi, v->sf.ns);
    if (!(den > 0))
        return v3s(0);
    return v3_scale(f, v3_absdot(v->wo, v->sf.ns) * v3_absdot(wi, v->ng) / den);
}

static bool connectible(const vertex *v)
{
    if (v->kind == VK_SURFACE)
        return v->has_bsdf && bsdf_has_nonspecular(&v->b);
    return true;
}

static void vertex_clear(vertex *v, vkind k)
{
    v->kind = k;
    v->delta = v->infinite = v->has_bsdf = false;
    v->light = -1;
    v->p = v->ng = v->dir = v->wo = v->beta = v3s(0);
    v->pdf_fwd = v->pdf_rev = 0;
    v->shape = -1;
    v->cross_in = 0;
    v->has_nee = false;
    shadow_path_init(&v->sl);
    v->b.n = 0;
}

/* The shape of light l's surface, -1 for lights that are not surfaces. */
static int light_shape(const scene *s, int l)
{
    return s->lights[l].kind == LIGHT_AREA ? s->lights[l].shape : -1;
}

/* The closest hit of a camera sub-path's ray. With shadow layers it makes
 * the path tracer's skip decisions (the throughput takes the decision's
 * weight) and records in *cross the casters the ray passed. */
static bool closest_hit(const bdpt_ctx *c, const shadow_config *cfg, shadow_path *sl, const ray *r,
                        hit *h, rng *skip_rng, vec3 *beta, uint64_t *cross, integrator_stats *st)
{
    accel_filter f;
    shadow_filter_data fd;
    shadow_path_segment(sl);
    const accel_filter *pf = shadow_continuation_filter(cfg, sl, &f, &fd);
    bool found = accel_intersect(c->it->a, r, h, pf);
    *cross |= shadow_filter_crossed(pf, &fd, found ? h->t : INFINITY);
    if (!found || shadow_path_hit(cfg, sl, h->shape, skip_rng, false, beta) != SHADOW_HIT_SKIP)
        return found;
    /* Skipped: the same ray again, passing the caster's surfaces. */
    *cross |= 1ull << shadow_caster_of_shape(cfg, c->it->s, h->shape);
    st->rays++;
    pf = shadow_continuation_filter(cfg, sl, &f, &fd);
    found = accel_intersect(c->it->a, r, h, pf);
    *cross |= shadow_filter_crossed(pf, &fd, found ? h->t : INFINITY);
    return found;
}

/* The closest hit of a light sub-path's ray: its skip decisions (lw, see
 * layers/path_layer) and in *cross the casters the ray passed. */
static bool light_hit(const bdpt_ctx *c, path_layer_light *lw, const ray *r, hit *h, vec3 *beta,
                      uint64_t *cross, integrator_stats *st)
{
    accel_filter f;
    shadow_filter_data fd;
    const accel_filter *pf = path_layer_light_filter(lw, &f, &fd);
    bool found = accel_intersect(c->it->a, r, h, pf);
    *cross |= shadow_filter_crossed(pf, &fd, found ? h->t : INFINITY);
    if (!found || !path_layer_light_hit(lw, h->shape, beta))
        return found;
    /* Passed: the same ray again, through the caster's surfaces. */
    *cross |= 1ull << lw->assigned;
    st->rays++;
    pf = path_layer_light_filter(lw, &f, &fd);
    found = accel_intersect(c->it->a, r, h, pf);
    *cross |= shadow_filter_crossed(pf, &fd, found ? h->t : INFINITY);
    return found;
}

/* Extends a sub-path from path[n-1] along r: vertices until maxv, the end of
 * the path, or a surface that does not scatter. pdf: solid-angle density of
 * r's direction (per unit area at the first vertex for distant and
 * infinite lights). Returns the new vertex count. Surfaces without material
 * are passed, as by the path tracer; emitting ones become vertices. */
static int walk(const bdpt_ctx *c, ray r, vec3 beta, float pdf, sampler *smp, rng *skip_rng,
                path_layer_light *lw, vertex *path, int n, int maxv, integrator_stats *st)
{
    bool from_camera = !lw;
    const integrator *it = c->it;
    const scene *s = it->s;
    const shadow_config *cfg = from_camera ? it->shadow : NULL;
    shadow_path sl = path[n - 1].sl;
    uint64_t cross = 0;
    float pdf_fwd = pdf, cone = 0;
    float m0 = v3_max_comp(beta), rr_scale = m0 > 0 ? 1 / m0 : 0;
    int passes = 0;
    while (n < maxv) {
        hit h;
        st->rays++;
        vertex *prev = &path[n - 1];
        bool found = from_camera ? closest_hit(c, cfg, &sl, &r, &h, skip_rng, &beta, &cross, st)
                                 : light_hit(c, lw, &r, &h, &beta, &cross, st);
        if (!found) {
            if (from_camera && s->infinite_light >= 0) {
                vertex *v = &path[n++];
                vertex_clear(v, VK_LIGHT);
                v->cross_in = cross;
                v->infinite = true;
                v->light = s->infinite_light;
                v->dir = r.d;
                v->p = v3_add(r.o, r.d);
                v->beta = beta;
                v->pdf_fwd = pdf_fwd;
            }
            break;
        }
        if (shadow_path_absorbed(&sl))
            break; /* black-body reference: the caster takes the path */
        vertex *v = &path[n];
        vertex_clear(v, VK_SURFACE);
        surface_from_hit(s, &r, &h, &v->sf);
        const surface *sf = &v->sf;
        if (from_camera)
            cone += it->pixel_spread * h.t;
        surface_ctx sc = {sf->p, sf->ng, sf->ns, sf->dpdu, sf->uv, sf->dpdv, cone};
        v->has_bsdf = materials_bsdf(s, sf->material, &sc, &v->b);
        if (!v->has_bsdf && sf->light < 0) {
            if (++passes > 64)
                break;
            r = surface_spawn(sf, r.d);
            continue;
        }
        v->p = sf->p;
        v->ng = sf->ng;
        v->light = sf->light;
        v->wo = v3_neg(r.d);
        v->beta = beta;
        v->pdf_fwd = convert(pdf_fwd, prev, v);
        v->shape = sf->shape;
        v->cross_in = cross;
        cross = 0;
        if (v->has_bsdf)
            shadow_path_vertex(cfg, &sl, sf->shape);
        v->sl = sl;
        n++;
        if (n >= maxv || !v->has_bsdf)
            break;
        /* The light sample of strategy s = 1 here takes the sampler's numbers
         * where the path tracer's next-event estimation takes them, before
         * the BSDF's: low dimensions of a Halton or Sobol sampler are the
         * well-stratified ones (later ones doubled the variance of direct
         * shadows on shadow.pbrt). */
        if (from_camera && bsdf_has_nonspecular(&v->b)) {
            v->has_nee = true;
            v->nee_l = sampler_1d(smp);
            v->nee_u = sampler_2d(smp);
        }
        float ul = sampler_1d(smp);
        vec2 u = sampler_2d(smp);
        bsdf_sample bs;
        if (!bsdf_sample_f(&v->b, v->wo, ul, u, &bs))
            break;
        vec3 f = bs.f;
        if (!from_camera && !bs.specular) {
            f = vertex_f(v, bs.wi, true);
        } else if (!from_camera) {
            /* The importance of a refraction lacks the radiance factor. */
            float den = v3_absdot(v->wo, v->ng) * v3_absdot(bs.wi, sf->ns);
            float k = v3_absdot(v->wo, sf->ns) * v3_absdot(bs.wi, v->ng) / den;
            f = den > 0 ? v3_scale(bs.f, k / bs.eta_scale) : v3s(0);
        }
        beta = v3_scale(v3_mul(beta, f), v3_absdot(bs.wi, sf->ns) / bs.pdf);
        pdf_fwd = bs.pdf;
        float pdf_rev = bsdf_pdf(&v->b, bs.wi, v->wo);
        if (bs.specular) {
            v->delta = true;
            pdf_fwd = pdf_rev = 0;
        }
        prev->pdf_rev = convert(pdf_rev, v, prev);
        if (!v3_is_finite(beta) || v3_is_black(beta))
            break;
        /* Russian roulette by pbrt-v3's rule (past depth 3, survival max(beta)),
         * on the throughput relative to the start (light paths carry power).
         * The densities of MIS leave it out: the weights still sum to 1, each
         * strategy stays unbiased. */
        float uq = sampler_1d(smp), m = v3_max_comp(beta) * rr_scale;
        if (n - 1 > 3 && m < it->rrthreshold) {
            float q = sl_maxf(0.05f, 1 - m);
            if (uq < q)
                break;
            beta = v3_scale(beta, 1 / (1 - q));
        }
        r = surface_spawn(sf, bs.wi);
    }
    return n;
}

/* The camera sub-path: vertex 0 on the lens, then the walk. */
static int camera_subpath(const bdpt_ctx *c, ray r, float w, sampler *smp, rng *skip_rng,
                          vertex *path, int maxv, integrator_stats *st)
{
    vertex *v = &path[0];
    vertex_clear(v, VK_CAMERA);
    v->p = r.o;
    v->beta = v3s(w);
    float pos, dir;
    camera_pdf(c->cam, r.d, &pos, &dir);
    return walk(c, r, v->beta, dir, smp, skip_rng, NULL, path, 1, maxv, st);
}

/* The light sub-path: a light chosen by power, a ray leaving it, the walk. */
static int light_subpath(const bdpt_ctx *c, sampler *smp, path_layer_light *lw, vertex *path,
                         int maxv, integrator_stats *st)
{
    const scene *s = c->it->s;
    float ul = sampler_1d(smp);
    vec2 up = sampler_2d(smp), ud = sampler_2d(smp);
    if (maxv < 1)
        return 0;
    float sel;
    int l = lights_select(s, ul, &sel);
    if (l < 0 || !(sel > 0))
        return 0;
    light_emission e;
    if (!lights_sample_emission(s, l, up, ud, &e))
        return 0;
    vertex *v = &path[0];
    vertex_clear(v, VK_LIGHT);
    v->light = l;
    v->shape = light_shape(s, l);
    light_kind k = s->lights[l].kind;
    v->infinite = k == LIGHT_DISTANT || k == LIGHT_INFINITE;
    v->p = e.r.o;
    if (v->infinite)
        v->dir = v3_neg(e.r.d);
    else if (k == LIGHT_AREA)
        v->ng = e.n;
    v->sf.p = v->p;
    v->sf.ng = v->sf.ns = v3_len2(e.n) > 0 ? e.n : e.r.d;
    v->beta = v3_scale(e.Le, 1 / (sel * e.pdf_pos));
    v->pdf_fwd = sel * (v->infinite ? (k == LIGHT_DISTANT ? 0 : e.pdf_dir) : e.pdf_pos);
    float cos_l = k == LIGHT_AREA ? v3_absdot(e.n, e.r.d) : 1;
    vec3 beta = v3_scale(v->beta, cos_l / e.pdf_dir);
    /* From a direction the first vertex's density is the disk's, per unit area. */
    float pdf = v->infinite ? e.pdf_pos : e.pdf_dir;
    return walk(c, e.r, beta, pdf, smp, NULL, lw, path, 1, maxv, st);
}

/* Emitted radiance of light vertex v towards the vertex `to`. */
static vec3 emitted(const scene *s, const vertex *v, const vertex *to)
{
    if (v->infinite)
        return s->lights[v->light].kind == LIGHT_INFINITE
                   ? lights_infinite_le(&s->lights[v->light], v->dir)
                   : v3s(0);
    if (v->light < 0 || s->lights[v->light].kind != LIGHT_AREA)
        return v3s(0);
    float d2;
    vec3 w = dir_between(v, to, &d2);
    return lights_area_le(s, v->light, v->ng, w);
}

/* The power-heuristic weight of strategy (s, t), Veach's ratio recursion;
 * `sampled` replaces the light endpoint (s = 1) or the camera endpoint
 * (t = 1). The densities of the connection's end vertices and their
 * neighbours are those of the joined path. With shadow layers, factor[t']
 * multiplies the density of the strategy with t' camera vertices: its skip
 * decisions' probabilities, 0 if it cannot make the path in its layer
 * (path_layer); NULL: all 1. */
static float mis_weight(const bdpt_ctx *c, const vertex *lv, const vertex *cv,
                        const vertex *sampled, int s, int t, const float *factor)
{
    if (s + t == 2)
        return 1;
    const scene *sc = c->it->s;
    const vertex *qs = s > 0 ? (s == 1 ? sampled : &lv[s - 1]) : NULL;
    const vertex *pt = t == 1 ? sampled : &cv[t - 1];
    const vertex *qsm = s > 1 ? &lv[s - 2] : NULL, *ptm = t > 1 ? &cv[t - 2] : NULL;
    float pt_rev = s > 0 ? pdf_scatter(c, qs, qsm, pt) : pdf_light_origin(sc, pt, ptm);
    float ptm_rev = 0, qs_rev = 0, qsm_rev = 0;
    if (ptm)
        ptm_rev = s > 0 ? pdf_scatter(c, pt, qs, ptm) : pdf_light(sc, pt, ptm);
    if (qs)
        qs_rev = pdf_scatter(c, pt, ptm, qs);
    if (qsm)
        qsm_rev = pdf_scatter(c, qs, pt, qsm);

    float sum = 0, r = 1;
    for (int i = t - 1; i > 0; i--) {
        float rev = i == t - 1 ? pt_rev : i == t - 2 ? ptm_rev : cv[i].pdf_rev;
        r *= sq(remap0(rev) / remap0(cv[i].pdf_fwd));
        bool di = i == t - 1 ? false : cv[i].delta;
        if (!di && !cv[i - 1].delta)
            sum += factor ? r * sq(factor[i] / factor[t]) : r;
    }
    r = 1;
    for (int i = s - 1; i >= 0; i--) {
        const vertex *v = i == s - 1 ? qs : &lv[i];
        float rev = i == s - 1 ? qs_rev : i == s - 2 ? qsm_rev : lv[i].pdf_rev;
        r *= sq(remap0(rev) / remap0(v->pdf_fwd));
        bool di = i == s - 1 ? false : lv[i].delta;
        bool dprev = i > 0 ? (i - 1 == s - 1 ? false : lv[i - 1].delta)
                           : is_delta_light(sc, s == 1 ? sampled : &lv[0]);
        if (!di && !dprev)
            sum += factor ? r * sq(factor[s + t - i] / factor[t]) : r;
    }
    return 1 / (1 + sum);
}

/* A visibility test between two points of the joined path. */
static bool unoccluded(const bdpt_ctx *c, const vertex *from, const vertex *to,
                       integrator_stats *st)
{
    st->shadow_rays++;
    ray r;
    if (to->infinite)
        r = surface_spawn_inf(&from->sf, to->dir, INFINITY);
    else
        r = surface_spawn_to(&from->sf, to->p, to->ng);
    bool ok = !accel_occluded(c->it->a, &r, NULL);
    if (!ok)
        st->zero_connections++;
    return ok;
}

static float filter_1d(const filter_desc *f, float d, float r)
{
    float a = fabsf(d);
    if (!(a < r))
        return 0;
    switch (f->kind) {
    case FILTER_BOX:
        return 1;
    case FILTER_TRIANGLE:
        return r - a;
    case FILTER_GAUSSIAN:
        return fmaxf(0.0f, expf(-f->alpha * d * d) - expf(-f->alpha * r * r));
    }
    return 0;
}

/* Light tracing's contribution L at raster (x, y) of the full image, spread
 * over the pixels whose filter covers it with the normalised filter, times
 * the pixel count (We is per unit area of the whole film). */
static void splat(const bdpt_ctx *c, float x, float y, vec3 L, const int *layers, int nlayers)
{
    const filter_desc *f = &c->filter;
    float npix = (float)c->cam->xres * (float)c->cam->yres;
    int xa = (int)floorf(x - f->xwidth - 0.5f), xb = (int)ceilf(x + f->xwidth - 0.5f);
    int ya = (int)floorf(y - f->ywidth - 0.5f), yb = (int)ceilf(y + f->ywidth - 0.5f);
    for (int py = ya; py <= yb; py++) {
        float fy = filter_1d(f, y - ((float)py + 0.5f), f->ywidth);
        if (!(fy > 0))
            continue;
        for (int px = xa; px <= xb; px++) {
            float fx = filter_1d(f, x - ((float)px + 0.5f), f->xwidth);
            if (!(fx > 0))
                continue;
            vec3 v = v3_scale(L, fx * fy * c->filter_norm * npix);
            for (int i = 0; i < nlayers; i++)
                film_splat(c->film, layers[i], px - c->x0, py - c->y0, v);
        }
    }
}

/* A connection from camera vertex pt, tested like the path tracer's shadow
 * rays from its shadow state: *cross gets the casters it passed. */
static bool connection_visible(const bdpt_ctx *c, const vertex *pt, const ray *r, uint64_t *cross,
                               integrator_stats *st)
{
    st->shadow_rays++;
    shadow_dest d = shadow_connection_dest_crossed(c->it->shadow, &pt->sl, c->it->a, r, cross);
    if (d.layer == SL_NONE) {
        st->zero_connections++;
        return false;
    }
    return true;
}

/* Strategy (s, t): its unweighted contribution, the sampled endpoint it
 * made (s = 1, t = 1), for t = 1 the raster position, and the casters its
 * connection passed. */
static vec3 connect(const bdpt_ctx *c, const vertex *lv, const vertex *cv, int s, int t,
                    sampler *smp, vertex *sampled, float *rx, float *ry, uint64_t *cross,
                    integrator_stats *st)
{
    const scene *sc = c->it->s;
    if (s == 0) {
        const vertex *pt = &cv[t - 1];
        if (!is_light(pt))
            return v3s(0);
        return v3_mul(pt->beta, emitted(sc, pt, &cv[t - 2]));
    }
    if (t == 1) {
        const vertex *qs = &lv[s - 1];
        if (!connectible(qs) || qs->kind != VK_SURFACE)
            return v3s(0);
        camera_wi cw;
        if (!camera_sample_wi(c->cam, qs->p, sampler_2d(smp), &cw) || !(cw.we > 0))
            return v3s(0);
        vertex_clear(sampled, VK_CAMERA);
        sampled->p = cw.p;
        sampled->beta = v3s(cw.we / cw.pdf);
        vec3 f = vertex_f(qs, cw.wi, true);
        vec3 L = v3_scale(v3_mul(qs->beta, f), v3_absdot(cw.wi, qs->sf.ns) * cw.we / cw.pdf);
        if (v3_is_black(L) || !unoccluded(c, qs, sampled, st))
            return v3s(0);
        *rx = cw.x;
        *ry = cw.y;
        return L;
    }
    if (s == 1) {
        const vertex *pt = &cv[t - 1];
        if (!connectible(pt) || pt->kind != VK_SURFACE)
            return v3s(0);
        float ul = pt->has_nee ? pt->nee_l : sampler_1d(smp);
        vec2 u = pt->has_nee ? pt->nee_u : sampler_2d(smp);
        float sel;
        int l = lights_select(sc, ul, &sel);
        light_sample ls;
        if (l < 0 || !(sel > 0) || !lights_sample(sc, l, &pt->sf, u, &ls))
            return v3s(0);
        vertex_clear(sampled, VK_LIGHT);
        sampled->light = l;
        sampled->shape = light_shape(sc, l);
        light_kind k = sc->lights[l].kind;
        sampled->infinite = k == LIGHT_DISTANT || k == LIGHT_INFINITE;
        sampled->p = ls.p;
        if (sampled->infinite)
            sampled->dir = ls.wi;
        else if (k == LIGHT_AREA)
            sampled->ng = ls.n;
        sampled->beta = v3_scale(ls.L, 1 / (ls.pdf * sel));
        sampled->pdf_fwd = pdf_light_origin(sc, sampled, pt);
        vec3 f = vertex_f(pt, ls.wi, false);
        vec3 L = v3_scale(v3_mul(v3_mul(pt->beta, f), sampled->beta), v3_absdot(ls.wi, pt->sf.ns));
        if (v3_is_black(L) || !connection_visible(c, pt, &ls.shadow, cross, st))
            return v3s(0);
        return L;
    }
    const vertex *qs = &lv[s - 1], *pt = &cv[t - 1];
    if (!connectible(qs) || !connectible(pt) || qs->kind != VK_SURFACE || pt->kind != VK_SURFACE)
        return v3s(0);
    float d2;
    vec3 w = dir_between(pt, qs, &d2);
    if (!(d2 > 0))
        return v3s(0);
    vec3 fq = vertex_f(qs, v3_neg(w), true), fp = vertex_f(pt, w, false);
    float g = v3_absdot(w, qs->sf.ns) * v3_absdot(w, pt->sf.ns) / d2;
    vec3 L = v3_scale(v3_mul(v3_mul(qs->beta, fq), v3_mul(fp, pt->beta)), g);
    if (v3_is_black(L))
        return v3s(0);
    ray r = surface_spawn_to(&pt->sf, qs->p, qs->ng);
    if (!connection_visible(c, pt, &r, cross, st))
        return v3s(0);
    return L;
}

sl_status bdpt_ctx_init(bdpt_ctx *c, const integrator *it, const camera *cam, film *f, int x0,
                        int y0, filter_desc filter)
{
    c->it = it;
    c->cam = cam;
    c->film = f;
    c->x0 = x0;
    c->y0 = y0;
    c->filter = filter;
    c->only_s = c->only_t = -1;
    /* The filter's integral, numerically per axis (it is separable). */
    double ix = 0, iy = 0;
    const int n = 4096;
    for (int i = 0; i < n; i++) {
        float ux = ((float)i + 0.5f) / (float)n;
        ix += (double)filter_1d(&filter, (2 * ux - 1) * filter.xwidth, filter.xwidth);
        iy += (double)filter_1d(&filter, (2 * ux - 1) * filter.ywidth, filter.ywidth);
    }
    ix *= 2.0 * (double)filter.xwidth / n;
    iy *= 2.0 * (double)filter.ywidth / n;
    if (!(ix > 0 && iy > 0))
        return error_msg("the pixel filter has no weight");
    c->filter_norm = (float)(1.0 / (ix * iy));
    return SL_OK;
}

sl_status bdpt_scratch_init(bdpt_scratch *sc, int maxdepth)
{
    sc->ncam = maxdepth + 2;
    sc->nlight = maxdepth + 1;
    sc->camera = malloc((size_t)sc->ncam * sizeof *sc->camera);
    sc->light = malloc((size_t)sc->nlight * sizeof *sc->light);
    /* A joined path has at most maxdepth + 2 vertices. */
    size_t nj = (size_t)sc->ncam + 1;
    sc->shape = malloc(nj * sizeof *sc->shape);
    sc->cross = malloc(nj * sizeof *sc->cross);
    sc->factor = malloc(nj * sizeof *sc->factor);
    if (!sc->camera || !sc->light || !sc->shape || !sc->cross || !sc->factor) {
        bdpt_scratch_free(sc);
        return error_msg("out of memory");
    }
    return SL_OK;
}

void bdpt_scratch_free(bdpt_scratch *sc)
{
    free(sc->camera);
    free(sc->light);
    free(sc->shape);
    free(sc->cross);
    free(sc->factor);
    memset(sc, 0, sizeof *sc);
}

/* The path that strategy (s, t) joined, as path_layer sees it (in sc's
 * arrays), with conn the casters its connection passed; *light_idx gets its
 * light's index (the split layers'). */
static path_layer_path joined_path(const bdpt_ctx *c, bdpt_scratch *sc, const vertex *lv,
                                   const vertex *cv, const vertex *sampled, int s, int t,
                                   uint64_t conn, int *light_idx)
{
    int n = s + t;
    for (int j = 0; j < t; j++) {
        sc->shape[j] = j == 0 ? -1 : cv[j].shape;
        sc->cross[j] = j + 1 < t ? cv[j + 1].cross_in : conn;
    }
    for (int i = 0; i < s; i++) {
        sc->shape[t + i] = s == 1 ? sampled->shape : lv[s - 1 - i].shape;
        /* Segment t + i, traced from the light (x_{t+i+1} is lv[s-2-i]). */
        sc->cross[t + i] = i + 1 < s ? lv[s - 1 - i].cross_in : 0;
    }
    sc->cross[n - 1] = 0;
    int l = s == 0 ? cv[t - 1].light : s == 1 ? sampled->light : lv[0].light;
    *light_idx = l >= 0 ? c->it->s->lights[l].index : -1;
    return (path_layer_path){n, sc->shape, sc->cross};
}

void bdpt_trace(const bdpt_ctx *c, ray r, float w, sampler *smp, rng *skip_rng, film_sample *fs,
                bdpt_scratch *sc, integrator_stats *st)
{
    int maxdepth = c->it->maxdepth;
    const shadow_config *cfg = c->it->shadow;
    st->paths++;
    int nc = camera_subpath(c, r, w, smp, skip_rng, sc->camera, sc->ncam, st);
    path_layer_light lw;
    path_layer_light_init(&lw, cfg, skip_rng);
    int nl = light_subpath(c, smp, &lw, sc->light, sc->nlight, st);
    st->length_hist[nc - 1 < 31 ? nc - 1 : 31]++;
    vertex sampled;
    for (int t = 1; t <= nc; t++)
        for (int s = 0; s <= nl; s++) {
            int depth = s + t - 2;
            if ((s == 1 && t == 1) || depth < 0 || depth > maxdepth)
                continue;
            if (c->only_s >= 0 && (s != c->only_s || t != c->only_t))
                continue;
            float rx = 0, ry = 0;
            uint64_t conn = 0;
            vec3 L = connect(c, sc->light, sc->camera, s, t, smp, &sampled, &rx, &ry, &conn, st);
            if (v3_is_black(L))
                continue;
            /* With shadow layers the joined path's layer and its strategies'
             * decision factors (path_layer). */
            path_layer_class cl = {{SL_MAIN, false}, 0};
            const float *factor = NULL;
            int light_idx = -1;
            if (cfg) {
                path_layer_path jp =
                    joined_path(c, sc, sc->light, sc->camera, &sampled, s, t, conn, &light_idx);
                cl = path_layer_classify(cfg, &jp);
                if (cl.dest.layer == SL_NONE)
                    continue;
                path_layer_factors(cfg, &jp, sc->factor);
                if (!(sc->factor[t] > 0))
                    continue;
                factor = sc->factor;
            }
            float mw =
                c->only_s >= 0 ? 1 : mis_weight(c, sc->light, sc->camera, &sampled, s, t, factor);
            L = v3_scale(L, mw);
            int layers[SHADOW_MAX_TARGETS];
            int nlayers = shadow_route_layers(cfg, cl.scattered, cl.dest, light_idx, layers);
            if (t == 1) {
                splat(c, rx, ry, L, layers, nlayers);
                continue;
            }
            for (int i = 0; i < nlayers; i++)
                film_sample_add(fs, layers[i], L);
        }
}

/* Rebuilds the light-side densities of a chain of vertices taken from a
 * camera sub-path in reverse (tests only): as a light sub-path would hold
 * them. */
static void light_chain(const bdpt_ctx *c, vertex *y, int n, const vertex *after)
{
    const scene *s = c->it->s;
    y[0].kind = VK_LIGHT;
    y[0].pdf_fwd = pdf_light_origin(s, &y[0], n > 1 ? &y[1] : after);
    for (int i = 1; i < n; i++) {
        const vertex *a = &y[i - 1];
        y[i].pdf_fwd = a->delta ? 0 : pdf_scatter(c, a, i > 1 ? &y[i - 2] : NULL, &y[i]);
    }
    for (int i = 0; i + 2 < n; i++) {
        const vertex *b = &y[i + 1];
        y[i].pdf_rev = b->delta ? 0 : pdf_scatter(c, b, &y[i + 2], &y[i]);
    }
}

/* The same class (bdpt_check_mis). */
static bool same_class(path_layer_class a, path_layer_class b)
{
    return a.dest.layer == b.dest.layer && a.dest.direct == b.dest.direct &&
           a.scattered == b.scattered;
}

/* Whether strategy (sl, t) cannot join the full path z[0 .. n-1]: at a
 * vertex that scattered specularly or without a diffuse part. */
static bool unjoinable(const vertex *pt, const vertex *qs, int sl, int t)
{
    if (pt->delta || (qs && qs->delta) || (sl == 1 && t == 1))
        return true;
    if (sl > 0 && t > 1 && (!connectible(pt) || pt->kind != VK_SURFACE))
        return true;
    if (sl > 1 && (!connectible(qs) || qs->kind != VK_SURFACE))
        return true;
    return t == 1 && (!connectible(qs) || qs->kind != VK_SURFACE);
}

/* The MIS check of one full path z[0 .. n-1] with the strategies' decision
 * factors `truth` (NULL without layers) and class cl: each strategy sees the
 * path as bdpt_trace would join it (joined_path), so its class and factors
 * come from its own sub-paths' records; a class that differs counts as an
 * error of 1. Returns |sum - 1|, or -1 when no strategy can make it. */
static double check_path(const bdpt_ctx *c, bdpt_scratch *sc, const vertex *z, int n,
                         const float *truth, path_layer_class cl)
{
    const shadow_config *cfg = c->it->shadow;
    double sum = 0, err = 0;
    int k = 0;
    for (int sl = 0; sl < n; sl++) {
        int t = n - sl;
        /* Light chain: z[n-1] ... z[t], reversed into sc->light, with the
         * crossings of the segments as a light sub-path records them. */
        for (int i = 0; i < sl; i++) {
            sc->light[i] = z[n - 1 - i];
            sc->light[i].cross_in = i > 0 ? z[n - i].cross_in : 0;
        }
        if (sl > 0)
            light_chain(c, sc->light, sl, &z[t - 1]);
        vertex sampled = sl == 1 ? sc->light[0] : z[0];
        const vertex *qs = sl == 0 ? NULL : &sc->light[sl - 1];
        if (unjoinable(&z[t - 1], qs, sl, t))
            continue;
        /* Nor those that cannot make it in its layer. */
        if (truth && !(truth[t] > 0))
            continue;
        const float *factor = NULL;
        if (cfg) {
            int li;
            uint64_t conn = t < n ? z[t].cross_in : 0;
            path_layer_path jp = joined_path(c, sc, sc->light, z, &sampled, sl, t, conn, &li);
            if (!same_class(path_layer_classify(cfg, &jp), cl))
                err = 1;
            path_layer_factors(cfg, &jp, sc->factor);
            factor = sc->factor;
        }
        sum += (double)mis_weight(c, sc->light, z, &sampled, sl, t, factor);
        k++;
    }
    return k ? fmax(err, fabs(sum - 1)) : -1;
}

int bdpt_check_mis(const bdpt_ctx *c, ray r, sampler *smp, rng *skip_rng, bdpt_scratch *sc,
                   double *max_err)
{
    integrator_stats st;
    memset(&st, 0, sizeof st);
    const shadow_config *cfg = c->it->shadow;
    int nc = camera_subpath(c, r, 1, smp, skip_rng, sc->camera, sc->ncam, &st);
    int done = 0;
    const scene *s = c->it->s;
    float *truth = cfg ? malloc((size_t)(sc->ncam + 2) * sizeof *truth) : NULL;
    if (cfg && !truth)
        return 0;
    /* Every prefix of the camera sub-path that ends on a light is a full path. */
    for (int n = 3; n <= nc; n++) {
        vertex *z = sc->camera;
        if (!is_light(&z[n - 1]) || v3_is_black(emitted(s, &z[n - 1], &z[n - 2])))
            continue;
        path_layer_class cl = {{SL_MAIN, false}, 0};
        if (cfg) {
            /* The camera traced all of it: its segments' crossings are known. */
            for (int j = 0; j < n; j++) {
                sc->shape[j] = z[j].shape;
                sc->cross[j] = j + 1 < n ? z[j + 1].cross_in : 0;
            }
            path_layer_path jp = {n, sc->shape, sc->cross};
            cl = path_layer_classify(cfg, &jp);
            if (cl.dest.layer == SL_NONE)
                continue;
            path_layer_factors(cfg, &jp, truth);
        }
        double e = check_path(c, sc, z, n, truth, cl);
        if (e < 0)
            continue;
        if (!(e <= *max_err))
            *max_err = e;
        done++;
    }
    free(truth);
    return done;
}
