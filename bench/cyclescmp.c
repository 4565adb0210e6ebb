/* cyclescmp: the figures of bench section 8 (shadowlayers against Cycles).
 *
 * usage: cyclescmp mean A.exr [B.exr ...]
 *        prints "mean R G B all M" of the average of the images (R, G, B).
 *
 *        cyclescmp err TEST.exr REF1.exr REF2.exr EMIT.exr
 *        prints "mse M mse_noedge E edge K pixels N": M the mean over pixels
 *        and R, G, B of the squared difference to the mean of the two
 *        independent references, minus that mean's own variance
 *        ((r1 - r2)^2 / 4, so the references' noise is not counted); E the
 *        same over the pixels that are not next to a light edge. A pixel is
 *        next to a light edge when the emission-only image EMIT (maxdepth 0:
 *        what the camera sees of the emitters) is not constant over its 3x3
 *        neighbourhood: max - min of the channel mean above 1% of EMIT's
 *        largest value. Those pixels straddle an emitter's outline (or an
 *        outline between two emitters): their variance comes from where
 *        the pixel sample lands, not from the light transport. K of the N
 *        pixels are such. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "io/exr.h"

static int load_rgb(const char *path, exr_image *img, const float *ch[3])
{
    if (exr_read(path, img) != SL_OK)
        return -1;
    static const char *rgb[3] = {"R", "G", "B"};
    for (int c = 0; c < 3; c++) {
        ch[c] = exr_image_channel(img, rgb[c]);
        if (!ch[c]) {
            fprintf(stderr, "cyclescmp: %s: no channel %s\n", path, rgb[c]);
            return -1;
        }
    }
    return 0;
}

static int cmd_mean(int n, char **paths)
{
    double sum[3] = {0, 0, 0};
    for (int f = 0; f < n; f++) {
        exr_image img;
        const float *ch[3];
        if (load_rgb(paths[f], &img, ch) != 0)
            return 1;
        size_t np = (size_t)img.width * (size_t)img.height;
        for (int c = 0; c < 3; c++) {
            double s = 0;
            for (size_t i = 0; i < np; i++)
                s += isfinite(ch[c][i]) ? (double)ch[c][i] : 0.0;
            sum[c] += s / (double)np / (double)n;
        }
        exr_image_free(&img);
    }
    printf("mean %.6g %.6g %.6g all %.6g\n", sum[0], sum[1], sum[2],
           (sum[0] + sum[1] + sum[2]) / 3.0);
    return 0;
}

/* The light-edge mask of an emission-only image: 1 next to an edge. */
static unsigned char *edge_mask(const float *e[3], int w, int h, size_t *count)
{
    size_t n = (size_t)w * (size_t)h;
    double *m = malloc(n * sizeof *m);
    unsigned char *mask = calloc(n, 1);
    if (!m || !mask) {
        free(m);
        free(mask);
        return NULL;
    }
    double top = 0;
    for (size_t i = 0; i < n; i++) {
        m[i] = ((double)e[0][i] + (double)e[1][i] + (double)e[2][i]) / 3.0;
        if (!isfinite(m[i]))
            m[i] = 0;
        if (m[i] > top)
            top = m[i];
    }
    *count = 0;
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++) {
            double lo = INFINITY, hi = -INFINITY;
            for (int dy = -1; dy <= 1; dy++)
                for (int dx = -1; dx <= 1; dx++) {
                    int xx = x + dx, yy = y + dy;
                    if (xx < 0 || yy < 0 || xx >= w || yy >= h)
                        continue;
                    double v = m[(size_t)yy * (size_t)w + (size_t)xx];
                    lo = v < lo ? v : lo;
                    hi = v > hi ? v : hi;
                }
            if (hi - lo > 0.01 * top) {
                mask[(size_t)y * (size_t)w + (size_t)x] = 1;
                (*count)++;
            }
        }
    free(m);
    return mask;
}

static int cmd_err(char **paths)
{
    exr_image img[4];
    const float *ch[4][3];
    for (int f = 0; f < 4; f++)
        if (load_rgb(paths[f], &img[f], ch[f]) != 0)
            return 1;
    int w = img[0].width, h = img[0].height;
    for (int f = 1; f < 4; f++)
        if (img[f].width != w || img[f].height != h) {
            fprintf(stderr, "cyclescmp: %s: size %dx%d, not %dx%d\n", paths[f], img[f].width,
                    img[f].height, w, h);
            return 1;
        }
    size_t edges = 0, n = (size_t)w * (size_t)h;
    unsigned char *mask = edge_mask(ch[3], w, h, &edges);
    if (!mask)
        return 1;
    double se = 0, se_in = 0;
    for (size_t i = 0; i < n; i++) {
        double p = 0;
        for (int c = 0; c < 3; c++) {
            double t = ch[0][c][i], r1 = ch[1][c][i], r2 = ch[2][c][i];
            double d = t - 0.5 * (r1 + r2), dr = r1 - r2;
            double v = d * d - 0.25 * dr * dr;
            p += isfinite(v) ? v : 0.0;
        }
        se += p;
        if (!mask[i])
            se_in += p;
    }
    printf("mse %.6g mse_noedge %.6g edge %zu pixels %zu\n", se / (3.0 * (double)n),
           n > edges ? se_in / (3.0 * (double)(n - edges)) : 0.0, edges, n);
    free(mask);
    for (int f = 0; f < 4; f++)
        exr_image_free(&img[f]);
    return 0;
}

int main(int argc, char **argv)
{
    if (argc >= 3 && strcmp(argv[1], "mean") == 0)
        return cmd_mean(argc - 2, argv + 2);
    if (argc == 6 && strcmp(argv[1], "err") == 0)
        return cmd_err(argv + 2);
    fprintf(stderr, "usage: cyclescmp mean A.exr [B.exr ...]\n"
                    "       cyclescmp err TEST.exr REF1.exr REF2.exr EMIT.exr\n");
    return 2;
}
