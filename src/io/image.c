#include "io/image.h"

#include <errno.h>
#include <limits.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "base/fileio.h"
#include "io/exr.h"
#include "io/pngio.h"

/* ---- whole-file reads for the formats parsed here ---- */

/* Files larger than this cannot hold an image under IMAGE_MAX_PIXELS. */
#define IMAGE_MAX_FILE ((size_t)IMAGE_MAX_PIXELS * 16 + 4096)

static sl_status alloc_pixels(const char *path, int w, int h, int c, image *out)
{
    if (w <= 0 || h <= 0 || (long long)w * h > IMAGE_MAX_PIXELS)
        return error_msg("cannot read '%s': invalid or too large image size %dx%d", path, w, h);
    out->data = malloc((size_t)w * (size_t)h * (size_t)c * sizeof(float));
    if (!out->data)
        return error_msg("cannot read '%s': out of memory", path);
    out->width = w;
    out->height = h;
    out->nchannels = c;
    return SL_OK;
}

/* ---- PFM ---- */

static bool pfm_space(unsigned char c)
{
    return c == ' ' || c == '\t' || c == '\n' || c == '\r';
}

/* The next whitespace-separated header word into tok (NUL-terminated). */
static bool pfm_word(const unsigned char *b, size_t len, size_t *pos, char *tok, size_t cap)
{
    while (*pos < len && pfm_space(b[*pos]))
        (*pos)++;
    size_t n = 0;
    while (*pos < len && !pfm_space(b[*pos])) {
        if (n + 1 >= cap)
            return false;
        tok[n++] = (char)b[(*pos)++];
    }
    tok[n] = '\0';
    return n > 0;
}

static bool pfm_int(const char *tok, int *out)
{
    long v = 0;
    if (!*tok)
        return false;
    for (const char *c = tok; *c; c++) {
        if (*c < '0' || *c > '9')
            return false;
        v = v * 10 + (*c - '0');
        if (v > INT_MAX)
            return false;
    }
    *out = (int)v;
    return true;
}

static sl_status read_pfm(const char *path, const unsigned char *b, size_t len, image *out)
{
    size_t pos = 0;
    char tok[64];
    int nc, w, h;
    if (!pfm_word(b, len, &pos, tok, sizeof tok) || tok[0] != 'P' ||
        (strcmp(tok, "PF") != 0 && strcmp(tok, "Pf") != 0))
        return error_msg("cannot read '%s': not a PFM file", path);
    nc = tok[1] == 'F' ? 3 : 1;
    if (!pfm_word(b, len, &pos, tok, sizeof tok) || !pfm_int(tok, &w) ||
        !pfm_word(b, len, &pos, tok, sizeof tok) || !pfm_int(tok, &h))
        return error_msg("cannot read '%s': bad PFM size line", path);
    if (!pfm_word(b, len, &pos, tok, sizeof tok))
        return error_msg("cannot read '%s': missing PFM scale", path);
    char *end;
    double scale = strtod(tok, &end);
    if (*end || !isfinite(scale) || scale == 0.0)
        return error_msg("cannot read '%s': bad PFM scale \"%s\"", path, tok);
    /* Exactly one whitespace byte separates the header from the raster. */
    if (pos >= len || !pfm_space(b[pos]))
        return error_msg("cannot read '%s': truncated PFM header", path);
    pos++;
    if (w <= 0 || h <= 0 || (long long)w * h > IMAGE_MAX_PIXELS)
        return error_msg("cannot read '%s': invalid PFM size %dx%d", path, w, h);
    size_t nfloats = (size_t)w * (size_t)h * (size_t)nc;
    if (len - pos < nfloats * 4)
        return error_msg("cannot read '%s': truncated PFM data (%zu of %zu bytes)", path, len - pos,
                         nfloats * 4);
    if (alloc_pixels(path, w, h, nc, out) != SL_OK)
        return SL_ERROR;
    bool little = scale < 0.0;
    float mag = (float)fabs(scale);
    size_t row = (size_t)w * (size_t)nc;
    for (int y = 0; y < h; y++) {
        /* File rows go bottom to top. */
        float *dst = out->data + (size_t)(h - 1 - y) * row;
        const unsigned char *src = b + pos + (size_t)y * row * 4;
        for (size_t i = 0; i < row; i++, src += 4) {
            uint32_t u = little ? (uint32_t)src[0] | (uint32_t)src[1] << 8 |
                                      (uint32_t)src[2] << 16 | (uint32_t)src[3] << 24
                                : (uint32_t)src[3] | (uint32_t)src[2] << 8 |
                                      (uint32_t)src[1] << 16 | (uint32_t)src[0] << 24;
            float v;
            memcpy(&v, &u, sizeof v);
            dst[i] = mag != 1.0f ? v * mag : v;
        }
    }
    return SL_OK;
}

/* ---- TGA ---- */

static sl_status read_tga(const char *path, const unsigned char *b, size_t len, image *out)
{
    if (len < 18)
        return error_msg("cannot read '%s': truncated TGA header", path);
    int idlen = b[0], cmap_type = b[1], type = b[2];
    int cmap_len = b[5] | b[6] << 8, cmap_bits = b[7];
    int w = b[12] | b[13] << 8, h = b[14] | b[15] << 8;
    int bpp = b[16], desc = b[17];
    bool rle = type == 10 || type == 11;
    bool grey = type == 3 || type == 11;
    if (type == 1 || type == 9)
        return error_msg("cannot read '%s': colour-mapped TGA images are not supported", path);
    if (type != 2 && type != 3 && type != 10 && type != 11)
        return error_msg("cannot read '%s': not a supported TGA image (type %d)", path, type);
    if (grey ? bpp != 8 : (bpp != 24 && bpp != 32))
        return error_msg("cannot read '%s': unsupported TGA pixel depth %d for %s images", path,
                         bpp, grey ? "greyscale" : "truecolour");
    if (w <= 0 || h <= 0)
        return error_msg("cannot read '%s': empty TGA image %dx%d", path, w, h);
    size_t pos = 18 + (size_t)idlen;
    if (cmap_type == 1)
        pos += (size_t)cmap_len * (size_t)((cmap_bits + 7) / 8);
    if (pos > len)
        return error_msg("cannot read '%s': truncated TGA header", path);
    int bytes = bpp / 8, nc = grey ? 1 : bytes == 4 ? 4 : 3;
    size_t npix = (size_t)w * (size_t)h;
    /* Refuse data too short to hold the image before allocating for it (a
     * corrupt size must not cost gigabytes): RLE packets hold at most 128
     * pixels each. */
    size_t least = rle ? (npix + 127) / 128 * (size_t)(1 + bytes) : npix * (size_t)bytes;
    if (len - pos < least)
        return error_msg("cannot read '%s': truncated TGA data", path);
    if (alloc_pixels(path, w, h, nc, out) != SL_OK)
        return SL_ERROR;
    bool top = (desc & 0x20) != 0, right = (desc & 0x10) != 0;
    size_t i = 0;
    while (i < npix) {
        size_t run = 1;
        bool repeat = false;
        if (rle) {
            if (pos >= len)
                break;
            unsigned char hdr = b[pos++];
            run = (size_t)(hdr & 0x7f) + 1;
            repeat = (hdr & 0x80) != 0;
            if (run > npix - i)
                run = npix - i; /* a packet running past the end: keep what fits */
        } else {
            run = npix;
        }
        size_t need = repeat ? (size_t)bytes : run * (size_t)bytes;
        if (len - pos < need)
            break;
        for (size_t k = 0; k < run; k++, i++) {
            const unsigned char *px = b + pos + (repeat ? 0 : k * (size_t)bytes);
            size_t x = i % (size_t)w, y = i / (size_t)w;
            if (!top)
                y = (size_t)h - 1 - y;
            if (right)
                x = (size_t)w - 1 - x;
            float *dst = out->data + (y * (size_t)w + x) * (size_t)nc;
            if (grey) {
                dst[0] = px[0] / 255.0f;
            } else { /* stored B, G, R (, A) */
                dst[0] = px[2] / 255.0f;
                dst[1] = px[1] / 255.0f;
                dst[2] = px[0] / 255.0f;
                if (nc == 4)
                    dst[3] = px[3] / 255.0f;
            }
        }
        pos += need;
    }
    if (i < npix) {
        image_free(out);
        return error_msg("cannot read '%s': truncated TGA data (%zu of %zu pixels)", path, i, npix);
    }
    return SL_OK;
}

/* ---- EXR and PNG through their modules ---- */

static sl_status read_exr(const char *path, const unsigned char *data, size_t len, image *out)
{
    exr_image ei;
    if (exr_decode(path, data, len, &ei) != SL_OK)
        return SL_ERROR;
    const float *ch[4] = {exr_image_channel(&ei, "R"), exr_image_channel(&ei, "G"),
                          exr_image_channel(&ei, "B"), exr_image_channel(&ei, "A")};
    int nc;
    if (ch[0] && ch[1] && ch[2]) {
        nc = ch[3] ? 4 : 3;
    } else if (exr_image_channel(&ei, "Y")) {
        ch[0] = exr_image_channel(&ei, "Y");
        nc = 1;
    } else if (ei.nchannels == 1) {
        ch[0] = ei.data[0];
        nc = 1;
    } else {
        exr_image_free(&ei);
        return error_msg("cannot read '%s': no R, G, B or Y channels in the EXR image", path);
    }
    sl_status st = alloc_pixels(path, ei.width, ei.height, nc, out);
    if (st == SL_OK) {
        size_t n = (size_t)ei.width * (size_t)ei.height;
        for (size_t i = 0; i < n; i++)
            for (int c = 0; c < nc; c++)
                out->data[i * (size_t)nc + (size_t)c] = ch[c][i];
    }
    exr_image_free(&ei);
    return st;
}

static bool has_ext(const char *path, const char *ext)
{
    size_t n = strlen(path), e = strlen(ext);
    return n >= e && strcasecmp(path + n - e, ext) == 0;
}

sl_status image_read(const char *path, image *out)
{
    memset(out, 0, sizeof *out);
    if (!path || !*path)
        return error_msg("cannot read an image: no file name");
    unsigned char *buf;
    size_t len;
    if (fileio_read(path, IMAGE_MAX_FILE, &buf, &len) != SL_OK)
        return SL_ERROR;
    sl_status st;
    static const unsigned char png_sig[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
    if (len >= 8 && memcmp(buf, png_sig, 8) == 0) {
        int w, h, c;
        float *px;
        st = pngio_decode(path, buf, len, &w, &h, &c, &px);
        if (st == SL_OK)
            *out = (image){w, h, c, px};
    } else if (len >= 4 && buf[0] == 0x76 && buf[1] == 0x2f && buf[2] == 0x31 && buf[3] == 0x01) {
        st = read_exr(path, buf, len, out);
    } else if ((len >= 3 && buf[0] == 'P' && (buf[1] == 'F' || buf[1] == 'f') &&
                pfm_space(buf[2])) ||
               has_ext(path, ".tga")) {
        st = image_decode(path, buf, len, out);
    } else if (has_ext(path, ".png") || has_ext(path, ".exr") || has_ext(path, ".pfm")) {
        st = error_msg("cannot read '%s': not a valid %s file", path, strrchr(path, '.') + 1);
    } else {
        st = error_msg("cannot read '%s': unknown image format (PNG, EXR, PFM and TGA are read)",
                       path);
    }
    free(buf);
    return st;
}

sl_status image_decode(const char *name, const unsigned char *data, size_t len, image *out)
{
    memset(out, 0, sizeof *out);
    if (!name)
        name = "(memory)";
    sl_status st;
    if (data && len >= 3 && data[0] == 'P' && (data[1] == 'F' || data[1] == 'f') &&
        pfm_space(data[2]))
        st = read_pfm(name, data, len, out);
    else if (data && has_ext(name, ".tga"))
        st = read_tga(name, data, len, out);
    else
        st = error_msg("cannot read '%s': neither a PFM nor a TGA image", name);
    if (st != SL_OK)
        image_free(out);
    return st;
}

void image_free(image *img)
{
    if (!img)
        return;
    free(img->data);
    memset(img, 0, sizeof *img);
}

float image_srgb_to_linear(float v)
{
    if (v <= 0.04045f)
        return v * (1.0f / 12.92f);
    return powf((v + 0.055f) * (1.0f / 1.055f), 2.4f);
}

bool image_wrap_from_name(const char *name, image_wrap *out)
{
    if (!name)
        return false;
    if (strcmp(name, "repeat") == 0)
        *out = IMAGE_WRAP_REPEAT;
    else if (strcmp(name, "black") == 0)
        *out = IMAGE_WRAP_BLACK;
    else if (strcmp(name, "clamp") == 0)
        *out = IMAGE_WRAP_CLAMP;
    else
        return false;
    return true;
}

/* ---- MIP maps ---- */

/* Box weights of a 1D area-weighted downsample from n to m = ceil(n/2)
 * texels: output i covers source [i*n/m, (i+1)*n/m), at most 3 texels; the
 * weights of each output are normalised to sum 1. */
typedef struct box_tap {
    int first, count;
    float w[3];
} box_tap;

static void box_taps(int n, int m, box_tap *taps)
{
    double step = (double)n / m;
    for (int i = 0; i < m; i++) {
        double a = i * step, b = (i + 1) * step;
        int first = (int)floor(a);
        box_tap *t = &taps[i];
        t->first = first;
        t->count = 0;
        for (int j = first; j < n && j < first + 3 && j < b; j++) {
            double lo = fmax(a, j), hi = fmin(b, j + 1.0);
            if (hi > lo)
                t->w[t->count++] = (float)((hi - lo) / step);
            else if (t->count == 0)
                t->first++;
        }
    }
}

static sl_status downsample(const image_level *src, int nc, image_level *dst)
{
    int w = src->width > 1 ? (src->width + 1) / 2 : 1;
    int h = src->height > 1 ? (src->height + 1) / 2 : 1;
    box_tap *tx = malloc((size_t)w * sizeof *tx), *ty = malloc((size_t)h * sizeof *ty);
    dst->texels = calloc((size_t)w * (size_t)h * (size_t)nc, sizeof(float));
    if (!tx || !ty || !dst->texels) {
        free(tx);
        free(ty);
        free(dst->texels);
        dst->texels = NULL;
        return error_msg("out of memory building a MIP map");
    }
    dst->width = w;
    dst->height = h;
    box_taps(src->width, w, tx);
    box_taps(src->height, h, ty);
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++) {
            float *d = dst->texels + ((size_t)y * (size_t)w + (size_t)x) * (size_t)nc;
            for (int j = 0; j < ty[y].count; j++)
                for (int i = 0; i < tx[x].count; i++) {
                    float wt = ty[y].w[j] * tx[x].w[i];
                    const float *s = src->texels + ((size_t)(ty[y].first + j) * (size_t)src->width +
                                                    (size_t)(tx[x].first + i)) *
                                                       (size_t)nc;
                    for (int c = 0; c < nc; c++)
                        d[c] += wt * s[c];
                }
        }
    free(tx);
    free(ty);
    return SL_OK;
}

sl_status image_mip_build(const float *texels, int w, int h, int nchannels, image_wrap wrap,
                          image_mip *out)
{
    memset(out, 0, sizeof *out);
    if (!texels || w <= 0 || h <= 0 || (long long)w * h > IMAGE_MAX_PIXELS ||
        (nchannels != 1 && nchannels != 3))
        return error_msg("invalid MIP map image (%dx%d, %d channels)", w, h, nchannels);
    int n = 1;
    for (int r = w > h ? w : h; r > 1; r = (r + 1) / 2)
        n++;
    out->levels = calloc((size_t)n, sizeof *out->levels);
    if (!out->levels)
        return error_msg("out of memory building a MIP map");
    out->nchannels = nchannels;
    out->wrap = wrap;
    size_t bytes = (size_t)w * (size_t)h * (size_t)nchannels * sizeof(float);
    out->levels[0].texels = malloc(bytes);
    if (!out->levels[0].texels) {
        image_mip_free(out);
        return error_msg("out of memory building a MIP map");
    }
    memcpy(out->levels[0].texels, texels, bytes);
    out->levels[0].width = w;
    out->levels[0].height = h;
    out->nlevels = 1;
    for (int i = 1; i < n; i++) {
        if (downsample(&out->levels[i - 1], nchannels, &out->levels[i]) != SL_OK) {
            image_mip_free(out);
            return SL_ERROR;
        }
        out->nlevels++;
    }
    return SL_OK;
}

void image_mip_free(image_mip *m)
{
    if (!m)
        return;
    for (int i = 0; m->levels && i < m->nlevels; i++)
        free(m->levels[i].texels);
    free(m->levels);
    memset(m, 0, sizeof *m);
}

static int wrap_coord(int v, int n, image_wrap wrap, bool *outside)
{
    if (v >= 0 && v < n)
        return v;
    switch (wrap) {
    case IMAGE_WRAP_REPEAT: {
        int r = v % n;
        return r < 0 ? r + n : r;
    }
    case IMAGE_WRAP_CLAMP:
        return v < 0 ? 0 : n - 1;
    case IMAGE_WRAP_BLACK:
        break;
    }
    *outside = true;
    return 0;
}

vec3 image_mip_texel(const image_mip *m, int level, int s, int t)
{
    if (!m || m->nlevels <= 0)
        return v3s(0.0f);
    if (level < 0)
        level = 0;
    if (level >= m->nlevels)
        level = m->nlevels - 1;
    const image_level *l = &m->levels[level];
    bool outside = false;
    s = wrap_coord(s, l->width, m->wrap, &outside);
    t = wrap_coord(t, l->height, m->wrap, &outside);
    if (outside)
        return v3s(0.0f);
    const float *p = l->texels + ((size_t)t * (size_t)l->width + (size_t)s) * (size_t)m->nchannels;
    return m->nchannels == 1 ? v3s(p[0]) : v3(p[0], p[1], p[2]);
}

/* Integer floor that stays in range for any float (huge or NaN coordinates
 * must not overflow the conversion). */
static int floor_int(float v, float *frac)
{
    float f = floorf(v);
    if (!(f > -1e9f && f < 1e9f)) {
        *frac = 0.0f;
        return 0;
    }
    *frac = v - f;
    return (int)f;
}

vec3 image_mip_bilinear(const image_mip *m, int level, vec2 st)
{
    if (!m || m->nlevels <= 0)
        return v3s(0.0f);
    if (level < 0)
        level = 0;
    if (level >= m->nlevels)
        level = m->nlevels - 1;
    const image_level *l = &m->levels[level];
    float ds, dt;
    int s0 = floor_int(st.x * (float)l->width - 0.5f, &ds);
    int t0 = floor_int(st.y * (float)l->height - 0.5f, &dt);
    vec3 a = image_mip_texel(m, level, s0, t0), b = image_mip_texel(m, level, s0 + 1, t0);
    vec3 c = image_mip_texel(m, level, s0, t0 + 1), d = image_mip_texel(m, level, s0 + 1, t0 + 1);
    return v3_lerp(v3_lerp(a, b, ds), v3_lerp(c, d, ds), dt);
}

vec3 image_mip_lookup(const image_mip *m, vec2 st, float width)
{
    if (!m || m->nlevels <= 0)
        return v3s(0.0f);
    if (!(width >= 1e-8f)) /* also NaN */
        width = 1e-8f;
    float level = (float)(m->nlevels - 1) + log2f(width);
    if (level < 0.0f)
        return image_mip_bilinear(m, 0, st);
    if (level >= (float)(m->nlevels - 1))
        return image_mip_texel(m, m->nlevels - 1, 0, 0);
    int il = (int)floorf(level);
    float delta = level - (float)il;
    return v3_lerp(image_mip_bilinear(m, il, st), image_mip_bilinear(m, il + 1, st), delta);
}
