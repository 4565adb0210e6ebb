#include "trace/accel.h"

#include <embree3/rtcore.h>
#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <xmmintrin.h>

#include "shading/surface.h"
#include "shading/textures.h"

struct accel {
    const scene *s;
    RTCDevice device;
    RTCScene world;
    RTCScene *protos;
    int nprotos;
    /* World geomID -> shape index (>= 0) or -(instance + 1). */
    int *world_geom;
    /* Prototype p's geomID -> shape index. */
    int **proto_geom;
    /* Per shape: the user data of its geometry (callbacks and filters). */
    struct alpha_ctx *alpha;
    /* Scenes with media: top-level surfaces without material (medium
     * boundaries) live in a scene of their own, which continuation rays see
     * and shadow rays do not (pbrt-v3's volpath passes them). NULL otherwise. */
    RTCScene boundaries;
    int *boundary_geom; /* geomID -> shape index */
};

typedef struct alpha_ctx {
    const accel *a;
    int shape;
} alpha_ctx;

/* The context every query passes; the filter reaches its data through it. */
typedef struct query_ctx {
    struct RTCIntersectContext rtc; /* first member: Embree hands back this pointer */
    const accel *a;
    const accel_filter *filter;
} query_ctx;

static void embree_error(void *user, enum RTCError code, const char *str)
{
    error_msg("Embree: %s (code %d)", str ? str : "unknown error", (int)code);
}

/* ---- exact spheres and disks ---- */

static void analytic_bounds(const struct RTCBoundsFunctionArguments *args)
{
    const alpha_ctx *gc = args->geometryUserPtr;
    const shape *sh = &gc->a->s->shapes[gc->shape];
    float r = sh->radius;
    float zlo = sh->kind == SHAPE_SPHERE ? -r : sh->height;
    float zhi = sh->kind == SHAPE_SPHERE ? r : sh->height;
    vec3 lo = v3s(INFINITY), hi = v3s(-INFINITY);
    for (int c = 0; c < 8; c++) {
        vec3 p = transform_point(&sh->xf, v3(c & 1 ? r : -r, c & 2 ? r : -r, c & 4 ? zhi : zlo));
        lo = v3_min(lo, p);
        hi = v3_max(hi, p);
    }
    /* Pad for the float rounding of the transform. */
    vec3 pad = v3_scale(v3_sub(hi, lo), 1e-5f);
    lo = v3_sub(lo, pad);
    hi = v3_add(hi, pad);
    struct RTCBounds *b = args->bounds_o;
    b->lower_x = lo.x, b->lower_y = lo.y, b->lower_z = lo.z;
    b->upper_x = hi.x, b->upper_y = hi.y, b->upper_z = hi.z;
}

/* Whether an object-space point lies on the partial sphere or disk. */
static bool in_sweep(const shape *sh, const double p[3])
{
    if (sh->kind == SHAPE_SPHERE && (p[2] < (double)sh->zmin || p[2] > (double)sh->zmax))
        return false;
    if (sh->phimax >= 2 * SL_PI)
        return true;
    double phi = atan2(p[1], p[0]);
    if (phi < 0)
        phi += 2 * M_PI;
    return phi <= (double)sh->phimax;
}

/* Candidate distances along the ray in the shape's object space, in double
 * precision; returns how many (0..2), nearest first. */
static int analytic_candidates(const shape *sh, const struct RTCRay *rr, double t[2])
{
    const double(*mi)[4] = sh->xf.inv;
    double o[3], d[3];
    double ro[3] = {rr->org_x, rr->org_y, rr->org_z}, rd[3] = {rr->dir_x, rr->dir_y, rr->dir_z};
    for (int i = 0; i < 3; i++) {
        o[i] = mi[i][0] * ro[0] + mi[i][1] * ro[1] + mi[i][2] * ro[2] + mi[i][3];
        d[i] = mi[i][0] * rd[0] + mi[i][1] * rd[1] + mi[i][2] * rd[2];
    }
    if (sh->kind == SHAPE_SPHERE) {
        double r = (double)sh->radius;
        double a = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
        double b = 2 * (d[0] * o[0] + d[1] * o[1] + d[2] * o[2]);
        double c = o[0] * o[0] + o[1] * o[1] + o[2] * o[2] - r * r;
        /* The discriminant in the form of Hearn and Baker, which loses less
         * precision when the ray starts far away. */
        double inv_len = 1 / sqrt(a);
        double dn[3] = {d[0] * inv_len, d[1] * inv_len, d[2] * inv_len};
        double proj = o[0] * dn[0] + o[1] * dn[1] + o[2] * dn[2];
        double f[3] = {o[0] - proj * dn[0], o[1] - proj * dn[1], o[2] - proj * dn[2]};
        double disc = 4 * a * (r * r - (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]));
        if (disc < 0)
            return 0;
        double root = sqrt(disc);
        double q = b < 0 ? -0.5 * (b - root) : -0.5 * (b + root);
        double t0 = q / a, t1 = c / q;
        if (q == 0)
            t0 = t1 = -b / (2 * a);
        if (t0 > t1) {
            double tmp = t0;
            t0 = t1;
            t1 = tmp;
        }
        t[0] = t0;
        t[1] = t1;
        if (sh->zmin <= -sh->radius && sh->zmax >= sh->radius && sh->phimax >= 2 * SL_PI)
            return 2; /* a whole sphere: both roots lie on it */
        int n = 0;
        for (int k = 0; k < 2; k++) {
            double p[3] = {o[0] + t[k] * d[0], o[1] + t[k] * d[1], o[2] + t[k] * d[2]};
            if (in_sweep(sh, p))
                t[n++] = t[k];
        }
        return n;
    }
    if (d[2] == 0)
        return 0;
    double th = ((double)sh->height - o[2]) / d[2];
    double x = o[0] + th * d[0], y = o[1] + th * d[1];
    double dist2 = x * x + y * y;
    double rad = (double)sh->radius, inner = (double)sh->inner_radius;
    if (dist2 > rad * rad || dist2 < inner * inner)
        return 0;
    double p[3] = {x, y, (double)sh->height};
    if (!in_sweep(sh, p))
        return 0;
    t[0] = th;
    return 1;
}

/* Embree's RTCRayHitK (and RTCRayHitN) laid out as its fields, each an
 * array of K lanes: the ray's 12 (org x y z, tnear, dir x y z, time, tfar,
 * mask, id, flags), then the hit's 8 (Ng x y z, u, v, primID, geomID,
 * instID[0]). */
enum {
    PK_MAX = 16,
    PK_TNEAR = 3,
    PK_TFAR = 8,
    PK_MASK = 9,
    PK_NG = 12,
    PK_U = 15,
    PK_PRIM = 17,
    PK_FIELDS = 20
};

typedef union packet {
    float f[PK_FIELDS * PK_MAX];
    unsigned u[PK_FIELDS * PK_MAX];
} packet;

/* Lane i of a packet of n rays, as a single ray (the fields the analytic
 * shapes read). */
static struct RTCRay lane_ray(const float *f, unsigned n, unsigned i)
{
    return (struct RTCRay){.org_x = f[i],
                           .org_y = f[n + i],
                           .org_z = f[2 * n + i],
                           .tnear = f[PK_TNEAR * n + i],
                           .dir_x = f[4 * n + i],
                           .dir_y = f[5 * n + i],
                           .dir_z = f[6 * n + i],
                           .tfar = f[PK_TFAR * n + i]};
}

/* The lanes of a packet query (accel_intersect_packet, which has no
 * filters: the nearer root in range is the hit, as analytic_intersect finds). */
static void analytic_intersect_lanes(const struct RTCIntersectFunctionNArguments *args)
{
    const alpha_ctx *gc = args->geometryUserPtr;
    const shape *sh = &gc->a->s->shapes[gc->shape];
    unsigned n = args->N;
    float *f = (float *)args->rayhit;
    unsigned *u = (unsigned *)args->rayhit;
    for (unsigned i = 0; i < n; i++) {
        if (!args->valid[i])
            continue;
        struct RTCRay rr = lane_ray(f, n, i);
        double t[2];
        int nt = analytic_candidates(sh, &rr, t);
        for (int k = 0; k < nt; k++) {
            if (!(t[k] > (double)rr.tnear && t[k] < (double)rr.tfar))
                continue;
            f[PK_TFAR * n + i] = (float)t[k];
            f[PK_NG * n + i] = f[(PK_NG + 1) * n + i] = 0;
            f[(PK_NG + 2) * n + i] = 1;
            f[PK_U * n + i] = f[(PK_U + 1) * n + i] = 0;
            u[PK_PRIM * n + i] = args->primID;
            u[(PK_PRIM + 1) * n + i] = args->geomID;
            u[(PK_PRIM + 2) * n + i] = args->context->instID[0];
            break;
        }
    }
}

static void analytic_intersect(const struct RTCIntersectFunctionNArguments *args)
{
    if (args->N > 1) {
        analytic_intersect_lanes(args);
        return;
    }
    if (!args->valid[0])
        return;
    const alpha_ctx *gc = args->geometryUserPtr;
    const shape *sh = &gc->a->s->shapes[gc->shape];
    struct RTCRayHit *rh = (struct RTCRayHit *)args->rayhit;
    double t[2];
    int n = analytic_candidates(sh, &rh->ray, t);
    for (int i = 0; i < n; i++) {
        if (!(t[i] > (double)rh->ray.tnear && t[i] < (double)rh->ray.tfar))
            continue;
        struct RTCHit cand;
        memset(&cand, 0, sizeof cand);
        cand.Ng_z = 1;
        cand.geomID = args->geomID;
        cand.primID = args->primID;
        cand.instID[0] = args->context->instID[0];
        float old = rh->ray.tfar;
        rh->ray.tfar = (float)t[i];
        int valid = -1;
        struct RTCFilterFunctionNArguments fargs = {
            .valid = &valid,
            .geometryUserPtr = args->geometryUserPtr,
            .context = args->context,
            .ray = (struct RTCRayN *)&rh->ray,
            .hit = (struct RTCHitN *)&cand,
            .N = 1,
        };
        rtcFilterIntersection(args, &fargs);
        if (valid == -1) {
            rh->hit = cand;
            return; /* the nearer root was accepted; the far one cannot be closer */
        }
        rh->ray.tfar = old;
    }
}

/* The lanes of a packet occlusion query (accel_occluded_packet, no filters):
 * any root in range occludes, as analytic_occluded finds. */
static void analytic_occluded_lanes(const struct RTCOccludedFunctionNArguments *args)
{
    const alpha_ctx *gc = args->geometryUserPtr;
    const shape *sh = &gc->a->s->shapes[gc->shape];
    unsigned n = args->N;
    float *f = (float *)args->ray;
    for (unsigned i = 0; i < n; i++) {
        if (!args->valid[i])
            continue;
        struct RTCRay rr = lane_ray(f, n, i);
        double t[2];
        int nt = analytic_candidates(sh, &rr, t);
        for (int k = 0; k < nt; k++)
            if (t[k] > (double)rr.tnear && t[k] < (double)rr.tfar) {
                f[PK_TFAR * n + i] = -INFINITY;
                break;
            }
    }
}

static void analytic_occluded(const struct RTCOccludedFunctionNArguments *args)
{
    if (args->N > 1) {
        analytic_occluded_lanes(args);
        return;
    }
    if (!args->valid[0])
        return;
    const alpha_ctx *gc = args->geometryUserPtr;
    const shape *sh = &gc->a->s->shapes[gc->shape];
    struct RTCRay *rr = (struct RTCRay *)args->ray;
    double t[2];
    int n = analytic_candidates(sh, rr, t);
    for (int i = 0; i < n; i++) {
        if (!(t[i] > (double)rr->tnear && t[i] < (double)rr->tfar))
            continue;
        struct RTCHit cand;
        memset(&cand, 0, sizeof cand);
        cand.Ng_z = 1;
        cand.geomID = args->geomID;
        cand.primID = args->primID;
        cand.instID[0] = args->context->instID[0];
        float old = rr->tfar;
        rr->tfar = (float)t[i];
        int valid = -1;
        struct RTCFilterFunctionNArguments fargs = {
            .valid = &valid,
            .geometryUserPtr = args->geometryUserPtr,
            .context = args->context,
            .ray = (struct RTCRayN *)rr,
            .hit = (struct RTCHitN *)&cand,
            .N = 1,
        };
        rtcFilterOcclusion(args, &fargs);
        if (valid == -1) {
            rr->tfar = -INFINITY;
            return;
        }
        rr->tfar = old;
    }
}

/* ---- alpha cut-outs ---- */

/* Rejects candidates where the shape's alpha texture is 0, as pbrt-v3. */
static void alpha_filter(const struct RTCFilterFunctionNArguments *args, bool shadow)
{
    const alpha_ctx *ac = args->geometryUserPtr;
    const scene *s = ac->a->s;
    const shape *sh = &s->shapes[ac->shape];
    int tex = shadow ? sh->shadow_alpha : sh->alpha;
    if (tex < 0 || args->N != 1 || !args->valid[0])
        return;
    const struct RTCHit *hh = (const struct RTCHit *)args->hit;
    const struct RTCRay *rr = (const struct RTCRay *)args->ray;
    hit h = {rr->tfar, ac->shape, -1, hh->primID, hh->u, hh->v};
    if (hh->instID[0] != RTC_INVALID_GEOMETRY_ID)
        h.instance = -ac->a->world_geom[hh->instID[0]] - 1;
    ray r = {v3(rr->org_x, rr->org_y, rr->org_z), v3(rr->dir_x, rr->dir_y, rr->dir_z), 0, rr->tfar};
    surface sf;
    surface_from_hit(s, &r, &h, &sf);
    texture_ctx tc = {.uv = sf.uv, .p = sf.p, .dpdu = sf.dpdu, .dpdv = sf.dpdv, .footprint = 0};
    if (textures_eval_float(s, tex, &tc) == 0.0f)
        args->valid[0] = 0;
}

static void alpha_intersect_filter(const struct RTCFilterFunctionNArguments *args)
{
    alpha_filter(args, false);
}

static void alpha_occluded_filter(const struct RTCFilterFunctionNArguments *args)
{
    alpha_filter(args, true);
}

/* ---- building ---- */

static RTCGeometry make_geometry(accel *a, const shape *sh)
{
    int index = (int)(sh - a->s->shapes);
    a->alpha[index] = (alpha_ctx){a, index};
    RTCGeometry g;
    if (sh->kind == SHAPE_MESH) {
        g = rtcNewGeometry(a->device, RTC_GEOMETRY_TYPE_TRIANGLE);
        rtcSetSharedGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, sh->P, 0,
                                   3 * sizeof(float), sh->nverts);
        rtcSetSharedGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, sh->indices, 0,
                                   3 * sizeof(uint32_t), sh->ntris);
    } else {
        g = rtcNewGeometry(a->device, RTC_GEOMETRY_TYPE_USER);
        rtcSetGeometryUserPrimitiveCount(g, 1);
        rtcSetGeometryBoundsFunction(g, analytic_bounds, NULL);
        rtcSetGeometryIntersectFunction(g, analytic_intersect);
        rtcSetGeometryOccludedFunction(g, analytic_occluded);
    }
    rtcSetGeometryUserData(g, &a->alpha[index]);
    if (sh->alpha >= 0 || sh->shadow_alpha >= 0) {
        rtcSetGeometryIntersectFilterFunction(g, alpha_intersect_filter);
        rtcSetGeometryOccludedFilterFunction(g, alpha_occluded_filter);
    }
    rtcCommitGeometry(g);
    return g;
}

/* Rejects candidates that the query's filter passes through. */
static void context_filter(const struct RTCFilterFunctionNArguments *args)
{
    const query_ctx *q = (const query_ctx *)args->context;
    if (!q->filter)
        return;
    const struct RTCHit *hh = (const struct RTCHit *)args->hit;
    const struct RTCRay *rr = (const struct RTCRay *)args->ray;
    const accel *a = q->a;
    int sh, inst = -1;
    if (hh->instID[0] != RTC_INVALID_GEOMETRY_ID) {
        int code = a->world_geom[hh->instID[0]];
        inst = -code - 1;
        sh = a->proto_geom[a->s->instances[inst].prototype][hh->geomID];
    } else {
        sh = a->world_geom[hh->geomID];
    }
    if (!q->filter->accept(q->filter->user, sh, inst, rr->tfar))
        args->valid[0] = 0;
}

static RTCScene new_scene(accel *a)
{
    RTCScene sc = rtcNewScene(a->device);
    rtcSetSceneFlags(sc, RTC_SCENE_FLAG_CONTEXT_FILTER_FUNCTION | RTC_SCENE_FLAG_ROBUST);
    rtcSetSceneBuildQuality(sc, RTC_BUILD_QUALITY_HIGH);
    return sc;
}

/* A medium boundary: a top-level surface without material in a scene with media. */
static bool is_boundary(const scene *s, const shape *sh)
{
    return s->nmedia > 0 && sh->prototype < 0 && s->materials[sh->material].kind == MAT_NONE &&
           !(sh->kind == SHAPE_MESH && sh->ntris == 0);
}

static sl_status build_boundaries(accel *a)
{
    const scene *s = a->s;
    int n = 0;
    for (int i = 0; i < s->nshapes; i++)
        n += is_boundary(s, &s->shapes[i]);
    if (n == 0)
        return SL_OK;
    a->boundary_geom = calloc((size_t)n, sizeof *a->boundary_geom);
    if (!a->boundary_geom)
        return SL_ERROR;
    a->boundaries = new_scene(a);
    for (int i = 0; i < s->nshapes; i++) {
        if (!is_boundary(s, &s->shapes[i]))
            continue;
        RTCGeometry g = make_geometry(a, &s->shapes[i]);
        unsigned id = rtcAttachGeometry(a->boundaries, g);
        rtcReleaseGeometry(g);
        if (id < (unsigned)n)
            a->boundary_geom[id] = i;
    }
    rtcCommitScene(a->boundaries);
    return SL_OK;
}

sl_status accel_build(const scene *s, accel **out)
{
    accel *a = calloc(1, sizeof *a);
    if (!a)
        return error_msg("out of memory");
    a->s = s;
    a->device = rtcNewDevice("verbose=0");
    if (!a->device) {
        free(a);
        return error_msg("Embree: could not create a device (error %d)",
                         (int)rtcGetDeviceError(NULL));
    }
    rtcSetDeviceErrorFunction(a->device, embree_error, NULL);
    a->nprotos = s->nprototypes;
    a->protos = calloc((size_t)(s->nprototypes + 1), sizeof *a->protos);
    a->proto_geom = calloc((size_t)(s->nprototypes + 1), sizeof *a->proto_geom);
    a->world_geom = calloc((size_t)(s->nshapes + s->ninstances + 1), sizeof *a->world_geom);
    a->alpha = calloc((size_t)s->nshapes + 1, sizeof *a->alpha);
    if (!a->protos || !a->proto_geom || !a->world_geom || !a->alpha) {
        accel_free(a);
        return error_msg("out of memory");
    }
    for (int p = 0; p < s->nprototypes; p++) {
        const prototype *pr = &s->prototypes[p];
        a->protos[p] = new_scene(a);
        a->proto_geom[p] = calloc((size_t)pr->nshapes + 1, sizeof(int));
        if (!a->proto_geom[p]) {
            accel_free(a);
            return error_msg("out of memory");
        }
        for (int k = 0; k < pr->nshapes; k++) {
            const shape *sh = &s->shapes[pr->shapes[k]];
            if (sh->kind == SHAPE_MESH && sh->ntris == 0)
                continue;
            RTCGeometry g = make_geometry(a, sh);
            unsigned id = rtcAttachGeometry(a->protos[p], g);
            rtcReleaseGeometry(g);
            a->proto_geom[p][id] = pr->shapes[k];
        }
        rtcCommitScene(a->protos[p]);
    }
    a->world = new_scene(a);
    if (build_boundaries(a) != SL_OK) {
        accel_free(a);
        return error_msg("out of memory");
    }
    for (int i = 0; i < s->nshapes; i++) {
        const shape *sh = &s->shapes[i];
        if (sh->prototype >= 0 || (sh->kind == SHAPE_MESH && sh->ntris == 0) || is_boundary(s, sh))
            continue;
        RTCGeometry g = make_geometry(a, sh);
        unsigned id = rtcAttachGeometry(a->world, g);
        rtcReleaseGeometry(g);
        a->world_geom[id] = i;
    }
    for (int i = 0; i < s->ninstances; i++) {
        const instance *in = &s->instances[i];
        RTCGeometry g = rtcNewGeometry(a->device, RTC_GEOMETRY_TYPE_INSTANCE);
        rtcSetGeometryInstancedScene(g, a->protos[in->prototype]);
        float m[12]; /* 3x4 column major */
        for (int c = 0; c < 4; c++)
            for (int r = 0; r < 3; r++)
                m[3 * c + r] = (float)in->xf.m[r][c];
        rtcSetGeometryTransform(g, 0, RTC_FORMAT_FLOAT3X4_COLUMN_MAJOR, m);
        rtcCommitGeometry(g);
        unsigned id = rtcAttachGeometry(a->world, g);
        rtcReleaseGeometry(g);
        a->world_geom[id] = -(i + 1);
    }
    rtcCommitScene(a->world);
    if (rtcGetDeviceError(a->device) != RTC_ERROR_NONE) {
        accel_free(a);
        return error_msg("Embree could not build the scene");
    }
    *out = a;
    return SL_OK;
}

void accel_free(accel *a)
{
    if (!a)
        return;
    if (a->world)
        rtcReleaseScene(a->world);
    if (a->boundaries)
        rtcReleaseScene(a->boundaries);
    free(a->boundary_geom);
    for (int p = 0; p < a->nprotos; p++) {
        if (a->protos && a->protos[p])
            rtcReleaseScene(a->protos[p]);
        if (a->proto_geom)
            free(a->proto_geom[p]);
    }
    free(a->protos);
    free(a->proto_geom);
    free(a->world_geom);
    free(a->alpha);
    if (a->device)
        rtcReleaseDevice(a->device);
    free(a);
}

static void init_ctx(query_ctx *q, const accel *a, const accel_filter *filter)
{
    rtcInitIntersectContext(&q->rtc);
    q->a = a;
    q->filter = filter;
    if (filter)
        q->rtc.filter = context_filter;
}

/* Embree asserts on a ray whose origin or direction has a coordinate beyond
 * about 1.8e18 (FLT_LARGE) or NaN, or whose range is NaN. Only a degenerate
 * scene gives one; such a ray hits nothing and is blocked, instead of ending
 * the process. The ray's eight floats are tested as two SSE vectors against
 * per-lane bounds (NaN fails every compare): about 19 instructions, checked
 * once per query by the public functions. */
#define RAY_COORD_MAX 1.8e18f
_Static_assert(offsetof(ray, d) == 3 * sizeof(float) && offsetof(ray, tmin) == 6 * sizeof(float) &&
                   offsetof(ray, tmax) == 7 * sizeof(float),
               "ray_traceable reads a ray as eight consecutive floats");
static bool ray_traceable(const ray *r)
{
    const float *f = &r->o.x;
    __m128 a = _mm_loadu_ps(f), b = _mm_loadu_ps(f + 4); /* o, d.x | d.y, d.z, tmin, tmax */
    const __m128 alo = _mm_set1_ps(-RAY_COORD_MAX), ahi = _mm_set1_ps(RAY_COORD_MAX);
    const __m128 blo = _mm_setr_ps(-RAY_COORD_MAX, -RAY_COORD_MAX, 0.0f, -INFINITY);
    const __m128 bhi = _mm_setr_ps(RAY_COORD_MAX, RAY_COORD_MAX, INFINITY, INFINITY);
    __m128 in_a = _mm_and_ps(_mm_cmpge_ps(a, alo), _mm_cmple_ps(a, ahi));
    __m128 in_b = _mm_and_ps(_mm_cmpge_ps(b, blo), _mm_cmple_ps(b, bhi));
    __m128 ok = _mm_and_ps(in_a, in_b);
    return _mm_movemask_ps(ok) == 0xf;
}

static void to_rtc_ray(const ray *r, struct RTCRay *out)
{
    out->org_x = r->o.x, out->org_y = r->o.y, out->org_z = r->o.z;
    out->dir_x = r->d.x, out->dir_y = r->d.y, out->dir_z = r->d.z;
    out->tnear = r->tmin;
    out->tfar = r->tmax;
    out->time = 0;
    out->mask = 0xFFFFFFFFu;
    out->id = 0;
    out->flags = 0;
}

/* The closest medium boundary in (r->tmin, tmax). */
static bool intersect_boundary(const accel *a, const ray *r, float tmax, hit *h)
{
    if (!a->boundaries)
        return false;
    query_ctx q;
    init_ctx(&q, a, NULL);
    struct RTCRayHit rh;
    to_rtc_ray(r, &rh.ray);
    rh.ray.tfar = tmax;
    rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
    rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
    rtcIntersect1(a->boundaries, &q.rtc, &rh);
    if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID)
        return false;
    *h = (hit){rh.ray.tfar, a->boundary_geom[rh.hit.geomID], -1, rh.hit.primID, rh.hit.u, rh.hit.v};
    return true;
}

/* The closest surface hit, without the traceability check. */
static bool intersect_surface(const accel *a, const ray *r, hit *h, const accel_filter *filter)
{
    query_ctx q;
    init_ctx(&q, a, filter);
    struct RTCRayHit rh;
    to_rtc_ray(r, &rh.ray);
    rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
    rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
    rtcIntersect1(a->world, &q.rtc, &rh);
    if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID)
        return false;
    h->t = rh.ray.tfar;
    h->prim = rh.hit.primID;
    h->u = rh.hit.u;
    h->v = rh.hit.v;
    if (rh.hit.instID[0] != RTC_INVALID_GEOMETRY_ID) {
        h->instance = -a->world_geom[rh.hit.instID[0]] - 1;
        h->shape = a->proto_geom[a->s->instances[h->instance].prototype][rh.hit.geomID];
    } else {
        h->instance = -1;
        h->shape = a->world_geom[rh.hit.geomID];
    }
    return true;
}

bool accel_has_boundaries(const accel *a)
{
    return a->boundaries != NULL;
}

bool accel_intersect_boundary(const accel *a, const ray *r, hit *h)
{
    return ray_traceable(r) && intersect_boundary(a, r, r->tmax, h);
}

bool accel_intersect(const accel *a, const ray *r, hit *h, const accel_filter *filter)
{
    if (!ray_traceable(r))
        return false;
    if (a->boundaries) {
        bool found = intersect_surface(a, r, h, filter);
        hit b;
        if (intersect_boundary(a, r, found ? h->t : r->tmax, &b)) {
            *h = b;
            return true;
        }
        return found;
    }
    return intersect_surface(a, r, h, filter);
}

bool accel_intersect_surface(const accel *a, const ray *r, hit *h, const accel_filter *filter)
{
    return ray_traceable(r) && intersect_surface(a, r, h, filter);
}

bool accel_occluded(const accel *a, const ray *r, const accel_filter *filter)
{
    if (!ray_traceable(r))
        return true;
    query_ctx q;
    init_ctx(&q, a, filter);
    struct RTCRay rr;
    to_rtc_ray(r, &rr);
    rtcOccluded1(a->world, &q.rtc, &rr);
    return rr.tfar == -INFINITY;
}

/* ---- packets ---- */

bool accel_packets_ok(const accel *a)
{
    if (a->boundaries || a->s->ninstances > 0)
        return false;
    for (int i = 0; i < a->s->nshapes; i++) {
        const shape *sh = &a->s->shapes[i];
        if (sh->alpha >= 0 || sh->shadow_alpha >= 0)
            return false;
    }
    return true;
}

/* Rays r[0 .. n - 1] (n <= 16) as a packet of the smallest width k in
 * 4, 8, 16 that holds them, the other lanes invalid; returns k. */
static int fill_packet(packet *p, int *valid, const ray *r, int n)
{
    int k = n <= 4 ? 4 : n <= 8 ? 8 : 16;
    for (int i = 0; i < k; i++) {
        const ray *q = &r[i < n ? i : 0];
        float v[PK_TFAR + 1] = {q->o.x, q->o.y, q->o.z, q->tmin, q->d.x,
                                q->d.y, q->d.z, 0,      q->tmax};
        for (int f = 0; f <= PK_TFAR; f++)
            p->f[f * k + i] = v[f];
        p->u[PK_MASK * k + i] = 0xFFFFFFFFu;
        p->u[(PK_MASK + 1) * k + i] = 0;
        p->u[(PK_MASK + 2) * k + i] = 0;
        p->u[(PK_PRIM + 1) * k + i] = RTC_INVALID_GEOMETRY_ID;
        p->u[(PK_PRIM + 2) * k + i] = RTC_INVALID_GEOMETRY_ID;
        valid[i] = i < n && ray_traceable(q) ? -1 : 0;
    }
    return k;
}

void accel_intersect_packet(const accel *a, const ray *r, int n, hit *h, bool *found)
{
    _Alignas(64) packet p;
    _Alignas(64) int valid[PK_MAX]; /* Embree loads the mask aligned as the packet */
    int k = fill_packet(&p, valid, r, n);
    query_ctx q;
    init_ctx(&q, a, NULL);
    q.rtc.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
    if (k == 4)
        rtcIntersect4(valid, a->world, &q.rtc, (struct RTCRayHit4 *)&p);
    else if (k == 8)
        rtcIntersect8(valid, a->world, &q.rtc, (struct RTCRayHit8 *)&p);
    else
        rtcIntersect16(valid, a->world, &q.rtc, (struct RTCRayHit16 *)&p);
    for (int i = 0; i < n; i++) {
        unsigned geom = p.u[(PK_PRIM + 1) * k + i];
        found[i] = geom != RTC_INVALID_GEOMETRY_ID;
        if (found[i])
            h[i] = (hit){p.f[PK_TFAR * k + i], a->world_geom[geom], -1,
                         p.u[PK_PRIM * k + i], p.f[PK_U * k + i],   p.f[(PK_U + 1) * k + i]};
    }
}

void accel_occluded_packet(const accel *a, const ray *r, int n, bool *occluded)
{
    _Alignas(64) packet p; /* an RTCRayHitK: its ray part is an RTCRayK */
    _Alignas(64) int valid[PK_MAX];
    int k = fill_packet(&p, valid, r, n);
    query_ctx q;
    init_ctx(&q, a, NULL);
    q.rtc.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
    if (k == 4)
        rtcOccluded4(valid, a->world, &q.rtc, (struct RTCRay4 *)&p);
    else if (k == 8)
        rtcOccluded8(valid, a->world, &q.rtc, (struct RTCRay8 *)&p);
    else
        rtcOccluded16(valid, a->world, &q.rtc, (struct RTCRay16 *)&p);
    for (int i = 0; i < n; i++)
        occluded[i] = !valid[i] || p.f[PK_TFAR * k + i] == -INFINITY;
}
