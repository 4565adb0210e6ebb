/* check: a minimal test harness for ctest executables.
 * CHECK(cond) and CHECK_NEAR(a, b, tol) record failures with file:line and go
 * on; check_done() prints a summary and returns the exit status for main. */
#ifndef SL_CHECK_H
#define SL_CHECK_H

#include <math.h>
#include <stdio.h>

static int check_failures, check_total;

#define CHECK(cond)                                                                                \
    do {                                                                                           \
        check_total++;                                                                             \
        if (!(cond)) {                                                                             \
            check_failures++;                                                                      \
            fprintf(stderr, "%s:%d: check failed: %s\n", __FILE__, __LINE__, #cond);               \
        }                                                                                          \
    } while (0)

#define CHECK_NEAR(a, b, tol)                                                                      \
    do {                                                                                           \
        double check_a_ = (double)(a), check_b_ = (double)(b), check_t_ = (double)(tol);           \
        check_total++;                                                                             \
        if (!(fabs(check_a_ - check_b_) <= check_t_)) {                                            \
            check_failures++;                                                                      \
            fprintf(stderr, "%s:%d: check failed: %s = %.9g, %s = %.9g, tolerance %.3g\n",         \
                    __FILE__, __LINE__, #a, check_a_, #b, check_b_, check_t_);                     \
        }                                                                                          \
    } while (0)

static inline int check_done(const char *name)
{
    printf("%s: %d checks, %d failed\n", name, check_total, check_failures);
    return check_failures ? 1 : 0;
}

#endif
