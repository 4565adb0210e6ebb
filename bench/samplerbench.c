/* samplerbench: the sampler's cost per draw, drawing as the path tracer does
 * (per pixel sample: sampler_start, the film and lens 2D draws, then per
 * bounce a 1D light choice, a 2D light sample, a 1D lobe choice, a 2D
 * direction and a 1D roulette draw), for A/B timings of src/base/sampler.c.
 * The sum of the values is printed, so two builds can be checked to draw
 * the same numbers.
 *
 * build: gcc -std=c17 -O2 -march=x86-64-v2 -Isrc bench/samplerbench.c \
 *            build/libslcore.a -lm -o samplerbench
 * usage: samplerbench random|stratified|halton|sobol [SPP [BOUNCES [REPEATS]]]
 * prints: "KIND ns/draw N (best of REPEATS) draws D sum S" */
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "base/sampler.h"

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* One pass over a 64x64 block; returns the sum of the values drawn. */
static double block(const sampler_desc *d, uint32_t spp, int bounces, unsigned long long *draws)
{
    double sum = 0.0;
    for (int py = 0; py < 64; py++)
        for (int px = 0; px < 64; px++)
            for (uint32_t i = 0; i < spp; i++) {
                sampler s;
                sampler_start(&s, d, px, py, i);
                vec2 f = sampler_2d(&s), l = sampler_2d(&s);
                float acc = f.x + f.y + l.x + l.y;
                for (int b = 0; b < bounces; b++) {
                    float ul = sampler_1d(&s);
                    vec2 u = sampler_2d(&s);
                    float uc = sampler_1d(&s);
                    vec2 w = sampler_2d(&s);
                    float rr = sampler_1d(&s);
                    acc += ul + u.x + u.y + uc + w.x + w.y + rr;
                }
                sum += (double)acc;
                *draws += 2u + 5u * (unsigned)bounces;
            }
    return sum;
}

int main(int argc, char **argv)
{
    static const char *names[4] = {"random", "stratified", "halton", "sobol"};
    static const sampler_kind kinds[4] = {SAMPLER_RANDOM, SAMPLER_STRATIFIED, SAMPLER_HALTON,
                                          SAMPLER_SOBOL};
    int k = -1;
    for (int i = 0; argc > 1 && i < 4; i++)
        if (strcmp(argv[1], names[i]) == 0)
            k = i;
    if (k < 0) {
        fprintf(stderr, "usage: samplerbench random|stratified|halton|sobol [SPP [BOUNCES "
                        "[REPEATS]]]\n");
        return 2;
    }
    uint32_t spp = argc > 2 ? (uint32_t)strtoul(argv[2], NULL, 10) : 16u;
    int bounces = argc > 3 ? atoi(argv[3]) : 5;
    int repeats = argc > 4 ? atoi(argv[4]) : 5;
    sampler_desc d = sampler_desc_default(kinds[k]);
    sampler_desc_set_spp(&d, spp);
    double best = 1e30, sum = 0.0;
    unsigned long long draws = 0;
    for (int r = 0; r < repeats; r++) {
        draws = 0;
        double t0 = now();
        sum = block(&d, spp, bounces, &draws);
        double t = now() - t0;
        if (t < best)
            best = t;
    }
    printf("%s ns/draw %.2f (best of %d) draws %llu sum %.9g\n", names[k],
           1e9 * best / (double)draws, repeats, draws, sum);
    return 0;
}
