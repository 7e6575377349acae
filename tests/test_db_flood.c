/*
 * test_db_flood.c - the flood side of the collector (common/db_flood.c,
 * schemas/003_flood.sql) against a real PostgreSQL/PostGIS: hand-made
 * coupled episodes with literal WKB footprints go in through
 * db_store_units; storing twice keeps one row; footprints are valid
 * MultiPolygons in the area's SRID and a bow-tie is repaired with
 * ST_MakeValid as documented; malformed input is refused whole; after
 * db_finalize the decile table, the overall rates and the frequency layer
 * equal an independent SQL recomputation (ntile, percentile_cont), and so
 * do the pooled deciles and rates of schemas/007_flood_pooled.sql (ntile
 * over all events of a configuration, ties by event then episode); the
 * views and resil.footprints_intersecting answer like direct queries; and
 * the printed report carries the per-event and then the pooled flood
 * tables, the same bytes twice.
 *
 * The study: event 0 x config 0 coupled (37 episodes, 9 with a flood
 * polygon, 5 of them with flooded customers), event 1 x config 0 coupled
 * with no flood at all, event 0 x config 1 power-only. Both events give
 * episode i the same power AUC, so pooling them makes cross-event ties at
 * every AUC value and the (event, episode) tie rule decides the deciles.
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdlib.h>

#include <cmocka.h>

#include "db.h"
#include "report.h"
#include "testutil.h"

static char s_db[128], s_ci[4096];
static PGconn *s_conn;

#define SRID 32617
#define STUDY_ID "flood-test-000000000001"
#define N_EP 37
#define N_CUST 20
#define X0 330000.0
#define Y0 4690000.0

/* One feeder of 6 buses in a line; 20 customer points 50 m apart along it. */
static area_t *make_area (void)
{
    area_t *a = area_new (6, 5, 1, N_CUST, 1, 1);
    snprintf (a->name, sizeof a->name, "flood-area");
    a->srid = SRID;
    for (int i = 0; i < 6; i++)
        a->node_x[i] = X0 + 200.0 * i, a->node_y[i] = Y0;
    for (int e = 0; e < 5; e++) {
        a->edge_from[e] = (uint32_t) e;
        a->edge_to[e] = (uint32_t) e + 1;
        a->edge_kind[e] = KIND_PRIMARY;
        a->edge_overhead[e] = 1;
        a->edge_length[e] = 200;
    }
    for (int c = 0; c < N_CUST; c++) {
        a->cust_node[c] = (uint32_t) (c / 4);
        a->cust_count[c] = (uint32_t) (1 + c % 3);
        a->cust_x[c] = X0 + 50.0 * c;
        a->cust_y[c] = Y0 + 10;
    }
    double box[4] = {X0 - 5000, Y0 - 5000, X0 + 5000, Y0 + 5000};
    memcpy (a->patch_box, box, sizeof box);
    a->depot_x[0] = X0;
    a->depot_y[0] = Y0;
    return a;
}

static void make_study (study_t *s, event_t ev[2])
{
    memset (s, 0, sizeof *s);
    snprintf (s->name, sizeof s->name, "flood-test");
    snprintf (s->id, sizeof s->id, "%s", STUDY_ID);
    s->seed = 5;
    s->episodes = N_EP;
    s->unit_episodes = 16;
    snprintf (s->area_source.generator, sizeof s->area_source.generator, "synthetic");
    snprintf (s->area_source.preset, sizeof s->area_source.preset, "tiny");
    s->n_configs = 2;
    s->configs = calloc (2, sizeof *s->configs);
    config_defaults (&s->configs[0]);
    config_defaults (&s->configs[1]);
    snprintf (s->configs[0].name, sizeof s->configs[0].name, "coupled");
    s->configs[0].flood = true;
    s->ladder_tolerance = 0.05;
    memset (ev, 0, 2 * sizeof *ev);
    for (int e = 0; e < 2; e++) {
        event_alloc (&ev[e], 3, 1, 0);
        snprintf (ev[e].name, sizeof ev[e].name, e ? "calm" : "storm");
        ev[e].start_unix = 1700000000 + 86400 * e;
        for (int h = 0; h < 3; h++)
            ev[e].gust[h] = e ? 5.0f : 25.0f;
    }
}

/* ---- WKB by hand (little-endian, ISO 2D) ----------------------------- */

static size_t put_u32 (uint8_t *b, uint32_t v)
{
    for (int i = 0; i < 4; i++)
        b[i] = (uint8_t) (v >> (8 * i));
    return 4;
}

static size_t put_f64 (uint8_t *b, double d)
{
    uint64_t u;
    memcpy (&u, &d, sizeof u);
    for (int i = 0; i < 8; i++)
        b[i] = (uint8_t) (u >> (8 * i));
    return 8;
}

/* A MultiPolygon of one polygon with one ring of n points (xy pairs). */
static size_t wkb_one_ring (uint8_t *b, const double *xy, uint32_t n)
{
    size_t o = 0;
    b[o++] = 1;
    o += put_u32 (b + o, 6);
    o += put_u32 (b + o, 1);
    b[o++] = 1;
    o += put_u32 (b + o, 3);
    o += put_u32 (b + o, 1);
    o += put_u32 (b + o, n);
    for (uint32_t i = 0; i < 2 * n; i++)
        o += put_f64 (b + o, xy[i]);
    return o;
}

/* Square of side `side` with its lower-left corner at (x, y), ccw. */
static size_t wkb_square (uint8_t *b, double x, double y, double side)
{
    double xy[10] = {x, y, x + side, y, x + side, y + side, x, y + side, x, y};
    return wkb_one_ring (b, xy, 5);
}

/* ---- Episodes ---------------------------------------------------------- */

static double power_auc (uint32_t i) { return 10.0 * (double) ((i * 7) % 11); }
static int area_pos (uint32_t i) { return i % 4 == 1; }
static int cust_pos (uint32_t i) { return i % 8 == 1; }
static double side_of (uint32_t i) { return 20.0 + i; }
#define BOWTIE_EP 5
#define BOWTIE_S 50.0

static int cmp_u32 (const void *a, const void *b)
{
    uint32_t x = *(const uint32_t *) a, y = *(const uint32_t *) b;
    return (x > y) - (x < y);
}

/* Fills the flood fields of episode i of the event-0 coupled group. */
static void fill_flood (Resil__EpisodeResult *e, uint32_t i)
{
    e->has_flood = 1;
    if (!area_pos (i))
        return;
    uint8_t buf[256];
    size_t len;
    double side = side_of (i);
    double x = X0 + 60.0 * i, y = Y0 - 100;
    if (i == BOWTIE_EP) {
        /* (0,0) (2,2) (2,0) (0,2): two triangles of area 1 crossing at (1,1). */
        double s = BOWTIE_S;
        double xy[10] = {x, y, x + 2 * s, y + 2 * s, x + 2 * s, y, x, y + 2 * s, x, y};
        len = wkb_one_ring (buf, xy, 5);
        e->flood_area_peak_m2 = 2 * s * s;
    } else {
        len = wkb_square (buf, x, y, side);
        e->flood_area_peak_m2 = side * side;
    }
    e->flood_peak_wkb.data = malloc (len);
    memcpy (e->flood_peak_wkb.data, buf, len);
    e->flood_peak_wkb.len = len;
    e->flood_persistence_h = 3 + i % 3;
    e->flood_area_auc_m2h = e->flood_area_peak_m2 * e->flood_persistence_h;
    e->flood_peak_hour = 2 + i % 5;
    if (cust_pos (i)) {
        e->flood_cust_peak = 2.0 + i;
        e->flood_cust_auc = 3.5 * e->flood_cust_peak;
        uint32_t ids[3] = {i % 20, (i + 3) % 20, (i * 2 + 7) % 20};
        qsort (ids, 3, sizeof ids[0], cmp_u32);
        e->flooded_customers = calloc (3, sizeof (uint32_t));
        size_t n = 0;
        for (int k = 0; k < 3; k++)
            if (n == 0 || ids[k] != e->flooded_customers[n - 1])
                e->flooded_customers[n++] = ids[k];
        e->n_flooded_customers = n;
    }
}

/* A unit of episodes start..start+count-1; coupled says whether it carries
 * flood fields (event 0: the pattern above; other events: no flood). */
static Resil__UnitResult *make_unit (uint64_t id, uint32_t event, uint32_t config,
                                     uint32_t start, uint32_t count, int coupled)
{
    Resil__UnitResult *u = calloc (1, sizeof *u);
    resil__unit_result__init (u);
    u->unit_id = id;
    u->study_id = strdup (STUDY_ID);
    u->event = event;
    u->config = config;
    u->worker = strdup ("test:1");
    u->n_episodes = count;
    u->episodes = calloc (count, sizeof *u->episodes);
    for (uint32_t k = 0; k < count; k++) {
        Resil__EpisodeResult *e = calloc (1, sizeof *e);
        resil__episode_result__init (e);
        uint32_t i = start + k;
        e->episode = i;
        e->auc = power_auc (i);
        e->peak = e->auc / 5;
        e->duration = e->auc > 0 ? 4 : 0;
        e->n_trajectory = 1;
        e->trajectory = calloc (1, sizeof *e->trajectory);
        if (coupled && event == 0)
            fill_flood (e, i);
        else if (coupled)
            e->has_flood = 1;
        u->episodes[k] = e;
    }
    return u;
}

static void free_unit (Resil__UnitResult *u)
{
    resil__unit_result__free_unpacked (u, NULL);
}

static int setup (void **state)
{
    (void) state;
    if (tu_db_create ("resil_test_db_flood", s_db, sizeof s_db, s_ci, sizeof s_ci) != 0)
        return -1;
    char err[512];
    s_conn = db_connect (s_ci, err, sizeof err);
    if (!s_conn || db_migrate (s_conn, err, sizeof err) != 0) {
        fprintf (stderr, "%s\n", err);
        return -1;
    }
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
    return rc;
}

static int teardown (void **state)
{
    (void) state;
    if (s_conn)
        PQfinish (s_conn);
    tu_db_drop (s_db);
    return 0;
}

static char *counts (void)
{
    return tu_query_text (s_ci, "SELECT (SELECT count(*) FROM resil.episodes),"
                                " (SELECT count(*) FROM resil.flood_episodes),"
                                " (SELECT count(*) FROM resil.flood_footprints),"
                                " (SELECT coalesce(sum(fid), 0) FROM resil.flood_footprints)");
}

static void test_store_once (void **state)
{
    (void) state;
    char err[512] = "";
    uint64_t n_new = 0;
    Resil__UnitResult *a = make_unit (1, 0, 0, 0, 16, 1);
    Resil__UnitResult *b = make_unit (2, 0, 0, 16, N_EP - 16, 1);
    Resil__UnitResult *c = make_unit (3, 1, 0, 0, N_EP, 1);
    Resil__UnitResult *p = make_unit (4, 0, 1, 0, N_EP, 0);
    Resil__UnitResult *dup = make_unit (1, 0, 0, 0, 16, 1);
    const Resil__UnitResult *batch[5] = {a, b, c, p, dup};
    if (db_store_units (s_conn, batch, 5, &n_new, err, sizeof err) != 0)
        fail_msg ("db_store_units: %s", err);
    assert_int_equal (n_new, 3 * N_EP);
    /* 9 episodes (1, 5, ..., 33) have a flood polygon. */
    char *first = counts ();
    char expect[128];
    snprintf (expect, sizeof expect, "%d|%d|9|", 3 * N_EP, 2 * N_EP);
    assert_true (strncmp (first, expect, strlen (expect)) == 0);
    /* Stored again, alone and in a batch: nothing changes, not even fid. */
    for (int round = 0; round < 2; round++) {
        if (db_store_units (s_conn, batch, round ? 5 : 1, &n_new, err, sizeof err) != 0)
            fail_msg ("db_store_units again: %s", err);
        assert_int_equal (n_new, 0);
        char *again = counts ();
        assert_string_equal (first, again);
        free (again);
    }
    free (first);
    /* The power-only configuration has no flood rows; metrics round-trip. */
    assert_int_equal (tu_query_long (s_ci, "SELECT count(*) FROM resil.flood_episodes "
                                           "WHERE config_idx = 1"),
                      0);
    char *t = tu_query_text (s_ci, "SELECT cust_peak, persistence_h, cust_auc, area_peak_m2, "
                                   "area_auc_m2h, peak_hour, flooded_customers "
                                   "FROM resil.flood_episodes WHERE event_idx = 0 AND episode "
                                   "IN (9, 10) ORDER BY episode");
    /* Episode 9: side 29, persistence 3, cust 11, ids {9, 12, 25 % 20 = 5}. */
    assert_string_equal (t, "11|3|38.5|841|2523|6|{5,9,12}\n0|0|0|0|0|<null>|{}\n");
    free (t);
    free_unit (a);
    free_unit (b);
    free_unit (c);
    free_unit (p);
    free_unit (dup);
}

static void test_footprints_valid (void **state)
{
    (void) state;
    assert_int_equal (tu_query_long (s_ci, "SELECT count(*) FROM resil.flood_footprints "
                                           "WHERE NOT ST_IsValid (geom) OR ST_SRID (geom) <> 32617 "
                                           "OR GeometryType (geom) <> 'MULTIPOLYGON'"),
                      0);
    /* Footprints exactly for the episodes with a flooded area. */
    assert_int_equal (tu_query_long (s_ci, "SELECT count(*) FROM resil.flood_episodes f FULL JOIN "
                                           "resil.flood_footprints p USING (study_id, event_idx, "
                                           "config_idx, episode) WHERE (f.area_peak_m2 > 0) IS "
                                           "DISTINCT FROM (p.fid IS NOT NULL)"),
                      0);
    /* Squares keep their area and shape; the peak hour comes along. */
    assert_int_equal (tu_query_long (s_ci, "SELECT count(*) FROM resil.flood_footprints p JOIN "
                                           "resil.flood_episodes f USING (study_id, event_idx, "
                                           "config_idx, episode) WHERE NOT p.repaired AND "
                                           "(abs (p.area_m2 - f.area_peak_m2) > 1e-6 OR "
                                           "p.peak_hour <> f.peak_hour)"),
                      0);
    char *t = tu_query_text (s_ci, "SELECT ST_Equals (geom, ST_GeomFromText ('MULTIPOLYGON((("
                                   "330540 4689900, 330569 4689900, 330569 4689929, "
                                   "330540 4689929, 330540 4689900)))', 32617)), repaired "
                                   "FROM resil.flood_footprints WHERE episode = 9");
    assert_string_equal (t, "t|f\n");
    free (t);
    /* The bow-tie: repaired into its two triangles, area 2 s^2. */
    t = tu_query_text (s_ci, "SELECT episode, ST_NumGeometries (geom), round (area_m2::numeric, 6) "
                             "FROM resil.flood_footprints WHERE repaired");
    char expect[64];
    snprintf (expect, sizeof expect, "%d|2|%.6f\n", BOWTIE_EP, 2 * BOWTIE_S * BOWTIE_S);
    assert_string_equal (t, expect);
    free (t);
}

static void test_bad_input_refused (void **state)
{
    (void) state;
    char err[512] = "";
    uint64_t n_new = 0;
    char *before = counts ();
    /* Units for event 1 x config 1, which holds nothing yet. */
    Resil__UnitResult *u = make_unit (20, 1, 1, 0, 2, 1);
    Resil__EpisodeResult *e = u->episodes[0];
    const Resil__UnitResult *batch[1] = {u};

    /* A ring that does not close. */
    double open_ring[10] = {X0, Y0, X0 + 10, Y0, X0 + 10, Y0 + 10, X0, Y0 + 10, X0, Y0 + 1};
    uint8_t buf[256];
    size_t len = wkb_one_ring (buf, open_ring, 5);
    e->flood_peak_wkb.data = malloc (len);
    memcpy (e->flood_peak_wkb.data, buf, len);
    e->flood_peak_wkb.len = len;
    e->flood_area_peak_m2 = 100;
    e->flood_peak_hour = 1;
    assert_int_equal (db_store_units (s_conn, batch, 1, &n_new, err, sizeof err), -1);
    assert_non_null (strstr (err, "ring not closed"));
    /* Trailing garbage. */
    open_ring[9] = Y0;
    len = wkb_one_ring (buf, open_ring, 5);
    e->flood_peak_wkb.data = realloc (e->flood_peak_wkb.data, len + 1);
    memcpy (e->flood_peak_wkb.data, buf, len);
    e->flood_peak_wkb.data[len] = 0;
    e->flood_peak_wkb.len = len + 1;
    assert_int_equal (db_store_units (s_conn, batch, 1, &n_new, err, sizeof err), -1);
    assert_non_null (strstr (err, "trailing"));
    e->flood_peak_wkb.len = len;
    /* A flooded area without a footprint. */
    e->flood_peak_wkb.len = 0;
    assert_int_equal (db_store_units (s_conn, batch, 1, &n_new, err, sizeof err), -1);
    assert_non_null (strstr (err, "no footprint"));
    e->flood_peak_wkb.len = len;
    /* Customer ids not ascending, then one the area does not have. */
    e->flooded_customers = calloc (2, sizeof (uint32_t));
    e->n_flooded_customers = 2;
    e->flooded_customers[0] = 3;
    e->flooded_customers[1] = 3;
    e->flood_cust_peak = 1;
    assert_int_equal (db_store_units (s_conn, batch, 1, &n_new, err, sizeof err), -1);
    assert_non_null (strstr (err, "ascending"));
    e->flooded_customers[1] = 999;
    assert_int_equal (db_store_units (s_conn, batch, 1, &n_new, err, sizeof err), -1);
    assert_non_null (strstr (err, "not a customer"));
    assert_int_equal (PQtransactionStatus (s_conn), PQTRANS_IDLE);
    /* A negative flood metric. */
    e->flooded_customers[1] = 4;
    e->flood_cust_auc = -1;
    assert_int_equal (db_store_units (s_conn, batch, 1, &n_new, err, sizeof err), -1);
    assert_non_null (strstr (err, "flood metric"));

    /* Nothing of any refused batch is stored, power rows included. */
    char *after = counts ();
    assert_string_equal (before, after);
    free (before);
    free (after);
    free_unit (u);
}

/* Rows of a query that differ between the stored table and a recomputation;
 * "0" when they agree. */
static void assert_zero (const char *sql)
{
    long n = tu_query_long (s_ci, sql);
    if (n != 0)
        fprintf (stderr, "mismatches %ld: %s\n", n, sql);
    assert_int_equal (n, 0);
}

#define CLOSE(a, b) "abs ((" a ") - (" b ")) > 1e-9 * greatest (1, abs (" b "))"

static void test_finalize_matches_sql (void **state)
{
    (void) state;
    char err[512] = "";
    if (db_finalize (s_conn, STUDY_ID, err, sizeof err) != 0)
        fail_msg ("db_finalize: %s", err);
    /* Deciles: 37 = 10 * 3 + 7, so deciles 1..7 hold 4 episodes, 8..10 hold 3. */
    char *t = tu_query_text (s_ci, "SELECT string_agg (n::text, ',' ORDER BY decile) "
                                   "FROM resil.flood_deciles WHERE event_idx = 0");
    assert_string_equal (t, "4,4,4,4,4,4,4,3,3,3\n");
    free (t);
    assert_zero ("WITH e AS (SELECT x.event_idx, x.config_idx, x.auc, f.cust_peak, f.area_peak_m2,"
                 "  f.cust_auc, ntile (10) OVER (PARTITION BY x.event_idx, x.config_idx"
                 "  ORDER BY x.auc, x.episode) AS decile FROM resil.episodes x"
                 "  JOIN resil.flood_episodes f USING (study_id, event_idx, config_idx, episode)),"
                 " r AS (SELECT event_idx, config_idx, decile, count (*) AS n,"
                 "  min (auc) AS lo, max (auc) AS hi,"
                 "  avg ((cust_peak > 0)::int::float8) AS pc, avg ((area_peak_m2 > 0)::int::float8) AS pa,"
                 "  avg (cust_auc) AS ma, avg (cust_peak) AS mp FROM e GROUP BY 1, 2, 3)"
                 " SELECT count (*) FROM r FULL JOIN resil.flood_deciles d"
                 "  USING (event_idx, config_idx, decile)"
                 " WHERE d.n IS DISTINCT FROM r.n OR r.n IS NULL OR d.power_auc_min <> r.lo"
                 "  OR d.power_auc_max <> r.hi OR " CLOSE ("d.p_any_cust", "r.pc")
                 "  OR " CLOSE ("d.p_any_area", "r.pa") " OR " CLOSE ("d.mean_cust_auc", "r.ma")
                 "  OR " CLOSE ("d.mean_cust_peak", "r.mp"));
    /* Overall rates and flood-positive (any flooded customer) statistics. */
    assert_zero ("WITH r AS (SELECT event_idx, config_idx, count (*) AS n,"
                 "  count (*) FILTER (WHERE cust_peak > 0) AS nc,"
                 "  count (*) FILTER (WHERE area_peak_m2 > 0) AS na, avg (cust_auc) AS ma,"
                 "  avg (cust_peak) FILTER (WHERE cust_peak > 0) AS pm,"
                 "  percentile_cont (0.5) WITHIN GROUP (ORDER BY cust_peak)"
                 "   FILTER (WHERE cust_peak > 0) AS pmed,"
                 "  percentile_cont (0.95) WITHIN GROUP (ORDER BY cust_peak)"
                 "   FILTER (WHERE cust_peak > 0) AS p95"
                 "  FROM resil.flood_episodes GROUP BY 1, 2)"
                 " SELECT count (*) FROM r FULL JOIN resil.flood_overall o"
                 "  USING (event_idx, config_idx)"
                 " WHERE o.n IS DISTINCT FROM r.n OR r.n IS NULL"
                 "  OR o.n_any_cust <> r.nc OR o.n_any_area <> r.na"
                 "  OR " CLOSE ("o.share_any_cust", "r.nc::float8 / r.n")
                 "  OR " CLOSE ("o.share_any_area", "r.na::float8 / r.n")
                 "  OR " CLOSE ("o.mean_cust_auc", "r.ma")
                 "  OR (o.pos_mean_cust_peak IS NULL) <> (r.pm IS NULL)"
                 "  OR " CLOSE ("o.pos_mean_cust_peak", "r.pm")
                 "  OR " CLOSE ("o.pos_median_cust_peak", "r.pmed")
                 "  OR " CLOSE ("o.pos_p95_cust_peak", "r.p95"));
    /* By hand: 5 of 37 with customers (peaks 3, 11, 19, 27, 35), 9 with area;
     * the calm event floods nothing and has no flood-positive statistics. */
    t = tu_query_text (s_ci, "SELECT event_idx, n, n_any_cust, n_any_area, pos_median_cust_peak,"
                             " pos_p95_cust_peak FROM resil.flood_overall ORDER BY 1");
    assert_string_equal (t, "0|37|5|9|19|33.4\n1|37|0|0|<null>|<null>\n");
    free (t);
    /* Frequency: customers x episodes counted directly with ANY. */
    assert_zero ("WITH r AS (SELECT f.event_idx, f.config_idx, c.cust_id, c.customers, c.geom,"
                 "  count (*) FILTER (WHERE c.cust_id = ANY (f.flooded_customers)) AS k,"
                 "  count (*) AS n FROM resil.flood_episodes f"
                 "  JOIN resil.studies s USING (study_id)"
                 "  JOIN resil.customers c ON c.area_id = s.area_id GROUP BY 1, 2, 3, 4, 5)"
                 " SELECT count (*) FROM (SELECT * FROM r WHERE k > 0) r"
                 "  FULL JOIN resil.flood_frequency q USING (event_idx, config_idx, cust_id)"
                 " WHERE q.n_flooded IS DISTINCT FROM r.k OR r.k IS NULL"
                 "  OR q.n_episodes <> r.n OR q.customers <> r.customers"
                 "  OR " CLOSE ("q.share", "r.k::float8 / r.n")
                 "  OR NOT ST_Equals (q.geom, r.geom) OR ST_SRID (q.geom) <> 32617");
    /* By hand: customers 1, 5, 9 and 17 are flooded twice (2/37 >= 5 %). */
    t = tu_query_text (s_ci, "SELECT string_agg (cust_id::text, ',' ORDER BY cust_id) "
                             "FROM resil.v_customers_flooded_5pct");
    assert_string_equal (t, "1,5,9,17\n");
    free (t);

    /* Pooled over both events of the coupled configuration: 74 = 10 * 7 + 4
     * episodes, so deciles 1..4 hold 8 and 5..10 hold 7; the power-only
     * configuration has no pooled rows. */
    t = tu_query_text (s_ci, "SELECT config_idx, string_agg (n::text, ',' ORDER BY decile) "
                             "FROM resil.flood_deciles_pooled GROUP BY 1 ORDER BY 1");
    assert_string_equal (t, "0|8,8,8,8,7,7,7,7,7,7\n");
    free (t);
#define POOLED_RECOMPUTED(order)                                                               \
    "WITH e AS (SELECT x.config_idx, f.cust_peak, f.area_peak_m2, f.cust_auc,"                 \
    "  ntile (10) OVER (PARTITION BY x.config_idx ORDER BY " order ") AS decile"               \
    "  FROM resil.episodes x"                                                                  \
    "  JOIN resil.flood_episodes f USING (study_id, event_idx, config_idx, episode)),"         \
    " r AS (SELECT config_idx, decile, count (*) AS n,"                                        \
    "  avg ((cust_peak > 0)::int::float8) AS pc, avg ((area_peak_m2 > 0)::int::float8) AS pa," \
    "  avg (cust_auc) AS ma, avg (cust_peak) AS mp FROM e GROUP BY 1, 2)"                      \
    " SELECT count (*) FROM r FULL JOIN resil.flood_deciles_pooled d"                          \
    "  USING (config_idx, decile)"                                                             \
    " WHERE d.n IS DISTINCT FROM r.n OR r.n IS NULL OR " CLOSE ("d.p_any_cust", "r.pc")        \
    "  OR " CLOSE ("d.p_any_area", "r.pa") " OR " CLOSE ("d.mean_cust_auc", "r.ma")            \
    "  OR " CLOSE ("d.mean_cust_peak", "r.mp")
    assert_zero (POOLED_RECOMPUTED ("x.auc, x.event_idx, x.episode"));
    /* The tie rule matters here: with the calm event's episodes first in
     * each tie, storm episode 5 (power AUC 20, pooled ranks 15-20 with
     * the boundary after 16) moves from decile 2 to 3, so the check above
     * would catch a finalize that broke ties some other way. */
    assert_true (tu_query_long (s_ci, POOLED_RECOMPUTED ("x.auc, x.event_idx DESC, x.episode")) >
                 0);
    /* Pooled overall rates, recomputed over all events of a configuration. */
    assert_zero ("WITH r AS (SELECT config_idx, count (*) AS n,"
                 "  count (*) FILTER (WHERE cust_peak > 0) AS nc,"
                 "  count (*) FILTER (WHERE area_peak_m2 > 0) AS na, avg (cust_auc) AS ma,"
                 "  avg (cust_peak) FILTER (WHERE cust_peak > 0) AS pm,"
                 "  percentile_cont (0.5) WITHIN GROUP (ORDER BY cust_peak)"
                 "   FILTER (WHERE cust_peak > 0) AS pmed,"
                 "  percentile_cont (0.95) WITHIN GROUP (ORDER BY cust_peak)"
                 "   FILTER (WHERE cust_peak > 0) AS p95"
                 "  FROM resil.flood_episodes GROUP BY 1)"
                 " SELECT count (*) FROM r FULL JOIN resil.flood_overall_pooled o"
                 "  USING (config_idx)"
                 " WHERE o.n IS DISTINCT FROM r.n OR r.n IS NULL"
                 "  OR o.n_any_cust <> r.nc OR o.n_any_area <> r.na"
                 "  OR " CLOSE ("o.share_any_cust", "r.nc::float8 / r.n")
                 "  OR " CLOSE ("o.share_any_area", "r.na::float8 / r.n")
                 "  OR " CLOSE ("o.mean_cust_auc", "r.ma")
                 "  OR (o.pos_mean_cust_peak IS NULL) <> (r.pm IS NULL)"
                 "  OR " CLOSE ("o.pos_mean_cust_peak", "r.pm")
                 "  OR " CLOSE ("o.pos_median_cust_peak", "r.pmed")
                 "  OR " CLOSE ("o.pos_p95_cust_peak", "r.p95"));
    /* By hand: the calm event adds 37 episodes and no flood, so the storm's
     * 5 and 9 positives are now out of 74 and its peaks unchanged. */
    t = tu_query_text (s_ci, "SELECT config, n, n_any_cust, n_any_area, pos_median_cust_peak,"
                             " pos_p95_cust_peak FROM resil.v_flood_overall_pooled");
    assert_string_equal (t, "coupled|74|5|9|19|33.4\n");
    free (t);
    assert_int_equal (tu_query_long (s_ci, "SELECT count(*) FROM resil.v_flood_deciles_pooled "
                                           "WHERE config = 'coupled'"),
                      10);

    /* Finalizing again gives the same rows. */
    const char *q = "SELECT event_idx, config_idx, decile, n, p_any_cust, p_any_area, "
                    "mean_cust_auc, mean_cust_peak FROM resil.flood_deciles ORDER BY 1, 2, 3";
    const char *qp = "SELECT config_idx, decile, n, p_any_cust, p_any_area, mean_cust_auc, "
                     "mean_cust_peak FROM resil.flood_deciles_pooled ORDER BY 1, 2";
    char *d1 = tu_query_text (s_ci, q), *p1 = tu_query_text (s_ci, qp);
    if (db_finalize (s_conn, STUDY_ID, err, sizeof err) != 0)
        fail_msg ("db_finalize again: %s", err);
    char *d2 = tu_query_text (s_ci, q), *p2 = tu_query_text (s_ci, qp);
    assert_string_equal (d1, d2);
    assert_string_equal (p1, p2);
    free (d1);
    free (d2);
    free (p1);
    free (p2);
    assert_int_equal (tu_query_long (s_ci, "SELECT count(*) FROM resil.flood_overall_pooled"), 1);
    assert_int_equal (tu_query_long (s_ci, "SELECT count(*) FROM resil.flood_frequency"), 10);
}

static void test_views_and_function (void **state)
{
    (void) state;
    assert_int_equal (tu_query_long (s_ci, "SELECT count(*) FROM resil.v_flood_footprints "
                                           "WHERE event = 'storm' AND config = 'coupled'"),
                      9);
    /* A box over the first 400 m: the same footprints as a direct query,
     * whether the box has no SRID, the study's, or WGS 84. */
    const char *box = "ST_MakeEnvelope (329990, 4689850, 330450, 4690200)";
    char sql[1024];
    snprintf (sql, sizeof sql,
              "SELECT string_agg (episode::text, ',' ORDER BY episode) FROM "
              "resil.flood_footprints WHERE ST_Intersects (geom, ST_SetSRID (%s, 32617))",
              box);
    char *direct = tu_query_text (s_ci, sql);
    assert_string_equal (direct, "1,5\n");
    for (int i = 0; i < 3; i++) {
        char g[256];
        if (i == 0)
            snprintf (g, sizeof g, "%s", box);
        else if (i == 1)
            snprintf (g, sizeof g, "ST_SetSRID (%s, 32617)", box);
        else
            snprintf (g, sizeof g, "ST_Transform (ST_SetSRID (%s, 32617), 4326)", box);
        snprintf (sql, sizeof sql,
                  "SELECT string_agg (episode::text, ',' ORDER BY episode) FROM "
                  "resil.footprints_intersecting (%s)",
                  g);
        char *t = tu_query_text (s_ci, sql);
        assert_string_equal (t, direct);
        free (t);
    }
    snprintf (sql, sizeof sql,
              "SELECT count(*) FROM resil.footprints_intersecting (%s, 'another-study')", box);
    assert_int_equal (tu_query_long (s_ci, sql), 0);
    free (direct);
    /* The 5 % view is the frequency table filtered, with names. */
    assert_int_equal (tu_query_long (s_ci, "SELECT count(*) FROM resil.flood_frequency q FULL "
                                           "JOIN resil.v_customers_flooded_5pct v USING (fid) "
                                           "WHERE (q.share >= 0.05) IS DISTINCT FROM "
                                           "(v.fid IS NOT NULL)"),
                      0);
}

static char *report_text (void)
{
    char *buf = NULL;
    size_t len = 0;
    FILE *f = open_memstream (&buf, &len);
    char err[512] = "";
    int rc = report_summary (s_conn, STUDY_ID, f, err, sizeof err);
    fclose (f);
    if (rc != 0)
        fail_msg ("report_summary: %s", err);
    return buf;
}

static void test_report (void **state)
{
    (void) state;
    char *a = report_text (), *b = report_text ();
    assert_string_equal (a, b);
    assert_non_null (strstr (a, "flood by power-AUC decile"));
    /* One overall line per coupled group, with the hand-counted rates. */
    assert_non_null (strstr (a, "overall: n 37, any flooded customer 5 (0.1351), any flooded "
                                "area 9 (0.2432)"));
    assert_non_null (strstr (a, "median 19.0 p95 33.4"));
    assert_non_null (strstr (a, "any flooded customer 0 (0.0000)"));
    /* The pooled table follows the per-event one: ten decile rows and one
     * overall line for the coupled configuration, 5 and 9 of 74. */
    const char *per_event = strstr (a, "flood by power-AUC decile, coupled");
    const char *pooled = strstr (a, "flood by power-AUC decile, all events pooled");
    assert_non_null (per_event);
    assert_non_null (pooled);
    assert_true (pooled > per_event);
    const char *line = strstr (pooled, "coupled        overall: n 74, any flooded customer 5 "
                                       "(0.0676), any flooded area 9 (0.1216)");
    assert_non_null (line);
    assert_non_null (strstr (line, "median 19.0 p95 33.4"));
    int rows = 0;
    for (const char *l = strchr (pooled, '\n') + 1; l && l < line; l = strchr (l, '\n') + 1)
        rows++;
    assert_int_equal (rows, 1 + 10); /* the column header and ten deciles */
    free (a);
    free (b);
}

int main (void)
{
    tu_base_conninfo ();
    const struct CMUnitTest tests[] = {
        cmocka_unit_test (test_store_once),
        cmocka_unit_test (test_footprints_valid),
        cmocka_unit_test (test_bad_input_refused),
        cmocka_unit_test (test_finalize_matches_sql),
        cmocka_unit_test (test_views_and_function),
        cmocka_unit_test (test_report),
    };
    return cmocka_run_group_tests (tests, setup, teardown);
}
