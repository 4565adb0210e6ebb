/* check_stats: random numbers and goodness-of-fit for the statistical tests.
 * Header-only; every test that samples includes it. */
#ifndef SL_CHECK_STATS_H
#define SL_CHECK_STATS_H

#include <math.h>
#include <stdbool.h>
#include <stdio.h>

#include "base/rng.h"
#include "base/vecmath.h"

/* The project's PCG32 under the names the tests use: stream seq, seed seed. */
typedef rng pcg32;

static inline pcg32 pcg32_seeded(uint64_t seed, uint64_t seq)
{
    rng r;
    rng_seed(&r, seq, seed);
    return r;
}

static inline float rnd(pcg32 *r)
{
    return rng_float(r);
}

static inline vec2 rnd2(pcg32 *r)
{
    float a = rnd(r);
    return v2(a, rnd(r));
}

/* A direction at cosine c to +z and azimuth phi. */
static inline vec3 dir_cos_phi(float c, float phi)
{
    float s = sqrtf(fmaxf(0.0f, 1.0f - c * c));
    return v3(s * cosf(phi), s * sinf(phi), c);
}

/* Pearson chi-square of observed counts against expected counts, bins of
 * expectation < 5 pooled. More than max_stray samples in bins whose
 * (numerically integrated) expectation is 0 fail: only slivers of support
 * that an integration grid misses may hold a few. The critical value is
 * Wilson and Hilferty's approximation at z = 4.26 (p ~ 1e-5). */
static inline bool check_chi2(const char *what, const double *obs, const double *expd, int k,
                              double max_stray)
{
    double stat = 0.0, pool_o = 0.0, pool_e = 0.0, stray = 0.0;
    int dof = -1;
    for (int i = 0; i < k; i++) {
        if (expd[i] <= 0.0)
            stray += obs[i];
        if (expd[i] < 5.0) {
            pool_o += obs[i];
            pool_e += expd[i];
        } else {
            stat += (obs[i] - expd[i]) * (obs[i] - expd[i]) / expd[i];
            dof++;
        }
    }
    if (stray > max_stray) {
        fprintf(stderr, "%s: %g samples in bins of zero probability\n", what, stray);
        return false;
    }
    if (pool_e > 0.0) {
        stat += (pool_o - pool_e) * (pool_o - pool_e) / pool_e;
        dof++;
    }
    if (dof < 1)
        return true;
    double h = 2.0 / (9.0 * dof);
    double c = 1.0 - h + 4.26 * sqrt(h);
    double crit = dof * c * c * c;
    if (stat > crit)
        fprintf(stderr, "%s: chi2 %.1f > %.1f (dof %d)\n", what, stat, crit, dof);
    return stat <= crit;
}

/* Running sums of an RGB estimator's samples: its mean and standard error. */
typedef struct moments {
    double s[3], s2[3];
    long n;
} moments;

static inline void mom_add(moments *m, vec3 v)
{
    for (int i = 0; i < 3; i++) {
        double x = (double)v3_get(v, i);
        m->s[i] += x;
        m->s2[i] += x * x;
    }
}

static inline double mom_mean(const moments *m, int i)
{
    return m->s[i] / (double)m->n;
}

static inline double mom_se(const moments *m, int i)
{
    double mu = mom_mean(m, i);
    return sqrt(fmax(0.0, m->s2[i] / (double)m->n - mu * mu) / (double)m->n);
}

/* Bin of a unit direction on an ncos x nphi grid, equal in cos theta and phi. */
static inline int check_dir_bin(vec3 w, int ncos, int nphi)
{
    int ic = (int)((w.z + 1.0f) * 0.5f * (float)ncos);
    ic = ic < 0 ? 0 : ic >= ncos ? ncos - 1 : ic;
    float phi = atan2f(w.y, w.x);
    if (phi < 0.0f)
        phi += 2.0f * SL_PI;
    int ip = (int)(phi * SL_INV_2PI * (float)nphi);
    ip = ip < 0 ? 0 : ip >= nphi ? nphi - 1 : ip;
    return ic * nphi + ip;
}

#endif
