/* Transforms against values computed by hand, and their algebra. */
#include <stdio.h>

#include "check.h"
#include "base/transform.h"

static void check_vec(vec3 a, vec3 b, double tol)
{
    CHECK_NEAR(a.x, b.x, tol);
    CHECK_NEAR(a.y, b.y, tol);
    CHECK_NEAR(a.z, b.z, tol);
}

int main(void)
{
    transform t = transform_translate(1, 2, 3);
    check_vec(transform_point(&t, v3(1, 1, 1)), v3(2, 3, 4), 1e-6);
    check_vec(transform_vector(&t, v3(1, 1, 1)), v3(1, 1, 1), 1e-6);
    check_vec(transform_point_inv(&t, v3(2, 3, 4)), v3(1, 1, 1), 1e-6);

    transform s = transform_scale(2, 3, 4);
    check_vec(transform_point(&s, v3(1, 1, 1)), v3(2, 3, 4), 1e-6);
    /* Normals follow the inverse transpose: a plane x + y = 1 has normal (1,1,0);
     * scaled, its points satisfy x/2 + y/3 = 1, normal (1/2, 1/3, 0). */
    check_vec(transform_normal(&s, v3(1, 1, 0)), v3(0.5f, 1.0f / 3.0f, 0), 1e-6);
    CHECK(!transform_swaps_handedness(&s));
    transform mirror = transform_scale(1, 1, -1);
    CHECK(transform_swaps_handedness(&mirror));

    /* Rotating x by 90 degrees about z gives y (right-handed, as pbrt). */
    transform r = transform_rotate(90, 0, 0, 1);
    check_vec(transform_point(&r, v3(1, 0, 0)), v3(0, 1, 0), 1e-6);
    check_vec(transform_point(&r, v3(0, 1, 0)), v3(-1, 0, 0), 1e-6);
    transform rx = transform_rotate(90, 1, 0, 0);
    check_vec(transform_point(&rx, v3(0, 1, 0)), v3(0, 0, 1), 1e-6);
    /* About an oblique axis: the axis itself is fixed, 120 degrees about
     * (1,1,1) cycles the coordinate axes. */
    transform ro = transform_rotate(120, 1, 1, 1);
    check_vec(transform_point(&ro, v3(1, 0, 0)), v3(0, 1, 0), 1e-5);
    check_vec(transform_point(&ro, v3(2, 2, 2)), v3(2, 2, 2), 1e-5);

    /* Composition applies the right-hand transform first. */
    transform tr = transform_compose(&t, &r);
    check_vec(transform_point(&tr, v3(1, 0, 0)), v3(1, 3, 3), 1e-6);
    transform inv = transform_inverse(&tr);
    check_vec(transform_point(&inv, v3(1, 3, 3)), v3(1, 0, 0), 1e-6);
    transform id = transform_compose(&tr, &inv);
    for (int i = 0; i < 4; i++)
        for (int j = 0; j < 4; j++)
            CHECK_NEAR(id.m[i][j], i == j ? 1 : 0, 1e-12);

    /* LookAt: pbrt's world-to-camera; the eye maps to the origin, the target
     * to +z at its distance, and with up = +y the camera x axis is
     * cross(up, dir): looking down +z, camera +x is world +x. */
    double eye[3] = {1, 2, 3}, look[3] = {1, 2, 8}, up[3] = {0, 1, 0};
    transform la;
    CHECK(transform_look_at(eye, look, up, &la));
    check_vec(transform_point(&la, v3(1, 2, 3)), v3(0, 0, 0), 1e-6);
    check_vec(transform_point(&la, v3(1, 2, 8)), v3(0, 0, 5), 1e-6);
    check_vec(transform_point(&la, v3(2, 2, 3)), v3(1, 0, 0), 1e-6);
    check_vec(transform_point(&la, v3(1, 3, 3)), v3(0, 1, 0), 1e-6);
    double bad_up[3] = {0, 0, 1};
    CHECK(!transform_look_at(eye, look, bad_up, &la));
    CHECK(!transform_look_at(eye, eye, up, &la));

    /* pbrt file order is column-major: the translation is in elements 12-14. */
    double v[16] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 5, 6, 7, 1};
    transform ft;
    CHECK(transform_from_pbrt(v, &ft));
    check_vec(transform_point(&ft, v3(0, 0, 0)), v3(5, 6, 7), 1e-6);
    double singular[16] = {0};
    CHECK(!transform_from_pbrt(singular, &ft));

    /* Perspective: a point on the edge of the field of view maps to screen 1. */
    transform p = transform_perspective(90, 0.01, 1000);
    check_vec(transform_point(&p, v3(1, 0, 1)), v3(1, 0, (float)((1000.0 / 999.99) * (1 - 0.01))),
              1e-4);
    CHECK(transform_is_identity(&(transform){0}) == false);
    transform ident = transform_identity();
    CHECK(transform_is_identity(&ident));
    return check_done("test_transform");
}
