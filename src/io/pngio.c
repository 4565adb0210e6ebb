/* pngio: PNG writing and reading through libpng's classic API.
 *
 * libpng reports errors by longjmp. Every function that calls setjmp keeps
 * its mutable state in a struct owned by its caller, so nothing it changes
 * after setjmp is an automatic variable of that function (whose value would
 * be indeterminate after the jump). */
#include "io/pngio.h"

#include <png.h>

#include "base/fileio.h"

#include <errno.h>
#include <math.h>
#include <setjmp.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "base/fileio.h"

#define PNGIO_MAX_PIXELS ((size_t)1 << 27)
#define PNGIO_MAX_RATIO 1100

typedef struct png_err {
    char msg[256];
} png_err;

static void pngio_error_fn(png_structp png, png_const_charp msg)
{
    png_err *e = png_get_error_ptr(png);
    if (e && e->msg[0] == '\0')
        snprintf(e->msg, sizeof e->msg, "%s", msg ? msg : "libpng error");
    png_longjmp(png, 1);
}

/* Warnings (e.g. questionable ancillary chunks) do not affect the pixels. */
static void pngio_warning_fn(png_structp png, png_const_charp msg)
{
    (void)png;
    (void)msg;
}

/* ---------------------------------------------------------------- writing */

typedef struct png_wstate {
    FILE *f;
    png_structp png;
    png_infop info;
    png_bytep *rows;
    int width, height;
    png_err err;
} png_wstate;

static int write_png_rows(png_wstate *s)
{
    if (setjmp(png_jmpbuf(s->png)))
        return -1;
    png_init_io(s->png, s->f);
    png_set_IHDR(s->png, s->info, (png_uint_32)s->width, (png_uint_32)s->height, 8,
                 PNG_COLOR_TYPE_RGB, PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT,
                 PNG_FILTER_TYPE_DEFAULT);
    png_set_sRGB_gAMA_and_cHRM(s->png, s->info, PNG_sRGB_INTENT_PERCEPTUAL);
    png_write_info(s->png, s->info);
    png_write_image(s->png, s->rows);
    png_write_end(s->png, s->info);
    return 0;
}

sl_status pngio_write_rgb8(const char *path, int width, int height, const unsigned char *rgb)
{
    if (!path || !path[0])
        return error_msg("pngio_write_rgb8: no output path");
    if (!rgb)
        return error_msg("cannot write '%s': no pixels", path);
    if (width <= 0 || height <= 0 || (size_t)width * (size_t)height > PNGIO_MAX_PIXELS)
        return error_msg("cannot write '%s': invalid image size %dx%d", path, width, height);

    png_wstate s = {.width = width, .height = height};
    s.rows = malloc((size_t)height * sizeof *s.rows);
    if (!s.rows)
        return error_msg("cannot write '%s': out of memory", path);
    char *tmp = fileio_temp_path(path);
    if (!tmp) {
        free(s.rows);
        return SL_ERROR;
    }
    for (int y = 0; y < height; y++)
        s.rows[y] = (png_bytep)(rgb + (size_t)y * (size_t)width * 3);

    sl_status st = SL_OK;
    s.f = fopen(tmp, "wb");
    if (!s.f) {
        st = error_msg("cannot write '%s': %s", path, strerror(errno));
        free(tmp);
        free(s.rows);
        return st;
    }
    s.png =
        png_create_write_struct(PNG_LIBPNG_VER_STRING, &s.err, pngio_error_fn, pngio_warning_fn);
    if (s.png)
        s.info = png_create_info_struct(s.png);
    if (!s.png || !s.info)
        st = error_msg("cannot write '%s': out of memory", path);
    else if (write_png_rows(&s) != 0)
        st = error_msg("cannot write '%s': %s", path, s.err.msg);
    png_destroy_write_struct(&s.png, &s.info);

    if (fclose(s.f) != 0 && st == SL_OK)
        st = error_msg("cannot write '%s': %s", path, strerror(errno));
    if (st == SL_OK)
        st = fileio_commit(tmp, path);
    else
        fileio_discard(tmp);
    free(tmp);
    free(s.rows);
    return st;
}

static unsigned char srgb_encode8(float v, float scale)
{
    if (!isfinite(v))
        return 0;
    v *= scale;
    if (!(v > 0.0f)) /* also catches 0 * inf */
        return 0;
    if (v >= 1.0f)
        return 255;
    float e = v <= 0.0031308f ? 12.92f * v : 1.055f * powf(v, 1.0f / 2.4f) - 0.055f;
    long q = lrintf(e * 255.0f);
    return (unsigned char)(q < 0 ? 0 : q > 255 ? 255 : q);
}

void pngio_preview_bytes(const float *rgb, size_t n, float exposure, unsigned char *out)
{
    float scale = exp2f(exposure);
    for (size_t i = 0; i < n; i++)
        out[i] = srgb_encode8(rgb[i], scale);
}

sl_status pngio_write_preview(const char *path, int width, int height, const float *rgb,
                              float exposure)
{
    if (!path || !path[0])
        return error_msg("pngio_write_preview: no output path");
    if (!rgb)
        return error_msg("cannot write '%s': no pixels", path);
    if (width <= 0 || height <= 0 || (size_t)width * (size_t)height > PNGIO_MAX_PIXELS)
        return error_msg("cannot write '%s': invalid image size %dx%d", path, width, height);
    if (!isfinite(exposure))
        return error_msg("cannot write '%s': exposure is not finite", path);
    size_t n = (size_t)width * (size_t)height * 3;
    unsigned char *bytes = malloc(n);
    if (!bytes)
        return error_msg("cannot write '%s': out of memory", path);
    pngio_preview_bytes(rgb, n, exposure, bytes);
    sl_status st = pngio_write_rgb8(path, width, height, bytes);
    free(bytes);
    return st;
}

/* ---------------------------------------------------------------- reading */

typedef struct png_rstate {
    const unsigned char *data; /* the whole file */
    size_t size, pos;
    png_structp png;
    png_infop info;
    png_bytep raw; /* decoded rows, rowbytes each */
    png_bytep *rows;
    png_uint_32 width, height;
    int channels, depth;
    size_t rowbytes;
    png_err err;
} png_rstate;

static void read_mem(png_structp png, png_bytep out, size_t n)
{
    png_rstate *s = png_get_io_ptr(png);
    if (n > s->size - s->pos)
        png_error(png, "truncated file");
    memcpy(out, s->data + s->pos, n);
    s->pos += n;
}

static int read_png_rows(png_rstate *s)
{
    if (setjmp(png_jmpbuf(s->png)))
        return -1;
    png_set_read_fn(s->png, s, read_mem);
    png_read_info(s->png, s->info);
    png_uint_32 w, h;
    int depth, ctype, interlace;
    png_get_IHDR(s->png, s->info, &w, &h, &depth, &ctype, &interlace, NULL, NULL);
    if ((size_t)w * (size_t)h > PNGIO_MAX_PIXELS || w > INT32_MAX || h > INT32_MAX) {
        snprintf(s->err.msg, sizeof s->err.msg, "image too large (%ux%u)", (unsigned)w,
                 (unsigned)h);
        return -1;
    }
    /* Deflate packs at most about 1032 bytes into one: rows (with their
     * filter bytes) the file cannot hold are refused before allocation. */
    size_t raw = ((size_t)png_get_rowbytes(s->png, s->info) + 1) * (size_t)h;
    if (raw / PNGIO_MAX_RATIO > s->size) {
        snprintf(s->err.msg, sizeof s->err.msg,
                 "%ux%u pixels cannot fit in the file's %zu bytes (truncated?)", (unsigned)w,
                 (unsigned)h, s->size);
        return -1;
    }
    if (ctype == PNG_COLOR_TYPE_PALETTE) {
        png_set_palette_to_rgb(s->png);
        if (png_get_valid(s->png, s->info, PNG_INFO_tRNS))
            png_set_tRNS_to_alpha(s->png);
    } else if (ctype == PNG_COLOR_TYPE_GRAY && depth < 8) {
        png_set_expand_gray_1_2_4_to_8(s->png);
    }
    png_set_interlace_handling(s->png);
    png_read_update_info(s->png, s->info);

    s->width = w;
    s->height = h;
    s->channels = png_get_channels(s->png, s->info);
    s->depth = png_get_bit_depth(s->png, s->info);
    s->rowbytes = png_get_rowbytes(s->png, s->info);
    if (s->channels < 1 || s->channels > 4 || (s->depth != 8 && s->depth != 16) ||
        s->rowbytes != (size_t)w * (size_t)s->channels * (size_t)(s->depth / 8)) {
        snprintf(s->err.msg, sizeof s->err.msg, "unexpected decoded layout");
        return -1;
    }
    s->raw = malloc(s->rowbytes * h);
    s->rows = malloc(sizeof *s->rows * h);
    if (!s->raw || !s->rows) {
        snprintf(s->err.msg, sizeof s->err.msg, "out of memory");
        return -1;
    }
    for (png_uint_32 y = 0; y < h; y++)
        s->rows[y] = s->raw + (size_t)y * s->rowbytes;
    png_read_image(s->png, s->rows);
    png_read_end(s->png, NULL);
    return 0;
}

sl_status pngio_read(const char *path, int *width, int *height, int *nchannels, float **out)
{
    *width = *height = *nchannels = 0;
    *out = NULL;
    if (!path)
        return error_msg("pngio_read: no path");
    unsigned char *data;
    size_t size;
    if (fileio_read(path, PNGIO_MAX_FILE, &data, &size) != SL_OK)
        return SL_ERROR;
    sl_status st = pngio_decode(path, data, size, width, height, nchannels, out);
    free(data);
    return st;
}

sl_status pngio_decode(const char *path, const unsigned char *data, size_t size, int *width,
                       int *height, int *nchannels, float **out)
{
    *width = *height = *nchannels = 0;
    *out = NULL;
    png_rstate s = {.data = data, .size = size};
    sl_status st = SL_OK;
    if (size < 8 || png_sig_cmp(data, 0, 8) != 0)
        return error_msg("cannot read '%s': not a PNG file", path);
    s.png = png_create_read_struct(PNG_LIBPNG_VER_STRING, &s.err, pngio_error_fn, pngio_warning_fn);
    if (s.png)
        s.info = png_create_info_struct(s.png);
    if (!s.png || !s.info)
        st = error_msg("cannot read '%s': out of memory", path);
    else if (read_png_rows(&s) != 0)
        st = error_msg("cannot read '%s': %s", path, s.err.msg[0] ? s.err.msg : "libpng error");
    png_destroy_read_struct(&s.png, &s.info, NULL);

    if (st == SL_OK) {
        size_t n = (size_t)s.width * s.height * (size_t)s.channels;
        float *img = malloc(n * sizeof *img);
        if (!img) {
            st = error_msg("cannot read '%s': out of memory", path);
        } else {
            if (s.depth == 8) {
                for (size_t i = 0; i < n; i++)
                    img[i] = (float)s.raw[i] / 255.0f;
            } else {
                for (size_t i = 0; i < n; i++)
                    img[i] = (float)((s.raw[2 * i] << 8) | s.raw[2 * i + 1]) / 65535.0f;
            }
            *out = img;
            *width = (int)s.width;
            *height = (int)s.height;
            *nchannels = s.channels;
        }
    }
    free(s.raw);
    free(s.rows);
    return st;
}
