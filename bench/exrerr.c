/* exrerr: the error of an EXR's layer against a reference EXR, per pixel.
 *
 * usage: exrerr TEST.exr REF.exr [LAYER]
 * LAYER: the channels LAYER.R, LAYER.G, LAYER.B ("Shadow.Glass"); none: R, G, B.
 * prints "mse M p99 P relmse R top1 F msedim D": M the mean over pixels and R, G, B
 * of the squared difference; P the 99th percentile over pixels of the
 * squared error of the pixel's mean of R, G, B; R = M / (mean of the
 * reference)^2; F the share of that per-pixel squared error held by the
 * worst 1% of the pixels (fireflies); D the MSE as M over the pixels
 * whose reference (mean of R, G, B) is below its 99th percentile: the same
 * pixels for every image compared to that reference, without the brightest
 * (lights seen directly or through glass and mirrors). */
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
    if (argc != 3 && argc != 4) {
        fprintf(stderr, "usage: exrerr TEST.exr REF.exr [LAYER]\n");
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
        char name[512];
        snprintf(name, sizeof name, "%s%s%s", argc == 4 ? argv[3] : "", argc == 4 ? "." : "",
                 rgb[c]);
        tc[c] = exr_image_channel(&t, name);
        rc[c] = exr_image_channel(&r, name);
        if (!tc[c] || !rc[c]) {
            fprintf(stderr, "exrerr: no channel %s\n", name);
            return 1;
        }
    }
    size_t n = (size_t)t.width * (size_t)t.height;
    double *px = malloc(n * sizeof *px), *ref = malloc(n * sizeof *ref),
           *sorted = malloc(n * sizeof *sorted);
    if (!px || !ref || !sorted)
        return 1;
    double se = 0, mean = 0;
    for (size_t i = 0; i < n; i++) {
        double dm = 0;
        ref[i] = 0;
        for (int c = 0; c < 3; c++) {
            double d = (double)tc[c][i] - (double)rc[c][i];
            se += d * d;
            dm += d / 3;
            mean += (double)rc[c][i];
            ref[i] += (double)rc[c][i] / 3;
        }
        px[i] = dm * dm;
        sorted[i] = ref[i];
    }
    qsort(sorted, n, sizeof *sorted, cmp);
    double bright = sorted[(size_t)(0.99 * (double)(n - 1))], sed = 0;
    size_t nd = 0;
    for (size_t i = 0; i < n; i++)
        if (ref[i] < bright || bright <= 0) {
            for (int c = 0; c < 3; c++) {
                double d = (double)tc[c][i] - (double)rc[c][i];
                sed += d * d;
            }
            nd++;
        }
    qsort(px, n, sizeof *px, cmp);
    double mse = se / (3.0 * (double)n);
    mean /= 3.0 * (double)n;
    size_t k = (size_t)(0.99 * (double)(n - 1));
    double all = 0, top = 0;
    for (size_t i = 0; i < n; i++) {
        all += px[i];
        if (i > k)
            top += px[i];
    }
    printf("mse %.6g p99 %.6g relmse %.6g top1 %.3f msedim %.6g\n", mse, px[k],
           mean > 0 ? mse / (mean * mean) : 0.0, all > 0 ? top / all : 0.0,
           nd ? sed / (3.0 * (double)nd) : 0.0);
    free(px);
    free(ref);
    free(sorted);
    exr_image_free(&t);
    exr_image_free(&r);
    return 0;
}
