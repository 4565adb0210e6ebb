/* test_pngio: preview encoding, format coverage of the reader, corrupt input. */
#include "io/pngio.h"

#include "check.h"
#include "check_files.h"

#include <png.h>
#include <zlib.h>

#include <dirent.h>
#include <setjmp.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

static char dir[256];

/* Independent reference: the sRGB OETF in double precision. */
static int srgb_ref(double v)
{
    if (!(v > 0))
        return 0;
    if (v >= 1)
        return 255;
    double e = v <= 0.0031308 ? 12.92 * v : 1.055 * pow(v, 1 / 2.4) - 0.055;
    return (int)floor(e * 255 + 0.5);
}

static void preview(void)
{
    /* One value per pixel in all three channels; expected codes known by hand
     * where noted. */
    static const float vals[] = {0.0f,  1e-4f, 0.001f, 0.0031308f, 0.0031309f, 0.004f,
                                 0.01f, 0.18f, 0.5f,   0.75f,      0.999f,     1.0f,
                                 1.5f,  1e30f, -0.5f,  -1e30f};
    enum { NV = sizeof vals / sizeof vals[0], W = NV + 3 };
    float rgb[W * 2 * 3];
    for (int y = 0; y < 2; y++)
        for (int i = 0; i < W; i++) {
            float v = i < NV ? vals[i] : i == NV ? NAN : i == NV + 1 ? INFINITY : -INFINITY;
            for (int c = 0; c < 3; c++)
                rgb[(y * W + i) * 3 + c] = y == 0 ? v : v * 0.25f;
        }
    /* A distinct value in G of the last pixel checks channel order. */
    rgb[(W - 1) * 3 + 1] = 0.5f;
    char path[300];
    snprintf(path, sizeof path, "%s/preview.png", dir);
    CHECK(pngio_write_preview(path, W, 2, rgb, 0.0f) == SL_OK);
    int w, h, nc;
    float *px;
    CHECK(pngio_read(path, &w, &h, &nc, &px) == SL_OK);
    CHECK(w == W && h == 2 && nc == 3);
    if (px && w == W && h == 2 && nc == 3) {
        int bad = 0;
        for (int i = 0; i < W * 3; i++) {
            int code = (int)lrintf(px[i] * 255.0f);
            bad += px[i] != (float)code / 255.0f; /* exact 8-bit levels */
            int p = i / 3, want = p < NV ? srgb_ref((double)vals[p]) : 0;
            if (i == (W - 1) * 3 + 1)
                want = 188;
            bad += code != want;
        }
        CHECK(bad == 0);
        /* Hand-computed codes. */
        CHECK(lrintf(px[0] * 255) == 0);
        CHECK(lrintf(px[2 * 3] * 255) == 3);   /* 12.92 * 0.001 * 255 = 3.29 */
        CHECK(lrintf(px[3 * 3] * 255) == 10);  /* 0.0031308 -> 0.040450 -> 10.3 */
        CHECK(lrintf(px[4 * 3] * 255) == 10);  /* continuous across the knee */
        CHECK(lrintf(px[7 * 3] * 255) == 118); /* 0.18 -> 0.46138 */
        CHECK(lrintf(px[8 * 3] * 255) == 188); /* 0.5 -> 0.73536 */
        CHECK(lrintf(px[11 * 3] * 255) == 255);
        CHECK(lrintf(px[12 * 3] * 255) == 255);     /* > 1 clamps */
        CHECK(lrintf(px[14 * 3] * 255) == 0);       /* negative clamps */
        CHECK(lrintf(px[NV * 3] * 255) == 0);       /* NaN */
        CHECK(lrintf(px[(NV + 1) * 3] * 255) == 0); /* +inf */
        /* Second row is scaled by 1/4. */
        CHECK(lrintf(px[(W + 11) * 3] * 255) == srgb_ref(0.25));
    }
    free(px);

    /* Exposure: 2^2 * 0.125 = 0.5 and 2^-1 * 1 = 0.5. */
    float two[6] = {0.125f, 0.125f, 0.125f, 1.0f, 1.0f, 1.0f};
    CHECK(pngio_write_preview(path, 1, 2, two, 2.0f) == SL_OK);
    CHECK(pngio_read(path, &w, &h, &nc, &px) == SL_OK);
    CHECK(px && lrintf(px[0] * 255) == 188 && lrintf(px[3] * 255) == 255);
    free(px);
    CHECK(pngio_write_preview(path, 1, 2, two, -1.0f) == SL_OK);
    CHECK(pngio_read(path, &w, &h, &nc, &px) == SL_OK);
    CHECK(px && lrintf(px[0] * 255) == srgb_ref(0.0625) && lrintf(px[3] * 255) == 188);
    free(px);
    CHECK(pngio_write_preview(path, 1, 2, two, NAN) == SL_ERROR);
    CHECK(count_tmp_files(dir) == 0);
}

static void rgb8_and_failures(void)
{
    enum { W = 13, H = 7 };
    unsigned char b[W * H * 3];
    for (int i = 0; i < W * H * 3; i++)
        b[i] = (unsigned char)(i * 37 + 11);
    char path[300];
    snprintf(path, sizeof path, "%s/rgb8.png", dir);
    CHECK(pngio_write_rgb8(path, W, H, b) == SL_OK);
    int w, h, nc;
    float *px;
    CHECK(pngio_read(path, &w, &h, &nc, &px) == SL_OK);
    CHECK(w == W && h == H && nc == 3);
    int bad = 0;
    for (int i = 0; px && i < W * H * 3; i++)
        bad += px[i] != (float)b[i] / 255.0f;
    CHECK(px && bad == 0);
    free(px);

    /* Non-existent directory. */
    char nopath[300];
    snprintf(nopath, sizeof nopath, "%s/no/such/dir/x.png", dir);
    CHECK(pngio_write_rgb8(nopath, W, H, b) == SL_ERROR);
    CHECK(access(nopath, F_OK) != 0);

    /* A write failing inside libpng (width over its limit) leaves the
     * existing file and no temporary behind. */
    size_t len0, len1;
    unsigned char *before = read_all(path, &len0);
    enum { WIDE = 1100000 };
    unsigned char *wide = calloc(WIDE * 3, 1);
    CHECK(pngio_write_rgb8(path, WIDE, 1, wide) == SL_ERROR);
    free(wide);
    CHECK(pngio_write_rgb8(path, 0, 1, b) == SL_ERROR);
    CHECK(pngio_write_rgb8(path, W, H, NULL) == SL_ERROR);
    unsigned char *after = read_all(path, &len1);
    CHECK(before && after && len0 == len1 && memcmp(before, after, len0) == 0);
    CHECK(count_tmp_files(dir) == 0);
    free(after);

    /* Missing file, non-PNG, truncations at many offsets, flipped bytes. */
    CHECK(pngio_read(nopath, &w, &h, &nc, &px) == SL_ERROR);
    CHECK(px == NULL && w == 0 && h == 0 && nc == 0);
    char bad_path[300];
    snprintf(bad_path, sizeof bad_path, "%s/bad.png", dir);
    write_all(bad_path, (const unsigned char *)"GIF89a not a png", 16);
    CHECK(pngio_read(bad_path, &w, &h, &nc, &px) == SL_ERROR);
    int tried = 0, failed = 0;
    for (size_t cut = 0; cut < len0; cut += 1 + len0 / 50) {
        write_all(bad_path, before, cut);
        tried++;
        if (pngio_read(bad_path, &w, &h, &nc, &px) == SL_ERROR) {
            failed++;
            CHECK(px == NULL);
        }
        free(px);
    }
    write_all(bad_path, before, len0 - 1);
    CHECK(pngio_read(bad_path, &w, &h, &nc, &px) == SL_ERROR);
    CHECK(tried > 10 && failed == tried);
    unsigned char *mod = malloc(len0);
    for (size_t off = 8; off < len0; off += 3) {
        memcpy(mod, before, len0);
        mod[off] ^= 0xa5;
        write_all(bad_path, mod, len0);
        if (pngio_read(bad_path, &w, &h, &nc, &px) == SL_OK)
            CHECK(px != NULL && nc >= 1 && nc <= 4);
        free(px);
    }
    /* A header claiming a huge image is refused without a huge allocation. */
    memcpy(mod, before, len0);
    mod[16] = mod[20] = 0x00;
    mod[17] = mod[21] = 0x0f; /* 983040 x 983040: within libpng's limits, over ours */
    mod[18] = mod[22] = mod[19] = mod[23] = 0x00;
    uLong crc = crc32(0L, mod + 12, 17); /* chunk type and IHDR data */
    for (int i = 0; i < 4; i++)
        mod[29 + i] = (unsigned char)(crc >> (24 - 8 * i));
    write_all(bad_path, mod, len0);
    int e0 = error_error_count();
    CHECK(pngio_read(bad_path, &w, &h, &nc, &px) == SL_ERROR);
    CHECK(error_error_count() == e0 + 1 && px == NULL);
    free(mod);
    free(before);
}

/* ---- writing test PNGs of every kind directly with libpng */

typedef struct fmt {
    int ctype, depth, interlace, trns;
} fmt;

static void test_png_error(png_structp png, png_const_charp msg)
{
    fprintf(stderr, "test libpng error: %s\n", msg);
    png_longjmp(png, 1);
}

/* Sample value (in stored code units) of channel c at (x, y). */
static unsigned code_at(const fmt *f, int c, int x, int y)
{
    unsigned max = (1u << f->depth) - 1;
    return (unsigned)(x * 7 + y * 13 + c * 29 + x * y) % (max + 1);
}

static int fmt_channels(const fmt *f)
{
    switch (f->ctype) {
    case PNG_COLOR_TYPE_GRAY:
    case PNG_COLOR_TYPE_PALETTE:
        return 1;
    case PNG_COLOR_TYPE_GRAY_ALPHA:
        return 2;
    case PNG_COLOR_TYPE_RGB:
        return 3;
    default:
        return 4;
    }
}

static unsigned char palette_alpha(int i)
{
    return (unsigned char)(255 - (i * 3) % 256);
}

static void palette_color(int i, unsigned char rgb[3])
{
    rgb[0] = (unsigned char)(i * 17 + 3);
    rgb[1] = (unsigned char)(255 - i * 5);
    rgb[2] = (unsigned char)(i * 101);
}

/* Writes the test image; returns 0 on success. Packs sub-byte samples by hand. */
static int write_test_png(const char *path, const fmt *f, int w, int h)
{
    FILE *fp = fopen(path, "wb");
    if (!fp)
        return -1;
    png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, NULL, test_png_error, NULL);
    png_infop info = png_create_info_struct(png);
    int nc = fmt_channels(f);
    size_t rowbytes = ((size_t)w * nc * f->depth + 7) / 8;
    unsigned char *buf = calloc(rowbytes * h, 1);
    png_bytep *rows = malloc(sizeof *rows * h);
    volatile int rc = -1;
    if (setjmp(png_jmpbuf(png)) == 0) {
        png_init_io(png, fp);
        png_set_IHDR(png, info, w, h, f->depth, f->ctype, f->interlace,
                     PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
        if (f->ctype == PNG_COLOR_TYPE_PALETTE) {
            png_color pal[256];
            int n = 1 << f->depth;
            for (int i = 0; i < n; i++) {
                unsigned char c[3];
                palette_color(i, c);
                pal[i].red = c[0];
                pal[i].green = c[1];
                pal[i].blue = c[2];
            }
            png_set_PLTE(png, info, pal, n);
            if (f->trns) {
                png_byte alpha[256];
                for (int i = 0; i < n; i++)
                    alpha[i] = palette_alpha(i);
                png_set_tRNS(png, info, alpha, n, NULL);
            }
        }
        for (int y = 0; y < h; y++) {
            rows[y] = buf + (size_t)y * rowbytes;
            for (int x = 0; x < w; x++)
                for (int c = 0; c < nc; c++) {
                    unsigned v = code_at(f, c, x, y);
                    size_t bit = ((size_t)x * nc + c) * f->depth;
                    if (f->depth == 16) {
                        rows[y][bit / 8] = (unsigned char)(v >> 8);
                        rows[y][bit / 8 + 1] = (unsigned char)v;
                    } else {
                        rows[y][bit / 8] |= (unsigned char)(v << (8 - f->depth - bit % 8));
                    }
                }
        }
        png_write_info(png, info);
        png_write_image(png, rows);
        png_write_end(png, info);
        rc = 0;
    }
    png_destroy_write_struct(&png, &info);
    fclose(fp);
    free(buf);
    free(rows);
    return rc;
}

static void formats(void)
{
    static const fmt fmts[] = {
        {PNG_COLOR_TYPE_GRAY, 1, 0, 0},        {PNG_COLOR_TYPE_GRAY, 2, 0, 0},
        {PNG_COLOR_TYPE_GRAY, 4, 1, 0},        {PNG_COLOR_TYPE_GRAY, 8, 0, 0},
        {PNG_COLOR_TYPE_GRAY, 16, 1, 0},       {PNG_COLOR_TYPE_GRAY_ALPHA, 8, 0, 0},
        {PNG_COLOR_TYPE_GRAY_ALPHA, 16, 0, 0}, {PNG_COLOR_TYPE_RGB, 8, 1, 0},
        {PNG_COLOR_TYPE_RGB, 16, 0, 0},        {PNG_COLOR_TYPE_RGBA, 8, 0, 0},
        {PNG_COLOR_TYPE_RGBA, 16, 1, 0},       {PNG_COLOR_TYPE_PALETTE, 1, 0, 0},
        {PNG_COLOR_TYPE_PALETTE, 2, 0, 1},     {PNG_COLOR_TYPE_PALETTE, 4, 1, 0},
        {PNG_COLOR_TYPE_PALETTE, 8, 0, 1},     {PNG_COLOR_TYPE_PALETTE, 8, 1, 0},
    };
    const int w = 19, h = 11; /* odd sizes exercise partial bytes and Adam7 passes */
    char path[300];
    snprintf(path, sizeof path, "%s/fmt.png", dir);
    for (size_t k = 0; k < sizeof fmts / sizeof fmts[0]; k++) {
        const fmt *f = &fmts[k];
        if (write_test_png(path, f, w, h) != 0) {
            CHECK(!"could not write the test PNG");
            continue;
        }
        int rw, rh, nc;
        float *px;
        CHECK(pngio_read(path, &rw, &rh, &nc, &px) == SL_OK);
        int pal = f->ctype == PNG_COLOR_TYPE_PALETTE;
        int want_nc = pal ? (f->trns ? 4 : 3) : fmt_channels(f);
        CHECK(rw == w && rh == h && nc == want_nc);
        if (!px || rw != w || rh != h || nc != want_nc) {
            fprintf(stderr, "format %zu failed\n", k);
            free(px);
            continue;
        }
        int bad = 0;
        float max = (float)((1u << f->depth) - 1);
        for (int y = 0; y < h; y++)
            for (int x = 0; x < w; x++)
                for (int c = 0; c < nc; c++) {
                    float got = px[((size_t)y * w + x) * nc + c], want;
                    if (pal) {
                        unsigned i = code_at(f, 0, x, y);
                        unsigned char rgb[3];
                        palette_color((int)i, rgb);
                        want = (float)(c < 3 ? rgb[c] : palette_alpha((int)i)) / 255.0f;
                    } else if (f->depth == 16) {
                        want = (float)code_at(f, c, x, y) / 65535.0f;
                    } else {
                        /* Sub-8-bit grey is scaled to 8 bits by bit replication,
                         * which equals code / max exactly in 8-bit units. */
                        want = (float)lrintf((float)code_at(f, c, x, y) / max * 255.0f) / 255.0f;
                    }
                    bad += got != want;
                }
        if (bad)
            fprintf(stderr, "format %zu: %d wrong values\n", k, bad);
        CHECK(bad == 0);
        free(px);
    }
}

static void shared_lines(void)
{
    const char *shared = getenv("SL_SHARED_DIR");
    char path[1024];
    snprintf(path, sizeof path, "%s/scenes/spheres-texfilt/textures/lines.png",
             shared && shared[0] ? shared : "/work/shared");
    if (access(path, R_OK) != 0) {
        printf("skipping %s (absent)\n", path);
        return;
    }
    int w, h, nc;
    float *px;
    CHECK(pngio_read(path, &w, &h, &nc, &px) == SL_OK);
    CHECK(w == 1024 && h == 1024 && nc == 3);
    if (!px || nc != 3)
        return;
    /* A 1-bit palette of two greys: 0xf6 and 0x4f. */
    size_t light = 0, dark = 0, other = 0;
    for (size_t i = 0; i < (size_t)w * h; i++) {
        const float *p = px + 3 * i;
        if (p[0] != p[1] || p[1] != p[2])
            other++;
        else if (p[0] == 246.0f / 255.0f)
            light++;
        else if (p[0] == 79.0f / 255.0f)
            dark++;
        else
            other++;
    }
    CHECK(other == 0 && light > 0 && dark > 0);
    free(px);
}

int main(void)
{
    snprintf(dir, sizeof dir, "/tmp/test_pngio.%ld", (long)getpid());
    if (mkdir(dir, 0700) != 0) {
        perror(dir);
        return 1;
    }
    preview();
    rgb8_and_failures();
    formats();
    shared_lines();

    DIR *d = opendir(dir);
    if (d) {
        char p[600];
        for (struct dirent *e; (e = readdir(d));)
            if (e->d_name[0] != '.') {
                snprintf(p, sizeof p, "%s/%s", dir, e->d_name);
                unlink(p);
            }
        closedir(d);
    }
    rmdir(dir);
    return check_done("test_pngio");
}
