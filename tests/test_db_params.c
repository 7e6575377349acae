/*
 * test_db_params.c - the drawn values of parameter uncertainty in the
 * database (db/db_params.c, schemas/014_episode_params.sql) against a real
 * PostgreSQL: resil.configs.params lists a configuration's distributions
 * and only then; hand-made episodes with their drawn values go in through
 * db_store_units, on the fast path and the staged one, each value once and
 * exactly as sent, a unit stored twice changing nothing; a batch whose
 * values do not match its configurations' distributions, or are not
 * values at all, is refused whole; the view joins names and metrics; the
 * rows go with their study; the two roles get their rights.
 *
 * The study: events "storm" and "calm"; configuration 0 plain, 1 with
 * F ~ lognormal(0.8, 0.1), 2 with F and flood.delay_h ~ triangular.
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdlib.h>

#include <cmocka.h>

#include "db.h"
#include "params.h"
#include "roles.h"
#include "testutil.h"

static char s_db[128], s_ci[4096];
static PGconn *s_conn;

#define STUDY_ID "params-test-000000000001"
#define N_EP 40

static area_t *make_area (void)
{
    area_t *a = area_new (3, 2, 1, 2, 1, 1);
    snprintf (a->name, sizeof a->name, "params-area");
    a->srid = 32617;
    for (int i = 0; i < 3; i++)
        a->node_x[i] = 330000.0 + 200.0 * i, a->node_y[i] = 4690000.0;
    for (int e = 0; e < 2; e++) {
        a->edge_from[e] = (uint32_t) e;
        a->edge_to[e] = (uint32_t) e + 1;
        a->edge_kind[e] = KIND_PRIMARY;
        a->edge_overhead[e] = 1;
        a->edge_length[e] = 200;
    }
    for (int c = 0; c < 2; c++) {
        a->cust_node[c] = (uint32_t) c + 1;
        a->cust_count[c] = 3;
        a->cust_x[c] = 330200.0 + 200.0 * c;
        a->cust_y[c] = 4690010.0;
    }
    double box[4] = {325000, 4685000, 335000, 4695000};
    memcpy (a->patch_box, box, sizeof box);
    a->depot_x[0] = 330000.0;
    a->depot_y[0] = 4690000.0;
    return a;
}

static void make_study (study_t *s, event_t ev[2])
{
    memset (s, 0, sizeof *s);
    snprintf (s->name, sizeof s->name, "params-test");
    snprintf (s->id, sizeof s->id, "%s", STUDY_ID);
    s->seed = 5;
    s->episodes = N_EP;
    s->unit_episodes = 10;
    snprintf (s->area_source.generator, sizeof s->area_source.generator, "synthetic");
    snprintf (s->area_source.preset, sizeof s->area_source.preset, "tiny");
    s->n_configs = 3;
    s->configs = calloc (3, sizeof *s->configs);
    const char *names[3] = {"plain", "f", "f-delay"};
    for (int c = 0; c < 3; c++) {
        config_defaults (&s->configs[c]);
        snprintf (s->configs[c].name, sizeof s->configs[c].name, "%s", names[c]);
    }
    for (int c = 1; c < 3; c++)
        s->configs[c].dist[PARAM_FRAGILITY_FACTOR] = (dist_t) {DIST_LOGNORMAL, {0.8, 0.1, 0}};
    s->configs[2].dist[PARAM_FLOOD_DELAY_H] = (dist_t) {DIST_TRIANGULAR, {0.5, 1, 3}};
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

/* The value episode i of config c draws for its k-th field: exact in
 * binary and in text, different for every key. */
static double value_of (uint32_t event, uint32_t config, uint32_t i, int k)
{
    return 0.5 + event + config / 4.0 + i / 64.0 + k / 1024.0;
}

/* A unit of episodes start..start+count-1 carrying n_fields drawn values
 * each, the fields given (NULL for the configuration's own). */
static Resil__UnitResult *make_unit_fields (uint64_t id, uint32_t event, uint32_t config,
                                            uint32_t start, uint32_t count, int n_fields,
                                            const char *const *fields)
{
    static const char *const own[3][2] = {
        {NULL, NULL}, {"fragility_factor", NULL}, {"fragility_factor", "flood.delay_h"}};
    Resil__UnitResult *u = calloc (1, sizeof *u);
    resil__unit_result__init (u);
    u->unit_id = id;
    u->study_id = strdup (STUDY_ID);
    u->event = event;
    u->config = config;
    u->worker = strdup ("test:1");
    u->n_episodes = count;
    u->episodes = calloc (count, sizeof *u->episodes);
    for (uint32_t j = 0; j < count; j++) {
        Resil__EpisodeResult *e = calloc (1, sizeof *e);
        resil__episode_result__init (e);
        uint32_t i = start + j;
        e->episode = i;
        e->peak = i % 3;
        e->auc = 2.0 * (i % 3);
        e->duration = i % 3 ? 2 : 0;
        e->n_failed = i % 3 ? 1 : 0;
        e->n_trajectory = 1;
        e->trajectory = calloc (1, sizeof *e->trajectory);
        if (n_fields > 0) {
            e->param_fields = calloc ((size_t) n_fields, sizeof *e->param_fields);
            e->param_values = calloc ((size_t) n_fields, sizeof *e->param_values);
            for (int k = 0; k < n_fields; k++) {
                e->param_fields[k] = strdup (fields ? fields[k] : own[config][k]);
                e->param_values[k] = value_of (event, config, i, k);
            }
            e->n_param_fields = e->n_param_values = (size_t) n_fields;
        }
        u->episodes[j] = e;
    }
    return u;
}

/* A unit with the values its configuration draws. */
static Resil__UnitResult *make_unit (uint64_t id, uint32_t event, uint32_t config,
                                     uint32_t start, uint32_t count)
{
    return make_unit_fields (id, event, config, start, count, (int) config, NULL);
}

static void free_unit (Resil__UnitResult *u)
{
    resil__unit_result__free_unpacked (u, NULL);
}

static int setup (void **state)
{
    (void) state;
    if (tu_db_create ("resil_test_db_params", s_db, sizeof s_db, s_ci, sizeof s_ci) != 0)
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

/* resil.configs.params lists the distributions by field path, a plain
 * configuration has no such key, and so does the stored spec. */
static void test_configs_json (void **state)
{
    (void) state;
    char *t = tu_query_text (s_ci, "SELECT config_idx, params -> 'distributions', "
                                   "(params ->> 'fragility_factor')::float8 "
                                   "FROM resil.configs ORDER BY 1");
    assert_string_equal (t, "0|<null>|0.8\n"
                            "1|{\"fragility_factor\": {\"lognormal\": {\"sigma\": 0.1, "
                            "\"median\": 0.8}}}|0.8\n"
                            "2|{\"flood.delay_h\": {\"triangular\": {\"max\": 3.0, \"min\": 0.5, "
                            "\"mode\": 1.0}}, \"fragility_factor\": {\"lognormal\": {\"sigma\": "
                            "0.1, \"median\": 0.8}}}|0.8\n");
    free (t);
    assert_int_equal (tu_query_long (s_ci, "SELECT count(*) FROM resil.studies, "
                                           "jsonb_array_elements (spec -> 'configs') c "
                                           "WHERE c ? 'distributions'"),
                      2);
}

static char *counts (void)
{
    return tu_query_text (s_ci, "SELECT (SELECT count(*) FROM resil.episodes),"
                                " (SELECT count(*) FROM resil.episode_params),"
                                " (SELECT sum(value) FROM resil.episode_params)");
}

/* Every episode's values once, exactly as sent; the fast path (a fresh
 * batch) and the staged one (a batch overlapping stored episodes, with a
 * unit twice) agree; storing again changes nothing, even when a reissued
 * unit (which a worker never sends) held other values. */
static void test_store_once (void **state)
{
    (void) state;
    char err[512] = "";
    uint64_t n_new = 0;
    Resil__UnitResult *u[6] = {
        make_unit (1, 0, 0, 0, N_EP), make_unit (2, 0, 1, 0, 20), make_unit (3, 0, 2, 0, N_EP),
        make_unit (4, 1, 1, 0, N_EP), make_unit (5, 0, 1, 20, 20), make_unit (6, 0, 1, 10, 20),
    };
    const Resil__UnitResult *fresh[4] = {u[0], u[1], u[2], u[3]};
    if (db_store_units (s_conn, fresh, 4, &n_new, err, sizeof err) != 0)
        fail_msg ("db_store_units: %s", err);
    assert_int_equal (n_new, 20 + 3 * N_EP);
    /* Overlapping: u[5] covers 10..29, of which 20..29 are new here, and
     * comes twice. */
    const Resil__UnitResult *overlap[3] = {u[5], u[4], u[5]};
    if (db_store_units (s_conn, overlap, 3, &n_new, err, sizeof err) != 0)
        fail_msg ("db_store_units (staged): %s", err);
    assert_int_equal (n_new, 20);
    char *first = counts ();
    /* 4 x 40 episodes; values: 40 (f) + 80 (f-delay) + 40 (f, calm). */
    assert_true (strncmp (first, "160|160|", 8) == 0);
    for (int k = 0; k < 6; k++)
        for (size_t i = 0; i < u[k]->n_episodes; i++)
            for (size_t j = 0; j < u[k]->episodes[i]->n_param_values; j++)
                u[k]->episodes[i]->param_values[j] += 100.0;
    const Resil__UnitResult *all[6] = {u[0], u[1], u[2], u[3], u[4], u[5]};
    for (int round = 0; round < 2; round++) {
        if (db_store_units (s_conn, all, round ? 6 : 3, &n_new, err, sizeof err) != 0)
            fail_msg ("db_store_units again: %s", err);
        assert_int_equal (n_new, 0);
        char *again = counts ();
        assert_string_equal (first, again);
        free (again);
    }
    free (first);
    /* The values are the very doubles sent. */
    char *t = tu_query_text (s_ci, "SELECT count(*) FROM resil.episode_params p WHERE value = "
                                   "0.5 + event_idx + config_idx / 4.0 + episode / 64.0 "
                                   "+ (field = 'flood.delay_h')::int / 1024.0");
    assert_string_equal (t, "160\n");
    free (t);
    t = tu_query_text (s_ci, "SELECT field, count(*), count(DISTINCT episode) FROM "
                             "resil.episode_params GROUP BY 1 ORDER BY 1");
    assert_string_equal (t, "flood.delay_h|40|40\nfragility_factor|120|40\n");
    free (t);
    /* The view: names and metrics beside each value. */
    t = tu_query_text (s_ci, "SELECT event, config, episode, field, value, peak, auc FROM "
                             "resil.v_episode_params WHERE episode = 5 ORDER BY 1, 2, 4");
    assert_string_equal (t, "calm|f|5|fragility_factor|1.828125|2|4\n"
                            "storm|f|5|fragility_factor|0.828125|2|4\n"
                            "storm|f-delay|5|flood.delay_h|1.0791015625|2|4\n"
                            "storm|f-delay|5|fragility_factor|1.078125|2|4\n");
    free (t);
    for (int k = 0; k < 6; k++)
        free_unit (u[k]);
}

static void expect_refused (const Resil__UnitResult *u, const char *why)
{
    char err[512] = "";
    char *before = counts ();
    const Resil__UnitResult *ok = NULL;
    /* With a good unit beside it: the whole batch is refused. */
    Resil__UnitResult *good = make_unit (90, 1, 2, 0, 5);
    ok = good;
    const Resil__UnitResult *batch[2] = {ok, u};
    assert_int_equal (db_store_units (s_conn, batch, 2, NULL, err, sizeof err), -1);
    if (!strstr (err, why))
        fail_msg ("refused with '%s', wanted '%s'", err, why);
    assert_int_equal (PQstatus (s_conn), CONNECTION_OK);
    char *after = counts ();
    assert_string_equal (before, after);
    free (before);
    free (after);
    free_unit (good);
}

static void test_refused (void **state)
{
    (void) state;
    const char *one[] = {"fragility_factor"}, *bad[] = {"crews"}, *twice[] = {"k_v", "k_v"};
    Resil__UnitResult *u;
    u = make_unit_fields (10, 1, 1, 5, 3, 0, NULL); /* a worker that draws nothing */
    expect_refused (u, "unit 10 episode 5: its drawn values are not one for each of its "
                       "configuration's distributions (fragility_factor); a worker older "
                       "than them?");
    free_unit (u);
    u = make_unit_fields (11, 1, 0, 5, 3, 1, one);
    expect_refused (u, "unit 11 episode 5: drawn values for a configuration (0) without "
                       "distributions");
    free_unit (u);
    u = make_unit_fields (12, 1, 2, 5, 3, 1, one);
    expect_refused (u, "unit 12 episode 5: its drawn values are not one for each of its "
                       "configuration's distributions (flood.delay_h,fragility_factor)");
    free_unit (u);
    u = make_unit_fields (13, 1, 1, 5, 3, 1, bad);
    expect_refused (u, "unit 13 episode 5: parameter field \"crews\" is not one a distribution "
                       "may be on");
    free_unit (u);
    u = make_unit_fields (14, 1, 1, 5, 3, 2, twice);
    expect_refused (u, "unit 14 episode 5: parameter field \"k_v\" is given twice");
    free_unit (u);
    u = make_unit (15, 1, 1, 5, 3);
    u->episodes[1]->param_values[0] = NAN;
    expect_refused (u, "unit 15 episode 6: fragility_factor = nan is negative or not finite");
    u->episodes[1]->param_values[0] = -1;
    expect_refused (u, "unit 15 episode 6: fragility_factor = -1 is negative or not finite");
    u->episodes[1]->n_param_values = 0;
    expect_refused (u, "unit 15 episode 6: 1 parameter fields but 0 values");
    u->episodes[1]->n_param_values = 1;
    free_unit (u);
}

/* Both groups get their rights on the new table and view by
 * resil.apply_grants, which migrations run (the groups are the
 * cluster's; db_roles_setup makes them when missing). */
static void test_grants (void **state)
{
    (void) state;
    char err[512];
    if (db_roles_setup (s_conn, err, sizeof err) != 0)
        fail_msg ("db_roles_setup: %s", err);
    char *t = tu_query_text (
        s_ci, "SELECT has_table_privilege ('resil_writer', 'resil.episode_params', 'INSERT'),"
              " has_table_privilege ('resil_writer', 'resil.episode_params', 'SELECT'),"
              " has_table_privilege ('resil_analyst', 'resil.episode_params', 'SELECT'),"
              " has_table_privilege ('resil_analyst', 'resil.v_episode_params', 'SELECT'),"
              " has_table_privilege ('resil_analyst', 'resil.episode_params', 'INSERT'),"
              " has_table_privilege ('resil_writer', 'resil.episode_params', 'TRUNCATE')");
    assert_string_equal (t, "t|t|t|t|f|f\n");
    free (t);
}

/* The values go with their episodes, and so with their study. */
static void test_cascade (void **state)
{
    (void) state;
    assert_int_equal (tu_exec (s_ci, "DELETE FROM resil.episodes WHERE config_idx = 2 AND "
                                     "episode < 10"),
                      0);
    assert_int_equal (tu_query_long (s_ci, "SELECT count(*) FROM resil.episode_params WHERE "
                                           "config_idx = 2"),
                      2 * (N_EP - 10));
    assert_int_equal (tu_exec (s_ci, "DELETE FROM resil.studies"), 0);
    assert_int_equal (tu_query_long (s_ci, "SELECT count(*) FROM resil.episode_params"), 0);
}

int main (void)
{
    tu_base_conninfo ();
    const struct CMUnitTest tests[] = {
        cmocka_unit_test (test_configs_json), cmocka_unit_test (test_store_once),
        cmocka_unit_test (test_refused),      cmocka_unit_test (test_grants),
        cmocka_unit_test (test_cascade),
    };
    return cmocka_run_group_tests (tests, setup, teardown);
}
