/* Renders scenes whose images are known in closed form and compares them
 * with the exact values, within tolerances taken from the renderer's own
 * per-pixel error estimates (random sampler, box filter, sums of squares).
 *
 * - White furnace: a convex object under a uniform infinite light never
 *   sees itself, so one bounce is exact: matte radiance is Kd*L, a mirror's
 *   Kr*L, plastic lies between Kd*L and (Kd+Ks)*L, metal below L; and for
 *   rough plastic and metal (remaproughness false, so alpha is given) the
 *   exact value is the BRDF's directional albedo times L, which this file
 *   computes by its own quadrature of pbrt-v3's microfacet model. The
 *   background is exactly L.
 * - A matte plane under a point light: L(x) = Kd/pi * I * cos(theta) / d^2,
 *   integrated over each pixel's footprint through the camera mapping that
 *   pbrt-v3 defines (fov on the shorter axis, raster (0,0) top-left, camera
 *   +x = cross(up, dir)). The light is off-axis so a flipped image fails.
 * - The same plane under a distant light: constant Kd/pi * E * cos(theta). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "load/builder.h"
#include "check.h"
#include "render/render.h"

static bool quick;

/* Loads and renders scene text; false (with a failed check) on error. */
static bool render_text(const char *name, const char *text, int spp, unsigned long long seed,
                        render_result *r)
{
    scene s;
    if (builder_load_string(name, text, &s) != SL_OK) {
        CHECK(!"scene failed to load");
        return false;
    }
    render_options o = render_options_default();
    o.quiet = true;
    o.threads = 2;
    o.spp = spp;
    o.seed = seed;
    o.squares = true;
    o.previews = false;
    o.plain = true;
    sl_status st = render_scene(&s, &o, r);
    scene_free(&s);
    CHECK(st == SL_OK);
    if (st != SL_OK)
        return false;
    CHECK(r->film.dropped == 0);
    return true;
}

/* ---- white furnace ---- */

#define FRES 64
#define FFOV 30.0
#define FDIST 5.0
#define FRADIUS 1.0

/* Pixel classes: 1 entirely on the sphere, 0 entirely background, -1 mixed.
 * The silhouette seen from the axis is a circle on the image plane. */
static int furnace_class(int x, int y)
{
    double t = tan(FFOV * M_PI / 360.0);
    double r = tan(asin(FRADIUS / FDIST)) / t * (FRES / 2.0);
    double dx = x + 0.5 - FRES / 2.0, dy = y + 0.5 - FRES / 2.0;
    double c = sqrt(dx * dx + dy * dy);
    if (c + 0.75 < r)
        return 1;
    if (c - 0.75 > r)
        return 0;
    return -1;
}

/* cos(theta_o) at the sphere point seen through raster (rx, ry), 0 if the ray
 * misses. The camera looks down -z from (0, 0, FDIST); only |cos| matters, so
 * the mirror image of pbrt's camera +x = -world x does not. */
static double furnace_cos(double rx, double ry)
{
    double t = tan(FFOV * M_PI / 360.0);
    double dx = (-1 + 2 * rx / FRES) * t, dy = (1 - 2 * ry / FRES) * t, dz = -1;
    double l = sqrt(dx * dx + dy * dy + dz * dz);
    dx /= l, dy /= l, dz /= l;
    /* |o + s d|^2 = R^2 with o = (0, 0, FDIST) */
    double b = FDIST * dz, c = FDIST * FDIST - FRADIUS * FRADIUS, disc = b * b - c;
    if (disc < 0)
        return 0;
    double s = -b - sqrt(disc);
    double nx = s * dx / FRADIUS, ny = s * dy / FRADIUS, nz = (FDIST + s * dz) / FRADIUS;
    return fmax(0.0, -(nx * dx + ny * dy + nz * dz));
}

/* A reflectance model whose directional albedo E(cos theta_o) is computed
 * here by quadrature, independently of the renderer: pbrt-v3's microfacet
 * reflection with the Trowbridge-Reitz distribution and Smith masking,
 * f = D G F / (4 cos_o cos_i), F of a conductor (metal) or of pbrt-v3
 * plastic's dielectric (eta_i 1.5, eta_t 1), plus a Lambertian kd. */
#define ETAB 129
typedef struct micro_model {
    double alpha;
    bool conductor;
    double eta[3], k[3];   /* conductor */
    double kd, ks;         /* plastic: kd + ks * microfacet */
    double table[ETAB][3]; /* albedo at cos_o = i / (ETAB - 1) */
} micro_model;

static double fr_conductor(double ci, double eta, double k)
{
    /* pbrt-v3 book, eq. 8.3 and the expressions after it (eta_i = 1). */
    double c2 = ci * ci, s2 = 1 - c2, e2 = eta * eta, k2 = k * k;
    double t0 = e2 - k2 - s2;
    double a2b2 = sqrt(t0 * t0 + 4 * e2 * k2);
    double a = sqrt(fmax(0.0, 0.5 * (a2b2 + t0)));
    double t1 = a2b2 + c2, t2 = 2 * ci * a;
    double rs = (t1 - t2) / (t1 + t2);
    double t3 = c2 * a2b2 + s2 * s2, t4 = t2 * s2;
    double rp = rs * (t3 - t4) / (t3 + t4);
    return 0.5 * (rp + rs);
}

static double fr_dielectric(double ci, double ei, double et)
{
    double si = sqrt(fmax(0.0, 1 - ci * ci)), st = ei / et * si;
    if (st >= 1)
        return 1;
    double ct = sqrt(fmax(0.0, 1 - st * st));
    double rpar = (et * ci - ei * ct) / (et * ci + ei * ct);
    double rper = (ei * ci - et * ct) / (ei * ci + et * ct);
    return 0.5 * (rpar * rpar + rper * rper);
}

static double tr_lambda(double cos_t, double alpha)
{
    double tan2 = (1 - cos_t * cos_t) / (cos_t * cos_t);
    return 0.5 * (-1 + sqrt(1 + alpha * alpha * tan2));
}

static double tr_d(double cos_h, double alpha)
{
    double c2 = cos_h * cos_h, tan2 = (1 - c2) / c2, a2 = alpha * alpha;
    double e = 1 + tan2 / a2;
    return 1 / (M_PI * a2 * c2 * c2 * e * e);
}

/* Albedo for wo = (sin, 0, cos): midpoint rule in (cos theta_i, phi). */
static void micro_albedo(const micro_model *m, double co, double out[3])
{
    enum { NT = 160, NP = 320 };
    double so = sqrt(fmax(0.0, 1 - co * co));
    double acc[3] = {0, 0, 0};
    for (int i = 0; i < NT; i++) {
        double ci = (i + 0.5) / NT, si = sqrt(1 - ci * ci);
        for (int j = 0; j < NP; j++) {
            double phi = 2 * M_PI * (j + 0.5) / NP;
            double wx = si * cos(phi), wy = si * sin(phi), wz = ci;
            double hx = wx + so, hy = wy, hz = wz + co;
            double hl = sqrt(hx * hx + hy * hy + hz * hz);
            hx /= hl, hy /= hl, hz /= hl;
            double cih = wx * hx + wy * hy + wz * hz;
            double g = 1 / (1 + tr_lambda(co, m->alpha) + tr_lambda(ci, m->alpha));
            double base = tr_d(hz, m->alpha) * g / (4 * co); /* f cos_i */
            for (int c = 0; c < 3; c++) {
                double F = m->conductor ? fr_conductor(cih, m->eta[c], m->k[c])
                                        : fr_dielectric(cih, 1.5, 1.0);
                acc[c] += base * F;
            }
        }
    }
    double dw = (1.0 / NT) * (2 * M_PI / NP);
    for (int c = 0; c < 3; c++)
        out[c] = m->kd + (m->conductor ? 1.0 : m->ks) * acc[c] * dw;
}

static void micro_init(micro_model *m)
{
    for (int i = 0; i < ETAB; i++)
        micro_albedo(m, fmax(1e-4, (double)i / (ETAB - 1)), m->table[i]);
}

/* The expected pixel value over the pixel footprint (8 x 8 sub-positions). */
static void micro_pixel(const micro_model *m, int x, int y, double L, double out[3])
{
    out[0] = out[1] = out[2] = 0;
    for (int j = 0; j < 8; j++)
        for (int i = 0; i < 8; i++) {
            double co = furnace_cos(x + (i + 0.5) / 8, y + (j + 0.5) / 8);
            double u = co * (ETAB - 1);
            int k = (int)u;
            if (k >= ETAB - 1)
                k = ETAB - 2;
            double f = u - k;
            for (int c = 0; c < 3; c++)
                out[c] += ((1 - f) * m->table[k][c] + f * m->table[k + 1][c]) * L / 64;
        }
}

typedef struct stats {
    double sum[3], var[3], lo[3], hi[3];
    int n;
} stats;

static void stats_add(stats *s, vec3 v, vec3 var, const double lo[3], const double hi[3])
{
    s->sum[0] += (double)v.x, s->sum[1] += (double)v.y, s->sum[2] += (double)v.z;
    s->var[0] += (double)var.x, s->var[1] += (double)var.y, s->var[2] += (double)var.z;
    for (int c = 0; c < 3; c++)
        s->lo[c] += lo[c], s->hi[c] += hi[c];
    s->n++;
}

/* Whether the mean of the pixels in s lies within [lo, hi] (their means) up
 * to 5 standard errors plus eps relative. */
static bool stats_ok(const stats *s, int c, double eps, double *mean, double *tol)
{
    double m = s->sum[c] / s->n, lo = s->lo[c] / s->n, hi = s->hi[c] / s->n;
    double t = 5 * sqrt(s->var[c]) / s->n + eps * hi;
    *mean = m, *tol = t;
    return m >= lo - t && m <= hi + t;
}

/* Renders the sphere of material `mat` in the furnace of radiance L and
 * checks the sphere's pixels (all together and per 8x8 block) against
 * [lo, hi] * L per channel, or, with a model, against its exact pixel values
 * (eps: the relative slack for the quadrature and float sums); every
 * background pixel must be exactly L. `noisy`: the material is sampled (not
 * a perfect mirror, whose sphere pixels have no variance at all). */
static void furnace(const char *label, const char *mat, vec3 lo, vec3 hi, const micro_model *model,
                    double eps, float L, bool noisy)
{
    char text[2048];
    snprintf(text, sizeof text,
             "LookAt 0 0 %g  0 0 0  0 1 0\n"
             "Camera \"perspective\" \"float fov\" %g\n"
             "Film \"image\" \"integer xresolution\" %d \"integer yresolution\" %d\n"
             "Sampler \"random\" \"integer pixelsamples\" 16\n"
             "Integrator \"path\" \"integer maxdepth\" 100\n"
             "WorldBegin\n"
             "LightSource \"infinite\" \"rgb L\" [%g %g %g]\n"
             "%s\n"
             "Shape \"sphere\" \"float radius\" %g\n"
             "WorldEnd\n",
             FDIST, FFOV, FRES, FRES, (double)L, (double)L, (double)L, mat, FRADIUS);
    render_result r;
    if (!render_text(label, text, quick ? 16 : 64, 7, &r))
        return;
    CHECK(r.film.width == FRES && r.film.height == FRES);
    stats all = {0};
    stats blocks[FRES / 8][FRES / 8];
    memset(blocks, 0, sizeof blocks);
    int bad_background = 0, nbackground = 0;
    for (int y = 0; y < FRES; y++)
        for (int x = 0; x < FRES; x++) {
            int k = furnace_class(x, y);
            vec3 v = film_value(&r.film, 0, x, y);
            if (k == 0) {
                nbackground++;
                if (!(fabsf(v.x - L) <= 1e-5f * L && fabsf(v.y - L) <= 1e-5f * L &&
                      fabsf(v.z - L) <= 1e-5f * L)) {
                    if (bad_background++ < 3)
                        fprintf(stderr, "%s: background pixel (%d, %d) = %g %g %g, want %g\n",
                                label, x, y, (double)v.x, (double)v.y, (double)v.z, (double)L);
                }
            } else if (k == 1) {
                double plo[3], phi[3];
                if (model) {
                    micro_pixel(model, x, y, (double)L, plo);
                    memcpy(phi, plo, sizeof phi);
                } else {
                    for (int c = 0; c < 3; c++)
                        plo[c] = (double)v3_get(lo, c), phi[c] = (double)v3_get(hi, c);
                }
                vec3 var = film_variance(&r.film, 0, x, y);
                stats_add(&all, v, var, plo, phi);
                stats_add(&blocks[y / 8][x / 8], v, var, plo, phi);
            }
        }
    CHECK(nbackground > 1000);
    CHECK(bad_background == 0);
    CHECK(all.n > 1000);
    printf("%s: sphere mean %.5f %.5f %.5f (se %.2g), expected [%.5f, %.5f] (green)\n", label,
           all.sum[0] / all.n, all.sum[1] / all.n, all.sum[2] / all.n, sqrt(all.var[1]) / all.n,
           all.lo[1] / all.n, all.hi[1] / all.n);
    for (int c = 0; c < 3; c++) {
        double m, tol;
        /* An estimate of zero where there is noise would make the tolerance
         * meaningless; without noise only float rounding in the sums remains. */
        double se = sqrt(all.var[c]) / all.n;
        CHECK(noisy ? se > 0 : se <= 1e-5 * all.hi[c] / all.n);
        bool ok = stats_ok(&all, c, eps, &m, &tol);
        if (!ok)
            fprintf(stderr, "%s: channel %d: sphere mean %.6f, expected [%.6f, %.6f] +- %.3g\n",
                    label, c, m, all.lo[c] / all.n, all.hi[c] / all.n, tol);
        CHECK(ok);
    }
    int nblocks = 0, bad_blocks = 0;
    for (int by = 0; by < FRES / 8; by++)
        for (int bx = 0; bx < FRES / 8; bx++) {
            const stats *b = &blocks[by][bx];
            if (b->n < 16)
                continue;
            nblocks++;
            for (int c = 0; c < 3; c++) {
                double m, tol;
                if (!stats_ok(b, c, eps, &m, &tol) && bad_blocks++ < 5)
                    fprintf(stderr,
                            "%s: block (%d, %d) channel %d mean %g outside [%g, %g] "
                            "+- %g\n",
                            label, bx, by, c, m, b->lo[c] / b->n, b->hi[c] / b->n, tol);
            }
        }
    CHECK(nblocks >= 16);
    CHECK(bad_blocks == 0);
    render_result_free(&r);
}

/* ---- the plane under a point or distant light ---- */

#define PRES 64
#define PFOV 40.0
#define PHEIGHT 4.0 /* camera height above the plane z = 0 */
#define PKD 0.6
#define PSUB 16 /* sub-pixel grid for the exact pixel integrals */

typedef struct dvec {
    double x, y, z;
} dvec;

static dvec dv(double x, double y, double z)
{
    return (dvec){x, y, z};
}
static dvec dv_cross(dvec a, dvec b)
{
    return dv(a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x);
}
static dvec dv_norm(dvec a)
{
    double l = sqrt(a.x * a.x + a.y * a.y + a.z * a.z);
    return dv(a.x / l, a.y / l, a.z / l);
}

/* The camera: eye above the origin, looking at `look` on the plane, with
 * up = +y. Returns the plane point seen at raster (rx, ry). */
typedef struct pcam {
    dvec eye, right, up, dir;
    double t;
} pcam;

static pcam pcam_make(dvec look)
{
    pcam c;
    c.eye = dv(0, 0, PHEIGHT);
    c.dir = dv_norm(dv(look.x - c.eye.x, look.y - c.eye.y, look.z - c.eye.z));
    c.right = dv_norm(dv_cross(dv(0, 1, 0), c.dir));
    c.up = dv_cross(c.dir, c.right);
    c.t = tan(PFOV * M_PI / 360.0);
    return c;
}

static dvec pcam_plane_point(const pcam *c, double rx, double ry)
{
    double sx = -1 + 2 * rx / PRES, sy = 1 - 2 * ry / PRES; /* square image */
    double cx = sx * c->t, cy = sy * c->t;
    dvec d =
        dv(c->right.x * cx + c->up.x * cy + c->dir.x, c->right.y * cx + c->up.y * cy + c->dir.y,
           c->right.z * cx + c->up.z * cy + c->dir.z);
    double s = -c->eye.z / d.z;
    return dv(c->eye.x + s * d.x, c->eye.y + s * d.y, 0);
}

/* Radiance of the plane point p under the point light. */
static double point_radiance(dvec p, dvec lpos, double I)
{
    double dx = lpos.x - p.x, dy = lpos.y - p.y, dz = lpos.z;
    double d2 = dx * dx + dy * dy + dz * dz;
    return PKD / M_PI * I * (dz / sqrt(d2)) / d2;
}

static const char *plane_scene_fmt =
    "LookAt 0 0 %g  %g %g 0  0 1 0\n"
    "Camera \"perspective\" \"float fov\" %g\n"
    "Film \"image\" \"integer xresolution\" %d \"integer yresolution\" %d\n"
    "Sampler \"random\" \"integer pixelsamples\" 16\n"
    "Integrator \"path\" \"integer maxdepth\" 1\n"
    "WorldBegin\n"
    "%s\n"
    "Material \"matte\" \"rgb Kd\" [%g %g %g]\n"
    "Shape \"trianglemesh\" \"integer indices\" [0 1 2 0 2 3]\n"
    "    \"point P\" [-20 -20 0  20 -20 0  20 20 0  -20 20 0]\n"
    "WorldEnd\n";

static void point_light_plane(void)
{
    const dvec look = dv(0.3, 0.2, 0); /* a slightly tilted view */
    const dvec lpos = dv(0.7, -0.4, 1.2);
    const double I = 3.0;
    char lightdesc[256], text[2048];
    snprintf(lightdesc, sizeof lightdesc,
             "LightSource \"point\" \"rgb I\" [%g %g %g] \"point from\" [%g %g %g]", I, I, I,
             lpos.x, lpos.y, lpos.z);
    snprintf(text, sizeof text, plane_scene_fmt, PHEIGHT, look.x, look.y, PFOV, PRES, PRES,
             lightdesc, PKD, PKD, PKD);
    render_result r;
    if (!render_text("point-plane", text, quick ? 32 : 128, 11, &r))
        return;
    CHECK(r.film.width == PRES && r.film.height == PRES);
    pcam cam = pcam_make(look);

    /* Exact pixel means: midpoint rule on a PSUB x PSUB grid (the integrand is
     * smooth at this scale; its error is far below the tolerances). */
    static double exact[PRES][PRES];
    for (int y = 0; y < PRES; y++)
        for (int x = 0; x < PRES; x++) {
            double acc = 0;
            for (int j = 0; j < PSUB; j++)
                for (int i = 0; i < PSUB; i++) {
                    dvec p = pcam_plane_point(&cam, x + (i + 0.5) / PSUB, y + (j + 0.5) / PSUB);
                    acc += point_radiance(p, lpos, I);
                }
            exact[y][x] = acc / (PSUB * PSUB);
        }

    double img = 0, img_exact = 0, img_var = 0;
    int bad_blocks = 0;
    double worst = 0;
    for (int by = 0; by < PRES / 8; by++)
        for (int bx = 0; bx < PRES / 8; bx++) {
            double sum[3] = {0, 0, 0}, var[3] = {0, 0, 0}, ex = 0;
            for (int y = by * 8; y < by * 8 + 8; y++)
                for (int x = bx * 8; x < bx * 8 + 8; x++) {
                    vec3 v = film_value(&r.film, 0, x, y), s2 = film_variance(&r.film, 0, x, y);
                    sum[0] += (double)v.x, sum[1] += (double)v.y, sum[2] += (double)v.z;
                    var[0] += (double)s2.x, var[1] += (double)s2.y, var[2] += (double)s2.z;
                    ex += exact[y][x];
                }
            img += sum[1], img_var += var[1], img_exact += ex;
            for (int c = 0; c < 3; c++) {
                double m = sum[c] / 64, e = ex / 64, tol = 5 * sqrt(var[c]) / 64 + 1e-3 * e;
                double z = fabs(m - e) / tol;
                if (z > worst)
                    worst = z;
                if (!(fabs(m - e) <= tol) && bad_blocks++ < 5)
                    fprintf(stderr,
                            "point-plane: block (%d, %d) channel %d: %g, exact %g, "
                            "tolerance %g\n",
                            bx, by, c, m, e, tol);
            }
        }
    CHECK(bad_blocks == 0);
    double n = PRES * PRES;
    printf("point-plane: image mean %.6f, exact %.6f (se %.2g); worst block error %.2f of "
           "tolerance\n",
           img / n, img_exact / n, sqrt(img_var) / n, worst);
    CHECK_NEAR(img / n, img_exact / n, 5 * sqrt(img_var) / n + 1e-3 * img_exact / n);
    CHECK(img_var > 0);

    /* The brightest pixel must be the one under the light: a mirrored or
     * flipped image puts it elsewhere. */
    int bx = -1, by = -1, ex = -1, ey = -1;
    double bv = -1, ev = -1;
    for (int y = 0; y < PRES; y++)
        for (int x = 0; x < PRES; x++) {
            double v = (double)film_value(&r.film, 0, x, y).y;
            if (v > bv)
                bv = v, bx = x, by = y;
            if (exact[y][x] > ev)
                ev = exact[y][x], ex = x, ey = y;
        }
    printf("point-plane: brightest pixel (%d, %d), exact (%d, %d)\n", bx, by, ex, ey);
    CHECK(abs(bx - ex) <= 1 && abs(by - ey) <= 1);
    render_result_free(&r);
}

static void distant_light_plane(void)
{
    const dvec from = dv(1, -2, 3); /* light travels from `from` to the origin */
    const double E = 2.5;
    char lightdesc[256], text[2048];
    snprintf(lightdesc, sizeof lightdesc,
             "LightSource \"distant\" \"rgb L\" [%g %g %g] \"point from\" [%g %g %g] "
             "\"point to\" [0 0 0]",
             E, E, E, from.x, from.y, from.z);
    snprintf(text, sizeof text, plane_scene_fmt, PHEIGHT, 0.0, 0.0, PFOV, PRES, PRES, lightdesc,
             PKD, PKD, PKD);
    render_result r;
    if (!render_text("distant-plane", text, quick ? 4 : 16, 13, &r))
        return;
    double cos_theta = from.z / sqrt(from.x * from.x + from.y * from.y + from.z * from.z);
    double want = PKD / M_PI * E * cos_theta;
    int bad = 0;
    double sum = 0;
    for (int y = 0; y < r.film.height; y++)
        for (int x = 0; x < r.film.width; x++) {
            vec3 v = film_value(&r.film, 0, x, y);
            sum += (double)v.y;
            /* No randomness reaches the value: every sample sees the same radiance. */
            double tol = 1e-4 * want;
            if (!(fabs((double)v.x - want) <= tol && fabs((double)v.y - want) <= tol &&
                  fabs((double)v.z - want) <= tol) &&
                bad++ < 3)
                fprintf(stderr, "distant-plane: pixel (%d, %d) = %g %g %g, want %g\n", x, y,
                        (double)v.x, (double)v.y, (double)v.z, want);
        }
    printf("distant-plane: image mean %.6f, exact %.6f\n", sum / (r.film.width * r.film.height),
           want);
    CHECK(bad == 0);
    render_result_free(&r);
}

int main(void)
{
    const char *q = getenv("SL_TEST_QUICK");
    quick = q && *q && strcmp(q, "0") != 0;

    furnace("furnace-matte-0.5", "Material \"matte\" \"rgb Kd\" [0.5 0.5 0.5]", v3s(0.5f),
            v3s(0.5f), NULL, 1e-4, 1.0f, true);
    furnace("furnace-matte-0.8", "Material \"matte\" \"rgb Kd\" [0.8 0.8 0.8]", v3s(1.6f),
            v3s(1.6f), NULL, 1e-4, 2.0f, true);
    furnace("furnace-matte-rgb", "Material \"matte\" \"rgb Kd\" [0.2 0.5 0.9]",
            v3(0.3f, 0.75f, 1.35f), v3(0.3f, 0.75f, 1.35f), NULL, 1e-4, 1.5f, true);
    furnace("furnace-mirror", "Material \"mirror\" \"rgb Kr\" [0.7 0.7 0.7]", v3s(0.7f), v3s(0.7f),
            NULL, 1e-4, 1.0f, false);
    /* pbrt-v3 plastic adds an uncoupled Lambertian lobe to a microfacet lobe
     * (albedo <= 1) scaled by Ks: bounds, then the exact value. */
    furnace("furnace-plastic-bounds",
            "Material \"plastic\" \"rgb Kd\" [0.4 0.4 0.4] "
            "\"rgb Ks\" [0.4 0.4 0.4] \"float roughness\" 0.1",
            v3s(0.4f), v3s(0.8f), NULL, 1e-4, 1.0f, true);
    furnace("furnace-metal-bounds", "Material \"metal\" \"float roughness\" 0.2", v3s(0.0f),
            v3s(1.0f), NULL, 1e-4, 1.0f, true);
    static micro_model plastic = {.alpha = 0.3, .kd = 0.4, .ks = 0.4};
    micro_init(&plastic);
    furnace("furnace-plastic",
            "Material \"plastic\" \"rgb Kd\" [0.4 0.4 0.4] "
            "\"rgb Ks\" [0.4 0.4 0.4] \"float roughness\" 0.3 \"bool remaproughness\" false",
            v3s(0), v3s(0), &plastic, 2e-3, 1.0f, true);
    static micro_model metal = {
        .alpha = 0.5, .conductor = true, .eta = {0.2, 0.92, 1.1}, .k = {3.9, 2.45, 2.14}};
    micro_init(&metal);
    furnace("furnace-metal",
            "Material \"metal\" \"float roughness\" 0.5 "
            "\"bool remaproughness\" false \"rgb eta\" [0.2 0.92 1.1] \"rgb k\" [3.9 2.45 2.14]",
            v3s(0), v3s(0), &metal, 2e-3, 1.0f, true);
    point_light_plane();
    distant_light_plane();
    return check_done("test_render_analytic");
}
