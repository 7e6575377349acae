/*
 * test_db_compare.c - the survey comparison in the database
 * (common/db_compare.c, schemas/006_survey.sql) against a real
 * PostgreSQL/PostGIS.
 *
 * A hand-built area of 5 one-line feeders (2 customer points each), a study
 * of 2 events x 2 configurations (0 coupled, 1 power-only) of 20 episodes,
 * whose per-feeder customer-hours and flooded customers follow formulas
 * below; 10 survey points, 8 of them on feeders 0-3 and 2 not joined.
 * Checked:
 *   - folding: storing the units twice (and a duplicate inside a batch)
 *     changes nothing; episodes of a worker without feeder values count in
 *     no denominator;
 *   - resil.feeder_vulnerability and resil.survey_feeders equal the values
 *     this file computes from the same formulas in C;
 *   - resil.survey_comparison equals an SQL recomputation over
 *     resil.survey_feeders (corr() for Pearson, a weighted formula, rank()
 *     turned into average ranks for Spearman), coverage = 8 / 10;
 *   - finalize twice gives identical rows; bad feeder fields are refused.
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdlib.h>

#include <cmocka.h>

#include "db.h"
#include "db_compare.h"
#include "testdb.h"
#include "testarea.h"

static char s_db[128], s_ci[4096];
static PGconn *s_conn;

#define SRID 32617
#define STUDY_ID "compare-test-00000000001"
#define N_EP 20
#define N_FEEDER 5
#define N_CUST (2 * N_FEEDER)
#define X0 330000.0
#define Y0 4690000.0
/* Event 1 x config 1, episodes OLD_FROM.. come from a worker that does not
 * fill the feeder fields. */
#define OLD_FROM 15

/* Customers of point c (feeder c / 2). */
static uint32_t cust_count (int c) { return (uint32_t) (1 + (c * 7) % 4); }
static uint32_t feeder_customers (int f) { return cust_count (2 * f) + cust_count (2 * f + 1); }

/* Feeder customer-hours of an episode: 0 on feeder f when (i + f + e) % 3
 * is 0, and on every feeder when i % 7 == 0 (nothing out at all). */
static double hours (int e, int c, int i, int f)
{
    if (i % 7 == 0 || (i + f + e) % 3 == 0)
        return 0.0;
    return 1.5 * (f + 1) * (f + 1) + 0.25 * i + 2.0 * c + 0.125 * e;
}

/* Flooded customer points of a coupled episode (sorted, distinct). */
static int flooded (int e, int i, uint32_t ids[2])
{
    if ((i + e) % 4 != 1)
        return 0;
    uint32_t a = (uint32_t) (i % N_CUST), b = (uint32_t) ((i + 3 + e) % N_CUST);
    ids[0] = a < b ? a : b;
    ids[1] = a < b ? b : a;
    return 2;
}

static area_t *make_area (void)
{
    area_t *a = area_new (3 * N_FEEDER, 2 * N_FEEDER, N_FEEDER, N_CUST, 1, 1);
    snprintf (a->name, sizeof a->name, "compare-area");
    a->srid = SRID;
    for (int f = 0; f < N_FEEDER; f++) {
        for (int k = 0; k < 3; k++) {
            a->node_x[3 * f + k] = X0 + 300.0 * k;
            a->node_y[3 * f + k] = Y0 + 500.0 * f;
        }
        a->feeder_root[f] = (uint32_t) (3 * f);
        for (int k = 0; k < 2; k++) {
            int e = 2 * f + k;
            a->edge_from[e] = (uint32_t) (3 * f + k);
            a->edge_to[e] = (uint32_t) (3 * f + k + 1);
            a->edge_kind[e] = KIND_PRIMARY;
            a->edge_overhead[e] = 1;
            a->edge_length[e] = 300;
            a->edge_feeder[e] = (uint32_t) f;
        }
        for (int k = 0; k < 2; k++) {
            int c = 2 * f + k;
            a->cust_node[c] = (uint32_t) (3 * f + 1 + k);
            a->cust_count[c] = cust_count (c);
            a->cust_x[c] = a->node_x[3 * f + 1 + k];
            a->cust_y[c] = a->node_y[3 * f + 1 + k] + 10;
        }
    }
    double box[4] = {X0 - 5000, Y0 - 5000, X0 + 5000, Y0 + 5000};
    memcpy (a->patch_box, box, sizeof box);
    a->depot_x[0] = X0;
    a->depot_y[0] = Y0;
    return a;
}

static void make_study (study_t *s, event_t ev[2])
{
    ta_study_init (s, "compare-test", STUDY_ID, 5, N_EP, 10, 2);
    snprintf (s->configs[0].name, sizeof s->configs[0].name, "coupled");
    snprintf (s->configs[1].name, sizeof s->configs[1].name, "power");
    s->configs[0].flood = true;
    memset (ev, 0, 2 * sizeof *ev);
    for (int e = 0; e < 2; e++) {
        event_alloc (&ev[e], 3, 1, 0);
        snprintf (ev[e].name, sizeof ev[e].name, e ? "second" : "first");
        ev[e].start_unix = 1700000000 + 86400 * e;
        for (int h = 0; h < 3; h++)
            ev[e].gust[h] = 25.0f;
    }
}

static Resil__UnitResult *make_unit (uint64_t id, int event, int config, int start, int count)
{
    Resil__UnitResult *u = calloc (1, sizeof *u);
    resil__unit_result__init (u);
    u->unit_id = id;
    u->study_id = strdup (STUDY_ID);
    u->event = (uint32_t) event;
    u->config = (uint32_t) config;
    u->worker = strdup ("test:1");
    u->n_episodes = (size_t) count;
    u->episodes = calloc ((size_t) count, sizeof *u->episodes);
    for (int k = 0; k < count; k++) {
        Resil__EpisodeResult *e = calloc (1, sizeof *e);
        resil__episode_result__init (e);
        int i = start + k;
        e->episode = (uint32_t) i;
        e->feeder_ids = calloc (N_FEEDER, sizeof (uint32_t));
        e->feeder_cust_hours = calloc (N_FEEDER, sizeof (double));
        for (int f = 0; f < N_FEEDER; f++) {
            double h = hours (event, config, i, f);
            if (h > 0) {
                e->feeder_ids[e->n_feeder_ids++] = (uint32_t) f;
                e->feeder_cust_hours[e->n_feeder_cust_hours++] = h;
                e->auc += h;
            }
        }
        if (event == 1 && config == 1 && i >= OLD_FROM)
            e->n_feeder_ids = e->n_feeder_cust_hours = 0;
        e->peak = e->auc / 4;
        e->duration = e->auc > 0 ? 4 : 0;
        e->n_trajectory = 1;
        e->trajectory = calloc (1, sizeof *e->trajectory);
        if (config == 0) {
            e->has_flood = 1;
            uint32_t ids[2];
            int n = flooded (event, i, ids);
            if (n) {
                e->flooded_customers = calloc (2, sizeof (uint32_t));
                memcpy (e->flooded_customers, ids, sizeof ids);
                e->n_flooded_customers = 2;
                e->flood_cust_peak = cust_count ((int) ids[0]) + cust_count ((int) ids[1]);
                e->flood_cust_auc = e->flood_cust_peak;
                e->flood_persistence_h = 1;
            }
        }
        u->episodes[k] = e;
    }
    return u;
}

/* Stores units as the collector does: db_store_units checks them, inserts
 * the episodes and folds the per-feeder values of the ones it inserted. */
static int store_all (Resil__UnitResult **units, size_t n, char *err, size_t err_len)
{
    const Resil__UnitResult *const *b = (const Resil__UnitResult *const *) units;
    return db_store_units (s_conn, b, n, NULL, err, err_len);
}

static int finalize (char *err, size_t err_len)
{
    if (db_finalize (s_conn, STUDY_ID, err, err_len) != 0)
        return -1;
    PGresult *r = PQexec (s_conn, "BEGIN");
    PQclear (r);
    int rc = db_compare_finalize (s_conn, STUDY_ID, err, err_len);
    r = PQexec (s_conn, rc == 0 ? "COMMIT" : "ROLLBACK");
    PQclear (r);
    return rc;
}

static int setup (void **state)
{
    (void) state;
    if (tu_db_open ("resil_test_db_compare", s_db, sizeof s_db, s_ci, sizeof s_ci, &s_conn) != 0)
        return -1;
    char err[512];
    area_t *a = make_area ();
    study_t s;
    event_t ev[2];
    make_study (&s, ev);
    int rc = db_store_study (s_conn, &s, a, ev, 2, err, sizeof err);
    if (rc != 0)
        fprintf (stderr, "db_store_study: %s\n", err);
    study_clear (&s);
    event_free (&ev[0]);
    event_free (&ev[1]);
    area_destroy (&a);
    /* Survey points: feeder 0 responses 1 0 1, feeder 1: 0, feeder 2:
     * 1 1 0 1; feeders 3 and 4 none; two points not joined (feeder NULL). */
    if (rc == 0)
        rc = tu_exec (s_ci,
                      "INSERT INTO resil.survey_points (area_id, point_id, response, feeder,"
                      " source, geom)"
                      " SELECT a.area_id, t.i - 1, t.r, t.f, 'test', ST_SetSRID (ST_MakePoint"
                      " (330000 + t.i, 4690000), 32617) FROM resil.areas a,"
                      " unnest (ARRAY[1, 0, 1, 0, 1, 1, 0, 1, 0.5, 1]::float8[],"
                      "  ARRAY[0, 0, 0, 1, 2, 2, 2, 2, NULL, NULL]::int[])"
                      " WITH ORDINALITY AS t (r, f, i) WHERE a.name = 'compare-area'");
    return rc;
}

static int teardown (void **state)
{
    (void) state;
    tu_db_close (s_db, &s_conn);
    return 0;
}

static void free_units (Resil__UnitResult **u, size_t n)
{
    for (size_t i = 0; i < n; i++)
        resil__unit_result__free_unpacked (u[i], NULL);
}

static char *folded (void)
{
    return tu_query_text (s_ci, "SELECT (SELECT count(*) FROM resil.episodes WHERE has_feeder_hours),"
                                " (SELECT string_agg (format ('%s/%s/%s:%s:%s', event_idx,"
                                "  config_idx, feeder, sum_cust_hours, sum_sq_cust_hours), ','"
                                "  ORDER BY event_idx, config_idx, feeder)"
                                "  FROM (SELECT event_idx, config_idx, feeder,"
                                "   trim_scale (sum (sum_cust_hours)) AS sum_cust_hours,"
                                "   trim_scale (sum (sum_sq_cust_hours)) AS sum_sq_cust_hours"
                                "   FROM resil.feeder_hours GROUP BY 1, 2, 3) h)");
}

static void test_store_once (void **state)
{
    (void) state;
    char err[512] = "";
    Resil__UnitResult *u[9];
    int n = 0;
    for (int e = 0; e < 2; e++)
        for (int c = 0; c < 2; c++) {
            u[n] = make_unit ((uint64_t) n + 1, e, c, 0, 10);
            n++;
            u[n] = make_unit ((uint64_t) n + 1, e, c, 10, 10);
            n++;
        }
    u[n++] = make_unit (1, 0, 0, 0, 10); /* a duplicate inside the batch */
    if (store_all (u, (size_t) n, err, sizeof err) != 0)
        fail_msg ("store: %s", err);
    char *first = folded ();
    /* 80 episodes less the 5 of the old worker that had customers out
     * (15..19 all have: none is a multiple of 7). */
    assert_true (strncmp (first, "75|", 3) == 0);
    for (int round = 0; round < 2; round++) {
        if (store_all (u, round ? (size_t) n : 1, err, sizeof err) != 0)
            fail_msg ("store again: %s", err);
        char *again = folded ();
        assert_string_equal (first, again);
        free (again);
    }
    free (first);
    free_units (u, (size_t) n);
}

/* Two collectors (two database sessions) storing the halves of a study
 * add into rows of their own and give the same sums as one; units stored
 * again through either add nothing. */
static void test_two_sessions (void **state)
{
    (void) state;
    char err[512] = "";
    Resil__UnitResult *u[8];
    int n = 0;
    for (int e = 0; e < 2; e++)
        for (int c = 0; c < 2; c++) {
            u[n] = make_unit ((uint64_t) n + 1, e, c, 0, 10);
            n++;
            u[n] = make_unit ((uint64_t) n + 1, e, c, 10, 10);
            n++;
        }
    const Resil__UnitResult *const *b = (const Resil__UnitResult *const *) u;
    if (db_store_units (s_conn, b, (size_t) n, NULL, err, sizeof err) != 0)
        fail_msg ("store: %s", err);
    char *one = folded ();
    assert_int_equal (tu_exec (s_ci, "DELETE FROM resil.feeder_hours; DELETE FROM resil.episodes"), 0);

    PGconn *other = db_connect (s_ci, err, sizeof err);
    assert_non_null (other);
    for (int k = 0; k < n; k++) /* interleaved: each session sees every group */
        if (db_store_units (k % 2 ? other : s_conn, b + k, 1, NULL, err, sizeof err) != 0)
            fail_msg ("store half: %s", err);
    char *two = folded ();
    assert_string_equal (one, two);
    assert_int_equal (tu_query_long (s_ci, "SELECT count (DISTINCT shard) FROM resil.feeder_hours"),
                      2);
    long rows = tu_query_long (s_ci, "SELECT count (*) FROM resil.feeder_hours");
    for (int round = 0; round < 2; round++)
        if (db_store_units (round ? other : s_conn, b, (size_t) n, NULL, err, sizeof err) != 0)
            fail_msg ("store again: %s", err);
    char *again = folded ();
    assert_string_equal (one, again);
    assert_int_equal (tu_query_long (s_ci, "SELECT count (*) FROM resil.feeder_hours"), rows);
    PQfinish (other);
    free (one);
    free (two);
    free (again);
    free_units (u, (size_t) n);
}

/* Expected pooled outage hours per customer of feeder f under config c,
 * from the formulas (over the episodes that carry feeder values). */
static double expect_outage (int c, int f, int event_only)
{
    double s = 0;
    int n = 0;
    for (int e = 0; e < 2; e++) {
        if (event_only >= 0 && e != event_only)
            continue;
        for (int i = 0; i < N_EP; i++) {
            if (e == 1 && c == 1 && i >= OLD_FROM)
                continue;
            s += hours (e, c, i, f);
            n++;
        }
    }
    return s / n / feeder_customers (f);
}

static double expect_flood (int f, int event_only)
{
    double s = 0;
    int n = 0;
    for (int e = 0; e < 2; e++) {
        if (event_only >= 0 && e != event_only)
            continue;
        for (int i = 0; i < N_EP; i++) {
            uint32_t ids[2];
            int k = flooded (e, i, ids);
            for (int j = 0; j < k; j++)
                if ((int) ids[j] / 2 == f)
                    s += cust_count ((int) ids[j]);
            n++;
        }
    }
    return s / n / feeder_customers (f);
}

static double q_double (const char *sql)
{
    char *t = tu_query_text (s_ci, sql);
    assert_non_null (t);
    double v = strtod (t, NULL);
    free (t);
    return v;
}

static int close_to (double a, double b)
{
    return fabs (a - b) <= 1e-12 * (fabs (b) > 1 ? fabs (b) : 1);
}

static void test_vulnerability (void **state)
{
    (void) state;
    char err[512] = "";
    if (finalize (err, sizeof err) != 0)
        fail_msg ("finalize: %s", err);
    /* Every feeder for every (event, config). */
    assert_int_equal (tu_query_long (s_ci, "SELECT count(*) FROM resil.feeder_vulnerability"),
                      2 * 2 * N_FEEDER);
    char sql[512];
    for (int e = 0; e < 2; e++)
        for (int c = 0; c < 2; c++)
            for (int f = 0; f < N_FEEDER; f++) {
                snprintf (sql, sizeof sql,
                          "SELECT outage_hours_per_customer FROM resil.feeder_vulnerability"
                          " WHERE event_idx = %d AND config_idx = %d AND feeder = %d", e, c, f);
                assert_true (close_to (q_double (sql), expect_outage (c, f, e)));
                snprintf (sql, sizeof sql,
                          "SELECT coalesce (flood_probability, -1) FROM"
                          " resil.feeder_vulnerability"
                          " WHERE event_idx = %d AND config_idx = %d AND feeder = %d", e, c, f);
                assert_true (close_to (q_double (sql), c == 0 ? expect_flood (f, e) : -1));
            }
    /* The sd of feeder 2, event 0, config 1 against a C two-pass sd. */
    double m = 0, ss = 0;
    for (int i = 0; i < N_EP; i++)
        m += hours (0, 1, i, 2) / N_EP;
    for (int i = 0; i < N_EP; i++)
        ss += (hours (0, 1, i, 2) - m) * (hours (0, 1, i, 2) - m);
    assert_true (close_to (q_double ("SELECT sd_cust_hours FROM resil.feeder_vulnerability"
                                     " WHERE event_idx = 0 AND config_idx = 1 AND feeder = 2"),
                           sqrt (ss / (N_EP - 1))));
    assert_int_equal (tu_query_long (s_ci, "SELECT n_episodes FROM resil.feeder_vulnerability"
                                           " WHERE event_idx = 1 AND config_idx = 1 AND feeder = 0"),
                      OLD_FROM);
}

static void test_survey_feeders (void **state)
{
    (void) state;
    /* outage rows for both configs, flood rows for the coupled one; 3
     * joined feeders each (0, 1, 2; feeder 3 and 4 have no points). */
    char *t = tu_query_text (s_ci, "SELECT config_idx, kind, string_agg (format ('%s:%s:%s',"
                                   " feeder, n_points, survey_rate), ' ' ORDER BY feeder)"
                                   " FROM resil.survey_feeders GROUP BY 1, 2 ORDER BY 1, 2");
    assert_string_equal (t, "0|flood|0:3:0.6666666666666666 1:1:0 2:4:0.75\n"
                            "0|outage|0:3:0.6666666666666666 1:1:0 2:4:0.75\n"
                            "1|outage|0:3:0.6666666666666666 1:1:0 2:4:0.75\n");
    free (t);
    char sql[512];
    for (int c = 0; c < 2; c++)
        for (int f = 0; f < 3; f++) {
            snprintf (sql, sizeof sql, "SELECT simulated FROM resil.survey_feeders WHERE"
                                       " config_idx = %d AND kind = 'outage' AND feeder = %d",
                      c, f);
            assert_true (close_to (q_double (sql), expect_outage (c, f, -1)));
        }
    for (int f = 0; f < 3; f++) {
        snprintf (sql, sizeof sql, "SELECT simulated FROM resil.survey_feeders WHERE"
                                   " config_idx = 0 AND kind = 'flood' AND feeder = %d", f);
        assert_true (close_to (q_double (sql), expect_flood (f, -1)));
    }
}

static void test_statistics_match_sql (void **state)
{
    (void) state;
    assert_int_equal (tu_query_long (s_ci, "SELECT count(*) FROM resil.survey_comparison"), 3);
    char *t = tu_query_text (s_ci, "SELECT config_idx, kind, n_points, n_joined, coverage,"
                                   " n_feeders FROM resil.survey_comparison ORDER BY 1, 2");
    assert_string_equal (t, "0|flood|10|8|0.8|3\n0|outage|10|8|0.8|3\n1|outage|10|8|0.8|3\n");
    free (t);
    /* Every statistic within 1e-12 of an SQL recomputation; count the
     * groups where all three agree. */
    long ok = tu_query_long (
        s_ci,
        "WITH f AS (SELECT config_idx, kind, n_points::float8 AS w, survey_rate AS x,"
        "  simulated AS y,"
        "  rank () OVER (PARTITION BY config_idx, kind ORDER BY survey_rate)"
        "   + (count (*) OVER (PARTITION BY config_idx, kind, survey_rate) - 1) / 2.0 AS rx,"
        "  rank () OVER (PARTITION BY config_idx, kind ORDER BY simulated)"
        "   + (count (*) OVER (PARTITION BY config_idx, kind, simulated) - 1) / 2.0 AS ry"
        "  FROM resil.survey_feeders),"
        " m AS (SELECT config_idx, kind, sum (w * x) / sum (w) AS mx, sum (w * y) / sum (w) AS my"
        "  FROM f GROUP BY 1, 2),"
        " s AS (SELECT config_idx, kind, corr (x, y) AS p, corr (rx::float8, ry::float8) AS sp,"
        "  sum (w * (x - mx) * (y - my)) / sqrt (sum (w * (x - mx) ^ 2) * sum (w * (y - my) ^ 2))"
        "   AS wp FROM f JOIN m USING (config_idx, kind) GROUP BY 1, 2)"
        " SELECT count (*) FROM s JOIN resil.survey_comparison c USING (config_idx, kind)"
        " WHERE abs (c.pearson - s.p) < 1e-12 AND abs (c.spearman - s.sp) < 1e-12"
        "  AND abs (c.weighted_pearson - s.wp) < 1e-12");
    assert_int_equal (ok, 3);
    /* The weighted and plain coefficients differ here (weights 3, 1, 4). */
    assert_true (tu_query_long (s_ci, "SELECT count(*) FROM resil.survey_comparison"
                                      " WHERE abs (weighted_pearson - pearson) > 1e-6") == 3);
}

static void test_finalize_again_identical (void **state)
{
    (void) state;
    const char *dump = "SELECT (SELECT string_agg (v::text, ',' ORDER BY event_idx, config_idx,"
                       " feeder) FROM resil.feeder_vulnerability v),"
                       " (SELECT string_agg (s::text, ',' ORDER BY config_idx, kind, feeder)"
                       "  FROM resil.survey_feeders s),"
                       " (SELECT string_agg (c::text, ',' ORDER BY config_idx, kind)"
                       "  FROM resil.survey_comparison c)";
    char *a = tu_query_text (s_ci, dump);
    char err[512];
    if (finalize (err, sizeof err) != 0)
        fail_msg ("finalize: %s", err);
    char *b = tu_query_text (s_ci, dump);
    assert_string_equal (a, b);
    free (a);
    free (b);
}

static void test_refused (void **state)
{
    (void) state;
    char err[512] = "";
    Resil__UnitResult *u = make_unit (99, 0, 1, 1, 1);
    const Resil__UnitResult *b[1] = {u};
    Resil__EpisodeResult *e = u->episodes[0];
    assert_true (e->n_feeder_ids >= 2);
    e->auc += 1.0;
    assert_int_equal (db_compare_check_units (b, 1, err, sizeof err), -1);
    assert_non_null (strstr (err, "auc"));
    e->auc -= 1.0;
    assert_int_equal (db_compare_check_units (b, 1, err, sizeof err), 0);
    uint32_t t = e->feeder_ids[0];
    e->feeder_ids[0] = e->feeder_ids[1];
    assert_int_equal (db_compare_check_units (b, 1, err, sizeof err), -1);
    assert_non_null (strstr (err, "ascending"));
    e->feeder_ids[0] = t;
    e->n_feeder_cust_hours--;
    assert_int_equal (db_compare_check_units (b, 1, err, sizeof err), -1);
    e->n_feeder_cust_hours++;
    e->feeder_cust_hours[0] = NAN;
    assert_int_equal (db_compare_check_units (b, 1, err, sizeof err), -1);
    assert_non_null (strstr (err, "finite"));
    resil__unit_result__free_unpacked (u, NULL);
}

int main (void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test (test_store_once),
        cmocka_unit_test (test_two_sessions),
        cmocka_unit_test (test_vulnerability),
        cmocka_unit_test (test_survey_feeders),
        cmocka_unit_test (test_statistics_match_sql),
        cmocka_unit_test (test_finalize_again_identical),
        cmocka_unit_test (test_refused),
    };
    return cmocka_run_group_tests (tests, setup, teardown);
}
