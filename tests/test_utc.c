/*
 * test_utc.c - the project's one clock (util/utc.h): the grammar utc_parse
 * accepts and refuses, the calendar (leap years, month lengths, the leap
 * second), zones, every output form, flooring before 1970, and
 * days_from_civil against values computed independently (Python's
 * datetime.date differences and calendar.timegm, noted beside each).
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "utc.h"

#include <stdio.h>
#include <string.h>

/* A value utc_parse must leave alone when it refuses. */
#define UNTOUCHED ((int64_t) 0x5a5a5a5a5a5a5a5aLL)

/* utc_parse's result, or UNTOUCHED when it refused (and left *out so). */
static int64_t s_parse (const char *s, unsigned flags)
{
    int64_t t = UNTOUCHED;
    int rc = utc_parse (s, flags, &t);
    if (rc != 0) {
        assert_int_equal (rc, -1);
        assert_true (t == UNTOUCHED);
    }
    return t;
}

static void s_refused (const char *s, unsigned flags)
{
    int64_t t = s_parse (s, flags);
    if (t != UNTOUCHED)
        fail_msg ("\"%s\" was accepted as %lld", s, (long long) t);
}

static void s_accepted (const char *s, unsigned flags, int64_t want)
{
    int64_t t = s_parse (s, flags);
    if (t != want)
        fail_msg ("\"%s\": got %lld, want %lld%s", s, (long long) t, (long long) want,
                  t == UNTOUCHED ? " (refused)" : "");
}

/* 2023-03-03T05:00:00Z, calendar.timegm ((2023, 3, 3, 5, 0, 0)). */
#define T0503 1677819600LL

static void test_days_from_civil (void **state)
{
    (void) state;
    /* (datetime.date (y, m, d) - datetime.date (1970, 1, 1)).days */
    static const struct { int y, m, d; int64_t days; } known[] = {
        {1970, 1, 1, 0},        {1969, 12, 31, -1},     {2000, 2, 29, 11016},
        {2000, 3, 1, 11017},    {1900, 2, 28, -25509},  {1900, 3, 1, -25508},
        {1600, 1, 1, -135140},  {2400, 2, 29, 157113},  {1, 1, 1, -719162},
        {1000, 1, 1, -354285},  {2023, 3, 1, 19417},    {2024, 2, 29, 19782},
        {9999, 12, 31, 2932896},
        /* Year 0 (1 BC, a leap year): 0001-01-01 less 366 days, plus Jan
         * and Feb (31 + 29): 0000-03-01 = -719162 - 366 + 60. */
        {0, 3, 1, -719468},     {0, 1, 1, -719528},
    };
    for (size_t i = 0; i < sizeof known / sizeof known[0]; i++) {
        int64_t got = utc_days_from_civil (known[i].y, known[i].m, known[i].d);
        if (got != known[i].days)
            fail_msg ("%04d-%02d-%02d: got %lld, want %lld", known[i].y, known[i].m, known[i].d,
                      (long long) got, (long long) known[i].days);
    }
    /* Consecutive days are consecutive numbers over four whole centuries
     * and across both kinds of century year, with month lengths from a
     * table of our own. */
    static const int mdays[12] = {31, 28, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31};
    int64_t prev = utc_days_from_civil (1599, 12, 31);
    for (int y = 1600; y <= 2400; y++) {
        int leap = y % 400 == 0 || (y % 4 == 0 && y % 100 != 0);
        for (int m = 1; m <= 12; m++)
            for (int d = 1; d <= mdays[m - 1] + (m == 2 && leap); d++) {
                int64_t cur = utc_days_from_civil (y, m, d);
                if (cur != prev + 1)
                    fail_msg ("%04d-%02d-%02d is %lld, the day before %lld", y, m, d,
                              (long long) cur, (long long) prev);
                prev = cur;
            }
    }
}

static void test_leap_years (void **state)
{
    (void) state;
    assert_true (utc_valid (2024, 2, 29, 0, 0, 0));
    assert_false (utc_valid (2023, 2, 29, 0, 0, 0));
    assert_false (utc_valid (1900, 2, 29, 0, 0, 0)); /* divisible by 100 */
    assert_true (utc_valid (2000, 2, 29, 0, 0, 0));  /* by 400 */
    assert_false (utc_valid (2100, 2, 29, 0, 0, 0));
    assert_true (utc_valid (2400, 2, 29, 0, 0, 0));
    assert_true (utc_valid (2023, 2, 28, 0, 0, 0));
    assert_false (utc_valid (2024, 2, 30, 0, 0, 0));
    /* calendar.timegm ((2024, 2, 29, 12, 0, 0)) */
    s_accepted ("2024-02-29T12:00:00Z", 0, 1709208000LL);
    s_refused ("2023-02-29T12:00:00Z", 0);
    s_refused ("1900-02-29T12:00:00Z", 0);
    s_accepted ("2000-02-29T00:00:00Z", 0, 11016LL * 86400);
}

static void test_month_lengths (void **state)
{
    (void) state;
    static const int last[12] = {31, 28, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31};
    for (int m = 1; m <= 12; m++) {
        assert_true (utc_valid (2023, m, last[m - 1], 0, 0, 0));
        assert_false (utc_valid (2023, m, last[m - 1] + 1, 0, 0, 0));
        assert_true (utc_valid (2023, m, 1, 0, 0, 0));
        assert_false (utc_valid (2023, m, 0, 0, 0, 0));
    }
    assert_false (utc_valid (2023, 0, 1, 0, 0, 0));
    assert_false (utc_valid (2023, 13, 1, 0, 0, 0));
    assert_false (utc_valid (999, 12, 31, 0, 0, 0)); /* years 1000-9999 */
    assert_false (utc_valid (10000, 1, 1, 0, 0, 0));
    s_refused ("2023-02-31T00:00:00Z", 0);
    s_refused ("2023-02-30T00:00:00Z", 0);
    s_refused ("2023-04-31T00:00:00Z", 0);
    s_refused ("2023-06-31T00:00:00Z", 0);
    s_refused ("2023-09-31T00:00:00Z", 0);
    s_refused ("2023-11-31T00:00:00Z", 0);
    s_refused ("2023-00-10T00:00:00Z", 0);
    s_refused ("2023-13-10T00:00:00Z", 0);
    s_refused ("2023-03-00T00:00:00Z", 0);
    s_refused ("2023-03-32T00:00:00Z", 0);
    s_accepted ("2023-04-30T00:00:00Z", 0, (19417LL + 60) * 86400); /* 1 March + 31 + 29 days */
    s_accepted ("2023-03-31T00:00:00Z", 0, (19417LL + 30) * 86400);
}

static void test_clock_ranges (void **state)
{
    (void) state;
    assert_true (utc_valid (2023, 3, 3, 23, 59, 59));
    assert_false (utc_valid (2023, 3, 3, 24, 0, 0));
    assert_false (utc_valid (2023, 3, 3, -1, 0, 0));
    assert_false (utc_valid (2023, 3, 3, 12, 60, 0));
    assert_false (utc_valid (2023, 3, 3, 12, -1, 0));
    assert_false (utc_valid (2023, 3, 3, 12, 0, -1));
    s_refused ("2023-03-03T24:00:00Z", 0);
    s_refused ("2023-03-03T24Z", 0);
    s_refused ("2023-03-03T12:60Z", 0);
    s_refused ("2023-03-03T12:00:61Z", 0);
    s_accepted ("2023-03-03T23:59:59Z", 0, T0503 - 5 * 3600 + 86399);
}

/* 60 seconds only as 23:59:60, which unix time cannot tell from the next
 * day's midnight: 2016-12-31T23:59:60Z (a real leap second) reads as
 * calendar.timegm ((2017, 1, 1, 0, 0, 0)). */
static void test_leap_second (void **state)
{
    (void) state;
    assert_true (utc_valid (2016, 12, 31, 23, 59, 60));
    assert_false (utc_valid (2016, 12, 31, 23, 59, 61));
    assert_false (utc_valid (2016, 12, 31, 23, 58, 60));
    assert_false (utc_valid (2016, 12, 31, 22, 59, 60));
    assert_false (utc_valid (2016, 12, 31, 0, 0, 60));
    s_accepted ("2016-12-31T23:59:60Z", 0, 1483228800LL);
    s_accepted ("2016-12-31T23:59:59Z", 0, 1483228799LL);
    s_accepted ("2016-12-31T23:59:60.5Z", 0, 1483228800LL);
    s_refused ("2016-12-31T23:58:60Z", 0);
    s_refused ("2016-12-31T12:00:60Z", 0);
    int64_t t = UNTOUCHED;
    assert_int_equal (utc_from_civil (2016, 12, 31, 23, 59, 60, &t), 0);
    assert_true (t == 1483228800LL);
}

static void test_zones (void **state)
{
    (void) state;
    /* The same instant, 2023-03-03T05:00:00Z, in every zone spelling. */
    s_accepted ("2023-03-03T05:00:00Z", 0, T0503);
    s_accepted ("2023-03-03T05:00:00z", 0, T0503);
    s_accepted ("2023-03-03T05:00:00", 0, T0503); /* no zone: UTC */
    s_accepted ("2023-03-03T10:30:00+05:30", 0, T0503);
    s_accepted ("2023-03-03T10:30:00+0530", 0, T0503);
    s_accepted ("2023-03-03T10:00:00+05", 0, T0503);
    s_accepted ("2023-03-02T21:00:00-0800", 0, T0503);
    s_accepted ("2023-03-02T21:00:00-08:00", 0, T0503);
    s_accepted ("2023-03-02T21:00-08", 0, T0503);
    s_accepted ("2023-03-03T05:00:00+00:00", 0, T0503);
    s_accepted ("2023-03-03T05:00:00-00:00", 0, T0503);
    /* An offset across midnight and the year. */
    s_accepted ("2022-12-31T23:00:00-02:00", 0, 1672534800LL); /* timegm 2023-01-01 01:00 */
    /* Malformed zones. */
    s_refused ("2023-03-03T05:00:00+", 0);
    s_refused ("2023-03-03T05:00:00+5", 0);
    s_refused ("2023-03-03T05:00:00+5:30", 0);
    s_refused ("2023-03-03T05:00:00+05:", 0);
    s_refused ("2023-03-03T05:00:00+05:3", 0);
    s_refused ("2023-03-03T05:00:00+053", 0);
    s_refused ("2023-03-03T05:00:00+24:00", 0);
    s_refused ("2023-03-03T05:00:00+05:60", 0);
    s_refused ("2023-03-03T05:00:00+05:30x", 0);
    s_refused ("2023-03-03T05:00:00ZZ", 0);
    s_refused ("2023-03-03T05:00:00UTC", 0);
    s_refused ("2023-03-03T05:00:00 Z", 0);
}

static void test_zone_required (void **state)
{
    (void) state;
    s_refused ("2023-03-03T05:00:00", UTC_ZONE_REQUIRED);
    s_refused ("2023-03-03T05:00", UTC_ZONE_REQUIRED);
    s_refused ("2023-03-03 05", UTC_ZONE_REQUIRED);
    s_accepted ("2023-03-03T05:00:00Z", UTC_ZONE_REQUIRED, T0503);
    s_accepted ("2023-03-03T10:30:00+05:30", UTC_ZONE_REQUIRED, T0503);
    s_accepted ("2023-03-02T21:00:00-0800", UTC_ZONE_REQUIRED, T0503);
    s_accepted ("2023-03-03T05:00:00.250z", UTC_ZONE_REQUIRED, T0503);
}

static void test_separators_and_precision (void **state)
{
    (void) state;
    s_accepted ("2023-03-03 05:00:00Z", 0, T0503);
    s_accepted ("2023-03-03t05:00:00Z", 0, T0503);
    s_accepted ("2023-03-03T05Z", 0, T0503);
    s_accepted ("2023-03-03T05:00Z", 0, T0503);
    s_accepted ("2023-03-03T05:07Z", 0, T0503 + 7 * 60);
    s_accepted ("2023-03-03T05:07:09Z", 0, T0503 + 7 * 60 + 9);
    s_accepted ("1000-01-01T00:00:00Z", 0, -30610224000LL); /* the first accepted year */
    s_accepted ("9999-12-31T23:59:59Z", 0, 253402300799LL); /* and the last */
}

/* Fractions are accepted after seconds only, and dropped (not rounded). */
static void test_fractions (void **state)
{
    (void) state;
    s_accepted ("2023-03-03T05:00:00.5Z", 0, T0503);
    s_accepted ("2023-03-03T05:00:00,5Z", 0, T0503);
    s_accepted ("2023-03-03T05:00:00.999999999Z", 0, T0503);
    s_accepted ("2023-03-03T05:00:09.000001+00:00", 0, T0503 + 9);
    s_accepted ("2023-03-03T05:00:00.123456789012345678901234567890", 0, T0503);
    s_refused ("2023-03-03T05:00:00.Z", 0);
    s_refused ("2023-03-03T05:00:00.", 0);
    s_refused ("2023-03-03T05:00.5Z", 0);
    s_refused ("2023-03-03T05.5Z", 0);
    s_refused ("2023-03-03T05:00:00.5.5Z", 0);
    s_refused ("2023-03-03T05:00:00.-5Z", 0);
}

static void test_garbage (void **state)
{
    (void) state;
    int64_t t = UNTOUCHED;
    assert_int_equal (utc_parse (NULL, 0, &t), -1);
    assert_true (t == UNTOUCHED);
    assert_int_equal (utc_parse ("2023-03-03T05Z", 0, NULL), -1);
    static const char *bad[] = {
        "", "garbage", "2023-03-03", "2023-03-03T", "2023-03-03 ", "T05:00:00Z",
        "2023-3-03T05Z", "2023-03-3T05Z", "23-03-03T05Z", "20230303T05Z", "2023/03/03T05Z",
        "2023-03-03X05Z", "2023-03-03T5Z", "2023-03-03T05:0Z", "2023-03-03T05:00:0Z",
        " 2023-03-03T05Z", "2023-03-03T05Z ", "2023-03-03T05Z\n", "+2023-03-03T05Z",
        "-2023-03-03T05Z", "0999-12-31T23:59:59Z", "2023-03-03T05:00:00Z trailing",
        "2023-0a-03T05Z", "2023-03-03T0a:00Z", "2023-03-03T05::00Z", "2023-03-03TT05Z",
        "2023--03-03T05Z", "٢٠٢٣-03-03T05Z",
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++)
        s_refused (bad[i], 0);
}

/* Every prefix of a long valid time is refused, except those that are
 * themselves complete times of the grammar. */
static void test_truncated (void **state)
{
    (void) state;
    const char *full = "2023-03-03T10:30:00.25+05:30";
    static const size_t complete[] = {13, 16, 19, 21, 22, 25, 28}; /* T10 :30 :00 .2 .25 +05 +05:30 */
    char buf[64];
    for (size_t n = 0; n <= strlen (full); n++) {
        memcpy (buf, full, n);
        buf[n] = '\0';
        int ok = 0;
        for (size_t k = 0; k < sizeof complete / sizeof complete[0]; k++)
            ok |= complete[k] == n;
        int64_t t = s_parse (buf, 0);
        if (ok != (t != UNTOUCHED))
            fail_msg ("prefix \"%s\" was %s", buf, ok ? "refused" : "accepted");
    }
    s_accepted (full, 0, T0503);
}

static void test_from_civil (void **state)
{
    (void) state;
    int64_t t = UNTOUCHED;
    assert_int_equal (utc_from_civil (2023, 3, 3, 5, 0, 0, &t), 0);
    assert_true (t == T0503);
    assert_int_equal (utc_from_civil (1969, 12, 31, 23, 30, 0, &t), 0);
    assert_true (t == -1800);
    t = UNTOUCHED;
    assert_int_equal (utc_from_civil (999, 12, 31, 0, 0, 0, &t), -1);
    assert_true (t == UNTOUCHED);
    assert_int_equal (utc_from_civil (2023, 2, 29, 0, 0, 0, &t), -1);
    assert_true (t == UNTOUCHED);
    assert_int_equal (utc_from_civil (2023, 3, 3, 24, 0, 0, &t), -1);
    assert_true (t == UNTOUCHED);
}

static void s_format_is (int64_t t, utc_form_t form, const char *want)
{
    char buf[64];
    memset (buf, 'x', sizeof buf);
    const char *got = utc_format (t, form, buf, sizeof buf);
    assert_ptr_equal (got, buf);
    assert_string_equal (buf, want);
}

static void test_format (void **state)
{
    (void) state;
    s_format_is (T0503, UTC_ISO_SECONDS, "2023-03-03T05:00:00Z");
    s_format_is (T0503, UTC_ISO_MINUTES, "2023-03-03T05:00Z");
    s_format_is (T0503, UTC_SQL, "2023-03-03 05:00:00+00");
    s_format_is (T0503, UTC_COMPACT_HOUR, "20230303T05Z");
    s_format_is (T0503, UTC_COMPACT_MIN, "20230303T0500Z");
    /* Seconds and minutes below a form's precision are cut, not rounded. */
    int64_t t = T0503 + 59 * 60 + 59;
    s_format_is (t, UTC_ISO_SECONDS, "2023-03-03T05:59:59Z");
    s_format_is (t, UTC_ISO_MINUTES, "2023-03-03T05:59Z");
    s_format_is (t, UTC_SQL, "2023-03-03 05:59:59+00");
    s_format_is (t, UTC_COMPACT_HOUR, "20230303T05Z");
    s_format_is (t, UTC_COMPACT_MIN, "20230303T0559Z");
    /* Before 1970, and a leap day. */
    s_format_is (-1, UTC_ISO_SECONDS, "1969-12-31T23:59:59Z");
    s_format_is (-30610224000LL, UTC_ISO_SECONDS, "1000-01-01T00:00:00Z");
    s_format_is (1709208000LL, UTC_SQL, "2024-02-29 12:00:00+00");
    s_format_is (0, UTC_COMPACT_MIN, "19700101T0000Z");
}

static void test_format_buffer (void **state)
{
    (void) state;
    char buf[32];
    /* 20 characters and the NUL fit in 21, not in 20: then it is empty. */
    memset (buf, 'x', sizeof buf);
    assert_ptr_equal (utc_format (T0503, UTC_ISO_SECONDS, buf, 21), buf);
    assert_string_equal (buf, "2023-03-03T05:00:00Z");
    memset (buf, 'x', sizeof buf);
    utc_format (T0503, UTC_ISO_SECONDS, buf, 20);
    assert_string_equal (buf, "");
    memset (buf, 'x', sizeof buf);
    utc_format (T0503, UTC_COMPACT_HOUR, buf, 1);
    assert_string_equal (buf, "");
    /* No room at all: nothing is written. */
    memset (buf, 'x', sizeof buf);
    assert_ptr_equal (utc_format (T0503, UTC_ISO_SECONDS, buf, 0), buf);
    assert_int_equal (buf[0], 'x');
    assert_null (utc_format (T0503, UTC_ISO_SECONDS, NULL, 10));
}

/* What utc_format writes, utc_parse reads back, over a spread of times. */
static void test_round_trip (void **state)
{
    (void) state;
    for (int64_t t = -30610224000LL; t < 253402300799LL; t += 86400LL * 97 + 3607) {
        char buf[32];
        utc_format (t, UTC_ISO_SECONDS, buf, sizeof buf);
        int64_t back = s_parse (buf, UTC_ZONE_REQUIRED);
        if (back != t)
            fail_msg ("%lld -> \"%s\" -> %lld", (long long) t, buf, (long long) back);
        utc_format (t, UTC_SQL, buf, sizeof buf);
        assert_true (s_parse (buf, UTC_ZONE_REQUIRED) == t);
        utc_format (t, UTC_ISO_MINUTES, buf, sizeof buf);
        int64_t minute = t - ((t % 60) + 60) % 60;
        assert_true (s_parse (buf, UTC_ZONE_REQUIRED) == minute);
    }
}

static void test_floor_hour (void **state)
{
    (void) state;
    static const struct { int64_t t, want; } cases[] = {
        {0, 0},
        {1, 0},
        {3599, 0},
        {3600, 3600},
        {3601, 3600},
        {-1, -3600},
        {-3599, -3600},
        {-3600, -3600},
        {-3601, -7200},
        {T0503 + 3599, T0503},
        {-30610224000LL, -30610224000LL},
        {-30610224000LL - 1, -30610224000LL - 3600},
        {-1800, -3600}, /* 1969-12-31T23:30Z -> 23:00Z */
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        int64_t got = utc_floor_hour (cases[i].t);
        if (got != cases[i].want)
            fail_msg ("floor_hour (%lld) = %lld, want %lld", (long long) cases[i].t,
                      (long long) got, (long long) cases[i].want);
    }
}

int main (void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test (test_days_from_civil),
        cmocka_unit_test (test_leap_years),
        cmocka_unit_test (test_month_lengths),
        cmocka_unit_test (test_clock_ranges),
        cmocka_unit_test (test_leap_second),
        cmocka_unit_test (test_zones),
        cmocka_unit_test (test_zone_required),
        cmocka_unit_test (test_separators_and_precision),
        cmocka_unit_test (test_fractions),
        cmocka_unit_test (test_garbage),
        cmocka_unit_test (test_truncated),
        cmocka_unit_test (test_from_civil),
        cmocka_unit_test (test_format),
        cmocka_unit_test (test_format_buffer),
        cmocka_unit_test (test_round_trip),
        cmocka_unit_test (test_floor_hour),
    };
    return cmocka_run_group_tests (tests, NULL, NULL);
}
