/* Renders scenes whose images are known in closed form and compares them
 * with the exact values, within tolerances taken from the renderer's own
 * per-pixel error estimates (random sampler, box filter, sums of squares).
 *
 * - White furnace: a convex object under a uniform infinite light never
 *   sees itself, so one bounce is exact: matte radiance is Kd*L, a mirror's
 *   Kr*L, plastic lies between Kd*L and (Kd+Ks)*L, metal below L; the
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

#include "builder.h"
#include "check.h"
#include "render.h"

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

typedef struct stats {
    double sum[3], var[3];
    int n;
} stats;

static void stats_add(stats *s, vec3 v, vec3 var)
{
    s->sum[0] += (double)v.x, s->sum[1] += (double)v.y, s->sum[2] += (double)v.z;
    s->var[0] += (double)var.x, s->var[1] += (double)var.y, s->var[2] += (double)var.z;
    s->n++;
}

static double stats_mean(const stats *s, int c) { return s->sum[c] / s->n; }
static double stats_se(const stats *s, int c) { return sqrt(s->var[c]) / s->n; }

/* Checks every sphere pixel's mean (whole sphere and each 8x8 block) lies in
 * [lo - tol, hi + tol] per channel, tol = 5 standard errors + 1e-4 relative,
 * and every background pixel is exactly L. */
static void furnace(const char *label, const char *mat, vec3 lo, vec3 hi, float L)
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
                vec3 var = film_variance(&r.film, 0, x, y);
                stats_add(&all, v, var);
                stats_add(&blocks[y / 8][x / 8], v, var);
            }
        }
    CHECK(nbackground > 1000);
    CHECK(bad_background == 0);
    CHECK(all.n > 1000);
    const float *plo = &lo.x, *phi = &hi.x;
    printf("%s: sphere mean %.5f %.5f %.5f (se %.2g), expected [%g, %g]\n", label,
           stats_mean(&all, 0), stats_mean(&all, 1), stats_mean(&all, 2), stats_se(&all, 1),
           (double)lo.y, (double)hi.y);
    for (int c = 0; c < 3; c++) {
        double m = stats_mean(&all, c), tol = 5 * stats_se(&all, c) + 1e-4 * (double)phi[c];
        CHECK(all.var[c] > 0); /* an estimate of zero would make the tolerance meaningless */
        CHECK(m >= (double)plo[c] - tol);
        CHECK(m <= (double)phi[c] + tol);
    }
    int nblocks = 0, bad_blocks = 0;
    for (int by = 0; by < FRES / 8; by++)
        for (int bx = 0; bx < FRES / 8; bx++) {
            const stats *b = &blocks[by][bx];
            if (b->n < 16)
                continue;
            nblocks++;
            for (int c = 0; c < 3; c++) {
                double m = stats_mean(b, c), tol = 5 * stats_se(b, c) + 1e-4 * (double)phi[c];
                if (!(m >= (double)plo[c] - tol && m <= (double)phi[c] + tol)) {
                    if (bad_blocks++ < 5)
                        fprintf(stderr, "%s: block (%d, %d) channel %d mean %g outside [%g, %g] "
                                "+- %g\n", label, bx, by, c, m, (double)plo[c], (double)phi[c],
                                tol);
                }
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
#define PSUB 16     /* sub-pixel grid for the exact pixel integrals */

typedef struct dvec {
    double x, y, z;
} dvec;

static dvec dv(double x, double y, double z) { return (dvec){x, y, z}; }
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
    dvec d = dv(c->right.x * cx + c->up.x * cy + c->dir.x, c->right.y * cx + c->up.y * cy + c->dir.y,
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
                    fprintf(stderr, "point-plane: block (%d, %d) channel %d: %g, exact %g, "
                            "tolerance %g\n", bx, by, c, m, e, tol);
            }
        }
    CHECK(bad_blocks == 0);
    double n = PRES * PRES;
    printf("point-plane: image mean %.6f, exact %.6f (se %.2g); worst block error %.2f of "
           "tolerance\n", img / n, img_exact / n, sqrt(img_var) / n, worst);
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
             "\"point to\" [0 0 0]", E, E, E, from.x, from.y, from.z);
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
            if (!(fabs((double)v.x - want) <= 1e-4 * want && fabs((double)v.y - want) <= 1e-4 * want &&
                  fabs((double)v.z - want) <= 1e-4 * want) && bad++ < 3)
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
            v3s(0.5f), 1.0f);
    furnace("furnace-matte-0.8", "Material \"matte\" \"rgb Kd\" [0.8 0.8 0.8]", v3s(1.6f),
            v3s(1.6f), 2.0f);
    furnace("furnace-matte-rgb", "Material \"matte\" \"rgb Kd\" [0.2 0.5 0.9]",
            v3(0.3f, 0.75f, 1.35f), v3(0.3f, 0.75f, 1.35f), 1.5f);
    furnace("furnace-mirror", "Material \"mirror\" \"rgb Kr\" [0.7 0.7 0.7]", v3s(0.7f),
            v3s(0.7f), 1.0f);
    /* pbrt-v3 plastic adds an uncoupled Lambertian lobe to a microfacet lobe
     * (albedo <= 1) scaled by Ks. */
    furnace("furnace-plastic", "Material \"plastic\" \"rgb Kd\" [0.4 0.4 0.4] "
            "\"rgb Ks\" [0.4 0.4 0.4] \"float roughness\" 0.1",
            v3s(0.4f), v3s(0.8f), 1.0f);
    furnace("furnace-metal", "Material \"metal\" \"float roughness\" 0.2", v3s(0.0f), v3s(1.0f),
            1.0f);
    point_light_plane();
    distant_light_plane();
    return check_done("test_render_analytic");
}
