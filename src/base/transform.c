#include "base/transform.h"

#include <math.h>
#include <string.h>

static void mat_identity(double m[4][4])
{
    memset(m, 0, 16 * sizeof(double));
    for (int i = 0; i < 4; i++)
        m[i][i] = 1.0;
}

static void mat_mul(const double a[4][4], const double b[4][4], double r[4][4])
{
    double t[4][4];
    for (int i = 0; i < 4; i++)
        for (int j = 0; j < 4; j++)
            t[i][j] = a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j] + a[i][3] * b[3][j];
    memcpy(r, t, sizeof t);
}

static void mat_transpose(const double a[4][4], double r[4][4])
{
    double t[4][4];
    for (int i = 0; i < 4; i++)
        for (int j = 0; j < 4; j++)
            t[i][j] = a[j][i];
    memcpy(r, t, sizeof t);
}

/* Gauss-Jordan elimination with full pivoting; false if singular. */
static bool mat_invert(const double m[4][4], double out[4][4])
{
    int indxc[4], indxr[4], ipiv[4] = {0, 0, 0, 0};
    double inv[4][4];
    memcpy(inv, m, sizeof inv);
    for (int i = 0; i < 4; i++) {
        int irow = 0, icol = 0;
        double big = 0.0;
        for (int j = 0; j < 4; j++) {
            if (ipiv[j] == 1)
                continue;
            for (int k = 0; k < 4; k++)
                if (ipiv[k] == 0 && fabs(inv[j][k]) >= big) {
                    big = fabs(inv[j][k]);
                    irow = j;
                    icol = k;
                }
        }
        ++ipiv[icol];
        if (irow != icol)
            for (int k = 0; k < 4; ++k) {
                double tmp = inv[irow][k];
                inv[irow][k] = inv[icol][k];
                inv[icol][k] = tmp;
            }
        indxr[i] = irow;
        indxc[i] = icol;
        if (inv[icol][icol] == 0.0)
            return false;
        double pivinv = 1.0 / inv[icol][icol];
        inv[icol][icol] = 1.0;
        for (int j = 0; j < 4; j++)
            inv[icol][j] *= pivinv;
        for (int j = 0; j < 4; j++)
            if (j != icol) {
                double save = inv[j][icol];
                inv[j][icol] = 0;
                for (int k = 0; k < 4; k++)
                    inv[j][k] -= inv[icol][k] * save;
            }
    }
    for (int j = 3; j >= 0; j--)
        if (indxr[j] != indxc[j])
            for (int k = 0; k < 4; k++) {
                double tmp = inv[k][indxr[j]];
                inv[k][indxr[j]] = inv[k][indxc[j]];
                inv[k][indxc[j]] = tmp;
            }
    memcpy(out, inv, sizeof inv);
    return true;
}

static transform from_pair(const double m[4][4], const double inv[4][4])
{
    transform t;
    memcpy(t.m, m, sizeof t.m);
    memcpy(t.inv, inv, sizeof t.inv);
    return t;
}

transform transform_identity(void)
{
    transform t;
    mat_identity(t.m);
    mat_identity(t.inv);
    return t;
}

transform transform_translate(double x, double y, double z)
{
    transform t = transform_identity();
    t.m[0][3] = x;
    t.m[1][3] = y;
    t.m[2][3] = z;
    t.inv[0][3] = -x;
    t.inv[1][3] = -y;
    t.inv[2][3] = -z;
    return t;
}

transform transform_scale(double x, double y, double z)
{
    transform t = transform_identity();
    t.m[0][0] = x;
    t.m[1][1] = y;
    t.m[2][2] = z;
    t.inv[0][0] = 1.0 / x;
    t.inv[1][1] = 1.0 / y;
    t.inv[2][2] = 1.0 / z;
    return t;
}

transform transform_rotate(double angle_deg, double ax, double ay, double az)
{
    double len = sqrt(ax * ax + ay * ay + az * az);
    transform t = transform_identity();
    if (len == 0.0)
        return t;
    ax /= len;
    ay /= len;
    az /= len;
    double th = angle_deg * M_PI / 180.0, s = sin(th), c = cos(th);
    double m[4][4];
    mat_identity(m);
    m[0][0] = ax * ax + (1 - ax * ax) * c;
    m[0][1] = ax * ay * (1 - c) - az * s;
    m[0][2] = ax * az * (1 - c) + ay * s;
    m[1][0] = ax * ay * (1 - c) + az * s;
    m[1][1] = ay * ay + (1 - ay * ay) * c;
    m[1][2] = ay * az * (1 - c) - ax * s;
    m[2][0] = ax * az * (1 - c) - ay * s;
    m[2][1] = ay * az * (1 - c) + ax * s;
    m[2][2] = az * az + (1 - az * az) * c;
    double inv[4][4];
    mat_transpose(m, inv);
    return from_pair(m, inv);
}

static void d3_norm(double v[3])
{
    double l = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    if (l > 0)
        for (int i = 0; i < 3; i++)
            v[i] /= l;
}

static void d3_cross(const double a[3], const double b[3], double r[3])
{
    r[0] = a[1] * b[2] - a[2] * b[1];
    r[1] = a[2] * b[0] - a[0] * b[2];
    r[2] = a[0] * b[1] - a[1] * b[0];
}

bool transform_look_at(const double eye[3], const double look[3], const double up[3],
                       transform *out)
{
    double dir[3] = {look[0] - eye[0], look[1] - eye[1], look[2] - eye[2]};
    double upn[3] = {up[0], up[1], up[2]};
    if (dir[0] == 0 && dir[1] == 0 && dir[2] == 0)
        return false;
    d3_norm(dir);
    d3_norm(upn);
    double right[3], newup[3];
    d3_cross(upn, dir, right);
    if (sqrt(right[0] * right[0] + right[1] * right[1] + right[2] * right[2]) < 1e-12)
        return false;
    d3_norm(right);
    d3_cross(dir, right, newup);
    /* camera-to-world has columns right, up, dir, eye */
    double c2w[4][4];
    mat_identity(c2w);
    for (int i = 0; i < 3; i++) {
        c2w[i][0] = right[i];
        c2w[i][1] = newup[i];
        c2w[i][2] = dir[i];
        c2w[i][3] = eye[i];
    }
    double w2c[4][4];
    if (!mat_invert(c2w, w2c))
        return false;
    *out = from_pair(w2c, c2w);
    return true;
}

transform transform_perspective(double fov_deg, double n, double f)
{
    double m[4][4] = {
        {1, 0, 0, 0}, {0, 1, 0, 0}, {0, 0, f / (f - n), -f * n / (f - n)}, {0, 0, 1, 0}};
    double inv_tan = 1.0 / tan(fov_deg * M_PI / 360.0);
    transform persp;
    double inv[4][4];
    mat_invert(m, inv);
    persp = from_pair(m, inv);
    transform s = transform_scale(inv_tan, inv_tan, 1);
    return transform_compose(&s, &persp);
}

bool transform_from_pbrt(const double v[16], transform *out)
{
    double m[4][4];
    for (int i = 0; i < 4; i++)
        for (int j = 0; j < 4; j++)
            m[j][i] = v[4 * i + j];
    double inv[4][4];
    if (!mat_invert(m, inv))
        return false;
    *out = from_pair(m, inv);
    return true;
}

transform transform_compose(const transform *a, const transform *b)
{
    transform t;
    mat_mul(a->m, b->m, t.m);
    mat_mul(b->inv, a->inv, t.inv);
    return t;
}

transform transform_inverse(const transform *t)
{
    return from_pair(t->inv, t->m);
}

bool transform_is_identity(const transform *t)
{
    for (int i = 0; i < 4; i++)
        for (int j = 0; j < 4; j++)
            if (t->m[i][j] != (i == j ? 1.0 : 0.0))
                return false;
    return true;
}

bool transform_swaps_handedness(const transform *t)
{
    const double(*m)[4] = t->m;
    double det = m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) -
                 m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0]) +
                 m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
    return det < 0;
}

static vec3 apply_point(const double m[4][4], vec3 p)
{
    double x = p.x, y = p.y, z = p.z;
    double xp = m[0][0] * x + m[0][1] * y + m[0][2] * z + m[0][3];
    double yp = m[1][0] * x + m[1][1] * y + m[1][2] * z + m[1][3];
    double zp = m[2][0] * x + m[2][1] * y + m[2][2] * z + m[2][3];
    double wp = m[3][0] * x + m[3][1] * y + m[3][2] * z + m[3][3];
    if (wp != 1.0 && wp != 0.0)
        return v3((float)(xp / wp), (float)(yp / wp), (float)(zp / wp));
    return v3((float)xp, (float)yp, (float)zp);
}

static vec3 apply_vector(const double m[4][4], vec3 v)
{
    double x = v.x, y = v.y, z = v.z;
    return v3((float)(m[0][0] * x + m[0][1] * y + m[0][2] * z),
              (float)(m[1][0] * x + m[1][1] * y + m[1][2] * z),
              (float)(m[2][0] * x + m[2][1] * y + m[2][2] * z));
}

vec3 transform_point(const transform *t, vec3 p)
{
    return apply_point(t->m, p);
}
vec3 transform_vector(const transform *t, vec3 v)
{
    return apply_vector(t->m, v);
}
vec3 transform_point_inv(const transform *t, vec3 p)
{
    return apply_point(t->inv, p);
}
vec3 transform_vector_inv(const transform *t, vec3 v)
{
    return apply_vector(t->inv, v);
}

vec3 transform_normal(const transform *t, vec3 n)
{
    const double(*mi)[4] = t->inv;
    double x = n.x, y = n.y, z = n.z;
    return v3((float)(mi[0][0] * x + mi[1][0] * y + mi[2][0] * z),
              (float)(mi[0][1] * x + mi[1][1] * y + mi[2][1] * z),
              (float)(mi[0][2] * x + mi[1][2] * y + mi[2][2] * z));
}
