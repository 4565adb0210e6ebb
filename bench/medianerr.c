/* medianerr: the median pixel error of renders against a long reference, for
 * per-sample noise comparisons at equal spp (issue 17: "median pixel error").
 *
 * usage: medianerr REF.exr TEST1.exr [TEST2.exr ...]
 *
 * The tests are renders of one configuration with different seeds. A pixel's
 * error is the root of its squared error against the reference, averaged
 * over R, G, B and the tests; its relative error divides by the reference's
 * mean of R, G, B (pixels where that is below 1e-3 times the image's mean
 * are left out of the relative figures).
 * prints "median M relmedian R mse S": the median over pixels of the error
 * and of the relative error, and the mean squared error over everything. */
#include <stdio.h>
#include <stdlib.h>
#include <math.h>

#include "io/exr.h"

static int cmp(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

static const char *rgb[3] = {"R", "G", "B"};

static int channels(const exr_image *im, const char *name, const float *ch[3])
{
    for (int c = 0; c < 3; c++) {
        ch[c] = exr_image_channel(im, rgb[c]);
        if (!ch[c]) {
            fprintf(stderr, "medianerr: %s: no channel %s\n", name, rgb[c]);
            return 1;
        }
    }
    return 0;
}

int main(int argc, char **argv)
{
    if (argc < 3) {
        fprintf(stderr, "usage: medianerr REF.exr TEST.exr...\n");
        return 2;
    }
    exr_image r;
    const float *rc[3];
    if (exr_read(argv[1], &r) != SL_OK || channels(&r, argv[1], rc))
        return 1;
    size_t n = (size_t)r.width * (size_t)r.height;
    double *se = calloc(n, sizeof *se), *err = malloc(n * sizeof *err),
           *rel = malloc(n * sizeof *rel);
    if (!se || !err || !rel)
        return 1;
    int ntests = argc - 2;
    for (int k = 0; k < ntests; k++) {
        exr_image t;
        const float *tc[3];
        if (exr_read(argv[2 + k], &t) != SL_OK || channels(&t, argv[2 + k], tc))
            return 1;
        if (t.width != r.width || t.height != r.height) {
            fprintf(stderr, "medianerr: %s: image size differs from the reference\n", argv[2 + k]);
            return 1;
        }
        for (size_t i = 0; i < n; i++)
            for (int c = 0; c < 3; c++) {
                double d = (double)tc[c][i] - (double)rc[c][i];
                se[i] += d * d / (3.0 * ntests);
            }
        exr_image_free(&t);
    }
    double mean = 0, mse = 0;
    for (size_t i = 0; i < n; i++) {
        mean += ((double)rc[0][i] + (double)rc[1][i] + (double)rc[2][i]) / (3.0 * (double)n);
        mse += se[i] / (double)n;
    }
    size_t nrel = 0;
    for (size_t i = 0; i < n; i++) {
        err[i] = sqrt(se[i]);
        double m = ((double)rc[0][i] + (double)rc[1][i] + (double)rc[2][i]) / 3.0;
        if (m > 1e-3 * mean)
            rel[nrel++] = err[i] / m;
    }
    qsort(err, n, sizeof *err, cmp);
    qsort(rel, nrel, sizeof *rel, cmp);
    printf("median %.6g relmedian %.6g mse %.6g\n", err[n / 2], nrel ? rel[nrel / 2] : 0.0, mse);
    free(se);
    free(err);
    free(rel);
    exr_image_free(&r);
    return 0;
}
