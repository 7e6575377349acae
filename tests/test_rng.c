/*
 * test_rng.c - reproducible streams: equal keys repeat, any differing key
 * part changes the stream, and the derived distributions are right.
 * Statistical checks are on fixed seeds, with thresholds stated beside them.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "rng.h"

#include <math.h>

static void test_same_key (void **state)
{
    (void) state;
    rng_t a, b;
    rng_seed (&a, 12345, "storm-a", 17, RNG_STREAM_DAMAGE);
    rng_seed (&b, 12345, "storm-a", 17, RNG_STREAM_DAMAGE);
    for (int i = 0; i < 1000; i++)
        assert_true (rng_next (&a) == rng_next (&b));
}

static int streams_differ (rng_t *a, rng_t *b)
{
    int same = 0;
    for (int i = 0; i < 64; i++)
        same += rng_next (a) == rng_next (b);
    return same == 0;
}

/* Changing any one part of the key gives an unrelated stream: not one of
 * 64 outputs coincides (a chance coincidence has probability 64 / 2^64). */
static void test_key_parts (void **state)
{
    (void) state;
    rng_t base, other;
    struct { uint64_t seed; const char *ev; uint32_t ep, st; } k[] = {
        {12346, "storm-a", 17, RNG_STREAM_DAMAGE},
        {12345, "storm-b", 17, RNG_STREAM_DAMAGE},
        {12345, "storm-a", 18, RNG_STREAM_DAMAGE},
        {12345, "storm-a", 17, RNG_STREAM_REPAIR},
        {12345, "storm-a", 17, RNG_STREAM_POLICY},
    };
    for (size_t i = 0; i < sizeof k / sizeof k[0]; i++) {
        rng_seed (&base, 12345, "storm-a", 17, RNG_STREAM_DAMAGE);
        rng_seed (&other, k[i].seed, k[i].ev, k[i].ep, k[i].st);
        assert_true (streams_differ (&base, &other));
    }
    /* Episode and stream are not interchangeable key parts. */
    rng_seed (&base, 1, "e", 2, 3);
    rng_seed (&other, 1, "e", 3, 2);
    assert_true (streams_differ (&base, &other));
    assert_true (rng_hash_str ("abc") != rng_hash_str ("abd"));
    /* FNV-1a 64 of "a" is a published test vector. */
    assert_true (rng_hash_str ("a") == 0xaf63dc4c8601ec8cULL);
}

/* 10^6 uniforms: all strictly inside (0, 1); the mean is within 5 standard
 * errors (sd 1/sqrt(12) / 1000) of 1/2. rng_range stays in [a, b). */
static void test_uniform (void **state)
{
    (void) state;
    rng_t r;
    rng_seed64 (&r, 7);
    const int n = 1000000;
    double sum = 0.0;
    for (int i = 0; i < n; i++) {
        double u = rng_uniform (&r);
        assert_true (u > 0.0 && u < 1.0);
        sum += u;
    }
    double se = 1.0 / sqrt (12.0 * n);
    assert_true (fabs (sum / n - 0.5) < 5.0 * se);
    for (int i = 0; i < 10000; i++) {
        double x = rng_range (&r, 2.0, 3.0);
        assert_true (x >= 2.0 && x < 3.0);
    }
    assert_true (rng_range (&r, 4.0, 4.0) == 4.0);
}

/* rng_below(10): chi-square over 10 cells from 10^5 draws, 9 degrees of
 * freedom, below 33.72 (the 1e-4 upper quantile). For n = 3 * 10^9 the
 * three thirds of the range must be equally likely; a 32-bit modulo
 * reduction would give them 0.47, 0.30 and 0.23 (values below
 * 2^32 - 3e9 are hit twice), a chi-square in the thousands. Threshold for
 * 2 degrees of freedom: 18.42. */
static void test_below (void **state)
{
    (void) state;
    rng_t r;
    rng_seed64 (&r, 99);
    uint32_t cnt[10] = {0};
    const int n = 100000;
    for (int i = 0; i < n; i++) {
        uint32_t v = rng_below (&r, 10);
        assert_true (v < 10);
        cnt[v]++;
    }
    double chi = 0.0, e = n / 10.0;
    for (int i = 0; i < 10; i++)
        chi += (cnt[i] - e) * (cnt[i] - e) / e;
    assert_true (chi < 33.72);

    uint32_t third[3] = {0};
    for (int i = 0; i < n; i++) {
        uint32_t v = rng_below (&r, 3000000000u);
        assert_true (v < 3000000000u);
        third[v / 1000000000u]++;
    }
    chi = 0.0;
    e = n / 3.0;
    for (int i = 0; i < 3; i++)
        chi += (third[i] - e) * (third[i] - e) / e;
    assert_true (chi < 18.42);
    assert_int_equal (rng_below (&r, 1), 0);
}

/* Normals: mean within 5 SE of 0 and variance within 5 SE of 1
 * (SE of the sample variance is sqrt(2/n)). */
static void test_normal (void **state)
{
    (void) state;
    rng_t r;
    rng_seed64 (&r, 3);
    const int n = 200000;
    double s = 0.0, s2 = 0.0;
    for (int i = 0; i < n; i++) {
        double z = rng_normal (&r);
        s += z;
        s2 += z * z;
    }
    double mean = s / n, var = s2 / n - mean * mean;
    assert_true (fabs (mean) < 5.0 / sqrt ((double) n));
    assert_true (fabs (var - 1.0) < 5.0 * sqrt (2.0 / n));
}

int main (void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test (test_same_key),
        cmocka_unit_test (test_key_parts),
        cmocka_unit_test (test_uniform),
        cmocka_unit_test (test_below),
        cmocka_unit_test (test_normal),
    };
    return cmocka_run_group_tests (tests, NULL, NULL);
}
