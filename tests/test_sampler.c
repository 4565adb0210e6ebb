/* Tests of the samplers: range and determinism, uniformity across pixels,
 * the stratification each kind promises (strata, Halton intervals, Sobol
 * (0,m,2)-nets), integration error against random sampling, and
 * decorrelation between pixels and between dimensions. */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "base/rng.h"
#include "base/sampler.h"

static const sampler_kind all_kinds[4] = {SAMPLER_RANDOM, SAMPLER_STRATIFIED, SAMPLER_HALTON,
                                          SAMPLER_SOBOL};
static const char *kind_names[4] = {"random", "stratified", "halton", "sobol"};

static sampler_desc make_desc(sampler_kind kind, uint32_t spp, uint64_t seed)
{
    sampler_desc d = sampler_desc_default(kind);
    sampler_desc_set_spp(&d, spp);
    d.seed = seed;
    return d;
}

/* Starts a sample and skips to dimension `dim` by 1D draws. */
static void start_at(sampler *s, const sampler_desc *d, int px, int py, uint32_t idx, uint32_t dim)
{
    sampler_start(s, d, px, py, idx);
    while (s->dim < dim)
        (void)sampler_1d(s);
}

static float draw1(const sampler_desc *d, int px, int py, uint32_t idx, uint32_t dim)
{
    sampler s;
    start_at(&s, d, px, py, idx, dim);
    return sampler_1d(&s);
}

static vec2 draw2(const sampler_desc *d, int px, int py, uint32_t idx, uint32_t dim)
{
    sampler s;
    start_at(&s, d, px, py, idx, dim);
    return sampler_2d(&s);
}

static bool in_unit(float v)
{
    return v >= 0.0f && v < 1.0f;
}

static void test_desc(void)
{
    sampler_desc d = sampler_desc_default(SAMPLER_STRATIFIED);
    CHECK(d.spp == 16 && d.xsamples == 4 && d.ysamples == 4 && d.jitter);
    static const uint32_t spp[] = {16, 12, 7, 36, 18, 1, 0, 1000};
    static const int xs[] = {4, 4, 7, 6, 6, 1, 1, 40};
    static const int ys[] = {4, 3, 1, 6, 3, 1, 1, 25};
    for (int i = 0; i < 8; i++) {
        sampler_desc_set_spp(&d, spp[i]);
        CHECK(d.xsamples == xs[i] && d.ysamples == ys[i]);
        CHECK(d.spp == (spp[i] ? spp[i] : 1u));
    }
    sampler_desc h = sampler_desc_default(SAMPLER_HALTON);
    sampler_desc_set_spp(&h, 32);
    CHECK(h.spp == 32 && h.kind == SAMPLER_HALTON);
}

/* One pixel sample's values over a mixed 1D/2D dimension pattern. */
enum { SEQ_LEN = 64 };
static void sample_sequence(const sampler_desc *d, int px, int py, uint32_t idx, float *out)
{
    sampler s;
    sampler_start(&s, d, px, py, idx);
    int n = 0;
    while (n < SEQ_LEN - 1) {
        if (n % 3 == 0 && n + 2 < SEQ_LEN) {
            vec2 u = sampler_2d(&s);
            out[n++] = u.x;
            out[n++] = u.y;
        } else {
            out[n++] = sampler_1d(&s);
        }
    }
    /* Past the Halton primes, too. */
    s.dim = 200;
    out[SEQ_LEN - 1] = sampler_1d(&s);
}

/* Bit patterns of a fixed set of draws of every kind, folded into one hash:
 * the sampler's speed-ups must leave every value (and so every image)
 * unchanged, on each build's code path (SIMD or not). A deliberate change of
 * the values updates the constants (halton's last: the nested linear
 * scramble and the one-digit lattice that replaced the hashed Owen
 * permutations). */
static uint64_t values_hash(sampler_kind kind, uint32_t spp)
{
    sampler_desc d = make_desc(kind, spp, 7);
    uint64_t h = 0xcbf29ce484222325ull;
    float seq[SEQ_LEN];
    for (int p = 0; p < 6; p++) {
        for (uint32_t i = 0; i < 2u * spp + 3u; i++) {
            sample_sequence(&d, p * 37 - 11, p * p * 1001, i * (p == 5 ? 999983u : 1u), seq);
            for (int j = 0; j < SEQ_LEN; j++) {
                uint32_t bits;
                memcpy(&bits, &seq[j], sizeof bits);
                h = (h ^ bits) * 0x100000001b3ull;
            }
        }
    }
    return h;
}

static void test_golden(void)
{
    static const uint32_t spp[2] = {16, 7};
    static const uint64_t want[4][2] = {{0x265e27033d3acecdull, 0x0352a7455a0454c1ull},
                                        {0x9924052f112f8717ull, 0xdeb3f2835a63aa77ull},
                                        {0x63071efa83ece1a7ull, 0x33121474ef2f631full},
                                        {0x328dc388464b1665ull, 0xbe497e8e6e43ee2eull}};
    for (int k = 0; k < 4; k++)
        for (int j = 0; j < 2; j++) {
            uint64_t got = values_hash(all_kinds[k], spp[j]);
            CHECK(got == want[k][j]);
            if (got != want[k][j])
                fprintf(stderr, "  %s spp %u: values hash 0x%016llxull\n", kind_names[k], spp[j],
                        (unsigned long long)got);
        }
}

/* Batched samplers (sampler_batch) must draw exactly the unbatched values
 * whatever the lanes' pixels, indices, draw kinds, order and depths: lanes
 * drawn in a random interleaving, 1D and 2D draws mixed at the same
 * dimension across lanes, jumps across SAMPLER_BATCH_DIMS, sampler copies. */
static bool same_bits(float a, float b)
{
    return memcmp(&a, &b, sizeof a) == 0;
}

static int batch_mismatches(const sampler_desc *d, uint32_t n, uint32_t pixel_every,
                            uint32_t first_index, uint64_t *lcg)
{
    sampler_batch b;
    sampler ref[SAMPLER_BATCH_MAX], bat[SAMPLER_BATCH_MAX];
    int left[SAMPLER_BATCH_MAX], bad = 0;
    sampler_batch_init(&b, d);
    for (uint32_t j = 0; j < n; j++) {
        int px = 3 + (int)(j / pixel_every), py = -2 + (int)(j / pixel_every) * 7;
        uint32_t lane = sampler_batch_add(&b, px, py, first_index + j);
        bad += lane != j;
    }
    for (uint32_t j = 0; j < n; j++) {
        sampler_start(&ref[j], d, b.px[j], b.py[j], b.index[j]);
        sampler_start_batched(&bat[j], &b, j);
        *lcg = *lcg * 6364136223846793005ull + 1442695040888963407ull;
        left[j] = 1 + (int)((*lcg >> 33) % 40u);
    }
    for (uint32_t active = n; active > 0;) {
        *lcg = *lcg * 6364136223846793005ull + 1442695040888963407ull;
        uint32_t r = (uint32_t)(*lcg >> 32), j = r % n;
        if (left[j] == 0)
            continue;
        if ((r >> 8) % 16u == 0) { /* a jump, sometimes to straddle the table's end */
            uint32_t to = (r >> 12) % 2u ? SAMPLER_BATCH_DIMS - 1u : ref[j].dim + (r >> 13) % 9u;
            ref[j].dim = bat[j].dim = to;
        }
        if ((r >> 16) % 2u) {
            bad += !same_bits(sampler_1d(&ref[j]), sampler_1d(&bat[j]));
        } else if ((r >> 17) % 8u == 0) { /* a copy goes on drawing, as a path branch */
            sampler c = bat[j];
            vec2 u = sampler_2d(&ref[j]), v = sampler_2d(&c);
            bad += !same_bits(u.x, v.x) + !same_bits(u.y, v.y);
            bat[j] = c;
        } else {
            vec2 u = sampler_2d(&ref[j]), v = sampler_2d(&bat[j]);
            bad += !same_bits(u.x, v.x) + !same_bits(u.y, v.y);
        }
        bad += ref[j].dim != bat[j].dim;
        if (--left[j] == 0)
            active--;
    }
    return bad;
}

static void test_batch(void)
{
    static const uint32_t ns[6] = {1, 3, 4, 5, 13, SAMPLER_BATCH_MAX};
    static const uint32_t every[4] = {1, 2, 3, 1000};
    static const uint32_t first[3] = {0, 9, 0xfffffff0u};
    uint64_t lcg = 12345;
    for (int k = 0; k < 4; k++) {
        sampler_desc d = make_desc(all_kinds[k], 16, 99);
        int bad = 0;
        for (int a = 0; a < 6; a++)
            for (int e = 0; e < 4; e++)
                for (int f = 0; f < 3; f++)
                    for (int rep = 0; rep < 4; rep++)
                        bad += batch_mismatches(&d, ns[a], every[e], first[f], &lcg);
        CHECK(bad == 0);
        if (bad)
            fprintf(stderr, "  batch %s: %d mismatches\n", kind_names[k], bad);
    }
}

static void test_range_determinism(void)
{
    for (int k = 0; k < 4; k++) {
        sampler_desc d = make_desc(all_kinds[k], 16, 42);
        static float a[40][SEQ_LEN], b[40][SEQ_LEN];
        int bad_range = 0, mismatch = 0;
        /* Pixel A's samples, then pixel B's ... */
        for (uint32_t i = 0; i < 40; i++) {
            sample_sequence(&d, 3, 7, i * 3u, a[i]);
            for (int j = 0; j < SEQ_LEN; j++)
                bad_range += !in_unit(a[i][j]);
        }
        /* ... must not depend on what other pixels drew in between. */
        float other[SEQ_LEN];
        for (int i = 39; i >= 0; i--) {
            sample_sequence(&d, -5, 100000, (uint32_t)i, other);
            sample_sequence(&d, 3, 7, (uint32_t)i * 3u, b[i]);
            for (int j = 0; j < SEQ_LEN; j++)
                bad_range += !in_unit(other[j]);
        }
        mismatch = memcmp(a, b, sizeof a) != 0;
        CHECK(bad_range == 0);
        CHECK(mismatch == 0);
        /* A huge sample index and odd pixel coordinates still work. */
        vec2 u = draw2(&d, -1, 1 << 30, 0xfffffff0u, 5);
        CHECK(in_unit(u.x) && in_unit(u.y));
        if (bad_range || mismatch)
            fprintf(stderr, "  kind %s\n", kind_names[k]);
    }
}

static double chi2_upper(int bins)
{
    /* mean + 5 sd of a chi-square with bins - 1 degrees of freedom */
    return (bins - 1) + 5.0 * sqrt(2.0 * (bins - 1));
}

static void test_uniformity(void)
{
    enum { NPIX = 32, B1 = 64, B2 = 16 };
    static const uint32_t spps[4] = {16, 12, 10, 64};
    for (int k = 0; k < 4; k++) {
        for (int q = 0; q < 4; q++) {
            uint32_t spp = spps[q];
            if (q == 3 && all_kinds[k] == SAMPLER_RANDOM)
                continue;
            sampler_desc d = make_desc(all_kinds[k], spp, 7 + (uint64_t)q);
            /* One sample per pixel (index p mod spp, so every index is
             * covered): a pixel's samples are a stratified set, and pooling
             * them makes the bins' counts correlated (a shifted grid hits
             * bins a fixed stride apart), which a chi-square bound does not
             * allow for. Pixels are independent. */
            uint32_t npix = NPIX * NPIX * 16u; /* 16384 samples */
            static const uint32_t dims1[] = {0, 1, 3, 9, 150};
            static const uint32_t dims2[] = {0, 4, 11};
            for (int t = 0; t < 5; t++) {
                int bins[B1] = {0}, n = 0;
                for (uint32_t p = 0; p < npix; p++, n++)
                    bins[(int)(draw1(&d, (int)(p % 97u), (int)(p / 97u), p % spp, dims1[t]) *
                               B1)]++;
                double chi2 = 0.0, e = (double)n / B1;
                for (int b = 0; b < B1; b++)
                    chi2 += (bins[b] - e) * (bins[b] - e) / e;
                CHECK(chi2 < chi2_upper(B1));
                if (!(chi2 < chi2_upper(B1)))
                    fprintf(stderr, "  %s spp %u 1D dim %u chi2 %g\n", kind_names[k], spp, dims1[t],
                            chi2);
            }
            for (int t = 0; t < 3; t++) {
                static int bins[B2 * B2];
                memset(bins, 0, sizeof bins);
                int n = 0;
                for (uint32_t p = 0; p < npix; p++, n++) {
                    vec2 u = draw2(&d, (int)(p % 97u), (int)(p / 97u), p % spp, dims2[t]);
                    bins[(int)(u.y * B2) * B2 + (int)(u.x * B2)]++;
                }
                double chi2 = 0.0, e = (double)n / (B2 * B2);
                for (int b = 0; b < B2 * B2; b++)
                    chi2 += (bins[b] - e) * (bins[b] - e) / e;
                CHECK(chi2 < chi2_upper(B2 * B2));
                if (!(chi2 < chi2_upper(B2 * B2)))
                    fprintf(stderr, "  %s spp %u 2D dim %u chi2 %g\n", kind_names[k], spp, dims2[t],
                            chi2);
            }
        }
    }
}

/* True if every cell of a gx x gy grid holds exactly one of the n points. */
static bool one_per_cell(const vec2 *pts, int n, int gx, int gy)
{
    if (gx * gy != n || n <= 0 || n > (1 << 12))
        return false;
    static unsigned char seen[1 << 12];
    memset(seen, 0, (size_t)n);
    for (int i = 0; i < n; i++) {
        /* In double: a float product can round up onto the next cell. */
        int cx = (int)((double)pts[i].x * gx), cy = (int)((double)pts[i].y * gy);
        if (cx < 0 || cx >= gx || cy < 0 || cy >= gy || seen[cy * gx + cx])
            return false;
        seen[cy * gx + cx] = 1;
    }
    return true;
}

static void test_sobol_nets(void)
{
    static vec2 pts[1 << 12];
    static const int ks[] = {1, 2, 4, 5, 6, 8, 10};
    static const uint32_t dims[] = {0, 2, 6, 21};
    for (int t = 0; t < 7; t++) {
        int k = ks[t], n = 1 << k;
        sampler_desc d = make_desc(SAMPLER_SOBOL, (uint32_t)n, 1234);
        int failures = 0;
        for (int p = 0; p < 4; p++) {
            for (int q = 0; q < 4; q++) {
                /* The second block of spp indices (progressive rendering) too. */
                uint32_t base = p == 3 ? (uint32_t)n : 0u;
                for (int i = 0; i < n; i++)
                    pts[i] = draw2(&d, p * 17, p + 3, base + (uint32_t)i, dims[q]);
                for (int a = 0; a <= k; a++)
                    failures += !one_per_cell(pts, n, 1 << a, 1 << (k - a));
                /* 1D draws stratify into spp intervals. */
                for (int i = 0; i < n; i++)
                    pts[i] = v2(draw1(&d, p * 17, p + 3, base + (uint32_t)i, dims[q] + 1), 0.5f);
                failures += !one_per_cell(pts, n, n, 1);
            }
        }
        CHECK(failures == 0);
        if (failures)
            fprintf(stderr, "  sobol 2^%d: %d failed nets\n", k, failures);
    }
}

static void test_stratified(void)
{
    static vec2 pts[1 << 12];
    static const int xs[] = {4, 5, 1, 8, 3};
    static const int ys[] = {4, 3, 7, 8, 1};
    for (int t = 0; t < 5; t++) {
        sampler_desc d = sampler_desc_default(SAMPLER_STRATIFIED);
        d.xsamples = xs[t];
        d.ysamples = ys[t];
        d.spp = (uint32_t)(xs[t] * ys[t]);
        d.seed = 99;
        int n = xs[t] * ys[t], failures = 0;
        for (int p = 0; p < 6; p++) {
            uint32_t base = p == 5 ? (uint32_t)(2 * n) : 0u; /* a later block */
            for (uint32_t dim = 0; dim < 12; dim += 3) {
                for (int i = 0; i < n; i++)
                    pts[i] = draw2(&d, p, 2 * p, base + (uint32_t)i, dim);
                failures += !one_per_cell(pts, n, xs[t], ys[t]);
                for (int i = 0; i < n; i++)
                    pts[i] = v2(draw1(&d, p, 2 * p, base + (uint32_t)i, dim), 0.5f);
                failures += !one_per_cell(pts, n, n, 1);
            }
        }
        CHECK(failures == 0);
        if (failures)
            fprintf(stderr, "  stratified %dx%d: %d failed\n", xs[t], ys[t], failures);
    }
    /* Without jitter, samples sit at stratum centres. */
    sampler_desc d = make_desc(SAMPLER_STRATIFIED, 16, 5);
    d.jitter = false;
    int off_centre = 0;
    for (uint32_t i = 0; i < 16; i++) {
        vec2 u = draw2(&d, 1, 2, i, 0);
        float v = draw1(&d, 1, 2, i, 2);
        off_centre += fabsf(u.x * 4.0f - floorf(u.x * 4.0f) - 0.5f) > 1e-5f;
        off_centre += fabsf(u.y * 4.0f - floorf(u.y * 4.0f) - 0.5f) > 1e-5f;
        off_centre += fabsf(v * 16.0f - floorf(v * 16.0f) - 0.5f) > 1e-4f;
    }
    CHECK(off_centre == 0);

    /* The strata permutation is well mixed: over many pixels the strata of
     * samples 0 and 1 are jointly uniform over the 16*15 ordered pairs. */
    sampler_desc e = make_desc(SAMPLER_STRATIFIED, 16, 6);
    enum { PAIRS = 16 * 16, NP = 24000 };
    static int joint[PAIRS];
    memset(joint, 0, sizeof joint);
    int same = 0;
    for (int p = 0; p < NP; p++) {
        int a = (int)(draw1(&e, p % 211, p / 211, 0, 1) * 16.0f);
        int b = (int)(draw1(&e, p % 211, p / 211, 1, 1) * 16.0f);
        same += a == b;
        joint[a * 16 + b]++;
    }
    CHECK(same == 0);
    double chi2 = 0.0, ex = NP / 240.0;
    for (int c = 0; c < PAIRS; c++)
        if (c / 16 != c % 16)
            chi2 += (joint[c] - ex) * (joint[c] - ex) / ex;
    CHECK(chi2 < chi2_upper(240));
}

static void test_halton(void)
{
    static vec2 pts[1 << 12];
    static const int bases[] = {2, 3, 5, 7, 11, 13};
    sampler_desc d = make_desc(SAMPLER_HALTON, 256, 77);
    int failures = 0, checked = 0;
    for (int p = 0; p < 4; p++) {
        for (uint32_t dim = 0; dim < 6; dim++) {
            int b = bases[dim];
            for (int n = b; n <= 256; n *= b) {
                for (int i = 0; i < n; i++)
                    pts[i] = v2(draw1(&d, p, 5, (uint32_t)i, dim), 0.5f);
                failures += !one_per_cell(pts, n, n, 1);
                checked++;
            }
        }
        /* 2D draws in bases 2 and 3: the first 2^a 3^b points fill a
         * 2^a x 3^b grid. */
        static const int ga[] = {2, 4, 8, 32, 4, 8, 2, 64};
        static const int gb[] = {3, 3, 9, 3, 27, 27, 81, 3};
        for (int t = 0; t < 8; t++) {
            int n = ga[t] * gb[t];
            for (int i = 0; i < n; i++)
                pts[i] = draw2(&d, p, 5, (uint32_t)i, 0);
            failures += !one_per_cell(pts, n, ga[t], gb[t]);
            checked++;
        }
    }
    CHECK(checked > 60);
    CHECK(failures == 0);
    if (failures)
        fprintf(stderr, "  halton: %d of %d stratification checks failed\n", failures, checked);
}

/* Halton at spp that is not a power of the base, and the bases above spp
 * (one digit): the first spp points of every dimension lie in distinct
 * intervals of width base^-K (base^K the least power >= spp), the first
 * base^k <= spp of them in distinct intervals of width base^-k, and a 2D
 * draw in bases 3 and 5 fills a 3^a x 5^b grid. */
static void test_halton_any_spp(void)
{
    static vec2 pts[1 << 12];
    static const uint32_t spps[] = {7, 12, 16, 24, 45, 64};
    static const int primes[48] = {2,   3,   5,   7,   11,  13,  17,  19,  23,  29,  31,  37,
                                   41,  43,  47,  53,  59,  61,  67,  71,  73,  79,  83,  89,
                                   97,  101, 103, 107, 109, 113, 127, 131, 137, 139, 149, 151,
                                   157, 163, 167, 173, 179, 181, 191, 193, 197, 199, 211, 223};
    int failures = 0, checked = 0;
    for (int t = 0; t < 6; t++) {
        uint32_t spp = spps[t];
        sampler_desc d = make_desc(SAMPLER_HALTON, spp, 900 + (uint64_t)t);
        for (int p = 0; p < 3; p++) {
            for (uint32_t dim = 1; dim < 48; dim++) {
                int b = primes[dim];
                for (uint32_t i = 0; i < spp; i++)
                    pts[i] = v2(draw1(&d, p, 3 * p + 1, i, dim), 0.5f);
                for (int n = b; n <= (1 << 16); n *= b) {
                    int m = n <= (int)spp ? n : (int)spp;
                    /* m points in m of the n cells: one_per_cell on the
                     * cell indices' ranks */
                    static unsigned char seen[1 << 16];
                    memset(seen, 0, (size_t)n);
                    bool ok = true;
                    for (int i = 0; i < m; i++) {
                        int c = (int)((double)pts[i].x * n);
                        ok = ok && c >= 0 && c < n && !seen[c];
                        if (c >= 0 && c < n)
                            seen[c] = 1;
                    }
                    failures += !ok;
                    checked++;
                    if (n >= (int)spp)
                        break;
                }
            }
            static const int ga[] = {3, 9, 3, 9};
            static const int gb[] = {5, 5, 25, 25};
            for (int g = 0; g < 4; g++) {
                int n = ga[g] * gb[g];
                sampler_desc e = make_desc(SAMPLER_HALTON, (uint32_t)n, 77 + (uint64_t)p);
                for (int i = 0; i < n; i++)
                    pts[i] = draw2(&e, p, 9, (uint32_t)i, 1);
                failures += !one_per_cell(pts, n, ga[g], gb[g]);
                checked++;
            }
        }
    }
    CHECK(checked > 1000);
    CHECK(failures == 0);
    if (failures)
        fprintf(stderr, "  halton any spp: %d of %d stratification checks failed\n", failures,
                checked);
}

/* The scramble is nested (as Owen's), not one permutation per digit
 * position: two points in the same interval of width 1/base that differ in
 * the next digit get independent uniform digits below it (a permutation per
 * position would give them equal digits there), and independent tails.
 * Over many pixels, for points 0 and base (same first digit, different
 * second), the pair of third digits is uniform over all base^2 pairs, and
 * the two points' positions inside their cells of width base^-3 are
 * uncorrelated. */
static void test_halton_nested(void)
{
    enum { NP = 12000 };
    static const uint32_t dims[] = {1, 2};
    static const int bases[] = {3, 5};
    for (int t = 0; t < 2; t++) {
        int b = bases[t], b3 = b * b * b;
        sampler_desc d = make_desc(SAMPLER_HALTON, (uint32_t)b3, 31 + (uint64_t)t);
        static int joint[25];
        memset(joint, 0, sizeof joint);
        double sxy = 0.0;
        int same_cell = 0;
        for (int p = 0; p < NP; p++) {
            double u = (double)draw1(&d, p % 113, p / 113, 0, dims[t]) * b3;
            double v = (double)draw1(&d, p % 113, p / 113, (uint32_t)b, dims[t]) * b3;
            int cu = (int)u, cv = (int)v;
            same_cell += cu / (b * b) == cv / (b * b);
            joint[(cu % b) * b + cv % b]++;
            sxy += (u - cu - 0.5) * (v - cv - 0.5);
        }
        CHECK(same_cell == NP);
        double chi2 = 0.0, e = (double)NP / (b * b);
        for (int c = 0; c < b * b; c++)
            chi2 += (joint[c] - e) * (joint[c] - e) / e;
        CHECK(chi2 < chi2_upper(b * b));
        /* the correlation of two uniforms on [-1/2, 1/2): sd 1/sqrt(NP) */
        double r = 12.0 * sxy / NP;
        CHECK_NEAR(r, 0.0, 5.0 / sqrt((double)NP));
        if (getenv("SL_VERBOSE") || !(chi2 < chi2_upper(b * b)))
            fprintf(stderr, "  halton base %d nested: chi2 %g (%d bins), tail r %g\n", b, chi2,
                    b * b, r);
    }
}

/* ---- Halton's values from their definition, digit by digit ---- */

/* The d-th prime (from 0), by trial division, kept after the first call. */
static uint32_t nth_prime(uint32_t d)
{
    static uint32_t primes[SAMPLER_HALTON_MAX_DIM];
    if (!primes[0]) {
        uint32_t p = 1;
        for (uint32_t found = 0; found < SAMPLER_HALTON_MAX_DIM;) {
            p++;
            bool prime = true;
            for (uint32_t q = 2; q * q <= p && prime; q++)
                prime = p % q != 0;
            if (prime)
                primes[found++] = p;
        }
    }
    return primes[d];
}

static uint64_t hi64(uint64_t a, uint64_t b)
{
    return (uint64_t)(((unsigned __int128)a * b) >> 64);
}

/* The float of the 64-bit fraction v in cell r of `cells` equal cells:
 * its top 24 bits, one step up if that falls below the cell (cells < 2^24). */
static float ref_in_cell(uint64_t v, uint64_t r, uint64_t cells)
{
    uint64_t q = v >> 40;
    if (cells < (1u << 24) && q * cells < (r << 24))
        q++;
    return (float)q * 0x1p-24f;
}

/* Dimension d (1 <= d < SAMPLER_HALTON_MAX_DIM) of sample i of pixel
 * (px, py) as sampler.h defines it: the dimension's hash h; with bound =
 * max(spp, i + 1), the base b >= bound takes one digit (a random affine map
 * of it, frac(h 2^-64 + i a / b) in fixed point), a smaller base the K
 * digits of x = a i + c mod b^K reversed (b^K the least power >= bound)
 * plus the tail u + i s. */
static float ref_halton(const sampler_desc *desc, int px, int py, uint32_t i, uint32_t d)
{
    const uint64_t golden = 0x9e3779b97f4a7c15ull, lcg_add = 1442695040888963407ull;
    uint64_t pix = rng_hash4(desc->seed, (uint32_t)px, (uint32_t)py, 0x736c706978ull);
    uint64_t h = rng_hash64(pix + (uint64_t)(d + 1u) * golden);
    uint64_t b = nth_prime(d), magic = UINT64_MAX / b + 1u;
    uint32_t spp = desc->spp ? desc->spp : 1u;
    uint64_t bound = spp > i ? spp : (uint64_t)i + 1u;
    if (bound > UINT32_MAX)
        bound = UINT32_MAX;
    uint64_t a0 = 1u + ((((h >> 16) & 0xffffffffu) * (b - 1u)) >> 32);
    if (b >= bound) {
        uint64_t v = h + (uint64_t)i * (magic * a0);
        return ref_in_cell(v, hi64(v, b), b);
    }
    uint64_t bk = b, prev = 1, w = magic - 1u;
    while (bk < bound) {
        prev = bk;
        bk *= b;
        w = hi64(w, magic - 1u);
    }
    uint64_t k1 = h * SL_RNG_MULT + lcg_add, k2 = k1 * SL_RNG_MULT + lcg_add;
    uint64_t k3 = k2 * SL_RNG_MULT + lcg_add;
    uint64_t a = hi64(k1, prev) * b + a0, c = hi64(h, bk);
    uint64_t x = (uint64_t)(((unsigned __int128)a * i + c) % bk), r = 0;
    for (uint64_t p = 1; p < bk; p *= b) {
        r = r * b + x % b;
        x /= b;
    }
    return ref_in_cell(r * w + hi64(k2 + (uint64_t)i * k3, w), r, bk);
}

/* Every Halton dimension above base 2, drawn by sampler_1d and sampler_2d,
 * equals ref_halton bit for bit: spp from 1 to 4096 (digit counts), indices
 * below and far beyond spp (to 2^32 - 1, where x needs reducing), several
 * seeds and pixels, with draws of two pixels and indices interleaved (as
 * a run's samples are), so that no per-pixel memo can serve stale values. */
static void test_halton_reference(void)
{
    static const uint32_t spps[] = {1, 2, 7, 16, 27, 64, 100, 1024, 4096};
    static const uint32_t far[] = {5000, 65537, 1u << 27, 2000000011u, UINT32_MAX - 1u, UINT32_MAX};
    int bad = 0, checked = 0;
    for (int t = 0; t < 9; t++) {
        sampler_desc d = make_desc(SAMPLER_HALTON, spps[t], 3u + (uint64_t)t * 1000003u);
        uint32_t n = spps[t] < 70 ? spps[t] + 3u : 70u;
        for (uint32_t k = 0; k < n + 6u; k++) {
            uint32_t i = k < n ? k * (spps[t] < 70 ? 1u : spps[t] / 70u) : far[k - n];
            int px = (int)(k % 3u) - 1, py = t * 7;
            sampler sa, sb;
            sampler_start(&sa, &d, px, py, i);
            sampler_start(&sb, &d, px + 5, py, i ^ 1u);
            for (uint32_t dim = 1; dim + 1u < SAMPLER_HALTON_MAX_DIM; dim++) {
                bool two = (dim + k) % 3u == 0;
                sa.dim = sb.dim = dim;
                float va = two ? sampler_2d(&sa).x : sampler_1d(&sa);
                float vb = two ? sampler_2d(&sb).y : sampler_1d(&sb);
                bool ok = same_bits(va, ref_halton(&d, px, py, i, dim)) &&
                          same_bits(vb, ref_halton(&d, px + 5, py, i ^ 1u, dim + two));
                if (!ok && bad++ < 5)
                    fprintf(stderr, "  halton reference: spp %u index %u dim %u differs\n", spps[t],
                            i, dim);
                checked += 2;
            }
        }
    }
    CHECK(bad == 0);
    CHECK(checked > 50000);
}

static double integrand(vec2 u)
{
    return (double)u.x * (double)u.y * exp((double)u.x); /* integral 1/2 */
}

/* RMS error of the 64-sample estimate of the integrand over many pixels. */
static double rms_error(const sampler_desc *d, uint32_t dim, int npix)
{
    double se = 0.0;
    for (int p = 0; p < npix; p++) {
        double sum = 0.0;
        for (uint32_t i = 0; i < d->spp; i++)
            sum += integrand(draw2(d, p % 61, p / 61, i, dim));
        double err = sum / d->spp - 0.5;
        se += err * err;
    }
    return sqrt(se / npix);
}

static void test_integration(void)
{
    enum { NPIX = 1024 };
    /* Var f = (e^2 - 1)/12 - 1/4; random RMS is sqrt(Var f / 64) ~ 0.0664.
     * Its estimate over NPIX pixels has a relative sd of about
     * sqrt(kurtosis-ish 2 / NPIX) / 2 < 3%: 15% is > 5 sd. */
    double sigma_rand = sqrt(((exp(2.0) - 1.0) / 12.0 - 0.25) / 64.0);
    static const uint32_t dims[] = {0, 2, 6};
    for (int t = 0; t < 3; t++) {
        sampler_desc r = make_desc(SAMPLER_RANDOM, 64, 3);
        double rms_r = rms_error(&r, dims[t], NPIX);
        CHECK_NEAR(rms_r / sigma_rand, 1.0, 0.15);
        for (int k = 1; k < 4; k++) {
            sampler_desc d = make_desc(all_kinds[k], 64, 3);
            double rms = rms_error(&d, dims[t], NPIX);
            /* Halton's 2D stratification needs 17^a 19^b points at dimension 6,
             * beyond 64 spp: there it is only expected to beat random. */
            double factor = all_kinds[k] == SAMPLER_HALTON && dims[t] >= 6 ? 1.5 : 3.0;
            CHECK(rms * factor < rms_r);
            if (getenv("SL_VERBOSE") || !(rms * factor < rms_r))
                fprintf(stderr, "  %s dim %u: rms %g vs random %g\n", kind_names[k], dims[t], rms,
                        rms_r);
        }
    }
}

/* Squared Pearson correlation of a and b. */
static double pearson2(const double *a, const double *b, int n)
{
    double ma = 0.0, mb = 0.0;
    for (int i = 0; i < n; i++) {
        ma += a[i] / n;
        mb += b[i] / n;
    }
    double sab = 0.0, saa = 0.0, sbb = 0.0;
    for (int i = 0; i < n; i++) {
        sab += (a[i] - ma) * (b[i] - mb);
        saa += (a[i] - ma) * (a[i] - ma);
        sbb += (b[i] - mb) * (b[i] - mb);
    }
    return sab * sab / (saa * sbb);
}

static void test_decorrelation(void)
{
    for (int k = 0; k < 4; k++) {
        sampler_desc d = make_desc(all_kinds[k], 16, 11);
        sampler_desc d2 = make_desc(all_kinds[k], 16, 12);
        /* Different pixels, or another seed, give different point sets. */
        int same_px = 0, same_py = 0, same_seed = 0;
        for (uint32_t i = 0; i < 16; i++) {
            vec2 a = draw2(&d, 10, 10, i, 0);
            vec2 b = draw2(&d, 11, 10, i, 0), c = draw2(&d, 10, 11, i, 0);
            vec2 e = draw2(&d2, 10, 10, i, 0);
            same_px += a.x == b.x || a.y == b.y;
            same_py += a.x == c.x || a.y == c.y;
            same_seed += a.x == e.x || a.y == e.y;
        }
        CHECK(same_px == 0 && same_py == 0 && same_seed == 0);

        /* Dimensions 0 and 2 (1D draws) and the x of the 2D draws at
         * dimensions 0 and 2 are uncorrelated; sd of r is 1/sqrt(n). */
        double s02 = 0.0, s2d = 0.0, s01 = 0.0;
        int n = 0, identical = 0;
        for (int p = 0; p < 1024; p++) {
            for (uint32_t i = 0; i < 16; i++, n++) {
                sampler s;
                sampler_start(&s, &d, p % 32, p / 32, i);
                double u0 = (double)sampler_1d(&s) - 0.5, u1 = (double)sampler_1d(&s) - 0.5;
                double u2 = (double)sampler_1d(&s) - 0.5;
                identical += u0 == u2;
                s02 += u0 * u2;
                s01 += u0 * u1;
                sampler_start(&s, &d, p % 32, p / 32, i);
                vec2 a = sampler_2d(&s), b = sampler_2d(&s);
                s2d += ((double)a.x - 0.5) * ((double)b.x - 0.5);
            }
        }
        double tol = 5.0 / sqrt((double)n);
        CHECK_NEAR(12.0 * s02 / n, 0.0, tol);
        CHECK_NEAR(12.0 * s01 / n, 0.0, tol);
        CHECK_NEAR(12.0 * s2d / n, 0.0, tol);
        CHECK(identical < 4);

        /* The same within each pixel (an unshuffled padded sequence has
         * strongly correlated dimensions in every pixel, which pooling over
         * pixels hides): for independent dimensions E[r^2] = 1/(spp - 1),
         * and its mean over 256 pixels has a relative sd near 0.09. The
         * nested index shuffle of sobol keeps sibling indices siblings, so
         * some local dependence remains: measured 1.3-1.9 over 40 seeds, 36
         * without the shuffle. */
        sampler_desc d64 = make_desc(all_kinds[k], 64, 13);
        double r2_1d = 0.0, r2_2d = 0.0;
        for (int p = 0; p < 256; p++) {
            double m[4][64];
            for (uint32_t i = 0; i < 64; i++) {
                sampler s;
                sampler_start(&s, &d64, p % 16, p / 16, i);
                m[0][i] = (double)sampler_1d(&s);
                (void)sampler_1d(&s);
                m[1][i] = (double)sampler_1d(&s);
                sampler_start(&s, &d64, p % 16, p / 16, i);
                vec2 a = sampler_2d(&s), b = sampler_2d(&s);
                m[2][i] = (double)a.x;
                m[3][i] = (double)b.y;
            }
            r2_1d += pearson2(m[0], m[1], 64);
            r2_2d += pearson2(m[2], m[3], 64);
        }
        r2_1d /= 256.0 / 63.0;
        r2_2d /= 256.0 / 63.0;
        CHECK(r2_1d < 3.0 && r2_2d < 3.0);
        if (getenv("SL_VERBOSE") || !(r2_1d < 3.0 && r2_2d < 3.0))
            fprintf(stderr, "  %s: per-pixel (spp - 1) r^2: %g %g\n", kind_names[k], r2_1d, r2_2d);
        if (fabs(12.0 * s02 / n) > tol || fabs(12.0 * s2d / n) > tol)
            fprintf(stderr, "  %s: corr %g %g %g\n", kind_names[k], 12.0 * s02 / n, 12.0 * s01 / n,
                    12.0 * s2d / n);
    }
}

int main(void)
{
    test_desc();
    test_range_determinism();
    test_golden();
    test_batch();
    test_uniformity();
    test_sobol_nets();
    test_stratified();
    test_halton();
    test_halton_any_spp();
    test_halton_nested();
    test_halton_reference();
    test_integration();
    test_decorrelation();
    return check_done("test_sampler");
}
