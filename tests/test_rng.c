/* Tests of rng.h: PCG32 against the reference output, stream independence,
 * the float range and uniformity, and the hash mixers. */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "check.h"
#include "base/rng.h"

/* The reference pcg32-demo prints these for pcg32_srandom_r(&r, 42, 54). */
static void test_reference(void)
{
    static const uint32_t expect[6] = {0xa15c02b7u, 0x7b47f409u, 0xba1d3330u,
                                       0x83d2f293u, 0xbfa4784bu, 0xcbed606eu};
    rng r;
    rng_seed(&r, 54u, 42u);
    for (int i = 0; i < 6; i++)
        CHECK(rng_u32(&r) == expect[i]);
}

static void test_determinism_and_streams(void)
{
    rng a, b, c, d;
    rng_seed(&a, 7u, 1234u);
    rng_seed(&b, 7u, 1234u);
    rng_seed(&c, 8u, 1234u); /* another stream, same seed */
    rng_seed(&d, 7u, 1235u); /* same stream, another seed */
    int same_ab = 0, same_ac = 0, same_ad = 0;
    double sum_ac = 0.0;
    const int n = 10000;
    for (int i = 0; i < n; i++) {
        uint32_t va = rng_u32(&a), vb = rng_u32(&b), vc = rng_u32(&c), vd = rng_u32(&d);
        same_ab += va == vb;
        same_ac += va == vc;
        same_ad += va == vd;
        sum_ac += ((double)va / 4294967296.0 - 0.5) * ((double)vc / 4294967296.0 - 0.5);
    }
    CHECK(same_ab == n);
    CHECK(same_ac < 3);
    CHECK(same_ad < 3);
    /* Correlation of the two streams: sd of the mean product is (1/12)/sqrt(n). */
    double corr = (sum_ac / n) * 12.0;
    CHECK_NEAR(corr, 0.0, 5.0 / sqrt((double)n));
}

static void test_float(void)
{
    rng r;
    rng_seed(&r, 3u, 99u);
    enum { BINS = 64, N = 640000 };
    static int bins[BINS];
    memset(bins, 0, sizeof bins);
    double sum = 0.0;
    int out_of_range = 0;
    for (int i = 0; i < N; i++) {
        float u = rng_float(&r);
        if (!(u >= 0.0f && u < 1.0f)) {
            out_of_range++;
            continue;
        }
        sum += (double)u;
        bins[(int)(u * BINS)]++;
    }
    CHECK(out_of_range == 0);
    /* Mean of U(0,1): sd 1/sqrt(12 N). */
    CHECK_NEAR(sum / N, 0.5, 5.0 / sqrt(12.0 * N));
    double chi2 = 0.0, e = (double)N / BINS;
    for (int i = 0; i < BINS; i++)
        chi2 += (bins[i] - e) * (bins[i] - e) / e;
    /* chi-square with 63 dof: mean 63, sd sqrt(126). */
    CHECK(chi2 < 63.0 + 5.0 * sqrt(126.0));
    /* The largest 24-bit value still maps below 1. */
    CHECK((float)(0xffffffffu >> 8) * 0x1p-24f < 1.0f);
    CHECK(SL_ONE_MINUS_EPSILON < 1.0f && nextafterf(SL_ONE_MINUS_EPSILON, 2.0f) == 1.0f);
}

static int popcount64(uint64_t x)
{
    return __builtin_popcountll(x);
}

static void test_hash(void)
{
    /* Avalanche: flipping one input bit flips each output bit with p = 1/2. */
    const int trials = 2000;
    double flips = 0.0;
    int worst_bit_count[64];
    memset(worst_bit_count, 0, sizeof worst_bit_count);
    for (int t = 0; t < trials; t++) {
        uint64_t x = rng_hash64((uint64_t)t * 77u);
        int b = t % 64;
        uint64_t diff = rng_hash64(x) ^ rng_hash64(x ^ (1ull << b));
        flips += popcount64(diff);
        for (int k = 0; k < 64; k++)
            worst_bit_count[k] += (int)((diff >> k) & 1u);
    }
    /* Total flips ~ Binomial(64 trials, 1/2): sd 0.5 sqrt(64 trials). */
    CHECK_NEAR(flips / trials, 32.0, 5.0 * 0.5 * sqrt(64.0 * trials) / trials);
    for (int k = 0; k < 64; k++)
        CHECK_NEAR(worst_bit_count[k], trials / 2.0, 5.0 * 0.5 * sqrt((double)trials));
    CHECK(rng_hash64(0) != 0);

    /* hash4 depends on every argument and on their order. */
    uint64_t h = rng_hash4(1, 2, 3, 4);
    CHECK(h == rng_hash4(1, 2, 3, 4));
    CHECK(h != rng_hash4(2, 1, 3, 4));
    CHECK(h != rng_hash4(1, 2, 4, 3));
    CHECK(h != rng_hash4(1, 2, 3, 5));
    CHECK(h != rng_hash4(0, 2, 3, 4));
    CHECK(rng_hash4(0, 0, 0, 0) != rng_hash4(0, 0, 0, 1));

    /* Neighbouring tuples (pixel-like coordinates) give uniform top bits. */
    enum { B = 32 };
    int bins[B] = {0};
    int n = 0;
    for (uint64_t y = 0; y < 64; y++)
        for (uint64_t x = 0; x < 64; x++, n++)
            bins[rng_hash4(5, x, y, 0) >> 59]++;
    double chi2 = 0.0, e = (double)n / B;
    for (int i = 0; i < B; i++)
        chi2 += (bins[i] - e) * (bins[i] - e) / e;
    CHECK(chi2 < 31.0 + 5.0 * sqrt(62.0));
    CHECK(rng_hash_to_float(~0ull) < 1.0f && rng_hash_to_float(0) == 0.0f);
}

int main(void)
{
    test_reference();
    test_determinism_and_streams();
    test_float();
    test_hash();
    return check_done("test_rng");
}
