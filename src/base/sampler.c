/* sampler: random, stratified, Halton and padded Sobol samplers computed on
 * the fly from hashes (see sampler.h). */
#include "base/sampler.h"

#include <math.h>
#include <string.h>
#if defined(__SSE4_1__)
#include <smmintrin.h>
#elif defined(__SSSE3__)
#include <tmmintrin.h>
#endif

#define GOLDEN64 0x9e3779b97f4a7c15ull

/* Bases for the Halton dimensions (the first SAMPLER_HALTON_MAX_DIM primes),
 * each with M = ceil(2^64 / base): for 32-bit n, n / base is the high half of
 * M n and n % base the high half of (M n mod 2^64) base (Lemire, Kaser and
 * Kurz 2019, "Faster remainder by direct computation"), so the digit loop
 * needs no division instruction. */
typedef struct halton_base {
    uint32_t base;
    uint64_t magic;
    double inv; /* 1 / base */
} halton_base;

#define H(p)                                                                                       \
    {                                                                                              \
        p, UINT64_MAX / p + 1u, 1.0 / p                                                            \
    }
static const halton_base halton_bases[SAMPLER_HALTON_MAX_DIM] = {
    H(2),   H(3),   H(5),   H(7),   H(11),  H(13),  H(17),  H(19),  H(23),  H(29),  H(31),  H(37),
    H(41),  H(43),  H(47),  H(53),  H(59),  H(61),  H(67),  H(71),  H(73),  H(79),  H(83),  H(89),
    H(97),  H(101), H(103), H(107), H(109), H(113), H(127), H(131), H(137), H(139), H(149), H(151),
    H(157), H(163), H(167), H(173), H(179), H(181), H(191), H(193), H(197), H(199), H(211), H(223),
    H(227), H(229), H(233), H(239), H(241), H(251), H(257), H(263), H(269), H(271), H(277), H(281),
    H(283), H(293), H(307), H(311), H(313), H(317), H(331), H(337), H(347), H(349), H(353), H(359),
    H(367), H(373), H(379), H(383), H(389), H(397), H(401), H(409), H(419), H(421), H(431), H(433),
    H(439), H(443), H(449), H(457), H(461), H(463), H(467), H(479), H(487), H(491), H(499), H(503),
    H(509), H(521), H(523), H(541), H(547), H(557), H(563), H(569), H(571), H(577), H(587), H(593),
    H(599), H(601), H(607), H(613), H(617), H(619), H(631), H(641), H(643), H(647), H(653), H(659),
    H(661), H(673), H(677), H(683), H(691), H(701), H(709), H(719),
};
#undef H

const char *sampler_kind_name(sampler_kind kind)
{
    switch (kind) {
    case SAMPLER_RANDOM:
        return "random";
    case SAMPLER_STRATIFIED:
        return "stratified";
    case SAMPLER_HALTON:
        return "halton";
    case SAMPLER_SOBOL:
        return "sobol";
    }
    return "?";
}

sampler_desc sampler_desc_default(sampler_kind kind)
{
    sampler_desc d = {.kind = kind, .spp = 16, .xsamples = 4, .ysamples = 4, .jitter = true};
    if (kind == SAMPLER_RANDOM)
        d.spp = 4;
    return d;
}

void sampler_desc_set_spp(sampler_desc *d, uint32_t spp)
{
    if (spp == 0)
        spp = 1;
    d->spp = spp;
    if (d->kind != SAMPLER_STRATIFIED)
        return;
    /* The largest divisor not above sqrt(spp) gives the most square grid. */
    uint32_t y = 1;
    for (uint32_t k = 1; (uint64_t)k * k <= spp; k++)
        if (spp % k == 0)
            y = k;
    uint32_t x = spp / y;
    /* Keep the grid within int range; such counts are absurd anyway. */
    d->xsamples = x > 65535u ? 65535 : (int)x;
    d->ysamples = y > 65535u ? 65535 : (int)y;
}

static inline uint32_t reverse_bits32(uint32_t v)
{
    v = ((v >> 1) & 0x55555555u) | ((v & 0x55555555u) << 1);
    v = ((v >> 2) & 0x33333333u) | ((v & 0x33333333u) << 2);
    v = ((v >> 4) & 0x0f0f0f0fu) | ((v & 0x0f0f0f0fu) << 4);
    v = ((v >> 8) & 0x00ff00ffu) | ((v & 0x00ff00ffu) << 8);
    return (v >> 16) | (v << 16);
}

static inline float u32_to_unit(uint32_t v)
{
    return (float)(v >> 8) * 0x1p-24f;
}

#if defined(__SSSE3__)
/* Each byte's bits reversed, by two nibble lookups. */
static inline __m128i reverse_bits_in_bytes(__m128i v)
{
    const __m128i nibble = _mm_set1_epi8(0x0f);
    const __m128i rev_lo =
        _mm_setr_epi8(0x00, (char)0x80, 0x40, (char)0xc0, 0x20, (char)0xa0, 0x60, (char)0xe0, 0x10,
                      (char)0x90, 0x50, (char)0xd0, 0x30, (char)0xb0, 0x70, (char)0xf0);
    const __m128i rev_hi = _mm_setr_epi8(0, 8, 4, 12, 2, 10, 6, 14, 1, 9, 5, 13, 3, 11, 7, 15);
    __m128i lo = _mm_shuffle_epi8(rev_lo, _mm_and_si128(v, nibble));
    __m128i hi = _mm_shuffle_epi8(rev_hi, _mm_and_si128(_mm_srli_epi16(v, 4), nibble));
    return _mm_or_si128(lo, hi);
}

/* Per 32-bit lane, the top 24 bits of the bit reversal, shifted down (the
 * bits u32_to_unit keeps). */
static inline __m128i reverse_bits_top24(__m128i v)
{
    const __m128i bytes = _mm_setr_epi8(2, 1, 0, -1, 6, 5, 4, -1, 10, 9, 8, -1, 14, 13, 12, -1);
    return _mm_shuffle_epi8(reverse_bits_in_bytes(v), bytes);
}
#endif

/* reverse_bits32 by byte shuffles where SSSE3 has them (fewer instructions
 * than the shift-and-mask steps). */
static inline uint32_t reverse_bits32_fast(uint32_t v)
{
#if defined(__SSSE3__)
    const __m128i bytes = _mm_setr_epi8(3, 2, 1, 0, 7, 6, 5, 4, 11, 10, 9, 8, 15, 14, 13, 12);
    __m128i r = _mm_shuffle_epi8(reverse_bits_in_bytes(_mm_cvtsi32_si128((int)v)), bytes);
    return (uint32_t)_mm_cvtsi128_si32(r);
#else
    return reverse_bits32(v);
#endif
}

/* u32_to_unit(reverse_bits32(x)). */
static inline float unit_reversed(uint32_t x)
{
#if defined(__SSSE3__)
    __m128i r = reverse_bits_top24(_mm_cvtsi32_si128((int)x));
    return _mm_cvtss_f32(_mm_cvtepi32_ps(r)) * 0x1p-24f;
#else
    return u32_to_unit(reverse_bits32(x));
#endif
}

/* (u32_to_unit(reverse_bits32(x)), the same of y), both reversals at once
 * where SSSE3 has a byte shuffle. */
static inline vec2 unit2_reversed(uint32_t x, uint32_t y)
{
#if defined(__SSSE3__)
    __m128i v = _mm_unpacklo_epi32(_mm_cvtsi32_si128((int)x), _mm_cvtsi32_si128((int)y));
    __m128 f = _mm_mul_ps(_mm_cvtepi32_ps(reverse_bits_top24(v)), _mm_set1_ps(0x1p-24f));
    vec2 r;
    _mm_storel_pi((__m64 *)&r, f);
    return r;
#else
    return v2(u32_to_unit(reverse_bits32(x)), u32_to_unit(reverse_bits32(y)));
#endif
}

/* The pixel hash of the last pixel started on this thread. A pixel's samples
 * of a pass are started one after another, and the hash is a function of
 * (seed, px, py) alone, so reusing it changes no value. */
typedef struct pixel_memo {
    bool valid;
    int px, py;
    uint64_t seed, hash;
} pixel_memo;

static _Thread_local pixel_memo last_pixel;

/* The high 64 bits of a b. */
static inline uint64_t mulhi64_full(uint64_t a, uint64_t b)
{
    return (uint64_t)(((unsigned __int128)a * b) >> 64);
}

/* The digit count of a Halton dimension: base^K is the least power of the
 * base that is >= bound = max(spp, index + 1) (so >= spp and > index);
 * prev = base^(K-1) and w <= 2^64 / base^K (products by floor(2^64 / base)
 * round down), the scale of the digits. */
typedef struct halton_digits_layout {
    uint64_t bk, prev, w;
    uint32_t n;
} halton_digits_layout;

static halton_digits_layout halton_layout_of(const halton_base *hb, uint32_t bound)
{
    halton_digits_layout l = {hb->base, 1u, hb->magic - 1u, 1u};
    while (l.bk < bound) {
        l.prev = l.bk;
        l.bk *= hb->base;
        l.w = mulhi64_full(l.w, hb->magic - 1u);
        l.n++;
    }
    return l;
}

/* The layouts of the dimensions below `from` (the first whose base is >=
 * bound, where one digit suffices) for one bound, kept per thread: every
 * sample index below spp has bound spp, so a render builds this once per
 * thread. A sampler uses it only if its bound is the one kept (an exact
 * cache: the layout is a function of the bound). */
static _Thread_local struct {
    uint32_t bound, from;
    halton_digits_layout d[SAMPLER_HALTON_MAX_DIM];
} digits_memo;

static void halton_prepare(sampler *s, uint32_t spp, uint32_t index)
{
    /* index + 1 clamped: 2^32 - 1 is no prime power, so base^K >= it
     * exceeds every index */
    uint32_t bound = spp > index ? spp : index + (index < UINT32_MAX);
    s->digit_bound = bound;
    if (digits_memo.bound == bound) {
        s->lattice_from = digits_memo.from;
        return;
    }
    uint32_t d = 1;
    while (d < SAMPLER_HALTON_MAX_DIM && halton_bases[d].base < bound)
        d++;
    s->lattice_from = d;
    /* Rebuilt only for bound = spp: beyond spp every index has its own. */
    if (bound != spp)
        return;
    for (uint32_t k = 1; k < d; k++)
        digits_memo.d[k] = halton_layout_of(&halton_bases[k], bound);
    digits_memo.bound = bound;
    digits_memo.from = d;
}

static inline const pixel_memo *pixel_hash(const sampler_desc *desc, int px, int py)
{
    pixel_memo *m = &last_pixel;
    if (!m->valid || m->px != px || m->py != py || m->seed != desc->seed)
        *m = (pixel_memo){true, px, py, desc->seed,
                          rng_hash4(desc->seed, (uint32_t)px, (uint32_t)py, 0x736c706978ull)};
    return m;
}

void sampler_start(sampler *s, const sampler_desc *desc, int px, int py, uint32_t index)
{
    s->desc = desc;
    s->batch = NULL;
    s->batch_dims = s->lane_bit = s->lane = s->group_mask = 0;
    s->px = px;
    s->py = py;
    s->index = index;
    s->index_rev = reverse_bits32_fast(index);
    s->dim = 0;
    const pixel_memo *m = pixel_hash(desc, px, py);
    s->dim_key = m->hash + 2u * GOLDEN64;
    s->lattice_from = s->digit_bound = 0;
    if (desc->kind == SAMPLER_HALTON)
        halton_prepare(s, desc->spp, index);
    if (desc->kind == SAMPLER_RANDOM) {
        uint64_t h = rng_hash64(m->hash ^ rng_hash64(index));
        rng_seed(&s->r, h, rng_hash64(h));
    } else {
        s->r = (rng){0, 1};
    }
}

/* The seed of dimension `dim` of this pixel (dimension-specific, so that
 * dimensions decorrelate). */
static inline uint64_t key_hash(uint64_t dim_key, uint32_t dim)
{
    /* rng_hash64(pixel hash + (dim + 1) GOLDEN64), from dim_key = pixel hash
     * + 2 GOLDEN64: the - GOLDEN64 cancels the one rng_hash64 adds, so this is
     * one multiply and one add. */
    return rng_hash64(dim_key + (uint64_t)dim * GOLDEN64 - GOLDEN64);
}

static inline uint64_t dim_hash(const sampler *s, uint32_t dim)
{
    return key_hash(s->dim_key, dim);
}

static inline float clamp_unit(float v)
{
    return v < SL_ONE_MINUS_EPSILON ? v : SL_ONE_MINUS_EPSILON;
}

/* (cell + u) / n for u in [0, 1) as a float inside cell: rounding to float
 * could otherwise land on the next cell's lower bound. */
static inline float cell_value(uint64_t cell, float u, uint64_t n)
{
    float v = (float)(((double)cell + (double)u) / (double)n);
    if ((double)v * (double)n >= (double)(cell + 1u))
        v = nextafterf(v, 0.0f);
    return clamp_unit(v);
}

/* A 32-bit integer finaliser (C. Wellons' "lowbias32" search). */
static inline uint32_t mix32(uint32_t x)
{
    x ^= x >> 16;
    x *= 0x21f0aaadu;
    x ^= x >> 15;
    x *= 0x735a2d97u;
    return x ^ (x >> 15);
}

/* Round keys: the high half of a 64-bit LCG stream started at the seed. */
static inline uint32_t next_key(uint64_t *k)
{
    *k = *k * SL_RNG_MULT + 1442695040888963407ull;
    return (uint32_t)(*k >> 32);
}

/* Element i of a pseudo-random permutation of [0, n) chosen by seed h,
 * computed without tables (the role of Kensler's permute() in "Correlated
 * multi-jittered sampling", 2013, with other bijections):
 * - n <= 8: 12 rounds of swap-or-not (Hoang, Morris, Rogaway 2012), which
 *   works on [0, n) directly; each round swaps x with K - x mod n when a
 *   hash of the pair says so, an involution, so the whole is a bijection.
 * - larger n: an 8-round unbalanced Feistel network on the smallest
 *   power-of-two domain holding n (each round adds a hash of one half to
 *   the other, a bijection), cycle-walked until the value falls below n.
 * Both measured close to uniform on pairs (and on whole permutations for
 * n <= 6) where simpler xor-multiply bijections are far from it. */
static uint32_t permute(uint32_t i, uint32_t n, uint64_t h)
{
    if (n <= 1)
        return 0;
    if (n <= 8) {
        uint64_t k = h;
        for (int r = 0; r < 12; r++) {
            uint32_t key = next_key(&k);
            uint32_t kk = (uint32_t)(((uint64_t)key * n) >> 32);
            uint32_t partner = kk >= i ? kk - i : kk + n - i;
            uint32_t m = partner > i ? partner : i;
            if (mix32(m ^ (uint32_t)k) & 1u)
                i = partner;
        }
        return i;
    }
    uint32_t bits = 32u - (uint32_t)__builtin_clz(n - 1u);
    uint32_t lo_bits = (bits + 1u) >> 1;
    uint32_t lo_mask = (1u << lo_bits) - 1u, hi_mask = (1u << (bits - lo_bits)) - 1u;
    do {
        uint32_t lo = i & lo_mask, hi = i >> lo_bits;
        uint64_t k = h;
        for (int r = 0; r < 8; r += 2) {
            lo = (lo + mix32(hi ^ next_key(&k))) & lo_mask;
            hi = (hi + mix32(lo ^ next_key(&k))) & hi_mask;
        }
        i = (hi << lo_bits) | lo;
    } while (i >= n);
    return i;
}

/* Seeded hash of a bit-reversed value in which every output bit k is input
 * bit k flipped by a function of the bits below k and the seed only (xor with
 * an even multiple, add, odd multiply). On the reversed digits of a binary
 * fraction this is a nested uniform (Owen) scramble: Laine and Karras 2011,
 * Burley 2020, with the constants of N. Vegdahl's improved variant. */
static inline uint32_t owen_hash(uint32_t x, uint32_t seed)
{
    x ^= x * 0x3d20adeau;
    x += seed;
    x *= (seed >> 16) | 1u;
    x ^= x * 0x05526c56u;
    x ^= x * 0x53a22864u;
    return x;
}

/* Sobol dimension 1 (primitive polynomial x + 1): the direction numbers
 * m_k = 2 m_{k-1} xor m_{k-1}, m_1 = 1, are the rows of Pascal's triangle
 * mod 2, so fraction bit p of the result is the xor of the index bits j with
 * C(j, p) odd, i.e. (Lucas) with p a bit-subset of j. That superset xor is
 * five masked shift-xor steps. Returned bit-reversed (bit p = fraction bit
 * p), the form owen_hash() takes. */
static inline uint32_t sobol_dim1_reversed(uint32_t i)
{
    i ^= (i >> 1) & 0x55555555u;
    i ^= (i >> 2) & 0x33333333u;
    i ^= (i >> 4) & 0x0f0f0f0fu;
    i ^= (i >> 8) & 0x00ff00ffu;
    return i ^ (i >> 16);
}

/* The high 64 bits of a b, as 32 bits (the callers' results fit). */
static inline uint32_t mulhi64(uint64_t a, uint64_t b)
{
    return (uint32_t)(((unsigned __int128)a * b) >> 64);
}

/* Halton dimensions above base 2 are scrambled radical inverses in two
 * forms, both computed in 64-bit fixed point without hashing per digit:
 * - a base below spp (or an index >= base) needs K >= 2 digits: a nested
 *   linear scramble of them (halton_digits), whose per-sample noise on the
 *   paper's scene matched Owen's per-node hashed permutations, while one
 *   random permutation per digit position measured 4% more median error
 *   (docs/NOTES.md, "Halton sampler");
 * - a base >= spp (index < base) needs one digit: a random affine map of it
 *   and a uniform tail, shared by the pixel's points, i.e. a shifted rank-1
 *   lattice (halton_lattice). An independent tail per point measured the
 *   same noise. */

/* a / base in 64-bit fixed point (mod 1), for a in [1, base) from bits
 * 16..47 of k (whose top bits give the shift). */
static inline uint64_t digit_step(uint64_t k, const halton_base *hb)
{
    uint32_t a = 1u + (uint32_t)((((k >> 16) & 0xffffffffu) * (hb->base - 1u)) >> 32);
    return hb->magic * a;
}

/* The top 24 bits of the 64-bit fraction v, which lies in cell r of
 * width 1/cells, as a float kept inside that cell: truncation can fall below
 * the cell's lower edge, and then one step up keeps it inside (a cell is
 * wider than 2^-24 when cells < 2^24; finer cells are below the float's
 * resolution). */
static inline float fixed_in_cell(uint64_t v, uint64_t r, uint64_t cells)
{
    uint32_t q = (uint32_t)(v >> 40);
    if (cells < (1u << 24))
        q += (uint64_t)q * cells < (r << 24);
    return (float)q * 0x1p-24f;
}

/* The scrambled radical inverse with K digits, base^K the least power of
 * the base that is >= spp and > i. The scramble is x = a i + c mod base^K
 * (a not a multiple of the base; a's higher digits and c uniform), whose
 * digit j depends on i's digits 0..j only (carries go up) and is a
 * bijection of digit j given those: a nested scramble of the radical
 * inverse's digits like Owen's, with affine permutations at the nodes
 * whose shifts depend on the digits above through a's higher digits and
 * the carries (a random linear scramble with a striped matrix; Owen 2003,
 * "Variance with alternative scramblings of digital nets", for their
 * variance). Digit j of x is digit j + 1 after the point. Below the K
 * digits each point gets the tail u + i s (u, s uniform), so two points'
 * tails differ by a uniform amount. */
/* A several-digit dimension's scramble for one pixel and digit bound: all
 * of halton_digits but the index's part (the dimension hash does not depend
 * on the index, so a pixel's samples share it). */
typedef struct halton_scramble {
    uint64_t a, c;  /* x = a i + c mod bk */
    uint64_t u, st; /* the tail's u and s */
    uint64_t bk, w; /* the layout's */
    uint32_t n;
} halton_scramble;

/* The per-dimension set-up of the last pixel and bound drawn on this thread
 * (exact: each entry is a function of (dim_key, bound, dim), filled on its
 * first draw): a one-digit dimension's hash and digit step, a several-digit
 * one's scramble (which of the two a dimension takes is fixed by the bound). */
static _Thread_local struct {
    uint64_t key;
    uint32_t bound;
    uint8_t have[SAMPLER_HALTON_MAX_DIM];
    uint64_t h[SAMPLER_HALTON_MAX_DIM], step[SAMPLER_HALTON_MAX_DIM];
    halton_scramble d[SAMPLER_HALTON_MAX_DIM];
} halton_memo;

static inline bool halton_memo_for(const sampler *s)
{
    return halton_memo.key == s->dim_key && halton_memo.bound == s->digit_bound;
}

/* Restarts the memo for s's pixel and bound if it holds others. */
static void halton_memo_sync(const sampler *s)
{
    if (halton_memo_for(s))
        return;
    halton_memo.key = s->dim_key;
    halton_memo.bound = s->digit_bound;
    memset(halton_memo.have, 0, sizeof halton_memo.have);
}

static void halton_scramble_of(const sampler *s, uint32_t dim, halton_scramble *e)
{
    const halton_base *hb = &halton_bases[dim];
    const uint32_t base = hb->base;
    const uint64_t h = dim_hash(s, dim);
    halton_digits_layout l = digits_memo.bound == s->digit_bound
                                 ? digits_memo.d[dim]
                                 : halton_layout_of(hb, s->digit_bound);
    uint64_t k1 = h * SL_RNG_MULT + 1442695040888963407ull;
    uint64_t k2 = k1 * SL_RNG_MULT + 1442695040888963407ull;
    uint64_t k3 = k2 * SL_RNG_MULT + 1442695040888963407ull;
    uint64_t a0 = 1u + ((((h >> 16) & 0xffffffffu) * (base - 1u)) >> 32);
    *e = (halton_scramble){.a = mulhi64_full(k1, l.prev) * base + a0,
                           .c = mulhi64_full(h, l.bk),
                           .u = k2,
                           .st = k3,
                           .bk = l.bk,
                           .w = l.w,
                           .n = l.n};
}

/* The memo's scramble for dim, filled. */
static const halton_scramble *halton_scramble_fill(const sampler *s, uint32_t dim)
{
    halton_memo_sync(s);
    halton_scramble_of(s, dim, &halton_memo.d[dim]);
    halton_memo.have[dim] = 1;
    return &halton_memo.d[dim];
}

/* The value from dim's scramble e for index i. */
static inline float halton_digits_of(const halton_scramble *e, uint32_t dim, uint32_t i)
{
    const uint32_t base = halton_bases[dim].base;
    const uint64_t magic = halton_bases[dim].magic;
    /* The digit loop divides exactly by multiplication for x < 2^64 / base:
     * true while base^K < 2^27 (x < base^2K); beyond, reduce first. */
    uint64_t x = e->a * i + e->c;
    if (e->bk >= (1u << 27))
        x = (uint64_t)(((unsigned __int128)e->a * i + e->c) % e->bk);
    uint64_t r = 0;
    uint32_t n = e->n;
    do {
        uint64_t q = mulhi64_full(magic, x);
        r = r * base + (x - q * base);
        x = q;
    } while (--n);
    /* The tail u + i s, in units of the last digit. */
    return fixed_in_cell(r * e->w + mulhi64_full(e->u + i * e->st, e->w), r, e->bk);
}

/* halton_digits on a memo miss: fills the entry first. */
__attribute__((noinline)) static float halton_digits_miss(const sampler *s, uint32_t dim)
{
    return halton_digits_of(halton_scramble_fill(s, dim), dim, s->index);
}

/* A several-digit dimension's value from the memo (a jump to the miss path
 * otherwise keeps this leaf code). */
static inline float halton_digits(const sampler *s, uint32_t dim)
{
    if (!halton_memo_for(s) || !halton_memo.have[dim])
        return halton_digits_miss(s, dim);
    return halton_digits_of(&halton_memo.d[dim], dim, s->index);
}

/* The one-digit case (base >= spp, i < base): frac(U + i a / base) for the
 * uniform U = h 2^-64, i.e. digit (a i + c) mod base (c = floor(U base))
 * and the tail frac(U base), the same for every i. In fixed point a / base
 * is a ceil(2^64 / base) mod 2^64, which errs by under base units of 2^-64,
 * so i a / base errs by under base^2: a point changes cell only if the tail
 * is that close to its cell's upper edge (probability under 2^-35). */
static inline float halton_lattice(uint32_t i, uint32_t base, uint64_t h, uint64_t step)
{
    uint64_t v = h + (uint64_t)i * step;
    uint32_t q = (uint32_t)(v >> 40);
    /* fixed_in_cell (base < 2^24). */
    uint32_t cell = mulhi64(v, base);
    q += (uint64_t)q * base < ((uint64_t)cell << 24);
    return (float)q * 0x1p-24f;
}

/* A one-digit dimension's value through the memo (filled if need be). */
static float halton_lattice_memo(const sampler *s, uint32_t dim)
{
    const halton_base *hb = &halton_bases[dim];
    if (!halton_memo_for(s) || !halton_memo.have[dim]) {
        halton_memo_sync(s);
        uint64_t h = dim_hash(s, dim);
        halton_memo.h[dim] = h;
        halton_memo.step[dim] = digit_step(h, hb);
        halton_memo.have[dim] = 1;
    }
    return halton_lattice(s->index, hb->base, halton_memo.h[dim], halton_memo.step[dim]);
}

/* Halton dimension dim: every case. */
static inline float halton_value(const sampler *s, uint32_t dim)
{
    if (dim - 1u < SAMPLER_HALTON_MAX_DIM - 1u)
        return dim < s->lattice_from ? halton_digits(s, dim) : halton_lattice_memo(s, dim);
    uint64_t h = dim_hash(s, dim);
    if (dim >= SAMPLER_HALTON_MAX_DIM)
        return rng_hash_to_float(rng_hash64(h ^ s->index));
    /* Base 2: the bit-reversal and a hash-based Owen scramble of it; the
     * scramble works on reversed bits, so the two reversals cancel. */
    return unit_reversed(owen_hash(s->index, (uint32_t)h));
}

/* halton_value out of line, for the draws that are not one digit (so that
 * sampler_1d stays leaf code and reaches this by a jump). */
__attribute__((noinline)) static float halton_1d_other(const sampler *s, uint32_t dim)
{
    return halton_value(s, dim);
}

static inline bool halton_one_digit(const sampler *s, uint32_t dim)
{
    /* dim in [lattice_from, SAMPLER_HALTON_MAX_DIM), one unsigned compare */
    return dim - s->lattice_from < SAMPLER_HALTON_MAX_DIM - s->lattice_from;
}

static inline float halton_1d(const sampler *s, uint32_t dim)
{
    if (!halton_one_digit(s, dim) || !halton_memo_for(s) || !halton_memo.have[dim])
        return halton_1d_other(s, dim);
    return halton_lattice(s->index, halton_bases[dim].base, halton_memo.h[dim],
                          halton_memo.step[dim]);
}

static inline uint32_t strat_count(int n)
{
    return n < 1 ? 1u : n > 65535 ? 65535u : (uint32_t)n;
}

/* The stratified draws, out of line: their permutation loops need many
 * registers, which sampler_1d and sampler_2d would otherwise save and
 * restore on every draw of the other kinds. */
__attribute__((noinline)) static float stratified_1d(const sampler *s, uint32_t dim)
{
    const sampler_desc *d = s->desc;
    uint32_t n = d->spp ? d->spp : 1u;
    uint32_t k = s->index % n, block = s->index / n;
    uint64_t h = rng_hash64(dim_hash(s, dim) ^ block);
    uint32_t stratum = permute(k, n, h);
    float j = d->jitter ? rng_hash_to_float(rng_hash64(h ^ k)) : 0.5f;
    return cell_value(stratum, j, n);
}

__attribute__((noinline)) static vec2 stratified_2d(const sampler *s, uint32_t dim)
{
    const sampler_desc *d = s->desc;
    uint32_t nx = strat_count(d->xsamples), ny = strat_count(d->ysamples);
    uint32_t n = nx * ny;
    uint32_t k = s->index % n, block = s->index / n;
    uint64_t h = rng_hash64(dim_hash(s, dim) ^ block);
    uint32_t stratum = permute(k, n, h);
    float jx = 0.5f, jy = 0.5f;
    if (d->jitter) {
        uint64_t hj = rng_hash64(h ^ k);
        jx = rng_hash_to_float(hj);
        jy = (float)((hj >> 16) & 0xffffffu) * 0x1p-24f;
    }
    return v2(cell_value(stratum % nx, jx, nx), cell_value(stratum / nx, jy, ny));
}

/* Padded Sobol, 1D: the Owen scramble of the index (on its reversed bits,
 * reversed once per sample in sampler_start), then of the van der Corput
 * value x = owen(reverse(idx)) = reverse(owen_hash(idx)). */
static inline float sobol_1d_of(uint32_t index_rev, uint64_t h)
{
    uint32_t idx = reverse_bits32_fast(owen_hash(index_rev, (uint32_t)h));
    return unit_reversed(owen_hash(idx, (uint32_t)(h >> 32)));
}

static inline float sobol_1d(const sampler *s, uint32_t dim)
{
    return sobol_1d_of(s->index_rev, dim_hash(s, dim));
}

/* Padded Sobol, 2D. The index shuffle (a nested scramble from the top bit
 * down, Burley 2020) maps every aligned block of 2^k indices onto such a
 * block, and each block of a (0,2)-sequence is a (0,k,2)-net. */
static inline vec2 sobol_2d_of(uint32_t index_rev, uint64_t h)
{
    uint64_t h2 = rng_hash64(h);
    uint32_t idx = reverse_bits32_fast(owen_hash(index_rev, (uint32_t)h));
    uint32_t x = owen_hash(idx, (uint32_t)(h >> 32));
    uint32_t y = owen_hash(sobol_dim1_reversed(idx), (uint32_t)h2);
    return unit2_reversed(x, y);
}

static inline vec2 sobol_2d(const sampler *s, uint32_t dim)
{
    return sobol_2d_of(s->index_rev, dim_hash(s, dim));
}

/* ---- batches: the same Sobol values, four samples at a time ---- */

bool sampler_batches(const sampler_desc *desc)
{
#if defined(__SSE4_1__)
    return desc->kind == SAMPLER_SOBOL;
#else
    /* one value at a time is no slower without the SIMD lanes */
    (void)desc;
    return false;
#endif
}

void sampler_batch_init(sampler_batch *b, const sampler_desc *desc)
{
    b->desc = desc;
    b->n = 0;
    if (!sampler_batches(desc))
        return;
    b->mixed = 0;
    memset(b->have_x, 0, sizeof b->have_x);
    memset(b->have_y, 0, sizeof b->have_y);
    /* lanes past n are computed with the rest of their group (never read) */
    memset(b->index_rev, 0, sizeof b->index_rev);
}

uint32_t sampler_batch_add(sampler_batch *b, int px, int py, uint32_t index)
{
    uint32_t lane = b->n++;
    b->px[lane] = px;
    b->py[lane] = py;
    b->index[lane] = index;
    if (!sampler_batches(b->desc))
        return lane;
    b->index_rev[lane] = reverse_bits32_fast(index);
    b->dim_key[lane] = pixel_hash(b->desc, px, py)->hash + 2u * GOLDEN64;
    if ((lane & 3u) && b->dim_key[lane] != b->dim_key[lane & ~3u])
        b->mixed |= 1u << (lane >> 2);
    return lane;
}

void sampler_start_batched(sampler *s, sampler_batch *b, uint32_t lane)
{
    sampler_start(s, b->desc, b->px[lane], b->py[lane], b->index[lane]);
    if (!sampler_batches(b->desc))
        return;
    uint32_t j0 = lane & ~3u;
    s->batch = b;
    s->batch_dims = SAMPLER_BATCH_DIMS;
    s->lane = lane;
    s->lane_bit = 1u << lane;
    /* the group's lanes below n, which a fill makes valid */
    s->group_mask = (b->n - j0 >= 4u ? 0xfu : (1u << (b->n - j0)) - 1u) << j0;
}

/* Four 32-bit lanes of SSE4.1 (batches need them: sampler_batches). */
#if defined(__SSE4_1__)
typedef __m128i u32x4;

static inline u32x4 x4_set1(uint32_t v)
{
    return _mm_set1_epi32((int)v);
}

static inline u32x4 x4_load(const uint32_t *p)
{
    return _mm_load_si128((const __m128i *)p);
}

/* The low (or high) halves of four 64-bit values. */
static inline u32x4 x4_halves(const uint64_t h[4], bool high)
{
    __m128 a = _mm_castsi128_ps(_mm_load_si128((const __m128i *)&h[0]));
    __m128 b = _mm_castsi128_ps(_mm_load_si128((const __m128i *)&h[2]));
    return _mm_castps_si128(high ? _mm_shuffle_ps(a, b, _MM_SHUFFLE(3, 1, 3, 1))
                                 : _mm_shuffle_ps(a, b, _MM_SHUFFLE(2, 0, 2, 0)));
}

static inline u32x4 owen_hash4(u32x4 x, u32x4 seed)
{
    x = _mm_xor_si128(x, _mm_mullo_epi32(x, _mm_set1_epi32(0x3d20adea)));
    x = _mm_add_epi32(x, seed);
    x = _mm_mullo_epi32(x, _mm_or_si128(_mm_srli_epi32(seed, 16), _mm_set1_epi32(1)));
    x = _mm_xor_si128(x, _mm_mullo_epi32(x, _mm_set1_epi32(0x05526c56)));
    return _mm_xor_si128(x, _mm_mullo_epi32(x, _mm_set1_epi32(0x53a22864)));
}

static inline u32x4 sobol_dim1_reversed4(u32x4 i)
{
    i = _mm_xor_si128(i, _mm_and_si128(_mm_srli_epi32(i, 1), _mm_set1_epi32(0x55555555)));
    i = _mm_xor_si128(i, _mm_and_si128(_mm_srli_epi32(i, 2), _mm_set1_epi32(0x33333333)));
    i = _mm_xor_si128(i, _mm_and_si128(_mm_srli_epi32(i, 4), _mm_set1_epi32(0x0f0f0f0f)));
    i = _mm_xor_si128(i, _mm_and_si128(_mm_srli_epi32(i, 8), _mm_set1_epi32(0x00ff00ff)));
    return _mm_xor_si128(i, _mm_srli_epi32(i, 16));
}

static inline u32x4 reverse_bits4(u32x4 v)
{
    const __m128i bytes = _mm_setr_epi8(3, 2, 1, 0, 7, 6, 5, 4, 11, 10, 9, 8, 15, 14, 13, 12);
    return _mm_shuffle_epi8(reverse_bits_in_bytes(v), bytes);
}

/* unit_reversed of each lane, stored at out (16-byte aligned). */
static inline void x4_store_unit_reversed(float *out, u32x4 v)
{
    _mm_store_ps(out, _mm_mul_ps(_mm_cvtepi32_ps(reverse_bits_top24(v)), _mm_set1_ps(0x1p-24f)));
}

/* The dimension hashes of the four lanes from j0 of a group with several
 * pixels (lanes past n take lane j0's). */
static void mixed_hashes(const sampler_batch *b, uint32_t dim, uint32_t j0, uint64_t h[4])
{
    for (uint32_t k = 0; k < 4; k++)
        h[k] = key_hash(j0 + k < b->n ? b->dim_key[j0 + k] : b->dim_key[j0], dim);
}

/* Misses: dimension dim of the sample's group of four lanes filled with
 * sobol_1d's (or sobol_2d's) values, then read. Only the group: deeper
 * dimensions are drawn by fewer paths, and sharing one fill with more lanes
 * measured no fewer instructions. Out of line and reached by a jump, so
 * that sampler_1d and sampler_2d stay leaf code. The index shuffle's seed is
 * the low half of the dimension hash, the x scramble's its high half, y's
 * the low half of the hash's hash; a group of one pixel has one hash. */
__attribute__((noinline)) static float batch_1d_miss(sampler *s, uint32_t dim)
{
    sampler_batch *b = s->batch;
    uint32_t j0 = s->lane & ~3u;
    u32x4 lo, hi;
    if (!(b->mixed & (1u << (j0 >> 2)))) {
        uint64_t h = key_hash(b->dim_key[j0], dim);
        lo = x4_set1((uint32_t)h);
        hi = x4_set1((uint32_t)(h >> 32));
    } else {
        _Alignas(16) uint64_t h[4];
        mixed_hashes(b, dim, j0, h);
        lo = x4_halves(h, false);
        hi = x4_halves(h, true);
    }
    u32x4 idx = reverse_bits4(owen_hash4(x4_load(&b->index_rev[j0]), lo));
    x4_store_unit_reversed(&b->x[dim][j0], owen_hash4(idx, hi));
    b->have_x[dim] |= (uint16_t)s->group_mask;
    return b->x[dim][s->lane];
}

__attribute__((noinline)) static vec2 batch_2d_miss(sampler *s, uint32_t dim)
{
    sampler_batch *b = s->batch;
    uint32_t j0 = s->lane & ~3u;
    u32x4 lo, hi, lo2;
    if (!(b->mixed & (1u << (j0 >> 2)))) {
        uint64_t h = key_hash(b->dim_key[j0], dim);
        lo = x4_set1((uint32_t)h);
        hi = x4_set1((uint32_t)(h >> 32));
        lo2 = x4_set1((uint32_t)rng_hash64(h));
    } else {
        _Alignas(16) uint64_t h[4], h2[4];
        mixed_hashes(b, dim, j0, h);
        for (int k = 0; k < 4; k++)
            h2[k] = rng_hash64(h[k]);
        lo = x4_halves(h, false);
        hi = x4_halves(h, true);
        lo2 = x4_halves(h2, false);
    }
    u32x4 idx = reverse_bits4(owen_hash4(x4_load(&b->index_rev[j0]), lo));
    x4_store_unit_reversed(&b->x[dim][j0], owen_hash4(idx, hi));
    x4_store_unit_reversed(&b->y[dim][j0], owen_hash4(sobol_dim1_reversed4(idx), lo2));
    b->have_x[dim] |= (uint16_t)s->group_mask;
    b->have_y[dim] |= (uint16_t)s->group_mask;
    return v2(b->x[dim][s->lane], b->y[dim][s->lane]);
}

#else
/* Not reached: without SSE4.1 no sampler draws from a batch (batch_dims 0). */
static float batch_1d_miss(sampler *s, uint32_t dim)
{
    return sobol_1d(s, dim);
}

static vec2 batch_2d_miss(sampler *s, uint32_t dim)
{
    return sobol_2d(s, dim);
}
#endif

static inline float batch_1d(sampler *s, uint32_t dim)
{
    const sampler_batch *b = s->batch;
    if (b->have_x[dim] & s->lane_bit)
        return b->x[dim][s->lane];
    return batch_1d_miss(s, dim);
}

static inline vec2 batch_2d(sampler *s, uint32_t dim)
{
    const sampler_batch *b = s->batch;
    if (b->have_y[dim] & s->lane_bit)
        return v2(b->x[dim][s->lane], b->y[dim][s->lane]);
    return batch_2d_miss(s, dim);
}

/* The other kinds, out of line where inlining them would make sampler_1d or
 * sampler_2d save registers on every Sobol draw (which stay leaf code). */
__attribute__((noinline)) static vec2 halton_2d_other(const sampler *s, uint32_t dim)
{
    return v2(halton_value(s, dim), halton_value(s, dim + 1u));
}

static inline vec2 halton_2d(const sampler *s, uint32_t dim)
{
    if (!halton_one_digit(s, dim) || dim + 1u >= SAMPLER_HALTON_MAX_DIM || !halton_memo_for(s) ||
        !(halton_memo.have[dim] & halton_memo.have[dim + 1u]))
        return halton_2d_other(s, dim);
    return v2(
        halton_lattice(s->index, halton_bases[dim].base, halton_memo.h[dim], halton_memo.step[dim]),
        halton_lattice(s->index, halton_bases[dim + 1u].base, halton_memo.h[dim + 1u],
                       halton_memo.step[dim + 1u]));
}

/* Stratified or random. */
__attribute__((noinline)) static float other_1d(sampler *s, uint32_t dim)
{
    if (s->desc->kind == SAMPLER_STRATIFIED)
        return stratified_1d(s, dim);
    return rng_float(&s->r);
}

__attribute__((noinline)) static vec2 other_2d(sampler *s, uint32_t dim)
{
    if (s->desc->kind == SAMPLER_STRATIFIED)
        return stratified_2d(s, dim);
    float x = rng_float(&s->r);
    float y = rng_float(&s->r);
    return v2(x, y);
}

float sampler_1d(sampler *s)
{
    uint32_t dim = s->dim++;
    if (s->desc->kind == SAMPLER_SOBOL)
        return dim < s->batch_dims ? batch_1d(s, dim) : sobol_1d(s, dim);
    if (s->desc->kind == SAMPLER_HALTON)
        return halton_1d(s, dim);
    return other_1d(s, dim);
}

vec2 sampler_2d(sampler *s)
{
    uint32_t dim = s->dim;
    s->dim += 2;
    if (s->desc->kind == SAMPLER_SOBOL)
        return dim < s->batch_dims ? batch_2d(s, dim) : sobol_2d(s, dim);
    if (s->desc->kind == SAMPLER_HALTON)
        return halton_2d(s, dim);
    return other_2d(s, dim);
}
