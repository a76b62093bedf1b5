/* test_trace_fmt: the CSV number format reads back exactly and is never
 * longer than the shortest of %.15g .. %.17g that does.
 * SPDX-License-Identifier: MIT */
#include <stdint.h>
#include <stdlib.h>

#include "minitest.h"
#include "trace.h"

static uint64_t rng = 88172645463325252ull;
static uint64_t next(void) { rng ^= rng << 13; rng ^= rng >> 7; rng ^= rng << 17; return rng; }

static int ref_len(double v)
{
    char tmp[40];
    for (int prec = 15; prec <= 17; prec++) {
        int l = snprintf(tmp, sizeof tmp, "%.*g", prec, v);
        if (prec == 17 || strtod(tmp, NULL) == v)
            return l;
    }
    return 0;
}

static void check_one(double v, int *bad_trip, int *bad_len)
{
    char buf[40];
    int l = trace_fmt_double(buf, sizeof buf, v);
    double back = strtod(buf, NULL);
    if (memcmp(&back, &v, sizeof v) != 0)
        (*bad_trip)++;
    if (l > ref_len(v))
        (*bad_len)++;
}

int main(void)
{
    char buf[40];
    trace_fmt_double(buf, sizeof buf, 0.1);
    CHECK_STR(buf, "0.1");
    trace_fmt_double(buf, sizeof buf, 1.0);
    CHECK_STR(buf, "1");
    trace_fmt_double(buf, sizeof buf, 2.5);
    CHECK_STR(buf, "2.5");
    trace_fmt_double(buf, sizeof buf, -3571.41);
    CHECK_STR(buf, "-3571.41");
    trace_fmt_double(buf, sizeof buf, 1e-3);
    CHECK_STR(buf, "0.001");
    trace_fmt_double(buf, sizeof buf, 123456.789);
    CHECK_STR(buf, "123456.789");
    trace_fmt_double(buf, sizeof buf, 1.5e-7);
    CHECK_STR(buf, "1.5e-07");
    trace_fmt_double(buf, sizeof buf, 0.3);
    CHECK_STR(buf, "0.3");
    trace_fmt_double(buf, sizeof buf, 0.1 + 0.2);
    CHECK_STR(buf, "0.30000000000000004");
    trace_fmt_double(buf, sizeof buf, -0.0);
    CHECK_STR(buf, "-0");
    trace_fmt_double(buf, sizeof buf, 1e22);
    CHECK_STR(buf, "1e+22");
    int bad_trip = 0, bad_len = 0;
    /* random bit patterns, and random values of every magnitude */
    for (int i = 0; i < 300000; i++) {
        uint64_t b = next();
        double v;
        memcpy(&v, &b, sizeof v);
        if (v == v && v - v == 0)
            check_one(v, &bad_trip, &bad_len);
        double u = (double)(next() >> 11) / 9007199254740992.0;
        int ex = (int)(next() % 80) - 40;
        check_one(u * pow(10, ex), &bad_trip, &bad_len);
        check_one(-u * pow(2, ex), &bad_trip, &bad_len);
        check_one((double)(next() % 100000) / 1000, &bad_trip, &bad_len);
    }
    CHECK(bad_trip == 0);
    CHECK(bad_len == 0);
    return MT_DONE();
}
