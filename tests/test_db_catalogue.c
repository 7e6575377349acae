/*
 * test_db_catalogue.c - the alignment rule of catalogue.h between an
 * event's weather window and its observed series, on a real
 * PostgreSQL/PostGIS (a fresh database, the synthetic tiny area):
 *   - observed first, weather second: a window that starts at or before the
 *     observed series and reaches through its peak is stored, and the
 *     loaded series sits on the weather clock (zeros before and after); a
 *     window starting after the observed series, one ending before its
 *     peak, or one off the hourly clock is refused naming both windows,
 *     and the stored row stays as it was;
 *   - weather first, observed second (catalogue_store_event): the same
 *     rule, the observed series may run past the weather end;
 *   - weather first, a curated series through the trigger of
 *     schemas/005_catalogue.sql (a re-curation): an aligned one loads
 *     placed, one whose peak falls after the weather is refused at load.
 * The placed series keeps the stored series' metrics (stats.h), an
 * invariant of the padding, checked against the stored obs_* columns.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <time.h>

#include <cmocka.h>

#include "catalogue.h"
#include "db.h"
#include "db_area.h"
#include "stats.h"
#include "synth.h"
#include "testdb.h"

static char s_db[128], s_ci[4096];
static PGconn *s_conn;
static area_t *s_area;
static int32_t s_id;

static int setup (void **state)
{
    (void) state;
    if (tu_db_open ("resil_test_db_catalogue", s_db, sizeof s_db, s_ci, sizeof s_ci, &s_conn) != 0)
        return -1;
    char err[1024];
    s_area = synth_area ("tiny", 5, err, sizeof err);
    if (!s_area || db_store_area (s_conn, s_area, &s_id, err, sizeof err) != 0) {
        fprintf (stderr, "setup: %s\n", err);
        return -1;
    }
    return 0;
}

static int teardown (void **state)
{
    (void) state;
    area_destroy (&s_area);
    tu_db_close (s_db, &s_conn);
    return 0;
}

static int64_t utc (int y, int mo, int d, int h, int mi)
{
    struct tm tm = {.tm_year = y - 1900, .tm_mon = mo - 1, .tm_mday = d, .tm_hour = h,
                    .tm_min = mi};
    return (int64_t) timegm (&tm);
}

/* Weather for the tiny area: gust 10 + hour + patch / 10 (distinct values
 * to check that the weather half is the one stored last). */
static int store_weather (const char *name, int64_t start, uint32_t hours, float base,
                          char *err, size_t err_len)
{
    event_t ev;
    assert_int_equal (event_alloc (&ev, hours, s_area->n_patches, 0), 0);
    snprintf (ev.name, sizeof ev.name, "%s", name);
    ev.start_unix = start;
    for (uint32_t h = 0; h < hours; h++)
        for (uint32_t p = 0; p < s_area->n_patches; p++)
            ev.gust[(size_t) h * s_area->n_patches + p] = base + (float) h + 0.1f * (float) p;
    int rc = catalogue_store_event (s_conn, s_id, &ev, "csv", "test", NULL, err, err_len);
    event_free (&ev);
    return rc;
}

static int store_observed (const char *name, int64_t start, const uint32_t *obs, uint32_t n,
                           char *err, size_t err_len)
{
    event_t ev;
    memset (&ev, 0, sizeof ev);
    snprintf (ev.name, sizeof ev.name, "%s", name);
    ev.start_unix = start;
    ev.n_observed = n;
    ev.observed = (uint32_t *) (uintptr_t) obs; /* the store only reads it */
    return catalogue_store_event (s_conn, s_id, &ev, NULL, NULL, "csv", err, err_len);
}

/* The event's stored row as text, to show that a refused store changed
 * nothing. */
static char *row_text (const char *name)
{
    char sql[512];
    snprintf (sql, sizeof sql,
              "SELECT start_time, n_hours, gust, observed, obs_start_time, obs_peak, obs_auc "
              "FROM resil.catalogue_events WHERE area_id = %d AND name = '%s'", (int) s_id, name);
    char *t = tu_query_text (s_ci, sql);
    assert_non_null (t);
    return t;
}

/* Loads name and checks start, hours, the placed observed series and that
 * its metrics are the stored obs_* columns. */
static void expect_loaded (const char *name, int64_t start, uint32_t hours, const uint32_t *want,
                           uint32_t n_want)
{
    char err[1024];
    event_t ev;
    bool weather = false;
    if (catalogue_load_event (s_conn, s_id, name, &ev, &weather, err, sizeof err) != 0)
        fail_msg ("%s", err);
    assert_true (weather);
    assert_int_equal (ev.start_unix, start);
    assert_int_equal (ev.n_hours, hours);
    assert_int_equal (ev.n_observed, n_want);
    for (uint32_t h = 0; h < n_want; h++)
        if (ev.observed[h] != want[h])
            fail_msg ("%s: observed[%u] = %u, want %u", name, h, ev.observed[h], want[h]);
    double peak, dur, auc;
    stats_observed_metrics (ev.observed, ev.n_observed, &peak, &dur, &auc);
    char sql[512];
    snprintf (sql, sizeof sql,
              "SELECT obs_peak, obs_duration, obs_auc FROM resil.catalogue_events "
              "WHERE area_id = %d AND name = '%s'", (int) s_id, name);
    char *t = tu_query_text (s_ci, sql), *p = t;
    assert_non_null (t);
    assert_true (strtod (p, &p) == peak);
    assert_true (strtod (p + 1, &p) == dur);
    assert_true (strtod (p + 1, &p) == auc);
    free (t);
    event_free (&ev);
}

static void expect_refused (int rc, const char *err, const char *const *needles)
{
    if (rc == 0)
        fail_msg ("stored, expected a refusal");
    for (; *needles; needles++)
        if (!strstr (err, *needles))
            fail_msg ("error \"%s\" lacks \"%s\"", err, *needles);
}

static void test_observed_then_weather (void **state)
{
    (void) state;
    char err[1024];
    /* Observed from 14Z, peak 9 at 16Z, 6 hours. */
    const uint32_t obs[6] = {3, 5, 9, 4, 2, 1};
    int64_t t14 = utc (2024, 6, 1, 14, 0);
    assert_int_equal (store_observed ("obsfirst", t14, obs, 6, err, sizeof err), 0);

    /* Weather 12Z-17Z: covers 14Z through the 16Z peak; the series
     * continues two hours past the weather (restoration). */
    int64_t t12 = utc (2024, 6, 1, 12, 0);
    if (store_weather ("obsfirst", t12, 6, 10.0f, err, sizeof err) != 0)
        fail_msg ("%s", err);
    const uint32_t placed[8] = {0, 0, 3, 5, 9, 4, 2, 1};
    expect_loaded ("obsfirst", t12, 6, placed, 8);
    char *before = row_text ("obsfirst");

    /* Weather from 15Z: the observed series starts before it. */
    int rc = store_weather ("obsfirst", utc (2024, 6, 1, 15, 0), 6, 30.0f, err, sizeof err);
    expect_refused (rc, err, (const char *const[]){"obsfirst", "2024-06-01T15:00Z",
                                                   "2024-06-01T14:00Z", "--start", NULL});
    /* Weather 12Z-15Z: ends before the 16Z peak. */
    rc = store_weather ("obsfirst", t12, 4, 30.0f, err, sizeof err);
    expect_refused (rc, err, (const char *const[]){"2024-06-01T12:00Z, 4 h",
                                                   "2024-06-01T14:00Z, 6 h",
                                                   "peak hour 2024-06-01T16:00Z",
                                                   "--start 2024-06-01T12:00Z --hours 8", NULL});
    /* Off the hourly clock by half an hour. */
    rc = store_weather ("obsfirst", utc (2024, 6, 1, 12, 30), 8, 30.0f, err, sizeof err);
    expect_refused (rc, err, (const char *const[]){"whole number of hours", "12:30Z", NULL});
    /* Each refusal left the row exactly as it was. */
    char *after = row_text ("obsfirst");
    assert_string_equal (before, after);
    free (after);
    free (before);

    /* The tightest window: 14Z-16Z, the peak its last hour. */
    if (store_weather ("obsfirst", t14, 3, 20.0f, err, sizeof err) != 0)
        fail_msg ("%s", err);
    expect_loaded ("obsfirst", t14, 3, obs, 6);
}

static void test_weather_then_observed (void **state)
{
    (void) state;
    char err[1024];
    int64_t t0 = utc (2024, 7, 1, 0, 0);
    if (store_weather ("wfirst", t0, 10, 12.0f, err, sizeof err) != 0)
        fail_msg ("%s", err);
    /* Observed 03Z-05Z: placed at hours 3-5 of the 10-hour window. */
    const uint32_t a[3] = {1, 7, 2};
    if (store_observed ("wfirst", utc (2024, 7, 1, 3, 0), a, 3, err, sizeof err) != 0)
        fail_msg ("%s", err);
    const uint32_t pa[10] = {0, 0, 0, 1, 7, 2, 0, 0, 0, 0};
    expect_loaded ("wfirst", t0, 10, pa, 10);
    char *before = row_text ("wfirst");

    /* An observed series from 23Z the day before: before the weather. */
    int rc = store_observed ("wfirst", utc (2024, 6, 30, 23, 0), a, 3, err, sizeof err);
    expect_refused (rc, err, (const char *const[]){"2024-07-01T00:00Z, 10 h",
                                                   "2024-06-30T23:00Z, 3 h", NULL});
    /* From 08Z with its peak at 10Z, the first hour after the weather. */
    const uint32_t late_peak[3] = {1, 1, 5};
    rc = store_observed ("wfirst", utc (2024, 7, 1, 8, 0), late_peak, 3, err, sizeof err);
    expect_refused (rc, err, (const char *const[]){"peak hour 2024-07-01T10:00Z", NULL});
    char *after = row_text ("wfirst");
    assert_string_equal (before, after);
    free (after);
    free (before);

    /* From 08Z with its peak at 08Z: stored, and it runs one hour past the
     * weather window, so the placed series has 11 hours. */
    const uint32_t early_peak[3] = {5, 1, 1};
    if (store_observed ("wfirst", utc (2024, 7, 1, 8, 0), early_peak, 3, err, sizeof err) != 0)
        fail_msg ("%s", err);
    const uint32_t pe[11] = {0, 0, 0, 0, 0, 0, 0, 0, 5, 1, 1};
    expect_loaded ("wfirst", t0, 10, pe, 11);
}

/* A curated row as outages.c writes it; the trigger carries it into the
 * catalogue without checking windows. */
static void put_curated (const char *name, const char *start, const char *observed, int n,
                         const char *peak_time, double peak, double dur, double auc)
{
    char sql[2048];
    snprintf (sql, sizeof sql,
              "DELETE FROM resil.curated_events WHERE area_id = %d AND name = '%s'; "
              "INSERT INTO resil.curated_events (area_id, event_no, name, start_time, n_hours, "
              "observed, obs_peak, obs_duration, obs_auc, peak_time, n_candidate_hours, "
              "artifact_hours, params) VALUES (%d, 0, '%s', '%s', %d, '%s', %g, %g, %g, '%s', "
              "%d, '{}', '{}')",
              (int) s_id, name, (int) s_id, name, start, n, observed, peak, dur, auc, peak_time, n);
    assert_int_equal (tu_exec (s_ci, sql), 0);
}

static void test_recuration_under_weather (void **state)
{
    (void) state;
    char err[1024];
    const char *name = "tiny-obs-20240801T0400Z";
    int64_t t0 = utc (2024, 8, 1, 2, 0);
    if (store_weather (name, t0, 8, 15.0f, err, sizeof err) != 0)
        fail_msg ("%s", err);
    /* Curated 04Z-09Z, peak at 06Z: inside the 02Z-09Z weather window. */
    put_curated (name, "2024-08-01 04:00Z", "{2,4,8,6,3,1}", 6, "2024-08-01 06:00Z", 8, 6, 24);
    const uint32_t p1[8] = {0, 0, 2, 4, 8, 6, 3, 1};
    expect_loaded (name, t0, 8, p1, 8);
    /* A re-curation with other parameters lengthens it, peak at 10Z, after
     * the weather: the study refuses it at load with both windows. */
    put_curated (name, "2024-08-01 04:00Z", "{2,4,8,6,3,1,9,2}", 8, "2024-08-01 10:00Z", 9, 8,
                 35);
    event_t ev;
    int rc = catalogue_load_event (s_conn, s_id, name, &ev, NULL, err, sizeof err);
    expect_refused (rc, err, (const char *const[]){name, "2024-08-01T02:00Z, 8 h",
                                                   "2024-08-01T04:00Z, 8 h",
                                                   "peak hour 2024-08-01T10:00Z",
                                                   "--start 2024-08-01T02:00Z --hours 10",
                                                   NULL});
    /* Weather for the suggested window fixes it. */
    if (store_weather (name, t0, 10, 15.0f, err, sizeof err) != 0)
        fail_msg ("%s", err);
    const uint32_t p2[10] = {0, 0, 2, 4, 8, 6, 3, 1, 9, 2};
    expect_loaded (name, t0, 10, p2, 10);
}

int main (void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test (test_observed_then_weather),
        cmocka_unit_test (test_weather_then_observed),
        cmocka_unit_test (test_recuration_under_weather),
    };
    return cmocka_run_group_tests (tests, setup, teardown);
}
