/* sampler: per-pixel sample values for the integrator.
 *
 * Every value is a pure function of (desc->seed, px, py, sample index,
 * dimension): no allocation, nothing shared between threads (the caches, of
 * the last pixel's hash, of Halton's digit counts for the last spp and of
 * its per-dimension set-up for the last pixel, are per thread and exact), so
 * a pixel renders identically whatever the tile
 * order or thread count. A `sampler` lives on the caller's stack for one
 * pixel sample.
 *
 * Kinds (all with per-pixel, per-dimension hash-derived randomisation):
 *   RANDOM      independent uniform values (PCG32).
 *   STRATIFIED  jittered strata, randomly permuted over the sample index:
 *               1D draws use spp strata, 2D draws xsamples x ysamples.
 *   HALTON      scrambled radical inverses, dimension d in the d-th prime
 *               base (2D draws use two consecutive bases): base 2 Owen-
 *               scrambled, bases below spp by a nested linear scramble of
 *               their digits, bases from spp up a randomly shifted rank-1
 *               lattice (one digit); past SAMPLER_HALTON_MAX_DIM a hashed
 *               uniform value.
 *   SOBOL       "padded" Owen-scrambled Sobol: each 2D draw is a shuffled,
 *               Owen-scrambled (0,2)-sequence (Sobol dimensions 0 and 1),
 *               each 1D draw a shuffled, scrambled van der Corput sequence.
 * Best with spp a power of two (sobol), a product of small powers of 2 and 3
 * (halton), or xsamples*ysamples (stratified). The stratification holds for
 * the first spp samples of a pixel (and, for sobol and stratified, for each
 * later block of spp). Sample indices >= spp are allowed (progressive
 * rendering); quality may degrade but values stay valid and deterministic. */
#ifndef SL_SAMPLER_H
#define SL_SAMPLER_H

#include <stdbool.h>
#include <stdint.h>

#include "base/rng.h"
#include "base/vecmath.h"

typedef enum sampler_kind {
    SAMPLER_RANDOM,
    SAMPLER_STRATIFIED,
    SAMPLER_HALTON,
    SAMPLER_SOBOL
} sampler_kind;

/* Halton dimensions with a prime base; the rest are hashed uniform values. */
#define SAMPLER_HALTON_MAX_DIM 128

typedef struct sampler_desc {
    sampler_kind kind;
    uint32_t spp;           /* samples per pixel; 0 is treated as 1 */
    int xsamples, ysamples; /* stratified only: 2D strata (values < 1 are treated as 1) */
    bool jitter;            /* stratified only: false puts samples at stratum centres */
    uint64_t seed;
} sampler_desc;

/* Sobol draws of up to SAMPLER_BATCH_MAX pixel samples (a run of samples
 * of one or several pixels), computed together with SIMD for the first
 * SAMPLER_BATCH_DIMS dimensions: a dimension's values are filled for the
 * four samples of a lane group when one of them first draws it, so
 * dimensions that paths never reach cost nothing, and read from the table by
 * the others. The values are those of unbatched samplers, bit for bit
 * (other kinds, and builds without SSE4.1, do not use the table:
 * sampler_batches). Lives on the caller's stack and must
 * outlive its samplers. */
#define SAMPLER_BATCH_MAX 16
#define SAMPLER_BATCH_DIMS 64

typedef struct sampler_batch {
    const sampler_desc *desc;
    uint32_t n;
    uint32_t mixed;                      /* the groups of four lanes with several pixels */
    uint16_t have_x[SAMPLER_BATCH_DIMS]; /* per dimension, the lanes whose x is filled */
    uint16_t have_y[SAMPLER_BATCH_DIMS]; /* ... and whose 2D y (x too) */
    _Alignas(16) uint32_t index_rev[SAMPLER_BATCH_MAX];
    uint64_t dim_key[SAMPLER_BATCH_MAX];
    int px[SAMPLER_BATCH_MAX], py[SAMPLER_BATCH_MAX];
    uint32_t index[SAMPLER_BATCH_MAX];
    _Alignas(16) float x[SAMPLER_BATCH_DIMS][SAMPLER_BATCH_MAX]; /* 1D values, 2D x */
    _Alignas(16) float y[SAMPLER_BATCH_DIMS][SAMPLER_BATCH_MAX]; /* 2D y */
} sampler_batch;

typedef struct sampler {
    const sampler_desc *desc;
    sampler_batch *batch; /* sobol only, NULL if unbatched */
    uint32_t batch_dims;  /* draws below this dimension come from batch */
    uint32_t lane;        /* the sample's lane in batch */
    uint32_t lane_bit;    /* 1 << lane */
    uint32_t group_mask;  /* the bits of lane's group of four, below batch->n */
    int px, py;
    uint32_t index;
    uint32_t index_rev;    /* index with its bits reversed (sobol, halton's base 2) */
    uint32_t dim;          /* the next dimension to draw */
    rng r;                 /* RANDOM only */
    uint64_t dim_key;      /* the pixel's hash plus an offset (the dimension seeds') */
    uint32_t lattice_from; /* halton: the dimensions from here on take one digit */
    uint32_t digit_bound;  /* halton: max(spp, index + 1), which sets the digit counts */
} sampler;

/* pbrt-v3's defaults for a kind: random 4 spp, stratified 4x4 jittered,
 * halton and sobol 16 spp; seed 0. */
sampler_desc sampler_desc_default(sampler_kind kind);

/* The kind's name as the EXR attributes and checkpoints write it ("sobol"
 * also stands for pbrt-v3's 02sequence and lowdiscrepancy). */
const char *sampler_kind_name(sampler_kind kind);

/* Sets the samples per pixel (e.g. a command-line override; 0 becomes 1).
 * For stratified, also sets xsamples x ysamples = spp, choosing the most
 * square factorisation (xsamples >= ysamples; a prime spp gives spp x 1). */
void sampler_desc_set_spp(sampler_desc *d, uint32_t spp);

/* Starts sample `index` of pixel (px, py), resetting the dimension to 0.
 * desc must outlive the sampler and must not change while it is in use. */
void sampler_start(sampler *s, const sampler_desc *desc, int px, int py, uint32_t index);

/* Whether samplers of desc draw from a batch (sobol); the others gain
 * nothing from one but can still be started from it. */
bool sampler_batches(const sampler_desc *desc);

/* An empty batch for samplers of desc. */
void sampler_batch_init(sampler_batch *b, const sampler_desc *desc);

/* Adds sample `index` of pixel (px, py) to b (b->n < SAMPLER_BATCH_MAX) and
 * returns its lane. Add all of a batch's samples before starting any. */
uint32_t sampler_batch_add(sampler_batch *b, int px, int py, uint32_t index);

/* sampler_start for the sample of lane `lane` of b, drawing from b. */
void sampler_start_batched(sampler *s, sampler_batch *b, uint32_t lane);

/* The next 1D value, in [0, 1); consumes one dimension. */
float sampler_1d(sampler *s);

/* The next 2D value, in [0, 1)^2; consumes two dimensions. */
vec2 sampler_2d(sampler *s);

#endif
