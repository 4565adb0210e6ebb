/* vecmath: small vectors, colours and orthonormal frames, all inline.
 * Colours are vec3 (linear RGB); a frame maps world directions to a local
 * space where z is the normal. */
#ifndef SL_VECMATH_H
#define SL_VECMATH_H

#include <math.h>
#include <stdbool.h>

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif
#define SL_PI 3.14159265358979323846f
#define SL_INV_PI 0.31830988618379067154f
#define SL_INV_2PI 0.15915494309189533577f
#define SL_INV_4PI 0.07957747154594766788f

typedef struct vec2 {
    float x, y;
} vec2;

typedef struct vec3 {
    float x, y, z;
} vec3;

/* fmaxf and fminf, inlined: GCC calls libm for them (their NaN rule has no
 * single instruction). The same rule: a NaN argument yields the other one. */
static inline float sl_maxf(float a, float b)
{
    return a > b || b != b ? a : b;
}
static inline float sl_minf(float a, float b)
{
    return a < b || b != b ? a : b;
}

static inline vec2 v2(float x, float y)
{
    return (vec2){x, y};
}
static inline vec3 v3(float x, float y, float z)
{
    return (vec3){x, y, z};
}
static inline vec3 v3s(float s)
{
    return (vec3){s, s, s};
}
static inline vec3 v3_add(vec3 a, vec3 b)
{
    return v3(a.x + b.x, a.y + b.y, a.z + b.z);
}
static inline vec3 v3_sub(vec3 a, vec3 b)
{
    return v3(a.x - b.x, a.y - b.y, a.z - b.z);
}
static inline vec3 v3_mul(vec3 a, vec3 b)
{
    return v3(a.x * b.x, a.y * b.y, a.z * b.z);
}
static inline vec3 v3_scale(vec3 a, float s)
{
    return v3(a.x * s, a.y * s, a.z * s);
}
static inline vec3 v3_neg(vec3 a)
{
    return v3(-a.x, -a.y, -a.z);
}
static inline vec3 v3_madd(vec3 a, vec3 b, float s)
{
    return v3(a.x + b.x * s, a.y + b.y * s, a.z + b.z * s);
}
static inline float v3_dot(vec3 a, vec3 b)
{
    return a.x * b.x + a.y * b.y + a.z * b.z;
}
static inline float v3_absdot(vec3 a, vec3 b)
{
    return fabsf(v3_dot(a, b));
}
static inline vec3 v3_cross(vec3 a, vec3 b)
{
    return v3(a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x);
}
static inline float v3_len2(vec3 a)
{
    return v3_dot(a, a);
}
static inline float v3_len(vec3 a)
{
    return sqrtf(v3_dot(a, a));
}
static inline vec3 v3_norm(vec3 a)
{
    float l = v3_len(a);
    return l > 0.0f ? v3_scale(a, 1.0f / l) : a;
}
static inline vec3 v3_lerp(vec3 a, vec3 b, float t)
{
    return v3_add(v3_scale(a, 1.0f - t), v3_scale(b, t));
}
static inline vec3 v3_min(vec3 a, vec3 b)
{
    return v3(sl_minf(a.x, b.x), sl_minf(a.y, b.y), sl_minf(a.z, b.z));
}
static inline vec3 v3_max(vec3 a, vec3 b)
{
    return v3(sl_maxf(a.x, b.x), sl_maxf(a.y, b.y), sl_maxf(a.z, b.z));
}
static inline float v3_max_comp(vec3 a)
{
    return sl_maxf(a.x, sl_maxf(a.y, a.z));
}
static inline float v3_avg(vec3 a)
{
    return (a.x + a.y + a.z) * (1.0f / 3.0f);
}
static inline bool v3_is_black(vec3 a)
{
    return a.x == 0.0f && a.y == 0.0f && a.z == 0.0f;
}
static inline bool v3_is_finite(vec3 a)
{
    return isfinite(a.x) && isfinite(a.y) && isfinite(a.z);
}
static inline float v3_get(vec3 a, int i)
{
    return i == 0 ? a.x : i == 1 ? a.y : a.z;
}
/* Rec. 709 luminance of a linear RGB colour. */
static inline float v3_luminance(vec3 c)
{
    return 0.2126f * c.x + 0.7152f * c.y + 0.0722f * c.z;
}
/* Flips v to the hemisphere of n. */
static inline vec3 v3_faceforward(vec3 v, vec3 n)
{
    return v3_dot(v, n) < 0.0f ? v3_neg(v) : v;
}

static inline float sl_clampf(float x, float lo, float hi)
{
    return x < lo ? lo : x > hi ? hi : x;
}
static inline float sl_radians(float deg)
{
    return deg * (SL_PI / 180.0f);
}

/* An orthonormal frame (s, t, n). */
typedef struct frame {
    vec3 s, t, n;
} frame;

/* Builds a frame around unit n without branches on degenerate cases
 * (Duff et al., "Building an orthonormal basis, revisited", 2017). */
static inline frame frame_from_normal(vec3 n)
{
    float sign = copysignf(1.0f, n.z);
    float a = -1.0f / (sign + n.z);
    float b = n.x * n.y * a;
    frame f;
    f.s = v3(1.0f + sign * n.x * n.x * a, sign * b, -sign * n.x);
    f.t = v3(b, sign + n.y * n.y * a, -n.y);
    f.n = n;
    return f;
}

/* A frame with n exact and s as close to the given tangent as possible. */
static inline frame frame_from_normal_tangent(vec3 n, vec3 tangent)
{
    vec3 s = v3_sub(tangent, v3_scale(n, v3_dot(n, tangent)));
    float l = v3_len(s);
    if (!(l > 1e-8f))
        return frame_from_normal(n);
    frame f;
    f.n = n;
    f.s = v3_scale(s, 1.0f / l);
    f.t = v3_cross(n, f.s);
    return f;
}

static inline vec3 frame_to_local(const frame *f, vec3 v)
{
    return v3(v3_dot(v, f->s), v3_dot(v, f->t), v3_dot(v, f->n));
}

static inline vec3 frame_to_world(const frame *f, vec3 v)
{
    return v3_add(v3_add(v3_scale(f->s, v.x), v3_scale(f->t, v.y)), v3_scale(f->n, v.z));
}

#endif
