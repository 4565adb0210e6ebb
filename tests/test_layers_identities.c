/* Shadow layers: the identities that hold sample by sample, and exact
 * values (docs METHOD.md).
 *
 * Per-light and direct/indirect splits sum to their layer to float rounding
 * (and each light's part is, in expectation, the shadow of that light
 * alone); no casters is the plain render of the same seed; the skip
 * probability moves noise, not means; a no-self-shadow caster and a
 * non-catcher get exactly no shadow layer; and a point light over a plane
 * gives an exact direct shadow in closed form, one sphere and two. The
 * comparisons are in check_layers.h. */
#include "check_layers.h"
#include "check_exact.h"
#include "check_names.h"

static void test_identities(int spp)
{
    scene s;
    if (!load("two_lights", scene_two_lights, &s))
        return;
    render_result R;
    spec sp = spec_make(spp, 101);
    sp.split_lights = 1;
    sp.split_direct = 1;
    if (render_ok(&s, sp, &R, "split lights")) {
        int total = layer_of(&R, "Shadow.Ball");
        int l[2] = {layer_of(&R, check_layer(LAYER_SHADOW, "Ball", 0, LAYER_PART_ALL)),
                    layer_of(&R, check_layer(LAYER_SHADOW, "Ball", 1, LAYER_PART_ALL))};
        check_sum_exact("two lights: Light0 + Light1 == Shadow", &R.film, total, l, 2);
        for (int i = 0; i < 2; i++) {
            char label[96];
            int parts[2] = {
                layer_of(&R, check_layer(LAYER_SHADOW, "Ball", i, LAYER_PART_DIRECT)),
                layer_of(&R, check_layer(LAYER_SHADOW, "Ball", i, LAYER_PART_INDIRECT))};
            snprintf(label, sizeof label, "two lights: Light%d Direct + Indirect", i);
            check_sum_exact(label, &R.film, l[i], parts, 2);
        }
        /* Both lights shadow the floor: neither part is empty. */
        check_signal("two lights: Shadow.Ball.Light0", &R.film, l[0], NULL, 10);
        check_signal("two lights: Shadow.Ball.Light1", &R.film, l[1], NULL, 10);
        check_signal(
            "two lights: Shadow.Ball.Light0.Indirect", &R.film,
            film_find_layer(&R.film, check_layer(LAYER_SHADOW, "Ball", 0, LAYER_PART_INDIRECT)),
            NULL, 5);
        CHECK(film_find_layer(&R.film, check_layer(LAYER_SHADOW, "Ball", 2, LAYER_PART_ALL)) < 0);
    }
    /* Per light, statistically: light i's part is the shadow layer of the
     * scene with light i alone. */
    static const char *const alone[2] = {
        CAMERA "Integrator \"shadow\" \"integer maxdepth\" [5] \"string casters\" [\"Ball\"]\n"
               "WorldBegin\n" AREA_LIGHT("5 5 5") FLOOR WALL MATTE_BALL,
        CAMERA "Integrator \"shadow\" \"integer maxdepth\" [5] \"string casters\" [\"Ball\"]\n"
               "WorldBegin\n"
               "LightSource \"point\" \"rgb I\" [3 3 3] \"point from\" [1.5 -1 2.5]\n" FLOOR WALL
                   MATTE_BALL,
    };
    for (int i = 0; i < 2 && R.film.nlayers > 0; i++) {
        scene one;
        render_result O;
        if (!load("one light", alone[i], &one))
            continue;
        if (render_ok(&one, spec_make(spp, 110 + (unsigned long long)i), &O, "one light")) {
            char label[128], name[32];
            snprintf(name, sizeof name, "%s", check_layer(LAYER_SHADOW, "Ball", i, LAYER_PART_ALL));
            snprintf(label, sizeof label, "two lights: %s - Shadow of light %d alone", name, i);
            int lr = layer_of(&R, name), lo = layer_of(&O, "Shadow.Ball");
            expr e = {{{&R.film, lr, 1}, {&O.film, lo, -1}}, 2, NULL, NULL};
            check_zero(label, &e);
        }
        render_result_free(&O);
        scene_free(&one);
    }
    render_result_free(&R);

    render_result D;
    sp = spec_make(spp, 102);
    sp.split_direct = 1;
    if (render_ok(&s, sp, &D, "split direct")) {
        int total = layer_of(&D, "Shadow.Ball");
        int parts[2] = {layer_of(&D, check_layer(LAYER_SHADOW, "Ball", -1, LAYER_PART_DIRECT)),
                        layer_of(&D, check_layer(LAYER_SHADOW, "Ball", -1, LAYER_PART_INDIRECT))};
        check_sum_exact("two lights: Direct + Indirect == Shadow", &D.film, total, parts, 2);
        check_signal("two lights: Shadow.Ball.Indirect", &D.film, parts[1], NULL, 5);
        CHECK(film_find_layer(&D.film, check_layer(LAYER_SHADOW, "Ball", 0, LAYER_PART_ALL)) < 0);
    }
    render_result_free(&D);

    /* The skip probability moves noise between layers, not their means. */
    render_result A, Bq;
    spec sa = spec_make(spp, 103), sb = spec_make(spp, 104);
    sa.skip = 0.25f;
    sb.skip = 0.75f;
    if (render_ok(&s, sa, &A, "skip 0.25") && render_ok(&s, sb, &Bq, "skip 0.75")) {
        expr e = {{{&A.film, 0, 1}, {&Bq.film, 0, -1}}, 2, NULL, NULL};
        check_zero("skipprob 0.25 vs 0.75: I", &e);
        int la = layer_of(&A, "Shadow.Ball"), lb = layer_of(&Bq, "Shadow.Ball");
        expr e2 = {{{&A.film, la, 1}, {&Bq.film, lb, -1}}, 2, NULL, NULL};
        check_zero("skipprob 0.25 vs 0.75: Shadow.Ball", &e2);
        CHECK(A.has_shadow && fabsf(A.shadow.skip_prob - 0.25f) < 1e-6f);
    }
    render_result_free(&A);
    render_result_free(&Bq);

    /* No casters: the main layer is the plain render of the same seed. */
    render_result N, P;
    spec sn = spec_make(spp / 4, 105), sq = spec_make(spp / 4, 105);
    sn.casters = "";
    sq.plain = true;
    if (render_ok(&s, sn, &N, "no casters") && render_ok(&s, sq, &P, "plain")) {
        CHECK(N.film.nlayers == 1);
        int diff = 0;
        double sum = 0;
        for (int y = 0; y < N.film.height; y++)
            for (int x = 0; x < N.film.width; x++) {
                vec3 a = film_value(&N.film, 0, x, y), b = film_value(&P.film, 0, x, y);
                if (memcmp(&a, &b, sizeof a) != 0)
                    diff++;
                sum += (double)v3_avg(a);
            }
        if (verbose || diff)
            printf("no casters vs plain, same seed: %d pixels differ\n", diff);
        CHECK(diff == 0);
        CHECK(sum > 0);
    }
    render_result_free(&N);
    render_result_free(&P);
    scene_free(&s);

    /* The same with a shadow integrator that names no caster. */
    static const char *no_casters = CAMERA "Integrator \"shadow\" \"integer maxdepth\" [5]\n"
                                           "WorldBegin\n" AREA_LIGHT("5 5 5") FLOOR WALL MATTE_BALL;
    if (!load("no_casters", no_casters, &s))
        return;
    sn = spec_make(spp / 4, 106), sq = spec_make(spp / 4, 106);
    sq.plain = true;
    if (render_ok(&s, sn, &N, "no casters") && render_ok(&s, sq, &P, "plain")) {
        int diff = 0;
        for (int y = 0; y < N.film.height; y++)
            for (int x = 0; x < N.film.width; x++) {
                vec3 a = film_value(&N.film, 0, x, y), b = film_value(&P.film, 0, x, y);
                diff += memcmp(&a, &b, sizeof a) != 0;
            }
        CHECK(diff == 0);
        CHECK(N.film.nlayers == 1);
    }
    render_result_free(&N);
    render_result_free(&P);
    scene_free(&s);
}

/* ---- no-self-shadow: the caster's own surface gets no shadow layer ---- */

static void test_noself(int spp)
{
    scene s;
    if (!load("noself", scene_noself, &s))
        return;
    render_result R, F;
    bool mask[RES * RES];
    int n = ball_pixels(&s, RES, RES, noself_geo, 2, mask);
    CHECK(n >= 20);
    spec sp = spec_make(spp, 201);
    spec sf = spec_make(spp, 202);
    sf.noself = ""; /* the same scene with the self-shadow separated */
    if (render_ok(&s, sp, &R, "noself") && render_ok(&s, sf, &F, "self")) {
        int l = layer_of(&R, "Shadow.Ball"), lf = layer_of(&F, "Shadow.Ball");
        int nonzero = 0;
        for (int i = 0; i < RES * RES; i++)
            if (mask[i] && l >= 0 && !v3_is_black(film_value(&R.film, l, i % RES, i / RES)))
                nonzero++;
        if (verbose || nonzero)
            printf("noself: %d of %d ball pixels with a non-zero Shadow.Ball\n", nonzero, n);
        CHECK(nonzero == 0);
        /* Separated, the ball's shadow on itself (the point light's terminator
         * and the area light hidden by the ball's upper half) is there. */
        check_signal("self shadow: Shadow.Ball on the ball", &F.film, lf, mask, 5);
    }
    render_result_free(&R);
    render_result_free(&F);
    scene_free(&s);
}

/* ---- custom catchers: no shadow layer on what is not a catcher ---- */

/* Whether the ray meets the wall plane y = 2 (z > 0) before the floor, and
 * misses the ball (grown by a margin). */
static bool sees_wall(ray r)
{
    if (hits_sphere(r.o, r.d, BALL_X, BALL_Y, BALL_Z, BALL_R + 0.02))
        return false;
    if (!(r.d.y > 0))
        return false;
    double t = (2.0 - (double)r.o.y) / (double)r.d.y;
    return (double)r.o.z + t * (double)r.d.z > 0.02;
}

static void test_catcher_rule(int spp)
{
    /* Direct lighting only: a camera path that starts on the wall or the
     * ball never reaches a catcher, so it adds nothing to Shadow.Ball. */
    static const char *text = CAMERA
        "Integrator \"shadow\" \"integer maxdepth\" [1] \"string casters\" [\"Ball\"]\n"
        "  \"string catchers\" [\"Floor\"]\n"
        "WorldBegin\n" AREA_LIGHT(
            "5 5 5") "LightSource \"point\" \"rgb I\" [3 3 3] \"point from\" [0 -1.5 1.2]\n" FLOOR
            WALL MATTE_BALL;
    scene s;
    if (!load("catcher rule", text, &s))
        return;
    bool wall[RES * RES], ball[RES * RES];
    int nwall = 0;
    camera cam;
    camera_init(&cam, &s.camera, RES, RES);
    for (int y = 0; y < RES; y++)
        for (int x = 0; x < RES; x++) {
            bool all = true;
            for (int j = 0; j <= 8 && all; j++)
                for (int i = 0; i <= 8 && all; i++) {
                    ray r;
                    camera_ray(&cam, (float)x + (float)i / 8, (float)y + (float)j / 8,
                               v2(0.5f, 0.5f), &r);
                    all = sees_wall(r);
                }
            wall[y * RES + x] = all;
            nwall += all;
        }
    int nball = ball_pixels(&s, RES, RES, ball_geo, 1, ball);
    CHECK(nwall >= 100 && nball >= 20);
    render_result R, A;
    spec sa = spec_make(spp, 401);
    sa.catchers = ""; /* every surface catches */
    if (render_ok(&s, spec_make(spp, 400), &R, "catchers Floor") &&
        render_ok(&s, sa, &A, "all catchers")) {
        int l = layer_of(&R, "Shadow.Ball"), la = layer_of(&A, "Shadow.Ball");
        int nonzero = 0;
        for (int i = 0; i < RES * RES && l >= 0; i++)
            if ((wall[i] || ball[i]) && !v3_is_black(film_value(&R.film, l, i % RES, i / RES)))
                nonzero++;
        if (verbose || nonzero)
            printf("catchers Floor: %d of %d wall and ball pixels with a non-zero Shadow.Ball\n",
                   nonzero, nwall + nball);
        CHECK(nonzero == 0);
        /* With every surface a catcher the ball's shadow on the wall is there. */
        check_signal("all catchers: Shadow.Ball on the wall", &A.film, la, wall, 10);
        /* And the floor keeps its shadow either way. */
        check_signal("catchers Floor: Shadow.Ball", &R.film, l, NULL, 10);
    }
    render_result_free(&R);
    render_result_free(&A);
    scene_free(&s);
}

/* ---- an exact direct shadow (the scene and closed form: check_exact.h) ---- */

static void test_exact(int spp)
{
    enum { N = EX_RES * EX_RES };
    static double expected[N * 3], zero[N * 3];
    static bool visible[N], umbra[N], lit[N], sphere[N];
    int nvis = 0, numbra = 0, nlit = 0, nsphere = 0;
    for (int y = 0; y < EX_RES; y++)
        for (int x = 0; x < EX_RES; x++) {
            int i = y * EX_RES + x;
            bool sees = false, all_sphere = true, all_dark = true, any_dark = false;
            for (int j = 0; j <= 8; j++)
                for (int k = 0; k <= 8; k++) {
                    double px, py;
                    ex_plane_point(x + k / 8.0, y + j / 8.0, &px, &py);
                    sees |= ex_sees_sphere(px, py, EX_SR + 0.02);
                    all_sphere &= ex_sees_sphere(px, py, EX_SR - 0.02);
                    all_dark &= ex_shadowed(px, py, EX_SR - 0.02);
                    any_dark |= ex_shadowed(px, py, EX_SR + 0.02);
                }
            visible[i] = !sees;
            sphere[i] = all_sphere;
            nsphere += all_sphere;
            umbra[i] = !sees && all_dark;
            lit[i] = !sees && !any_dark;
            nvis += visible[i], numbra += umbra[i], nlit += lit[i];
            ex_pixel_mean(x, y, &expected[i * 3]);
        }
    if (verbose)
        printf("exact: %d visible plane pixels, %d in umbra, %d lit\n", nvis, numbra, nlit);
    CHECK(numbra >= 60 && nlit >= 1000 && nsphere >= 20);

    scene s;
    if (!load("exact", scene_exact, &s))
        return;
    render_result R;
    spec sp = spec_make(spp, 301);
    sp.split_direct = 1;
    if (!render_ok(&s, sp, &R, "exact")) {
        scene_free(&s);
        return;
    }
    int ls = layer_of(&R, "Shadow.Sphere");
    if (ls >= 0) {
        /* I + S is the image without the sphere, wherever the plane is seen. */
        expr e = {{{&R.film, 0, 1}, {&R.film, ls, 1}}, 2, expected, visible};
        check_zero("exact: I + Shadow == closed form", &e);
        /* Each pixel too, against a looser bound (thousands of pixels). */
        int bad = 0, wi = 0, wc = 0;
        double worst = 0, wv = 0, wsd = 0;
        for (int i = 0; i < N; i++) {
            if (!visible[i])
                continue;
            for (int c = 0; c < 3; c++) {
                double v, var, sc;
                pixel_stats(&e, i % EX_RES, i / EX_RES, c, &v, &var, &sc);
                double z = (fabs(v) - tiny(sc)) / sqrt(var > 0 ? var : 1e-30);
                if (z > worst)
                    worst = z, wi = i, wc = c, wv = v, wsd = sqrt(var);
                if (z > 6)
                    bad++;
            }
        }
        if (verbose || bad)
            printf("exact: %d pixel-channels of I + S beyond 6 sigma (worst %.2f at (%d, %d) "
                   "ch %d: diff %.3g +- %.3g, expected %.6g)\n",
                   bad, worst, wi % EX_RES, wi / EX_RES, wc, wv, wsd, expected[wi * 3 + wc]);
        CHECK(bad == 0);

        /* Lit: I is the closed form and S is exactly 0; umbra: I is exactly
         * 0 and S the closed form. */
        expr el = {{{&R.film, 0, 1}}, 1, expected, lit};
        check_zero("exact: lit I == closed form", &el);
        expr eu = {{{&R.film, ls, 1}}, 1, expected, umbra};
        check_zero("exact: umbra Shadow == closed form", &eu);
        int lit_s = 0, umbra_i = 0, sphere_s = 0;
        for (int i = 0; i < N; i++) {
            /* The camera ray is never altered: the camera sees the sphere,
             * whose lit side is unshadowed and whose dark side has f = 0. */
            if (sphere[i] && !v3_is_black(film_value(&R.film, ls, i % EX_RES, i / EX_RES)))
                sphere_s++;
            if (lit[i] && !v3_is_black(film_value(&R.film, ls, i % EX_RES, i / EX_RES)))
                lit_s++;
            if (umbra[i] && !v3_is_black(film_value(&R.film, 0, i % EX_RES, i / EX_RES)))
                umbra_i++;
        }
        if (verbose || lit_s || umbra_i)
            printf("exact: %d lit pixels with S != 0, %d umbra pixels with I != 0\n", lit_s,
                   umbra_i);
        if (verbose || sphere_s)
            printf("exact: %d of %d sphere pixels with S != 0\n", sphere_s, nsphere);
        CHECK(sphere_s == 0);
        CHECK(lit_s == 0);
        CHECK(umbra_i == 0);
        /* One bounce: every shadow is direct. */
        int ld = layer_of(&R, check_layer(LAYER_SHADOW, "Sphere", -1, LAYER_PART_DIRECT)),
            li = layer_of(&R, check_layer(LAYER_SHADOW, "Sphere", -1, LAYER_PART_INDIRECT));
        int off = 0;
        for (int i = 0; i < N && ld >= 0 && li >= 0; i++) {
            vec3 t = film_value(&R.film, ls, i % EX_RES, i / EX_RES);
            vec3 d = film_value(&R.film, ld, i % EX_RES, i / EX_RES);
            vec3 n = film_value(&R.film, li, i % EX_RES, i / EX_RES);
            off += memcmp(&t, &d, sizeof t) != 0 || !v3_is_black(n);
        }
        if (verbose || off)
            printf("exact: %d pixels where Direct != Shadow or Indirect != 0\n", off);
        CHECK(off == 0);
        /* The expected image is not 0 where it matters. */
        expr ez = {{{&R.film, ls, 1}}, 1, zero, umbra};
        zstats z = expr_stats(&ez);
        CHECK(z.mean[0] > 0.05);
    }
    render_result_free(&R);
    scene_free(&s);
}

/* Two spheres between the point light and the plane, their shadows
 * overlapping: where both block the light, no layer holds it (I, S1 and S2
 * are exactly 0); elsewhere I + S1 + S2 is the closed form. */
static const char *scene_exact_two =
    "LookAt 0 0 10  0 0 0  0 1 0\n"
    "Camera \"perspective\" \"float fov\" [40]\n"
    "Film \"image\" \"integer xresolution\" [48] \"integer yresolution\" [48]\n"
    "Sampler \"random\" \"integer pixelsamples\" [16]\n"
    "Integrator \"shadow\" \"integer maxdepth\" [1] \"string casters\" [\"Sphere\" \"Top\"]\n"
    "WorldBegin\n"
    "LightSource \"point\" \"rgb I\" [10 10 10] \"point from\" [0.8 0.5 4]\n"
    "AttributeBegin\n"
    "Material \"identifier\" \"string identifier\" \"Plane\" \"string material\" \"matte\" "
    "\"rgb Kd\" [0.5 0.3 0.2]\n" QUAD(
        -100, -100, 0, 100, -100, 0, 100, 100, 0, -100, 100,
        0) "AttributeEnd\n" SPHERE("Sphere",
                                   "\"string material\" \"matte\" \"rgb Kd\" [0.8 0.8 0.8]", 0, 0,
                                   2, 0.5)
        SPHERE("Top", "\"string material\" \"matte\" \"rgb Kd\" [0.8 0.8 0.8]", 0.52, 0.25, 3,
               0.25);

static void test_exact_two(int spp)
{
    enum { N = EX_RES * EX_RES };
    static const sphere_geo g[2] = {{0, 0, EX_SZ, EX_SR}, {0.52, 0.25, 3, 0.25}};
    static double expected[N * 3];
    static bool joint[N], single[N];
    int njoint = 0, nsingle = 0;
    for (int y = 0; y < EX_RES; y++)
        for (int x = 0; x < EX_RES; x++) {
            int i = y * EX_RES + x;
            bool sees = false, all_joint = true, any_joint = false;
            for (int j = 0; j <= 8; j++)
                for (int k = 0; k <= 8; k++) {
                    double px, py;
                    ex_plane_point(x + k / 8.0, y + j / 8.0, &px, &py);
                    for (int q = 0; q < 2; q++)
                        sees |= ex_sees(px, py, &g[q], g[q].r + 0.02);
                    all_joint &= ex_shadowed_by(px, py, &g[0], g[0].r - 0.02) &&
                                 ex_shadowed_by(px, py, &g[1], g[1].r - 0.02);
                    any_joint |= ex_shadowed_by(px, py, &g[0], g[0].r + 0.02) &&
                                 ex_shadowed_by(px, py, &g[1], g[1].r + 0.02);
                }
            joint[i] = !sees && all_joint;
            single[i] = !sees && !any_joint;
            njoint += joint[i], nsingle += single[i];
            ex_pixel_mean(x, y, &expected[i * 3]);
        }
    if (verbose)
        printf("exact two: %d pixels in the joint umbra, %d outside the joint shadow\n", njoint,
               nsingle);
    CHECK(njoint >= 20 && nsingle >= 1000);
    scene s;
    if (!load("exact two", scene_exact_two, &s))
        return;
    render_result R;
    if (render_ok(&s, spec_make(spp, 311), &R, "exact two")) {
        int l1 = layer_of(&R, "Shadow.Sphere"), l2 = layer_of(&R, "Shadow.Top");
        if (l1 >= 0 && l2 >= 0) {
            int lit = 0;
            for (int i = 0; i < N; i++)
                if (joint[i])
                    for (int l = 0; l < 3; l++)
                        lit += !v3_is_black(film_value(&R.film,
                                                       l == 0   ? 0
                                                       : l == 1 ? l1
                                                                : l2,
                                                       i % EX_RES, i / EX_RES));
            if (verbose || lit)
                printf("exact two: %d non-zero layer values in the joint umbra\n", lit);
            CHECK(lit == 0);
            expr e = {{{&R.film, 0, 1}, {&R.film, l1, 1}, {&R.film, l2, 1}}, 3, expected, single};
            check_zero("exact two: I + S1 + S2 == closed form", &e);
            check_signal("exact two: Shadow.Top", &R.film, l2, single, 20);
        }
    }
    render_result_free(&R);
    scene_free(&s);
}

int main(void)
{
    layers_test_begin();
    test_exact(quick ? 512 : 128); /* cheap; per-pixel checks need many samples */
    test_exact_two(quick ? 256 : 64);
    test_identities(quick ? 512 : 256); /* rare point-light shadows need the samples */
    test_noself(512);
    test_catcher_rule(64);
    return layers_test_end("test_layers_identities");
}
