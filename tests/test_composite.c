/* composite, info and their commands on tiny layers written here with
 * exr_write: hand-computed pixels, the identities (strength 1 gives I
 * exactly, strength 0 gives I + S, a white matte changes nothing), blur and
 * offset against a direct computation, sub-layers, overlaps, errors; info's
 * statistics and the contact sheet. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <unistd.h>

#include "check.h"
#include "tools/composite.h"
#include "io/exr.h"
#include "tools/info.h"
#include "io/pngio.h"

#define W 6
#define H 4
#define NPIX (W * H)

static float img[NPIX * 3], l0[NPIX * 3], l1[NPIX * 3], sa[NPIX * 3], sb[NPIX * 3], cube[NPIX * 3],
    samples[NPIX];
static char dir[256], in_path[512];
static const char *binary;

/* planar accessors for the interleaved test arrays */
#define AT(a, x, y, c) ((a)[((y)*W + (x)) * 3 + (c)])

static void make_layers(void)
{
    for (int y = 0; y < H; y++)
        for (int x = 0; x < W; x++)
            for (int c = 0; c < 3; c++) {
                AT(img, x, y, c) = 0.1f + 0.05f * (float)x + 0.02f * (float)y + 0.01f * (float)c;
                AT(l0, x, y, c) = x < 3 ? 0.3f : 0.0f;
                AT(l1, x, y, c) = y < 2 ? 0.1f * (float)(c + 1) : 0.0f;
                AT(sb, x, y, c) = (x + y) % 2 == 0 ? 0.2f : 0.05f;
                AT(cube, x, y, c) = 0.1f;
            }
    for (int c = 0; c < 3; c++) /* one pixel where I + S is 0 */
        AT(img, 5, 3, c) = AT(sb, 5, 3, c) = 0.0f;
    for (int i = 0; i < NPIX * 3; i++)
        sa[i] = l0[i] + l1[i];
    for (int i = 0; i < NPIX; i++)
        samples[i] = (float)i;
}

static int run(const char *args, char *err, size_t n)
{
    char cmd[4096];
    snprintf(cmd, sizeof cmd, "cd %s && %s %s 2>%s/stderr.txt >%s/stdout.txt", dir, binary, args,
             dir, dir);
    int st = system(cmd);
    char p[600];
    snprintf(p, sizeof p, "%s/stderr.txt", dir);
    FILE *f = fopen(p, "rb");
    size_t len = f ? fread(err, 1, n - 1, f) : 0;
    err[len] = '\0';
    if (f)
        fclose(f);
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

static void read_stdout(char *buf, size_t n)
{
    char p[600];
    snprintf(p, sizeof p, "%s/stdout.txt", dir);
    FILE *f = fopen(p, "rb");
    size_t len = f ? fread(buf, 1, n - 1, f) : 0;
    buf[len] = '\0';
    if (f)
        fclose(f);
}

/* Reads OUT.exr's R, G, B interleaved into rgb; false on failure. */
static bool read_rgb(const char *name, float *rgb)
{
    char p[600];
    snprintf(p, sizeof p, "%s/%s", dir, name);
    exr_image im = {0};
    bool ok = exr_read(p, &im) == SL_OK && im.width == W && im.height == H;
    const char *names[3] = {"R", "G", "B"};
    for (int c = 0; ok && c < 3; c++) {
        const float *ch = exr_image_channel(&im, names[c]);
        ok = ch != NULL;
        for (int i = 0; ok && i < NPIX; i++)
            rgb[i * 3 + c] = ch[i];
    }
    exr_image_free(&im);
    return ok;
}

static int count_diff(const float *a, const float *b)
{
    int n = 0;
    for (int i = 0; i < NPIX * 3; i++)
        n += memcmp(&a[i], &b[i], sizeof(float)) != 0;
    return n;
}

static double ratio(int x, int y, int c)
{
    x = x < 0 ? 0 : x >= W ? W - 1 : x;
    y = y < 0 ? 0 : y >= H ? H - 1 : y;
    double u = (double)AT(img, x, y, c) + (double)AT(sa, x, y, c);
    return u == 0 ? 1.0 : (double)AT(img, x, y, c) / u;
}

static void test_api(const composite_source *src)
{
    static float out[NPIX * 3], ref[NPIX * 3];
    composite_edit e[3];

    /* The layers found: sorted, RGB only, casters from sub-layer names. */
    CHECK(src->nlayers == 5);
    const char *want[5] = {"A", "A.Light0", "A.Light1", "B", "Cube.001"};
    for (int i = 0; i < 5 && i < src->nlayers; i++)
        CHECK(strcmp(src->layers[i].name, want[i]) == 0);
    if (src->nlayers == 5) {
        CHECK(strcmp(src->layers[1].caster, "A") == 0);
        CHECK(strcmp(src->layers[4].caster, "Cube.001") == 0);
    }
    CHECK(composite_find_layer(src, "Shadow.B") == 3);
    CHECK(composite_find_layer(src, "Odd") < 0);

    /* Identities, bit for bit. */
    e[0] = composite_edit_default("A");
    CHECK(composite_apply(src, e, 1, out) == SL_OK);
    CHECK(count_diff(out, img) == 0);
    CHECK(composite_apply(src, e, 0, out) == SL_OK);
    CHECK(count_diff(out, img) == 0);
    e[0].strength = 0.0f;
    e[1] = composite_edit_default("B");
    e[1].strength = 0.0f;
    CHECK(composite_apply(src, e, 1, out) == SL_OK);
    for (int i = 0; i < NPIX * 3; i++)
        ref[i] = img[i] + sa[i];
    CHECK(count_diff(out, ref) == 0);
    static float white[NPIX];
    for (int i = 0; i < NPIX; i++)
        white[i] = 1.0f;
    e[0] = composite_edit_default("A");
    e[0].matte = white;
    CHECK(composite_apply(src, e, 1, out) == SL_OK);
    CHECK(count_diff(out, img) == 0);

    /* Hand-computed pixels at (0, 0): I = 0.1, 0.11, 0.12; S_A = 0.4, 0.5, 0.6;
     * S_B = 0.2. */
    e[0] = composite_edit_default("A");
    e[0].strength = 0.5f;
    CHECK(composite_apply(src, e, 1, out) == SL_OK);
    CHECK_NEAR(out[0], 0.3, 1e-6); /* 0.1 + 0.5 * 0.4 */
    e[1].strength = 2.0f;
    CHECK(composite_apply(src, e, 2, out) == SL_OK);
    CHECK_NEAR(out[0], 0.1, 1e-6); /* 0.1 + 0.5 * 0.4 - 0.2 */
    e[0] = composite_edit_default("A");
    e[0].tint[1] = 0.5f;
    e[0].tint[2] = 0.0f;
    CHECK(composite_apply(src, e, 1, out) == SL_OK);
    CHECK_NEAR(out[0], 0.1, 1e-6);  /* t = 1: the shadow stays */
    CHECK_NEAR(out[1], 0.36, 1e-6); /* 0.11 + 0.5 * 0.5 */
    CHECK_NEAR(out[2], 0.72, 1e-6); /* 0.12 + 0.6: removed */

    /* Edits in either order give the same bits. */
    composite_edit two[2] = {composite_edit_default("B"), composite_edit_default("A")};
    two[0].strength = 0.3f;
    two[1].strength = 1.7f;
    two[1].blur = 0.8f;
    CHECK(composite_apply(src, two, 2, out) == SL_OK);
    composite_edit swapped[2] = {two[1], two[0]};
    CHECK(composite_apply(src, swapped, 2, ref) == SL_OK);
    CHECK(count_diff(out, ref) == 0);

    /* Offset by one pixel right: O(x) = U(x) r(x - 1), edges clamped. (3, 0):
     * U = 0.25 + 0.1 = 0.35, r(2, 0) = 0.2 / 0.6, O = 0.35 / 3. */
    e[0] = composite_edit_default("A");
    e[0].offset[0] = 1.0f;
    CHECK(composite_apply(src, e, 1, out) == SL_OK);
    CHECK_NEAR(AT(out, 3, 0, 0), 0.35 / 3.0, 1e-6);
    double worst = 0;
    for (int y = 0; y < H; y++)
        for (int x = 0; x < W; x++)
            for (int c = 0; c < 3; c++) {
                double u = (double)AT(img, x, y, c) + (double)AT(sa, x, y, c);
                worst = fmax(worst, fabs((double)AT(out, x, y, c) - u * ratio(x - 1, y, c)));
            }
    CHECK(worst < 1e-6);
    /* Half a pixel left and up, strength 2: bilinear between four neighbours. */
    e[0].offset[0] = -0.5f;
    e[0].offset[1] = -0.5f;
    e[0].strength = 2.0f;
    CHECK(composite_apply(src, e, 1, out) == SL_OK);
    worst = 0;
    for (int y = 0; y < H; y++)
        for (int x = 0; x < W; x++)
            for (int c = 0; c < 3; c++) {
                double u = (double)AT(img, x, y, c) + (double)AT(sa, x, y, c);
                double r = 0.25 * (ratio(x, y, c) + ratio(x + 1, y, c) + ratio(x, y + 1, c) +
                                   ratio(x + 1, y + 1, c));
                worst = fmax(worst, fabs((double)AT(out, x, y, c) - u * (1 - 2 * (1 - r))));
            }
    CHECK(worst < 1e-6);

    /* Blur: a direct 2-D Gaussian (3 sigma, clamped) of the ratio, with a matte
     * and strength 0.5: O = U (1 - k m (1 - blur(r))). */
    static float matte[NPIX];
    for (int i = 0; i < NPIX; i++)
        matte[i] = (float)(i % 5) / 4.0f;
    e[0] = composite_edit_default("A");
    e[0].blur = 1.0f;
    e[0].strength = 0.5f;
    e[0].matte = matte;
    CHECK(composite_apply(src, e, 1, out) == SL_OK);
    worst = 0;
    for (int y = 0; y < H; y++)
        for (int x = 0; x < W; x++)
            for (int c = 0; c < 3; c++) {
                double sum = 0, wsum = 0;
                for (int dy = -3; dy <= 3; dy++)
                    for (int dx = -3; dx <= 3; dx++) {
                        double w = exp(-(dx * dx + dy * dy) / 2.0);
                        sum += w * ratio(x + dx, y + dy, c);
                        wsum += w;
                    }
                double u = (double)AT(img, x, y, c) + (double)AT(sa, x, y, c);
                double m = (double)matte[y * W + x];
                double o = u * (1 - 0.5 * m * (1 - sum / wsum));
                worst = fmax(worst, fabs((double)AT(out, x, y, c) - o));
            }
    printf("blur against a direct 2-D convolution: max error %.3g\n", worst);
    CHECK(worst < 1e-5);

    /* Ratio: I / (I + S), 1 where I + S = 0; with the edit folded in. */
    e[0] = composite_edit_default("A");
    CHECK(composite_ratio(src, e, out) == SL_OK);
    CHECK_NEAR(out[0], 0.2, 1e-6); /* 0.1 / 0.5 */
    CHECK(AT(out, 5, 3, 0) == 1.0f);
    e[0].strength = 0.5f;
    CHECK(composite_ratio(src, e, out) == SL_OK);
    CHECK_NEAR(out[0], 0.6, 1e-6); /* 1 - 0.5 (1 - 0.2) */

    /* Sub-layers: edited alone, the rest of the caster keeps its shadow. */
    e[0] = composite_edit_default("A.Light0");
    e[0].strength = 0.0f;
    CHECK(composite_apply(src, e, 1, out) == SL_OK);
    for (int i = 0; i < NPIX * 3; i++)
        ref[i] = img[i] + l0[i];
    CHECK(count_diff(out, ref) == 0);
    e[1] = composite_edit_default("Shadow.A.Light1");
    e[1].strength = 0.0f;
    CHECK(composite_apply(src, e, 2, out) == SL_OK);
    worst = 0;
    for (int i = 0; i < NPIX * 3; i++)
        worst =
            fmax(worst, fabs((double)out[i] - ((double)img[i] + (double)l0[i] + (double)l1[i])));
    CHECK(worst < 1e-6);
    /* Overlaps are refused: a caster and its sub-layer, one layer twice. */
    error_set_quiet(true);
    e[1] = composite_edit_default("A");
    CHECK(composite_apply(src, e, 2, out) == SL_ERROR);
    e[0] = composite_edit_default("B");
    e[1] = composite_edit_default("Shadow.B");
    CHECK(composite_apply(src, e, 2, out) == SL_ERROR);
    e[0] = composite_edit_default("Nope");
    CHECK(composite_apply(src, e, 1, out) == SL_ERROR);
    e[0] = composite_edit_default("A");
    e[0].blur = -1.0f;
    CHECK(composite_apply(src, e, 1, out) == SL_ERROR);
}

static double srgb8(double v)
{
    if (!(v > 0))
        return 0;
    if (v >= 1)
        return 255;
    double e = v <= 0.0031308 ? 12.92 * v : 1.055 * pow(v, 1 / 2.4) - 0.055;
    return floor(e * 255 + 0.5);
}

static void test_cli(void)
{
    char err[16384], out[65536];
    static float rgb[NPIX * 3], ref[NPIX * 3];

    CHECK(run("composite --help", err, sizeof err) == 0);
    read_stdout(out, sizeof out);
    CHECK(strstr(out, "--strength") && strstr(out, "r  = I / U"));
    CHECK(run("info --help", err, sizeof err) == 0);
    CHECK(run("view --help", err, sizeof err) == 0);
    CHECK(run("composite in.exr", err, sizeof err) == 2 && strstr(err, "-o"));
    CHECK(run("composite in.exr -o x.tif", err, sizeof err) == 2);
    CHECK(run("composite in.exr -o x.exr --strength A", err, sizeof err) == 2);
    CHECK(run("composite in.exr -o x.exr --tint A=1,2", err, sizeof err) == 2);
    CHECK(run("composite in.exr -o x.exr --blur A=-1", err, sizeof err) == 2);
    CHECK(run("composite missing.exr -o x.exr", err, sizeof err) == 1);
    CHECK(run("composite in.exr -o x.exr --strength Glass=0", err, sizeof err) == 1 &&
          strstr(err, "unknown layer \"Glass\"") &&
          strstr(err, "A, A.Light0, A.Light1, B, Cube.001"));
    CHECK(run("composite in.exr -o x.exr --strength A=0 --strength A.Light0=1", err, sizeof err) ==
              1 &&
          strstr(err, "overlap"));
    char x_path[600];
    snprintf(x_path, sizeof x_path, "%s/x.exr", dir);
    CHECK(access(x_path, F_OK) != 0);

    /* Malformed inputs are errors, not crashes. */
    char bad[600];
    snprintf(bad, sizeof bad, "%s/bad.exr", dir);
    FILE *bf = fopen(bad, "wb");
    if (bf) {
        fputs("v/1\x01 not an EXR at all", bf);
        fclose(bf);
    }
    snprintf(bad, sizeof bad, "%s/bad.png", dir);
    bf = fopen(bad, "wb");
    if (bf) {
        fputs("\x89PNG\r\n\x1a\n truncated", bf);
        fclose(bf);
    }
    CHECK(run("composite bad.exr -o x.exr", err, sizeof err) == 1);
    CHECK(run("info bad.exr", err, sizeof err) == 1);
    CHECK(run("view bad.exr -o x.html", err, sizeof err) == 1);
    CHECK(run("composite in.exr -o x.exr --matte A=bad.png", err, sizeof err) == 1);
    CHECK(run("composite in.exr -o x.exr --matte A=missing.png", err, sizeof err) == 1);

    /* The page (its pixels are tested in test_view_browser): casters only. */
    CHECK(run("view in.exr -o page.html", err, sizeof err) == 0);
    char page_path[600];
    snprintf(page_path, sizeof page_path, "%s/page.html", dir);
    FILE *pf = fopen(page_path, "rb");
    size_t plen = pf ? fread(out, 1, sizeof out - 1, pf) : 0;
    out[plen] = '\0';
    if (pf)
        fclose(pf);
    CHECK(strstr(out, "\"casters\": [\"A\", \"B\", \"Cube.001\"]"));
    CHECK(strstr(out, "id=\"strength-2\"") && !strstr(out, "id=\"strength-3\""));

    /* Strength 1 returns I exactly; 0 returns I + S; through the files. */
    CHECK(run("composite in.exr -o same.exr --strength A=1 --tint B=1,1,1", err, sizeof err) == 0);
    CHECK(read_rgb("same.exr", rgb) && count_diff(rgb, img) == 0);
    CHECK(run("composite in.exr -o zero.exr --strength Cube.001=0", err, sizeof err) == 0);
    for (int i = 0; i < NPIX * 3; i++)
        ref[i] = img[i] + cube[i];
    CHECK(read_rgb("zero.exr", rgb) && count_diff(rgb, ref) == 0);

    /* An all-white PNG matte changes nothing; a grey one (code 128) scales. */
    static unsigned char px[NPIX * 3];
    char p[600];
    memset(px, 255, sizeof px);
    snprintf(p, sizeof p, "%s/white.png", dir);
    CHECK(pngio_write_rgb8(p, W, H, px) == SL_OK);
    CHECK(run("composite in.exr -o white.exr --matte A=white.png", err, sizeof err) == 0);
    CHECK(read_rgb("white.exr", rgb) && count_diff(rgb, img) == 0);
    memset(px, 128, sizeof px);
    snprintf(p, sizeof p, "%s/grey.png", dir);
    CHECK(pngio_write_rgb8(p, W, H, px) == SL_OK);
    CHECK(run("composite in.exr -o grey.exr --matte A=grey.png", err, sizeof err) == 0);
    CHECK(read_rgb("grey.exr", rgb));
    CHECK_NEAR(rgb[0], 0.1 + (1 - 128 / 255.0) * 0.4, 1e-6);
    snprintf(p, sizeof p, "%s/small.png", dir);
    CHECK(pngio_write_rgb8(p, 2, 2, px) == SL_OK);
    CHECK(run("composite in.exr -o s.exr --matte A=small.png", err, sizeof err) == 1 &&
          strstr(err, "2x2"));

    /* Tint as #rrggbb, and the PNG preview of a hand value: pixel (0, 0),
     * t = (1, 0.8, 0.6) on A at k = 1: 0.1, 0.11 + 0.2 * 0.5, 0.12 + 0.4 * 0.6. */
    CHECK(run("composite in.exr -o tint.png --tint A=#ffcc99 --exposure 1", err, sizeof err) == 0);
    int w, h, nc;
    float *png = NULL;
    snprintf(p, sizeof p, "%s/tint.png", dir);
    CHECK(pngio_read(p, &w, &h, &nc, &png) == SL_OK && w == W && nc == 3);
    if (png) {
        CHECK_NEAR(png[0] * 255.0f, srgb8(2 * 0.1), 0.01);
        CHECK_NEAR(png[1] * 255.0f, srgb8(2 * 0.21), 0.01);
        CHECK_NEAR(png[2] * 255.0f, srgb8(2 * 0.36), 0.01);
    }
    free(png);

    /* --ratio writes I / (I + S) and keeps the settings and the history. */
    CHECK(run("composite in.exr --ratio A -o ratio.exr", err, sizeof err) == 0);
    CHECK(read_rgb("ratio.exr", rgb));
    CHECK_NEAR(rgb[0], 0.2, 1e-6);
    CHECK(run("info ratio.exr", err, sizeof err) == 0);
    read_stdout(out, sizeof out);
    CHECK(strstr(out, "spp") && strstr(out, "ratio A"));

    /* info: layers, channels, hand-computed statistics, settings. */
    CHECK(run("info in.exr --json", err, sizeof err) == 0);
    read_stdout(out, sizeof out);
    CHECK(strstr(out, "\"width\": 6, \"height\": 4"));
    CHECK(strstr(out, "\"name\": \"Shadow.Cube.001\""));
    CHECK(strstr(out, "\"shadowlayers.spp\": 8"));
    CHECK(strstr(out, "\"shadowlayers.scene\": \"a \\\"quoted\\\" name\""));
    /* Samples = 0..23: mean 11.5, max 23; Shadow.A.Light0.R: 0.3 on 12 of 24 pixels. */
    CHECK(strstr(out, "\"channel\": \"Samples\", \"mean\": 11.5, \"max\": 23,"));
    const char *l0r = strstr(out, "\"channel\": \"Shadow.A.Light0.R\", \"mean\": ");
    CHECK(l0r != NULL);
    if (l0r) {
        double mean = strtod(l0r + strlen("\"channel\": \"Shadow.A.Light0.R\", \"mean\": "), NULL);
        CHECK_NEAR(mean, 0.15, 1e-7);
    }
    CHECK(run("info in.exr", err, sizeof err) == 0);
    read_stdout(out, sizeof out);
    CHECK(strstr(out, "6 x 4") && strstr(out, "Shadow.A.Light1") && strstr(out, "(image)"));

    /* The contact sheet: the image's thumbnail at (8, 8), unscaled here, and
     * its label under it: '(' is 001/010/010/010/001 at twice the size. */
    CHECK(run("info in.exr --contact-sheet sheet.png", err, sizeof err) == 0);
    snprintf(p, sizeof p, "%s/sheet.png", dir);
    png = NULL;
    CHECK(pngio_read(p, &w, &h, &nc, &png) == SL_OK && nc == 3);
    if (png && nc == 3) {
        printf("contact sheet of 7 layers: %d x %d\n", w, h);
        CHECK(w > 4 * W && h > 2 * H);
#define SHEET(x, y, c) (png[((size_t)(y) * (size_t)w + (size_t)(x)) * 3 + (c)] * 255.0f)
        CHECK_NEAR(SHEET(8, 8, 0), srgb8(0.1), 0.01);
        CHECK_NEAR(SHEET(8 + 5, 8 + 3, 2), srgb8((double)AT(img, 5, 3, 2)), 0.01);
        int ty = 8 + H + 3;
        CHECK(SHEET(8 + 4, ty, 0) == 255.0f && SHEET(8 + 5, ty + 1, 0) == 255.0f);
        CHECK(SHEET(8, ty, 0) < 60.0f && SHEET(8 + 2, ty + 2, 0) == 255.0f);
        CHECK(SHEET(8 + 4, ty + 2, 0) < 60.0f);
#undef SHEET
    }
    free(png);
}

int main(void)
{
    binary = getenv("SL_BINARY");
    make_layers();
    snprintf(dir, sizeof dir, "/tmp/sl_composite_XXXXXX");
    if (!mkdtemp(dir))
        return 1;
    snprintf(in_path, sizeof in_path, "%s/in.exr", dir);
    static float odd[NPIX];
    exr_layer layers[] = {
        {"", 3, img},
        {"Shadow.A", 3, sa},
        {"Shadow.A.Light0", 3, l0},
        {"Shadow.A.Light1", 3, l1},
        {"Shadow.B", 3, sb},
        {"Shadow.Cube.001", 3, cube},
        {"Samples", 1, samples},
        {"Shadow.Odd.R", 1, odd},
    };
    exr_attr attrs[] = {{"shadowlayers.spp", EXR_ATTR_INT, NULL, 8, 0},
                        {"shadowlayers.scene", EXR_ATTR_STRING, "a \"quoted\" name", 0, 0}};
    CHECK(exr_write(in_path, W, H, layers, 8, attrs, 2) == SL_OK);

    exr_image im = {0};
    composite_source src = {0};
    CHECK(exr_read(in_path, &im) == SL_OK);
    CHECK(composite_source_init(&src, &im, in_path) == SL_OK);
    test_api(&src);
    composite_source_free(&src);
    exr_image_free(&im);
    error_set_quiet(false);

    if (binary)
        test_cli();
    else
        printf("SL_BINARY is not set; the command-line part is skipped\n");
    char cmd[600];
    snprintf(cmd, sizeof cmd, "rm -rf %s", dir);
    if (system(cmd) != 0)
        fprintf(stderr, "could not remove %s\n", dir);
    return check_done("test_composite");
}
