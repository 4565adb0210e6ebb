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
    c->origin = transform_point(&c->camera_to_world, v3s(0));
}

float camera_ray(const camera *c, float x, float y, vec2 u, ray *out)
{
    float sx = c->screen[0] + (x / (float)c->xres) * (c->screen[1] - c->screen[0]);
    float sy = c->screen[3] - (y / (float)c->yres) * (c->screen[3] - c->screen[2]);
    vec3 d = v3(sx * c->tan_half, sy * c->tan_half, 1.0f);
    out->o = c->origin;
    if (c->lens_radius > 0) {
        vec2 lens = sampling_concentric_disk(u);
        vec3 o = v3(lens.x * c->lens_radius, lens.y * c->lens_radius, 0);
        vec3 focus = v3_scale(d, c->focal_distance);
        d = v3_sub(focus, o);
        out->o = transform_point(&c->camera_to_world, o);
    }
    out->d = v3_norm(transform_vector(&c->camera_to_world, d));
    out->tmin = 0;
    out->tmax = INFINITY;
    return 1.0f;
}

static float lens_area(const camera *c)
{
    return c->lens_radius > 0 ? SL_PI * c->lens_radius * c->lens_radius : 1.0f;
}

static float film_area(const camera *c)
{
    return (c->screen[1] - c->screen[0]) * (c->screen[3] - c->screen[2]) * c->tan_half *
           c->tan_half;
}

/* Raster position of the ray from lens point o (camera space) in unit
 * direction w (camera space): where camera_ray would have started it. */
static bool raster_of(const camera *c, vec3 o, vec3 w, float *x, float *y)
{
    if (!(w.z > 0))
        return false;
    vec3 q = v3_scale(w, 1 / w.z);
    if (c->lens_radius > 0) {
        /* The focus point, back on the plane z = 1 through the pinhole. */
        vec3 focus = v3_add(o, v3_scale(w, c->focal_distance / w.z));
        q = v3_scale(focus, 1 / c->focal_distance);
    }
    float sx = q.x / c->tan_half, sy = q.y / c->tan_half;
    *x = (sx - c->screen[0]) / (c->screen[1] - c->screen[0]) * (float)c->xres;
    *y = (c->screen[3] - sy) / (c->screen[3] - c->screen[2]) * (float)c->yres;
    return *x >= 0 && *x < (float)c->xres && *y >= 0 && *y < (float)c->yres;
}

static vec3 to_camera(const camera *c, vec3 d)
{
    return v3_norm(transform_vector_inv(&c->camera_to_world, d));
}

float camera_we(const camera *c, vec3 d)
{
    vec3 w = to_camera(c, d);
    float cos_t = w.z;
    if (!(cos_t > 0))
        return 0;
    float cos2 = cos_t * cos_t;
    return 1 / (film_area(c) * lens_area(c) * cos2 * cos2);
}

void camera_pdf(const camera *c, vec3 d, float *pdf_pos, float *pdf_dir)
{
    vec3 w = to_camera(c, d);
    *pdf_pos = 1 / lens_area(c);
    *pdf_dir = w.z > 0 ? 1 / (film_area(c) * w.z * w.z * w.z) : 0;
}

bool camera_sample_wi(const camera *c, vec3 ref, vec2 u, camera_wi *out)
{
    vec3 o = v3s(0);
    if (c->lens_radius > 0) {
        vec2 lens = sampling_concentric_disk(u);
        o = v3(lens.x * c->lens_radius, lens.y * c->lens_radius, 0);
    }
    vec3 rc = transform_point_inv(&c->camera_to_world, ref);
    vec3 w = v3_sub(rc, o);
    float dist2 = v3_len2(w);
    if (!(dist2 > 0))
        return false;
    w = v3_scale(w, 1 / sqrtf(dist2));
    if (!raster_of(c, o, w, &out->x, &out->y))
        return false;
    out->p = transform_point(&c->camera_to_world, o);
    vec3 d = v3_sub(out->p, ref);
    float wd2 = v3_len2(d);
    if (!(wd2 > 0))
        return false;
    out->wi = v3_scale(d, 1 / sqrtf(wd2));
    float cos2 = w.z * w.z;
    out->pdf = wd2 / (w.z * lens_area(c));
    out->we = 1 / (film_area(c) * lens_area(c) * cos2 * cos2);
    return isfinite(out->pdf) && isfinite(out->we);
}
