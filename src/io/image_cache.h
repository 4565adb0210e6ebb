/* image_cache: image files read once and shared as MIP pyramids.
 *
 * Textures name image files by path; the same file with the same settings is
 * read and filtered once per process and reference-counted, so scene records
 * can hold a plain pointer and any number of scenes can share it. Thread
 * safe. */
#ifndef SL_IMAGE_CACHE_H
#define SL_IMAGE_CACHE_H

#include <stdbool.h>

#include "io/image.h"

/* The cached pyramid of `path` for these settings (texels as RGB, or pbrt-v3's
 * luminance for float textures; sRGB decoded when gamma), reading the file on
 * a miss; each call takes a reference. NULL after reporting an error. */
const image_mip *image_cache_get(const char *path, bool is_float, bool gamma, image_wrap wrap);
/* Drops one reference; the pyramid is freed with its last one. NULL is fine. */
void image_cache_release(const image_mip *mip);

/* Number of image files read since the start (cache misses), and number of
 * images in the cache now. For tests. */
int image_cache_reads(void);
int image_cache_size(void);

#endif
