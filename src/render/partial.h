/* partial: the partial EXR of a render-farm part (render --part I/N,
 * --sample-range A:B), read back by `shadowlayers merge`.
 *
 * A partial EXR holds the film's raw sums, not ratios, so that merging adds
 * exactly what one render would have summed: per layer l the weighted RGB
 * sums (channels farm.sum.<l>.R/G/B), the weight sums (farm.weight), each
 * pixel's sample count (farm.samples, exact as float below 2^24) and whether
 * the part holds the pixel (farm.held, 0 or 1). The main layer's ratio (R, G,
 * B) is there too, for viewers. Header attributes: every attribute the full
 * render would write, plus shadowlayers.farm.* (format, fingerprint, part,
 * samples, patternSpp, interrupted, adaptive, layers, and the full render's
 * attributes with exact values in farm.attrs).
 *
 * Light tracing (bdpt) splats on any pixel of the frame, so a part of a bdpt
 * render carries the splat sums of the whole frame: the attributes
 * shadowlayers.farm.splatPaths (the light paths traced, decimal) and
 * .splatsDropped, and per layer l that keeps splat sums (those light tracing
 * can reach) and channel c the film's int64 fixed-point sum v split into
 * three pieces that float holds exactly, v = hi 2^44 + mid 2^22 + lo with
 * lo, mid in [0, 2^22): channels farm.splat.<l>.lo.<c>, .mid.<c> and
 * .hi.<c>. A layer without them has no splats. */
#ifndef SL_PARTIAL_H
#define SL_PARTIAL_H

#include <stdint.h>

#include "io/exr.h"
#include "trace/film.h"

typedef struct partial_info {
    int part, nparts;                  /* 0 0: the whole frame */
    uint32_t sample_begin, sample_end; /* 0 0: all samples */
    uint32_t pattern_spp;              /* the sampler's samples per pixel */
    uint64_t fingerprint;              /* scene and settings, without part and range */
    bool interrupted, adaptive;
} partial_info;

/* Writes f's sums (and counts) as a partial EXR at path (temp file + rename);
 * held[i] says whether pixel i belongs to the part; attrs are the attributes
 * of the full render's EXR, main_rgb the main layer's resolved pixels. */
sl_status partial_write(const char *path, const film *f, const uint32_t *counts,
                        const uint8_t *held, const float *main_rgb, const exr_attr *attrs,
                        int nattrs, const partial_info *info);

/* A partial EXR opened for streaming: its header, which pixels it holds,
 * and the file, read a band of rows at a time by partial_rows. */
typedef struct partial {
    partial_info info;
    int width, height, nlayers;
    char **names;    /* layer names, as the film had them */
    exr_attr *attrs; /* the full render's attributes, exact */
    int nattrs;
    uint8_t *held; /* a bit per pixel: the part holds it (farm.held > 0) */
    /* Light-tracing splats (bdpt): false when the part has none. */
    bool splat;
    unsigned long long splat_paths, splats_dropped;
    /* partial_rows' planes: 0 the weight sum, 1 + 3 l + c layer l's channel
     * c, and for a layer l with splats (splat_plane[l] >= 0) channel c's
     * pieces lo, mid, hi at splat_plane[l] + 3 c + 0, 1, 2. */
    int nplanes;
    int *sel;                /* per plane its channel in the file */
    int *splat_plane;        /* per layer, or -1: no splats */
    int held_ch, samples_ch; /* farm.held and farm.samples in the file */
    exr_reader *reader;
} partial;

static inline bool partial_has_splats(const partial *p, int l)
{
    return p->splat && p->splat_plane[l] >= 0;
}

static inline bool partial_holds(const partial *p, size_t i)
{
    return (p->held[i >> 3] >> (i & 7)) & 1;
}

/* The int64 splat sum from its three float pieces (checked whole numbers in
 * their ranges by partial_open and partial_rows). */
static inline int64_t partial_splat(float lo, float mid, float hi)
{
    uint64_t a = (uint64_t)(int64_t)lo, b = (uint64_t)(int64_t)mid, c = (uint64_t)(int64_t)hi;
    return (int64_t)(a + (b << 22) + (c << 44));
}

/* Opens a partial EXR and reads its header; a file that is not one is
 * refused with its name. Close *out also on error. */
sl_status partial_open(const char *path, partial *out);
/* The pass over an opened part's rows: which pixels it holds (p->held), its
 * splat values checked, and the sample counts of the pixels it holds added
 * to counts (width x height; NULL: not wanted). */
sl_status partial_scan(partial *p, const char *path, uint32_t *counts);
/* Rows [y0, y0 + nrows) of every plane into buf: plane k's nrows x width
 * floats at buf + k nrows width, row y0 first. */
sl_status partial_rows(partial *p, const char *path, int y0, int nrows, float *buf);
/* Frees everything and closes the file; a zeroed partial is fine. */
void partial_close(partial *p);

#endif
