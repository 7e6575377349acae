/*
 * test_db_store.c - common/db.c against a real PostgreSQL/PostGIS: the
 * migrations apply twice; a hand-built area, study and events are stored
 * with the right counts and valid geometries in the area's SRID; storing
 * twice changes nothing; episodes stored twice keep one row; a store that
 * fails on a bad row leaves the database as it was; a bad host gives a
 * clear error; the sewer layer of the synthetic tiny area lands in
 * resil.sewer_nodes / conduits / pumps with the array counts, valid
 * geometries in the area's SRID and polylines that match the arrays, and is
 * filled in for an area stored before it existed. The database is created fresh for this program and dropped
 * at the end.
 */
#include <math.h>
#include <pthread.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdlib.h>

#include <cmocka.h>

#include "db.h"
#include "stats.h"
#include "synth.h"
#include "testutil.h"
#include "testarea.h"

static char s_db[128], s_ci[4096];
static PGconn *s_conn;

#define SRID 32617
#define STUDY_ID "store-test-000000000001"

/* Four buses on one feeder: 0 -primary- 1 -lateral- 2 -service- 3, and a
 * second feeder rooted at 4 with one secondary to 5. Two patches side by
 * side, one depot, three customer points. */
static area_t *make_area (const char *name)
{
    area_t *a = area_new (6, 4, 2, 3, 2, 1);
    if (!a)
        return NULL;
    snprintf (a->name, sizeof a->name, "%s", name);
    a->srid = SRID;
    double xs[6] = {330000, 330100, 330200, 330250, 333500, 333600};
    double ys[6] = {4690000, 4690000, 4690050, 4690060, 4690000, 4690100};
    for (int i = 0; i < 6; i++)
        a->node_x[i] = xs[i], a->node_y[i] = ys[i];
    uint32_t from[4] = {0, 1, 2, 4}, to[4] = {1, 2, 3, 5};
    uint8_t kind[4] = {KIND_PRIMARY, KIND_LATERAL, KIND_SERVICE, KIND_SECONDARY};
    uint32_t feeder[4] = {0, 0, 0, 1}, patch[4] = {0, 0, 0, 1};
    for (int e = 0; e < 4; e++) {
        a->edge_from[e] = from[e];
        a->edge_to[e] = to[e];
        a->edge_kind[e] = kind[e];
        a->edge_overhead[e] = e != 2;
        a->edge_veg[e] = 0.25f * (float) e;
        a->edge_length[e] = hypot (xs[to[e]] - xs[from[e]], ys[to[e]] - ys[from[e]]);
        a->edge_patch[e] = patch[e];
        a->edge_feeder[e] = feeder[e];
    }
    a->feeder_root[0] = 0;
    a->feeder_root[1] = 4;
    uint32_t cn[3] = {3, 2, 5}, cc[3] = {1, 4, 2};
    for (int c = 0; c < 3; c++) {
        a->cust_node[c] = cn[c];
        a->cust_count[c] = cc[c];
        a->cust_x[c] = xs[cn[c]] + 5;
        a->cust_y[c] = ys[cn[c]] + 5;
    }
    double boxes[8] = {329000, 4689000, 332000, 4692000, 332000, 4689000, 335000, 4692000};
    memcpy (a->patch_box, boxes, sizeof boxes);
    a->depot_x[0] = 331000;
    a->depot_y[0] = 4690500;
    return a;
}

static void make_study (study_t *s, const char *id)
{
    /* The seed is above INT64_MAX on purpose. */
    ta_study_init (s, "store-test", id, 18446744073709551557ull, 10, 5, 2);
    snprintf (s->configs[1].name, sizeof s->configs[1].name, "six-crews");
    s->configs[1].crews = 6;
}

/* Event 0: strong (max 25 m/s in hours 1 and 2), observed 0 3 5 0 2.
 * Event 1: calm, no observation. */
static void make_events (event_t ev[2])
{
    memset (ev, 0, 2 * sizeof *ev);
    event_alloc (&ev[0], 4, 2, 5);
    snprintf (ev[0].name, sizeof ev[0].name, "storm-a");
    ev[0].start_unix = 1700000000;
    float g0[8] = {10, 12, 25, 20, 25, 18, 8, 6};
    memcpy (ev[0].gust, g0, sizeof g0);
    uint32_t o[5] = {0, 3, 5, 0, 2};
    memcpy (ev[0].observed, o, sizeof o);
    event_alloc (&ev[1], 3, 2, 0);
    snprintf (ev[1].name, sizeof ev[1].name, "calm-b");
    ev[1].start_unix = 1700100000;
    for (int i = 0; i < 6; i++)
        ev[1].gust[i] = 5;
}

/* Row counts of every table db_store_study writes, as one text line. */
static char *snapshot (void)
{
    return tu_query_text (
        s_ci, "SELECT (SELECT count(*) FROM resil.areas), (SELECT count(*) FROM resil.nodes),"
              " (SELECT count(*) FROM resil.components), (SELECT count(*) FROM resil.customers),"
              " (SELECT count(*) FROM resil.patches), (SELECT count(*) FROM resil.depots),"
              " (SELECT count(*) FROM resil.feeders), (SELECT count(*) FROM resil.studies),"
              " (SELECT count(*) FROM resil.configs), (SELECT count(*) FROM resil.events),"
              " (SELECT count(*) FROM resil.event_gusts), (SELECT count(*) FROM resil.episodes),"
              " (SELECT coalesce(sum(peak), 0) FROM resil.episodes)");
}

static int setup (void **state)
{
    (void) state;
    if (tu_db_create ("resil_test_db_store", s_db, sizeof s_db, s_ci, sizeof s_ci) != 0)
        return -1;
    char err[512];
    s_conn = db_connect (s_ci, err, sizeof err);
    if (!s_conn) {
        fprintf (stderr, "%s\n", err);
        return -1;
    }
    return 0;
}

static int teardown (void **state)
{
    (void) state;
    if (s_conn)
        PQfinish (s_conn);
    tu_db_drop (s_db);
    return 0;
}

static void test_migrate_twice (void **state)
{
    (void) state;
    char err[512] = "";
    assert_int_equal (db_migrate (s_conn, err, sizeof err), 0);
    long applied = tu_query_long (s_ci, "SELECT count(*) FROM resil.schema_migrations");
    assert_true (applied >= 1);
    assert_int_equal (db_migrate (s_conn, err, sizeof err), 0);
    assert_int_equal (tu_query_long (s_ci, "SELECT count(*) FROM resil.schema_migrations"),
                      applied);
    assert_int_equal (tu_query_long (s_ci, "SELECT count(*) FROM pg_tables "
                                           "WHERE schemaname = 'resil' AND tablename IN "
                                           "('episodes', 'summaries', 'ladders', 'areas')"),
                      4);
}

static void test_store_study (void **state)
{
    (void) state;
    char err[512] = "";
    area_t *a = make_area ("store-area");
    study_t s;
    event_t ev[2];
    make_study (&s, STUDY_ID);
    make_events (ev);
    int rc = db_store_study (s_conn, &s, a, ev, 2, err, sizeof err);
    if (rc != 0)
        fail_msg ("db_store_study: %s", err);

    char *t = tu_query_text (s_ci, "SELECT srid, n_nodes, n_components, n_feeders, "
                                   "n_customer_points, n_customers, n_patches, n_depots "
                                   "FROM resil.areas WHERE name = 'store-area'");
    assert_string_equal (t, "32617|6|4|2|3|7|2|1\n");
    free (t);
    t = snapshot ();
    assert_string_equal (t, "1|6|4|3|2|1|2|1|2|2|4|0|0\n");
    free (t);
    /* Every geometry valid and in the area's SRID. */
    const char *tables[] = {"nodes", "components", "customers", "patches", "depots"};
    for (size_t i = 0; i < 5; i++) {
        char sql[256];
        snprintf (sql, sizeof sql,
                  "SELECT count(*) FROM resil.%s WHERE NOT ST_IsValid (geom) OR ST_SRID (geom) "
                  "<> 32617",
                  tables[i]);
        assert_int_equal (tu_query_long (s_ci, sql), 0);
    }
    /* Geometry agrees with the arrays: edge 2 runs from node 2 to node 3. */
    t = tu_query_text (s_ci, "SELECT ST_AsText (c.geom), kind, overhead, feeder "
                             "FROM resil.components c WHERE edge_id = 2");
    assert_string_equal (t, "LINESTRING(330200 4690050,330250 4690060)|service|f|0\n");
    free (t);
    /* Customers inherit their node's feeder; patches are the boxes. */
    t = tu_query_text (s_ci, "SELECT cust_id, feeder, customers FROM resil.customers ORDER BY 1");
    assert_string_equal (t, "0|0|1\n1|0|4\n2|1|2\n");
    free (t);
    assert_int_equal (tu_query_long (s_ci, "SELECT ST_Area (geom)::bigint FROM resil.patches "
                                           "WHERE patch_id = 1"),
                      9000000);
    t = tu_query_text (s_ci, "SELECT feeder_id, root_node, n_components, n_customers "
                             "FROM resil.feeders ORDER BY 1");
    assert_string_equal (t, "0|0|3|5\n1|4|1|2\n");
    free (t);
    /* Study row: the uint64 seed is exact; the spec carries the tolerance. */
    t = tu_query_text (s_ci, "SELECT seed, episodes, spec->>'ladder_tolerance', "
                             "spec->'configs'->1->>'crews' FROM resil.studies");
    assert_string_equal (t, "18446744073709551557|10|0.05|6\n");
    free (t);
    t = tu_query_text (s_ci, "SELECT config_idx, name, params->>'policy', "
                             "params->'kind'->'service'->>'theta' IS NOT NULL "
                             "FROM resil.configs ORDER BY 1");
    assert_string_equal (t, "0|reference|proximity|t\n1|six-crews|proximity|t\n");
    free (t);
    /* Observed metrics by the step-function rule: peak 5, duration 4 (hours
     * 1..4), AUC 10; the strong event is wind-typed, the calm one not. */
    t = tu_query_text (s_ci, "SELECT event_idx, name, extract (epoch FROM start_time)::bigint, "
                             "wind_typed, observed, obs_peak, obs_duration, obs_auc "
                             "FROM resil.events ORDER BY 1");
    assert_string_equal (t, "0|storm-a|1700000000|t|{0,3,5,0,2}|5|4|10\n"
                            "1|calm-b|1700100000|f|<null>|<null>|<null>|<null>\n");
    free (t);
    t = tu_query_text (s_ci, "SELECT gust FROM resil.event_gusts WHERE event_idx = 0 "
                             "ORDER BY patch_id");
    assert_string_equal (t, "{10,25,25,8}\n{12,20,18,6}\n");
    free (t);

    /* Storing again is a no-op that succeeds. */
    char *before = snapshot ();
    rc = db_store_study (s_conn, &s, a, ev, 2, err, sizeof err);
    if (rc != 0)
        fail_msg ("second db_store_study: %s", err);
    char *after = snapshot ();
    assert_string_equal (before, after);
    free (before);
    free (after);

    study_clear (&s);
    event_free (&ev[0]);
    event_free (&ev[1]);
    area_destroy (&a);
}

/* A unit result with episodes start..start+count-1 whose peak is
 * base + episode. */
static Resil__UnitResult *make_unit (uint64_t id, uint32_t event, uint32_t config,
                                     uint32_t start, uint32_t count, double base)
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
    for (uint32_t i = 0; i < count; i++) {
        Resil__EpisodeResult *e = calloc (1, sizeof *e);
        resil__episode_result__init (e);
        e->episode = start + i;
        e->peak = base + e->episode;
        e->duration = 2.5;
        e->auc = 3 * (base + e->episode);
        e->n_failed = 1;
        e->n_trajectory = 3;
        e->trajectory = calloc (3, sizeof *e->trajectory);
        e->trajectory[1] = (uint32_t) e->peak;
        u->episodes[i] = e;
    }
    return u;
}

static void free_unit (Resil__UnitResult *u)
{
    resil__unit_result__free_unpacked (u, NULL);
}

/* Runs collected from db_stored_episode_runs, as {event, config, first,
 * last}; with fail_after > 0 the callback fails once it has that many. */
typedef struct {
    uint32_t run[16][4];
    size_t n, fail_after;
} runs_t;

static int collect_run (void *arg, uint32_t event, uint32_t config, uint32_t first,
                        uint32_t last, char *err, size_t err_len)
{
    runs_t *r = arg;
    if (r->fail_after && r->n >= r->fail_after) {
        snprintf (err, err_len, "enough runs");
        return -1;
    }
    if (r->n < 16) {
        uint32_t v[4] = {event, config, first, last};
        memcpy (r->run[r->n], v, sizeof v);
    }
    r->n++;
    return 0;
}

/* Marks the episodes of a run in a (2 events x 2 configs x 10) byte map. */
static int s_mark_run (void *arg, uint32_t event, uint32_t config, uint32_t first, uint32_t last,
                       char *err, size_t err_len)
{
    (void) err;
    (void) err_len;
    uint8_t *done = arg;
    assert_true (event < 2 && config < 2 && first <= last && last < 10);
    memset (done + ((size_t) event * 2 + config) * 10 + first, 1, (size_t) (last - first) + 1);
    return 0;
}

static void test_store_units_once (void **state)
{
    (void) state;
    char err[512] = "";
    uint64_t n_new = 99;
    Resil__UnitResult *u0 = make_unit (1, 0, 0, 0, 5, 100);
    Resil__UnitResult *u1 = make_unit (2, 0, 1, 0, 5, 200);
    /* The same unit reissued and delivered twice within one batch. */
    Resil__UnitResult *dup = make_unit (1, 0, 0, 0, 5, 100);
    const Resil__UnitResult *batch[3] = {u0, u1, dup};
    if (db_store_units (s_conn, batch, 3, &n_new, err, sizeof err) != 0)
        fail_msg ("db_store_units: %s", err);
    assert_int_equal (n_new, 10);
    assert_int_equal (tu_query_long (s_ci, "SELECT count(*) FROM resil.episodes"), 10);
    /* And again in a later batch: nothing new. */
    if (db_store_units (s_conn, batch, 1, &n_new, err, sizeof err) != 0)
        fail_msg ("db_store_units again: %s", err);
    assert_int_equal (n_new, 0);
    assert_int_equal (tu_query_long (s_ci, "SELECT count(*) FROM resil.episodes"), 10);
    char *t = tu_query_text (s_ci, "SELECT peak, duration, auc, n_failed, trajectory, worker "
                                   "FROM resil.episodes WHERE config_idx = 1 AND episode = 3");
    assert_string_equal (t, "203|2.5|609|1|{0,203,0}|test:1\n");
    free (t);

    /* The stored runs mark exactly what is stored. */
    uint8_t done[2 * 2 * 10] = {0};
    assert_int_equal (db_stored_episode_runs (s_conn, STUDY_ID, s_mark_run, done, err, sizeof err),
                      0);
    int marked = 0;
    for (int i = 0; i < 40; i++)
        marked += done[i];
    assert_int_equal (marked, 10);
    assert_int_equal (done[0], 1);
    assert_int_equal (done[(0 * 2 + 1) * 10 + 4], 1);
    assert_int_equal (done[(0 * 2 + 1) * 10 + 5], 0);
    assert_int_equal (done[(1 * 2 + 0) * 10 + 0], 0);
    free_unit (u0);
    free_unit (u1);
    free_unit (dup);

    /* Scattered episodes of (1, 0): 0-2, 5 and 7-8, and of (1, 1) 60-69
     * (across the server's 64-episode words), read back as runs in order. */
    Resil__UnitResult *s0 = make_unit (3, 1, 0, 0, 3, 300);
    Resil__UnitResult *s1 = make_unit (4, 1, 0, 5, 1, 300);
    Resil__UnitResult *s2 = make_unit (5, 1, 0, 7, 2, 300);
    Resil__UnitResult *s3 = make_unit (6, 1, 1, 60, 10, 300);
    const Resil__UnitResult *scattered[4] = {s0, s1, s2, s3};
    if (db_store_units (s_conn, scattered, 4, &n_new, err, sizeof err) != 0)
        fail_msg ("db_store_units scattered: %s", err);
    runs_t got = {0};
    assert_int_equal (db_stored_episode_runs (s_conn, STUDY_ID, collect_run, &got, err,
                                              sizeof err), 0);
    static const uint32_t want[6][4] = {{0, 0, 0, 4}, {0, 1, 0, 4}, {1, 0, 0, 2},
                                        {1, 0, 5, 5}, {1, 0, 7, 8}, {1, 1, 60, 69}};
    assert_int_equal (got.n, 6);
    assert_memory_equal (got.run, want, sizeof want);
    /* A callback's error stops the reading and is the error returned; the
     * connection is usable afterwards. */
    got.n = 0;
    got.fail_after = 2;
    assert_int_equal (db_stored_episode_runs (s_conn, STUDY_ID, collect_run, &got, err,
                                              sizeof err), -1);
    assert_string_equal (err, "enough runs");
    assert_int_equal (got.n, 2);
    assert_int_equal (tu_query_long (s_ci, "SELECT count(*) FROM resil.episodes"), 26);
    assert_int_equal (db_stored_episode_runs (s_conn, "no-such-study", collect_run, &got,
                                              err, sizeof err), 0);
    free_unit (s0);
    free_unit (s1);
    free_unit (s2);
    free_unit (s3);
}

static void test_failed_stores_change_nothing (void **state)
{
    (void) state;
    char err[512] = "";
    char *before = snapshot ();

    /* A new area whose last component breaks the vegetation CHECK: the
     * area, its earlier rows and the new study must all be rolled back. */
    area_t *a = make_area ("bad-area");
    a->edge_veg[3] = 2.0f;
    study_t s;
    event_t ev[2];
    make_study (&s, "bad-study-000000000002");
    make_events (ev);
    assert_int_equal (db_store_study (s_conn, &s, a, ev, 2, err, sizeof err), -1);
    assert_non_null (strstr (err, "resil.components"));
    assert_int_equal (PQtransactionStatus (s_conn), PQTRANS_IDLE);

    /* A study on a known area with an event of the wrong shape is refused
     * before anything is written. */
    area_t *good = make_area ("store-area");
    ev[1].n_patches = 3;
    assert_int_equal (db_store_study (s_conn, &s, good, ev, 2, err, sizeof err), -1);
    assert_non_null (strstr (err, "events[1]"));
    ev[1].n_patches = 2;

    /* A batch with one unit for an event the study does not have fails
     * whole: its good unit is not stored either. */
    Resil__UnitResult *ok = make_unit (10, 1, 0, 0, 3, 5);
    Resil__UnitResult *bad = make_unit (11, 7, 0, 0, 3, 5);
    const Resil__UnitResult *batch[2] = {ok, bad};
    uint64_t n_new = 5;
    assert_int_equal (db_store_units (s_conn, batch, 2, &n_new, err, sizeof err), -1);
    assert_int_equal (n_new, 0);
    assert_non_null (strstr (err, "study " STUDY_ID " has no event 7"));
    assert_int_equal (PQstatus (s_conn), CONNECTION_OK);
    /* And one for a configuration it does not have. */
    Resil__UnitResult *bad_config = make_unit (12, 1, 9, 0, 3, 5);
    batch[1] = bad_config;
    assert_int_equal (db_store_units (s_conn, batch, 2, &n_new, err, sizeof err), -1);
    assert_non_null (strstr (err, "study " STUDY_ID " has no configuration 9"));
    free_unit (bad_config);
    batch[1] = bad;
    /* Non-finite metrics are refused before anything is sent. */
    ok->episodes[0]->peak = NAN;
    assert_int_equal (db_store_units (s_conn, batch, 1, &n_new, err, sizeof err), -1);
    assert_non_null (strstr (err, "not finite"));

    char *after = snapshot ();
    assert_string_equal (before, after);
    assert_int_equal (tu_query_long (s_ci, "SELECT count(*) FROM resil.areas "
                                           "WHERE name = 'bad-area'"),
                      0);
    free (before);
    free (after);
    free_unit (ok);
    free_unit (bad);
    study_clear (&s);
    event_free (&ev[0]);
    event_free (&ev[1]);
    area_destroy (&a);
    area_destroy (&good);
}

static void test_bad_host (void **state)
{
    (void) state;
    char err[512] = "";
    PGconn *c = db_connect ("host=/nonexistent/resil-socket-dir port=5432 dbname=resil "
                            "connect_timeout=2",
                            err, sizeof err);
    assert_null (c);
    assert_non_null (strstr (err, "cannot connect to PostgreSQL"));
    /* libpq's reason names the socket it tried. */
    assert_non_null (strstr (err, "/nonexistent/resil-socket-dir"));
    assert_null (strchr (err, '\n'));
}

/* A connection gives up after 10 s unless told otherwise (libpq alone
 * waits as long as the kernel does for a host whose packets vanish, and a
 * broker or collector would miss its heartbeats meanwhile); a conninfo's
 * own connect_timeout wins. Read back from the live connection. */
static void test_connect_timeout (void **state)
{
    (void) state;
    char err[512], ci[4200];
    const char *env = getenv ("PGCONNECT_TIMEOUT");
    assert_true (env == NULL || *env == '\0');
    for (int own = 0; own < 2; own++) {
        snprintf (ci, sizeof ci, "%s%s", s_ci, own ? " connect_timeout=3" : "");
        PGconn *c = db_connect (ci, err, sizeof err);
        assert_non_null (c);
        const char *want = own ? "3" : "10", *got = NULL;
        PQconninfoOption *opts = PQconninfo (c);
        for (PQconninfoOption *o = opts; o && o->keyword; o++)
            if (strcmp (o->keyword, "connect_timeout") == 0)
                got = o->val;
        if (!got || strcmp (got, want) != 0)
            fail_msg ("connect_timeout is '%s', not %s", got ? got : "(none)", want);
        PQconninfoFree (opts);
        PQfinish (c);
    }
}

static void test_area_scale (void **state)
{
    (void) state;
    /* A city-sized area goes in through COPY in seconds: 200,000 nodes,
     * edges and customers on 20 feeders. */
    const uint32_t n = 200000, nf = 20;
    area_t *a = area_new (n, n - nf, nf, n, 1, 1);
    assert_non_null (a);
    snprintf (a->name, sizeof a->name, "scale-area");
    a->srid = SRID;
    for (uint32_t i = 0; i < n; i++) {
        a->node_x[i] = 300000 + (i % 1000) * 10.0;
        a->node_y[i] = 4600000 + (i / 1000) * 10.0;
        a->cust_node[i] = i;
        a->cust_count[i] = 1;
        a->cust_x[i] = a->node_x[i] + 1;
        a->cust_y[i] = a->node_y[i] + 1;
    }
    /* Feeder f holds nodes f, f + nf, f + 2 nf, ... chained. */
    for (uint32_t f = 0; f < nf; f++)
        a->feeder_root[f] = f;
    for (uint32_t e = 0; e < n - nf; e++) {
        a->edge_from[e] = e;
        a->edge_to[e] = e + nf;
        a->edge_feeder[e] = e % nf;
        a->edge_kind[e] = KIND_PRIMARY;
        a->edge_length[e] = 10;
    }
    double box[4] = {290000, 4590000, 320000, 4900000};
    memcpy (a->patch_box, box, sizeof box);
    study_t s;
    make_study (&s, "scale-study-00000000003");
    event_t ev[2];
    make_events (ev);
    ev[0].n_patches = ev[1].n_patches = 1; /* the first gust column is enough */
    char err[512] = "";
    struct timespec t0, t1;
    clock_gettime (CLOCK_MONOTONIC, &t0);
    int rc = db_store_study (s_conn, &s, a, ev, 2, err, sizeof err);
    clock_gettime (CLOCK_MONOTONIC, &t1);
    if (rc != 0)
        fail_msg ("db_store_study: %s", err);
    double secs = (double) (t1.tv_sec - t0.tv_sec) + (double) (t1.tv_nsec - t0.tv_nsec) / 1e9;
    fprintf (stderr, "stored 600,000 area rows in %.2f s\n", secs);
    assert_true (secs < 60);
    assert_int_equal (tu_query_long (s_ci, "SELECT count(*) FROM resil.customers c JOIN "
                                           "resil.areas a USING (area_id) WHERE a.name = "
                                           "'scale-area'"),
                      n);
    study_clear (&s);
    event_free (&ev[0]);
    event_free (&ev[1]);
    area_destroy (&a);
}


static long count_for (const char *table, const char *area_name)
{
    char sql[512];
    snprintf (sql, sizeof sql, "SELECT count(*) FROM resil.%s t JOIN resil.areas a "
              "USING (area_id) WHERE a.name = '%s'", table, area_name);
    return tu_query_long (s_ci, sql);
}

static void test_store_sewer (void **state)
{
    (void) state;
    char err[512] = "";
    area_t *a = synth_area ("tiny", 7, err, sizeof err);
    assert_non_null (a);
    assert_true (a->n_conduits > 0 && a->n_pumps > 0);
    study_t s;
    event_t ev[2];
    make_study (&s, "sewer-study-000000000004");
    make_events (ev);

    /* A broken sewer layer is refused and leaves nothing behind. */
    uint32_t keep = a->pump_power_node[1];
    a->pump_power_node[1] = a->n_nodes;
    char *before = snapshot ();
    assert_int_equal (db_store_study (s_conn, &s, a, ev, 2, err, sizeof err), -1);
    assert_non_null (strstr (err, "pump 1 power node"));
    char *after = snapshot ();
    assert_string_equal (before, after);
    free (before);
    free (after);
    assert_int_equal (count_for ("sewer_nodes", a->name), 0);
    a->pump_power_node[1] = keep;

    int rc = db_store_study (s_conn, &s, a, ev, 2, err, sizeof err);
    if (rc != 0)
        fail_msg ("db_store_study: %s", err);
    assert_int_equal (count_for ("sewer_nodes", a->name), a->n_sewer_nodes);
    assert_int_equal (count_for ("conduits", a->name), a->n_conduits);
    assert_int_equal (count_for ("pumps", a->name), a->n_pumps);
    char sql[1024], want[256];
    snprintf (sql, sizeof sql, "SELECT n_sewer_nodes, n_conduits, n_pumps FROM resil.areas "
              "WHERE name = '%s'", a->name);
    char *t = tu_query_text (s_ci, sql);
    snprintf (want, sizeof want, "%u|%u|%u\n", a->n_sewer_nodes, a->n_conduits, a->n_pumps);
    assert_string_equal (t, want);
    free (t);

    /* Valid geometries in the area's SRID. */
    const char *tables[] = {"sewer_nodes", "conduits", "pumps"};
    for (size_t i = 0; i < 3; i++) {
        snprintf (sql, sizeof sql,
                  "SELECT count(*) FROM resil.%s WHERE NOT ST_IsValid (geom) OR ST_SRID (geom) "
                  "<> 32617", tables[i]);
        assert_int_equal (tu_query_long (s_ci, sql), 0);
    }
    /* Each conduit's linestring has its polyline's vertices, runs from its
     * upstream node to its downstream node, and is length_m long. */
    for (uint32_t c = 0; c < a->n_conduits; c++) {
        snprintf (sql, sizeof sql,
                  "SELECT ST_NPoints (k.geom), abs (ST_Length (k.geom) - k.length_m) < 1e-6, "
                  "k.from_node, k.to_node, "
                  "ST_Equals (ST_StartPoint (k.geom), f.geom), ST_Equals (ST_EndPoint (k.geom), "
                  "g.geom) FROM resil.conduits k JOIN resil.areas a USING (area_id) "
                  "JOIN resil.sewer_nodes f ON f.area_id = k.area_id AND f.sewer_node_id = "
                  "k.from_node JOIN resil.sewer_nodes g ON g.area_id = k.area_id AND "
                  "g.sewer_node_id = k.to_node WHERE a.name = '%s' AND k.conduit_id = %u",
                  a->name, c);
        t = tu_query_text (s_ci, sql);
        snprintf (want, sizeof want, "%u|t|%u|%u|t|t\n",
                  a->conduit_vert[c + 1] - a->conduit_vert[c], a->conduit_from[c],
                  a->conduit_to[c]);
        assert_string_equal (t, want);
        free (t);
    }
    /* Pumps stand at their wet wells and point at their power buses. */
    snprintf (sql, sizeof sql,
              "SELECT count(*) FROM resil.pumps p JOIN resil.areas a USING (area_id) "
              "JOIN resil.sewer_nodes w ON w.area_id = p.area_id AND w.sewer_node_id = "
              "p.sewer_node_id JOIN resil.nodes n ON n.area_id = p.area_id AND n.node_id = "
              "p.power_node WHERE a.name = '%s' AND ST_Equals (p.geom, w.geom) "
              "AND w.kind = 'wet_well' AND p.feeder = n.feeder", a->name);
    assert_int_equal (tu_query_long (s_ci, sql), a->n_pumps);
    /* The synthetic sheds drain through one force main each to an outfall. */
    snprintf (sql, sizeof sql, "SELECT count(*) FROM resil.sewer_nodes s JOIN resil.areas a "
              "USING (area_id) WHERE a.name = '%s' AND kind = 'outfall'", a->name);
    assert_int_equal (tu_query_long (s_ci, sql), a->n_pumps);

    /* An area stored before the sewer tables existed gets its layer the
     * next time a study on it is stored; a third store changes nothing. */
    for (size_t i = 0; i < 3; i++) {
        snprintf (sql, sizeof sql, "DELETE FROM resil.%s t USING resil.areas a WHERE "
                  "a.area_id = t.area_id AND a.name = '%s'", tables[i], a->name);
        assert_int_equal (tu_exec (s_ci, sql), 0);
    }
    assert_int_equal (count_for ("conduits", a->name), 0);
    study_clear (&s);
    make_study (&s, "sewer-study-000000000005");
    assert_int_equal (db_store_study (s_conn, &s, a, ev, 2, err, sizeof err), 0);
    assert_int_equal (count_for ("sewer_nodes", a->name), a->n_sewer_nodes);
    assert_int_equal (count_for ("conduits", a->name), a->n_conduits);
    assert_int_equal (count_for ("pumps", a->name), a->n_pumps);
    assert_int_equal (db_store_study (s_conn, &s, a, ev, 2, err, sizeof err), 0);
    assert_int_equal (count_for ("conduits", a->name), a->n_conduits);

    study_clear (&s);
    event_free (&ev[0]);
    event_free (&ev[1]);
    area_destroy (&a);
}

/* What the binary COPY of episode rows must get exactly right: an empty
 * trajectory, the largest int4 values, doubles with no short decimal form,
 * a worker name outside ASCII and a missing one (NULL). */
static void test_store_binary_edges (void **state)
{
    (void) state;
    char err[512] = "";
    uint64_t n_new = 0;
    Resil__UnitResult *u = make_unit (40, 1, 1, 8, 2, 0);
    Resil__EpisodeResult *e0 = u->episodes[0], *e1 = u->episodes[1];
    e0->n_trajectory = 0;
    e0->peak = 0.1;
    e0->duration = 1e-300;
    e0->auc = 9007199254740993.0; /* 2^53 + 1 rounds to 2^53 */
    e0->n_failed = INT32_MAX;
    e1->trajectory[0] = INT32_MAX;
    e1->trajectory[2] = 7;
    e1->peak = 1.0 / 3.0;
    free (u->worker);
    u->worker = strdup ("wörker-é:7");
    const Resil__UnitResult *batch[1] = {u};
    if (db_store_units (s_conn, batch, 1, &n_new, err, sizeof err) != 0)
        fail_msg ("db_store_units: %s", err);
    assert_int_equal (n_new, 2);
    char *t = tu_query_text (s_ci, "SELECT episode, peak = 0.1::float8, duration = 1e-300::float8,"
                                   " auc = 9007199254740992::float8, n_failed, trajectory,"
                                   " cardinality (trajectory), worker, peak = 1::float8 / 3"
                                   " FROM resil.episodes WHERE event_idx = 1 AND config_idx = 1"
                                   " AND episode IN (8, 9) ORDER BY episode");
    assert_string_equal (t, "8|t|t|t|2147483647|{}|0|wörker-é:7|f\n"
                            "9|f|f|f|1|{2147483647,9,7}|3|wörker-é:7|t\n");
    free (t);
    /* No worker name: NULL, not an empty string. */
    Resil__UnitResult *v = make_unit (41, 1, 1, 7, 1, 0);
    free (v->worker);
    v->worker = strdup ("");
    batch[0] = v;
    if (db_store_units (s_conn, batch, 1, &n_new, err, sizeof err) != 0)
        fail_msg ("db_store_units: %s", err);
    assert_int_equal (tu_query_long (s_ci, "SELECT count(*) FROM resil.episodes WHERE"
                                           " event_idx = 1 AND config_idx = 1 AND episode = 7"
                                           " AND worker IS NULL"),
                      1);
    free_unit (u);
    free_unit (v);
}

typedef struct {
    Resil__UnitResult *unit;
    uint64_t n_new;
    int rc;
    char err[512];
} store_job_t;

static void *s_store_thread (void *arg)
{
    store_job_t *j = arg;
    const Resil__UnitResult *const batch[1] = {j->unit};
    j->rc = db_store_units (s_conn, batch, 1, &j->n_new, j->err, sizeof j->err);
    return NULL;
}

/* Another session stores one of a batch's episodes while the batch is on
 * its way: the batch finds nothing stored, goes straight into
 * resil.episodes, waits on the other session's key and collides when it
 * commits; the staged insert then stores the rest, and the other session's
 * row stays as it was. */
static void test_store_collision (void **state)
{
    (void) state;
    PGconn *other = PQconnectdb (s_ci);
    assert_int_equal (PQstatus (other), CONNECTION_OK);
    PGresult *r = PQexec (other, "BEGIN; INSERT INTO resil.episodes (study_id, event_idx,"
                                 " config_idx, episode, peak, duration, auc, n_failed,"
                                 " trajectory, worker) VALUES ('" STUDY_ID "', 1, 0, 30, 1, 1,"
                                 " 1, 0, '{}', 'other')");
    assert_int_equal (PQresultStatus (r), PGRES_COMMAND_OK);
    PQclear (r);
    store_job_t j = {.unit = make_unit (50, 1, 0, 30, 3, 0)};
    pthread_t t;
    assert_int_equal (pthread_create (&t, NULL, s_store_thread, &j), 0);
    usleep (500000); /* the batch is waiting on episode 30's key by now */
    r = PQexec (other, "COMMIT");
    assert_int_equal (PQresultStatus (r), PGRES_COMMAND_OK);
    PQclear (r);
    pthread_join (t, NULL);
    PQfinish (other);
    if (j.rc != 0)
        fail_msg ("db_store_units: %s", j.err);
    assert_int_equal (j.n_new, 2);
    char *t2 = tu_query_text (s_ci, "SELECT episode, worker FROM resil.episodes WHERE"
                                    " study_id = '" STUDY_ID "' AND event_idx = 1 AND"
                                    " config_idx = 0 AND episode BETWEEN 30 AND 32 ORDER BY 1");
    assert_string_equal (t2, "30|other\n31|test:1\n32|test:1\n");
    free (t2);
    free_unit (j.unit);
}

/* Deleting a configuration, or the whole study, deletes its episodes (the
 * statement triggers of schemas/010_episode_checks.sql, in place of
 * foreign keys). Runs last: it deletes the study the others use. */
static void test_delete_cascades (void **state)
{
    (void) state;
    const char *n_cfg1 = "SELECT count(*) FROM resil.episodes WHERE study_id = '" STUDY_ID
                         "' AND config_idx = 1";
    const char *n_all = "SELECT count(*) FROM resil.episodes WHERE study_id = '" STUDY_ID "'";
    long all = tu_query_long (s_ci, n_all), cfg1 = tu_query_long (s_ci, n_cfg1);
    assert_true (cfg1 > 0 && all > cfg1);
    assert_int_equal (tu_exec (s_ci, "DELETE FROM resil.configs WHERE study_id = '" STUDY_ID
                                     "' AND config_idx = 1"),
                      0);
    assert_int_equal (tu_query_long (s_ci, n_cfg1), 0);
    assert_int_equal (tu_query_long (s_ci, n_all), all - cfg1);
    assert_int_equal (tu_exec (s_ci, "DELETE FROM resil.studies WHERE study_id = '" STUDY_ID "'"),
                      0);
    assert_int_equal (tu_query_long (s_ci, n_all), 0);
}

int main (void)
{
    tu_base_conninfo ();
    const struct CMUnitTest tests[] = {
        cmocka_unit_test (test_migrate_twice),
        cmocka_unit_test (test_store_study),
        cmocka_unit_test (test_store_units_once),
        cmocka_unit_test (test_failed_stores_change_nothing),
        cmocka_unit_test (test_bad_host),
        cmocka_unit_test (test_connect_timeout),
        cmocka_unit_test (test_area_scale),
        cmocka_unit_test (test_store_sewer),
        cmocka_unit_test (test_store_binary_edges),
        cmocka_unit_test (test_store_collision),
        cmocka_unit_test (test_delete_cascades),
    };
    return cmocka_run_group_tests (tests, setup, teardown);
}
