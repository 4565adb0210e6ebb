/* exrerr: the error of an EXR's main layer against a reference EXR, per pixel.
 *
 * usage: exrerr TEST.exr REF.exr
 * prints "mse M p99 P relmse R": M the mean over pixels and R, G, B of the
 * squared difference; P the 99th percentile over pixels of the squared error
 * of the pixel's mean of R, G, B; R = M / (mean of the reference)^2. */
#include <stdio.h>
#include <stdlib.h>

#include "io/exr.h"

static int cmp(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

int main(int argc, char **argv)
{
    if (argc != 3) {
        fprintf(stderr, "usage: exrerr TEST.exr REF.exr\n");
        return 2;
    }
    exr_image t, r;
    if (exr_read(argv[1], &t) != SL_OK || exr_read(argv[2], &r) != SL_OK)
        return 1;
    if (t.width != r.width || t.height != r.height) {
        fprintf(stderr, "exrerr: image sizes differ\n");
        return 1;
    }
    static const char *rgb[3] = {"R", "G", "B"};
    const float *tc[3], *rc[3];
    for (int c = 0; c < 3; c++) {
        tc[c] = exr_image_channel(&t, rgb[c]);
        rc[c] = exr_image_channel(&r, rgb[c]);
        if (!tc[c] || !rc[c]) {
            fprintf(stderr, "exrerr: no channel %s\n", rgb[c]);
            return 1;
        }
    }
    size_t n = (size_t)t.width * (size_t)t.height;
    double *px = malloc(n * sizeof *px);
    if (!px)
        return 1;
    double se = 0, mean = 0;
    for (size_t i = 0; i < n; i++) {
        double dm = 0;
        for (int c = 0; c < 3; c++) {
            double d = (double)tc[c][i] - (double)rc[c][i];
            se += d * d;
            dm += d / 3;
            mean += (double)rc[c][i];
        }
        px[i] = dm * dm;
    }
    qsort(px, n, sizeof *px, cmp);
    double mse = se / (3.0 * (double)n);
    mean /= 3.0 * (double)n;
    printf("mse %.6g p99 %.6g relmse %.6g\n", mse, px[(size_t)(0.99 * (double)(n - 1))],
           mean > 0 ? mse / (mean * mean) : 0.0);
    free(px);
    exr_image_free(&t);
    exr_image_free(&r);
    return 0;
}
