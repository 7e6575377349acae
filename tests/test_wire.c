/*
 * test_wire.c - the wire module: envelopes survive a round trip; corrupt
 * bytes, a foreign protobuf, a wrong version and an empty body are refused
 * with their exact reasons; the study blob round trip is exact on a
 * hand-built area, on a hand-built sewer layer with flood configurations and
 * on the synthetic "tiny" area; any changed input byte changes the blob's
 * hash and equal inputs give equal bytes; a blob with a malformed sewer
 * layer is refused with area_validate's reason.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "compile.h"
#include "params.h"
#include "spec.h"
#include "synth.h"
#include "wire.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ---- Envelopes ---------------------------------------------------------- */

static void test_envelope_round_trip (void **state)
{
    (void) state;
    uint8_t hash[32];
    for (int i = 0; i < 32; i++)
        hash[i] = (uint8_t) (i * 7 + 1);
    Resil__WorkUnit w = RESIL__WORK_UNIT__INIT;
    w.unit_id = 0x123456789abcULL;
    w.study_id = "tiny-0123456789ab";
    w.blob_hash.data = hash;
    w.blob_hash.len = 32;
    w.event = 3;
    w.config = 4;
    w.episode_start = 16;
    w.episode_count = 16;
    w.attempt = 2;
    Resil__Envelope env = RESIL__ENVELOPE__INIT;
    env.version = 99; /* wire_pack stamps the real version whatever this says */
    env.body_case = RESIL__ENVELOPE__BODY_WORK;
    env.work = &w;

    zframe_t *f = wire_pack (&env);
    assert_non_null (f);
    assert_int_equal (env.version, 99); /* the caller's message is untouched */
    char err[256] = "";
    Resil__Envelope *got = wire_unpack (f, err, sizeof err);
    assert_non_null (got);
    assert_int_equal (got->version, RESIL_PROTOCOL_VERSION);
    assert_int_equal (got->body_case, RESIL__ENVELOPE__BODY_WORK);
    assert_string_equal (wire_body_name (got), "work");
    assert_int_equal (got->work->unit_id, w.unit_id);
    assert_string_equal (got->work->study_id, w.study_id);
    assert_int_equal (got->work->blob_hash.len, 32);
    assert_memory_equal (got->work->blob_hash.data, hash, 32);
    assert_int_equal (got->work->event, 3);
    assert_int_equal (got->work->config, 4);
    assert_int_equal (got->work->episode_start, 16);
    assert_int_equal (got->work->episode_count, 16);
    assert_int_equal (got->work->attempt, 2);
    wire_free (got);
    zframe_destroy (&f);

    /* A result with trajectories, the largest message on the wire. */
    uint32_t t1[] = {0, 5, 17, 3, 0}, t2[] = {0};
    Resil__EpisodeResult e1 = RESIL__EPISODE_RESULT__INIT, e2 = RESIL__EPISODE_RESULT__INIT;
    e1.episode = 7;
    e1.peak = 17;
    e1.duration = 3.25;
    e1.auc = 31.5;
    e1.n_failed = 2;
    e1.n_trajectory = 5;
    e1.trajectory = t1;
    /* The values an episode of an uncertain configuration drew. */
    char *pf[] = {"fragility_factor", "flood.delay_h"};
    double pv[] = {0.8125, 1.75};
    e1.n_param_fields = e1.n_param_values = 2;
    e1.param_fields = pf;
    e1.param_values = pv;
    e2.episode = 8;
    e2.n_trajectory = 1;
    e2.trajectory = t2;
    Resil__EpisodeResult *eps[] = {&e1, &e2};
    Resil__UnitResult r = RESIL__UNIT_RESULT__INIT;
    r.unit_id = 9;
    r.study_id = "s";
    r.event = 1;
    r.config = 2;
    r.n_episodes = 2;
    r.episodes = eps;
    r.worker = "host:1";
    Resil__Envelope env2 = RESIL__ENVELOPE__INIT;
    env2.body_case = RESIL__ENVELOPE__BODY_RESULT;
    env2.result = &r;
    f = wire_pack (&env2);
    got = wire_unpack (f, err, sizeof err);
    assert_non_null (got);
    assert_int_equal (got->result->n_episodes, 2);
    assert_int_equal (got->result->episodes[0]->episode, 7);
    assert_true (got->result->episodes[0]->duration == 3.25);
    assert_true (got->result->episodes[0]->auc == 31.5);
    assert_int_equal (got->result->episodes[0]->n_trajectory, 5);
    assert_memory_equal (got->result->episodes[0]->trajectory, t1, sizeof t1);
    assert_int_equal (got->result->episodes[1]->n_trajectory, 1);
    assert_int_equal (got->result->episodes[0]->n_param_fields, 2);
    assert_string_equal (got->result->episodes[0]->param_fields[1], "flood.delay_h");
    assert_memory_equal (got->result->episodes[0]->param_values, pv, sizeof pv);
    assert_int_equal (got->result->episodes[1]->n_param_values, 0);
    assert_string_equal (got->result->worker, "host:1");
    wire_free (got);
    zframe_destroy (&f);
}

/* Packs env as it is, without wire_pack's version stamp. */
static zframe_t *raw_frame (const Resil__Envelope *env)
{
    size_t n = resil__envelope__get_packed_size (env);
    zframe_t *f = zframe_new (NULL, n);
    if (n)
        resil__envelope__pack (env, zframe_data (f));
    return f;
}

/* This build's protocol version as a string literal, for the refusals. */
#define S_STR(x) #x
#define S_XSTR(x) S_STR (x)
#define SPEAKS " (this build speaks " S_XSTR (RESIL_PROTOCOL_VERSION) ")"

static void expect_refused (zframe_t *f, const char *reason)
{
    char err[256] = "";
    Resil__Envelope *env = wire_unpack (f, err, sizeof err);
    assert_null (env);
    assert_string_equal (err, reason);
}

static void test_refusals (void **state)
{
    (void) state;
    /* Wrong version. */
    Resil__Heartbeat hb = RESIL__HEARTBEAT__INIT;
    hb.seq = 5;
    Resil__Envelope env = RESIL__ENVELOPE__INIT;
    env.version = 7;
    env.body_case = RESIL__ENVELOPE__BODY_HEARTBEAT;
    env.heartbeat = &hb;
    zframe_t *f = raw_frame (&env);
    expect_refused (f, "protocol version 7 not supported" SPEAKS);
    zframe_destroy (&f);

    /* Version missing (an Envelope from a build that never set it). */
    env.version = 0;
    f = raw_frame (&env);
    expect_refused (f, "protocol version missing" SPEAKS);
    zframe_destroy (&f);

    /* Empty body. */
    Resil__Envelope empty = RESIL__ENVELOPE__INIT;
    empty.version = RESIL_PROTOCOL_VERSION;
    f = raw_frame (&empty);
    assert_int_equal (zframe_size (f), 2); /* just the version field */
    expect_refused (f, "envelope has an empty body");
    zframe_destroy (&f);

    /* A zero-length frame decodes to nothing at all. */
    f = zframe_new (NULL, 0);
    expect_refused (f, "protocol version missing" SPEAKS);
    zframe_destroy (&f);

    /* Corrupt bytes: a varint that never ends. */
    static const uint8_t junk[] = {0x08, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff,
                                   0xff, 0xff, 0xff, 0xff};
    f = zframe_new (junk, sizeof junk);
    expect_refused (f, "not a resil Envelope: protobuf decode failed (12 bytes)");
    zframe_destroy (&f);

    /* A valid envelope cut short inside its body. */
    Resil__Bye bye = RESIL__BYE__INIT;
    bye.reason = "a long enough reason to be cut in the middle";
    Resil__Envelope benv = RESIL__ENVELOPE__INIT;
    benv.body_case = RESIL__ENVELOPE__BODY_BYE;
    benv.bye = &bye;
    zframe_t *whole = wire_pack (&benv);
    zframe_t *cut = zframe_new (zframe_data (whole), zframe_size (whole) - 10);
    char expect[128];
    snprintf (expect, sizeof expect, "not a resil Envelope: protobuf decode failed (%zu bytes)",
              zframe_size (cut));
    expect_refused (cut, expect);
    zframe_destroy (&cut);
    zframe_destroy (&whole);

    /* A foreign protobuf: some other message whose field 1 is a string,
     * where the Envelope has its varint version. */
    size_t n = resil__bye__get_packed_size (&bye);
    uint8_t *buf = malloc (n);
    resil__bye__pack (&bye, buf);
    f = zframe_new (buf, n);
    snprintf (expect, sizeof expect, "not a resil Envelope: protobuf decode failed (%zu bytes)", n);
    expect_refused (f, expect);
    zframe_destroy (&f);
    free (buf);

    /* A foreign protobuf that shares no field number with the Envelope
     * (field 5, a varint) decodes with unknown fields only: no version. */
    static const uint8_t foreign[] = {0x28, 0x2a};
    f = zframe_new (foreign, sizeof foreign);
    expect_refused (f, "protocol version missing" SPEAKS);
    zframe_destroy (&f);

    /* NULL frame. */
    expect_refused (NULL, "missing frame");
}

/* Messages through real sockets: a ROUTER sees the DEALER's routing id and
 * answers it; a refused message leaves both sides working. */
static void test_sockets (void **state)
{
    (void) state;
    zsock_t *router = zsock_new (ZMQ_ROUTER);
    assert_non_null (router);
    int port = zsock_bind (router, "tcp://127.0.0.1:*");
    assert_true (port > 0);
    zsock_t *dealer = zsock_new (ZMQ_DEALER);
    assert_int_equal (zsock_connect (dealer, "tcp://127.0.0.1:%d", port), 0);
    zsock_set_rcvtimeo (router, 5000);
    zsock_set_rcvtimeo (dealer, 5000);

    /* Garbage first: the receiver refuses it and goes on. */
    zstr_send (dealer, "not protobuf at all \xff\xff");
    Resil__Hello h = RESIL__HELLO__INIT;
    h.role = RESIL__ROLE__ROLE_WORKER;
    h.name = "w:1";
    h.credit = 3;
    Resil__Envelope env = RESIL__ENVELOPE__INIT;
    env.body_case = RESIL__ENVELOPE__BODY_HELLO;
    env.hello = &h;
    assert_int_equal (wire_send (dealer, &env), 0);

    char err[256];
    zmsg_t *m = zmsg_recv (router);
    assert_non_null (m);
    zframe_t *rid = zmsg_pop (m);
    zframe_t *body = zmsg_pop (m);
    assert_null (wire_unpack (body, err, sizeof err));
    zframe_destroy (&body);
    zframe_destroy (&rid);
    zmsg_destroy (&m);

    m = zmsg_recv (router);
    rid = zmsg_pop (m);
    body = zmsg_pop (m);
    Resil__Envelope *got = wire_unpack (body, err, sizeof err);
    assert_non_null (got);
    assert_int_equal (got->body_case, RESIL__ENVELOPE__BODY_HELLO);
    assert_int_equal (got->hello->credit, 3);
    assert_string_equal (got->hello->name, "w:1");
    wire_free (got);

    Resil__Bye bye = RESIL__BYE__INIT;
    bye.reason = "done";
    Resil__Envelope benv = RESIL__ENVELOPE__INIT;
    benv.body_case = RESIL__ENVELOPE__BODY_BYE;
    benv.bye = &bye;
    assert_int_equal (wire_send_to (router, rid, &benv), 0);
    zframe_t *back = zframe_recv (dealer);
    assert_non_null (back);
    got = wire_unpack (back, err, sizeof err);
    assert_non_null (got);
    assert_string_equal (got->bye->reason, "done");
    wire_free (got);
    zframe_destroy (&back);
    zframe_destroy (&body);
    zframe_destroy (&rid);
    zmsg_destroy (&m);
    zsock_destroy (&dealer);
    zsock_destroy (&router);
}

/* ---- Study blob ----------------------------------------------------------- */

/* A hand-built two-feeder area with values in every array that a
 * conversion slip (float/double, uint8/uint32, order) would change. */
static area_t *hand_area (void)
{
    area_t *a = area_new (6, 4, 2, 3, 2, 1);
    assert_non_null (a);
    snprintf (a->name, sizeof a->name, "hand-built");
    a->srid = 32617;
    for (uint32_t i = 0; i < 6; i++) {
        a->node_x[i] = 331000.125 + i * 17.3;
        a->node_y[i] = 4690000.5 - i * 0.1;
    }
    /* feeder 0: 0 -> 1 -> 2, 1 -> 3; feeder 1: 4 -> 5 */
    uint32_t from[] = {0, 1, 1, 4}, to[] = {1, 2, 3, 5};
    uint8_t kind[] = {KIND_PRIMARY, KIND_LATERAL, KIND_SERVICE, KIND_SECONDARY};
    uint8_t oh[] = {1, 0, 1, 1};
    for (uint32_t i = 0; i < 4; i++) {
        a->edge_from[i] = from[i];
        a->edge_to[i] = to[i];
        a->edge_kind[i] = kind[i];
        a->edge_overhead[i] = oh[i];
        a->edge_veg[i] = 0.1f + 0.2f * (float) i;
        a->edge_length[i] = 100.0 / 3.0 * (i + 1);
        a->edge_patch[i] = i % 2;
        a->edge_feeder[i] = i < 3 ? 0 : 1;
    }
    a->feeder_root[0] = 0;
    a->feeder_root[1] = 4;
    uint32_t cn[] = {2, 3, 5}, cc[] = {1, 7, 250};
    for (uint32_t i = 0; i < 3; i++) {
        a->cust_x[i] = a->node_x[cn[i]] + 1e-7;
        a->cust_y[i] = a->node_y[cn[i]] - 3.0;
        a->cust_count[i] = cc[i];
        a->cust_node[i] = cn[i];
    }
    double box[] = {330000, 4688000, 333000, 4691000, 333000, 4688000, 336000, 4691000};
    memcpy (a->patch_box, box, sizeof box);
    a->depot_x[0] = 331500.75;
    a->depot_y[0] = 4689999.0;
    return a;
}

static void hand_study (study_t *s)
{
    memset (s, 0, sizeof *s);
    snprintf (s->name, sizeof s->name, "hand");
    snprintf (s->id, sizeof s->id, "hand-0123456789ab");
    s->seed = 0xfedcba9876543210ULL;
    s->episodes = 64;
    s->unit_episodes = 16;
    snprintf (s->area_source.generator, sizeof s->area_source.generator, "synthetic");
    snprintf (s->area_source.preset, sizeof s->area_source.preset, "tiny");
    s->area_source.seed = 7;
    s->n_event_names = 2;
    s->event_names = calloc (2, sizeof *s->event_names);
    snprintf (s->event_names[0], 64, "storm-a");
    snprintf (s->event_names[1], 64, "storm-b");
    s->n_configs = 2;
    s->configs = calloc (2, sizeof *s->configs);
    config_defaults (&s->configs[0]);
    config_defaults (&s->configs[1]);
    config_t *c = &s->configs[1];
    snprintf (c->name, sizeof c->name, "odd values");
    c->fragility_factor = 0.8125;
    for (int k = 0; k < KIND_COUNT; k++) {
        c->kind[k].theta = 30.0 + k / 3.0;
        c->kind[k].beta = 0.25 + k * 0.01;
    }
    c->k_v = 0.33;
    c->l_ref = 99.5;
    c->services_overhead = true;
    c->crews = 6;
    c->repair_min_h = 2;
    c->repair_max_h = 4;
    c->speed_kmh = 37.5;
    c->policy = POLICY_HYBRID;
    c->w_c = 1.5;
    c->w_b = 0.5;
    c->w_d = 2.25;
    c->backlog_ramp_h = 12;
    c->repair_start = REPAIR_DURING;
    c->safety_gust = 18.5;
    c->flood = true;
    c->flood_delay_h = 1.75;
    c->front_min_m = 120.5;
    c->front_extra_m = 33.25;
    c->grow_min_m = 31.5;
    c->grow_max_m = 58.125;
    c->r_max_m = 240.0625;
    c->shrink_min_m = 29.5;
    c->shrink_max_m = 61.75;
    s->ladder_tolerance = 0.05;
}

static event_t *hand_events (uint32_t n_patches)
{
    event_t *ev = calloc (2, sizeof *ev);
    assert_int_equal (event_alloc (&ev[0], 3, n_patches, 4), 0);
    snprintf (ev[0].name, sizeof ev[0].name, "storm-a");
    ev[0].start_unix = 1718000000;
    for (uint32_t i = 0; i < 3 * n_patches; i++)
        ev[0].gust[i] = 12.5f + 0.1f * (float) i;
    for (uint32_t i = 0; i < 4; i++)
        ev[0].observed[i] = i * 11;
    /* An event without observation. */
    assert_int_equal (event_alloc (&ev[1], 2, n_patches, 0), 0);
    snprintf (ev[1].name, sizeof ev[1].name, "storm-b");
    ev[1].start_unix = -5;
    for (uint32_t i = 0; i < 2 * n_patches; i++)
        ev[1].gust[i] = 30.0f - (float) i;
    return ev;
}

static void free_events (event_t *ev, uint32_t n)
{
    for (uint32_t i = 0; i < n; i++)
        event_free (&ev[i]);
    free (ev);
}

#define SAME_ARRAY(field, n) \
    do { \
        if ((n) > 0) \
            assert_memory_equal (x->field, y->field, (size_t) (n) * sizeof *x->field); \
    } while (0)

static void assert_area_equal (const area_t *x, const area_t *y)
{
    assert_string_equal (x->name, y->name);
    assert_int_equal (x->srid, y->srid);
    assert_int_equal (x->n_nodes, y->n_nodes);
    assert_int_equal (x->n_edges, y->n_edges);
    assert_int_equal (x->n_feeders, y->n_feeders);
    assert_int_equal (x->n_customers, y->n_customers);
    assert_int_equal (x->n_patches, y->n_patches);
    assert_int_equal (x->n_depots, y->n_depots);
    SAME_ARRAY (node_x, x->n_nodes);
    SAME_ARRAY (node_y, x->n_nodes);
    SAME_ARRAY (edge_from, x->n_edges);
    SAME_ARRAY (edge_to, x->n_edges);
    SAME_ARRAY (edge_kind, x->n_edges);
    SAME_ARRAY (edge_overhead, x->n_edges);
    SAME_ARRAY (edge_veg, x->n_edges);
    SAME_ARRAY (edge_length, x->n_edges);
    SAME_ARRAY (edge_patch, x->n_edges);
    SAME_ARRAY (edge_feeder, x->n_edges);
    SAME_ARRAY (feeder_root, x->n_feeders);
    SAME_ARRAY (cust_x, x->n_customers);
    SAME_ARRAY (cust_y, x->n_customers);
    SAME_ARRAY (cust_count, x->n_customers);
    SAME_ARRAY (cust_node, x->n_customers);
    SAME_ARRAY (patch_box, 4 * x->n_patches);
    SAME_ARRAY (depot_x, x->n_depots);
    SAME_ARRAY (depot_y, x->n_depots);
    assert_int_equal (x->sewer_x != NULL, y->sewer_x != NULL);
    assert_int_equal (x->n_sewer_nodes, y->n_sewer_nodes);
    assert_int_equal (x->n_conduits, y->n_conduits);
    assert_int_equal (x->n_vertices, y->n_vertices);
    assert_int_equal (x->n_pumps, y->n_pumps);
    if (x->sewer_x) {
        SAME_ARRAY (sewer_x, x->n_sewer_nodes);
        SAME_ARRAY (sewer_y, x->n_sewer_nodes);
        SAME_ARRAY (conduit_from, x->n_conduits);
        SAME_ARRAY (conduit_to, x->n_conduits);
        SAME_ARRAY (conduit_length, x->n_conduits);
        SAME_ARRAY (conduit_vert, x->n_conduits + 1);
        SAME_ARRAY (vert_x, x->n_vertices);
        SAME_ARRAY (vert_y, x->n_vertices);
        SAME_ARRAY (pump_node, x->n_pumps);
        SAME_ARRAY (pump_power_node, x->n_pumps);
    }
}

static void assert_study_equal (const study_t *x, const study_t *y)
{
    assert_string_equal (x->name, y->name);
    assert_string_equal (x->id, y->id);
    assert_true (x->seed == y->seed);
    assert_int_equal (x->episodes, y->episodes);
    assert_int_equal (x->unit_episodes, y->unit_episodes);
    assert_string_equal (x->area_source.generator, y->area_source.generator);
    assert_string_equal (x->area_source.preset, y->area_source.preset);
    assert_true (x->area_source.seed == y->area_source.seed);
    assert_int_equal (x->n_event_names, y->n_event_names);
    for (uint32_t i = 0; i < x->n_event_names; i++)
        assert_string_equal (x->event_names[i], y->event_names[i]);
    assert_true (x->ladder_tolerance == y->ladder_tolerance);
    assert_int_equal (x->n_configs, y->n_configs);
    for (uint32_t i = 0; i < x->n_configs; i++) {
        const config_t *a = &x->configs[i], *b = &y->configs[i];
        assert_string_equal (a->name, b->name);
        assert_true (a->fragility_factor == b->fragility_factor);
        for (int k = 0; k < KIND_COUNT; k++) {
            assert_true (a->kind[k].theta == b->kind[k].theta);
            assert_true (a->kind[k].beta == b->kind[k].beta);
        }
        assert_true (a->k_v == b->k_v);
        assert_true (a->l_ref == b->l_ref);
        assert_int_equal (a->services_overhead, b->services_overhead);
        assert_int_equal (a->crews, b->crews);
        assert_true (a->repair_min_h == b->repair_min_h);
        assert_true (a->repair_max_h == b->repair_max_h);
        assert_true (a->speed_kmh == b->speed_kmh);
        assert_int_equal (a->policy, b->policy);
        assert_true (a->w_c == b->w_c);
        assert_true (a->w_b == b->w_b);
        assert_true (a->w_d == b->w_d);
        assert_true (a->backlog_ramp_h == b->backlog_ramp_h);
        assert_int_equal (a->repair_start, b->repair_start);
        assert_true (a->safety_gust == b->safety_gust);
        assert_int_equal (a->flood, b->flood);
        assert_true (a->flood_delay_h == b->flood_delay_h);
        assert_true (a->front_min_m == b->front_min_m);
        assert_true (a->front_extra_m == b->front_extra_m);
        assert_true (a->grow_min_m == b->grow_min_m);
        assert_true (a->grow_max_m == b->grow_max_m);
        assert_true (a->r_max_m == b->r_max_m);
        assert_true (a->shrink_min_m == b->shrink_min_m);
        assert_true (a->shrink_max_m == b->shrink_max_m);
        assert_memory_equal (a->dist, b->dist, sizeof a->dist);
    }
}

static void assert_events_equal (const event_t *x, const event_t *y, uint32_t n)
{
    for (uint32_t i = 0; i < n; i++) {
        assert_string_equal (x[i].name, y[i].name);
        assert_true (x[i].start_unix == y[i].start_unix);
        assert_int_equal (x[i].n_hours, y[i].n_hours);
        assert_int_equal (x[i].n_patches, y[i].n_patches);
        assert_int_equal (x[i].n_observed, y[i].n_observed);
        if (x[i].n_hours > 0 && x[i].n_patches > 0)
            assert_memory_equal (x[i].gust, y[i].gust,
                                 (size_t) x[i].n_hours * x[i].n_patches * sizeof (float));
        if (x[i].n_observed)
            assert_memory_equal (x[i].observed, y[i].observed,
                                 x[i].n_observed * sizeof (uint32_t));
    }
}

/* Packs, unpacks, compares everything, and checks that packing the
 * unpacked copy gives the very same bytes. */
static void round_trip (const study_t *s, const area_t *a, const event_t *ev, uint32_t n_ev)
{
    uint8_t *blob = NULL, hash[32];
    size_t len = 0;
    char err[512] = "";
    assert_int_equal (wire_study_pack (s, a, ev, n_ev, &blob, &len, hash, err, sizeof err), 0);
    assert_non_null (blob);
    assert_true (len > 0);
    uint8_t h2[32];
    assert_int_equal (wire_sha256 (blob, len, h2), 0);
    assert_memory_equal (hash, h2, 32);

    study_t s2;
    area_t *a2 = NULL;
    event_t *ev2 = NULL;
    uint32_t n2 = 0;
    assert_int_equal (wire_study_unpack (blob, len, &s2, &a2, &ev2, &n2, err, sizeof err), 0);
    assert_int_equal (n2, n_ev);
    assert_study_equal (s, &s2);
    assert_area_equal (a, a2);
    assert_events_equal (ev, ev2, n_ev);

    uint8_t *blob2 = NULL, hash2[32];
    size_t len2 = 0;
    assert_int_equal (wire_study_pack (&s2, a2, ev2, n2, &blob2, &len2, hash2, err, sizeof err), 0);
    assert_int_equal (len2, len);
    assert_memory_equal (blob2, blob, len);
    assert_memory_equal (hash2, hash, 32);

    free (blob);
    free (blob2);
    study_clear (&s2);
    area_destroy (&a2);
    free_events (ev2, n2);
}

static void test_blob_round_trip_hand (void **state)
{
    (void) state;
    study_t s;
    hand_study (&s);
    area_t *a = hand_area ();
    event_t *ev = hand_events (a->n_patches);
    round_trip (&s, a, ev, 2);
    /* No events and no configurations is a valid (if useless) blob too. */
    study_t bare;
    memset (&bare, 0, sizeof bare);
    round_trip (&bare, a, NULL, 0);
    study_clear (&s);
    area_destroy (&a);
    free_events (ev, 2);
}

static void test_blob_round_trip_tiny (void **state)
{
    (void) state;
    char err[512] = "";
    study_t s;
    char path[4096];
    const char *src = getenv ("RESIL_SOURCE_DIR");
    snprintf (path, sizeof path, "%s/studies/tiny.json", src ? src : RESIL_SOURCE_DIR);
    assert_int_equal (spec_load_file (path, &s, err, sizeof err), 0);
    area_t *a = NULL;
    event_t *ev = NULL;
    uint32_t n = 0;
    if (study_compile (&s, NULL, &a, &ev, &n, err, sizeof err) != 0)
        fail_msg ("study_compile: %s", err);
    assert_true (a->n_edges > 100);
    assert_true (n >= 1);
    round_trip (&s, a, ev, n);
    study_compiled_free (&a, &ev, &n);
    study_clear (&s);
}

static void pack_hash (const study_t *s, const area_t *a, const event_t *ev, uint32_t n,
                       uint8_t hash[32])
{
    uint8_t *blob = NULL;
    size_t len = 0;
    char err[256];
    assert_int_equal (wire_study_pack (s, a, ev, n, &blob, &len, hash, err, sizeof err), 0);
    free (blob);
}

static void test_changed_byte_changes_hash (void **state)
{
    (void) state;
    study_t s;
    hand_study (&s);
    area_t *a = hand_area ();
    event_t *ev = hand_events (a->n_patches);
    uint8_t h0[32], h1[32], h2[32];
    pack_hash (&s, a, ev, 2, h0);
    pack_hash (&s, a, ev, 2, h1);
    assert_memory_equal (h0, h1, 32); /* deterministic */

    /* One bit of one coordinate. */
    uint8_t *p = (uint8_t *) &a->node_x[3];
    p[0] ^= 1;
    pack_hash (&s, a, ev, 2, h2);
    assert_memory_not_equal (h0, h2, 32);
    p[0] ^= 1;
    pack_hash (&s, a, ev, 2, h2);
    assert_memory_equal (h0, h2, 32);

    /* One gust, one config field, one overhead flag, the seed. */
    ev[1].gust[3] += 0.5f;
    pack_hash (&s, a, ev, 2, h2);
    assert_memory_not_equal (h0, h2, 32);
    ev[1].gust[3] -= 0.5f;
    s.configs[0].crews++;
    pack_hash (&s, a, ev, 2, h2);
    assert_memory_not_equal (h0, h2, 32);
    s.configs[0].crews--;
    a->edge_overhead[1] = 1;
    pack_hash (&s, a, ev, 2, h2);
    assert_memory_not_equal (h0, h2, 32);
    a->edge_overhead[1] = 0;
    s.seed++;
    pack_hash (&s, a, ev, 2, h2);
    assert_memory_not_equal (h0, h2, 32);
    s.seed--;
    pack_hash (&s, a, ev, 2, h2);
    assert_memory_equal (h0, h2, 32);

    study_clear (&s);
    area_destroy (&a);
    free_events (ev, 2);
}

static void test_blob_refusals (void **state)
{
    (void) state;
    study_t s;
    hand_study (&s);
    area_t *a = hand_area ();
    event_t *ev = hand_events (a->n_patches);
    uint8_t *blob = NULL, hash[32];
    size_t len = 0;
    char err[512] = "";

    /* An overhead flag that is not 0/1 would not survive as a bool. */
    a->edge_overhead[2] = 2;
    assert_int_equal (wire_study_pack (&s, a, ev, 2, &blob, &len, hash, err, sizeof err), -1);
    assert_string_equal (err, "area.edge_overhead[2]: must be 0 or 1, got 2");
    assert_null (blob);
    a->edge_overhead[2] = 1;

    assert_int_equal (wire_study_pack (&s, a, ev, 2, &blob, &len, hash, err, sizeof err), 0);
    study_t s2;
    area_t *a2 = NULL;
    event_t *ev2 = NULL;
    uint32_t n2 = 0;
    /* Truncated blob. */
    assert_int_equal (wire_study_unpack (blob, len - 7, &s2, &a2, &ev2, &n2, err, sizeof err), -1);
    char expect[128];
    snprintf (expect, sizeof expect, "study blob: protobuf decode failed (%zu bytes)", len - 7);
    assert_string_equal (err, expect);
    assert_null (a2);
    assert_null (ev2);
    free (blob);

    /* A blob whose arrays disagree (hand-made with protobuf-c directly). */
    Resil__Area am = RESIL__AREA__INIT;
    double xs[] = {1, 2};
    double ys[] = {1};
    am.n_node_x = 2;
    am.node_x = xs;
    am.n_node_y = 1;
    am.node_y = ys;
    Resil__Study sm = RESIL__STUDY__INIT;
    sm.area = &am;
    size_t n = resil__study__get_packed_size (&sm);
    uint8_t *bad = malloc (n);
    resil__study__pack (&sm, bad);
    assert_int_equal (wire_study_unpack (bad, n, &s2, &a2, &ev2, &n2, err, sizeof err), -1);
    assert_string_equal (err, "study blob: area node arrays differ in length");
    free (bad);

    study_clear (&s);
    area_destroy (&a);
    free_events (ev, 2);
}


/* A sewer layer on the hand area: manholes 0 -> 1 -> 2 (the wet well) plus
 * a branch 3 -> 1, a force main 2 -> 4 (the outfall), polylines of 2-4
 * vertices with coordinates that are not round numbers, one pump. */
static void add_hand_sewer (area_t *a)
{
    assert_int_equal (area_add_sewer (a, 5, 4, 11, 1), 0);
    double sx[] = {330100.125, 330300.5, 330500.75, 330300.25, 330650.0};
    double sy[] = {4688100.0, 4688110.5, 4688090.25, 4688300.0, 4688240.125};
    memcpy (a->sewer_x, sx, sizeof sx);
    memcpy (a->sewer_y, sy, sizeof sy);
    uint32_t from[] = {0, 1, 3, 2}, to[] = {1, 2, 1, 4}, off[] = {0, 3, 5, 9, 11};
    memcpy (a->conduit_from, from, sizeof from);
    memcpy (a->conduit_to, to, sizeof to);
    memcpy (a->conduit_vert, off, sizeof off);
    uint32_t v = 0;
    for (uint32_t c = 0; c < 4; c++) {
        uint32_t nv = off[c + 1] - off[c];
        double len = 0;
        for (uint32_t k = 0; k < nv; k++, v++) {
            double t = (double) k / (nv - 1);
            a->vert_x[v] = sx[from[c]] + t * (sx[to[c]] - sx[from[c]]) + (k && k < nv - 1 ? 3.5 : 0);
            a->vert_y[v] = sy[from[c]] + t * (sy[to[c]] - sy[from[c]]);
            if (k)
                len += hypot (a->vert_x[v] - a->vert_x[v - 1], a->vert_y[v] - a->vert_y[v - 1]);
        }
        a->conduit_length[c] = len;
    }
    a->pump_node[0] = 2;
    a->pump_power_node[0] = 3;
}

static void test_blob_round_trip_sewer (void **state)
{
    (void) state;
    study_t s;
    hand_study (&s);
    area_t *a = hand_area ();
    add_hand_sewer (a);
    char err[512];
    assert_int_equal (area_validate (a, err, sizeof err), 0);
    event_t *ev = hand_events (a->n_patches);
    round_trip (&s, a, ev, 2);

    /* The sewer layer and the flood settings are part of the hash. */
    uint8_t h0[32], h1[32];
    pack_hash (&s, a, ev, 2, h0);
    a->vert_y[6] += 0.25;
    pack_hash (&s, a, ev, 2, h1);
    assert_memory_not_equal (h0, h1, 32);
    a->vert_y[6] -= 0.25;
    a->pump_power_node[0] = 4;
    pack_hash (&s, a, ev, 2, h1);
    assert_memory_not_equal (h0, h1, 32);
    a->pump_power_node[0] = 3;
    s.configs[0].flood = true;
    pack_hash (&s, a, ev, 2, h1);
    assert_memory_not_equal (h0, h1, 32);
    s.configs[0].flood = false;
    s.configs[1].shrink_max_m += 1;
    pack_hash (&s, a, ev, 2, h1);
    assert_memory_not_equal (h0, h1, 32);
    s.configs[1].shrink_max_m -= 1;
    pack_hash (&s, a, ev, 2, h1);
    assert_memory_equal (h0, h1, 32);
    area_destroy (&a);

    /* A sewer layer without conduits or pumps still travels as a layer. */
    a = hand_area ();
    assert_int_equal (area_add_sewer (a, 2, 0, 0, 0), 0);
    a->sewer_x[1] = 5.5;
    round_trip (&s, a, ev, 2);
    area_destroy (&a);
    study_clear (&s);
    free_events (ev, 2);
}

/* Packs s/a (wire_study_pack does not validate), expects unpack to refuse
 * the blob with exactly the reason given, and leaves nothing allocated. */
static void expect_unpack_refused (const study_t *s, const area_t *a, const char *reason)
{
    uint8_t *blob = NULL, hash[32];
    size_t len = 0;
    char err[512] = "";
    assert_int_equal (wire_study_pack (s, a, NULL, 0, &blob, &len, hash, err, sizeof err), 0);
    study_t s2;
    area_t *a2 = NULL;
    event_t *ev2 = NULL;
    uint32_t n2 = 0;
    assert_int_equal (wire_study_unpack (blob, len, &s2, &a2, &ev2, &n2, err, sizeof err), -1);
    assert_string_equal (err, reason);
    assert_null (a2);
    assert_null (ev2);
    free (blob);
}

static void test_blob_refusals_sewer (void **state)
{
    (void) state;
    study_t s;
    hand_study (&s);
    area_t *a = hand_area ();
    add_hand_sewer (a);

    a->conduit_vert[2] = 2; /* conduit 1 would run backwards: 3 -> 2 */
    expect_unpack_refused (&s, a,
        "study blob: area: conduit 1 vertex offsets 3..2 are not monotone within 11 vertices");
    a->conduit_vert[2] = 4; /* conduit 1 keeps one vertex */
    expect_unpack_refused (&s, a, "study blob: area: conduit 1 has 1 vertices, needs at least 2");
    a->conduit_vert[2] = 5;
    a->conduit_to[2] = 5;
    expect_unpack_refused (&s, a,
        "study blob: area: conduit 2 references sewer node 3/5, only 5 sewer nodes");
    a->conduit_to[2] = 1;
    a->pump_node[0] = 9;
    expect_unpack_refused (&s, a,
        "study blob: area: pump 0 on sewer node 9 out of range (5 sewer nodes)");
    a->pump_node[0] = 2;
    a->pump_power_node[0] = a->n_nodes;
    char want[128];
    snprintf (want, sizeof want, "study blob: area: pump 0 power node %u out of range (%u nodes)",
              a->n_nodes, a->n_nodes);
    expect_unpack_refused (&s, a, want);
    a->pump_power_node[0] = 3;

    /* Sewer arrays that disagree in length (hand-made with protobuf-c). */
    Resil__Area am = RESIL__AREA__INIT;
    uint32_t off[] = {0, 2}, from[] = {0};
    double len[] = {5.0};
    am.n_conduit_vert = 2;
    am.conduit_vert = off;
    am.n_conduit_from = 1;
    am.conduit_from = from;
    am.n_conduit_length = 1;
    am.conduit_length = len;
    Resil__Study sm = RESIL__STUDY__INIT;
    sm.area = &am;
    size_t n = resil__study__get_packed_size (&sm);
    uint8_t *bad = malloc (n);
    resil__study__pack (&sm, bad);
    study_t s2;
    area_t *a2 = NULL;
    event_t *ev2 = NULL;
    uint32_t n2 = 0;
    char err[512];
    assert_int_equal (wire_study_unpack (bad, n, &s2, &a2, &ev2, &n2, err, sizeof err), -1);
    assert_string_equal (err, "study blob: area conduit arrays differ in length "
                              "(2 offsets for 1/0/1 conduits)");
    free (bad);
    /* Sewer arrays without the offsets that say a layer exists. */
    am.n_conduit_vert = 0;
    am.conduit_vert = NULL;
    n = resil__study__get_packed_size (&sm);
    bad = malloc (n);
    resil__study__pack (&sm, bad);
    assert_int_equal (wire_study_unpack (bad, n, &s2, &a2, &ev2, &n2, err, sizeof err), -1);
    assert_string_equal (err, "study blob: area sewer arrays present without conduit offsets");
    free (bad);
    assert_null (a2);

    study_clear (&s);
    area_destroy (&a);
}

/* hand_study's second configuration with three uncertain fields. */
static void add_hand_dists (study_t *s)
{
    config_t *c = &s->configs[1];
    c->dist[PARAM_FRAGILITY_FACTOR] = (dist_t) {DIST_LOGNORMAL, {0.8125, 0.125, 0}};
    c->dist[PARAM_SPEED_KMH] = (dist_t) {DIST_UNIFORM, {20.5, 60.25, 0}};
    c->dist[PARAM_FLOOD_DELAY_H] = (dist_t) {DIST_TRIANGULAR, {0.5, 1.75, 3.125}};
}

/* Distributions travel with their configuration and come back whole; they
 * change the blob's hash, and a study without them packs to the bytes it
 * packed to before (no trace of the new field). */
static void test_blob_dists (void **state)
{
    (void) state;
    study_t s;
    hand_study (&s);
    area_t *a = hand_area ();
    event_t *ev = hand_events (a->n_patches);
    uint8_t h0[32], h1[32];
    pack_hash (&s, a, ev, 2, h0);
    add_hand_dists (&s);
    round_trip (&s, a, ev, 2);
    pack_hash (&s, a, ev, 2, h1);
    assert_memory_not_equal (h0, h1, 32);
    s.configs[1].dist[PARAM_SPEED_KMH].p[1] = 60.5;
    pack_hash (&s, a, ev, 2, h1);
    s.configs[1].dist[PARAM_SPEED_KMH].p[1] = 60.25;
    uint8_t h2[32];
    pack_hash (&s, a, ev, 2, h2);
    assert_memory_not_equal (h1, h2, 32);
    memset (s.configs[1].dist, 0, sizeof s.configs[1].dist);
    pack_hash (&s, a, ev, 2, h1);
    assert_memory_equal (h0, h1, 32);

    /* A blob with a bad distribution is refused whole. */
    add_hand_dists (&s);
    s.configs[1].dist[PARAM_FRAGILITY_FACTOR].p[1] = -0.5;
    expect_unpack_refused (&s, a,
                           "study blob: configs[1].fragility_factor: sigma must be >= 0, got -0.5");
    s.configs[1].dist[PARAM_FRAGILITY_FACTOR].p[1] = 0.125;
    s.configs[1].dist[PARAM_SPEED_KMH].kind = (dist_kind_t) 7;
    expect_unpack_refused (&s, a, "study blob: configs[1].speed_kmh: distribution kind 7 with 0 "
                                  "parameters");
    study_clear (&s);

    /* A field no distribution may be on (hand-made with protobuf-c). */
    Resil__KindFragility kf = RESIL__KIND_FRAGILITY__INIT, *kp[KIND_COUNT] = {&kf, &kf, &kf, &kf};
    kf.theta = 80;
    kf.beta = 0.3;
    double p[2] = {6, 12};
    Resil__ParamDist pd = RESIL__PARAM_DIST__INIT, *pdp[1] = {&pd};
    pd.field = "crews";
    pd.kind = DIST_UNIFORM;
    pd.n_p = 2;
    pd.p = p;
    Resil__Config cm = RESIL__CONFIG__INIT, *cmp[1] = {&cm};
    cm.name = "c";
    cm.n_kind = KIND_COUNT;
    cm.kind = kp;
    cm.n_dists = 1;
    cm.dists = pdp;
    Resil__Study sm = RESIL__STUDY__INIT;
    sm.n_configs = 1;
    sm.configs = cmp;
    size_t n = resil__study__get_packed_size (&sm);
    uint8_t *bad = malloc (n);
    resil__study__pack (&sm, bad);
    study_t s2;
    area_t *a2 = NULL;
    event_t *ev2 = NULL;
    uint32_t n2 = 0;
    char err[512];
    assert_int_equal (wire_study_unpack (bad, n, &s2, &a2, &ev2, &n2, err, sizeof err), -1);
    assert_string_equal (err, "study blob: configs[0].dists[0]: \"crews\" is not a field a "
                              "distribution may be on");
    /* The same field twice. */
    Resil__ParamDist *twice[2] = {&pd, &pd};
    pd.field = "k_v";
    cm.n_dists = 2;
    cm.dists = twice;
    free (bad);
    n = resil__study__get_packed_size (&sm);
    bad = malloc (n);
    resil__study__pack (&sm, bad);
    assert_int_equal (wire_study_unpack (bad, n, &s2, &a2, &ev2, &n2, err, sizeof err), -1);
    assert_string_equal (err, "study blob: configs[0]: two distributions on k_v");
    free (bad);
    area_destroy (&a);
    free_events (ev, 2);
}

int main (void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test (test_envelope_round_trip),
        cmocka_unit_test (test_refusals),
        cmocka_unit_test (test_sockets),
        cmocka_unit_test (test_blob_round_trip_hand),
        cmocka_unit_test (test_blob_round_trip_tiny),
        cmocka_unit_test (test_changed_byte_changes_hash),
        cmocka_unit_test (test_blob_refusals),
        cmocka_unit_test (test_blob_round_trip_sewer),
        cmocka_unit_test (test_blob_refusals_sewer),
        cmocka_unit_test (test_blob_dists),
    };
    return cmocka_run_group_tests (tests, NULL, NULL);
}
