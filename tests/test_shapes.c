/* Tests of the shapes built as triangle meshes: Loop subdivision (counts,
 * hand-computed limit positions, convex hull, planar patches, normals),
 * quadrics against their implicit equations, gradients and analytic areas,
 * heightfields, curves, and malformed parameters. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#define CHECK_PARAMS_FILE "s.pbrt"
#include "check_params.h"
#include "base/error.h"
#include "pbrt/params.h"
#include "scene/shapes.h"

/* Builds the shape (all in one scene); returns its status. */
static shapes_state scene_state;
static sl_status make(const char *type, param_list *l, ply_mesh *m)
{
    bool supported = false;
    sl_status st = shapes_create_mesh(&scene_state, type, l,
                                      (src_loc){error_intern("s.pbrt"), 1, 1}, m, &supported);
    CHECK(supported);
    return st;
}

static vec3 mv(const float *a, size_t i)
{
    return v3(a[3 * i], a[3 * i + 1], a[3 * i + 2]);
}

static vec3 tri_normal(const ply_mesh *m, size_t t)
{
    const uint32_t *v = &m->indices[3 * t];
    vec3 a = mv(m->P, v[0]), b = mv(m->P, v[1]), c = mv(m->P, v[2]);
    return v3_cross(v3_sub(b, a), v3_sub(c, a)); /* length = twice the area */
}

static double mesh_area(const ply_mesh *m)
{
    double a = 0;
    for (size_t t = 0; t < m->ntris; t++)
        a += 0.5 * (double)v3_len(tri_normal(m, t));
    return a;
}

static bool indices_valid(const ply_mesh *m)
{
    for (size_t i = 0; i < 3 * m->ntris; i++)
        if (m->indices[i] >= m->nverts)
            return false;
    return true;
}

/* ---- Loop subdivision ---------------------------------------------------------------- */

static const double octa_P[] = {1, 0, 0, -1, 0, 0, 0, 1, 0, 0, -1, 0, 0, 0, 1, 0, 0, -1};
/* counter-clockwise seen from outside */
static const double octa_I[] = {0, 2, 4, 2, 1, 4, 1, 3, 4, 3, 0, 4,
                                2, 0, 5, 1, 2, 5, 3, 1, 5, 0, 3, 5};
static const double tet_P[] = {1, 1, 1, 1, -1, -1, -1, 1, -1, -1, -1, 1};
static const double tet_I[] = {0, 1, 2, 0, 3, 1, 0, 2, 3, 1, 3, 2};

static vec3 cpv(const double *P, double i)
{
    size_t k = 3 * (size_t)i;
    return v3((float)P[k], (float)P[k + 1], (float)P[k + 2]);
}

/* Closed convex control mesh: counts V' = V + E, F' = 4F, E' = 2E + 3F; the
 * limit position of a control vertex (hand computed from the Loop masks:
 * p/2 for the octahedron, valence 4; p/5 for the tetrahedron, valence 3) is
 * the same at every level; every vertex inside the hull; unit outward normals. */
static void test_loop_closed(const char *name, const double *P, size_t nv, const double *I,
                             size_t nf, double limit_scale, const char *levels_name)
{
    float maxang[5];
    for (int level = 0; level <= 4; level++) {
        param_list l;
        params_init(&l);
        add_nums(&l, PARAM_POINT3, "P", P, 3 * nv);
        add_nums(&l, PARAM_INTEGER, "indices", I, 3 * nf);
        double lv = level;
        add_nums(&l, PARAM_INTEGER, levels_name, &lv, 1);
        ply_mesh m;
        CHECK(make("loopsubdiv", &l, &m) == SL_OK);
        size_t V = nv, F = nf, E = 3 * nf / 2;
        for (int k = 0; k < level; k++) {
            size_t V2 = V + E, E2 = 2 * E + 3 * F;
            V = V2, E = E2, F *= 4;
        }
        CHECK(m.nverts == V);
        CHECK(m.ntris == F);
        CHECK(m.N != NULL);
        CHECK(indices_valid(&m));
        for (size_t i = 0; i < nv; i++)
            for (int k = 0; k < 3; k++)
                CHECK_NEAR(m.P[3 * i + k], limit_scale * P[3 * i + k], 1e-5);
        int outside = 0, bad_n = 0, inward = 0, flipped = 0;
        float mincos = 1;
        for (size_t i = 0; i < m.nverts; i++) {
            vec3 p = mv(m.P, i), n = mv(m.N, i);
            if (nv == 6) { /* the octahedron |x| + |y| + |z| <= 1 */
                if (fabsf(p.x) + fabsf(p.y) + fabsf(p.z) > 1 + 1e-5f)
                    outside++;
            } else { /* the tetrahedron's four face planes */
                for (size_t f = 0; f < nf; f++) {
                    vec3 a = cpv(P, I[3 * f]), b = cpv(P, I[3 * f + 1]), c = cpv(P, I[3 * f + 2]);
                    vec3 fn = v3_cross(v3_sub(b, a), v3_sub(c, a));
                    if (v3_dot(fn, v3_sub(p, a)) > 1e-5f)
                        outside++;
                }
            }
            if (fabsf(v3_len(n) - 1) > 1e-5f)
                bad_n++;
            if (v3_dot(n, p) <= 0) /* convex, centred at the origin */
                inward++;
        }
        for (size_t t = 0; t < m.ntris; t++) {
            const uint32_t *v = &m.indices[3 * t];
            vec3 c = v3_add(v3_add(mv(m.P, v[0]), mv(m.P, v[1])), mv(m.P, v[2]));
            vec3 g = v3_norm(tri_normal(&m, t));
            if (v3_dot(g, c) <= 0)
                flipped++;
            for (int k = 0; k < 3; k++) /* smooth: the limit normal is close to the faces' */
                mincos = fminf(mincos, v3_dot(g, mv(m.N, v[k])));
        }
        CHECK(outside == 0);
        CHECK(bad_n == 0);
        CHECK(inward == 0);
        CHECK(flipped == 0);
        maxang[level] = acosf(mincos) * 180 / SL_PI;
        /* by symmetry the control vertices' normals point along them */
        for (size_t i = 0; i < nv; i++) {
            vec3 d = v3_norm(v3((float)P[3 * i], (float)P[3 * i + 1], (float)P[3 * i + 2]));
            CHECK(v3_dot(mv(m.N, i), d) > 1 - 1e-5f);
        }
        if (level == 4)
            printf("%s level 4: %zu vertices, %zu triangles, area %.5f\n", name, m.nverts, m.ntris,
                   mesh_area(&m));
        ply_mesh_free(&m);
        CHECK(l.items[2].used);
        params_free(&l);
    }
    /* smooth limit normals: the faces around each vertex turn towards its
     * normal as the mesh is refined (measured 55 43 32 23 16 degrees for the
     * octahedron, 71 56 38 23 12 for the tetrahedron) */
    printf("%s: largest angle between a vertex normal and its faces by level:", name);
    for (int level = 0; level <= 4; level++) {
        printf(" %.1f", (double)maxang[level]);
        if (level > 0)
            CHECK(maxang[level] < 0.8f * maxang[level - 1]);
    }
    printf(" degrees\n");
    CHECK(maxang[4] < 17);
}

/* A planar grid of regular triangles (diagonals all one way, so the interior
 * vertices have valence 6) with a boundary: it stays in its plane, normals
 * are +z (counter-clockwise from +z), interior control vertices don't move
 * (the masks reproduce affine functions), nothing leaves the square. */
static void test_loop_planar(void)
{
    enum { K = 6 };
    double P[3 * K * K], I[6 * (K - 1) * (K - 1)];
    size_t ni = 0;
    for (int j = 0; j < K; j++)
        for (int i = 0; i < K; i++) {
            double *p = &P[3 * (j * K + i)];
            p[0] = i, p[1] = j, p[2] = 0.0;
        }
    for (int j = 0; j + 1 < K; j++)
        for (int i = 0; i + 1 < K; i++) {
            int a = j * K + i, b = a + 1, c = a + K + 1, d = a + K;
            double t[6] = {a, b, c, a, c, d};
            memcpy(&I[ni], t, sizeof t);
            ni += 6;
        }
    param_list l;
    params_init(&l);
    add_nums(&l, PARAM_POINT3, "P", P, 3 * K * K);
    add_nums(&l, PARAM_INTEGER, "indices", I, ni);
    ply_mesh m;
    CHECK(make("loopsubdiv", &l, &m) == SL_OK); /* default: 3 levels */
    CHECK(m.ntris == 2 * (K - 1) * (K - 1) * 64);
    int off_plane = 0, bad_n = 0, outside = 0;
    for (size_t i = 0; i < m.nverts; i++) {
        vec3 p = mv(m.P, i), n = mv(m.N, i);
        if (fabsf(p.z) > 1e-6f)
            off_plane++;
        if (fabsf(n.x) > 1e-5f || fabsf(n.y) > 1e-5f || fabsf(n.z - 1) > 1e-5f)
            bad_n++;
        if (p.x < -1e-5f || p.y < -1e-5f || p.x > K - 1 + 1e-5f || p.y > K - 1 + 1e-5f)
            outside++;
    }
    CHECK(off_plane == 0);
    CHECK(bad_n == 0);
    CHECK(outside == 0);
    for (int j = 1; j + 1 < K; j++)
        for (int i = 1; i + 1 < K; i++) {
            size_t v = (size_t)(j * K + i);
            CHECK_NEAR(m.P[3 * v], i, 1e-5);
            CHECK_NEAR(m.P[3 * v + 1], j, 1e-5);
        }
    /* the corner (0,0) has valence 2 (one triangle): pbrt's limit rule
     * 3/5 p + 1/5 (neighbours) at level 0 */
    ply_mesh_free(&m);
    params_free(&l);
    params_init(&l);
    NUMS(&l, PARAM_POINT3, "P", 0, 0, 0, 5, 0, 0, 0, 5, 0);
    NUMS(&l, PARAM_INTEGER, "indices", 0, 1, 2);
    NUMS(&l, PARAM_INTEGER, "levels", 0);
    CHECK(make("loopsubdiv", &l, &m) == SL_OK);
    CHECK_NEAR(m.P[0], 1.0, 1e-6);
    CHECK_NEAR(m.P[1], 1.0, 1e-6);
    CHECK_NEAR(m.P[3], 3.0, 1e-6);
    CHECK_NEAR(m.P[4], 1.0, 1e-6);
    for (size_t i = 0; i < 3; i++)
        CHECK_NEAR(m.N[3 * i + 2], 1.0, 1e-6);
    ply_mesh_free(&m);
    params_free(&l);
}

/* Unused control vertices are dropped, degenerate faces too (a warning). */
static void test_loop_cleanup(void)
{
    param_list l;
    params_init(&l);
    NUMS(&l, PARAM_POINT3, "P", 9, 9, 9, 0, 0, 0, 1, 0, 0, 0, 1, 0);
    NUMS(&l, PARAM_INTEGER, "indices", 1, 2, 3, 1, 1, 2);
    NUMS(&l, PARAM_INTEGER, "nlevels", 1);
    int w = error_warning_count();
    ply_mesh m;
    CHECK(make("loopsubdiv", &l, &m) == SL_OK);
    CHECK(error_warning_count() == w + 1);
    CHECK(m.ntris == 4);
    CHECK(m.nverts == 6);
    CHECK(indices_valid(&m));
    ply_mesh_free(&m);
    params_free(&l);
}

/* Random triangle soups over a few vertices (non-manifold edges, mixed
 * winding, repeated faces): never a crash or a hang, valid finite output. */
static void test_loop_soups(void)
{
    unsigned state = 12345;
    for (int iter = 0; iter < 200; iter++) {
        double P[3 * 7], I[3 * 12];
        for (int i = 0; i < 21; i++) {
            state = state * 1103515245u + 12345u;
            P[i] = (double)((state >> 8) % 1000) / 500.0 - 1.0;
        }
        int nf = 1 + iter % 12;
        for (int i = 0; i < 3 * nf; i++) {
            state = state * 1103515245u + 12345u;
            I[i] = (double)((state >> 16) % 7);
        }
        param_list l;
        params_init(&l);
        add_nums(&l, PARAM_POINT3, "P", P, 21);
        add_nums(&l, PARAM_INTEGER, "indices", I, 3 * (size_t)nf);
        double lv = iter % 3;
        add_nums(&l, PARAM_INTEGER, "levels", &lv, 1);
        ply_mesh m;
        sl_status st = make("loopsubdiv", &l, &m);
        if (st == SL_OK) {
            CHECK(indices_valid(&m));
            int bad = 0;
            for (size_t i = 0; i < m.nverts; i++)
                if (!v3_is_finite(mv(m.P, i)) || fabsf(v3_len(mv(m.N, i)) - 1) > 1e-4f)
                    bad++;
            CHECK(bad == 0);
            ply_mesh_free(&m);
        } else {
            CHECK(m.P == NULL);
        }
        params_free(&l);
    }
}

/* ---- quadrics ------------------------------------------------------------------------ */

typedef struct qcase {
    const char *type;
    double radius, zmin, zmax, height, phimax;
    double p1[3], p2[3];
    int orient; /* +1: N along the outward gradient, -1 against (pbrt's formula) */
} qcase;

static double hyp_rho2(const qcase *c, double t)
{
    double x = (1 - t) * c->p1[0] + t * c->p2[0], y = (1 - t) * c->p1[1] + t * c->p2[1];
    return x * x + y * y;
}

/* Implicit function (> 0 away from the axis) and its gradient at p. */
static double implicit(const qcase *c, const double p[3], double g[3])
{
    double x = p[0], y = p[1], z = p[2];
    if (strcmp(c->type, "cylinder") == 0) {
        g[0] = 2 * x, g[1] = 2 * y, g[2] = 0;
        return x * x + y * y - c->radius * c->radius;
    }
    if (strcmp(c->type, "cone") == 0) {
        double k = c->radius / c->height;
        g[0] = 2 * x, g[1] = 2 * y, g[2] = -2 * k * k * (z - c->height);
        return x * x + y * y - k * k * (z - c->height) * (z - c->height);
    }
    if (strcmp(c->type, "paraboloid") == 0) {
        double k = c->zmax / (c->radius * c->radius);
        g[0] = 2 * k * x, g[1] = 2 * k * y, g[2] = -1;
        return k * (x * x + y * y) - z;
    }
    /* the surface swept by the segment p1 p2: rho^2 = |lerp_xy(t(z))|^2 */
    double t = (z - c->p1[2]) / (c->p2[2] - c->p1[2]), h = 1e-6;
    double drho2 = (hyp_rho2(c, t + h) - hyp_rho2(c, t - h)) / (2 * h) / (c->p2[2] - c->p1[2]);
    g[0] = 2 * x, g[1] = 2 * y, g[2] = -drho2;
    return x * x + y * y - hyp_rho2(c, t);
}

/* Area of the surface of revolution, by Simpson's rule over the meridian. */
static double analytic_area(const qcase *c)
{
    double phimax = c->phimax * M_PI / 180;
    if (strcmp(c->type, "cylinder") == 0)
        return phimax * c->radius * fabs(c->zmax - c->zmin);
    if (strcmp(c->type, "cone") == 0)
        return 0.5 * phimax * c->radius * sqrt(c->radius * c->radius + c->height * c->height);
    if (strcmp(c->type, "paraboloid") == 0) {
        /* rho^2 = z / k: A = phimax * int sqrt(z / k + 1 / (4 k^2)) dz */
        double k = c->zmax / (c->radius * c->radius), e = 1 / (4 * k * k);
        return phimax * (2 * k / 3) * (pow(c->zmax / k + e, 1.5) - pow(c->zmin / k + e, 1.5));
    }
    int n = 4000;
    double sum = 0, dz = c->p2[2] - c->p1[2];
    for (int i = 0; i <= n; i++) {
        double t = (double)i / n, h = 1e-6;
        double rho = sqrt(hyp_rho2(c, t));
        double drho = (sqrt(hyp_rho2(c, t + h)) - sqrt(hyp_rho2(c, t - h))) / (2 * h);
        double f = rho * sqrt(drho * drho + dz * dz);
        sum += f * (i == 0 || i == n ? 1 : i % 2 ? 4 : 2);
    }
    return phimax * sum / (3.0 * n);
}

static void test_quadric(const qcase *c)
{
    param_list l;
    params_init(&l);
    if (strcmp(c->type, "hyperboloid") == 0) {
        add_nums(&l, PARAM_POINT3, "p1", c->p1, 3);
        add_nums(&l, PARAM_POINT3, "p2", c->p2, 3);
    } else {
        add_nums(&l, PARAM_FLOAT, "radius", &c->radius, 1);
        if (strcmp(c->type, "cone") == 0) {
            add_nums(&l, PARAM_FLOAT, "height", &c->height, 1);
        } else {
            add_nums(&l, PARAM_FLOAT, "zmin", &c->zmin, 1);
            add_nums(&l, PARAM_FLOAT, "zmax", &c->zmax, 1);
        }
    }
    add_nums(&l, PARAM_FLOAT, "phimax", &c->phimax, 1);
    ply_mesh m;
    CHECK(make(c->type, &l, &m) == SL_OK);
    CHECK(m.N && m.uv && m.ntris > 0 && indices_valid(&m));
    double phimax = c->phimax * M_PI / 180, scale = 0;
    int off = 0, bad_uv = 0, bad_n = 0, bad_orient = 0, bad_wind = 0;
    float umin = 1, umax = 0, vmin = 1, vmax = 0;
    for (size_t i = 0; i < m.nverts; i++)
        scale = fmax(scale, v3_len(mv(m.P, i)));
    for (size_t i = 0; i < m.nverts; i++) {
        double p[3] = {m.P[3 * i], m.P[3 * i + 1], m.P[3 * i + 2]}, g[3];
        vec3 n = mv(m.N, i);
        float u = m.uv[2 * i], v = m.uv[2 * i + 1];
        umin = fminf(umin, u), umax = fmaxf(umax, u), vmin = fminf(vmin, v), vmax = fmaxf(vmax, v);
        if (fabs(implicit(c, p, g)) > 1e-5 * scale * scale)
            off++;
        if (fabsf(v3_len(n) - 1) > 1e-5f)
            bad_n++;
        double gl = sqrt(g[0] * g[0] + g[1] * g[1] + g[2] * g[2]);
        if (gl > 1e-3 * scale) {
            double d = ((double)n.x * g[0] + (double)n.y * g[1] + (double)n.z * g[2]) / gl;
            if (fabs(fabs(d) - 1) > 1e-4)
                bad_n++;
            if (d * c->orient < 0)
                bad_orient++;
        }
        /* pbrt's (u, v): u = phi / phimax (phi from the start of the
         * meridian), v along z from zmin (cone: z / height) */
        double z0, z1, a0 = 0;
        if (strcmp(c->type, "cone") == 0) {
            z0 = 0, z1 = c->height;
        } else if (strcmp(c->type, "hyperboloid") == 0) {
            z0 = c->p1[2], z1 = c->p2[2];
            double t = (p[2] - z0) / (z1 - z0);
            a0 = atan2((1 - t) * c->p1[1] + t * c->p2[1], (1 - t) * c->p1[0] + t * c->p2[0]);
        } else {
            z0 = fmin(c->zmin, c->zmax), z1 = fmax(c->zmin, c->zmax);
        }
        if (fabs((p[2] - z0) / (z1 - z0) - (double)v) > 1e-5)
            bad_uv++;
        double rho = sqrt(p[0] * p[0] + p[1] * p[1]);
        if (rho > 1e-3 * scale) {
            double phi = atan2(p[1], p[0]) - a0;
            double du = fmod(phi - (double)u * phimax + 5 * M_PI, 2 * M_PI) - M_PI;
            if (fabs(du) > 1e-4)
                bad_uv++;
        }
    }
    for (size_t t = 0; t < m.ntris; t++) {
        const uint32_t *v = &m.indices[3 * t];
        vec3 ns = v3_add(v3_add(mv(m.N, v[0]), mv(m.N, v[1])), mv(m.N, v[2]));
        if (v3_dot(tri_normal(&m, t), ns) <= 0)
            bad_wind++;
    }
    CHECK(off == 0);
    CHECK(bad_n == 0);
    CHECK(bad_orient == 0);
    CHECK(bad_uv == 0);
    CHECK(bad_wind == 0);
    CHECK(umin == 0 && umax == 1 && vmin == 0 && vmax == 1);
    /* inscribed facets: the relative area error is O(h^2) in the grid step,
     * h = 2 pi / 128 around (and finer along): bounded by h^2 = 2.4e-3
     * (measured 1e-4 .. 6.5e-4) */
    double A = mesh_area(&m), Aref = analytic_area(c);
    printf("%s r=%g phimax=%g: %zu triangles, area %.6f, analytic %.6f, rel. error %.2e\n", c->type,
           c->radius, c->phimax, m.ntris, A, Aref, (A - Aref) / Aref);
    CHECK_NEAR(A / Aref, 1.0, (2 * M_PI / 128) * (2 * M_PI / 128));
    ply_mesh_free(&m);
    params_free(&l);
}

static void test_quadrics(void)
{
    static const qcase cases[] = {
        {"cylinder", 1, -1, 1, 0, 360, {0}, {0}, 1},
        {"cylinder", 2.5, 3, 0.5, 0, 90, {0}, {0}, 1}, /* zmin > zmax: swapped */
        {"cone", 1, 0, 0, 1, 360, {0}, {0}, 1},
        {"cone", 0.5, 0, 0, 2, 200, {0}, {0}, 1},
        {"paraboloid", 1, 0, 1, 0, 360, {0}, {0}, 1},
        {"paraboloid", 2, 0.5, 3, 0, 270, {0}, {0}, 1},
        {"hyperboloid", 0, 0, 0, 0, 360, {1, -1, -1}, {1, 1, 1}, 1}, /* x^2+y^2-z^2 = 1 */
        {"hyperboloid", 0, 0, 0, 0, 360, {0, 0, 0}, {1, 1, 1}, 1},   /* pbrt's default: a cone */
        {"hyperboloid", 0, 0, 0, 0, 120, {0.5, 0, 0.2}, {0.3, 1, 2}, 1},
        {"hyperboloid", 0, 0, 0, 0, 360, {1, 1, 1}, {0, 0, 0}, -1}, /* z decreasing: inward */
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++)
        test_quadric(&cases[i]);
    /* the defaults of pbrt-v3 */
    const char *types[] = {"cylinder", "cone", "paraboloid", "hyperboloid"};
    for (int i = 0; i < 4; i++) {
        param_list l;
        params_init(&l);
        ply_mesh m;
        CHECK(make(types[i], &l, &m) == SL_OK);
        vec3 lo = v3s(1e30f), hi = v3s(-1e30f);
        for (size_t v = 0; v < m.nverts; v++)
            lo = v3_min(lo, mv(m.P, v)), hi = v3_max(hi, mv(m.P, v));
        static const float want[4][6] = {{-1, -1, -1, 1, 1, 1},
                                         {-1, -1, 0, 1, 1, 1},
                                         {-1, -1, 0, 1, 1, 1},
                                         {-1.4142136f, -1.4142136f, 0, 1.4142136f, 1.4142136f, 1}};
        CHECK_NEAR(lo.x, want[i][0], 1e-3);
        CHECK_NEAR(lo.y, want[i][1], 1e-3);
        CHECK_NEAR(lo.z, want[i][2], 1e-6);
        CHECK_NEAR(hi.x, want[i][3], 1e-3);
        CHECK_NEAR(hi.y, want[i][4], 1e-3);
        CHECK_NEAR(hi.z, want[i][5], 1e-6);
        ply_mesh_free(&m);
        params_free(&l);
    }
    CHECK(shapes_reverse_flips_normals("cylinder"));
    CHECK(!shapes_reverse_flips_normals("loopsubdiv"));
    CHECK(!shapes_reverse_flips_normals("heightfield"));
}

/* ---- heightfield ----------------------------------------------------------------------- */

static void test_heightfield(void)
{
    param_list l;
    params_init(&l);
    NUMS(&l, PARAM_INTEGER, "nu", 3);
    NUMS(&l, PARAM_INTEGER, "nv", 2);
    NUMS(&l, PARAM_FLOAT, "Pz", 0, 1, 2, 3, 4, 5);
    ply_mesh m;
    CHECK(make("heightfield", &l, &m) == SL_OK);
    CHECK(m.nverts == 6 && m.ntris == 4 && indices_valid(&m));
    CHECK(m.uv != NULL && m.N == NULL);
    for (size_t y = 0; y < 2; y++)
        for (size_t x = 0; x < 3; x++) {
            size_t i = y * 3 + x;
            CHECK_NEAR(m.P[3 * i], x / 2.0, 1e-7);
            CHECK_NEAR(m.P[3 * i + 1], (double)y, 1e-7);
            CHECK_NEAR(m.P[3 * i + 2], (double)i, 1e-7);
            CHECK_NEAR(m.uv[2 * i], x / 2.0, 1e-7);
            CHECK_NEAR(m.uv[2 * i + 1], (double)y, 1e-7);
        }
    /* covers the unit square once, facing +z (slopes here are below 45 degrees
     * in y only by construction: z rises 3 per unit y, so test the xy area) */
    double axy = 0;
    for (size_t t = 0; t < m.ntris; t++) {
        vec3 n = tri_normal(&m, t);
        CHECK(n.z > 0);
        axy += 0.5 * (double)n.z;
    }
    CHECK_NEAR(axy, 1.0, 1e-6);
    ply_mesh_free(&m);
    params_free(&l);
}

/* ---- curves ---------------------------------------------------------------------------- */

/* de Casteljau evaluation of a cubic Bezier (independent of the module's). */
static void casteljau(const double cp[4][3], double u, double out[3])
{
    double q[4][3];
    memcpy(q, cp, sizeof q);
    for (int r = 3; r > 0; r--)
        for (int i = 0; i < r; i++)
            for (int k = 0; k < 3; k++)
                q[i][k] = (1 - u) * q[i][k] + u * q[i + 1][k];
    memcpy(out, q[0], sizeof q[0]);
}

static void test_curve_bezier(void)
{
    static const double cp[4][3] = {{0, 0, 0}, {1, 2, 0.5}, {3, -1, 1}, {4, 1, 0}};
    param_list l;
    params_init(&l);
    add_nums(&l, PARAM_POINT3, "P", &cp[0][0], 12);
    NUMS(&l, PARAM_FLOAT, "width", 0.2);
    add_str(&l, PARAM_STRING, "type", "cylinder");
    int w = error_warning_count();
    ply_mesh m;
    CHECK(make("curve", &l, &m) == SL_OK);
    CHECK(error_warning_count() == w + 1); /* the fixed-orientation warning */
    CHECK(m.ntris > 8 && indices_valid(&m));
    vec3 lo = v3s(1e30f), hi = v3s(-1e30f);
    for (int i = 0; i < 4; i++)
        lo = v3_min(lo, v3((float)cp[i][0], (float)cp[i][1], (float)cp[i][2])),
        hi = v3_max(hi, v3((float)cp[i][0], (float)cp[i][1], (float)cp[i][2]));
    int outside = 0, off_curve = 0, bad_width = 0, bad_n = 0;
    for (size_t i = 0; i < m.nverts; i++) {
        vec3 p = mv(m.P, i);
        if (p.x < lo.x - 0.1f || p.y < lo.y - 0.1f || p.z < lo.z - 0.1f || p.x > hi.x + 0.1f ||
            p.y > hi.y + 0.1f || p.z > hi.z + 0.1f)
            outside++;
    }
    for (size_t i = 0; i + 1 < m.nverts; i += 2) {
        vec3 a = mv(m.P, i), b = mv(m.P, i + 1), mid = v3_scale(v3_add(a, b), 0.5f);
        double q[3];
        casteljau(cp, m.uv[2 * i], q);
        if (v3_len(v3_sub(mid, v3((float)q[0], (float)q[1], (float)q[2]))) > 1e-5f)
            off_curve++;
        if (fabsf(v3_len(v3_sub(a, b)) - 0.2f) > 1e-5f)
            bad_width++;
        /* the strip is perpendicular to the curve: the offset has no tangent part */
        double q2[3], h = 1e-4, u = m.uv[2 * i];
        casteljau(cp, u + h <= 1 ? u + h : u - h, q2);
        vec3 tan = v3_norm(v3((float)(q2[0] - q[0]), (float)(q2[1] - q[1]), (float)(q2[2] - q[2])));
        if (fabsf(v3_dot(tan, v3_norm(v3_sub(b, a)))) > 1e-2f)
            bad_width++;
        if (fabsf(v3_dot(mv(m.N, i), tan)) > 1e-2f || fabsf(v3_len(mv(m.N, i)) - 1) > 1e-5f)
            bad_n++;
    }
    CHECK(outside == 0);
    CHECK(off_curve == 0);
    CHECK(bad_width == 0);
    CHECK(bad_n == 0);
    /* the polyline follows the curve: the strip's area is close to length * width */
    double len = 0, prev[3];
    casteljau(cp, 0, prev);
    for (int i = 1; i <= 10000; i++) {
        double q[3];
        casteljau(cp, i / 10000.0, q);
        len += sqrt((q[0] - prev[0]) * (q[0] - prev[0]) + (q[1] - prev[1]) * (q[1] - prev[1]) +
                    (q[2] - prev[2]) * (q[2] - prev[2]));
        memcpy(prev, q, sizeof q);
    }
    printf("curve: %zu triangles, area %.5f, length * width %.5f\n", m.ntris, mesh_area(&m),
           0.2 * len);
    CHECK_NEAR(mesh_area(&m), 0.2 * len, 0.01 * 0.2 * len);
    ply_mesh_free(&m);
    params_free(&l);

    /* the second flat curve does not warn again */
    params_init(&l);
    add_nums(&l, PARAM_POINT3, "P", &cp[0][0], 12);
    w = error_warning_count();
    CHECK(make("curve", &l, &m) == SL_OK);
    CHECK(error_warning_count() == w);
    ply_mesh_free(&m);
    params_free(&l);
}

/* B-spline and quadratic bases start where their Bezier equivalents do;
 * ribbons follow N; tapered widths reach 0 without trouble. */
static void test_curve_bases(void)
{
    param_list l;
    ply_mesh m;
    params_init(&l);
    NUMS(&l, PARAM_POINT3, "P", 0, 0, 0, 1, 0, 0, 2, 1, 0, 3, 0, 0, 4, 0, 0);
    add_str(&l, PARAM_STRING, "basis", "bspline");
    add_str(&l, PARAM_STRING, "type", "ribbon");
    NUMS(&l, PARAM_NORMAL, "N", 0, 0, 1, 0, 0, 2, 0, 0, 1);
    NUMS(&l, PARAM_FLOAT, "width0", 0.1);
    NUMS(&l, PARAM_FLOAT, "width1", 0.0);
    CHECK(make("curve", &l, &m) == SL_OK);
    /* start of a uniform cubic b-spline: (p0 + 4 p1 + p2) / 6 = (1, 1/6, 0) */
    vec3 mid = v3_scale(v3_add(mv(m.P, 0), mv(m.P, 1)), 0.5f);
    CHECK_NEAR(mid.x, 1.0, 1e-6);
    CHECK_NEAR(mid.y, 1 / 6.0, 1e-6);
    CHECK_NEAR(v3_len(v3_sub(mv(m.P, 0), mv(m.P, 1))), 0.1, 1e-6);
    int bad = 0;
    for (size_t i = 0; i < m.nverts; i++) /* in the plane, facing +z */
        if (fabsf(m.P[3 * i + 2]) > 1e-6f || fabsf(m.N[3 * i + 2] - 1) > 1e-5f)
            bad++;
    for (size_t t = 0; t < m.ntris; t++)
        if (tri_normal(&m, t).z <= 0)
            bad++;
    CHECK(bad == 0);
    /* the far end of the last segment has width 0: (p2 + 4 p3 + p4) / 6 */
    vec3 e0 = mv(m.P, m.nverts - 2), e1 = mv(m.P, m.nverts - 1);
    CHECK(e0.x == e1.x && e0.y == e1.y);
    CHECK_NEAR(e0.x, 3.0, 1e-6);
    CHECK_NEAR(e0.y, 1 / 6.0, 1e-6);
    CHECK(indices_valid(&m));
    ply_mesh_free(&m);
    params_free(&l);

    params_init(&l); /* quadratic Bezier: (p0 + 2 p1 + p2) / 4 at u = 1/2 */
    NUMS(&l, PARAM_POINT3, "P", 0, 0, 0, 1, 2, 0, 2, 0, 0);
    NUMS(&l, PARAM_INTEGER, "degree", 2);
    CHECK(make("curve", &l, &m) == SL_OK);
    int off = 0;
    for (size_t i = 0; i + 1 < m.nverts; i += 2) {
        double u = m.uv[2 * i], a = (1 - u) * (1 - u), b = 2 * u * (1 - u), c = u * u;
        vec3 q = v3_scale(v3_add(mv(m.P, i), mv(m.P, i + 1)), 0.5f);
        if (fabs((double)q.x - (b * 1 + c * 2)) > 1e-6 || fabs((double)q.y - b * 2) > 1e-6 || a < 0)
            off++;
    }
    CHECK(off == 0);
    ply_mesh_free(&m);
    params_free(&l);
}

/* ---- malformed parameters ----------------------------------------------------------- */

typedef void (*fill_fn)(param_list *l);

static void bad_run(const char *type, fill_fn fill, const char *what)
{
    param_list l;
    params_init(&l);
    fill(&l);
    int e = error_error_count();
    ply_mesh m;
    sl_status st = make(type, &l, &m);
    if (st != SL_ERROR || error_error_count() != e + 1 || m.P || m.indices || m.N || m.uv)
        fprintf(stderr, "malformed case \"%s\" (%s) not rejected once\n", what, type);
    CHECK(st == SL_ERROR);
    CHECK(error_error_count() == e + 1);
    CHECK(m.P == NULL && m.indices == NULL && m.N == NULL && m.uv == NULL);
    if (st == SL_OK)
        ply_mesh_free(&m);
    params_free(&l);
}

static void f_loop_noidx(param_list *l)
{
    NUMS(l, PARAM_POINT3, "P", 0, 0, 0, 1, 0, 0, 0, 1, 0);
}
static void f_loop_range(param_list *l)
{
    NUMS(l, PARAM_POINT3, "P", 0, 0, 0, 1, 0, 0, 0, 1, 0);
    NUMS(l, PARAM_INTEGER, "indices", 0, 1, 3);
}
static void f_loop_negative(param_list *l)
{
    NUMS(l, PARAM_POINT3, "P", 0, 0, 0, 1, 0, 0, 0, 1, 0);
    NUMS(l, PARAM_INTEGER, "indices", 0, -1, 2);
}
static void f_loop_count(param_list *l)
{
    NUMS(l, PARAM_POINT3, "P", 0, 0, 0, 1, 0, 0, 0, 1, 0);
    NUMS(l, PARAM_INTEGER, "indices", 0, 1, 2, 1);
}
static void f_loop_levels(param_list *l)
{
    f_loop_range(l);
    l->items[1].nums[2] = 2;
    NUMS(l, PARAM_INTEGER, "levels", -1);
}
static void f_loop_ptype(param_list *l)
{
    NUMS(l, PARAM_FLOAT, "P", 0, 0, 0, 1, 0, 0, 0, 1, 0);
    NUMS(l, PARAM_INTEGER, "indices", 0, 1, 2);
}
static void f_loop_nan(param_list *l)
{
    NUMS(l, PARAM_POINT3, "P", 0, 0, 0, 1, 0, 0, 0, 1, 0);
    NUMS(l, PARAM_INTEGER, "indices", 0, 1, 2);
    l->items[0].nums[4] = NAN;
}
static void f_loop_degenerate(param_list *l)
{
    NUMS(l, PARAM_POINT3, "P", 0, 0, 0, 1, 0, 0, 0, 1, 0);
    NUMS(l, PARAM_INTEGER, "indices", 0, 0, 2);
}
static void f_cyl_radius(param_list *l)
{
    NUMS(l, PARAM_FLOAT, "radius", -1);
}
static void f_cyl_z(param_list *l)
{
    NUMS(l, PARAM_FLOAT, "zmin", 0.5);
    NUMS(l, PARAM_FLOAT, "zmax", 0.5);
}
static void f_phimax(param_list *l)
{
    NUMS(l, PARAM_FLOAT, "phimax", 0);
}
static void f_cone_height(param_list *l)
{
    NUMS(l, PARAM_FLOAT, "height", 0);
}
static void f_para_zmax(param_list *l)
{
    NUMS(l, PARAM_FLOAT, "zmin", -2);
    NUMS(l, PARAM_FLOAT, "zmax", -1);
}
static void f_hyp_same(param_list *l)
{
    NUMS(l, PARAM_POINT3, "p1", 1, 2, 3);
    NUMS(l, PARAM_POINT3, "p2", 1, 2, 3);
}
static void f_hyp_axis(param_list *l)
{
    NUMS(l, PARAM_POINT3, "p1", 0, 0, 0);
    NUMS(l, PARAM_POINT3, "p2", 0, 0, 3);
}
static void f_hf_count(param_list *l)
{
    NUMS(l, PARAM_INTEGER, "nu", 3);
    NUMS(l, PARAM_INTEGER, "nv", 3);
    NUMS(l, PARAM_FLOAT, "Pz", 0, 1, 2);
}
static void f_hf_nu(param_list *l)
{
    NUMS(l, PARAM_INTEGER, "nu", 1);
    NUMS(l, PARAM_INTEGER, "nv", 3);
    NUMS(l, PARAM_FLOAT, "Pz", 0, 1, 2);
}
static void f_hf_none(param_list *l)
{
    (void)l;
}
static void f_curve_nop(param_list *l)
{
    NUMS(l, PARAM_FLOAT, "width", 1);
}
static void f_curve_ncp(param_list *l)
{
    NUMS(l, PARAM_POINT3, "P", 0, 0, 0, 1, 0, 0, 2, 0, 0, 3, 0, 0, 4, 0, 0);
}
static void f_curve_degree(param_list *l)
{
    NUMS(l, PARAM_POINT3, "P", 0, 0, 0, 1, 0, 0, 2, 0, 0, 3, 0, 0, 4, 0, 0);
    NUMS(l, PARAM_INTEGER, "degree", 4);
}
static void f_curve_basis(param_list *l)
{
    NUMS(l, PARAM_POINT3, "P", 0, 0, 0, 1, 0, 0, 2, 0, 0, 3, 0, 0);
    add_str(l, PARAM_STRING, "basis", "catmullrom");
}
static void f_curve_ribbon(param_list *l)
{
    NUMS(l, PARAM_POINT3, "P", 0, 0, 0, 1, 0, 0, 2, 0, 0, 3, 0, 0);
    add_str(l, PARAM_STRING, "type", "ribbon");
}
static void f_curve_ribbon_n(param_list *l)
{
    f_curve_ribbon(l);
    NUMS(l, PARAM_NORMAL, "N", 0, 0, 1);
}
static void f_curve_ribbon_zero(param_list *l)
{
    f_curve_ribbon(l);
    NUMS(l, PARAM_NORMAL, "N", 0, 0, 1, 0, 0, 0);
}
static void f_curve_width(param_list *l)
{
    NUMS(l, PARAM_POINT3, "P", 0, 0, 0, 1, 0, 0, 2, 0, 0, 3, 0, 0);
    NUMS(l, PARAM_FLOAT, "width1", -1);
}

static void test_malformed(void)
{
    bad_run("loopsubdiv", f_loop_noidx, "no indices");
    bad_run("loopsubdiv", f_loop_range, "index out of range");
    bad_run("loopsubdiv", f_loop_negative, "negative index");
    bad_run("loopsubdiv", f_loop_count, "indices not a multiple of 3");
    bad_run("loopsubdiv", f_loop_levels, "negative levels");
    bad_run("loopsubdiv", f_loop_ptype, "P as floats");
    bad_run("loopsubdiv", f_loop_nan, "NaN point");
    bad_run("loopsubdiv", f_loop_degenerate, "only degenerate faces");
    bad_run("loopsubdiv", f_hf_none, "no parameters");
    bad_run("cylinder", f_cyl_radius, "negative radius");
    bad_run("cylinder", f_cyl_z, "zmin == zmax");
    bad_run("cylinder", f_phimax, "phimax 0");
    bad_run("cone", f_cone_height, "height 0");
    bad_run("cone", f_cyl_radius, "negative radius");
    bad_run("paraboloid", f_para_zmax, "zmax < 0");
    bad_run("paraboloid", f_phimax, "phimax 0");
    bad_run("hyperboloid", f_hyp_same, "p1 == p2");
    bad_run("hyperboloid", f_hyp_axis, "on the axis");
    bad_run("heightfield", f_hf_count, "Pz count");
    bad_run("heightfield", f_hf_nu, "nu 1");
    bad_run("heightfield", f_hf_none, "no parameters");
    bad_run("curve", f_curve_nop, "no P");
    bad_run("curve", f_curve_ncp, "5 Bezier points");
    bad_run("curve", f_curve_degree, "degree 4");
    bad_run("curve", f_curve_basis, "unknown basis");
    bad_run("curve", f_curve_ribbon, "ribbon without N");
    bad_run("curve", f_curve_ribbon_n, "ribbon with too few N");
    bad_run("curve", f_curve_ribbon_zero, "ribbon with a zero N");
    bad_run("curve", f_curve_width, "negative width");

    param_list l;
    params_init(&l);
    ply_mesh m;
    bool supported = true;
    shapes_state state = {0};
    CHECK(shapes_create_mesh(&state, "nurbs", &l, (src_loc){0}, &m, &supported) == SL_OK);
    CHECK(!supported);
    params_free(&l);
}

/* The curve warning is given once per scene: its memory is the caller's
 * state, so a second scene (a second render in one process) warns again. */
static void test_curve_warning_per_scene(void)
{
    static const double cp[4][3] = {{0, 0, 0}, {1, 1, 0}, {2, -1, 0}, {3, 0, 0}};
    param_list l;
    params_init(&l);
    add_nums(&l, PARAM_POINT3, "P", &cp[0][0], 12);
    shapes_state first = {0}, second = {0};
    int w = error_warning_count();
    for (int i = 0; i < 3; i++) {
        shapes_state *st = i < 2 ? &first : &second;
        ply_mesh m;
        bool supported = false;
        /* Distinct lines: the error module prints a repeated message only once. */
        CHECK(shapes_create_mesh(st, "curve", &l, test_loc(501 + i), &m, &supported) == SL_OK);
        CHECK(supported);
        ply_mesh_free(&m);
        CHECK(error_warning_count() == w + (i < 2 ? 1 : 2));
    }
    params_free(&l);
}

/* trianglemesh: the parameters' arrays, in object space; bad indices are located errors. */
static void test_trianglemesh(void)
{
    param_list l;
    params_init(&l);
    NUMS(&l, PARAM_POINT3, "P", 0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 1, 0);
    NUMS(&l, PARAM_INTEGER, "indices", 0, 1, 2, 2, 1, 3);
    NUMS(&l, PARAM_FLOAT, "uv", 0, 0, 1, 0, 0, 1, 1, 1);
    ply_mesh m;
    CHECK(make("trianglemesh", &l, &m) == SL_OK);
    CHECK(m.nverts == 4 && m.ntris == 2 && m.uv && !m.N && indices_valid(&m));
    CHECK(m.P[9] == 1 && m.P[10] == 1 && m.indices[5] == 3 && m.uv[7] == 1);
    ply_mesh_free(&m);
    params_free(&l);
    params_init(&l);
    NUMS(&l, PARAM_POINT3, "P", 0, 0, 0, 1, 0, 0, 0, 1, 0);
    NUMS(&l, PARAM_INTEGER, "indices", 0, 1, 3);
    int e = error_error_count();
    CHECK(make("trianglemesh", &l, &m) == SL_ERROR && error_error_count() == e + 1);
    params_free(&l);
}

int main(void)
{
    error_set_quiet(true);
    test_loop_closed("octahedron", octa_P, 6, octa_I, 8, 0.5, "levels");
    test_loop_closed("tetrahedron", tet_P, 4, tet_I, 4, 0.2, "nlevels");
    test_loop_planar();
    test_loop_cleanup();
    test_loop_soups();
    test_quadrics();
    test_heightfield();
    test_curve_bezier();
    test_curve_bases();
    test_malformed();
    test_curve_warning_per_scene();
    test_trianglemesh();
    return check_done("test_shapes");
}
