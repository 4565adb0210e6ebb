#include "shading/camera.h"

#include "base/sampling.h"

void camera_init(camera *c, const camera_desc *d, int xres, int yres)
{
    c->camera_to_world = d->camera_to_world;
    c->xres = xres;
    c->yres = yres;
    float aspect = d->frame_aspect > 0 ? d->frame_aspect : (float)xres / (float)yres;
    if (d->screen_given) {
        for (int i = 0; i < 4; i++)
            c->screen[i] = d->screen[i];
    } else if (aspect > 1) {
        c->screen[0] = -aspect, c->screen[1] = aspect, c->screen[2] = -1, c->screen[3] = 1;
    } else {
        c->screen[0] = -1, c->screen[1] = 1, c->screen[2] = -1 / aspect, c->screen[3] = 1 / aspect;
    }
    c->tan_half = tanf(sl_radians(d->fov) * 0.5f);
    c->lens_radius = d->lens_radius;
    c->focal_distance = d->focal_distance;
}

float camera_ray(const camera *c, float x, float y, vec2 u, ray *out)
{
    float sx = c->screen[0] + (x / (float)c->xres) * (c->screen[1] - c->screen[0]);
    float sy = c->screen[3] - (y / (float)c->yres) * (c->screen[3] - c->screen[2]);
    vec3 d = v3(sx * c->tan_half, sy * c->tan_half, 1.0f);
    vec3 o = v3s(0);
    if (c->lens_radius > 0) {
        vec2 lens = sampling_concentric_disk(u);
        o = v3(lens.x * c->lens_radius, lens.y * c->lens_radius, 0);
        vec3 focus = v3_scale(d, c->focal_distance);
        d = v3_sub(focus, o);
    }
    out->o = transform_point(&c->camera_to_world, o);
    out->d = v3_norm(transform_vector(&c->camera_to_world, d));
    out->tmin = 0;
    out->tmax = INFINITY;
    return 1.0f;
}
