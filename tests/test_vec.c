/*
 * test_vec.c - vec_reserve / VEC_RESERVE (util/vec.h): the capacity rule
 * (the larger of what is needed and twice the old capacity, at least 8),
 * nothing done when the capacity suffices, contents kept across growth,
 * and sizes that would overflow refused with the array and its capacity
 * untouched.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "vec.h"

#include <stdlib.h>
#include <string.h>

static void test_first_reserve (void **state)
{
    (void) state;
    double *v = NULL;
    size_t cap = 0;
    assert_int_equal (VEC_RESERVE (v, cap, 1), 0);
    assert_non_null (v);
    assert_int_equal (cap, 8);
    free (v);
    /* Asking for more than 8 at once gets exactly that. */
    v = NULL;
    cap = 0;
    assert_int_equal (VEC_RESERVE (v, cap, 100), 0);
    assert_non_null (v);
    assert_int_equal (cap, 100);
    free (v);
}

/* need <= cap changes nothing (not the pointer, not the capacity), also
 * when the pointer is NULL with cap 0 and nothing is needed. */
static void test_enough_already (void **state)
{
    (void) state;
    int *v = NULL;
    size_t cap = 0;
    assert_int_equal (VEC_RESERVE (v, cap, 0), 0);
    assert_null (v);
    assert_int_equal (cap, 0);
    assert_int_equal (VEC_RESERVE (v, cap, 10), 0);
    int *before = v;
    size_t cap_before = cap;
    for (size_t need = 0; need <= cap_before; need++) {
        assert_int_equal (VEC_RESERVE (v, cap, need), 0);
        assert_ptr_equal (v, before);
        assert_int_equal (cap, cap_before);
    }
    free (v);
}

/* One element at a time: the capacity doubles (8, 16, 32, ...), so a
 * thousand pushes reallocate 7 times, and what was stored stays. */
static void test_growth_by_one (void **state)
{
    (void) state;
    uint32_t *v = NULL;
    size_t n = 0, cap = 0, grows = 0;
    for (uint32_t i = 0; i < 1000; i++) {
        size_t old = cap;
        assert_int_equal (VEC_RESERVE (v, cap, n + 1), 0);
        if (cap != old) {
            grows++;
            assert_int_equal (cap, old ? old * 2 : 8);
        }
        assert_true (cap >= n + 1);
        v[n++] = i * 2654435761u;
    }
    assert_int_equal (cap, 1024);
    assert_int_equal (grows, 8); /* 8, 16, ..., 1024 */
    for (uint32_t i = 0; i < 1000; i++)
        assert_int_equal (v[i], i * 2654435761u);
    free (v);
}

/* A jump past twice the capacity fits what is needed; a small step past
 * it doubles; small capacities start at 8. */
static void test_capacity_rule (void **state)
{
    (void) state;
    static const struct { size_t cap, need, want; } cases[] = {
        {0, 1, 8},       {1, 2, 8},        {3, 4, 8},        {5, 6, 10},
        {8, 9, 16},      {8, 16, 16},      {8, 17, 17},      {8, 1000, 1000},
        {100, 101, 200}, {100, 200, 200},  {100, 201, 201},  {1000, 1001, 2000},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        size_t cap = cases[i].cap;
        char *v = cap ? malloc (cap) : NULL;
        if (cap)
            memset (v, 7, cap);
        assert_int_equal (vec_reserve (&v, &cap, cases[i].need, 1), 0);
        if (cap != cases[i].want)
            fail_msg ("cap %zu, need %zu: got %zu, want %zu", cases[i].cap, cases[i].need, cap,
                      cases[i].want);
        for (size_t k = 0; k < cases[i].cap; k++)
            assert_int_equal (v[k], 7);
        free (v);
    }
}

/* need * elem_size beyond SIZE_MAX: refused before any allocation, with
 * the pointer and capacity as they were, and the array still usable. */
static void test_overflow_refused (void **state)
{
    (void) state;
    uint64_t *v = NULL;
    size_t cap = 0;
    assert_int_equal (VEC_RESERVE (v, cap, 4), 0);
    v[0] = 42;
    uint64_t *before = v;
    size_t cap_before = cap;
    static const size_t needs[] = {SIZE_MAX / 8 + 1, SIZE_MAX / 4, SIZE_MAX / 2 + 1, SIZE_MAX};
    for (size_t i = 0; i < sizeof needs / sizeof needs[0]; i++) {
        assert_int_equal (VEC_RESERVE (v, cap, needs[i]), -1);
        assert_ptr_equal (v, before);
        assert_int_equal (cap, cap_before);
        assert_int_equal (v[0], 42);
    }
    /* Large elements: 2^60 elements of 32 bytes. */
    struct big { char b[32]; } *w = NULL;
    size_t wcap = 0;
    assert_int_equal (VEC_RESERVE (w, wcap, (size_t) 1 << 60), -1);
    assert_null (w);
    assert_int_equal (wcap, 0);
    /* The refusals changed nothing: the array grows as before. */
    assert_int_equal (VEC_RESERVE (v, cap, cap + 1), 0);
    assert_int_equal (v[0], 42);
    free (v);
}

int main (void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test (test_first_reserve),
        cmocka_unit_test (test_enough_already),
        cmocka_unit_test (test_growth_by_one),
        cmocka_unit_test (test_capacity_rule),
        cmocka_unit_test (test_overflow_refused),
    };
    return cmocka_run_group_tests (tests, NULL, NULL);
}
