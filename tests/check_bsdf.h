/* check_bsdf: expected counts for chi-square tests of BSDF sampling.
 * Header-only, for the tests that sample BSDFs. */
#ifndef SL_CHECK_BSDF_H
#define SL_CHECK_BSDF_H

#include <math.h>
#include <string.h>

#include "shading/bsdf.h"
#include "check_stats.h"

/* n times bsdf_pdf(b, wo, .) integrated over each check_dir_bin bin of
 * directions in frame fr, into expd[ncos * nphi]. The midpoint rule runs in
 * theta inside each bin (dw = sin theta dtheta dphi, subc x subp points per
 * bin) so that narrow lobes at the poles, such as refraction at normal
 * incidence, are resolved. */
static inline void check_bsdf_expected(double *expd, int ncos, int nphi, int subc, int subp,
                                       double n, const bsdf *b, vec3 wo, const frame *fr)
{
    memset(expd, 0, sizeof *expd * (size_t)(ncos * nphi));
    const double dp = 2.0 * M_PI / (nphi * subp);
    for (int ic = 0; ic < ncos; ic++) {
        double th0 = acos(fmin(1.0, -1.0 + 2.0 * (ic + 1) / ncos));
        double th1 = acos(fmax(-1.0, -1.0 + 2.0 * ic / ncos));
        double dt = (th1 - th0) / subc;
        for (int a = 0; a < subc; a++) {
            double th = th0 + (a + 0.5) * dt, st = sin(th), ct = cos(th);
            for (int e = 0; e < nphi * subp; e++) {
                double ph = (e + 0.5) * dp;
                vec3 li = v3((float)(st * cos(ph)), (float)(st * sin(ph)), (float)ct);
                float pdf = bsdf_pdf(b, wo, frame_to_world(fr, li));
                expd[ic * nphi + e / subp] += (double)pdf * st * dt * dp * n;
            }
        }
    }
}

#endif
