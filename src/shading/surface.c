#include "shading/surface.h"

#include <stdlib.h>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif

/* Element i of an array of float triples. The offset is computed in size_t
 * once, so the three loads share one address (in uint32_t each would need
 * its own wrapped index). */
static vec3 vert(const float *a, uint32_t i)
{
    const float *e = a + 3 * (size_t)i;
    return v3(e[0], e[1], e[2]);
}

/* The unit normal of the triangle's winding. */
static inline vec3 face_normal(vec3 p0, vec3 p1, vec3 p2)
{
    return v3_norm(v3_cross(v3_sub(p0, p2), v3_sub(p1, p2)));
}

/* triangle_normal's orientation rule applied to face normal ng of the
 * triangle with vertices i0, i1, i2. The shading normal is always on ng's
 * side afterwards: faceforward turns ng to ns, and where ns = ng, dot(ns, ns)
 * is not negative. */
static inline vec3 orient_normal(const shape *sh, uint32_t i0, uint32_t i1, uint32_t i2, vec3 ng,
                                 float b1, float b2, vec3 *ns_out)
{
    vec3 ns = ng;
    if (sh->N) {
        float b0 = 1 - b1 - b2;
        vec3 n = v3_add(v3_add(v3_scale(vert(sh->N, i0), b0), v3_scale(vert(sh->N, i1), b1)),
                        v3_scale(vert(sh->N, i2), b2));
        if (v3_len2(n) > 0) {
            ns = v3_norm(n);
            ng = v3_faceforward(ng, ns);
        } else if (sh->flip) {
            ng = ns = v3_neg(ng);
        }
    } else if (sh->flip) {
        ng = ns = v3_neg(ng);
    }
    if (ns_out)
        *ns_out = ns;
    return ng;
}

/* The triangle's texture coordinates ((0,0), (1,0), (1,1) without uv). */
static inline void tri_uv(const shape *sh, const uint32_t *idx, vec2 uv[3])
{
    uv[0] = v2(0, 0), uv[1] = v2(1, 0), uv[2] = v2(1, 1);
    if (sh->uv)
        for (int k = 0; k < 3; k++)
            uv[k] = v2(sh->uv[2 * idx[k]], sh->uv[2 * idx[k] + 1]);
}

/* dp/du and dp/dv from the uv parameterisation, as pbrt's triangle does. */
static inline void tri_tangents(vec3 p0, vec3 p1, vec3 p2, const vec2 uv[3], vec3 *dpdu, vec3 *dpdv)
{
    float du02 = uv[0].x - uv[2].x, du12 = uv[1].x - uv[2].x;
    float dv02 = uv[0].y - uv[2].y, dv12 = uv[1].y - uv[2].y;
    float det = du02 * dv12 - dv02 * du12;
    if (fabsf(det) > 1e-12f) {
        vec3 dp02 = v3_sub(p0, p2), dp12 = v3_sub(p1, p2);
        *dpdu = v3_scale(v3_sub(v3_scale(dp02, dv12), v3_scale(dp12, dv02)), 1.0f / det);
        *dpdv = v3_scale(v3_sub(v3_scale(dp12, du02), v3_scale(dp02, du12)), 1.0f / det);
    } else {
        *dpdu = v3_sub(p1, p0);
        *dpdv = v3_sub(p2, p0);
    }
}

void surface_prepare_mesh(shape *sh)
{
    free(sh->tri_frame);
    sh->tri_frame = NULL;
    if (sh->kind != SHAPE_MESH || sh->ntris == 0)
        return;
    float *f = malloc(sh->ntris * 9 * sizeof(float));
    if (!f)
        return; /* computed per hit instead */
    for (size_t t = 0; t < sh->ntris; t++) {
        const uint32_t *idx = &sh->indices[3 * t];
        vec3 p0 = vert(sh->P, idx[0]), p1 = vert(sh->P, idx[1]), p2 = vert(sh->P, idx[2]);
        vec2 uv[3];
        tri_uv(sh, idx, uv);
        vec3 ng = face_normal(p0, p1, p2), dpdu, dpdv;
        tri_tangents(p0, p1, p2, uv, &dpdu, &dpdv);
        float *o = &f[9 * t];
        o[0] = ng.x, o[1] = ng.y, o[2] = ng.z;
        o[3] = dpdu.x, o[4] = dpdu.y, o[5] = dpdu.z;
        o[6] = dpdv.x, o[7] = dpdv.y, o[8] = dpdv.z;
    }
    sh->tri_frame = f;
}

vec3 surface_triangle_normal(const shape *sh, size_t t, float b1, float b2, vec3 *ns_out)
{
    const uint32_t *idx = &sh->indices[3 * t];
    vec3 ng;
    if (sh->tri_frame) {
        ng = vert(sh->tri_frame, (uint32_t)(3 * t));
    } else {
        vec3 p0 = vert(sh->P, idx[0]), p1 = vert(sh->P, idx[1]), p2 = vert(sh->P, idx[2]);
        ng = face_normal(p0, p1, p2);
    }
    return orient_normal(sh, idx[0], idx[1], idx[2], ng, b1, b2, ns_out);
}

/* A mesh hit without cached frames (out of memory at load), everything per hit. */
__attribute__((noinline)) static void mesh_surface_direct(const shape *sh, const hit *h,
                                                          surface *sf)
{
    const uint32_t *idx = &sh->indices[3 * h->prim];
    vec3 p0 = vert(sh->P, idx[0]), p1 = vert(sh->P, idx[1]), p2 = vert(sh->P, idx[2]);
    float b1 = h->u, b2 = h->v, b0 = 1 - b1 - b2;
    sf->p = v3_add(v3_add(v3_scale(p0, b0), v3_scale(p1, b1)), v3_scale(p2, b2));
    vec2 uv[3];
    tri_uv(sh, idx, uv);
    sf->uv =
        v2(b0 * uv[0].x + b1 * uv[1].x + b2 * uv[2].x, b0 * uv[0].y + b1 * uv[1].y + b2 * uv[2].y);
    tri_tangents(p0, p1, p2, uv, &sf->dpdu, &sf->dpdv);
    sf->ng = orient_normal(sh, idx[0], idx[1], idx[2], face_normal(p0, p1, p2), b1, b2, &sf->ns);
}

/* full: also uv and dpdv (otherwise left zero when the frames are cached).
 * Every load comes before the first store: stores to *sf could alias the
 * mesh for the compiler, which would then load the indices again. */
static inline void mesh_surface(const shape *sh, const hit *h, bool full, surface *sf)
{
    if (!sh->tri_frame) {
        mesh_surface_direct(sh, h, sf);
        return;
    }
    size_t t = h->prim;
    const uint32_t *idx = &sh->indices[3 * t];
    uint32_t i0 = idx[0], i1 = idx[1], i2 = idx[2];
    float b1 = h->u, b2 = h->v, b0 = 1 - b1 - b2;
    vec3 p = v3_add(v3_add(v3_scale(vert(sh->P, i0), b0), v3_scale(vert(sh->P, i1), b1)),
                    v3_scale(vert(sh->P, i2), b2));
    /* The per-hit values, computed once at load (surface_prepare_mesh). */
    const float *f = &sh->tri_frame[9 * t];
    vec3 ng = v3(f[0], f[1], f[2]), dpdu = v3(f[3], f[4], f[5]), dpdv = v3s(0);
    vec2 uv = v2(0, 0);
    if (full) {
        vec2 t0 = v2(0, 0), t1 = v2(1, 0), t2 = v2(1, 1);
        if (sh->uv) {
            t0 = v2(sh->uv[2 * i0], sh->uv[2 * i0 + 1]);
            t1 = v2(sh->uv[2 * i1], sh->uv[2 * i1 + 1]);
            t2 = v2(sh->uv[2 * i2], sh->uv[2 * i2 + 1]);
        }
        uv = v2(b0 * t0.x + b1 * t1.x + b2 * t2.x, b0 * t0.y + b1 * t1.y + b2 * t2.y);
        dpdv = v3(f[6], f[7], f[8]);
    }
    vec3 ns;
    ng = orient_normal(sh, i0, i1, i2, ng, b1, b2, &ns);
    sf->p = p;
    sf->ng = ng;
    sf->ns = ns;
    sf->dpdu = dpdu;
    sf->dpdv = dpdv;
    sf->uv = uv;
}

/* full: also uv and dpdv (otherwise left zero: no atan2f or acosf). */
static void analytic_surface(const shape *sh, const ray *r, const hit *h, const transform *inst,
                             bool full, surface *sf)
{
    /* The hit point in the shape's object space, recomputed from t. */
    vec3 pw = v3_madd(r->o, r->d, h->t);
    if (inst)
        pw = transform_point_inv(inst, pw);
    vec3 po = transform_point_inv(&sh->xf, pw);
    vec3 no;
    if (sh->kind == SHAPE_SPHERE) {
        float len = v3_len(po);
        if (len > 0)
            po = v3_scale(po, sh->radius / len);
        no = po;
        sf->dpdu = v3(-sh->phimax * po.y, sh->phimax * po.x, 0);
        if (full) {
            float phi = atan2f(po.y, po.x);
            if (phi < 0)
                phi += 2 * SL_PI;
            float ct = sl_clampf(po.z / sh->radius, -1, 1);
            /* pbrt's parameterisation: v from theta(zmin) to theta(zmax). */
            float th0 = acosf(sl_clampf(sh->zmin / sh->radius, -1, 1));
            float th1 = acosf(sl_clampf(sh->zmax / sh->radius, -1, 1));
            sf->uv = v2(phi / sh->phimax, (acosf(ct) - th0) / (th1 - th0));
            float rxy = sqrtf(po.x * po.x + po.y * po.y);
            float sin_t = sqrtf(sl_maxf(0.0f, 1 - ct * ct));
            float cphi = rxy > 0 ? po.x / rxy : 1, sphi = rxy > 0 ? po.y / rxy : 0;
            sf->dpdv = v3_scale(v3(po.z * cphi, po.z * sphi, -sh->radius * sin_t), th1 - th0);
        }
    } else {
        po.z = sh->height;
        no = v3(0, 0, 1);
        sf->dpdu = v3(-sh->phimax * po.y, sh->phimax * po.x, 0);
        if (full) {
            float dist = sqrtf(po.x * po.x + po.y * po.y);
            float phi = atan2f(po.y, po.x);
            if (phi < 0)
                phi += 2 * SL_PI;
            sf->uv = v2(phi / sh->phimax, (sh->radius - dist) / (sh->radius - sh->inner_radius));
            float k = dist > 0 ? (sh->inner_radius - sh->radius) / dist : 0;
            sf->dpdv = v3(po.x * k, po.y * k, 0);
        }
    }
    sf->p = transform_point(&sh->xf, po);
    sf->ng = v3_norm(transform_normal(&sh->xf, no));
    sf->dpdu = transform_vector(&sh->xf, sf->dpdu);
    if (full)
        sf->dpdv = transform_vector(&sh->xf, sf->dpdv);
    if (inst) {
        sf->p = transform_point(inst, sf->p);
        sf->ng = v3_norm(transform_normal(inst, sf->ng));
        sf->dpdu = transform_vector(inst, sf->dpdu);
        if (full)
            sf->dpdv = transform_vector(inst, sf->dpdv);
    }
    if (sh->flip)
        sf->ng = v3_neg(sf->ng);
    sf->ns = sf->ng;
}

/* full: also uv and dpdv (spheres and disks: atan2f, acosf; meshes: a few
 * loads and multiplies). */
static inline void from_hit(const scene *s, const ray *r, const hit *h, const shape *sh, bool full,
                            surface *sf)
{
    const transform *inst = h->instance >= 0 ? &s->instances[h->instance].xf : NULL;
    if (sh->kind == SHAPE_MESH) {
        mesh_surface(sh, h, full, sf);
        if (inst) {
            sf->p = transform_point(inst, sf->p);
            sf->ng = v3_norm(transform_normal(inst, sf->ng));
            sf->ns = v3_norm(transform_normal(inst, sf->ns));
            sf->dpdu = transform_vector(inst, sf->dpdu);
            sf->dpdv = transform_vector(inst, sf->dpdv);
        }
    } else {
        if (!full) {
            sf->uv = v2(0, 0);
            sf->dpdv = v3s(0);
        }
        analytic_surface(sh, r, h, inst, full, sf);
    }
    sf->shape = h->shape;
    sf->material = sh->material;
    sf->object = sh->object;
    sf->light = sh->light;
}

void surface_from_hit(const scene *s, const ray *r, const hit *h, surface *sf)
{
    from_hit(s, r, h, &s->shapes[h->shape], true, sf);
}

void surface_from_hit_shading(const scene *s, const ray *r, const hit *h, surface *sf)
{
    const shape *sh = &s->shapes[h->shape];
    from_hit(s, r, h, sh, !sh->uv_unread, sf);
}

/* Offsets scale with the magnitude of the coordinates, where float rounding
 * of the hit point lives. */
static float offset_scale(vec3 p)
{
    /* max(1, |x|, |y|, |z|) ignoring NaN components, as sl_maxf would, but
     * without its branches: "b > m ? b : m" is one maxss and keeps m (never
     * NaN) when b is NaN. */
#if defined(__SSE2__)
    /* The same, written as maxss (a > b ? a : b) and andps: the compiler had
     * made the first comparison a branch and moved the values through
     * integer registers. */
    __m128 abs = _mm_castsi128_ps(_mm_set1_epi32(0x7fffffff));
    __m128 m = _mm_set_ss(1.0f);
    m = _mm_max_ss(_mm_and_ps(_mm_set_ss(p.x), abs), m);
    m = _mm_max_ss(_mm_and_ps(_mm_set_ss(p.y), abs), m);
    m = _mm_max_ss(_mm_and_ps(_mm_set_ss(p.z), abs), m);
    return 2e-5f * _mm_cvtss_f32(m);
#else
    float m = 1.0f, ax = fabsf(p.x), ay = fabsf(p.y), az = fabsf(p.z);
    m = ax > m ? ax : m;
    m = ay > m ? ay : m;
    m = az > m ? az : m;
    return 2e-5f * m;
#endif
}

static vec3 offset_point(vec3 p, vec3 n, vec3 d)
{
    float e = offset_scale(p);
    return v3_madd(p, n, v3_dot(d, n) >= 0 ? e : -e);
}

ray surface_spawn(const surface *sf, vec3 d)
{
    ray r = {offset_point(sf->p, sf->ng, d), d, 0.0f, INFINITY};
    return r;
}

ray surface_spawn_to(const surface *sf, vec3 q, vec3 nq)
{
    vec3 o = offset_point(sf->p, sf->ng, v3_sub(q, sf->p));
    if (!v3_is_black(nq))
        q = offset_point(q, nq, v3_sub(o, q));
    ray r = {o, v3_sub(q, o), 0.0f, 1.0f - 1e-4f};
    return r;
}

ray surface_spawn_inf(const surface *sf, vec3 d, float dist)
{
    ray r = {offset_point(sf->p, sf->ng, d), d, 0.0f, dist};
    return r;
}
