/* minitest.h: the smallest test harness that reports file:line on failure.
 * Each test program prints "N passed, N failed" last and exits 1 on failure.
 * SPDX-License-Identifier: MIT */
#ifndef MINITEST_H
#define MINITEST_H

#include <math.h>
#include <stdio.h>
#include <string.h>

static int mt_pass, mt_fail;

#define CHECK(cond) do { if (cond) mt_pass++; else { mt_fail++; \
    fprintf(stderr, "%s:%d: CHECK failed: %s\n", __FILE__, __LINE__, #cond); } } while (0)
/* |a - b| <= tol */
#define CHECK_NEAR(a, b, tol) do { double mt_a = (a), mt_b = (b), mt_t = (tol); \
    if (fabs(mt_a - mt_b) <= mt_t) mt_pass++; else { mt_fail++; \
    fprintf(stderr, "%s:%d: CHECK_NEAR failed: %s = %.12g, expected %.12g +- %.3g\n", \
            __FILE__, __LINE__, #a, mt_a, mt_b, mt_t); } } while (0)
/* relative: |a - b| <= rtol |b| */
#define CHECK_REL(a, b, rtol) do { double mt_a = (a), mt_b = (b), mt_t = (rtol); \
    if (fabs(mt_a - mt_b) <= mt_t * fabs(mt_b)) mt_pass++; else { mt_fail++; \
    fprintf(stderr, "%s:%d: CHECK_REL failed: %s = %.12g, expected %.12g (rel %.3g)\n", \
            __FILE__, __LINE__, #a, mt_a, mt_b, mt_t); } } while (0)
#define CHECK_STR(a, b) do { const char *mt_a = (a), *mt_b = (b); \
    if (mt_a && mt_b && strcmp(mt_a, mt_b) == 0) mt_pass++; else { mt_fail++; \
    fprintf(stderr, "%s:%d: CHECK_STR failed: %s = \"%s\", expected \"%s\"\n", \
            __FILE__, __LINE__, #a, mt_a ? mt_a : "(null)", mt_b ? mt_b : "(null)"); } } while (0)
/* haystack contains needle */
#define CHECK_HAS(hay, needle) do { const char *mt_h = (hay), *mt_n = (needle); \
    if (mt_h && strstr(mt_h, mt_n)) mt_pass++; else { mt_fail++; \
    fprintf(stderr, "%s:%d: CHECK_HAS failed: \"%s\" does not contain \"%s\"\n", \
            __FILE__, __LINE__, mt_h ? mt_h : "(null)", mt_n); } } while (0)

#define MT_DONE() (printf("%s: %d passed, %d failed\n", __FILE__, mt_pass, mt_fail), mt_fail ? 1 : 0)

#endif
