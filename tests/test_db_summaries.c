/*
 * test_db_summaries.c - db_finalize against a real PostgreSQL/PostGIS:
 * known episodes go in, and every stored summary, ladder rung, hit count,
 * stabilisation point and sensitivity row is checked against a
 * recomputation written in SQL here (percentile_cont, avg, stddev_samp);
 * rerunning finalize gives identical rows.
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdlib.h>

#include <cmocka.h>

#include "db.h"
#include "testdb.h"

#define STUDY_ID "summ-test-000000000001"
#define EPISODES 70 /* rungs 32, 64 and the full 70 */

static char s_db[128], s_ci[4096];
static PGconn *s_conn;

static area_t *make_area (void)
{
    area_t *a = area_new (3, 2, 1, 2, 1, 1);
    snprintf (a->name, sizeof a->name, "summ-area");
    a->srid = 32617;
    for (int i = 0; i < 3; i++)
        a->node_x[i] = 1000 + 100 * i, a->node_y[i] = 2000;
    a->edge_from[0] = 0, a->edge_to[0] = 1;
    a->edge_from[1] = 1, a->edge_to[1] = 2;
    a->edge_kind[1] = KIND_SERVICE;
    a->edge_length[0] = a->edge_length[1] = 100;
    a->cust_node[0] = 1, a->cust_node[1] = 2;
    a->cust_count[0] = 10, a->cust_count[1] = 20;
    a->cust_x[0] = 1100, a->cust_x[1] = 1200;
    a->cust_y[0] = a->cust_y[1] = 2001;
    double box[4] = {0, 0, 5000, 5000};
    memcpy (a->patch_box, box, sizeof box);
    a->depot_x[0] = 900, a->depot_y[0] = 2000;
    return a;
}

/* Configurations 0 and 1 differ only in F (one family), 2 also in crews,
 * 3 differs only in F from 2 (a second family). */
static void make_study (study_t *s)
{
    memset (s, 0, sizeof *s);
    snprintf (s->name, sizeof s->name, "summ-test");
    snprintf (s->id, sizeof s->id, STUDY_ID);
    s->seed = 7;
    s->episodes = EPISODES;
    s->unit_episodes = 10;
    s->n_configs = 4;
    s->configs = calloc (4, sizeof *s->configs);
    for (int i = 0; i < 4; i++)
        config_defaults (&s->configs[i]);
    snprintf (s->configs[1].name, sizeof s->configs[1].name, "F=1.0");
    s->configs[1].fragility_factor = 1.0;
    snprintf (s->configs[2].name, sizeof s->configs[2].name, "six-crews");
    s->configs[2].crews = 6;
    snprintf (s->configs[3].name, sizeof s->configs[3].name, "six-crews F=0.6");
    s->configs[3].crews = 6;
    s->configs[3].fragility_factor = 0.6;
    s->ladder_tolerance = 0.08;
}

/* Event 0 observed 0 40 90 30 (peak 90, duration 3, AUC 160); event 1
 * observed all zero (ratio undefined); event 2 without observation. */
static void make_events (event_t ev[3])
{
    memset (ev, 0, 3 * sizeof *ev);
    uint32_t o0[4] = {0, 40, 90, 30};
    event_alloc (&ev[0], 4, 1, 4);
    memcpy (ev[0].observed, o0, sizeof o0);
    event_alloc (&ev[1], 2, 1, 2);
    event_alloc (&ev[2], 2, 1, 0);
    for (int e = 0; e < 3; e++) {
        snprintf (ev[e].name, sizeof ev[e].name, "ev%d", e);
        ev[e].start_unix = 1700000000 + 86400 * e;
    }
}

/* Deterministic values with ties (integers) and a spread that depends on
 * the group, so each group's statistics differ. */
static Resil__UnitResult *make_unit (uint64_t id, uint32_t event, uint32_t config,
                                     uint32_t start, uint32_t count)
{
    Resil__UnitResult *u = calloc (1, sizeof *u);
    resil__unit_result__init (u);
    u->unit_id = id;
    u->study_id = strdup (STUDY_ID);
    u->event = event;
    u->config = config;
    u->n_episodes = count;
    u->episodes = calloc (count, sizeof *u->episodes);
    for (uint32_t i = 0; i < count; i++) {
        Resil__EpisodeResult *e = calloc (1, sizeof *e);
        resil__episode_result__init (e);
        uint32_t k = start + i;
        uint32_t h = (k * 2654435761u + event * 97u + config * 31u) % 1000u;
        e->episode = k;
        e->peak = (double) ((h % 50) * (config + 1) + 20 * event);
        e->duration = (h % 7) * 0.5 + (config == 2 ? 1.25 : 0);
        e->auc = e->peak * e->duration / 3.0;
        if (event == 2)
            e->peak = e->duration = e->auc = 0; /* nothing failed */
        e->n_failed = h % 5;
        e->n_trajectory = 2;
        e->trajectory = calloc (2, sizeof *e->trajectory);
        u->episodes[i] = e;
    }
    return u;
}

static int setup (void **state)
{
    (void) state;
    if (tu_db_open ("resil_test_db_summaries", s_db, sizeof s_db, s_ci, sizeof s_ci, &s_conn) != 0)
        return -1;
    char err[512];
    area_t *a = make_area ();
    study_t s;
    event_t ev[3];
    make_study (&s);
    make_events (ev);
    int rc = db_store_study (s_conn, &s, a, ev, 3, err, sizeof err);
    if (rc != 0)
        fprintf (stderr, "%s\n", err);
    /* Episodes in units of 10, delivered in a scrambled order, with one unit
     * delivered twice: the order and duplicates must not matter. */
    uint64_t id = 0;
    for (uint32_t e = 0; rc == 0 && e < 3; e++)
        for (uint32_t c = 0; rc == 0 && c < 4; c++) {
            Resil__UnitResult *units[EPISODES / 10 + 1];
            size_t n = 0;
            for (uint32_t k = 0; k < EPISODES / 10; k++)
                units[n++] = make_unit (++id, e, c, ((k * 3) % 7) * 10, 10);
            units[n++] = make_unit (++id, e, c, 20, 10);
            rc = db_store_units (s_conn, (const Resil__UnitResult *const *) units, n, NULL, err,
                                 sizeof err);
            if (rc != 0)
                fprintf (stderr, "%s\n", err);
            for (size_t i = 0; i < n; i++)
                resil__unit_result__free_unpacked (units[i], NULL);
        }
    study_clear (&s);
    for (int e = 0; e < 3; e++)
        event_free (&ev[e]);
    area_destroy (&a);
    return rc;
}

static int teardown (void **state)
{
    (void) state;
    tu_db_close (s_db, &s_conn);
    return 0;
}

/* Every stored table of a study as text, for exact comparison. */
static char *all_summary_rows (void)
{
    return tu_query_text (
        s_ci,
        "SELECT 's', event_idx, config_idx, metric, n, mean, sd, p05, p50, p95, observed, ratio,"
        " strict_hit, pragmatic_hit FROM resil.summaries UNION ALL "
        "SELECT 'l', event_idx, config_idx, metric, n, mean, sd, p05, p50, p95, NULL, NULL,"
        " NULL, NULL FROM resil.ladders UNION ALL "
        "SELECT 'h', NULL, config_idx, metric, n_events, strict_hits, pragmatic_hits, NULL,"
        " NULL, NULL, NULL, NULL, NULL, NULL FROM resil.hit_counts UNION ALL "
        "SELECT 't', event_idx, config_idx, NULL, stable_from_n, tolerance, NULL, NULL, NULL,"
        " NULL, NULL, NULL, NULL, NULL FROM resil.stabilisation UNION ALL "
        "SELECT 'f', family, config_idx, metric, n_events, fragility_factor, mean_ratio, NULL,"
        " NULL, NULL, NULL, NULL, NULL, NULL FROM resil.sensitivity UNION ALL "
        "SELECT 'm', family, NULL, metric || ':' || coalesce(direction, '-'), NULL, NULL, NULL,"
        " NULL, NULL, NULL, NULL, NULL, monotone, NULL FROM resil.sensitivity_monotone UNION ALL "
        "SELECT 'i', event_idx, config_idx, metric, bootstrap_n, mean_lo, mean_hi, p05_lo, p05_hi,"
        " p95_lo, ratio_lo, ratio_hi, strict_share > 0.5, pragmatic_share > 0.5 FROM "
        "resil.summaries UNION ALL "
        "SELECT 'p', event_idx, config_idx, metric, n, mean_diff, sd_diff, ci_lo, ci_hi,"
        " unpaired_ci_lo, unpaired_ci_hi, NULL, excludes_zero, NULL FROM resil.paired_differences "
        "ORDER BY 1, 2, 3, 4, 5");
}

/* Per (event, config, metric, rung n) statistics recomputed in SQL from
 * the first n episodes by episode index; n = NULL means all episodes. */
#define SQL_RECOMPUTE                                                                          \
    "WITH v AS ("                                                                              \
    "  SELECT event_idx, config_idx, episode, 'peak' AS metric, peak AS x FROM resil.episodes" \
    "  UNION ALL SELECT event_idx, config_idx, episode, 'duration', duration FROM resil.episodes" \
    "  UNION ALL SELECT event_idx, config_idx, episode, 'auc', auc FROM resil.episodes),"     \
    " o AS (SELECT *, row_number () OVER (PARTITION BY event_idx, config_idx, metric"          \
    "  ORDER BY episode) AS k FROM v),"                                                       \
    " rungs AS (SELECT DISTINCT event_idx, config_idx, r AS n FROM resil.episodes,"            \
    "  unnest (ARRAY[32, 64, 128, 256, 512, 1000]) r"                                          \
    "  WHERE r < (SELECT count (*) FROM resil.episodes e2 WHERE e2.event_idx = episodes.event_idx" \
    "   AND e2.config_idx = episodes.config_idx)"                                              \
    "  UNION SELECT event_idx, config_idx, count (*) FROM resil.episodes GROUP BY 1, 2),"      \
    " r AS (SELECT o.event_idx, o.config_idx, o.metric, g.n, count (*) AS cnt, avg (x) AS mean," \
    "  stddev_samp (x) AS sd,"                                                                 \
    "  percentile_cont (0.05) WITHIN GROUP (ORDER BY x) AS p05,"                               \
    "  percentile_cont (0.50) WITHIN GROUP (ORDER BY x) AS p50,"                               \
    "  percentile_cont (0.95) WITHIN GROUP (ORDER BY x) AS p95"                                \
    "  FROM o JOIN rungs g ON g.event_idx = o.event_idx AND g.config_idx = o.config_idx"      \
    "  AND o.k <= g.n GROUP BY 1, 2, 3, 4)"

#define CLOSE(a, b) "(abs ((" a ") - (" b ")) <= 1e-9 * greatest (1, abs (" b ")))"

static void test_finalize_matches_sql (void **state)
{
    (void) state;
    char err[512] = "";
    if (db_finalize (s_conn, STUDY_ID, err, sizeof err) != 0)
        fail_msg ("db_finalize: %s", err);

    /* 3 events x 4 configs x 3 metrics, each with all 70 episodes. */
    assert_int_equal (tu_query_long (s_ci, "SELECT count (*) FROM resil.summaries"), 36);
    assert_int_equal (tu_query_long (s_ci, "SELECT count (*) FROM resil.summaries "
                                           "WHERE n <> 70"),
                      0);
    /* Summaries against SQL over all episodes. */
    long bad = tu_query_long (
        s_ci, SQL_RECOMPUTE
        " SELECT count (*) FROM (SELECT * FROM r WHERE n = 70) r"
        " FULL JOIN resil.summaries s USING (event_idx, config_idx, metric)"
        " WHERE s.n IS NULL OR r.cnt IS NULL OR s.n <> r.cnt OR NOT " CLOSE ("s.mean", "r.mean")
        " OR NOT " CLOSE ("coalesce (s.sd, 0)", "coalesce (r.sd, 0)")
        " OR NOT " CLOSE ("s.p05", "r.p05") " OR NOT " CLOSE ("s.p50", "r.p50")
        " OR NOT " CLOSE ("s.p95", "r.p95"));
    assert_int_equal (bad, 0);
    /* Ladders: rungs 32, 64, 70 for each group and metric, against SQL. */
    assert_int_equal (tu_query_long (s_ci, "SELECT count (*) FROM resil.ladders"), 36 * 3);
    bad = tu_query_long (
        s_ci, SQL_RECOMPUTE
        " SELECT count (*) FROM r FULL JOIN resil.ladders l USING (event_idx, config_idx,"
        " metric, n)"
        " WHERE l.n IS NULL OR r.cnt IS NULL OR r.cnt <> l.n OR NOT " CLOSE ("l.mean", "r.mean")
        " OR NOT " CLOSE ("coalesce (l.sd, 0)", "coalesce (r.sd, 0)")
        " OR NOT " CLOSE ("l.p05", "r.p05") " OR NOT " CLOSE ("l.p50", "r.p50")
        " OR NOT " CLOSE ("l.p95", "r.p95"));
    assert_int_equal (bad, 0);

    /* Observed values, ratios and hits from the events table. */
    bad = tu_query_long (
        s_ci,
        "SELECT count (*) FROM resil.summaries s JOIN resil.events e USING (study_id, event_idx)"
        " CROSS JOIN LATERAL (SELECT CASE s.metric WHEN 'peak' THEN e.obs_peak"
        "  WHEN 'duration' THEN e.obs_duration ELSE e.obs_auc END AS obs) o"
        " WHERE s.observed IS DISTINCT FROM o.obs"
        " OR s.ratio IS DISTINCT FROM (CASE WHEN o.obs <> 0 THEN s.mean / o.obs END)"
        " OR s.strict_hit IS DISTINCT FROM (o.obs BETWEEN s.p05 AND s.p95)"
        " OR s.pragmatic_hit IS DISTINCT FROM"
        "  (CASE WHEN o.obs <> 0 THEN s.mean / o.obs BETWEEN 0.5 AND 2 END)");
    assert_int_equal (bad, 0);
    /* The rule of stats_observed_metrics on 0 40 90 30. */
    char *t = tu_query_text (s_ci, "SELECT obs_peak, obs_duration, obs_auc FROM resil.events "
                                   "ORDER BY event_idx");
    assert_string_equal (t, "90|3|160\n0|0|0\n<null>|<null>|<null>\n");
    free (t);
    /* Not every hit is trivially true or false. */
    assert_true (tu_query_long (s_ci, "SELECT count (DISTINCT strict_hit) FROM resil.summaries "
                                      "WHERE strict_hit IS NOT NULL") >= 1);

    /* Hit counts: events with an observation (0 and 1) and the hits in
     * the summaries. */
    bad = tu_query_long (
        s_ci, "SELECT count (*) FROM resil.hit_counts h FULL JOIN ("
              " SELECT config_idx, metric, count (*) FILTER (WHERE observed IS NOT NULL) AS n,"
              " count (*) FILTER (WHERE strict_hit) AS s,"
              " count (*) FILTER (WHERE pragmatic_hit) AS p"
              " FROM resil.summaries GROUP BY 1, 2) x USING (config_idx, metric)"
              " WHERE h.n_events IS DISTINCT FROM x.n OR h.strict_hits IS DISTINCT FROM x.s"
              " OR h.pragmatic_hits IS DISTINCT FROM x.p");
    assert_int_equal (bad, 0);
    assert_int_equal (tu_query_long (s_ci, "SELECT min (n_events) FROM resil.hit_counts"), 2);

    /* Stabilisation: the smallest rung from which every rung's mean, p05
     * and p95 of all metrics stay within 8 % of the full count (zero full
     * values against 8 % of the metric's full mean). */
    bad = tu_query_long (
        s_ci,
        "WITH f AS (SELECT * FROM resil.ladders l WHERE n = (SELECT max (n) FROM resil.ladders m"
        "  WHERE m.event_idx = l.event_idx AND m.config_idx = l.config_idx)),"
        " ok AS (SELECT l.event_idx, l.config_idx, l.n, bool_and ("
        "  (CASE WHEN f.mean <> 0 THEN abs (l.mean - f.mean) <= 0.08 * abs (f.mean)"
        "   ELSE abs (l.mean) <= 0.08 * abs (f.mean) END) AND"
        "  (CASE WHEN f.p05 <> 0 THEN abs (l.p05 - f.p05) <= 0.08 * abs (f.p05)"
        "   ELSE abs (l.p05) <= 0.08 * abs (f.mean) END) AND"
        "  (CASE WHEN f.p95 <> 0 THEN abs (l.p95 - f.p95) <= 0.08 * abs (f.p95)"
        "   ELSE abs (l.p95) <= 0.08 * abs (f.mean) END)) AS good"
        "  FROM resil.ladders l JOIN f USING (event_idx, config_idx, metric)"
        "  GROUP BY 1, 2, 3),"
        " st AS (SELECT event_idx, config_idx, min (n) AS stable FROM ok o WHERE NOT EXISTS ("
        "  SELECT 1 FROM ok p WHERE p.event_idx = o.event_idx AND p.config_idx = o.config_idx"
        "  AND p.n >= o.n AND NOT p.good) GROUP BY 1, 2)"
        " SELECT count (*) FROM st FULL JOIN resil.stabilisation s USING (event_idx, config_idx)"
        " WHERE s.stable_from_n IS DISTINCT FROM st.stable OR s.tolerance <> 0.08");
    assert_int_equal (bad, 0);
    /* Event 2 is all zeros: stable from the first rung by the zero rule. */
    assert_int_equal (tu_query_long (s_ci, "SELECT max (stable_from_n) FROM resil.stabilisation "
                                           "WHERE event_idx = 2"),
                      32);

    /* Sensitivity: families 0 (configs 0, 1) and 2 (configs 3, 2 by F);
     * only event 0 has a defined ratio, so each mean ratio is its ratio. */
    t = tu_query_text (s_ci, "SELECT family, fragility_factor, config_idx, count (*) "
                             "FROM resil.sensitivity GROUP BY 1, 2, 3 ORDER BY 1, 2");
    assert_string_equal (t, "0|0.8|0|3\n0|1|1|3\n2|0.6|3|3\n2|0.8|2|3\n");
    free (t);
    bad = tu_query_long (
        s_ci, "SELECT count (*) FROM resil.sensitivity f JOIN resil.summaries s"
              " ON s.study_id = f.study_id AND s.config_idx = f.config_idx"
              " AND s.metric = f.metric AND s.event_idx = 0"
              " WHERE f.n_events <> 1 OR NOT " CLOSE ("f.mean_ratio", "s.ratio"));
    assert_int_equal (bad, 0);
    bad = tu_query_long (
        s_ci, "WITH p AS (SELECT family, metric, array_agg (mean_ratio ORDER BY fragility_factor)"
              "  AS r FROM resil.sensitivity GROUP BY 1, 2)"
              " SELECT count (*) FROM p JOIN resil.sensitivity_monotone m USING (family, metric)"
              " WHERE m.direction IS DISTINCT FROM (CASE WHEN r[2] > r[1] THEN 'increasing'"
              "  WHEN r[2] < r[1] THEN 'decreasing' ELSE 'constant' END)"
              " OR m.monotone IS DISTINCT FROM true");
    assert_int_equal (bad, 0);
    assert_int_equal (tu_query_long (s_ci, "SELECT count (*) FROM resil.sensitivity_monotone"),
                      6);
}


/* The 1-based order statistics (l, u) of the distribution-free 95 %
 * interval of the q-quantile of n values, by direct summation of the
 * binomial law (ci_quantile works in logarithms): 0 / n + 1 when there is
 * none. */
static void s_order_stats (int n, double q, int *l, int *u)
{
    double cdf = 0, pmf = pow (1 - q, n); /* P(B = 0) */
    *l = 0;
    *u = n + 1;
    for (int j = 0; j <= n; j++) {
        if (cdf <= 0.025)
            *l = j;
        if (cdf >= 0.975) {
            *u = j;
            return;
        }
        cdf += pmf;
        pmf *= (double) (n - j) / (j + 1) * q / (1 - q);
    }
}

/* Intervals and paired differences against SQL recomputations: the t
 * interval from avg and stddev_samp with t(0.975, 69) = 1.994945 (R's
 * qt), the order-statistic bounds as the l-th and u-th smallest value,
 * paired differences from a join on the episode index; the bootstrap
 * shares are shares and agree with the point decisions where those are
 * far from the boundary. */
static void test_intervals_match_sql (void **state)
{
    (void) state;
    char err[512] = "";
    if (db_finalize (s_conn, STUDY_ID, err, sizeof err) != 0)
        fail_msg ("db_finalize: %s", err);
    long bad = tu_query_long (
        s_ci, SQL_RECOMPUTE
        " SELECT count (*) FROM (SELECT * FROM r WHERE n = 70) r"
        " JOIN resil.summaries s USING (event_idx, config_idx, metric)"
        " WHERE (r.sd > 0 AND (abs (s.mean_lo - (r.mean - 1.994945 * r.sd / sqrt (70)))"
        "   > 2e-5 * r.sd OR abs (s.mean_hi - (r.mean + 1.994945 * r.sd / sqrt (70))) > 2e-5 * r.sd))"
        "  OR (r.sd = 0 AND (s.mean_lo <> r.mean OR s.mean_hi <> r.mean))");
    assert_int_equal (bad, 0);
    int l05, u05, l95, u95;
    s_order_stats (70, 0.05, &l05, &u05);
    s_order_stats (70, 0.95, &l95, &u95);
    assert_true (l05 == 0 && u05 == 8 && l95 == 63 && u95 == 71); /* by hand, see above */
    char sql[2048];
    snprintf (sql, sizeof sql,
              "WITH v AS (SELECT event_idx, config_idx, 'peak' AS metric, peak AS x FROM "
              "resil.episodes UNION ALL SELECT event_idx, config_idx, 'duration', duration FROM "
              "resil.episodes UNION ALL SELECT event_idx, config_idx, 'auc', auc FROM "
              "resil.episodes), a AS (SELECT event_idx, config_idx, metric, array_agg (x ORDER BY "
              "x) AS xs FROM v GROUP BY 1, 2, 3) SELECT count (*) FROM a JOIN resil.summaries s "
              "USING (event_idx, config_idx, metric) WHERE s.p05_lo IS NOT NULL OR s.p95_hi IS "
              "NOT NULL OR s.p05_hi IS DISTINCT FROM xs[%d] OR s.p95_lo IS DISTINCT FROM xs[%d]",
              u05, l95);
    assert_int_equal (tu_query_long (s_ci, sql), 0);
    /* Ratio bounds are the mean's over the observed value; shares are in
     * [0, 1], present exactly where there is an observation. */
    assert_int_equal (tu_query_long (s_ci, "SELECT count (*) FROM resil.summaries WHERE "
                                           "ratio IS NOT NULL AND (abs (ratio_lo - mean_lo / "
                                           "observed) > 1e-12 * abs (ratio_lo) OR abs (ratio_hi - "
                                           "mean_hi / observed) > 1e-12 * abs (ratio_hi))"),
                      0);
    assert_int_equal (tu_query_long (s_ci, "SELECT count (*) FROM resil.summaries WHERE "
                                           "(observed IS NULL) <> (strict_share IS NULL) OR "
                                           "strict_share < 0 OR strict_share > 1 OR "
                                           "pragmatic_share < 0 OR pragmatic_share > 1 OR "
                                           "(ratio IS NULL) <> (pragmatic_share IS NULL) OR "
                                           "(observed IS NOT NULL AND bootstrap_n <> 1000)"),
                      0);
    assert_int_equal (tu_query_long (s_ci, "SELECT count (*) FROM resil.summaries WHERE "
                                           "ratio BETWEEN 0.7 AND 1.4 AND ratio_lo > 0.5 AND "
                                           "ratio_hi < 2 AND pragmatic_share < 0.9"),
                      0);
    /* Paired differences against the reference (config 0), joined on the
     * episode index. */
    assert_int_equal (tu_query_long (s_ci, "SELECT count (*) FROM resil.paired_differences"),
                      3 * 3 * 3);
    bad = tu_query_long (
        s_ci,
        "WITH v AS (SELECT e.event_idx, e.config_idx, m.metric, (CASE m.metric WHEN 'peak' THEN "
        " e.peak - b.peak WHEN 'duration' THEN e.duration - b.duration ELSE e.auc - b.auc END) AS d"
        " FROM resil.episodes e JOIN resil.episodes b ON b.event_idx = e.event_idx AND"
        " b.episode = e.episode AND b.config_idx = 0 AND e.config_idx <> 0,"
        " (VALUES ('peak'), ('duration'), ('auc')) m (metric)),"
        " r AS (SELECT event_idx, config_idx, metric, count (*) AS n, avg (d) AS mean,"
        " stddev_samp (d) AS sd FROM v GROUP BY 1, 2, 3)"
        " SELECT count (*) FROM r FULL JOIN resil.paired_differences p USING (event_idx,"
        " config_idx, metric) WHERE p.n IS NULL OR r.n IS NULL OR p.n <> r.n OR p.baseline_idx <> 0"
        " OR NOT " CLOSE ("p.mean_diff", "r.mean")
        " OR (r.sd > 0 AND abs (p.ci_hi - p.ci_lo - 2 * 1.994945 * r.sd / sqrt (r.n)) > 4e-5 * r.sd)"
        " OR (r.sd = 0 AND p.ci_lo <> p.ci_hi)"
        " OR p.excludes_zero IS DISTINCT FROM (p.ci_lo > 0 OR p.ci_hi < 0)");
    assert_int_equal (bad, 0);
    /* The mean difference is the difference of the summaries' means. */
    assert_int_equal (tu_query_long (s_ci, "SELECT count (*) FROM resil.paired_differences p "
                                           "JOIN resil.summaries a USING (event_idx, config_idx, "
                                           "metric) JOIN resil.summaries b ON b.event_idx = "
                                           "p.event_idx AND b.config_idx = 0 AND b.metric = "
                                           "p.metric WHERE NOT " CLOSE ("p.mean_diff",
                                                                        "a.mean - b.mean")),
                      0);
}

static void test_finalize_again_identical (void **state)
{
    (void) state;
    char err[512] = "";
    char *first = all_summary_rows ();
    assert_non_null (first);
    if (db_finalize (s_conn, STUDY_ID, err, sizeof err) != 0)
        fail_msg ("second db_finalize: %s", err);
    char *second = all_summary_rows ();
    assert_non_null (second);
    assert_true (strlen (first) > 1000);
    assert_string_equal (first, second);
    free (first);
    free (second);
}

static void test_finalize_unknown_study (void **state)
{
    (void) state;
    char err[512] = "";
    assert_int_equal (db_finalize (s_conn, "no-such-study", err, sizeof err), -1);
    assert_non_null (strstr (err, "not stored"));
    assert_int_equal (PQtransactionStatus (s_conn), PQTRANS_IDLE);
}

int main (void)
{
    tu_base_conninfo ();
    const struct CMUnitTest tests[] = {
        cmocka_unit_test (test_finalize_matches_sql),
        cmocka_unit_test (test_intervals_match_sql),
        cmocka_unit_test (test_finalize_again_identical),
        cmocka_unit_test (test_finalize_unknown_study),
    };
    return cmocka_run_group_tests (tests, setup, teardown);
}
