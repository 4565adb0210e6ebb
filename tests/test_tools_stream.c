/* The tools read EXRs streamed (io/exr's exr_reader): a file of many layers,
 * written here with exr_write_rows, is refused by exr_read once its
 * whole-image cap is lowered below the file's values, yet info, composite,
 * view and split still work on it and give what the whole-image path gives:
 * info's statistics against values computed here, composite and --ratio
 * bit for bit against composite_apply / composite_ratio on exr_read's
 * image, view's page byte for byte against view_write_page on it (and, over
 * view's pixel limit, box-averaged with a note), split's
 * files against the source channels and against a run in several passes. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "check.h"
#include "cli/cli.h"
#include "io/exr.h"
#include "io/pngio.h"
#include "tools/composite.h"
#include "tools/info.h"
#include "tools/split.h"
#include "tools/view.h"

/* 3 bands of 16 rows (ZIP) and a short one; 30 shadow layers, most zero. */
#define W 41
#define H 53
#define NPIX (W * H)
#define NL 30

static char dir[256], in_path[512];

static float value(int layer, int c, int x, int y)
{
    if (layer < 0) /* the image */
        return 0.2f + 0.01f * (float)((x * 7 + y * 3 + c * 5) % 23);
    if (layer % 5 != 0)
        return layer == 11 && c == 1 && x == 3 && y == 40 ? NAN : 0.0f;
    return 0.002f * (float)((x * (layer + 1) + y * 11 + c) % 37);
}

static sl_status fill(void *user, int layer, int y0, int nrows, float *dst)
{
    (void)user;
    for (int y = y0; y < y0 + nrows; y++)
        for (int x = 0; x < W; x++) {
            float *d = dst + ((size_t)(y - y0) * W + (size_t)x) * (layer <= NL ? 3 : 1);
            if (layer > NL) /* Samples */
                d[0] = (float)(x + y);
            else
                for (int c = 0; c < 3; c++)
                    d[c] = value(layer - 1, c, x, y);
        }
    return SL_OK;
}

static void path_in(char *buf, size_t n, const char *name)
{
    snprintf(buf, n, "%s/%s", dir, name);
}

static void write_input(void)
{
    static char names[NL][32];
    exr_layer layers[NL + 2];
    layers[0] = (exr_layer){"", 3, NULL};
    for (int l = 0; l < NL; l++) {
        snprintf(names[l], sizeof names[l], "Shadow.C%02d", l);
        layers[1 + l] = (exr_layer){names[l], 3, NULL};
    }
    layers[NL + 1] = (exr_layer){"Samples", 1, NULL};
    exr_attr attrs[] = {{"shadowlayers.spp", EXR_ATTR_INT, NULL, 4, 0}};
    path_in(in_path, sizeof in_path, "many.exr");
    CHECK(exr_write_rows(in_path, W, H, layers, NL + 2, fill, NULL, attrs, 1) == SL_OK);
}

/* info's text: every channel's mean and max against the values above. */
static void check_info(void)
{
    char out[512];
    path_in(out, sizeof out, "info.txt");
    FILE *f = fopen(out, "w+");
    CHECK(f && info_run(f, in_path, false, NULL, 0.0f, 256) == SL_OK);
    if (!f)
        return;
    rewind(f);
    char line[512], layer[64] = "";
    int seen = 0, nonfinite_lines = 0;
    while (fgets(line, sizeof line, f)) {
        char a[64], b[64];
        double mean, max;
        if (sscanf(line, "%63s %63s %lf %lf", a, b, &mean, &max) == 4) {
            snprintf(layer, sizeof layer, "%s", a);
        } else if (sscanf(line, "%63s %lf %lf", b, &mean, &max) == 3) {
            /* a further channel of the layer above */
        } else {
            continue;
        }
        int li = -2;
        if (strcmp(layer, "(image)") == 0)
            li = -1;
        else if (sscanf(layer, "Shadow.C%d", &li) != 1)
            continue;
        if (strlen(b) != 1 || !strchr("RGB", b[0]))
            continue; /* Samples: a channel of the image's group (no dot) */
        int c = b[0] == 'R' ? 0 : b[0] == 'G' ? 1 : 2;
        double sum = 0, hi = -INFINITY;
        int n = 0;
        for (int y = 0; y < H; y++)
            for (int x = 0; x < W; x++) {
                float v = value(li, c, x, y);
                if (isfinite(v)) {
                    sum += (double)v;
                    hi = fmax(hi, (double)v);
                    n++;
                }
            }
        /* Printed with 6 significant digits. */
        CHECK_NEAR(mean, sum / n, 5e-6 * fabs(sum / n) + 1e-12);
        CHECK_NEAR(max, hi, 5e-6 * hi + 1e-12);
        nonfinite_lines += strstr(line, "(1 non-finite)") != NULL;
        seen++;
    }
    CHECK(seen == 3 * (NL + 1));
    CHECK(nonfinite_lines == 1);
    fclose(f);
}

/* The contact sheet: its size, and the image's first thumbnail pixel (a box
 * of 4 x 4: the sheet shrinks 53 rows to at most 16). */
static void check_sheet(void)
{
    char sheet[512], thumb[] = "16";
    path_in(sheet, sizeof sheet, "sheet.png");
    char *argv[] = {in_path, "--contact-sheet", sheet, "--thumb", thumb, NULL};
    FILE *keep = stdout;
    stdout = fopen("/dev/null", "w");
    CHECK(cli_info(5, argv) == 0);
    fclose(stdout);
    stdout = keep;
    int w, h, nc;
    float *px = NULL;
    CHECK(pngio_read(sheet, &w, &h, &nc, &px) == SL_OK);
    /* 32 layers in rows of 4, cells 64 wide (8 characters) and 14 + 14 high. */
    CHECK(w == 8 + 4 * 72 && h == 8 + 8 * (14 + 14 + 8) && nc >= 3);
    if (px && w > 8 && h > 8 && nc >= 3) {
        double sum = 0;
        for (int y = 0; y < 4; y++)
            for (int x = 0; x < 4; x++)
                sum += (double)value(-1, 0, x, y);
        double v = sum / 16, e = v <= 0.0031308 ? 12.92 * v : 1.055 * pow(v, 1 / 2.4) - 0.055;
        CHECK_NEAR(px[((size_t)8 * (size_t)w + 8) * (size_t)nc], e, 0.6 / 255);
    }
    free(px);
}

static bool same_floats(const float *a, const float *b, size_t n)
{
    return memcmp(a, b, n * sizeof *a) == 0;
}

/* The file's R, G, B interleaved, from exr_read. */
static bool read_rgb(const char *path, float *rgb)
{
    exr_image im = {0};
    bool ok = exr_read(path, &im) == SL_OK && im.width == W && im.height == H;
    static const char *const names[3] = {"R", "G", "B"};
    for (int c = 0; ok && c < 3; c++) {
        const float *ch = exr_image_channel(&im, names[c]);
        ok = ch != NULL;
        for (int p = 0; ok && p < NPIX; p++)
            rgb[p * 3 + c] = ch[p];
    }
    exr_image_free(&im);
    return ok;
}

/* The first float of a page's pixels (base64 of little-endian float32). */
static float first_embedded(const char *page)
{
    static const char digits[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    const char *p = strstr(page, "id=\"pixels\">\n");
    unsigned char bytes[6] = {0};
    for (int i = 0; p && i < 8; i++) {
        const char *d = strchr(digits, p[strlen("id=\"pixels\">\n") + (size_t)i]);
        unsigned v = d ? (unsigned)(d - digits) : 0;
        int bit = 6 * i;
        for (int j = 0; j < 6; j++, bit++)
            if (v >> (5 - j) & 1)
                bytes[bit / 8] |= (unsigned char)(0x80 >> (bit % 8));
    }
    float f;
    uint32_t u = (uint32_t)bytes[0] | (uint32_t)bytes[1] << 8 | (uint32_t)bytes[2] << 16 |
                 (uint32_t)bytes[3] << 24;
    memcpy(&f, &u, sizeof f);
    return f;
}

/* Above view's pixel limit (lowered to 500 here) the page embeds the frame
 * box-averaged: 41 x 53 by 3 is 14 x 18, and says so. */
static void check_scaled_page(const composite_source *src)
{
    char page[512];
    path_in(page, sizeof page, "scaled.html");
    view_set_max_pixels(500);
    CHECK(view_write_page(src, in_path, page) == SL_OK);
    view_set_max_pixels(0);
    FILE *f = fopen(page, "rb");
    static char text[1 << 20];
    size_t n = f ? fread(text, 1, sizeof text - 1, f) : 0;
    text[n] = '\0';
    if (f)
        fclose(f);
    CHECK(strstr(text, "\"width\": 14, \"height\": 18") != NULL);
    CHECK(strstr(text, "width=\"14\" height=\"18\"") != NULL);
    CHECK(strstr(text, "Shown at 1/3 size") != NULL);
    double sum = 0;
    for (int y = 0; y < 3; y++)
        for (int x = 0; x < 3; x++)
            sum += (double)value(-1, 0, x, y);
    CHECK(first_embedded(text) == (float)(sum / 9));
    /* Within the limit, as before: no note. */
    path_in(page, sizeof page, "stream.html");
    f = fopen(page, "rb");
    n = f ? fread(text, 1, sizeof text - 1, f) : 0;
    text[n] = '\0';
    if (f)
        fclose(f);
    CHECK(n > 0 && !strstr(text, "Shown at") && strstr(text, "\"width\": 41, \"height\": 53"));
}

static void check_composite(const exr_image *whole, float *matte)
{
    char out[512], ratio[512], mpath[512];
    path_in(out, sizeof out, "comp.exr");
    path_in(ratio, sizeof ratio, "ratio.exr");
    path_in(mpath, sizeof mpath, "matte.exr");
    char *argv[] = {
        in_path,         "-o",         out,       "--strength", "C05=0.25",      "--tint",
        "C05=1,0.5,0.5", "--blur",     "C10=1.5", "--strength", "C10=0.5",       "--offset",
        "C15=1,-2.5",    "--strength", "C15=2",   "--matte",    "C20=matte.exr", "--strength",
        "C20=0",         NULL};
    /* The matte by its path in this directory. */
    char matte_arg[600];
    snprintf(matte_arg, sizeof matte_arg, "C20=%s", mpath);
    argv[16] = matte_arg;
    CHECK(cli_composite(19, argv) == 0);
    char *rargv[] = {in_path, "--ratio", "C10", "-o", ratio, "--blur", "C10=1.5", NULL};
    CHECK(cli_composite(7, rargv) == 0);
    /* An unknown layer is still a located usage error. */
    char *bad[] = {in_path, "-o", out, "--strength", "C99=1", NULL};
    CHECK(cli_composite(5, bad) != 0);

    exr_set_whole_image_cap(0);
    composite_source src;
    CHECK(composite_source_init(&src, whole, in_path) == SL_OK);
    composite_edit e[4] = {composite_edit_default("C05"), composite_edit_default("C10"),
                           composite_edit_default("C15"), composite_edit_default("C20")};
    e[0].strength = 0.25f;
    e[0].tint[1] = e[0].tint[2] = 0.5f;
    e[1].blur = 1.5f;
    e[1].strength = 0.5f;
    e[2].offset[0] = 1.0f;
    e[2].offset[1] = -2.5f;
    e[2].strength = 2.0f;
    e[3].matte = matte;
    e[3].strength = 0.0f;
    float *want = malloc(NPIX * 3 * sizeof *want), *got = malloc(NPIX * 3 * sizeof *got);
    CHECK(composite_apply(&src, e, 4, want) == SL_OK);
    CHECK(read_rgb(out, got) && same_floats(want, got, NPIX * 3));
    composite_edit r = composite_edit_default("C10");
    r.blur = 1.5f;
    CHECK(composite_ratio(&src, &r, want) == SL_OK);
    CHECK(read_rgb(ratio, got) && same_floats(want, got, NPIX * 3));

    /* view: the same page as from the whole image. */
    char page[512], page2[512];
    path_in(page, sizeof page, "stream.html");
    path_in(page2, sizeof page2, "whole.html");
    CHECK(view_write_page(&src, in_path, page2) == SL_OK);
    exr_set_whole_image_cap(1000);
    char *vargv[] = {in_path, "-o", page, NULL};
    CHECK(cli_view(3, vargv) == 0);
    char cmd[1200];
    snprintf(cmd, sizeof cmd, "cmp -s %s %s", page, page2);
    CHECK(system(cmd) == 0);
    check_scaled_page(&src);
    composite_source_free(&src);
    free(want);
    free(got);
}

/* split: every layer's file holds the source's channels; in passes of at
 * most two files the files are the same bytes. */
static void check_split(const exr_image *whole)
{
    char d1[512], d2[512];
    path_in(d1, sizeof d1, "split1");
    path_in(d2, sizeof d2, "split2");
    CHECK(split_run(in_path, d1, 0.0f, true, true) == SL_OK);
    split_set_budget(5 * NPIX);
    CHECK(split_run(in_path, d2, 0.0f, true, true) == SL_OK);
    split_set_budget(0);
    char cmd[1200];
    snprintf(cmd, sizeof cmd, "diff -r %s %s >/dev/null", d1, d2);
    CHECK(system(cmd) == 0);
    exr_set_whole_image_cap(0);
    int bad = 0, files = 0;
    static const char *const rgb[3] = {"R", "G", "B"};
    for (int l = 0; l < NL; l++) {
        char p[700], full[64];
        snprintf(p, sizeof p, "%s/Shadow.C%02d.exr", d1, l);
        exr_image one = {0};
        if (exr_read(p, &one) != SL_OK) {
            bad++;
            continue;
        }
        files++;
        for (int c = 0; c < 3; c++) {
            snprintf(full, sizeof full, "Shadow.C%02d.%s", l, rgb[c]);
            const float *a = exr_image_channel(whole, full), *b = exr_image_channel(&one, rgb[c]);
            bad += !a || !b || !same_floats(a, b, NPIX);
        }
        exr_image_free(&one);
    }
    CHECK(bad == 0 && files == NL);
    exr_set_whole_image_cap(1000);
}

int main(void)
{
    snprintf(dir, sizeof dir, "/tmp/test_tools_stream.%ld", (long)getpid());
    if (mkdir(dir, 0700) != 0) {
        perror(dir);
        return 1;
    }
    write_input();
    exr_image whole = {0};
    CHECK(exr_read(in_path, &whole) == SL_OK && whole.nchannels == 3 * (NL + 1) + 1);
    float matte[NPIX];
    for (int i = 0; i < NPIX; i++)
        matte[i] = (float)(i % 9) / 8.0f;
    char mpath[512];
    path_in(mpath, sizeof mpath, "matte.exr");
    exr_layer ml = {"Y", 1, matte};
    CHECK(exr_write(mpath, W, H, &ml, 1, NULL, 0) == SL_OK);

    /* Below the file's 94 x 41 x 53 values: exr_read refuses it, with its name. */
    exr_set_whole_image_cap(1000);
    exr_image refused = {0};
    CHECK(exr_read(in_path, &refused) == SL_ERROR && refused.data == NULL);
    check_info();
    check_sheet();
    check_composite(&whole, matte);
    check_split(&whole);
    exr_set_whole_image_cap(0);
    exr_image_free(&whole);

    char cmd[300];
    snprintf(cmd, sizeof cmd, "rm -rf %s", dir);
    if (system(cmd) != 0)
        fprintf(stderr, "could not remove %s\n", dir);
    return check_done("test_tools_stream");
}
