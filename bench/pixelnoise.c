/* pixelnoise: the per-pixel noise of a set of renders of one configuration,
 * measured as the adaptive criterion defines it, for equal-noise comparisons.
 *
 * usage: pixelnoise V REF1.exr REF2.exr TEST1.exr TEST2.exr ...
 *
 * The tests are renders with different seeds; the two references are
 * independent high-spp renders. Per pixel and layer (the image, and every
 * Shadow.<caster> layer of the reference): the mean over the tests of the
 * squared error against the references' mean, minus that mean's own variance
 * ((r1 - r2)^2 / 4), averaged over R, G, B; its square root over the
 * criterion's denominator, in units of V. The denominator is |I| for the
 * image and |I| + |S| for a shadow layer (reference values, channel means of
 * absolute values), but at least 1e-3 times the image's mean: a practically
 * black pixel would otherwise count one firefly as infinite noise. A pixel's
 * noise is the largest over the layers it reaches (reference value > 0).
 *
 * prints: "samples S worst W p99 P p999 Q" (S: mean total samples of a test,
 * from its Samples channel, else spp x pixels from the header). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "io/exr.h"

enum { MAX_LAYERS = 16, MAX_TESTS = 256 };

typedef struct layers {
    int n;
    char names[MAX_LAYERS][256]; /* "" is the image */
} layers;

/* The image and the unsplit shadow layers ("Shadow.X.R" with X free of dots). */
static void find_layers(const exr_image *img, layers *ls)
{
    ls->n = 1;
    ls->names[0][0] = '\0';
    for (int c = 0; c < img->nchannels && ls->n < MAX_LAYERS; c++) {
        const char *nm = img->names[c];
        size_t len = strlen(nm);
        if (strncmp(nm, "Shadow.", 7) != 0 || len < 10 || strcmp(nm + len - 2, ".R") != 0)
            continue;
        if (memchr(nm + 7, '.', len - 9) != NULL)
            continue; /* a split layer */
        snprintf(ls->names[ls->n], sizeof ls->names[0], "%.*s", (int)(len - 2), nm);
        ls->n++;
    }
}

static int rgb(const exr_image *img, const char *path, const char *layer, const float *ch[3])
{
    static const char *suffix[3] = {"R", "G", "B"};
    for (int c = 0; c < 3; c++) {
        char name[300];
        snprintf(name, sizeof name, "%s%s%s", layer, *layer ? "." : "", suffix[c]);
        ch[c] = exr_image_channel(img, name);
        if (!ch[c]) {
            fprintf(stderr, "pixelnoise: %s has no channel %s\n", path, name);
            return -1;
        }
    }
    return 0;
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

static double samples_of(const exr_image *img, size_t npix)
{
    const float *s = exr_image_channel(img, "Samples");
    if (s) {
        double t = 0;
        for (size_t i = 0; i < npix; i++)
            t += (double)s[i];
        return t;
    }
    const char *spp = exr_image_attr(img, "shadowlayers.spp");
    return spp ? atof(spp) * (double)npix : 0;
}

int main(int argc, char **argv)
{
    if (argc < 5) {
        fprintf(stderr, "usage: pixelnoise V REF1.exr REF2.exr TEST.exr...\n");
        return 2;
    }
    double V = atof(argv[1]);
    int ntests = argc - 4;
    if (!(V > 0) || ntests > MAX_TESTS) {
        fprintf(stderr, "pixelnoise: V must be > 0 and at most %d tests\n", MAX_TESTS);
        return 2;
    }
    exr_image ref[2];
    memset(ref, 0, sizeof ref);
    for (int k = 0; k < 2; k++)
        if (exr_read(argv[2 + k], &ref[k]) != SL_OK)
            return 1;
    int w = ref[0].width, h = ref[0].height;
    size_t npix = (size_t)w * (size_t)h;
    layers ls;
    find_layers(&ref[0], &ls);
    const float *rc[2][MAX_LAYERS][3];
    for (int k = 0; k < 2; k++)
        for (int l = 0; l < ls.n; l++)
            if (ref[k].width != w || ref[k].height != h ||
                rgb(&ref[k], argv[2 + k], ls.names[l], rc[k][l]))
                return 1;
    /* Sums of squared errors per pixel and layer, one test at a time. */
    double *se = calloc(npix * (size_t)ls.n, sizeof *se);
    double *noise = malloc(npix * sizeof *noise);
    if (!se || !noise)
        return 1;
    double samples = 0;
    for (int t = 0; t < ntests; t++) {
        const char *path = argv[4 + t];
        exr_image img;
        if (exr_read(path, &img) != SL_OK)
            return 1;
        if (img.width != w || img.height != h) {
            fprintf(stderr, "pixelnoise: %s is not %dx%d\n", path, w, h);
            return 1;
        }
        samples += samples_of(&img, npix);
        for (int l = 0; l < ls.n; l++) {
            const float *tc[3];
            if (rgb(&img, path, ls.names[l], tc))
                return 1;
            for (size_t p = 0; p < npix; p++)
                for (int c = 0; c < 3; c++) {
                    double r = 0.5 * ((double)rc[0][l][c][p] + (double)rc[1][l][c][p]);
                    double d = (double)tc[c][p] - r;
                    se[p * (size_t)ls.n + (size_t)l] += d * d / 3;
                }
        }
        exr_image_free(&img);
    }
    double image_mean = 0;
    for (size_t p = 0; p < npix; p++)
        for (int c = 0; c < 3; c++)
            image_mean += fabs(0.5 * ((double)rc[0][0][c][p] + (double)rc[1][0][c][p]));
    double floor_value = 1e-3 * image_mean / (3.0 * (double)npix);
    for (size_t p = 0; p < npix; p++) {
        double worst = 0, mean_abs[MAX_LAYERS];
        for (int l = 0; l < ls.n; l++) {
            double a = 0, ref_var = 0;
            for (int c = 0; c < 3; c++) {
                double r0 = (double)rc[0][l][c][p], r1 = (double)rc[1][l][c][p];
                a += fabs(0.5 * (r0 + r1)) / 3;
                ref_var += (r0 - r1) * (r0 - r1) / 4 / 3;
            }
            mean_abs[l] = a;
            if (!(a > 0))
                continue;
            double denom = l == 0 ? a : a + mean_abs[0];
            denom = denom > floor_value ? denom : floor_value;
            double mse = se[p * (size_t)ls.n + (size_t)l] / ntests - ref_var;
            double e = sqrt(mse > 0 ? mse : 0) / denom / V;
            worst = e > worst ? e : worst;
        }
        noise[p] = worst;
    }
    qsort(noise, npix, sizeof *noise, cmp_double);
    printf("samples %.0f worst %.4f p99 %.4f p999 %.4f\n", samples / ntests, noise[npix - 1],
           noise[(size_t)(0.99 * (double)(npix - 1))], noise[(size_t)(0.999 * (double)(npix - 1))]);
    free(se);
    free(noise);
    exr_image_free(&ref[0]);
    exr_image_free(&ref[1]);
    return 0;
}
