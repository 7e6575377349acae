/*
 * worker.c - a stateless worker (worker.h, docs/worker.md).
 *
 * It holds nothing that the broker could not give it again: it says Hello,
 * learns the study from the Welcome, fetches the study blob in chunks
 * (zguide fileio3: a few requests in flight) unless the blob with that hash
 * is already cached in memory, runs the units it is leased, pushes each
 * unit's results to the collector the unit names (sinks.h) and returns one
 * credit to the broker. Heartbeats go both ways (Paranoid Pirate); a silent broker means
 * a new socket and a new Hello after an exponential back-off.
 *
 * Units run in a compute thread (runner.c), so this thread keeps heartbeating
 * and queueing new units while the engine is built or a long unit runs.
 */
#include "worker.h"

#include "runner.h"
#include "sinks.h"
#include "log.h"
#include "vec.h"
#include "wire.h"

#include <inttypes.h>
#include <pthread.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

/* Chunk requests kept in flight while fetching the blob. */
#define WORKER_FETCH_PIPELINE 4
#define WORKER_BACKOFF_MIN_MS 1000
/* Units held at once unless told otherwise: one running, one queued. */
#define WORKER_CREDIT 2u

typedef struct {
    uint64_t unit_id;
    char study_id[128];
    uint8_t hash[32];
    size_t hash_len;
    uint32_t event, config, episode_start, episode_count, attempt;
    char collector[256];      /* where its results go */
    char collector_key[TRUST_KEY_TXT + 1]; /* that collector's CURVE key, "" unsecured */
    uint8_t token[32];        /* the lease token, echoed with the results */
    uint32_t token_len;
} unit_t;

typedef struct {
    const worker_args_t *args;
    zsock_t *pipe;
    trust_t *trust;
    char name[128];
    uint32_t credit;
    bool draining;            /* told the broker: no new units; leave once idle */
    bool drain_heard;         /* the broker answered: nothing more is on its way */
    uint32_t hb_ms;

    zsock_t *dealer;
    int64_t expiry_ms;        /* the broker is presumed dead after this */
    int64_t next_hb_ms;
    uint64_t hb_seq;
    uint32_t backoff_ms;
    uint32_t retries;

    /* Session with the current broker. */
    bool welcomed;
    char study_id[128];

    /* Blob being fetched. */
    bool fetching, fetch_ready;
    uint8_t want_hash[32];
    uint64_t want_size;
    uint8_t *fetch_buf;
    uint8_t *chunk_got;
    uint64_t n_chunks, next_chunk, chunks_got;
    uint32_t in_flight;

    /* The compute thread (runner.c) and the two ends of its pipe. */
    zsock_t *runner;          /* this thread's end */
    zsock_t *runner_end;      /* the compute thread's end, closed by it */
    pthread_t runner_thread;
    bool runner_started;
    /* The study the runner holds (have_study) or is loading (installing). */
    bool runner_busy, installing;
    bool have_study;
    uint8_t hash[32];
    uint8_t install_hash[32];
    char loaded_id[128];

    sinks_t *sinks;           /* PUSH sockets to the collectors */
    char running_ep[256];     /* collector of the unit the runner holds */
    char running_key[TRUST_KEY_TXT + 1];

    unit_t *queue;
    size_t q_head, q_len, q_cap;

    bool stop;
    int rc;
} worker_t;

/* ---- Sending ---------------------------------------------------------- */

static void s_send_broker (worker_t *self, const Resil__Envelope *env)
{
    if (!self->dealer)
        return; /* between sockets, during a back-off */
    if (wire_send (self->dealer, env) != 0)
        log_debug ("send to broker failed", "body=%s", wire_body_name (env));
}

static void s_send_hello (worker_t *self)
{
    Resil__Hello h = RESIL__HELLO__INIT;
    h.role = RESIL__ROLE__ROLE_WORKER;
    h.name = self->name;
    h.credit = self->credit;
    Resil__Envelope env = RESIL__ENVELOPE__INIT;
    env.body_case = RESIL__ENVELOPE__BODY_HELLO;
    env.hello = &h;
    s_send_broker (self, &env);
}

/* Set from a signal handler (resil-worker --drain): finish what is held,
 * take nothing more, leave. */
volatile sig_atomic_t worker_drain_requested;

/* Returns the unit's credit (credit 1); unit 0 with credit 0 says this
 * worker is draining: the broker sends it nothing more, and answers the
 * same. */
static void s_send_credit (worker_t *self, uint64_t unit_id, uint32_t credit)
{
    Resil__Credit c = RESIL__CREDIT__INIT;
    c.unit_id = unit_id;
    c.credit = credit;
    Resil__Envelope env = RESIL__ENVELOPE__INIT;
    env.body_case = RESIL__ENVELOPE__BODY_CREDIT;
    env.credit = &c;
    s_send_broker (self, &env);
}

/* Reports a unit the worker cannot run, then returns its credit: the
 * worker no longer holds it either way. */
static void s_send_unit_error (worker_t *self, uint64_t unit_id, uint32_t code,
                             const char *reason)
{
    log_warn ("unit refused", "unit=%" PRIu64 " code=%u reason=\"%s\"", unit_id,
              code, reason);
    Resil__Error e = RESIL__ERROR__INIT;
    e.code = code;
    e.reason = wire_str (reason);
    e.unit_id = unit_id;
    Resil__Envelope env = RESIL__ENVELOPE__INIT;
    env.body_case = RESIL__ENVELOPE__BODY_ERROR;
    env.error = &e;
    s_send_broker (self, &env);
    s_send_credit (self, unit_id, 1);
}

static void s_send_heartbeat (worker_t *self)
{
    Resil__Heartbeat hb = RESIL__HEARTBEAT__INIT;
    hb.seq = ++self->hb_seq;
    Resil__Envelope env = RESIL__ENVELOPE__INIT;
    env.body_case = RESIL__ENVELOPE__BODY_HEARTBEAT;
    env.heartbeat = &hb;
    s_send_broker (self, &env);
}

/* ---- The cached study -------------------------------------------------- */

static void s_fetch_cancel (worker_t *self)
{
    free (self->fetch_buf);
    free (self->chunk_got);
    self->fetch_buf = self->chunk_got = NULL;
    self->fetching = self->fetch_ready = false;
    self->in_flight = 0;
}

static void s_fetch_request_more (worker_t *self)
{
    while (self->in_flight < WORKER_FETCH_PIPELINE && self->next_chunk < self->n_chunks) {
        uint64_t off = self->next_chunk * WIRE_CHUNK_MAX;
        uint64_t left = self->want_size - off;
        Resil__BlobRequest r = RESIL__BLOB_REQUEST__INIT;
        r.blob_hash.data = self->want_hash;
        r.blob_hash.len = sizeof self->want_hash;
        r.offset = off;
        r.size = left < WIRE_CHUNK_MAX ? (uint32_t) left : WIRE_CHUNK_MAX;
        Resil__Envelope env = RESIL__ENVELOPE__INIT;
        env.body_case = RESIL__ENVELOPE__BODY_BLOB_REQUEST;
        env.blob_request = &r;
        s_send_broker (self, &env);
        self->next_chunk++;
        self->in_flight++;
    }
}

static void s_fetch_start (worker_t *self, const uint8_t *hash, uint64_t size)
{
    s_fetch_cancel (self);
    memcpy (self->want_hash, hash, 32);
    self->want_size = size;
    self->n_chunks = (size + WIRE_CHUNK_MAX - 1) / WIRE_CHUNK_MAX;
    self->fetch_buf = malloc (size ? size : 1);
    self->chunk_got = calloc (self->n_chunks ? self->n_chunks : 1, 1);
    if (!self->fetch_buf || !self->chunk_got) {
        log_error ("out of memory for the study blob", "bytes=%" PRIu64, size);
        s_fetch_cancel (self);
        return;
    }
    self->next_chunk = self->chunks_got = 0;
    self->fetching = true;
    char hex[65];
    wire_hex (hash, 32, hex);
    log_info ("fetching study blob", "sha256=%s bytes=%" PRIu64 " chunks=%" PRIu64, hex,
              size, self->n_chunks);
    if (self->n_chunks == 0)
        self->fetch_ready = true;
    else
        s_fetch_request_more (self);
}

/* Hands a fully fetched blob to the runner, which verifies and unpacks it
 * and builds the engine. Only called while the runner is idle. */
static void s_fetch_install (worker_t *self)
{
    memcpy (self->install_hash, self->want_hash, 32);
    uint8_t *blob = self->fetch_buf;
    size_t len = (size_t) self->want_size;
    self->fetch_buf = NULL; /* the runner owns it now */
    s_fetch_cancel (self);
    if (runner_send_study (self->runner, blob, len, self->install_hash) != 0) {
        log_error ("cannot hand the study blob to the compute thread", NULL);
        return;
    }
    self->runner_busy = self->installing = true;
    self->have_study = false;
}

static void s_on_blob_chunk (worker_t *self, const Resil__BlobChunk *c)
{
    if (!self->fetching || c->blob_hash.len != 32
        || memcmp (c->blob_hash.data, self->want_hash, 32) != 0) {
        log_debug ("blob chunk for no current fetch dropped", NULL);
        return;
    }
    uint64_t idx = c->offset / WIRE_CHUNK_MAX;
    uint64_t left = c->offset < self->want_size ? self->want_size - c->offset : 0;
    uint64_t want = left < WIRE_CHUNK_MAX ? left : WIRE_CHUNK_MAX;
    if (c->offset % WIRE_CHUNK_MAX != 0 || idx >= self->n_chunks || c->data.len != want
        || c->total != self->want_size) {
        log_warn ("malformed blob chunk dropped", "offset=%" PRIu64 " len=%zu", c->offset,
                  c->data.len);
        return;
    }
    if (self->in_flight > 0)
        self->in_flight--;
    if (!self->chunk_got[idx]) {
        memcpy (self->fetch_buf + c->offset, c->data.data, c->data.len);
        self->chunk_got[idx] = 1;
        self->chunks_got++;
    }
    if (self->chunks_got == self->n_chunks)
        self->fetch_ready = true;
    else
        s_fetch_request_more (self);
}

/* ---- Messages from the broker ----------------------------------------- */

static void s_queue_clear (worker_t *self)
{
    self->q_head = self->q_len = 0;
}

static int s_queue_push (worker_t *self, const unit_t *u)
{
    if (self->q_len == self->q_cap && VEC_RING_GROW (self->queue, self->q_cap, self->q_head) != 0)
        return -1;
    self->queue[(self->q_head + self->q_len) % self->q_cap] = *u;
    self->q_len++;
    return 0;
}

/* Welcome starts a session, or, from a broker serving a queue of studies,
 * moves this one to another study or to none (study_id "": wait). Units
 * of another study still queued here are dropped (the broker has moved
 * on); the study in the compute thread stays cached, so a study that comes
 * back needs no fetch. */
static void s_on_welcome (worker_t *self, const Resil__Welcome *w)
{
    self->welcomed = true;
    if (w->heartbeat_ms > 0)
        self->hb_ms = w->heartbeat_ms;
    const char *study = w->study_id ? w->study_id : "";
    if (strcmp (study, self->study_id) != 0)
        s_queue_clear (self);
    /* A new session of a draining worker drains too. */
    if (self->draining) {
        self->drain_heard = false;
        s_send_credit (self, 0, 0);
    }
    snprintf (self->study_id, sizeof self->study_id, "%s", study);
    if (!*study) {
        log_info ("welcomed; no study now, waiting", "heartbeat_ms=%u", self->hb_ms);
        return;
    }
    log_info ("welcomed", "study=%s heartbeat_ms=%u", self->study_id, self->hb_ms);
    if (w->blob_hash.len != 32) {
        log_warn ("welcome without a valid blob hash", NULL);
        return;
    }
    if (self->have_study && memcmp (self->hash, w->blob_hash.data, 32) == 0)
        return; /* cached: nothing to fetch */
    if (self->installing && memcmp (self->install_hash, w->blob_hash.data, 32) == 0)
        return; /* being loaded right now */
    if (self->fetching && memcmp (self->want_hash, w->blob_hash.data, 32) == 0)
        return;
    s_fetch_start (self, w->blob_hash.data, w->blob_size);
}

static void s_on_work (worker_t *self, const Resil__WorkUnit *w)
{
    unit_t u;
    memset (&u, 0, sizeof u);
    u.unit_id = w->unit_id;
    snprintf (u.study_id, sizeof u.study_id, "%s", w->study_id ? w->study_id : "");
    u.hash_len = w->blob_hash.len <= 32 ? w->blob_hash.len : 0;
    if (u.hash_len)
        memcpy (u.hash, w->blob_hash.data, u.hash_len);
    u.event = w->event;
    u.config = w->config;
    u.episode_start = w->episode_start;
    u.episode_count = w->episode_count;
    u.attempt = w->attempt;
    snprintf (u.collector, sizeof u.collector, "%s", w->collector ? w->collector : "");
    snprintf (u.collector_key, sizeof u.collector_key, "%s",
              w->collector_key ? w->collector_key : "");
    if (w->token.len == sizeof u.token) {
        memcpy (u.token, w->token.data, sizeof u.token);
        u.token_len = sizeof u.token;
    }
    if (s_queue_push (self, &u) != 0)
        s_send_unit_error (self, u.unit_id, WIRE_ERR_UNIT, "worker out of memory");
}

/* A fresh session: new units will come, the old ones will be reissued. */
static void s_session_reset (worker_t *self)
{
    self->welcomed = false;
    s_queue_clear (self);
    if (self->fetching && !self->fetch_ready)
        s_fetch_cancel (self);
}

static void s_handle (worker_t *self, Resil__Envelope *env)
{
    switch (env->body_case) {
    case RESIL__ENVELOPE__BODY_WELCOME:
        s_on_welcome (self, env->welcome);
        break;
    case RESIL__ENVELOPE__BODY_BLOB_CHUNK:
        s_on_blob_chunk (self, env->blob_chunk);
        break;
    case RESIL__ENVELOPE__BODY_WORK:
        s_on_work (self, env->work);
        break;
    case RESIL__ENVELOPE__BODY_HEARTBEAT:
        break;
    case RESIL__ENVELOPE__BODY_CREDIT:
        /* The broker's answer to our Credit 0 (draining): every unit it
         * sent us came before it. */
        if (self->draining && env->credit->credit == 0)
            self->drain_heard = true;
        break;
    case RESIL__ENVELOPE__BODY_ERROR:
        if (env->error->code == WIRE_ERR_UNKNOWN_PEER) {
            /* The broker restarted and does not know this socket. */
            log_info ("broker does not know us; saying hello again", NULL);
            s_session_reset (self);
            s_send_hello (self);
        }
        else
            log_warn ("broker reported an error", "code=%u reason=\"%s\"", env->error->code,
                      env->error->reason ? env->error->reason : "");
        break;
    case RESIL__ENVELOPE__BODY_BYE:
        /* The study is over: leave now, without a reconnect. Results not
         * yet pushed are dropped on close (linger 0): every unit the study
         * needs is acknowledged already, or, when the study stopped, its
         * lease reissues it to whichever broker resumes the study. */
        log_info ("broker said bye", "reason=\"%s\"", env->bye->reason ? env->bye->reason : "");
        sinks_set_linger (self->sinks, 0);
        self->stop = true;
        self->rc = 0;
        break;
    default:
        log_warn ("unexpected message dropped", "body=%s", wire_body_name (env));
        break;
    }
}

/* Reads and handles every message waiting on the broker socket. */
static void s_drain (worker_t *self)
{
    while (!self->stop && (zsock_events (self->dealer) & ZMQ_POLLIN)) {
        zframe_t *frame = zframe_recv (self->dealer);
        if (!frame)
            return;
        bool more = zframe_more (frame);
        char err[256];
        Resil__Envelope *env = wire_unpack (frame, err, sizeof err);
        zframe_destroy (&frame);
        while (more) { /* a stray multi-frame message: discard the rest */
            zframe_t *f = zframe_recv (self->dealer);
            more = f && zframe_more (f);
            zframe_destroy (&f);
        }
        if (!env) {
            log_warn ("message refused", "reason=\"%s\"", err);
            continue;
        }
        int64_t now = zclock_mono ();
        self->expiry_ms = now + (int64_t) WIRE_LIVENESS * self->hb_ms;
        self->backoff_ms = WORKER_BACKOFF_MIN_MS;
        self->retries = 0;
        s_handle (self, env);
        wire_free (env);
    }
}

/* ---- Running units ------------------------------------------------------ */

/* Whether the unit at the queue head can be handled now (run or refused);
 * a unit for the blob being fetched or loaded waits for it. */
static bool s_head_ready (const worker_t *self)
{
    if (self->q_len == 0 || self->runner_busy)
        return false;
    const unit_t *u = &self->queue[self->q_head];
    if (u->hash_len == 32 && self->fetching && memcmp (u->hash, self->want_hash, 32) == 0)
        return false;
    return true;
}

static void s_start_unit (worker_t *self, const unit_t *u)
{
    if (!self->have_study || u->hash_len != 32 || memcmp (u->hash, self->hash, 32) != 0) {
        s_send_unit_error (self, u->unit_id, WIRE_ERR_UNIT, "unit for an unknown blob hash");
        return;
    }
    if (!sinks_get (self->sinks, u->collector, u->collector_key)) {
        s_send_unit_error (self, u->unit_id, WIRE_ERR_UNIT,
                           *u->collector ? "cannot connect to the unit's collector"
                                         : "the unit names no collector");
        return;
    }
    runner_unit_t ru;
    memset (&ru, 0, sizeof ru);
    ru.unit_id = u->unit_id;
    snprintf (ru.study_id, sizeof ru.study_id, "%s", u->study_id);
    ru.event = u->event;
    ru.config = u->config;
    ru.episode_start = u->episode_start;
    ru.episode_count = u->episode_count;
    memcpy (ru.token, u->token, sizeof ru.token);
    ru.token_len = u->token_len;
    if (runner_send_unit (self->runner, &ru) != 0) {
        s_send_unit_error (self, u->unit_id, WIRE_ERR_ENGINE, "cannot reach the compute thread");
        return;
    }
    self->runner_busy = true;
    snprintf (self->running_ep, sizeof self->running_ep, "%s", u->collector);
    snprintf (self->running_key, sizeof self->running_key, "%s", u->collector_key);
}

/* Handles the runner's reply: a loaded study, or a finished unit whose
 * results go to the collector before its credit goes back to the broker. */
static void s_on_runner (worker_t *self)
{
    runner_reply_t r;
    zframe_t *result = NULL;
    if (runner_recv (self->runner, &r, &result) != 0)
        return;
    self->runner_busy = false;
    if (r.kind == RUNNER_READY) {
        self->installing = false;
        if (r.ok) {
            memcpy (self->hash, self->install_hash, 32);
            self->have_study = true;
            snprintf (self->loaded_id, sizeof self->loaded_id, "%s", r.study_id);
            log_info ("study ready", "study=%s", r.study_id);
        }
        else
            log_error ("cannot load the study", "reason=\"%s\"", r.reason);
        return;
    }
    if (!r.ok) {
        s_send_unit_error (self, r.unit_id, r.code, r.reason);
        return;
    }
    if (result && zframe_size (result) > WIRE_MAX_RESULT) {
        char why[160];
        snprintf (why, sizeof why,
                  "the unit's result is %zu bytes, over the %d-byte limit of a result: give "
                  "the study a smaller unit_episodes", zframe_size (result), WIRE_MAX_RESULT);
        zframe_destroy (&result);
        s_send_unit_error (self, r.unit_id, WIRE_ERR_ENGINE, why);
        return;
    }
    zsock_t *push = sinks_get (self->sinks, self->running_ep, self->running_key);
    if (!push || zframe_send (&result, push, 0) != 0) {
        log_warn ("results not delivered to the collector; the lease will reissue",
                  "unit=%" PRIu64 " collector=%s", r.unit_id, self->running_ep);
        zframe_destroy (&result);
    }
    s_send_credit (self, r.unit_id, 1);
}

/* ---- Connection ---------------------------------------------------------- */

static int s_connect_broker (worker_t *self)
{
    zsock_destroy (&self->dealer);
    self->dealer = zsock_new (ZMQ_DEALER);
    if (!self->dealer)
        return -1;
    zsock_set_linger (self->dealer, 0);
    zsock_set_rcvhwm (self->dealer, 0);
    zsock_set_maxmsgsize (self->dealer, WIRE_MAX_FROM_BROKER);
    char err[256];
    if (trust_client (self->trust, self->dealer, NULL, err, sizeof err) != 0) {
        log_error ("cannot secure the broker link", "reason=\"%s\"", err);
        return -1;
    }
    if (zsock_connect (self->dealer, "%s", self->args->broker) != 0) {
        log_error ("bad broker endpoint", "endpoint=%s", self->args->broker);
        return -1;
    }
    s_session_reset (self);
    s_send_hello (self);
    int64_t now = zclock_mono ();
    self->expiry_ms = now + (int64_t) WIRE_LIVENESS * self->hb_ms;
    self->next_hb_ms = now + self->hb_ms;
    return 0;
}

/* Sleeps ms, waking early on interruption. Returns -1 when interrupted. */
static int s_nap (worker_t *self, uint32_t ms)
{
    int64_t end = zclock_mono () + ms;
    zpoller_t *p = self->pipe ? zpoller_new (self->pipe, NULL) : NULL;
    int rc = 0;
    for (;;) {
        int64_t left = end - zclock_mono ();
        if (zsys_interrupted) {
            rc = -1;
            break;
        }
        if (left <= 0)
            break;
        int step = left < 100 ? (int) left : 100;
        if (p) {
            if (zpoller_wait (p, step)) {
                char *cmd = zstr_recv (self->pipe);
                bool term = !cmd || streq (cmd, "$TERM");
                zstr_free (&cmd);
                if (term) {
                    rc = -1;
                    break;
                }
            }
        }
        else
            zclock_sleep (step);
    }
    zpoller_destroy (&p);
    return rc;
}

/* ---- The compute thread ------------------------------------------------- */

/* The compute thread is a joinable pthread, not a zactor: a zactor's thread
 * is detached and closes its end of the pipe only after it has signalled
 * that it is done, so the worker could reach the process's exit while that
 * socket was still open - and CZMQ's exit handler then sleeps 200 ms (it
 * waits for actors it suspects are still closing sockets). Joining the
 * thread makes the exit wait for exactly what it must. */
static void *s_runner_thread (void *arg)
{
    worker_t *self = arg;
    runner_actor (self->runner_end, self->name);
    zsock_destroy (&self->runner_end);
    return NULL;
}

static int s_runner_start (worker_t *self)
{
    self->runner = zsys_create_pipe (&self->runner_end);
    if (!self->runner)
        return -1;
    if (pthread_create (&self->runner_thread, NULL, s_runner_thread, self) != 0) {
        zsock_destroy (&self->runner_end);
        zsock_destroy (&self->runner);
        return -1;
    }
    self->runner_started = true;
    return zsock_wait (self->runner) == 0 ? 0 : -1;
}

/* $TERM stops the compute thread between episodes; then it is joined. */
static void s_runner_stop (worker_t *self)
{
    if (self->runner_started) {
        zstr_send (self->runner, "$TERM");
        pthread_join (self->runner_thread, NULL);
        self->runner_started = false;
    }
    zsock_destroy (&self->runner);
}

static void s_worker_free (worker_t *self)
{
    s_runner_stop (self);
    s_fetch_cancel (self);
    free (self->queue);
    sinks_destroy (&self->sinks);
    zsock_destroy (&self->dealer);
    trust_destroy (&self->trust);
}

void worker_args_defaults (worker_args_t *args)
{
    memset (args, 0, sizeof *args);
    args->credit = WORKER_CREDIT;
    args->heartbeat_ms = WIRE_HEARTBEAT_MS;
}

/* Reconnects after the broker fell silent, Paranoid Pirate style: close
 * the socket, sleep the back-off, connect again. Returns -1 to go on, or
 * the exit code to stop with (5 after max_retries, 3, or 4 when told to
 * stop while asleep). */
static int s_reconnect (worker_t *self)
{
    const worker_args_t *args = self->args;
    if (args->max_retries && self->retries >= args->max_retries) {
        log_error ("broker unreachable; giving up", "broker=%s retries=%u",
                   args->broker, self->retries);
        return 5;
    }
    log_warn ("broker silent; reconnecting", "broker=%s backoff_ms=%u retry=%u",
              args->broker, self->backoff_ms, self->retries + 1);
    /* Close the old socket before sleeping: left open, it would keep
     * reconnecting on its own and deliver its queued Hello to a broker
     * that then leases units to a worker that is asleep. */
    zsock_destroy (&self->dealer);
    s_session_reset (self);
    if (s_nap (self, self->backoff_ms) != 0)
        return 4;
    self->backoff_ms = wire_backoff_next (self->backoff_ms, WIRE_RECONNECT_MAX_MS);
    self->retries++;
    return s_connect_broker (self) != 0 ? 3 : -1;
}

/* One turn of the main loop: install a fetched blob, start the units
 * that can start, wait for a message or the next heartbeat and handle it,
 * then the timers. Returns -1 to go on, or the exit code. */
static int s_turn (worker_t *self)
{
    if (self->fetch_ready && !self->runner_busy)
        s_fetch_install (self);
    while (s_head_ready (self)) {
        unit_t u = self->queue[self->q_head];
        self->q_head = (self->q_head + 1) % self->q_cap;
        self->q_len--;
        s_start_unit (self, &u);
    }
    int64_t now = zclock_mono ();
    int64_t wait = self->next_hb_ms - now;
    if (wait < 0)
        wait = 0;
    zpoller_t *poller = zpoller_new (self->dealer, self->runner, self->pipe, NULL);
    void *which = poller ? zpoller_wait (poller, (int) wait) : NULL;
    /* A signal ends the wait too ("terminated"): the SIGTERM that asks a
     * --drain worker to drain is not a stop. */
    bool term = poller && zpoller_terminated (poller) && !worker_drain_requested;
    zpoller_destroy (&poller);
    if (term || zsys_interrupted)
        return 4;
    if (which && which == self->pipe) {
        char *cmd = zstr_recv (self->pipe);
        bool stop = !cmd || streq (cmd, "$TERM");
        zstr_free (&cmd);
        if (stop)
            return 4;
    }
    if (which == self->dealer)
        s_drain (self);
    else if (which == self->runner)
        s_on_runner (self);
    now = zclock_mono ();
    if (now >= self->next_hb_ms) {
        s_send_heartbeat (self);
        self->next_hb_ms = now + self->hb_ms;
    }
    if (!self->stop && now >= self->expiry_ms)
        return s_reconnect (self);
    return -1;
}

/* Tells the broker this worker is going away, and lets the message leave;
 * results still queued for collectors get sink_linger_ms to leave too (0:
 * dropped - interrupted, the broker reissues their units). */
static void s_say_bye (worker_t *self, const char *reason, int sink_linger_ms)
{
    Resil__Bye b = RESIL__BYE__INIT;
    b.reason = wire_str (reason);
    Resil__Envelope env = RESIL__ENVELOPE__INIT;
    env.body_case = RESIL__ENVELOPE__BODY_BYE;
    env.bye = &b;
    s_send_broker (self, &env);
    if (self->dealer)
        zsock_set_linger (self->dealer, 200);
    sinks_set_linger (self->sinks, sink_linger_ms);
}

/* Draining (worker_drain_requested): first tells the broker to send no
 * new unit (Credit with credit 0), then, once nothing is queued or
 * running, says Bye and leaves with exit 0. Returns true when it is time
 * to leave. */
static bool s_drain_step (worker_t *self)
{
    if (!worker_drain_requested)
        return false;
    if (!self->draining) {
        self->draining = true;
        log_info ("draining: finishing the units held, taking no more", "queued=%zu running=%s",
                  self->q_len, self->runner_busy && !self->installing ? "yes" : "no");
        s_send_credit (self, 0, 0);
    }
    /* Leave once the broker has answered (so no unit is still on its way)
     * and nothing is queued or running - or, with the broker gone silent,
     * once idle: whatever it sent is its to reissue. */
    if (self->q_len > 0 || self->runner_busy || (!self->drain_heard && self->welcomed))
        return false;
    log_info ("drained; leaving", "worker=%s", self->name);
    /* Results already pushed get 10 s to reach their collectors. */
    s_say_bye (self, "drained", 10000);
    return true;
}

static int s_worker_main (const worker_args_t *args, zsock_t *pipe)
{
    if (!args || !args->broker || !*args->broker) {
        log_error ("worker needs a broker endpoint", NULL);
        return 1;
    }
    worker_t self;
    memset (&self, 0, sizeof self);
    self.args = args;
    self.pipe = pipe;
    self.credit = args->credit ? args->credit : WORKER_CREDIT;
    self.hb_ms = args->heartbeat_ms ? args->heartbeat_ms : WIRE_HEARTBEAT_MS;
    self.backoff_ms = WORKER_BACKOFF_MIN_MS;
    if (args->name && *args->name)
        snprintf (self.name, sizeof self.name, "%s", args->name);
    else
        wire_peer_name (self.name, sizeof self.name);
    char err[256];
    self.trust = trust_new (&args->trust, TRUST_ROLE_WORKER, err, sizeof err);
    if (!self.trust) {
        log_error ("cannot load the worker's keys", "reason=\"%s\"", err);
        return 1;
    }
    self.sinks = sinks_new (2000, self.trust);
    if (!self.sinks) {
        trust_destroy (&self.trust);
        log_error ("out of memory", "what=\"%s\"", "collector sockets");
        return 3;
    }
    if (s_runner_start (&self) != 0) {
        log_error ("cannot start the compute thread", NULL);
        s_worker_free (&self);
        return 3;
    }
    if (s_connect_broker (&self) != 0) {
        s_worker_free (&self);
        return 1;
    }
    log_info ("worker started", "worker=%s broker=%s credit=%u", self.name, args->broker,
              self.credit);
    self.rc = 4;
    while (!self.stop && !zsys_interrupted) {
        int rc = s_turn (&self);
        if (rc >= 0) {
            if (rc != 4)
                self.rc = rc;
            break;
        }
        if (s_drain_step (&self)) {
            self.rc = 0;
            break;
        }
    }
    if (self.rc == 4) {
        log_info ("interrupted", "worker=%s", self.name);
        s_say_bye (&self, "interrupted", 0);
    }
    s_worker_free (&self);
    return self.rc;
}

int worker_run (const worker_args_t *args)
{
    return s_worker_main (args, NULL);
}

void worker_actor (zsock_t *pipe, void *args)
{
    zsock_signal (pipe, 0);
    int rc = s_worker_main ((const worker_args_t *) args, pipe);
    wire_thread_stop ();
    zstr_sendf (pipe, "DONE %d", rc);
}
