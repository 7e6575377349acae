/*
 * test_e2e_stopping.c - adaptive stopping end to end (spec field
 * "stopping"): the tiny study with a precision target runs through `resil
 * run` with one worker and with two; the stored episodes are the same bytes,
 * each cell stopped at a rung (32, 64, ..., 512), an easy cell (a storm that
 * fails nothing: every episode 0) stops at the first rung while a hard one
 * runs on, every cell holds exactly its first n episodes in episode order,
 * and resil.stopping states n and the reason by the broker's own rule,
 * recomputed here from the episodes (t(0.975, n-1) from a table).
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <sys/stat.h>
#include <cmocka.h>

#include "testutil.h"

static char s_dir[256], s_db[2][64], s_ci[2][1024];

static int setup (void **state)
{
    (void) state;
    snprintf (s_dir, sizeof s_dir, "/tmp/resil-stopping-%d", (int) getpid ());
    mkdir (s_dir, 0700);
    for (int i = 0; i < 2; i++) {
        char prefix[32];
        snprintf (prefix, sizeof prefix, "resil_stop%d", i);
        if (tu_db_create (prefix, s_db[i], sizeof s_db[i], s_ci[i], sizeof s_ci[i]) != 0)
            return -1;
    }
    return 0;
}

static int teardown (void **state)
{
    (void) state;
    for (int i = 0; i < 2; i++)
        tu_db_drop (s_db[i]);
    char cmd[300];
    snprintf (cmd, sizeof cmd, "rm -rf '%s'", s_dir);
    return system (cmd) == 0 ? 0 : -1;
}

static void s_run (const char *spec, int db, const char *workers)
{
    char log[4200], out[4200];
    snprintf (log, sizeof log, "%s/run%d.log", s_dir, db);
    snprintf (out, sizeof out, "%s/run%d.out", s_dir, db);
    char *argv[] = {"resil", "run", "--db", s_ci[db], "--workers", (char *) (uintptr_t) workers,
                    (char *) (uintptr_t) spec, NULL};
    int rc = tu_wait (tu_spawn (argv, log, out), 300);
    if (rc != 0) {
        tu_dump_file (out);
        tu_dump_file (log);
    }
    assert_int_equal (rc, 0);
}

static void test_stopping (void **state)
{
    (void) state;
    char spec[4200];
    snprintf (spec, sizeof spec, "%s/stop.json", s_dir);
    FILE *f = fopen (spec, "w");
    assert_non_null (f);
    fputs ("{\"name\": \"tiny-stop\", \"seed\": 20240601, \"episodes\": 512, \"unit_episodes\": 16,"
           " \"area\": {\"generator\": \"synthetic\", \"preset\": \"tiny\", \"seed\": 7},"
           " \"events\": [\"all\"],"
           " \"stopping\": {\"rel_half_width\": 0.25, \"metrics\": [\"auc\", \"peak\"], \"min\": 32},"
           " \"configs\": [{\"name\": \"reference\"}, {\"name\": \"criticality\","
           " \"policy\": \"criticality\"}]}\n", f);
    fclose (f);
    s_run (spec, 0, "1");
    s_run (spec, 1, "2");
    static const char *sql =
        "SELECT md5 (string_agg (format ('%s/%s/%s/%s/%s/%s', event_idx, config_idx, episode, "
        "peak, duration, auc), ',' ORDER BY event_idx, config_idx, episode)) || ' ' || count (*) "
        "FROM resil.episodes";
    char *a = tu_query_text (s_ci[0], sql), *b = tu_query_text (s_ci[1], sql);
    assert_non_null (a);
    assert_non_null (b);
    assert_string_equal (a, b);
    free (a);
    free (b);
    /* Each cell stored exactly its first n episodes, n a rung. */
    assert_int_equal (tu_query_long (s_ci[1], "SELECT count (*) FROM (SELECT event_idx, "
                                              "config_idx, count (*) AS n, max (episode) AS hi "
                                              "FROM resil.episodes GROUP BY 1, 2) c WHERE hi <> "
                                              "n - 1 OR n NOT IN (32, 64, 128, 256, 512)"),
                      0);
    /* resil.stopping agrees with the stored counts, and an easy cell (no
     * failures at all) stopped earlier than a hard one. */
    assert_int_equal (tu_query_long (s_ci[1], "SELECT count (*) FROM resil.stopping s JOIN "
                                              "(SELECT event_idx, config_idx, count (*) AS n FROM "
                                              "resil.episodes GROUP BY 1, 2) c USING (event_idx, "
                                              "config_idx) WHERE s.n <> c.n"),
                      0);
    assert_int_equal (tu_query_long (s_ci[1], "SELECT count (*) FROM resil.stopping"), 10);
    long easy = tu_query_long (s_ci[1], "SELECT min (n) FROM resil.stopping s WHERE NOT EXISTS "
                                        "(SELECT 1 FROM resil.episodes e WHERE e.event_idx = "
                                        "s.event_idx AND e.config_idx = s.config_idx AND "
                                        "e.auc > 0)");
    long hard = tu_query_long (s_ci[1], "SELECT max (n) FROM resil.stopping");
    assert_int_equal (easy, 32);
    assert_true (hard > easy);
    /* The reason by the rule, recomputed: a cell stopped for precision
     * meets it at n; one below max that had not would not have stopped;
     * one at max is 'max' exactly when it does not meet it. t(0.975, n-1)
     * for n = 32, 64, 128, 256, 512 (R's qt). */
    static const char *check =
        "WITH t (n, t) AS (VALUES (32, 2.039513), (64, 1.998341), (128, 1.978671), "
        " (256, 1.969348), (512, 1.964683)),"
        " m AS (SELECT event_idx, config_idx, count (*) AS n, avg (auc) AS ma, stddev_samp (auc)"
        "  AS sa, avg (peak) AS mp, stddev_samp (peak) AS sp FROM resil.episodes GROUP BY 1, 2),"
        " h AS (SELECT m.*, greatest (CASE WHEN sa = 0 THEN 0 WHEN ma = 0 THEN 'Infinity' ELSE"
        "  t.t * sa / sqrt (m.n) / abs (ma) END, CASE WHEN sp = 0 THEN 0 WHEN mp = 0 THEN"
        "  'Infinity' ELSE t.t * sp / sqrt (m.n) / abs (mp) END) AS w FROM m JOIN t USING (n))"
        " SELECT count (*) FROM h JOIN resil.stopping s USING (event_idx, config_idx)"
        " WHERE (s.reason = 'precision') <> (h.w <= 0.25 + 1e-9)"
        "  OR (s.reason = 'max' AND s.n <> 512) OR s.reason = 'incomplete'"
        "  OR (h.w < 'Infinity' AND abs (s.rel_half_width - h.w) > 1e-4)";
    assert_int_equal (tu_query_long (s_ci[1], check), 0);
    assert_true (tu_query_long (s_ci[1], "SELECT count (*) FROM resil.stopping WHERE reason = "
                                         "'precision' AND n > 32") >= 1);
    /* Running the study again does nothing new: each cell resumes where it
     * stopped. */
    s_run (spec, 1, "2");
    char *c = tu_query_text (s_ci[1], sql), *d = tu_query_text (s_ci[0], sql);
    assert_string_equal (c, d);
    free (c);
    free (d);
}

int main (void)
{
    const struct CMUnitTest tests[] = {cmocka_unit_test (test_stopping)};
    return cmocka_run_group_tests (tests, setup, teardown);
}
