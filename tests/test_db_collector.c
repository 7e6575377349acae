/*
 * test_db_collector.c - the collector actor against a real database and a
 * stand-in broker (a ROUTER socket driven by the test): it says Hello with
 * a reachable endpoint, stores pushed results and acknowledges each unit
 * only once stored, drops corrupt and foreign messages without acking,
 * answers Finalize with Finalized(ok) after the summaries are committed,
 * and exits 0 on Bye.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdlib.h>

#include <cmocka.h>

#include "collector.h"
#include "db.h"
#include "trust.h"
#include "wire.h"
#include "testdb.h"

#define STUDY_ID "coll-test-000000000001"

static char s_db[128], s_ci[4096];
/* The stand-in broker's lease secret, given in its Welcome. */
static const uint8_t s_secret[TRUST_SECRET_LEN] = {
    1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16,
    17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28, 29, 30, 31, 32};

static int setup (void **state)
{
    (void) state;
    PGconn *c = NULL;
    if (tu_db_open ("resil_test_db_collector", s_db, sizeof s_db, s_ci, sizeof s_ci, &c) != 0)
        return -1;
    char err[512];
    area_t *a = area_new (2, 1, 1, 1, 1, 1);
    snprintf (a->name, sizeof a->name, "coll-area");
    a->srid = 32617;
    a->node_x[1] = 100;
    a->edge_from[0] = 0, a->edge_to[0] = 1, a->edge_length[0] = 100;
    a->cust_node[0] = 1, a->cust_count[0] = 5, a->cust_x[0] = 100, a->cust_y[0] = 1;
    double box[4] = {-10, -10, 500, 500};
    memcpy (a->patch_box, box, sizeof box);
    study_t s = {0};
    snprintf (s.name, sizeof s.name, "coll-test");
    snprintf (s.id, sizeof s.id, STUDY_ID);
    s.episodes = 4;
    s.unit_episodes = 2;
    s.n_configs = 1;
    s.configs = calloc (1, sizeof *s.configs);
    config_defaults (&s.configs[0]);
    event_t ev = {0};
    event_alloc (&ev, 2, 1, 2);
    snprintf (ev.name, sizeof ev.name, "ev0");
    ev.observed[1] = 3;
    int rc = db_store_study (c, &s, a, &ev, 1, err, sizeof err);
    if (rc != 0)
        fprintf (stderr, "%s\n", err);
    event_free (&ev);
    study_clear (&s);
    area_destroy (&a);
    PQfinish (c);
    return rc;
}

static int teardown (void **state)
{
    (void) state;
    tu_db_drop (s_db);
    return 0;
}

/* Receives one envelope from the collector on the ROUTER, skipping
 * heartbeats unless keep_hb; NULL on timeout. *id gets the routing id
 * (caller destroys). */
static Resil__Envelope *recv_env (zsock_t *router, zframe_t **id, int timeout_ms, bool keep_hb)
{
    zpoller_t *p = zpoller_new (router, NULL);
    int64_t end = zclock_mono () + timeout_ms;
    Resil__Envelope *env = NULL;
    while (!env && zclock_mono () < end) {
        if (!zpoller_wait (p, (int) (end - zclock_mono ())))
            break;
        zmsg_t *m = zmsg_recv (router);
        zframe_t *who = zmsg_pop (m);
        /* Like a broker, answer every message with a heartbeat so the
         * collector never finds us silent. */
        Resil__Envelope hb_env = RESIL__ENVELOPE__INIT;
        Resil__Heartbeat hb = RESIL__HEARTBEAT__INIT;
        hb_env.body_case = RESIL__ENVELOPE__BODY_HEARTBEAT;
        hb_env.heartbeat = &hb;
        if (who)
            wire_send_to (router, who, &hb_env);
        zframe_t *body = zmsg_last (m);
        char err[256];
        env = body ? wire_unpack (body, err, sizeof err) : NULL;
        zmsg_destroy (&m);
        if (env && !keep_hb && env->body_case == RESIL__ENVELOPE__BODY_HEARTBEAT) {
            wire_free (env);
            env = NULL;
        }
        if (env && id) {
            zframe_destroy (id);
            *id = who;
        } else
            zframe_destroy (&who);
    }
    zpoller_destroy (&p);
    return env;
}

static Resil__Envelope *recv_from (zsock_t *router, zframe_t **id, int timeout_ms)
{
    return recv_env (router, id, timeout_ms, false);
}

static Resil__UnitResult *unit (uint64_t id, const char *study, uint32_t start)
{
    Resil__UnitResult *u = calloc (1, sizeof *u);
    resil__unit_result__init (u);
    u->unit_id = id;
    u->study_id = strdup (study);
    u->worker = strdup ("w");
    u->n_episodes = 2;
    u->episodes = calloc (2, sizeof *u->episodes);
    for (int i = 0; i < 2; i++) {
        Resil__EpisodeResult *e = calloc (1, sizeof *e);
        resil__episode_result__init (e);
        e->episode = start + (uint32_t) i;
        e->peak = 5 * i;
        e->duration = 2 * i;
        e->auc = 7 * i;
        u->episodes[i] = e;
    }
    /* Leased, as a broker would (unsecured: no worker key). */
    u->episode_start = start;
    u->episode_count = 2;
    trust_lease_t l = {study, id, 0, 0, start, 2, ""};
    u->token.data = malloc (TRUST_TOKEN_LEN);
    u->token.len = TRUST_TOKEN_LEN;
    assert_int_equal (trust_token (s_secret, &l, u->token.data), 0);
    return u;
}

/* A unit whose episodes carry their customer-hours on feeder 3. */
static Resil__UnitResult *unit_with_feeder (uint64_t id, uint32_t start)
{
    Resil__UnitResult *u = unit (id, STUDY_ID, start);
    for (size_t i = 0; i < u->n_episodes; i++) {
        Resil__EpisodeResult *e = u->episodes[i];
        if (e->auc <= 0)
            continue;
        e->n_feeder_ids = e->n_feeder_cust_hours = 1;
        e->feeder_ids = calloc (1, sizeof *e->feeder_ids);
        e->feeder_cust_hours = calloc (1, sizeof *e->feeder_cust_hours);
        e->feeder_ids[0] = 3;
        e->feeder_cust_hours[0] = e->auc;
    }
    return u;
}

static void push_unit (zsock_t *push, Resil__UnitResult *u)
{
    Resil__Envelope env = RESIL__ENVELOPE__INIT;
    env.body_case = RESIL__ENVELOPE__BODY_RESULT;
    env.result = u;
    assert_int_equal (wire_send (push, &env), 0);
    resil__unit_result__free_unpacked (u, NULL);
}

static void send_to (zsock_t *router, zframe_t *id, Resil__Envelope *env)
{
    assert_int_equal (wire_send_to (router, id, env), 0);
}

/* A collector actor with this test as its broker: a ROUTER it says Hello
 * to (checked), welcomed into STUDY_ID, and a PUSH connected to the
 * endpoint it advertised. */
typedef struct {
    zsock_t *router, *push;
    zactor_t *actor;
    zframe_t *id;             /* the collector's routing id */
    char broker_ep[64], endpoint[256];
    collector_args_t args;
} rig_t;

static void rig_start (rig_t *r, uint32_t sessions)
{
    memset (r, 0, sizeof *r);
    r->router = zsock_new (ZMQ_ROUTER);
    int port = zsock_bind (r->router, "tcp://127.0.0.1:*");
    assert_true (port > 0);
    snprintf (r->broker_ep, sizeof r->broker_ep, "tcp://127.0.0.1:%d", port);
    collector_args_defaults (&r->args);
    r->args.broker = r->broker_ep;
    r->args.bind = "tcp://127.0.0.1:*";
    r->args.db_conninfo = s_ci;
    r->args.heartbeat_ms = 200;
    r->args.sessions = sessions;
    r->actor = zactor_new (collector_actor, &r->args);
    assert_non_null (r->actor);

    Resil__Envelope *hello = recv_from (r->router, &r->id, 10000);
    assert_non_null (hello);
    assert_int_equal (hello->body_case, RESIL__ENVELOPE__BODY_HELLO);
    assert_int_equal (hello->hello->role, RESIL__ROLE__ROLE_COLLECTOR);
    snprintf (r->endpoint, sizeof r->endpoint, "%s", hello->hello->endpoint);
    wire_free (hello);
    assert_non_null (strstr (r->endpoint, "tcp://127.0.0.1:"));

    Resil__Envelope env = RESIL__ENVELOPE__INIT;
    Resil__Welcome welcome = RESIL__WELCOME__INIT;
    welcome.study_id = STUDY_ID;
    welcome.lease_secret.data = wire_bytes (s_secret);
    welcome.lease_secret.len = sizeof s_secret;
    env.body_case = RESIL__ENVELOPE__BODY_WELCOME;
    env.welcome = &welcome;
    send_to (r->router, r->id, &env);
    zclock_sleep (100);
    r->push = zsock_new (ZMQ_PUSH);
    assert_int_equal (zsock_connect (r->push, "%s", r->endpoint), 0);
}

/* Bye: the collector stores what is pending and its actor ends with 0. */
static void rig_stop (rig_t *r)
{
    Resil__Envelope env = RESIL__ENVELOPE__INIT;
    Resil__Bye bye = RESIL__BYE__INIT;
    bye.reason = "study complete";
    env.body_case = RESIL__ENVELOPE__BODY_BYE;
    env.bye = &bye;
    send_to (r->router, r->id, &env);
    zsock_set_rcvtimeo (zactor_sock (r->actor), 10000);
    char *line = zstr_recv (r->actor);
    assert_non_null (line);
    assert_string_equal (line, "DONE 0");
    zstr_free (&line);
    zactor_destroy (&r->actor);
    zframe_destroy (&r->id);
    zsock_destroy (&r->push);
    zsock_destroy (&r->router);
}

static void test_collector_round_trip (void **state)
{
    (void) state;
    rig_t rig;
    rig_start (&rig, 0);
    zsock_t *router = rig.router, *push = rig.push;
    zframe_t *id = rig.id;
    Resil__Envelope env = RESIL__ENVELOPE__INIT;
    /* Garbage, a foreign study, results whose lease token does not match
     * (another unit's, a tampered one, none) or whose episodes are not the
     * leased ones, two good units and a duplicate of one. */
    zstr_send (push, "not a protobuf envelope");
    push_unit (push, unit (99, "another-study", 0));
    Resil__UnitResult *forged = unit (98, STUDY_ID, 0);
    Resil__UnitResult *donor = unit (1, STUDY_ID, 0);
    memcpy (forged->token.data, donor->token.data, TRUST_TOKEN_LEN);
    resil__unit_result__free_unpacked (donor, NULL);
    push_unit (push, forged);
    forged = unit (97, STUDY_ID, 2);
    forged->token.data[5] ^= 1;
    push_unit (push, forged);
    forged = unit (96, STUDY_ID, 2);
    forged->token.len = 0;
    push_unit (push, forged);
    forged = unit (95, STUDY_ID, 0);
    forged->episodes[1]->episode = 3; /* leased 0..1 */
    push_unit (push, forged);
    push_unit (push, unit (1, STUDY_ID, 0));
    push_unit (push, unit (2, STUDY_ID, 2));
    push_unit (push, unit (1, STUDY_ID, 0));

    int acked[100] = {0}, n_acks = 0;
    while (n_acks < 3) {
        Resil__Envelope *a = recv_from (router, NULL, 10000);
        assert_non_null (a);
        if (a->body_case == RESIL__ENVELOPE__BODY_ACK) {
            assert_string_equal (a->ack->study_id, STUDY_ID);
            assert_true (a->ack->unit_id < 100);
            acked[a->ack->unit_id]++;
            n_acks++;
        }
        wire_free (a);
    }
    assert_int_equal (acked[1], 2);
    assert_int_equal (acked[2], 1);
    /* No further Ack comes: the foreign unit is never acknowledged. */
    Resil__Envelope *extra;
    while ((extra = recv_from (router, NULL, 600)) != NULL) {
        assert_int_not_equal (extra->body_case, RESIL__ENVELOPE__BODY_ACK);
        wire_free (extra);
    }
    for (int u = 95; u <= 99; u++)
        assert_int_equal (acked[u], 0);
    assert_int_equal (tu_query_long (s_ci, "SELECT count (*) FROM resil.episodes"), 4);

    Resil__Finalize fin = RESIL__FINALIZE__INIT;
    fin.study_id = STUDY_ID;
    env.body_case = RESIL__ENVELOPE__BODY_FINALIZE;
    env.finalize = &fin;
    send_to (router, id, &env);
    Resil__Envelope *done;
    while ((done = recv_from (router, NULL, 20000)) != NULL &&
           done->body_case != RESIL__ENVELOPE__BODY_FINALIZED)
        wire_free (done);
    assert_non_null (done);
    assert_int_equal (done->body_case, RESIL__ENVELOPE__BODY_FINALIZED);
    assert_true (done->finalized->ok);
    wire_free (done);
    assert_int_equal (tu_query_long (s_ci, "SELECT count (*) FROM resil.summaries"), 3);
    assert_int_equal (tu_query_long (s_ci, "SELECT n FROM resil.summaries "
                                           "WHERE metric = 'peak'"),
                      4);
    rig_stop (&rig);
}

/* Four storing sessions take batches side by side; every unit delivered
 * twice (the second copies arriving while the first are being stored by
 * other sessions) is acknowledged twice and stored once. */
static void test_sessions_store_once (void **state)
{
    (void) state;
    rig_t rig;
    rig_start (&rig, 4);
    long before = tu_query_long (s_ci, "SELECT count (*) FROM resil.episodes");
    enum { N = 400 };
    for (int copy = 0; copy < 2; copy++)
        for (uint32_t k = 0; k < N; k++)
            push_unit (rig.push, unit_with_feeder (1000 + k, 1000 + 2 * k));
    static int acked[N];
    int n_acks = 0;
    while (n_acks < 2 * N) {
        Resil__Envelope *a = recv_from (rig.router, NULL, 20000);
        assert_non_null (a);
        if (a->body_case == RESIL__ENVELOPE__BODY_ACK) {
            assert_true (a->ack->unit_id >= 1000 && a->ack->unit_id < 1000 + N);
            acked[a->ack->unit_id - 1000]++;
            n_acks++;
        }
        wire_free (a);
    }
    for (int k = 0; k < N; k++)
        assert_int_equal (acked[k], 2);
    assert_int_equal (tu_query_long (s_ci, "SELECT count (*) FROM resil.episodes"),
                      before + 2 * N);
    /* Each episode's one feeder value (its auc, 7 for the second of each
     * unit) was added once, and by more than one session (each adds into
     * rows of its own backend: the batches go round the idle sessions). */
    assert_int_equal (tu_query_long (s_ci, "SELECT sum (sum_cust_hours) FROM resil.feeder_hours"
                                           " WHERE feeder = 3"),
                      7 * N);
    assert_true (tu_query_long (s_ci, "SELECT count (DISTINCT shard) FROM resil.feeder_hours"
                                      " WHERE feeder = 3")
                 >= 2);
    rig_stop (&rig);
}

/* The summaries are written by a storing session: while they wait (here on
 * a lock the test holds on resil.summaries), the collector's own thread
 * keeps heartbeating, so a broker never finds it silent mid-finalize (issue
 * 10); once the lock is gone, Finalized(ok) comes. */
static void test_heartbeats_while_finalizing (void **state)
{
    (void) state;
    rig_t rig;
    rig_start (&rig, 0);
    push_unit (rig.push, unit (1, STUDY_ID, 0));
    Resil__Envelope *a = recv_from (rig.router, NULL, 10000);
    assert_non_null (a);
    assert_int_equal (a->body_case, RESIL__ENVELOPE__BODY_ACK);
    wire_free (a);

    PGconn *lock = PQconnectdb (s_ci);
    assert_int_equal (PQstatus (lock), CONNECTION_OK);
    PQclear (PQexec (lock, "BEGIN"));
    PGresult *r = PQexec (lock, "LOCK TABLE resil.summaries IN ACCESS EXCLUSIVE MODE");
    assert_int_equal (PQresultStatus (r), PGRES_COMMAND_OK);
    PQclear (r);

    Resil__Finalize fin = RESIL__FINALIZE__INIT;
    fin.study_id = STUDY_ID;
    Resil__Envelope env = RESIL__ENVELOPE__INIT;
    env.body_case = RESIL__ENVELOPE__BODY_FINALIZE;
    env.finalize = &fin;
    send_to (rig.router, rig.id, &env);
    /* 1.5 s blocked, 7.5 heartbeat intervals: heartbeats keep coming and
     * no Finalized does. */
    int beats = 0;
    int64_t end = zclock_mono () + 1500;
    while (zclock_mono () < end) {
        Resil__Envelope *e = recv_env (rig.router, NULL, (int) (end - zclock_mono ()), true);
        if (!e)
            break;
        assert_int_not_equal (e->body_case, RESIL__ENVELOPE__BODY_FINALIZED);
        beats += e->body_case == RESIL__ENVELOPE__BODY_HEARTBEAT;
        wire_free (e);
    }
    assert_true (beats >= 5);
    PQclear (PQexec (lock, "COMMIT"));
    PQfinish (lock);
    Resil__Envelope *done;
    while ((done = recv_from (rig.router, NULL, 20000)) != NULL
           && done->body_case != RESIL__ENVELOPE__BODY_FINALIZED)
        wire_free (done);
    assert_non_null (done);
    assert_true (done->finalized->ok);
    wire_free (done);
    rig_stop (&rig);
}

int main (void)
{
    tu_base_conninfo ();
    const struct CMUnitTest tests[] = {
        cmocka_unit_test (test_collector_round_trip),
        cmocka_unit_test (test_sessions_store_once),
        cmocka_unit_test (test_heartbeats_while_finalizing),
    };
    return cmocka_run_group_tests (tests, setup, teardown);
}
