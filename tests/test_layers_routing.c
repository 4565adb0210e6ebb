/* Shadow layers: the routing rules alone (METHOD.md), without rendering.
 *
 * Path states are made by the calls an integrator makes (vertex, hit,
 * segment) on a small scene, then each kind of contribution is routed: a
 * light connection along a given shadow ray (shadow_connection_dest), and
 * emission found by the continuation ray (shadow_emission_dest); the layers
 * that shadow_route touches are compared with the rule. The scene: a floor
 * and a wall, caster A (a sphere at height 2) and caster B (above A at
 * height 3.5), two point lights. Vertical shadow rays from the floor cross
 * nothing, A, B or both. */
#include <stdio.h>
#include <string.h>

#include "check.h"
#include "layers/shadow_layers.h"
#include "load/builder.h"

#define SPHERE(name, z)                                                                            \
    "AttributeBegin\n"                                                                             \
    "Material \"identifier\" \"string identifier\" \"" name "\" \"string material\" \"matte\"\n"   \
    "Translate 0 0 " #z "\nShape \"sphere\" \"float radius\" [0.5]\nAttributeEnd\n"

#define QUAD(name, P)                                                                              \
    "AttributeBegin\n"                                                                             \
    "Material \"identifier\" \"string identifier\" \"" name "\" \"string material\" \"matte\"\n"   \
    "Shape \"trianglemesh\" \"integer indices\" [0 1 2 0 2 3] \"point P\" [" P "]\nAttributeEnd\n"

static const char *const scene_text =
    "LookAt 0 -5 2  0 0 1  0 0 1\nCamera \"perspective\"\n"
    "Integrator \"shadow\" \"string casters\" [\"A\" \"B\"]\n"
    "WorldBegin\n"
    "LightSource \"point\" \"rgb I\" [1 1 1] \"point from\" [0 0 6]\n"
    "LightSource \"point\" \"rgb I\" [1 1 1] \"point from\" [4 0 6]\n" QUAD(
        "Floor", "-10 -10 0 10 -10 0 10 10 0 -10 10 0")
        QUAD("Wall", "-10 5 0 10 5 0 10 5 10 -10 5 10") SPHERE("A", 2) SPHERE("B", 3.5);

static scene S;
static accel *A;
static int shape_floor, shape_wall, shape_a, shape_b;

static int shape_of(const char *object)
{
    int obj = scene_find_object(&S, object);
    for (int i = 0; i < S.nshapes; i++)
        if (S.shapes[i].object == obj)
            return i;
    return -1;
}

/* Vertical shadow rays at x = 0 (through the spheres) or x = 2 (past
 * them); crossing nothing, A only, B only, or both. */
static const ray ray_none = {{2, 0, 0.01f}, {0, 0, 1}, 0, 5.9f};
static const ray ray_a = {{0, 0, 0.01f}, {0, 0, 1}, 0, 2.9f};
static const ray ray_b = {{0, 0, 2.75f}, {0, 0, 1}, 0, 3.1f};
static const ray ray_ab = {{0, 0, 0.01f}, {0, 0, 1}, 0, 5.9f};

typedef struct setup {
    shadow_config c;
    film f;
    bool ok;
} setup;

/* A configuration as the command line gives it (the scene names A and B). */
static void setup_init(setup *u, shadow_options o)
{
    u->ok = film_init(&u->f, 1, 1, false) == SL_OK && shadow_config_init(&u->c, &S, &o) == SL_OK &&
            shadow_config_add_layers(&u->c, &u->f) == SL_OK;
    CHECK(u->ok);
}

static void setup_free(setup *u)
{
    shadow_config_free(&u->c);
    film_free(&u->f);
}

static bool same_dest(shadow_dest a, int layer, bool direct)
{
    bool ok = a.layer == layer && a.direct == direct;
    if (!ok)
        fprintf(stderr, "  got layer %d direct %d, want layer %d direct %d\n", a.layer, a.direct,
                layer, direct);
    return ok;
}

/* The film layers shadow_route writes for d (from light light_idx), as a
 * bit set over layer indices (the test's films have fewer than 64 layers). */
static uint64_t routed(const setup *u, const shadow_path *p, shadow_dest d, int light_idx)
{
    film_sample fs;
    if (film_sample_init(&fs, &u->f) != SL_OK)
        return ~0ull;
    shadow_route(u->ok ? &u->c : NULL, p, &fs, d, light_idx, v3s(1));
    uint64_t set = 0;
    for (int l = 0; l < fs.nlayers && l < 64; l++)
        if (!v3_is_black(fs.L[l]))
            set |= 1ull << l;
    film_sample_free(&fs);
    return set;
}

static uint64_t bit(int layer)
{
    return layer >= 0 ? 1ull << layer : 0;
}

static const int *split(const setup *u, int caster, int light_idx)
{
    int nl = u->c.split_lights ? u->c.nlights : 1;
    return &u->c.layer_split[((size_t)caster * (size_t)nl + (size_t)light_idx) * 3];
}

/* A path that scattered at a floor point. */
static shadow_path on_floor(const setup *u)
{
    shadow_path p;
    shadow_path_init(&p);
    shadow_path_vertex(&u->c, &p, shape_floor);
    return p;
}

static void test_unaltered(void)
{
    setup u;
    setup_init(&u, shadow_options_default());
    shadow_path p;
    shadow_path_init(&p);
    /* The camera ray's emission, and a connection before any catcher. */
    CHECK(same_dest(shadow_emission_dest(&u.c, &p), SL_MAIN, false));
    CHECK(same_dest(shadow_connection_dest(&u.c, &p, A, &ray_none), SL_MAIN, false));
    CHECK(same_dest(shadow_connection_dest(&u.c, &p, A, &ray_a), SL_NONE, false));
    CHECK(routed(&u, &p, (shadow_dest){SL_MAIN, false}, 0) == bit(0));
    CHECK(routed(&u, &p, (shadow_dest){SL_NONE, false}, 0) == 0);
    /* A hit on a caster before alteration is an ordinary scatter. */
    rng r;
    rng_seed(&r, 1, 1);
    vec3 beta = v3s(1);
    CHECK(shadow_path_hit(&u.c, &p, shape_a, &r, false, &beta) == SHADOW_HIT_SCATTER);
    CHECK(beta.x == 1 && p.assigned < 0 && p.encountered == 0);
    /* No configuration: plain path tracing, all in the main layer. */
    CHECK(same_dest(shadow_connection_dest(NULL, &p, A, &ray_a), SL_NONE, false));
    CHECK(same_dest(shadow_connection_dest(NULL, &p, A, &ray_none), SL_MAIN, false));
    CHECK(same_dest(shadow_emission_dest(NULL, &p), SL_MAIN, false));
    setup_free(&u);
}

static void test_altered_unassigned(void)
{
    shadow_options o = shadow_options_default();
    o.split_direct = 1;
    setup u;
    setup_init(&u, o);
    shadow_path p = on_floor(&u);
    int ca = 0, cb = 1;
    CHECK(u.c.ncasters == 2 && strcmp(u.c.caster_names[ca], "A") == 0);
    CHECK(same_dest(shadow_connection_dest(&u.c, &p, A, &ray_none), SL_MAIN, false));
    /* One caster crossed by the connection: its direct shadow. */
    shadow_dest d = shadow_connection_dest(&u.c, &p, A, &ray_a);
    CHECK(same_dest(d, ca, true));
    CHECK(routed(&u, &p, d, 0) == (bit(u.c.layer_shadow[ca]) | bit(split(&u, ca, 0)[1])));
    CHECK(same_dest(shadow_connection_dest(&u.c, &p, A, &ray_b), cb, true));
    /* Two casters: no layer holds it. */
    CHECK(same_dest(shadow_connection_dest(&u.c, &p, A, &ray_ab), SL_NONE, false));
    /* Emission found by the continuation ray of an unassigned path. */
    CHECK(same_dest(shadow_emission_dest(&u.c, &p), SL_MAIN, false));
    setup_free(&u);
}

static void test_assigned(void)
{
    shadow_options o = shadow_options_default();
    o.split_direct = 1;
    o.skip_prob = 1; /* every decision skips */
    setup u;
    setup_init(&u, o);
    shadow_path p = on_floor(&u);
    int ca = 0;
    rng r;
    rng_seed(&r, 1, 2);
    vec3 beta = v3s(1);
    shadow_path_segment(&p);
    CHECK(shadow_path_hit(&u.c, &p, shape_a, &r, false, &beta) == SHADOW_HIT_SKIP);
    CHECK(beta.x == 1); /* 1 / skipprob */
    /* Emission right behind the skipped caster: direct shadow of A. */
    shadow_dest d = shadow_emission_dest(&u.c, &p);
    CHECK(same_dest(d, ca, true));
    CHECK(routed(&u, &p, d, -1) == (bit(u.c.layer_shadow[ca]) | bit(split(&u, ca, 0)[1])));
    /* Its connections pass A and are indirect shadow of A; B still blocks. */
    d = shadow_connection_dest(&u.c, &p, A, &ray_a);
    CHECK(same_dest(d, ca, false));
    CHECK(routed(&u, &p, d, 0) == (bit(u.c.layer_shadow[ca]) | bit(split(&u, ca, 0)[2])));
    CHECK(same_dest(shadow_connection_dest(&u.c, &p, A, &ray_none), ca, false));
    CHECK(same_dest(shadow_connection_dest(&u.c, &p, A, &ray_b), SL_NONE, false));
    /* The next continuation ray: its emission is indirect shadow of A. */
    shadow_path_segment(&p);
    CHECK(same_dest(shadow_emission_dest(&u.c, &p), ca, false));
    /* A skip branch (skipmode both) starts as a skip: direct, then indirect. */
    shadow_path q = on_floor(&u);
    shadow_path_branch(&u.c, &q, shape_b);
    shadow_path_segment(&q);
    CHECK(same_dest(shadow_emission_dest(&u.c, &q), 1, true));
    shadow_path_segment(&q);
    CHECK(same_dest(shadow_emission_dest(&u.c, &q), 1, false));
    setup_free(&u);

    /* Scattered on A instead (skipprob 0): A blocks from then on. */
    o.skip_prob = 0;
    setup_init(&u, o);
    p = on_floor(&u);
    beta = v3s(1);
    shadow_path_segment(&p);
    CHECK(shadow_path_hit(&u.c, &p, shape_a, &r, false, &beta) == SHADOW_HIT_SCATTER);
    CHECK(same_dest(shadow_connection_dest(&u.c, &p, A, &ray_a), SL_NONE, false));
    CHECK(same_dest(shadow_connection_dest(&u.c, &p, A, &ray_b), 1, true));
    CHECK(same_dest(shadow_emission_dest(&u.c, &p), SL_MAIN, false));
    setup_free(&u);
}

static void test_noself(void)
{
    shadow_options o = shadow_options_default();
    o.noselfshadow = "A";
    setup u;
    setup_init(&u, o);
    /* A path altered on A itself: A's shadow on A stays in the main layer,
     * that is, A blocks that connection like any surface. */
    shadow_path p;
    shadow_path_init(&p);
    shadow_path_vertex(&u.c, &p, shape_a);
    CHECK(same_dest(shadow_connection_dest(&u.c, &p, A, &ray_a), SL_NONE, false));
    CHECK(same_dest(shadow_connection_dest(&u.c, &p, A, &ray_b), 1, true));
    /* From the floor A's shadow is separated as usual. */
    p = on_floor(&u);
    CHECK(same_dest(shadow_connection_dest(&u.c, &p, A, &ray_a), 0, true));
    setup_free(&u);
    /* Without no-self-shadow, A's shadow on A is in A's layer. */
    setup_init(&u, shadow_options_default());
    shadow_path_init(&p);
    shadow_path_vertex(&u.c, &p, shape_a);
    CHECK(same_dest(shadow_connection_dest(&u.c, &p, A, &ray_a), 0, true));
    setup_free(&u);
}

static void test_catchers(void)
{
    shadow_options o = shadow_options_default();
    o.catchers = "Floor";
    setup u;
    setup_init(&u, o);
    /* The wall is no catcher: a path that starts there is not altered. */
    shadow_path p;
    shadow_path_init(&p);
    shadow_path_vertex(&u.c, &p, shape_wall);
    CHECK(same_dest(shadow_connection_dest(&u.c, &p, A, &ray_a), SL_NONE, false));
    /* Then the floor: it is, from there on. */
    shadow_path_vertex(&u.c, &p, shape_floor);
    CHECK(same_dest(shadow_connection_dest(&u.c, &p, A, &ray_a), 0, true));
    setup_free(&u);
    /* A caster group's name stands for its members. */
    o.casters = "AB=A+B";
    o.catchers = "AB";
    setup_init(&u, o);
    CHECK(u.c.ncasters == 1 && !u.c.all_catchers);
    shadow_path_init(&p);
    shadow_path_vertex(&u.c, &p, shape_floor);
    CHECK(same_dest(shadow_connection_dest(&u.c, &p, A, &ray_a), SL_NONE, false));
    shadow_path_vertex(&u.c, &p, shape_b);
    /* Altered on B, a member of AB: crossing A (the same caster) is AB's. */
    CHECK(same_dest(shadow_connection_dest(&u.c, &p, A, &ray_a), 0, true));
    CHECK(same_dest(shadow_connection_dest(&u.c, &p, A, &ray_ab), 0, true));
    setup_free(&u);
}

static void test_split_lights(void)
{
    shadow_options o = shadow_options_default();
    o.split_lights = 1;
    o.split_direct = 1;
    setup u;
    setup_init(&u, o);
    shadow_path p = on_floor(&u);
    int cb = 1;
    const int *s1 = split(&u, cb, 1), *s0 = split(&u, cb, 0);
    CHECK(s1[0] >= 0 && s1[1] >= 0 && s1[2] >= 0 && s0[0] != s1[0]);
    uint64_t total = bit(u.c.layer_shadow[cb]);
    CHECK(routed(&u, &p, (shadow_dest){cb, true}, 1) == (total | bit(s1[0]) | bit(s1[1])));
    CHECK(routed(&u, &p, (shadow_dest){cb, false}, 1) == (total | bit(s1[0]) | bit(s1[2])));
    CHECK(routed(&u, &p, (shadow_dest){cb, false}, 0) == (total | bit(s0[0]) | bit(s0[2])));
    /* A light of no known index reaches the shadow layer only. */
    CHECK(routed(&u, &p, (shadow_dest){cb, true}, -1) == total);
    setup_free(&u);
    /* Without splits, the shadow layer alone. */
    setup_init(&u, shadow_options_default());
    CHECK(routed(&u, &p, (shadow_dest){cb, true}, 1) == bit(u.c.layer_shadow[cb]));
    setup_free(&u);
}

static void test_scattered(void)
{
    shadow_options o = shadow_options_default();
    o.scattered = 1;
    setup u;
    setup_init(&u, o);
    int ca = 0;
    CHECK(u.c.layer_scattered[ca] > 0);
    shadow_path p = on_floor(&u);
    /* Not yet scattered on a caster: the main layer only. */
    CHECK(routed(&u, &p, (shadow_dest){SL_MAIN, false}, 0) == bit(0));
    /* Scattered on A after alteration: main and Scattered.A. */
    shadow_path_vertex(&u.c, &p, shape_a);
    CHECK(routed(&u, &p, (shadow_dest){SL_MAIN, false}, 0) ==
          (bit(0) | bit(u.c.layer_scattered[ca])));
    /* A shadow contribution does not reach the scattered layers. */
    CHECK(routed(&u, &p, (shadow_dest){1, true}, 0) == bit(u.c.layer_shadow[1]));
    /* Scattering on A before alteration does not count. */
    shadow_path_init(&p);
    shadow_path_vertex(&u.c, &p, shape_a);
    CHECK(routed(&u, &p, (shadow_dest){SL_MAIN, false}, 0) == bit(0));
    setup_free(&u);
}

static void test_references(void)
{
    shadow_options o = shadow_options_default();
    o.reference = "invisible:A";
    setup u;
    setup_init(&u, o);
    CHECK(u.f.nlayers == 1);
    shadow_path p = on_floor(&u);
    /* A is not there for the altered path: its light reaches the main layer. */
    CHECK(same_dest(shadow_connection_dest(&u.c, &p, A, &ray_a), SL_MAIN, false));
    CHECK(same_dest(shadow_connection_dest(&u.c, &p, A, &ray_ab), SL_NONE, false));
    setup_free(&u);
    o.reference = "blackbody:A";
    setup_init(&u, o);
    p = on_floor(&u);
    rng r;
    rng_seed(&r, 1, 3);
    vec3 beta = v3s(1);
    CHECK(same_dest(shadow_connection_dest(&u.c, &p, A, &ray_a), SL_NONE, false));
    CHECK(shadow_path_hit(&u.c, &p, shape_a, &r, false, &beta) == SHADOW_HIT_SCATTER);
    CHECK(shadow_path_absorbed(&p));
    setup_free(&u);
}

int main(void)
{
    error_set_quiet(true);
    if (builder_load_string("routing", scene_text, &S) != SL_OK || accel_build(&S, &A) != SL_OK) {
        CHECK(!"the scene loads");
        return check_done("test_layers_routing");
    }
    shape_floor = shape_of("Floor");
    shape_wall = shape_of("Wall");
    shape_a = shape_of("A");
    shape_b = shape_of("B");
    CHECK(shape_floor >= 0 && shape_wall >= 0 && shape_a >= 0 && shape_b >= 0);
    test_unaltered();
    test_altered_unassigned();
    test_assigned();
    test_noself();
    test_catchers();
    test_split_lights();
    test_scattered();
    test_references();
    accel_free(A);
    scene_free(&S);
    return check_done("test_layers_routing");
}
