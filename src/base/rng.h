/* rng: the PCG32 generator (O'Neill 2014, "PCG: a family of simple fast
 * space-efficient statistically good algorithms for random number
 * generation") and 64-bit hashing, all inline.
 *
 * An rng is a plain value (16 bytes) owned by its user: no global state, so
 * threads never share one unless they choose to. */
#ifndef SL_RNG_H
#define SL_RNG_H

#include <stdint.h>

typedef struct rng {
    uint64_t state, inc;
} rng;

#define SL_RNG_MULT 6364136223846793005ull

/* The largest float below 1 (0x1.fffffep-1f). */
#define SL_ONE_MINUS_EPSILON 0.99999994f

/* Advances the LCG and returns the permuted output of the old state
 * (XSH-RR: xorshift high bits, then a data-dependent rotation). */
static inline uint32_t rng_u32(rng *r)
{
    uint64_t old = r->state;
    r->state = old * SL_RNG_MULT + r->inc;
    uint32_t xorshifted = (uint32_t)(((old >> 18) ^ old) >> 27);
    uint32_t rot = (uint32_t)(old >> 59);
    return (xorshifted >> rot) | (xorshifted << ((32u - rot) & 31u));
}

/* Seeds r. Different `seq` give independent streams (the LCG increment is
 * 2*seq+1); `seed` picks the starting point inside the stream. Matches the
 * reference pcg32_srandom_r(r, seed, seq). */
static inline void rng_seed(rng *r, uint64_t seq, uint64_t seed)
{
    r->state = 0u;
    r->inc = (seq << 1u) | 1u;
    (void)rng_u32(r);
    r->state += seed;
    (void)rng_u32(r);
}

/* Uniform in [0, 1): the top 24 bits scaled by 2^-24, so 1.0f is impossible
 * and every value is exactly representable. */
static inline float rng_float(rng *r)
{
    return (float)(rng_u32(r) >> 8) * 0x1p-24f;
}

/* A bijective 64-bit mixer: the splitmix64 step (golden-ratio increment, so
 * that 0 does not map to 0) and its finaliser (Stafford's "Mix13"). */
static inline uint64_t rng_hash64(uint64_t x)
{
    x += 0x9e3779b97f4a7c15ull;
    x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
    x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
    return x ^ (x >> 31);
}

/* Hash of an ordered 4-tuple; each argument goes through a full mixing
 * round, so (a, b, c, d) and (b, a, c, d) hash differently. */
static inline uint64_t rng_hash4(uint64_t a, uint64_t b, uint64_t c, uint64_t d)
{
    uint64_t h = rng_hash64(a);
    h = rng_hash64(h ^ b);
    h = rng_hash64(h ^ c);
    return rng_hash64(h ^ d);
}

/* A uniform float in [0, 1) from the top 24 bits of a hash value. */
static inline float rng_hash_to_float(uint64_t h)
{
    return (float)(h >> 40) * 0x1p-24f;
}

#endif
