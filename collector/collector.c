/*
 * collector.c - the collector's main loop (see collector.h).
 *
 * Results arrive from workers on a PULL socket and are batched (up to
 * BATCH_UNITS units, BATCH_MAX_MS old, or until the stream pauses for
 * BATCH_IDLE_MS) into one database
 * transaction, stored by one of the collector's database sessions
 * (storer.h: a thread and a connection each, so that one batch commits
 * while the next is copied); each unit is acknowledged to the broker only
 * after that transaction committed, so an Ack always means "stored". Anything not
 * acknowledged - because the database was down or the broker was away - is
 * reissued by the broker's leases, and storing it again is a no-op (unique
 * episode key), so nothing is lost and nothing is stored twice.
 *
 * The broker link is a DEALER that says Hello, heartbeats, and reconnects
 * the Paranoid Pirate way when the broker has been silent for
 * WIRE_LIVENESS heartbeats, with an interval that doubles up to 32 s.
 */
#include "collector.h"

#include "db.h"
#include "errmsg.h"
#include "log.h"
#include "prom.h"
#include "storer.h"
#include "trust.h"
#include "wire.h"

#include <stdbool.h>
#include <stdio.h>
#include <string.h>
#include <unistd.h>

/* A batch goes to a session when it holds BATCH_UNITS units, when its
 * oldest unit is BATCH_MAX_MS old, or when no result has arrived for
 * BATCH_IDLE_MS (the stream paused or ended, so waiting gains nothing).
 * Every batch costs the database a fixed amount beside its episodes - it
 * upserts its per-feeder sums, one row per feeder touched - so at a low
 * arrival rate batches gather results for a while rather than go out a few
 * units at a time, and the end of a study still commits at once. */
#define BATCH_UNITS 64
#define BATCH_MAX_MS 500
#define BATCH_IDLE_MS 50
/* Results are read only while fewer than this many batches wait in memory
 * or are out with the sessions, per session plus two (one being gathered,
 * one ready): beyond that they wait in ZeroMQ's queue and the workers'
 * (whose sends block), so a slow or absent database holds the workers back
 * instead of growing the collector. */
#define HOLD_EXTRA_BATCHES 2
/* Results queued by ZeroMQ for the PULL socket before the workers' sends
 * block; the broker's window keeps it far lower in practice. */
#define RESULTS_HWM 1000
#define DB_RETRY_MIN_MS 250
#define DB_RETRY_MAX_MS 10000

typedef struct {
    const collector_args_t *args;
    uint32_t heartbeat_ms;
    zsock_t *pipe;    /* actor pipe, or NULL when run as a program */
    zsock_t *pull;
    zsock_t *dealer;
    zpoller_t *poller;
    bool db_ready;            /* the schema is migrated (s_db_open); sessions connect on their own */
    char endpoint[512];
    char name[128];
    char study_id[128]; /* from Welcome; empty until then */
    trust_t *trust;
    uint8_t lease_secret[TRUST_SECRET_LEN]; /* from Welcome: checks result tokens */
    bool have_secret;         /* results are read only once it is known */
    uint64_t refused;         /* results refused (s_refuse) */
    /* For the broker's status and the metrics (--metrics): */
    uint64_t units_stored, episodes_stored, db_errors;
    uint32_t commit_ms;       /* the last batch's */
    prom_t *metrics;
    char finalizing[128];     /* the study the broker asked to finalize, "" none */
    bool finalize_out;        /* its finalize job is with a session */

    Resil__Envelope **pending; /* each holds a UnitResult; owned */
    size_t n_pending;
    int64_t batch_since;      /* arrival of the oldest pending unit */
    int64_t last_arrival;     /* of the newest result */
    storer_t *storers[COLLECTOR_MAX_SESSIONS]; /* the storing sessions */
    size_t n_storers;
    size_t n_storing;         /* units out with the storers */
    size_t hold_max;          /* most units pending + storing (HOLD_EXTRA_BATCHES) */
    bool reading;             /* the PULL socket is in the poller */
    size_t next_storer;       /* round robin over the idle ones */
    bool store_down;          /* a session lost the database: wait for db_retry_at */

    int liveness;
    int64_t heartbeat_at;
    int64_t broker_check_at;
    uint32_t reconnect_ms;
    uint64_t hb_seq;

    int64_t db_retry_at;
    uint32_t db_backoff_ms;
} collector_t;

void collector_args_defaults (collector_args_t *args)
{
    memset (args, 0, sizeof *args);
    args->heartbeat_ms = WIRE_HEARTBEAT_MS;
    args->sessions = COLLECTOR_SESSIONS;
}

static int s_send_env (collector_t *self, Resil__Envelope *env)
{
    env->version = RESIL_PROTOCOL_VERSION;
    if (!self->dealer || wire_send (self->dealer, env) != 0) {
        log_warn ("could not send to the broker", "body=%s", wire_body_name (env));
        return -1;
    }
    return 0;
}

static void s_send_hello (collector_t *self)
{
    Resil__Envelope env = RESIL__ENVELOPE__INIT;
    Resil__Hello hello = RESIL__HELLO__INIT;
    hello.role = RESIL__ROLE__ROLE_COLLECTOR;
    hello.name = self->name;
    hello.endpoint = self->endpoint;
    hello.credit = self->args->window;
    env.body_case = RESIL__ENVELOPE__BODY_HELLO;
    env.hello = &hello;
    s_send_env (self, &env);
}

static void s_send_heartbeat (collector_t *self)
{
    Resil__Envelope env = RESIL__ENVELOPE__INIT;
    Resil__Heartbeat hb = RESIL__HEARTBEAT__INIT;
    hb.seq = ++self->hb_seq;
    hb.backlog = (uint32_t) (self->n_pending + self->n_storing);
    hb.commit_ms = self->commit_ms;
    hb.units_stored = self->units_stored;
    env.body_case = RESIL__ENVELOPE__BODY_HEARTBEAT;
    env.heartbeat = &hb;
    s_send_env (self, &env);
}

static void s_send_ack (collector_t *self, const Resil__UnitResult *ur)
{
    Resil__Envelope env = RESIL__ENVELOPE__INIT;
    Resil__Ack ack = RESIL__ACK__INIT;
    ack.unit_id = ur->unit_id;
    ack.study_id = ur->study_id;
    env.body_case = RESIL__ENVELOPE__BODY_ACK;
    env.ack = &ack;
    s_send_env (self, &env);
}

static void s_send_finalized (collector_t *self, const char *study_id, bool ok, const char *reason)
{
    Resil__Envelope env = RESIL__ENVELOPE__INIT;
    Resil__Finalized fin = RESIL__FINALIZED__INIT;
    fin.study_id = wire_str (study_id);
    fin.ok = ok;
    fin.reason = wire_str (reason ? reason : "");
    env.body_case = RESIL__ENVELOPE__BODY_FINALIZED;
    env.finalized = &fin;
    s_send_env (self, &env);
}

/* (Re)creates the broker link and says Hello on it. */
static int s_broker_connect (collector_t *self)
{
    if (self->dealer) {
        zpoller_remove (self->poller, self->dealer);
        zsock_destroy (&self->dealer);
    }
    self->dealer = zsock_new (ZMQ_DEALER);
    if (!self->dealer)
        return -1;
    zsock_set_linger (self->dealer, 0);
    zsock_set_maxmsgsize (self->dealer, WIRE_MAX_FROM_BROKER);
    char err[256];
    if (trust_client (self->trust, self->dealer, NULL, err, sizeof err) != 0) {
        log_error ("cannot secure the broker link", "reason=\"%s\"", err);
        zsock_destroy (&self->dealer);
        return -1;
    }
    if (zsock_connect (self->dealer, "%s", self->args->broker) != 0) {
        log_error ("cannot connect to the broker", "broker=%s", self->args->broker);
        zsock_destroy (&self->dealer);
        return -1;
    }
    zpoller_add (self->poller, self->dealer);
    s_send_hello (self);
    self->liveness = WIRE_LIVENESS;
    return 0;
}

/* Connects to the database once and applies migrations, so that a schema
 * that cannot be brought up to date ends the collector at once; the
 * storing sessions keep connections of their own. Returns 0, -1 when the
 * server is unreachable (retry later), -2 when it answered but the schema
 * cannot be brought up to date (not recoverable by waiting). */
static int s_db_open (collector_t *self)
{
    char err[512];
    PGconn *db = db_connect (self->args->db_conninfo, err, sizeof err);
    if (!db) {
        log_error ("database unavailable; results stay unacknowledged until it is back",
                   "reason=\"%s\" retry_ms=%u", err, self->db_backoff_ms);
        return -1;
    }
    int rc = db_migrate (db, err, sizeof err);
    bool lost = rc != 0 && PQstatus (db) == CONNECTION_BAD;
    PQfinish (db);
    if (rc != 0) {
        log_error ("database migration failed", "reason=\"%s\"", err);
        return lost ? -1 : -2;
    }
    self->db_ready = true;
    log_info ("database connected", NULL);
    self->db_backoff_ms = DB_RETRY_MIN_MS;
    return 0;
}

static bool s_any_idle (const collector_t *self)
{
    for (size_t k = 0; k < self->n_storers; k++)
        if (!storer_busy (self->storers[k]))
            return true;
    return false;
}

/* When the pending units make a batch due (BATCH_MAX_MS, BATCH_IDLE_MS). */
static int64_t s_batch_due (const collector_t *self)
{
    int64_t aged = self->batch_since + BATCH_MAX_MS;
    int64_t idle = self->last_arrival + BATCH_IDLE_MS;
    return aged < idle ? aged : idle;
}

/* Hands batches to idle storing sessions: every pending unit when `all`,
 * else full batches, and a partial one once it is due (s_batch_due).
 * Nothing while the database is away (store_down, until db_retry_at). */
static void s_store_pending (collector_t *self, bool all)
{
    int64_t now = zclock_mono ();
    if (self->store_down && now < self->db_retry_at)
        return;
    for (size_t k = 0; k < self->n_storers && self->n_pending > 0; k++) {
        size_t which = (self->next_storer + k) % self->n_storers;
        storer_t *st = self->storers[which];
        if (storer_busy (st))
            continue;
        if (!all && self->n_pending < BATCH_UNITS && now < s_batch_due (self))
            return;
        size_t n = self->n_pending < BATCH_UNITS ? self->n_pending : BATCH_UNITS;
        if (storer_send (st, self->pending, n) != 0)
            return; /* out of memory: the units stay pending */
        memmove (self->pending, self->pending + n, (self->n_pending - n) * sizeof *self->pending);
        self->n_pending -= n;
        self->n_storing += n;
        self->batch_since = now;
        self->next_storer = which + 1;
    }
}

/* A session's job is back: its stored units are acknowledged, refused
 * ones dropped (logged), the rest - the database went away - pending again,
 * ahead of what arrived meanwhile, to be sent once it is back. */
/* A finalize job is back: the broker hears how it went. */
static void s_on_finalized (collector_t *self, storer_job_t *job)
{
    self->finalize_out = false;
    s_send_finalized (self, job->finalize, job->finalized != 0,
                      job->finalized ? "" : job->err[0] ? job->err : "database unavailable");
    self->finalizing[0] = '\0';
    storer_job_free (&job);
}

static void s_on_stored (collector_t *self, storer_t *st)
{
    storer_job_t *job = storer_recv (st);
    if (!job)
        return;
    if (job->finalize[0]) {
        s_on_finalized (self, job);
        return;
    }
    self->n_storing -= job->n;
    self->commit_ms = job->ms;
    self->episodes_stored += job->n_new;
    self->db_errors += job->db_lost != 0;
    /* Room for them: what is pending and what is out together stay within
     * hold_max (s_has_room). */
    size_t back = 0;
    for (size_t i = 0; i < job->n; i++)
        back += job->state[i] == STORER_PENDING;
    memmove (self->pending + back, self->pending, self->n_pending * sizeof *self->pending);
    size_t put = 0;
    for (size_t i = 0; i < job->n; i++) {
        const Resil__UnitResult *ur = job->units[i]->result;
        if (job->state[i] == STORER_STORED) {
            s_send_ack (self, ur);
            self->units_stored++;
        }
        else if (job->state[i] == STORER_REFUSED)
            log_error ("result refused by the database; dropped unacknowledged",
                       "unit=%llu study=%s", (unsigned long long) ur->unit_id, ur->study_id);
        else {
            self->pending[put++] = job->units[i];
            job->units[i] = NULL;
        }
    }
    self->n_pending += put;
    log_debug ("batch stored", "units=%zu new_episodes=%llu", job->n,
               (unsigned long long) job->n_new);
    if (job->db_lost) {
        if (!self->store_down)
            log_error ("database unavailable; results stay unacknowledged until it is back",
                       "reason=\"%s\" pending=%zu", job->err, self->n_pending);
        self->db_backoff_ms = self->store_down
                                  ? wire_backoff_next (self->db_backoff_ms, DB_RETRY_MAX_MS)
                                  : DB_RETRY_MIN_MS;
        self->store_down = true;
        self->db_retry_at = zclock_mono () + self->db_backoff_ms;
    }
    else if (self->store_down) {
        log_info ("database connected", NULL);
        self->store_down = false;
        self->db_backoff_ms = DB_RETRY_MIN_MS;
    }
    storer_job_free (&job); /* the units moved to pending are NULL in it */
    /* Units given back are the oldest there are: due now. Otherwise what
     * arrived meanwhile keeps its age (s_batch_due), rather than going out
     * as the few units that came in while the last batch committed. */
    if (put)
        self->batch_since = zclock_mono () - BATCH_MAX_MS;
}

/* Stores everything pending and waits for every session to finish.
 * Returns 0 when nothing is left pending, -1 when the database is away. */
static int s_store_all (collector_t *self)
{
    while (self->n_pending > 0 || self->n_storing > 0) {
        s_store_pending (self, true);
        if (self->n_storing == 0)
            return -1; /* nothing went out: the database is away */
        zpoller_t *p = zpoller_new (NULL);
        if (!p)
            return -1;
        for (size_t k = 0; k < self->n_storers; k++)
            if (storer_busy (self->storers[k]))
                zpoller_add (p, storer_sock (self->storers[k]));
        void *which = zpoller_wait (p, -1);
        zpoller_destroy (&p);
        if (!which)
            return -1; /* interrupted */
        for (size_t k = 0; k < self->n_storers; k++)
            if (storer_sock (self->storers[k]) == which)
                s_on_stored (self, self->storers[k]);
        if (self->store_down)
            return -1;
    }
    return 0;
}

/* Receives one message from sock and decodes its last frame (a DEALER's
 * or PULL's message is the envelope alone); when role is not NULL, the
 * sender's role and key as trust_peer reads them off the frame. NULL when
 * nothing came or, after logging what on a refusal, when it is not a valid
 * envelope. */
static Resil__Envelope *s_recv_env (collector_t *self, zsock_t *sock, const char *what,
                                    trust_role_t *role, char *key)
{
    zmsg_t *msg = zmsg_recv (sock);
    if (!msg)
        return NULL;
    char err[256];
    zframe_t *frame = zmsg_last (msg);
    if (role)
        *role = trust_peer (self->trust, frame, key);
    Resil__Envelope *env = frame ? wire_unpack (frame, err, sizeof err) : NULL;
    if (!frame)
        err_set (err, sizeof err, "empty message");
    zmsg_destroy (&msg);
    if (!env)
        log_warn (what, "reason=\"%s\"", err);
    return env;
}

/* Drops a result the collector may not store: counted, and logged as
 * log_sampled says. */
static void s_refuse (collector_t *self, const Resil__UnitResult *ur, const char *why)
{
    uint64_t n = ++self->refused;
    if (log_sampled (n))
        log_warn ("result refused", "reason=\"%s\" unit=%llu worker=%s refused=%llu", why,
                  ur ? (unsigned long long) ur->unit_id : 0ULL,
                  ur && ur->worker ? ur->worker : "", (unsigned long long) n);
}

/* Whether ur answers a lease the broker gave the worker whose key sent it:
 * its token, and exactly the leased episodes, each once in order. */
static const char *s_check_lease (const collector_t *self, const Resil__UnitResult *ur,
                                  const char *worker_key)
{
    if (strcmp (ur->study_id, self->study_id) != 0)
        return "a result for another study";
    trust_lease_t l = {ur->study_id, ur->unit_id, ur->event, ur->config, ur->episode_start,
                       ur->episode_count, worker_key};
    if (!trust_token_ok (self->lease_secret, &l, ur->token.data, ur->token.len))
        return "its lease token does not match (not leased by this broker to its sender)";
    if (ur->n_episodes != ur->episode_count)
        return "its episodes are not the leased range";
    for (size_t i = 0; i < ur->n_episodes; i++)
        if (!ur->episodes[i] || ur->episodes[i]->episode != ur->episode_start + i)
            return "its episodes are not the leased range";
    return NULL;
}

static void s_on_result (collector_t *self)
{
    char key[TRUST_KEY_TXT + 1];
    trust_role_t role;
    Resil__Envelope *env = s_recv_env (self, self->pull, "result dropped", &role, key);
    if (!env)
        return;
    const Resil__UnitResult *ur = env->body_case == RESIL__ENVELOPE__BODY_RESULT ? env->result
                                                                                : NULL;
    const char *why = NULL;
    if (!ur)
        why = "not a result";
    else if (role != TRUST_ROLE_WORKER && role != TRUST_ROLE_ANY)
        why = "sent by a certificate that is not a worker's";
    else
        why = s_check_lease (self, ur, key);
    if (why) {
        s_refuse (self, ur, why);
        wire_free (env);
        return;
    }
    self->last_arrival = zclock_mono ();
    if (self->n_pending == 0)
        self->batch_since = self->last_arrival;
    self->pending[self->n_pending++] = env;
}

/* Moves a finalisation on: once every result is stored, an idle session
 * writes the summaries (storer_send_finalize) while this thread goes on
 * heartbeating; s_on_finalized answers the broker. */
static void s_finalize_step (collector_t *self)
{
    if (!self->finalizing[0] || self->finalize_out)
        return;
    if (self->store_down) {
        s_send_finalized (self, self->finalizing, false, "results still waiting for the database");
        self->finalizing[0] = '\0';
        return;
    }
    if (self->n_pending > 0)
        s_store_pending (self, true);
    if (self->n_pending > 0 || self->n_storing > 0)
        return;
    for (size_t k = 0; k < self->n_storers; k++)
        if (!storer_busy (self->storers[k])
            && storer_send_finalize (self->storers[k], self->finalizing) == 0) {
            self->finalize_out = true;
            return;
        }
}

static void s_on_finalize (collector_t *self, const Resil__Finalize *f)
{
    const char *study = f && f->study_id ? f->study_id : "";
    if (!*study || strlen (study) >= sizeof self->finalizing) {
        s_send_finalized (self, study, false, "finalize names no study");
        return;
    }
    if (self->finalizing[0])
        return; /* under way; a repeat changes nothing */
    snprintf (self->finalizing, sizeof self->finalizing, "%s", study);
    s_finalize_step (self);
}

/* Handles one broker message. Returns 1 on Bye, else 0. */
static int s_on_broker (collector_t *self)
{
    Resil__Envelope *env = s_recv_env (self, self->dealer, "broker message dropped", NULL, NULL);
    if (!env)
        return 0;
    /* Any valid message proves the broker alive. */
    self->liveness = WIRE_LIVENESS;
    self->reconnect_ms = self->heartbeat_ms;
    self->broker_check_at = zclock_mono () + self->heartbeat_ms;
    int bye = 0;
    switch (env->body_case) {
    case RESIL__ENVELOPE__BODY_WELCOME:
        if (env->welcome && env->welcome->study_id
            && env->welcome->lease_secret.len == sizeof self->lease_secret) {
            if (strcmp (self->study_id, env->welcome->study_id) != 0)
                log_info ("broker welcomed us", "study=%s", env->welcome->study_id);
            snprintf (self->study_id, sizeof self->study_id, "%s", env->welcome->study_id);
            memcpy (self->lease_secret, env->welcome->lease_secret.data,
                    sizeof self->lease_secret);
            self->have_secret = true;
        }
        else
            log_warn ("welcome without a study or a lease secret ignored", NULL);
        break;
    case RESIL__ENVELOPE__BODY_HEARTBEAT:
        break;
    case RESIL__ENVELOPE__BODY_FINALIZE:
        s_on_finalize (self, env->finalize);
        break;
    case RESIL__ENVELOPE__BODY_BYE:
        log_info ("broker said bye", "reason=\"%s\"",
                  env->bye && env->bye->reason ? env->bye->reason : "");
        bye = 1;
        break;
    case RESIL__ENVELOPE__BODY_ERROR:
        log_warn ("broker reported an error", "code=%u reason=\"%s\"",
                  env->error ? env->error->code : 0,
                  env->error && env->error->reason ? env->error->reason : "");
        /* The broker forgot us (it restarted): introduce ourselves again. */
        if (env->error && env->error->code == WIRE_ERR_UNKNOWN_PEER)
            s_send_hello (self);
        break;
    default:
        log_warn ("broker message dropped",
                  "reason=\"unexpected %s message for a collector\"", wire_body_name (env));
        break;
    }
    wire_free (env);
    return bye;
}

static void s_collector_free (collector_t *self)
{
    for (size_t k = 0; k < self->n_storers; k++)
        storer_destroy (&self->storers[k]);
    for (size_t i = 0; i < self->n_pending; i++)
        wire_free (self->pending[i]);
    free (self->pending);
    zpoller_destroy (&self->poller);
    zsock_destroy (&self->dealer);
    zsock_destroy (&self->pull);
    trust_destroy (&self->trust); /* its authenticator outlived the sockets */
    prom_destroy (&self->metrics);
}

/* A conninfo libpq cannot even parse is a usage error, refused before
 * anything starts (retrying would not help). */
static int s_check_conninfo (const char *conninfo)
{
    if (!conninfo || !*conninfo)
        return 0;
    char *perr = NULL;
    PQconninfoOption *opts = PQconninfoParse (conninfo, &perr);
    if (!opts) {
        log_error ("bad database conninfo", "reason=\"%s\"", perr ? perr : "out of memory");
        PQfreemem (perr);
        return -1;
    }
    PQconninfoFree (opts);
    return 0;
}

/* The results socket, bound, and the endpoint workers are told to use.
 * Returns 0 or the exit code. */
static int s_open_results (collector_t *self)
{
    const collector_args_t *args = self->args;
    uint32_t n = args->sessions ? args->sessions : COLLECTOR_SESSIONS;
    if (n > COLLECTOR_MAX_SESSIONS)
        n = COLLECTOR_MAX_SESSIONS;
    self->hold_max = ((size_t) n + HOLD_EXTRA_BATCHES) * BATCH_UNITS;
    self->pending = calloc (self->hold_max, sizeof *self->pending);
    self->pull = zsock_new (ZMQ_PULL);
    self->poller = zpoller_new (NULL);
    if (!self->pending || !self->pull || !self->poller) {
        log_error ("collector: out of memory", NULL);
        return 3;
    }
    zsock_set_rcvhwm (self->pull, RESULTS_HWM);
    zsock_set_maxmsgsize (self->pull, WIRE_MAX_RESULT);
    char err[256];
    if (trust_server (self->trust, self->pull, args->bind, err, sizeof err) != 0) {
        log_error ("cannot secure the results socket", "reason=\"%s\"", err);
        return 1;
    }
    if (zsock_bind (self->pull, "%s", args->bind) < 0) {
        log_error ("cannot bind the results socket", "bind=%s reason=\"%s\"", args->bind,
                   zmq_strerror (zmq_errno ()));
        return 3;
    }
    if (args->advertise && *args->advertise)
        snprintf (self->endpoint, sizeof self->endpoint, "%s", args->advertise);
    else {
        /* The resolved endpoint gives a concrete port when bind asked for
         * an ephemeral one ("tcp://127.0.0.1:*"). */
        char *last = zsock_last_endpoint (self->pull);
        snprintf (self->endpoint, sizeof self->endpoint, "%s", last ? last : args->bind);
        free (last);
    }
    self->reading = false; /* until the broker's Welcome gives the lease secret */
    if (self->pipe)
        zpoller_add (self->poller, self->pipe);
    for (uint32_t k = 0; k < n; k++) {
        self->storers[k] = storer_new (args->db_conninfo, (int) k);
        if (!self->storers[k]) {
            log_error ("collector: cannot start a storing session", "session=%u", k);
            return 3;
        }
        self->n_storers++;
        zpoller_add (self->poller, storer_sock (self->storers[k]));
    }
    return 0;
}

/* Results are read once they can be checked (the lease secret is known)
 * and while there is room for them. */
static bool s_has_room (const collector_t *self)
{
    return self->have_secret && self->n_pending + self->n_storing < self->hold_max;
}

/* Reads results only while there is room for them (HOLD_EXTRA_BATCHES). */
static void s_read_if_room (collector_t *self)
{
    bool room = s_has_room (self);
    if (room == self->reading)
        return;
    if (room)
        zpoller_add (self->poller, self->pull);
    else
        zpoller_remove (self->poller, self->pull);
    self->reading = room;
}

/* Waits for and handles one message (or a timer). Returns -1 to go on, or
 * the exit code to stop with. */
static int s_poll_once (collector_t *self)
{
    s_read_if_room (self);
    int64_t now = zclock_mono ();
    int64_t wake = self->heartbeat_at < self->broker_check_at ? self->heartbeat_at
                                                              : self->broker_check_at;
    /* A due batch wakes the loop only when a session can take it; a busy
     * session's doorbell wakes it when its job is back. */
    if (self->n_pending && !self->store_down && s_batch_due (self) < wake && s_any_idle (self))
        wake = s_batch_due (self);
    if ((!self->db_ready || (self->store_down && self->n_pending)) && self->db_retry_at < wake)
        wake = self->db_retry_at;
    int timeout = wake > now ? (int) (wake - now) : 0;
    void *which = zpoller_wait (self->poller, timeout);
    if (zpoller_terminated (self->poller))
        return 4;
    if (which && which == (void *) self->pipe) {
        char *cmd = zstr_recv (self->pipe);
        bool term = !cmd || streq (cmd, "$TERM");
        zstr_free (&cmd);
        if (term)
            return 4;
    } else if (which == self->pull) {
        /* Drain what is queued so a burst becomes one batch. */
        do
            s_on_result (self);
        while (self->n_pending < BATCH_UNITS && s_has_room (self)
               && (zsock_events (self->pull) & ZMQ_POLLIN));
        s_store_pending (self, false);
    } else if (which && which == (void *) self->dealer) {
        if (s_on_broker (self)) {
            /* Bye: store what is pending, then leave at once, with no
             * reconnect. Its Acks may not reach the broker, which has
             * finished; they are dropped on close (linger 0), and a broker
             * resuming the study plans from what is stored, not from Acks. */
            s_store_all (self);
            return 0;
        }
    }
    return -1;
}

/* The families the collector's --metrics serves (docs/collector.md). */
static const prom_family_t s_families[] = {
    {"resil_collector_units_stored_total", PROM_COUNTER, "Units committed and acknowledged"},
    {"resil_collector_episodes_stored_total", PROM_COUNTER, "Episodes new to the database"},
    {"resil_collector_results_refused_total", PROM_COUNTER,
     "Results refused (lease token, range, sender)"},
    {"resil_collector_db_errors_total", PROM_COUNTER, "Batches the database went away under"},
    {"resil_collector_backlog", PROM_GAUGE, "Units received, not yet committed"},
    {"resil_collector_commit_seconds", PROM_GAUGE, "The last batch's store and commit"},
    {"resil_collector_database_up", PROM_GAUGE, "1 while the database takes batches"},
};

/* --metrics ADDR: the families above, served. 0, or 1 (logged). */
static int s_metrics_start (collector_t *self)
{
    char err[256];
    if (self->args->metrics
        && !(self->metrics = prom_start (s_families, sizeof s_families / sizeof s_families[0],
                                         self->args->metrics, err, sizeof err))) {
        log_error ("cannot serve metrics", "reason=\"%s\"", err);
        return 1;
    }
    return 0;
}

static void s_metrics_update (collector_t *self)
{
    prom_t *m = self->metrics;
    if (!m)
        return;
    prom_set (m, "resil_collector_units_stored_total", NULL, NULL, (double) self->units_stored);
    prom_set (m, "resil_collector_episodes_stored_total", NULL, NULL,
              (double) self->episodes_stored);
    prom_set (m, "resil_collector_results_refused_total", NULL, NULL, (double) self->refused);
    prom_set (m, "resil_collector_db_errors_total", NULL, NULL, (double) self->db_errors);
    prom_set (m, "resil_collector_backlog", NULL, NULL,
              (double) (self->n_pending + self->n_storing));
    prom_set (m, "resil_collector_commit_seconds", NULL, NULL, (double) self->commit_ms / 1000.0);
    prom_set (m, "resil_collector_database_up", NULL, NULL, self->store_down ? 0 : 1);
}

/* The timers: database retry, batch flush, heartbeat, and the broker's
 * liveness with its reconnect. Returns -1 to go on, or the exit code. */
static int s_on_timers (collector_t *self)
{
    int64_t now = zclock_mono ();
    if (!self->db_ready && now >= self->db_retry_at) {
        int d = s_db_open (self);
        if (d == -2)
            return 2;
        if (d != 0) {
            self->db_backoff_ms = wire_backoff_next (self->db_backoff_ms, DB_RETRY_MAX_MS);
            self->db_retry_at = now + self->db_backoff_ms;
        }
    }
    for (size_t k = 0; k < self->n_storers; k++)
        s_on_stored (self, self->storers[k]); /* no-op unless its job is back */
    s_store_pending (self, false);
    s_finalize_step (self);
    if (now >= self->heartbeat_at) {
        s_send_heartbeat (self);
        s_metrics_update (self);
        self->heartbeat_at = now + self->heartbeat_ms;
    }
    if (now < self->broker_check_at)
        return -1;
    if (--self->liveness > 0) {
        self->broker_check_at = now + self->heartbeat_ms;
        return -1;
    }
    log_warn ("broker silent; reconnecting", "after_ms=%u", self->reconnect_ms);
    if (s_broker_connect (self) != 0)
        return 1;
    self->reconnect_ms = wire_backoff_next (self->reconnect_ms, WIRE_RECONNECT_MAX_MS);
    self->broker_check_at = now + self->reconnect_ms;
    return -1;
}

static int s_run (const collector_args_t *args, zsock_t *pipe)
{
    if (!args || !args->broker || !args->bind) {
        log_error ("collector needs a broker and a bind endpoint", NULL);
        return 1;
    }
    if (s_check_conninfo (args->db_conninfo) != 0)
        return 2;
    collector_t self_s = {0}, *self = &self_s;
    self->args = args;
    self->pipe = pipe;
    self->heartbeat_ms = args->heartbeat_ms ? args->heartbeat_ms : WIRE_HEARTBEAT_MS;
    self->reconnect_ms = self->heartbeat_ms;
    self->db_backoff_ms = DB_RETRY_MIN_MS;
    wire_peer_name (self->name, sizeof self->name);
    char err[256];
    self->trust = trust_new (&args->trust, TRUST_ROLE_COLLECTOR, err, sizeof err);
    if (!self->trust) {
        log_error ("cannot load the collector's keys", "reason=\"%s\"", err);
        return 1;
    }
    int rc = s_open_results (self);
    if (rc == 0)
        rc = s_metrics_start (self);
    if (rc != 0)
        goto out;
    int d = s_db_open (self);
    if (d == -2) {
        rc = 2;
        goto out;
    }
    if (d != 0)
        self->db_retry_at = zclock_mono () + self->db_backoff_ms;
    if (s_broker_connect (self) != 0) {
        rc = 1;
        goto out;
    }
    log_info ("collector started", "bind=%s advertise=%s broker=%s", args->bind, self->endpoint,
              args->broker);
    if (pipe)
        zsock_signal (pipe, 0);
    pipe = NULL; /* signalled; do not signal again below */
    int64_t now = zclock_mono ();
    self->heartbeat_at = now + self->heartbeat_ms;
    self->broker_check_at = now + self->heartbeat_ms;
    rc = -1;
    while (rc < 0 && !zsys_interrupted) {
        rc = s_poll_once (self);
        if (rc < 0)
            rc = s_on_timers (self);
    }
    if (rc < 0)
        rc = 4; /* interrupted */
    if (zsys_interrupted && rc == 0)
        rc = 4;
    if (rc == 4)
        log_info ("collector interrupted", "pending_unacked=%zu", self->n_pending);
out:
    if (pipe)
        zsock_signal (pipe, 0);
    s_collector_free (self);
    return rc;
}

int collector_run (const collector_args_t *args)
{
    return s_run (args, NULL);
}

void collector_actor (zsock_t *pipe, void *args)
{
    int rc = s_run ((const collector_args_t *) args, pipe);
    wire_thread_stop ();
    zstr_sendf (pipe, "DONE %d", rc);
}
