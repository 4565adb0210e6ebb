/* image: texture images read from PNG, OpenEXR, PFM and TGA files, and the
 * MIP-map pyramids that image textures filter them with (pbrt-v3's MIPMap
 * with trilinear lookups).
 *
 * Values are returned as stored: 8-bit formats divided by 255 (no sRGB
 * decoding: the imagemap texture decides about gamma), float formats as they
 * are. Row 0 is the top of the image in every format. */
#ifndef SL_IMAGE_H
#define SL_IMAGE_H

#include <stdbool.h>
#include <stddef.h>

#include "base/error.h"
#include "base/vecmath.h"

/* Images over this many pixels are refused (as pngio does). */
#define IMAGE_MAX_PIXELS (1 << 27)

typedef struct image {
    int width, height;
    int nchannels; /* 1 grey, 2 grey+alpha, 3 RGB, 4 RGBA */
    float *data;   /* interleaved, width*height*nchannels, row 0 at the top */
} image;

/* Reads an image, choosing the reader by the file's signature (PNG, OpenEXR,
 * PFM "PF"/"Pf") or else by the extension ".tga" (TGA has no signature):
 *   PNG: any PNG through pngio_read (values / max code).
 *   EXR: part 0 through exr_read; channels R, G, B (and A when present), else
 *        Y, else the only channel.
 *   PFM: "PF" colour or "Pf" grey; the sign of the scale line gives the byte
 *        order (negative: little endian) and, as pbrt-v3 does, values are
 *        multiplied by |scale|; rows are stored bottom to top and flipped.
 *   TGA: types 2, 3, 10, 11 (uncompressed and RLE truecolour 24/32-bit, 8-bit
 *        greyscale); the origin bits of the descriptor are honoured.
 * Errors (missing file, unknown format, truncated or corrupt data) are
 * reported once naming the path; *out is then empty (safe to free). */
sl_status image_read(const char *path, image *out);

/* The PFM and TGA readers on bytes in memory: PFM by its signature, TGA when
 * `name` ends in ".tga"; `name` is used in messages. Same results and
 * errors as image_read on a file holding the bytes. */
sl_status image_decode(const char *name, const unsigned char *data, size_t len, image *out);

/* Frees the pixels and zeroes *img; NULL and zeroed images are fine. */
void image_free(image *img);

/* Linear value of an sRGB-encoded value (the exact piecewise curve;
 * pbrt-v3's InverseGammaCorrect). */
float image_srgb_to_linear(float v);

typedef enum image_wrap { IMAGE_WRAP_REPEAT, IMAGE_WRAP_BLACK, IMAGE_WRAP_CLAMP } image_wrap;

/* Parses "repeat", "black", "clamp"; false for anything else. */
bool image_wrap_from_name(const char *name, image_wrap *out);

typedef struct image_level {
    int width, height;
    float *texels; /* interleaved, nchannels per texel, row 0 at the top */
} image_level;

/* A MIP-map pyramid: level 0 is the image; each next level has
 * ceil(w/2) x ceil(h/2) texels (at least 1), each the area-weighted box
 * average of the part of the finer level it covers (exactly the 2x2 average
 * for even sizes; for odd sizes the footprint is w/ceil(w/2) texels wide with
 * fractional edge weights), so every level has the image's mean and the
 * pyramid has 1 + ceil(log2(max(w, h))) levels, as many as pbrt-v3's after
 * its rounding up to a power of two (this module does not resample level 0). */
typedef struct image_mip {
    int nlevels;
    int nchannels; /* 1 or 3 */
    image_wrap wrap;
    image_level *levels;
} image_mip;

/* Builds the pyramid of a w x h image with nchannels (1 or 3) interleaved
 * floats per texel (copied). Reports an error only when out of memory or for
 * bad sizes; *out is then empty. */
sl_status image_mip_build(const float *texels, int w, int h, int nchannels, image_wrap wrap,
                          image_mip *out);
void image_mip_free(image_mip *m);

/* Texel (s, t) of a level under the wrap mode (black outside for
 * IMAGE_WRAP_BLACK); one-channel pyramids give the value in all three. */
vec3 image_mip_texel(const image_mip *m, int level, int s, int t);

/* Bilinear interpolation of a level at st in [0,1]^2 (texel centres at
 * (i + 0.5) / width: pbrt-v3's MIPMap::triangle). */
vec3 image_mip_bilinear(const image_mip *m, int level, vec2 st);

/* pbrt-v3's MIPMap::Lookup(st, width): level = nlevels - 1 + log2(max(width,
 * 1e-8)); below 0 the bilinear lookup of level 0; at or above nlevels - 1 the
 * single coarsest texel; else the lerp of the bilinear lookups of the two
 * levels around it. `width` is the filter width in st units (1 = the whole
 * image). Thread-safe (reads only). */
vec3 image_mip_lookup(const image_mip *m, vec2 st, float width);

#endif
