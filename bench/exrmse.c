/* exrmse: mean squared error of an EXR layer (or a difference of two) against
 * a reference difference of two EXR layers, over all pixels and R, G, B.
 *
 * usage: exrmse TEST[-TEST2] REF1-REF2
 * each operand is FILE.exr or FILE.exr:LAYER (LAYER "Shadow.Glass" means the
 * channels Shadow.Glass.R/G/B; no layer means R, G, B), or several such
 * separated by ',' and averaged (references rendered with several seeds). Examples:
 *   exrmse one.exr:Shadow.Glass T.exr-B.exr    the single-pass layer vs T - B
 *   exrmse t.exr-b.exr T.exr-B.exr             a naive T - B vs the reference
 * prints "mse M refmean R relmse M/R^2 nonfinite K" (K values counted as 0). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "io/exr.h"

enum { MAX_AVG = 8 };

/* One operand: FILE[:LAYER], or several separated by ',' and averaged. */
typedef struct operand {
    int n;
    exr_image img[MAX_AVG];
    const float *ch[MAX_AVG][3];
} operand;

static int load_one(const char *spec, exr_image *img, const float *ch[3])
{
    char path[4096];
    snprintf(path, sizeof path, "%s", spec);
    const char *layer = "";
    char *colon = strrchr(path, ':');
    if (colon && strstr(colon, ".exr") == NULL) {
        *colon = '\0';
        layer = colon + 1;
    }
    if (exr_read(path, img) != SL_OK)
        return -1;
    static const char *rgb[3] = {"R", "G", "B"};
    for (int c = 0; c < 3; c++) {
        char name[512];
        if (*layer)
            snprintf(name, sizeof name, "%s.%s", layer, rgb[c]);
        else
            snprintf(name, sizeof name, "%s", rgb[c]);
        ch[c] = exr_image_channel(img, name);
        if (!ch[c]) {
            fprintf(stderr, "exrmse: %s has no channel %s\n", path, name);
            return -1;
        }
    }
    return 0;
}

static int load(char *spec, operand *op)
{
    memset(op, 0, sizeof *op);
    for (char *tok = strtok(spec, ","); tok; tok = strtok(NULL, ",")) {
        if (op->n == MAX_AVG || load_one(tok, &op->img[op->n], op->ch[op->n]))
            return -1;
        if (op->img[op->n].width != op->img[0].width ||
            op->img[op->n].height != op->img[0].height) {
            fprintf(stderr, "exrmse: image sizes differ\n");
            return -1;
        }
        op->n++;
    }
    return op->n > 0 ? 0 : -1;
}

static double value(const operand *op, int c, size_t i)
{
    double v = 0.0;
    for (int k = 0; k < op->n; k++)
        v += (double)op->ch[k][c][i];
    return op->n ? v / op->n : 0.0;
}

static void release(operand *op)
{
    for (int k = 0; k < op->n; k++)
        exr_image_free(&op->img[k]);
    op->n = 0;
}

/* Splits "A-B" at a '-' that follows ".exr" (file names may hold '-'). */
static int load_pair(const char *spec, operand *a, operand *b)
{
    static char buf[2][16384];
    static int which;
    char *s = buf[which++ & 1];
    snprintf(s, sizeof buf[0], "%s", spec);
    memset(b, 0, sizeof *b);
    for (char *p = strstr(s, ".exr"); p; p = strstr(p + 4, ".exr")) {
        char *q = p + 4;
        while (*q && *q != '-' && *q != ',')
            q++;
        if (*q == '-' && strstr(q, ".exr")) {
            *q = '\0';
            return load(s, a) || load(q + 1, b) ? -1 : 0;
        }
    }
    return load(s, a);
}

int main(int argc, char **argv)
{
    if (argc != 3) {
        fprintf(stderr, "usage: exrmse TEST[-TEST2] REF1-REF2\n");
        return 2;
    }
    static operand t1, t2, r1, r2;
    if (load_pair(argv[1], &t1, &t2) || load_pair(argv[2], &r1, &r2))
        return 1;
    int w = t1.img[0].width, h = t1.img[0].height;
    if (r1.img[0].width != w || r1.img[0].height != h || (t2.n && t2.img[0].width != w) ||
        (r2.n && r2.img[0].width != w)) {
        fprintf(stderr, "exrmse: image sizes differ\n");
        return 1;
    }
    double se = 0.0, sum = 0.0;
    size_t n = (size_t)w * (size_t)h, nonfinite = 0;
    for (int c = 0; c < 3; c++) {
        for (size_t i = 0; i < n; i++) {
            double t = value(&t1, c, i) - value(&t2, c, i);
            double r = value(&r1, c, i) - value(&r2, c, i);
            /* A NaN or infinite pixel counts as 0 (and is reported): one bad
             * value must not hide the error of all the others. */
            if (!isfinite(t)) {
                t = 0.0;
                nonfinite++;
            }
            if (!isfinite(r)) {
                r = 0.0;
                nonfinite++;
            }
            se += (t - r) * (t - r);
            sum += r;
        }
    }
    double mse = se / (3.0 * (double)n), mean = sum / (3.0 * (double)n);
    printf("mse %.6e refmean %.6e relmse %.6e nonfinite %zu\n", mse, mean,
           mean != 0.0 ? mse / (mean * mean) : 0.0, nonfinite);
    release(&t1);
    release(&t2);
    release(&r1);
    release(&r2);
    return 0;
}
