/* pngio: PNG previews and PNG texture reading (libpng). */
#ifndef SL_PNGIO_H
#define SL_PNGIO_H

#include <stddef.h>

#include "base/error.h"

/* Writes an 8-bit sRGB PNG preview of linear RGB (interleaved, width*height*3
 * floats, row 0 at the top): each value is scaled by 2^exposure, clamped to
 * [0, 1], encoded with the exact piecewise sRGB curve and rounded to nearest.
 * Non-finite inputs (NaN, +-inf) are written as 0. The file is tagged sRGB,
 * written to "<path>.tmp.<pid>" and renamed over path only on success. */
sl_status pngio_write_preview(const char *path, int width, int height, const float *rgb,
                              float exposure);

/* The bytes pngio_write_preview writes for n values of rgb (a writer that
 * streams its image encodes it a band at a time). */
void pngio_preview_bytes(const float *rgb, size_t n, float exposure, unsigned char *out);

/* Writes 8-bit RGB bytes (width*height*3, row 0 at the top) unchanged, tagged
 * sRGB, with the same temporary-file-and-rename safety. */
sl_status pngio_write_rgb8(const char *path, int width, int height, const unsigned char *rgb);

/* Reads any PNG (palette, grey, grey+alpha, RGB, RGBA; 1 to 16 bits;
 * interlaced or not) as the stored values divided by the maximum code, in
 * [0, 1], without gamma decoding. *nchannels is 1 (grey), 2 (grey+alpha), 3
 * (RGB) or 4 (RGBA); palette images give 3, or 4 when they carry
 * transparency (tRNS); tRNS of grey/RGB images is ignored. *out holds
 * width*height*nchannels interleaved floats, row 0 at the top; the caller
 * frees it with free(). Images over 2^27 pixels are refused. On error the
 * outputs are 0/NULL. */
sl_status pngio_read(const char *path, int *width, int *height, int *nchannels, float **out);
/* The largest PNG file read (a regular file), in bytes. */
#define PNGIO_MAX_FILE ((size_t)1 << 31)
/* pngio_read of a file's bytes already in memory; `path` is for messages. */
sl_status pngio_decode(const char *path, const unsigned char *data, size_t size, int *width,
                       int *height, int *nchannels, float **out);

#endif
