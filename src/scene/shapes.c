#include "scene/shapes.h"

#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "base/fileio.h"

#define NONE UINT32_MAX
/* Loop subdivision stops before the mesh has more faces than this. */
#define LOOP_MAX_FACES ((size_t)1 << 22)

/* ---- common ---------------------------------------------------------------------------- */

static sl_status out_of_memory(ply_mesh *m)
{
    ply_mesh_free(m);
    return error_msg("out of memory building a shape");
}

/* Allocates a mesh of nv vertices and room for nt triangles (ntris starts at 0). */
static sl_status mesh_alloc(ply_mesh *m, size_t nv, size_t nt, bool normals, bool uvs)
{
    memset(m, 0, sizeof *m);
    if (nv >= NONE || nt > SIZE_MAX / 16)
        return error_msg("shape too large: %zu vertices", nv);
    m->P = malloc((nv ? nv : 1) * 3 * sizeof(float));
    m->indices = malloc((nt ? nt : 1) * 3 * sizeof(uint32_t));
    if (normals)
        m->N = malloc((nv ? nv : 1) * 3 * sizeof(float));
    if (uvs)
        m->uv = malloc((nv ? nv : 1) * 2 * sizeof(float));
    if (!m->P || !m->indices || (normals && !m->N) || (uvs && !m->uv))
        return out_of_memory(m);
    m->nverts = nv;
    return SL_OK;
}

static void put3(float *a, size_t i, const double v[3])
{
    a[3 * i] = (float)v[0], a[3 * i + 1] = (float)v[1], a[3 * i + 2] = (float)v[2];
}

static bool same3(const float *P, uint32_t a, uint32_t b)
{
    return P[3 * a] == P[3 * b] && P[3 * a + 1] == P[3 * b + 1] && P[3 * a + 2] == P[3 * b + 2];
}

/* Appends triangle (a, b, c) unless two of its corners coincide. */
static void emit_tri(ply_mesh *m, uint32_t a, uint32_t b, uint32_t c)
{
    if (same3(m->P, a, b) || same3(m->P, b, c) || same3(m->P, c, a))
        return;
    uint32_t *t = &m->indices[3 * m->ntris++];
    t[0] = a, t[1] = b, t[2] = c;
}

static void d3_cross(const double a[3], const double b[3], double out[3])
{
    double x = a[1] * b[2] - a[2] * b[1], y = a[2] * b[0] - a[0] * b[2];
    double z = a[0] * b[1] - a[1] * b[0];
    out[0] = x, out[1] = y, out[2] = z;
}

static double d3_dot(const double a[3], const double b[3])
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

/* Normalises v in place; returns false (v unchanged) if it has no direction. */
static bool d3_normalize(double v[3])
{
    double l = sqrt(d3_dot(v, v));
    if (!(l > 0) || !isfinite(l))
        return false;
    v[0] /= l, v[1] /= l, v[2] /= l;
    return true;
}

static src_loc param_loc(param_list *l, const char *name, src_loc def)
{
    param *p = params_find(l, name);
    return p ? p->loc : def;
}

/* A numeric array parameter of one of the given types (or absent: *out NULL). */
static sl_status get_array(param_list *l, const char *name, param_type t1, param_type t2,
                           size_t per, const char *what, param **out)
{
    *out = params_find(l, name);
    param *p = *out;
    if (!p)
        return SL_OK;
    if ((p->type != t1 && p->type != t2) || !p->nums || p->count % per)
        return error_at(p->loc, "\"%s\" must be %s", name, what);
    for (size_t i = 0; i < p->count; i++)
        if (!isfinite(p->nums[i]))
            return error_at(p->loc, "\"%s\" has a non-finite value", name);
    return SL_OK;
}

static sl_status get_points(param_list *l, const char *name, param **out)
{
    return get_array(l, name, PARAM_POINT3, PARAM_VECTOR3, 3, "points (x y z)", out);
}

/* A finite float parameter. */
static sl_status get_float(param_list *l, const char *name, float def, src_loc loc, double *out)
{
    *out = params_get_float(l, name, def);
    if (!isfinite(*out))
        return error_at(param_loc(l, name, loc), "\"%s\" must be finite", name);
    return SL_OK;
}

/* ---- Loop subdivision (pbrt-v3, book 3rd ed. section 3.8) ------------------------------ */

/* A triangle mesh with half-edge adjacency. Half-edge h = 3 * face + i goes
 * from corner i to corner i + 1 of its face; it doubles as "corner i". */
typedef struct lmesh {
    size_t nv, nf;
    double *p;       /* 3 * nv */
    uint32_t *f;     /* 3 * nf */
    uint32_t *twin;  /* 3 * nf: the opposite half-edge, NONE on a boundary */
    uint32_t *start; /* nv: one corner of each vertex */
} lmesh;

static void lmesh_free(lmesh *m)
{
    free(m->p), free(m->f), free(m->twin), free(m->start);
    memset(m, 0, sizeof *m);
}

static uint32_t he_next(uint32_t h)
{
    return h - h % 3 + (h % 3 + 1) % 3;
}
static uint32_t he_prev(uint32_t h)
{
    return h - h % 3 + (h % 3 + 2) % 3;
}

/* Pairs each half-edge a->b with the only b->a when both directions occur
 * exactly once; anything else (open, non-manifold or inconsistently wound
 * edges) is treated as a boundary, which keeps every walk below finite. */
static sl_status lmesh_topology(lmesh *m)
{
    size_t nh = 3 * m->nf;
    uint32_t *off = calloc(m->nv + 1, sizeof *off), *out = malloc((nh ? nh : 1) * sizeof *out);
    m->twin = malloc((nh ? nh : 1) * sizeof *m->twin);
    m->start = malloc((m->nv ? m->nv : 1) * sizeof *m->start);
    if (!off || !out || !m->twin || !m->start) {
        free(off), free(out);
        return error_msg("out of memory in loop subdivision");
    }
    for (size_t h = 0; h < nh; h++)
        off[m->f[h] + 1]++;
    for (size_t v = 0; v < m->nv; v++)
        off[v + 1] += off[v];
    for (size_t v = 0; v < m->nv; v++)
        m->start[v] = NONE;
    for (size_t h = 0; h < nh; h++) {
        uint32_t a = m->f[h];
        out[off[a]++] = (uint32_t)h;
        if (m->start[a] == NONE)
            m->start[a] = (uint32_t)h;
    }
    for (size_t v = m->nv; v > 0; v--) /* undo the shift of the fill */
        off[v] = off[v - 1];
    off[0] = 0;
    for (size_t h = 0; h < nh; h++) {
        uint32_t a = m->f[h], b = m->f[he_next((uint32_t)h)];
        uint32_t found = NONE, nfound = 0, nsame = 0;
        for (uint32_t k = off[b]; k < off[b + 1]; k++)
            if (m->f[he_next(out[k])] == a)
                found = out[k], nfound++;
        for (uint32_t k = off[a]; k < off[a + 1]; k++)
            if (m->f[he_next(out[k])] == b)
                nsame++;
        m->twin[h] = (nfound == 1 && nsame == 1) ? found : NONE;
    }
    free(off), free(out);
    return SL_OK;
}

/* pbrt's nextFace / prevFace, as the corner of the same vertex there. */
static uint32_t corner_next(const lmesh *m, uint32_t c)
{
    uint32_t t = m->twin[c];
    return t == NONE ? NONE : he_next(t);
}

static uint32_t corner_prev(const lmesh *m, uint32_t c)
{
    return m->twin[he_prev(c)];
}

typedef struct ring_buf {
    uint32_t *v;
    size_t n, cap;
} ring_buf;

static bool ring_push(ring_buf *r, uint32_t v)
{
    if (r->n == r->cap) {
        size_t cap = r->cap ? 2 * r->cap : 16;
        uint32_t *nv = realloc(r->v, cap * sizeof *nv);
        if (!nv)
            return false;
        r->v = nv, r->cap = cap;
    }
    r->v[r->n++] = v;
    return true;
}

/* The one-ring of vertex v in pbrt's order (SDVertex::oneRing); its length
 * is the valence. */
static sl_status vertex_ring(const lmesh *m, uint32_t v, ring_buf *r, bool *boundary)
{
    uint32_t c0 = m->start[v], c = c0;
    size_t guard = 0;
    r->n = 0;
    do
        c = corner_next(m, c);
    while (c != NONE && c != c0 && ++guard <= 3 * m->nf);
    bool ok = true;
    if (c == c0) {
        *boundary = false;
        do {
            ok = ok && ring_push(r, m->f[he_next(c)]);
            c = corner_next(m, c);
        } while (c != c0 && r->n <= 3 * m->nf);
    } else {
        *boundary = true;
        c = c0;
        guard = 0;
        for (uint32_t c2; (c2 = corner_next(m, c)) != NONE && guard++ <= 3 * m->nf;)
            c = c2;
        ok = ring_push(r, m->f[he_next(c)]);
        do {
            ok = ok && ring_push(r, m->f[he_prev(c)]);
            c = corner_prev(m, c);
        } while (c != NONE && r->n <= 3 * m->nf + 1);
    }
    return ok ? SL_OK : error_msg("out of memory in loop subdivision");
}

static double loop_beta(size_t valence)
{
    return valence == 3 ? 3.0 / 16.0 : 3.0 / (8.0 * (double)valence);
}

/* (1 - n beta) p + beta * sum(ring), pbrt's weightOneRing. */
static void weight_one_ring(const lmesh *m, uint32_t v, const ring_buf *r, double beta,
                            double out[3])
{
    const double *p = &m->p[3 * v];
    double s = 1.0 - (double)r->n * beta;
    for (int k = 0; k < 3; k++) {
        double sum = 0;
        for (size_t j = 0; j < r->n; j++)
            sum += m->p[3 * r->v[j] + k];
        out[k] = s * p[k] + beta * sum;
    }
}

/* (1 - 2 beta) p + beta (first + last of the ring), pbrt's weightBoundary. */
static void weight_boundary(const lmesh *m, uint32_t v, const ring_buf *r, double beta,
                            double out[3])
{
    const double *p = &m->p[3 * v], *a = &m->p[3 * r->v[0]], *b = &m->p[3 * r->v[r->n - 1]];
    for (int k = 0; k < 3; k++)
        out[k] = (1.0 - 2.0 * beta) * p[k] + beta * (a[k] + b[k]);
}

/* One level: even vertices keep their ids, edge vertices follow. */
static sl_status loop_refine(const lmesh *m, lmesh *o, ring_buf *r)
{
    size_t nh = 3 * m->nf;
    memset(o, 0, sizeof *o);
    uint32_t *ev = malloc((nh ? nh : 1) * sizeof *ev);
    size_t ne = 0;
    if (!ev)
        return error_msg("out of memory in loop subdivision");
    for (size_t h = 0; h < nh; h++) {
        uint32_t t = m->twin[h];
        if (t == NONE || h < t) {
            ev[h] = (uint32_t)(m->nv + ne++);
            if (t != NONE)
                ev[t] = ev[h];
        }
    }
    o->nv = m->nv + ne;
    o->nf = 4 * m->nf;
    o->p = malloc(o->nv * 3 * sizeof *o->p);
    o->f = malloc((o->nf ? o->nf : 1) * 3 * sizeof *o->f);
    if (!o->p || !o->f) {
        free(ev);
        lmesh_free(o);
        return error_msg("out of memory in loop subdivision");
    }
    for (uint32_t v = 0; v < m->nv; v++) {
        bool boundary;
        if (vertex_ring(m, v, r, &boundary) != SL_OK) {
            free(ev);
            lmesh_free(o);
            return SL_ERROR;
        }
        if (boundary)
            weight_boundary(m, v, r, 1.0 / 8.0, &o->p[3 * v]);
        else /* beta(6) is pbrt's 1/16 for regular vertices */
            weight_one_ring(m, v, r, loop_beta(r->n), &o->p[3 * v]);
    }
    for (size_t h = 0; h < nh; h++) {
        uint32_t t = m->twin[h];
        if (t != NONE && h > t)
            continue;
        const double *a = &m->p[3 * m->f[h]], *b = &m->p[3 * m->f[he_next((uint32_t)h)]];
        double *q = &o->p[3 * ev[h]];
        if (t == NONE) {
            for (int k = 0; k < 3; k++)
                q[k] = 0.5 * (a[k] + b[k]);
        } else {
            const double *c = &m->p[3 * m->f[he_prev((uint32_t)h)]];
            const double *d = &m->p[3 * m->f[he_prev(t)]];
            for (int k = 0; k < 3; k++)
                q[k] = 3.0 / 8.0 * (a[k] + b[k]) + 1.0 / 8.0 * (c[k] + d[k]);
        }
    }
    for (size_t fi = 0; fi < m->nf; fi++) {
        const uint32_t *v = &m->f[3 * fi];
        uint32_t e0 = ev[3 * fi], e1 = ev[3 * fi + 1], e2 = ev[3 * fi + 2];
        uint32_t *c = &o->f[12 * fi];
        c[0] = v[0], c[1] = e0, c[2] = e2; /* the corner children keep the winding */
        c[3] = e0, c[4] = v[1], c[5] = e1;
        c[6] = e2, c[7] = e1, c[8] = v[2];
        c[9] = e0, c[10] = e1, c[11] = e2; /* the middle one */
    }
    free(ev);
    if (lmesh_topology(o) != SL_OK) {
        lmesh_free(o);
        return SL_ERROR;
    }
    return SL_OK;
}

/* pbrt's limit-surface tangents S, T from the one-ring (book eqs. for
 * interior and boundary vertices); returns S x T. */
static void limit_normal(const lmesh *m, uint32_t v, const ring_buf *r, bool boundary, double n[3])
{
    double S[3] = {0, 0, 0}, T[3] = {0, 0, 0};
    const double *p = &m->p[3 * v];
    size_t val = r->n;
#define RP(j, k) (m->p[3 * r->v[(j)] + (k)])
    for (int k = 0; k < 3; k++) {
        if (!boundary) {
            for (size_t j = 0; j < val; j++) {
                double a = 2.0 * M_PI * (double)j / (double)val;
                S[k] += cos(a) * RP(j, k);
                T[k] += sin(a) * RP(j, k);
            }
            continue;
        }
        S[k] = RP(val - 1, k) - RP(0, k);
        if (val == 2) {
            T[k] = RP(0, k) + RP(1, k) - 2.0 * p[k];
        } else if (val == 3) {
            T[k] = RP(1, k) - p[k];
        } else if (val == 4) {
            T[k] = -RP(0, k) + 2.0 * RP(1, k) + 2.0 * RP(2, k) - RP(3, k) - 2.0 * p[k];
        } else {
            double th = M_PI / (double)(val - 1);
            double t = sin(th) * (RP(0, k) + RP(val - 1, k));
            for (size_t j = 1; j + 1 < val; j++)
                t += (2.0 * cos(th) - 2.0) * sin((double)j * th) * RP(j, k);
            T[k] = -t;
        }
    }
#undef RP
    d3_cross(S, T, n);
}

/* Control mesh from the parameters: faces with a repeated vertex are dropped
 * and vertices no face uses are removed (keeping the order of the others). */
static sl_status loop_control(param_list *params, src_loc loc, lmesh *m)
{
    param *P, *idx;
    memset(m, 0, sizeof *m);
    if (get_points(params, "P", &P) != SL_OK)
        return SL_ERROR;
    if (get_array(params, "indices", PARAM_INTEGER, PARAM_INTEGER, 3, "integers, 3 per triangle",
                  &idx) != SL_OK)
        return SL_ERROR;
    if (!P || P->count < 9)
        return error_at(P ? P->loc : loc, "loopsubdiv needs \"point P\" with at least 3 points");
    if (!idx || idx->count < 3)
        return error_at(loc, "loopsubdiv needs \"integer indices\", 3 per triangle");
    size_t nv0 = P->count / 3, nt0 = idx->count / 3;
    if (nv0 >= NONE || nt0 >= NONE / 3)
        return error_at(loc, "loopsubdiv control mesh too large");
    uint32_t *remap = malloc(nv0 * sizeof *remap);
    m->f = malloc(nt0 * 3 * sizeof *m->f);
    if (!remap || !m->f) {
        free(remap);
        lmesh_free(m);
        return error_msg("out of memory in loop subdivision");
    }
    for (size_t i = 0; i < nv0; i++)
        remap[i] = NONE;
    size_t dropped = 0;
    for (size_t t = 0; t < nt0; t++) {
        double *v = &idx->nums[3 * t];
        for (int k = 0; k < 3; k++) {
            if (!(v[k] >= 0 && v[k] < (double)nv0 && v[k] == floor(v[k]))) {
                free(remap);
                lmesh_free(m);
                return error_at(idx->loc, "index %zu is %g, outside the %zu vertices", 3 * t + k,
                                v[k], nv0);
            }
        }
        if (v[0] == v[1] || v[1] == v[2] || v[2] == v[0]) {
            dropped++;
            continue;
        }
        for (int k = 0; k < 3; k++)
            m->f[3 * m->nf + k] = (uint32_t)v[k];
        m->nf++;
    }
    if (dropped)
        error_warn_at(idx->loc, "loopsubdiv: %zu degenerate triangles dropped", dropped);
    for (size_t i = 0; i < 3 * m->nf; i++)
        remap[m->f[i]] = 0;
    for (size_t i = 0; i < nv0; i++)
        if (remap[i] == 0)
            remap[i] = (uint32_t)m->nv++;
    for (size_t i = 0; i < 3 * m->nf; i++)
        m->f[i] = remap[m->f[i]];
    m->p = malloc((m->nv ? m->nv : 1) * 3 * sizeof *m->p);
    if (!m->p) {
        free(remap);
        lmesh_free(m);
        return error_msg("out of memory in loop subdivision");
    }
    for (size_t i = 0; i < nv0; i++)
        if (remap[i] != NONE)
            memcpy(&m->p[3 * remap[i]], &P->nums[3 * i], 3 * sizeof(double));
    free(remap);
    if (m->nf == 0) {
        lmesh_free(m);
        return error_at(idx->loc, "loopsubdiv has no non-degenerate triangle");
    }
    if (lmesh_topology(m) != SL_OK) {
        lmesh_free(m);
        return SL_ERROR;
    }
    return SL_OK;
}

static sl_status shape_loopsubdiv(param_list *params, src_loc loc, ply_mesh *out)
{
    int levels = params_get_int(params, "levels", params_get_int(params, "nlevels", 3));
    src_loc lloc = param_loc(params, "levels", param_loc(params, "nlevels", loc));
    if (levels < 0)
        return error_at(lloc, "loopsubdiv levels must be >= 0 (got %d)", levels);
    lmesh m;
    if (loop_control(params, loc, &m) != SL_OK)
        return SL_ERROR;
    int fit = 0;
    for (size_t nf = m.nf; fit < levels && nf * 4 <= LOOP_MAX_FACES; nf *= 4)
        fit++;
    if (fit < levels)
        error_warn_at(lloc, "loopsubdiv: %d levels would make too many triangles; using %d", levels,
                      fit);
    ring_buf r = {0};
    sl_status st = SL_OK;
    for (int l = 0; l < fit && st == SL_OK; l++) {
        lmesh o;
        st = loop_refine(&m, &o, &r);
        lmesh_free(&m);
        m = o;
    }
    double *lim = NULL;
    bool *bnd = NULL;
    if (st == SL_OK) {
        lim = malloc(m.nv * 3 * sizeof *lim);
        bnd = malloc(m.nv * sizeof *bnd);
        if (!lim || !bnd)
            st = error_msg("out of memory in loop subdivision");
    }
    /* Limit positions: pbrt's gamma mask inside; on boundaries pbrt uses
     * (1/5, 3/5, 1/5) (the exact cubic B-spline limit would be 1/6, 4/6, 1/6). */
    for (uint32_t v = 0; st == SL_OK && v < m.nv; v++) {
        st = vertex_ring(&m, v, &r, &bnd[v]);
        if (st != SL_OK)
            break;
        if (bnd[v]) {
            weight_boundary(&m, v, &r, 1.0 / 5.0, &lim[3 * v]);
        } else {
            double n = (double)r.n;
            weight_one_ring(&m, v, &r, 1.0 / (n + 3.0 / (8.0 * loop_beta(r.n))), &lim[3 * v]);
        }
    }
    if (st == SL_OK) {
        free(m.p);
        m.p = lim;
        lim = NULL;
        st = mesh_alloc(out, m.nv, m.nf, true, false);
    }
    if (st == SL_OK) {
        /* Fallback normals for degenerate rings: the sum of the face normals. */
        double *fn = calloc(m.nv * 3, sizeof *fn);
        if (!fn) {
            st = out_of_memory(out);
        } else {
            for (size_t fi = 0; fi < m.nf; fi++) {
                const uint32_t *v = &m.f[3 * fi];
                const double *a = &m.p[3 * v[0]], *b = &m.p[3 * v[1]], *c = &m.p[3 * v[2]];
                double e1[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
                double e2[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]}, n[3];
                d3_cross(e1, e2, n);
                for (int k = 0; k < 3; k++)
                    for (int j = 0; j < 3; j++)
                        fn[3 * v[k] + j] += n[j];
            }
            for (uint32_t v = 0; st == SL_OK && v < m.nv; v++) {
                bool boundary;
                st = vertex_ring(&m, v, &r, &boundary);
                if (st != SL_OK)
                    break;
                double n[3];
                limit_normal(&m, v, &r, boundary, n);
                /* pbrt's S x T points against the triangles' winding normal;
                 * we follow the winding, as for other meshes (outward for a
                 * counter-clockwise, outward-wound mesh such as the killeroo). */
                n[0] = -n[0], n[1] = -n[1], n[2] = -n[2];
                if (!d3_normalize(n)) {
                    memcpy(n, &fn[3 * v], sizeof n);
                    if (!d3_normalize(n))
                        n[0] = 0, n[1] = 0, n[2] = 1;
                }
                put3(out->N, v, n);
                put3(out->P, v, &m.p[3 * v]);
            }
            free(fn);
            for (size_t i = 0; st == SL_OK && i < 3 * m.nf; i++)
                out->indices[i] = m.f[i];
            if (st == SL_OK)
                out->ntris = m.nf;
            else
                ply_mesh_free(out);
        }
    }
    free(lim), free(bnd), free(r.v);
    lmesh_free(&m);
    return st;
}

/* ---- quadrics ---------------------------------------------------------------------------- */

enum { Q_CYLINDER, Q_CONE, Q_PARABOLOID, Q_HYPERBOLOID };

typedef struct quadric {
    int kind;
    double radius, zmin, zmax, height, phimax; /* phimax in radians */
    double p1[3], p2[3];
} quadric;

static void rotz(const double a[3], double c, double s, double out[3])
{
    out[0] = c * a[0] - s * a[1], out[1] = s * a[0] + c * a[1], out[2] = a[2];
}

static void hyperboloid_eval(const quadric *q, double u, double v, double P[3], double N[3])
{
    double phi = u * q->phimax, c = cos(phi), s = sin(phi), pr[3], d[3], dv[3];
    for (int k = 0; k < 3; k++)
        pr[k] = (1.0 - v) * q->p1[k] + v * q->p2[k], d[k] = q->p2[k] - q->p1[k];
    rotz(pr, c, s, P);
    rotz(d, c, s, dv);
    double du[3] = {-q->phimax * P[1], q->phimax * P[0], 0};
    d3_cross(du, dv, N);
    double scale = fmax(sqrt(d3_dot(d, d)), sqrt(d3_dot(P, P)));
    if (d3_dot(N, N) <= 1e-24 * scale * scale * scale * scale) {
        /* on the axis dp/du vanishes: the normal of the nearby ring */
        double vv = v < 0.5 ? v + 1e-4 : v - 1e-4, P2[3];
        for (int k = 0; k < 3; k++)
            pr[k] = (1.0 - vv) * q->p1[k] + vv * q->p2[k];
        rotz(pr, c, s, P2);
        double du2[3] = {-q->phimax * P2[1], q->phimax * P2[0], 0};
        d3_cross(du2, dv, N);
    }
    if (!d3_normalize(N))
        N[0] = 0, N[1] = 0, N[2] = 1;
}

/* The point at (u, v) and pbrt's normalize(dp/du x dp/dv) there. */
static void quadric_eval(const quadric *q, double u, double v, double P[3], double N[3])
{
    double phi = u * q->phimax, c = cos(phi), s = sin(phi);
    switch (q->kind) {
    case Q_CYLINDER:
        P[0] = q->radius * c, P[1] = q->radius * s, P[2] = q->zmin + v * (q->zmax - q->zmin);
        N[0] = c, N[1] = s, N[2] = 0;
        return;
    case Q_CONE: {
        double rho = q->radius * (1.0 - v);
        P[0] = rho * c, P[1] = rho * s, P[2] = v * q->height;
        /* constant along each generator, so the apex has one per phi */
        N[0] = q->height * c, N[1] = q->height * s, N[2] = q->radius;
        d3_normalize(N);
        return;
    }
    case Q_PARABOLOID: {
        double z = q->zmin + v * (q->zmax - q->zmin), k = q->zmax / (q->radius * q->radius);
        double rho = sqrt(z / k);
        P[0] = rho * c, P[1] = rho * s, P[2] = z;
        N[0] = 2.0 * k * P[0], N[1] = 2.0 * k * P[1], N[2] = -1.0;
        d3_normalize(N);
        return;
    }
    default:
        hyperboloid_eval(q, u, v, P, N);
        return;
    }
}

/* Rows at equal arc length along the meridian u = 0 (pbrt's v is linear in
 * z, which would leave a paraboloid's apex coarse). */
static void quadric_rows(const quadric *q, int nv, double *rows)
{
    enum { NS = 1024 };
    double len[NS + 1], prev[3], P[3], N[3];
    len[0] = 0;
    quadric_eval(q, 0, 0, prev, N);
    for (int i = 1; i <= NS; i++) {
        quadric_eval(q, 0, (double)i / NS, P, N);
        double d[3] = {P[0] - prev[0], P[1] - prev[1], P[2] - prev[2]};
        len[i] = len[i - 1] + sqrt(d3_dot(d, d));
        memcpy(prev, P, sizeof P);
    }
    rows[0] = 0, rows[nv] = 1;
    for (int j = 1, i = 0; j < nv; j++) {
        double target = len[NS] * j / nv;
        while (i < NS - 1 && len[i + 1] < target)
            i++;
        double seg = len[i + 1] - len[i];
        double f = seg > 0 ? (target - len[i]) / seg : 0;
        rows[j] = len[NS] > 0 ? ((double)i + f) / NS : (double)j / nv;
    }
}

static sl_status quadric_mesh(const quadric *q, int nu, int nv, ply_mesh *out)
{
    size_t w = (size_t)nu + 1, nvert = w * ((size_t)nv + 1);
    double rows[33];
    if (nv > 32)
        return error_msg("quadric: %d rows is more than the 32 supported", nv);
    if (mesh_alloc(out, nvert, 2 * (size_t)nu * (size_t)nv, true, true) != SL_OK)
        return SL_ERROR;
    quadric_rows(q, nv, rows);
    for (int j = 0; j <= nv; j++) {
        for (int i = 0; i <= nu; i++) {
            size_t id = (size_t)j * w + (size_t)i;
            double u = (double)i / nu, v = rows[j], P[3], N[3];
            quadric_eval(q, u, v, P, N);
            put3(out->P, id, P);
            put3(out->N, id, N);
            out->uv[2 * id] = (float)u, out->uv[2 * id + 1] = (float)v;
        }
    }
    /* (a, b, c) with b one step in u and c in u and v: the winding normal
     * is along dp/du x dp/dv, as N. */
    for (int j = 0; j < nv; j++) {
        for (int i = 0; i < nu; i++) {
            uint32_t a = (uint32_t)((size_t)j * w + (size_t)i), b = a + 1;
            uint32_t d = a + (uint32_t)w, c = d + 1;
            emit_tri(out, a, b, c);
            emit_tri(out, a, c, d);
        }
    }
    return SL_OK;
}

static sl_status shape_quadric(int kind, const char *name, param_list *params, src_loc loc,
                               ply_mesh *out)
{
    quadric q = {.kind = kind};
    double phimax;
    if (get_float(params, "phimax", 360.0f, loc, &phimax) != SL_OK)
        return SL_ERROR;
    phimax = fmin(phimax, 360.0);
    if (!(phimax > 0))
        return error_at(param_loc(params, "phimax", loc), "%s phimax must be positive", name);
    q.phimax = phimax * (M_PI / 180.0);
    int nv = 32;
    if (kind == Q_CYLINDER || kind == Q_PARABOLOID) {
        if (get_float(params, "radius", 1.0f, loc, &q.radius) != SL_OK ||
            get_float(params, "zmin", kind == Q_CYLINDER ? -1.0f : 0.0f, loc, &q.zmin) != SL_OK ||
            get_float(params, "zmax", 1.0f, loc, &q.zmax) != SL_OK)
            return SL_ERROR;
        if (!(q.radius > 0))
            return error_at(param_loc(params, "radius", loc), "%s radius must be positive", name);
        if (q.zmin > q.zmax) {
            double t = q.zmin;
            q.zmin = q.zmax, q.zmax = t;
        }
        if (kind == Q_PARABOLOID && !(q.zmax > 0))
            return error_at(param_loc(params, "zmax", loc), "paraboloid zmax must be positive");
        if (kind == Q_PARABOLOID && q.zmin < 0) {
            error_warn_at(param_loc(params, "zmin", loc),
                          "paraboloid zmin %g is below its apex; using 0", q.zmin);
            q.zmin = 0;
        }
        if (!(q.zmax > q.zmin))
            return error_at(loc, "%s zmin and zmax must differ", name);
        if (kind == Q_CYLINDER)
            nv = 1;
    } else if (kind == Q_CONE) {
        if (get_float(params, "radius", 1.0f, loc, &q.radius) != SL_OK ||
            get_float(params, "height", 1.0f, loc, &q.height) != SL_OK)
            return SL_ERROR;
        if (!(q.radius > 0))
            return error_at(param_loc(params, "radius", loc), "cone radius must be positive");
        if (q.height == 0)
            return error_at(param_loc(params, "height", loc), "cone height must not be 0");
        nv = 1;
    } else {
        vec3 a = params_get_point3(params, "p1", v3(0, 0, 0));
        vec3 b = params_get_point3(params, "p2", v3(1, 1, 1));
        q.p1[0] = a.x, q.p1[1] = a.y, q.p1[2] = a.z;
        q.p2[0] = b.x, q.p2[1] = b.y, q.p2[2] = b.z;
        if (!v3_is_finite(a) || !v3_is_finite(b))
            return error_at(loc, "hyperboloid p1 and p2 must be finite");
        if (a.x == b.x && a.y == b.y && a.z == b.z)
            return error_at(param_loc(params, "p2", loc), "hyperboloid p1 and p2 must differ");
        if (a.x == 0 && a.y == 0 && b.x == 0 && b.y == 0)
            return error_at(loc, "hyperboloid p1 and p2 both lie on the z axis");
    }
    int nu = (int)ceil(128.0 * phimax / 360.0);
    return quadric_mesh(&q, nu < 1 ? 1 : nu, nv, out);
}

/* ---- heightfield ------------------------------------------------------------------------ */

static sl_status shape_heightfield(param_list *params, src_loc loc, ply_mesh *out)
{
    int nu = params_get_int(params, "nu", -1), nv = params_get_int(params, "nv", -1);
    param *pz;
    if (get_array(params, "Pz", PARAM_FLOAT, PARAM_INTEGER, 1, "floats", &pz) != SL_OK)
        return SL_ERROR;
    if (nu < 2 || nv < 2)
        return error_at(param_loc(params, nu < 2 ? "nu" : "nv", loc),
                        "heightfield needs \"integer nu\" and \"integer nv\" >= 2");
    size_t n = (size_t)nu * (size_t)nv;
    if (!pz || pz->count != n)
        return error_at(pz ? pz->loc : loc,
                        "heightfield needs \"float Pz\" with nu*nv = %zu values", n);
    if (mesh_alloc(out, n, 2 * (size_t)(nu - 1) * (size_t)(nv - 1), false, true) != SL_OK)
        return SL_ERROR;
    for (size_t y = 0; y < (size_t)nv; y++) {
        for (size_t x = 0; x < (size_t)nu; x++) {
            size_t i = y * (size_t)nu + x;
            float u = (float)x / (float)(nu - 1), v = (float)y / (float)(nv - 1);
            out->P[3 * i] = u, out->P[3 * i + 1] = v, out->P[3 * i + 2] = (float)pz->nums[i];
            out->uv[2 * i] = u, out->uv[2 * i + 1] = v;
        }
    }
    uint32_t w = (uint32_t)nu;
    for (uint32_t y = 0; y + 1 < (uint32_t)nv; y++) {
        for (uint32_t x = 0; x + 1 < w; x++) {
            uint32_t a = y * w + x, *t = &out->indices[3 * out->ntris];
            t[0] = a, t[1] = a + 1, t[2] = a + w + 1; /* pbrt's split, +z facing */
            t[3] = a, t[4] = a + w + 1, t[5] = a + w;
            out->ntris += 2;
        }
    }
    return SL_OK;
}

/* ---- curves ------------------------------------------------------------------------------ */

enum { C_FLAT, C_RIBBON, C_CYLINDER };

static void bezier_eval(const double cp[4][3], double u, double P[3], double D[3])
{
    double s = 1.0 - u;
    for (int k = 0; k < 3; k++) {
        P[k] = s * s * s * cp[0][k] + 3.0 * s * s * u * cp[1][k] + 3.0 * s * u * u * cp[2][k] +
               u * u * u * cp[3][k];
        D[k] = 3.0 * (s * s * (cp[1][k] - cp[0][k]) + 2.0 * s * u * (cp[2][k] - cp[1][k]) +
                      u * u * (cp[3][k] - cp[2][k]));
    }
}

/* The cubic Bezier control points of segment seg (pbrt's conversion:
 * quadratics are degree-elevated, uniform b-splines blossomed). */
static void curve_segment(const double *cp, bool bspline, int degree, int seg, double b[4][3])
{
    for (int k = 0; k < 3; k++) {
        if (!bspline) {
            const double *p = cp + 3 * (size_t)seg * (size_t)degree + k;
            if (degree == 3) {
                for (int i = 0; i < 4; i++)
                    b[i][k] = p[3 * i];
            } else {
                b[0][k] = p[0], b[3][k] = p[6];
                b[1][k] = (p[0] + 2.0 * p[3]) / 3.0, b[2][k] = (2.0 * p[3] + p[6]) / 3.0;
            }
        } else {
            const double *p = cp + 3 * (size_t)seg + k;
            if (degree == 3) {
                b[0][k] = (p[0] + 4.0 * p[3] + p[6]) / 6.0;
                b[1][k] = (2.0 * p[3] + p[6]) / 3.0;
                b[2][k] = (p[3] + 2.0 * p[6]) / 3.0;
                b[3][k] = (p[3] + 4.0 * p[6] + p[9]) / 6.0;
            } else {
                double q0 = 0.5 * (p[0] + p[3]), q1 = p[3], q2 = 0.5 * (p[3] + p[6]);
                b[0][k] = q0, b[3][k] = q2;
                b[1][k] = (q0 + 2.0 * q1) / 3.0, b[2][k] = (2.0 * q1 + q2) / 3.0;
            }
        }
    }
}

/* Pieces so that the chord error, bounded by 6 max|second difference| / (8 n^2),
 * stays below 1e-3 of the segment's size; more if a ribbon's normal turns. */
static int curve_pieces(const double b[4][3], double turn)
{
    double l0 = 0, size = 0;
    for (int i = 0; i < 2; i++) {
        double d[3];
        for (int k = 0; k < 3; k++)
            d[k] = b[i][k] - 2.0 * b[i + 1][k] + b[i + 2][k];
        l0 = fmax(l0, sqrt(d3_dot(d, d)));
    }
    for (int i = 1; i < 4; i++) {
        double d[3] = {b[i][0] - b[0][0], b[i][1] - b[0][1], b[i][2] - b[0][2]};
        size = fmax(size, sqrt(d3_dot(d, d)));
    }
    double n = size > 0 ? ceil(sqrt(0.75 * l0 / (1e-3 * size))) : 1.0;
    n = fmax(n, ceil(turn / (M_PI / 16.0)));
    return n < 1 ? 1 : n > 64 ? 64 : (int)n;
}

/* A unit vector perpendicular to t, perpendicular to the axis least aligned with it. */
static void perpendicular(const double t[3], double w[3])
{
    double ax[3] = {0, 0, 0};
    double ax0 = fabs(t[0]), ax1 = fabs(t[1]), ax2 = fabs(t[2]);
    int i = ax0 <= ax1 && ax0 <= ax2 ? 0 : ax1 <= ax2 ? 1 : 2;
    ax[i] = 1;
    d3_cross(t, ax, w);
    if (!d3_normalize(w))
        w[0] = 1, w[1] = 0, w[2] = 0;
}

/* A curve's parameters, checked. */
typedef struct curve_spec {
    double width0, width1;
    int degree;
    bool bspline;
    int type;           /* C_FLAT, C_RIBBON, C_CYLINDER */
    const param *P, *N; /* N: ribbons only */
    size_t nseg;
} curve_spec;

static sl_status read_curve(shapes_state *state, param_list *params, src_loc loc, curve_spec *c)
{
    double width;
    if (get_float(params, "width", 1.0f, loc, &width) != SL_OK ||
        get_float(params, "width0", (float)width, loc, &c->width0) != SL_OK ||
        get_float(params, "width1", (float)width, loc, &c->width1) != SL_OK)
        return SL_ERROR;
    if (c->width0 < 0 || c->width1 < 0)
        return error_at(loc, "curve widths must not be negative");
    int degree = c->degree = params_get_int(params, "degree", 3);
    if (degree != 2 && degree != 3)
        return error_at(param_loc(params, "degree", loc), "curve degree must be 2 or 3 (got %d)",
                        degree);
    const char *basis = params_get_string(params, "basis", "bezier");
    c->bspline = strcmp(basis, "bspline") == 0;
    if (!c->bspline && strcmp(basis, "bezier") != 0)
        return error_at(param_loc(params, "basis", loc),
                        "curve basis must be \"bezier\" or \"bspline\" (got \"%s\")", basis);
    param *P, *N;
    if (get_points(params, "P", &P) != SL_OK)
        return SL_ERROR;
    if (!P)
        return error_at(loc, "curve needs \"point P\"");
    size_t ncp = P->count / 3, nseg;
    if (ncp < (size_t)degree + 1 || ncp > 1u << 26)
        return error_at(P->loc, "curve of degree %d needs at least %d control points (got %zu)",
                        degree, degree + 1, ncp);
    if (!c->bspline) {
        if ((ncp - 1) % (size_t)degree)
            return error_at(P->loc,
                            "a degree %d Bezier curve needs %d + n * %d control points (got %zu)",
                            degree, degree + 1, degree, ncp);
        nseg = (ncp - 1) / (size_t)degree;
    } else {
        nseg = ncp - (size_t)degree;
    }
    const char *tname = params_get_string(params, "type", "flat");
    int type = strcmp(tname, "flat") == 0     ? C_FLAT
               : strcmp(tname, "ribbon") == 0 ? C_RIBBON
                                              : C_CYLINDER;
    if (type == C_CYLINDER && strcmp(tname, "cylinder") != 0)
        error_warn_at(param_loc(params, "type", loc), "unknown curve type \"%s\"; using cylinder",
                      tname);
    if (get_array(params, "N", PARAM_NORMAL, PARAM_VECTOR3, 3, "normals (x y z)", &N) != SL_OK)
        return SL_ERROR;
    if (N && type != C_RIBBON) {
        error_warn_at(N->loc, "curve normals are only used with \"ribbon\" curves");
        N = NULL;
    } else if (type == C_RIBBON && (!N || N->count / 3 != nseg + 1)) {
        return error_at(N ? N->loc : loc,
                        "a ribbon curve with %zu segments needs %zu normals \"N\"", nseg, nseg + 1);
    }
    params_get_int(params, "splitdepth", 3); /* pbrt's intersection refinement: not needed */
    if (type != C_RIBBON && !state->curve_warned) {
        state->curve_warned = true;
        error_warn_at(loc,
                      "\"%s\" curves are approximated by ribbons of fixed orientation "
                      "(pbrt turns them towards each ray)",
                      tname);
    }
    c->type = type;
    c->P = P;
    c->N = N;
    c->nseg = nseg;
    return SL_OK;
}

/* The width direction carried from one strip vertex to the next (flat and
 * cylinder curves). */
typedef struct curve_transport {
    double w_prev[3];
    bool have_frame;
} curve_transport;

/* The 2 (pieces + 1) vertices and 2 pieces triangles of segment s, from
 * vertex base on. */
static sl_status emit_segment(const curve_spec *c, size_t s, int pieces, curve_transport *tr,
                              size_t base, ply_mesh *out)
{
    const param *N = c->N;
    double b[4][3], n0[3] = {0, 0, 1}, n1[3] = {0, 0, 1}, ang = 0;
    curve_segment(c->P->nums, c->bspline, c->degree, (int)s, b);
    if (N) {
        memcpy(n0, &N->nums[3 * s], sizeof n0), memcpy(n1, &N->nums[3 * s + 3], sizeof n1);
        if (!d3_normalize(n0) || !d3_normalize(n1))
            return error_at(N->loc, "curve normal %zu has zero length", s);
        ang = acos(fmin(fmax(d3_dot(n0, n1), 0.0), 1.0)); /* pbrt clamps to [0, 1] */
    }
    double chord[3] = {b[3][0] - b[0][0], b[3][1] - b[0][1], b[3][2] - b[0][2]};
    for (int i = 0; i <= pieces; i++) {
        double u = (double)i / pieces, p[3], t[3], w[3], n[3];
        bezier_eval(b, u, p, t);
        if (!d3_normalize(t)) { /* coincident control points at an end */
            double p2[3], t2[3];
            bezier_eval(b, u < 0.5 ? u + 1e-3 : u - 1e-3, p2, t2);
            memcpy(t, t2, sizeof t);
            if (!d3_normalize(t)) {
                memcpy(t, chord, sizeof t);
                if (!d3_normalize(t))
                    t[0] = 1, t[1] = 0, t[2] = 0;
            }
        }
        if (c->type == C_RIBBON) {
            if (ang > 1e-6) {
                double s0 = sin((1.0 - u) * ang) / sin(ang), s1 = sin(u * ang) / sin(ang);
                for (int k = 0; k < 3; k++)
                    n[k] = s0 * n0[k] + s1 * n1[k];
            } else {
                memcpy(n, n0, sizeof n);
            }
            d3_cross(n, t, w);
            if (!d3_normalize(w))
                perpendicular(t, w);
        } else {
            /* parallel transport: remove the tangent part of the last width direction */
            double dt = d3_dot(tr->w_prev, t);
            for (int k = 0; k < 3; k++)
                w[k] = tr->w_prev[k] - dt * t[k];
            if (!tr->have_frame || !d3_normalize(w))
                perpendicular(t, w);
            tr->have_frame = true;
            memcpy(tr->w_prev, w, sizeof w);
        }
        d3_cross(t, w, n); /* the strip's normal: dp/du x dp/dv */
        d3_normalize(n);
        double gu = ((double)s + u) / (double)c->nseg;
        double half = 0.5 * ((1.0 - gu) * c->width0 + gu * c->width1);
        for (int side = 0; side < 2; side++) {
            size_t id = base + 2 * (size_t)i + (size_t)side;
            double q[3], sg = side ? half : -half;
            for (int k = 0; k < 3; k++)
                q[k] = p[k] + sg * w[k];
            put3(out->P, id, q);
            put3(out->N, id, n);
            out->uv[2 * id] = (float)u, out->uv[2 * id + 1] = (float)side;
        }
    }
    for (int i = 0; i < pieces; i++) {
        uint32_t a = (uint32_t)(base + 2 * (size_t)i), e = a + 3;
        emit_tri(out, a, a + 2, e);
        emit_tri(out, a, e, a + 1);
    }
    return SL_OK;
}

static sl_status shape_curve(shapes_state *state, param_list *params, src_loc loc, ply_mesh *out)
{
    curve_spec c = {0};
    if (read_curve(state, params, loc, &c) != SL_OK)
        return SL_ERROR;
    size_t nseg = c.nseg;
    /* Pieces per segment first, to size the mesh. */
    int *pieces = malloc(nseg * sizeof *pieces);
    if (!pieces)
        return error_msg("out of memory building a curve");
    size_t nvert = 0, ntri = 0;
    for (size_t s = 0; s < nseg; s++) {
        double b[4][3], turn = 0;
        curve_segment(c.P->nums, c.bspline, c.degree, (int)s, b);
        if (c.N) {
            double n0[3], n1[3];
            memcpy(n0, &c.N->nums[3 * s], sizeof n0), memcpy(n1, &c.N->nums[3 * s + 3], sizeof n1);
            if (d3_normalize(n0) && d3_normalize(n1))
                turn = acos(fmin(fmax(d3_dot(n0, n1), 0.0), 1.0));
        }
        pieces[s] = curve_pieces(b, turn);
        nvert += 2 * ((size_t)pieces[s] + 1);
        ntri += 2 * (size_t)pieces[s];
    }
    if (mesh_alloc(out, nvert, ntri, true, true) != SL_OK) {
        free(pieces);
        return SL_ERROR;
    }
    curve_transport tr = {{0, 0, 0}, false};
    size_t base = 0;
    for (size_t s = 0; s < nseg; s++) {
        if (emit_segment(&c, s, pieces[s], &tr, base, out) != SL_OK) {
            ply_mesh_free(out);
            free(pieces);
            return SL_ERROR;
        }
        base += 2 * ((size_t)pieces[s] + 1);
    }
    free(pieces);
    return SL_OK;
}

/* ---- dispatch ---------------------------------------------------------------------------- */

/* Copies the mesh arrays of the parameters (object space), checking the indices. */
static sl_status mesh_from_arrays(size_t nverts, const double *P, const double *N, const double *uv,
                                  size_t nidx, const double *idx, src_loc loc, ply_mesh *m)
{
    if (nidx % 3 != 0)
        return error_at(loc, "the number of indices (%zu) is not a multiple of 3", nidx);
    m->nverts = nverts;
    m->ntris = nidx / 3;
    m->P = malloc(nverts * 3 * sizeof(float));
    m->indices = malloc((nidx ? nidx : 1) * sizeof(uint32_t));
    if (N)
        m->N = malloc(nverts * 3 * sizeof(float));
    if (uv)
        m->uv = malloc(nverts * 2 * sizeof(float));
    if (!m->P || !m->indices || (N && !m->N) || (uv && !m->uv))
        return error_msg("out of memory");
    for (size_t i = 0; i < nidx; i++) {
        double v = idx[i];
        if (!(v >= 0 && v < (double)nverts))
            return error_at(loc, "index %zu is %.0f, outside the %zu vertices", i, v, nverts);
        m->indices[i] = (uint32_t)v;
    }
    for (size_t i = 0; i < 3 * nverts; i++) {
        m->P[i] = (float)P[i];
        if (N)
            m->N[i] = (float)N[i];
    }
    for (size_t i = 0; uv && i < 2 * nverts; i++)
        m->uv[i] = (float)uv[i];
    return SL_OK;
}

static sl_status shape_trianglemesh(param_list *params, src_loc loc, ply_mesh *out)
{
    param *P = params_find(params, "P");
    param *idx = params_find(params, "indices");
    param *N = params_find(params, "N");
    param *uv = params_find(params, "uv");
    if (!uv)
        uv = params_find(params, "st");
    params_find(params, "S");
    if (!P || !P->nums || P->count == 0)
        return error_at(loc, "trianglemesh needs \"point P\"");
    size_t nverts = P->count / 3;
    if (!idx) {
        if (nverts != 3)
            return error_at(loc, "trianglemesh without \"integer indices\" needs exactly 3 "
                                 "vertices");
    } else if (!idx->nums) {
        return error_at(idx->loc, "indices must be integers");
    }
    const double *N_nums = NULL, *uv_nums = NULL;
    if (N) {
        if (N->count != P->count || !N->nums)
            error_warn_at(N->loc, "\"N\" has %zu values for %zu vertices; ignored", N->count / 3,
                          nverts);
        else
            N_nums = N->nums;
    }
    if (uv) {
        if (uv->count != nverts * 2 || !uv->nums)
            error_warn_at(uv->loc, "\"%s\" has %zu values for %zu vertices; ignored", uv->name,
                          uv->count, nverts);
        else
            uv_nums = uv->nums;
    }
    double tri[3] = {0, 1, 2};
    return mesh_from_arrays(nverts, P->nums, N_nums, uv_nums, idx ? idx->count : 3,
                            idx ? idx->nums : tri, loc, out);
}

/* The PLY file named by "filename", relative to the scene file that names it. */
static sl_status shape_plymesh(param_list *params, src_loc loc, ply_mesh *out)
{
    const char *file = params_get_string(params, "filename", NULL);
    if (!file)
        return error_at(loc, "plymesh needs \"string filename\"");
    char *path = fileio_resolve(loc.file, file);
    if (!path)
        return SL_ERROR;
    /* The common failures come with the directive's line in one message. */
    const char *why = fileio_why_not_regular(path);
    if (why) {
        error_at(loc, "plymesh \"%s\": %s", path, why);
        free(path);
        return SL_ERROR;
    }
    sl_status st = ply_read(path, out);
    if (st != SL_OK)
        error_at(loc, "could not read plymesh \"%s\"", path);
    free(path);
    return st;
}

float shapes_triangle_area(const shape *sh, size_t t)
{
    const uint32_t *i = &sh->indices[3 * t];
    vec3 a = v3(sh->P[3 * i[0]], sh->P[3 * i[0] + 1], sh->P[3 * i[0] + 2]);
    vec3 b = v3(sh->P[3 * i[1]], sh->P[3 * i[1] + 1], sh->P[3 * i[1] + 2]);
    vec3 c = v3(sh->P[3 * i[2]], sh->P[3 * i[2] + 1], sh->P[3 * i[2] + 2]);
    return 0.5f * v3_len(v3_cross(v3_sub(b, a), v3_sub(c, a)));
}

sl_status shapes_sphere(param_list *params, src_loc loc, shape *sh)
{
    sh->radius = params_get_float(params, "radius", 1.0f);
    float r = sh->radius;
    float z0 = params_get_float(params, "zmin", -r), z1 = params_get_float(params, "zmax", r);
    sh->zmin = sl_clampf(fminf(z0, z1), -r, r);
    sh->zmax = sl_clampf(fmaxf(z0, z1), -r, r);
    sh->phimax = sl_radians(sl_clampf(params_get_float(params, "phimax", 360.0f), 0, 360));
    if (!(r > 0))
        return error_at(loc, "sphere radius must be positive");
    if (!(sh->zmax > sh->zmin) || !(sh->phimax > 0))
        return error_at(loc, "the sphere's zmin, zmax and phimax leave no surface");
    return SL_OK;
}

sl_status shapes_disk(param_list *params, src_loc loc, shape *sh)
{
    sh->radius = params_get_float(params, "radius", 1.0f);
    sh->inner_radius = params_get_float(params, "innerradius", 0.0f);
    sh->height = params_get_float(params, "height", 0.0f);
    sh->phimax = sl_radians(sl_clampf(params_get_float(params, "phimax", 360.0f), 0, 360));
    if (!(sh->radius > 0) || sh->inner_radius < 0 || sh->inner_radius >= sh->radius)
        return error_at(loc, "disk radii must satisfy 0 <= innerradius < radius");
    if (!(sh->phimax > 0))
        return error_at(loc, "the disk's phimax leaves no surface");
    return SL_OK;
}

sl_status shapes_create_mesh(shapes_state *state, const char *type, param_list *params, src_loc loc,
                             ply_mesh *out, bool *supported)
{
    memset(out, 0, sizeof *out);
    *supported = true;
    sl_status st;
    if (strcmp(type, "trianglemesh") == 0)
        st = shape_trianglemesh(params, loc, out);
    else if (strcmp(type, "plymesh") == 0)
        st = shape_plymesh(params, loc, out);
    else if (strcmp(type, "loopsubdiv") == 0)
        st = shape_loopsubdiv(params, loc, out);
    else if (strcmp(type, "cylinder") == 0)
        st = shape_quadric(Q_CYLINDER, type, params, loc, out);
    else if (strcmp(type, "cone") == 0)
        st = shape_quadric(Q_CONE, type, params, loc, out);
    else if (strcmp(type, "paraboloid") == 0)
        st = shape_quadric(Q_PARABOLOID, type, params, loc, out);
    else if (strcmp(type, "hyperboloid") == 0)
        st = shape_quadric(Q_HYPERBOLOID, type, params, loc, out);
    else if (strcmp(type, "heightfield") == 0)
        st = shape_heightfield(params, loc, out);
    else if (strcmp(type, "curve") == 0)
        st = shape_curve(state, params, loc, out);
    else {
        *supported = false;
        return SL_OK;
    }
    if (st != SL_OK)
        ply_mesh_free(out);
    return st;
}

bool shapes_reverse_flips_normals(const char *type)
{
    static const char *const flips[] = {"cylinder", "cone", "paraboloid", "hyperboloid", "curve"};
    for (size_t i = 0; i < sizeof flips / sizeof flips[0]; i++)
        if (strcmp(type, flips[i]) == 0)
            return true;
    return false;
}
