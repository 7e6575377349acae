/*
 * worker.c - a stateless worker (worker.h, docs/worker.md).
 *
 * It holds nothing that the broker could not give it again: it says Hello,
 * learns the study and the collector from the Welcome, fetches the study
 * blob in chunks (zguide fileio3: a few requests in flight) unless the blob
 * with that hash is already cached in memory, runs the units it is leased,
 * pushes each unit's results to the collector and returns one credit to the
 * broker. Heartbeats go both ways (Paranoid Pirate); a silent broker means
 * a new socket and a new Hello after an exponential back-off.
 *
 * Units run in this thread, so the socket is serviced between episodes:
 * heartbeats keep flowing and new units are queued while a long unit runs.
 */
#include "worker.h"

#include "engine.h"
/* czmq pulls in <syslog.h>, whose LOG_DEBUG / LOG_INFO macros would
 * replace log.h's levels. */
#undef LOG_DEBUG
#undef LOG_INFO
#include "log.h"
#include "wire.h"

#include <inttypes.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

/* Chunk requests kept in flight while fetching the blob. */
#define WORKER_FETCH_PIPELINE 4
/* Damage samplers kept (per event x damage parameters). */
#define WORKER_DAMAGE_CACHE 8
#define WORKER_BACKOFF_MIN_MS 1000
#define WORKER_BACKOFF_MAX_MS 32000

typedef struct {
    uint64_t unit_id;
    char study_id[128];
    uint8_t hash[32];
    size_t hash_len;
    uint32_t event, config, episode_start, episode_count, attempt;
} unit_t;

typedef struct {
    uint64_t key;
    uint32_t event;
    damage_t *dmg;
    uint64_t used;   /* LRU stamp */
} damage_slot_t;

typedef struct {
    const worker_args_t *args;
    zsock_t *pipe;
    char name[128];
    uint32_t credit;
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

    /* The cached study. */
    bool have_study;
    uint8_t hash[32];
    study_t study;
    area_t *area;
    event_t *events;
    uint32_t n_events;
    engine_t *engine;
    damage_slot_t cache[WORKER_DAMAGE_CACHE];
    uint64_t cache_clock;

    char collector_ep[256];
    zsock_t *push;

    unit_t *queue;
    size_t q_head, q_len, q_cap;

    bool busy;                /* inside a unit: the study must stay put */
    bool stop;
    int rc;
    episode_result_t res;
} worker_t;

/* ---- Sending ---------------------------------------------------------- */

static void send_broker (worker_t *self, const Resil__Envelope *env)
{
    if (wire_send (self->dealer, env) != 0)
        log_debug ("send to broker failed", "body=%s", wire_body_name (env));
}

static void send_hello (worker_t *self)
{
    Resil__Hello h = RESIL__HELLO__INIT;
    h.role = RESIL__ROLE__ROLE_WORKER;
    h.name = self->name;
    h.credit = self->credit;
    Resil__Envelope env = RESIL__ENVELOPE__INIT;
    env.body_case = RESIL__ENVELOPE__BODY_HELLO;
    env.hello = &h;
    send_broker (self, &env);
}

static void send_credit (worker_t *self, uint64_t unit_id)
{
    Resil__Credit c = RESIL__CREDIT__INIT;
    c.unit_id = unit_id;
    c.credit = 1;
    Resil__Envelope env = RESIL__ENVELOPE__INIT;
    env.body_case = RESIL__ENVELOPE__BODY_CREDIT;
    env.credit = &c;
    send_broker (self, &env);
}

/* Reports a unit the worker cannot run, then returns its credit: the
 * worker no longer holds it either way. */
static void send_unit_error (worker_t *self, const unit_t *u, uint32_t code,
                             const char *reason)
{
    log_warn ("unit refused", "unit=%" PRIu64 " code=%u reason=\"%s\"", u->unit_id,
              code, reason);
    Resil__Error e = RESIL__ERROR__INIT;
    e.code = code;
    e.reason = (char *) reason;
    e.unit_id = u->unit_id;
    Resil__Envelope env = RESIL__ENVELOPE__INIT;
    env.body_case = RESIL__ENVELOPE__BODY_ERROR;
    env.error = &e;
    send_broker (self, &env);
    send_credit (self, u->unit_id);
}

static void send_heartbeat (worker_t *self)
{
    Resil__Heartbeat hb = RESIL__HEARTBEAT__INIT;
    hb.seq = ++self->hb_seq;
    Resil__Envelope env = RESIL__ENVELOPE__INIT;
    env.body_case = RESIL__ENVELOPE__BODY_HEARTBEAT;
    env.heartbeat = &hb;
    send_broker (self, &env);
}

/* ---- The cached study -------------------------------------------------- */

static void study_drop (worker_t *self)
{
    for (int i = 0; i < WORKER_DAMAGE_CACHE; i++)
        damage_destroy (&self->cache[i].dmg);
    memset (self->cache, 0, sizeof self->cache);
    engine_destroy (&self->engine);
    for (uint32_t i = 0; self->events && i < self->n_events; i++)
        event_free (&self->events[i]);
    free (self->events);
    self->events = NULL;
    self->n_events = 0;
    area_destroy (&self->area);
    study_clear (&self->study);
    self->have_study = false;
}

static void fetch_cancel (worker_t *self)
{
    free (self->fetch_buf);
    free (self->chunk_got);
    self->fetch_buf = self->chunk_got = NULL;
    self->fetching = self->fetch_ready = false;
    self->in_flight = 0;
}

static void fetch_request_more (worker_t *self)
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
        send_broker (self, &env);
        self->next_chunk++;
        self->in_flight++;
    }
}

static void fetch_start (worker_t *self, const uint8_t *hash, uint64_t size)
{
    fetch_cancel (self);
    memcpy (self->want_hash, hash, 32);
    self->want_size = size;
    self->n_chunks = (size + WIRE_CHUNK_MAX - 1) / WIRE_CHUNK_MAX;
    self->fetch_buf = malloc (size ? size : 1);
    self->chunk_got = calloc (self->n_chunks ? self->n_chunks : 1, 1);
    if (!self->fetch_buf || !self->chunk_got) {
        log_error ("out of memory for the study blob", "bytes=%" PRIu64, size);
        fetch_cancel (self);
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
        fetch_request_more (self);
}

/* Verifies and installs a fully fetched blob. Only called between units. */
static void fetch_install (worker_t *self)
{
    uint8_t got[32];
    char err[512] = "";
    self->fetch_ready = false;
    if (wire_sha256 (self->fetch_buf, self->want_size, got) != 0
        || memcmp (got, self->want_hash, 32) != 0) {
        /* A corrupt transfer: fetch again rather than run on wrong data. */
        log_error ("study blob hash mismatch; fetching again", NULL);
        uint8_t hash[32];
        memcpy (hash, self->want_hash, 32);
        fetch_start (self, hash, self->want_size);
        return;
    }
    study_drop (self);
    if (wire_study_unpack (self->fetch_buf, self->want_size, &self->study, &self->area,
                           &self->events, &self->n_events, err, sizeof err) != 0) {
        log_error ("cannot unpack the study blob", "reason=\"%s\"", err);
        fetch_cancel (self);
        return;
    }
    self->engine = engine_new (self->area, err, sizeof err);
    if (!self->engine) {
        log_error ("cannot build the engine for the study area", "reason=\"%s\"", err);
        study_drop (self);
        fetch_cancel (self);
        return;
    }
    memcpy (self->hash, self->want_hash, 32);
    self->have_study = true;
    fetch_cancel (self);
    log_info ("study ready", "study=%s events=%u configs=%u nodes=%u edges=%u",
              self->study.id, self->n_events, self->study.n_configs, self->area->n_nodes,
              self->area->n_edges);
}

static void on_blob_chunk (worker_t *self, const Resil__BlobChunk *c)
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
        fetch_request_more (self);
}

/* ---- Messages from the broker ----------------------------------------- */

static void queue_clear (worker_t *self)
{
    self->q_head = self->q_len = 0;
}

static int queue_push (worker_t *self, const unit_t *u)
{
    if (self->q_len == self->q_cap) {
        size_t cap = self->q_cap ? self->q_cap * 2 : 8;
        unit_t *q = malloc (cap * sizeof *q);
        if (!q)
            return -1;
        for (size_t i = 0; i < self->q_len; i++)
            q[i] = self->queue[(self->q_head + i) % self->q_cap];
        free (self->queue);
        self->queue = q;
        self->q_cap = cap;
        self->q_head = 0;
    }
    self->queue[(self->q_head + self->q_len) % self->q_cap] = *u;
    self->q_len++;
    return 0;
}

static void on_welcome (worker_t *self, const Resil__Welcome *w)
{
    self->welcomed = true;
    if (w->heartbeat_ms > 0)
        self->hb_ms = w->heartbeat_ms;
    snprintf (self->study_id, sizeof self->study_id, "%s", w->study_id ? w->study_id : "");
    const char *ep = w->collector ? w->collector : "";
    if (strcmp (ep, self->collector_ep) != 0 || !self->push) {
        zsock_destroy (&self->push);
        snprintf (self->collector_ep, sizeof self->collector_ep, "%s", ep);
        if (*ep) {
            self->push = zsock_new (ZMQ_PUSH);
            if (self->push) {
                zsock_set_linger (self->push, 2000);
                zsock_set_sndtimeo (self->push, 10000);
                if (zsock_connect (self->push, "%s", ep) != 0) {
                    log_error ("cannot connect to the collector", "endpoint=%s", ep);
                    zsock_destroy (&self->push);
                }
            }
        }
    }
    log_info ("welcomed", "study=%s collector=%s heartbeat_ms=%u", self->study_id,
              self->collector_ep, self->hb_ms);
    if (w->blob_hash.len != 32) {
        log_warn ("welcome without a valid blob hash", NULL);
        return;
    }
    if (self->have_study && memcmp (self->hash, w->blob_hash.data, 32) == 0)
        return; /* cached: nothing to fetch */
    if (self->fetching && memcmp (self->want_hash, w->blob_hash.data, 32) == 0)
        return;
    fetch_start (self, w->blob_hash.data, w->blob_size);
}

static void on_work (worker_t *self, const Resil__WorkUnit *w)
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
    if (queue_push (self, &u) != 0)
        send_unit_error (self, &u, WIRE_ERR_UNIT, "worker out of memory");
}

/* A fresh session: new units will come, the old ones will be reissued. */
static void session_reset (worker_t *self)
{
    self->welcomed = false;
    queue_clear (self);
    if (self->fetching && !self->fetch_ready)
        fetch_cancel (self);
}

static void handle (worker_t *self, Resil__Envelope *env)
{
    switch (env->body_case) {
    case RESIL__ENVELOPE__BODY_WELCOME:
        on_welcome (self, env->welcome);
        break;
    case RESIL__ENVELOPE__BODY_BLOB_CHUNK:
        on_blob_chunk (self, env->blob_chunk);
        break;
    case RESIL__ENVELOPE__BODY_WORK:
        on_work (self, env->work);
        break;
    case RESIL__ENVELOPE__BODY_HEARTBEAT:
        break;
    case RESIL__ENVELOPE__BODY_ERROR:
        if (env->error->code == WIRE_ERR_UNKNOWN_PEER) {
            /* The broker restarted and does not know this socket. */
            log_info ("broker does not know us; saying hello again", NULL);
            session_reset (self);
            send_hello (self);
        }
        else
            log_warn ("broker reported an error", "code=%u reason=\"%s\"", env->error->code,
                      env->error->reason ? env->error->reason : "");
        break;
    case RESIL__ENVELOPE__BODY_BYE:
        log_info ("broker said bye", "reason=\"%s\"", env->bye->reason ? env->bye->reason : "");
        self->stop = true;
        self->rc = 0;
        break;
    default:
        log_warn ("unexpected message dropped", "body=%s", wire_body_name (env));
        break;
    }
}

/* Reads and handles every message waiting on the broker socket. */
static void drain (worker_t *self)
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
        handle (self, env);
        wire_free (env);
    }
}

/* Keeps the session alive from inside a unit. */
static void service (worker_t *self)
{
    drain (self);
    int64_t now = zclock_mono ();
    if (now >= self->next_hb_ms) {
        send_heartbeat (self);
        self->next_hb_ms = now + self->hb_ms;
    }
}

/* ---- Running a unit ----------------------------------------------------- */

static const damage_t *damage_for (worker_t *self, uint32_t event, const config_t *cfg,
                                   char *err, size_t err_len)
{
    const event_t *ev = &self->events[event];
    uint64_t key = damage_key (ev, cfg);
    damage_slot_t *victim = &self->cache[0];
    for (int i = 0; i < WORKER_DAMAGE_CACHE; i++) {
        damage_slot_t *s = &self->cache[i];
        if (s->dmg && s->key == key && s->event == event) {
            s->used = ++self->cache_clock;
            return s->dmg;
        }
        if (!s->dmg || (victim->dmg && s->used < victim->used))
            victim = s;
    }
    damage_destroy (&victim->dmg);
    victim->dmg = damage_new (self->engine, ev, cfg, err, err_len);
    if (!victim->dmg)
        return NULL;
    victim->key = key;
    victim->event = event;
    victim->used = ++self->cache_clock;
    return victim->dmg;
}

/* Whether the unit at the queue head can be handled now (run or refused);
 * a unit for the blob being fetched waits for the fetch. */
static bool head_ready (const worker_t *self)
{
    if (self->q_len == 0)
        return false;
    const unit_t *u = &self->queue[self->q_head];
    if (self->have_study && u->hash_len == 32 && memcmp (u->hash, self->hash, 32) == 0)
        return true;
    if (self->fetching && u->hash_len == 32 && memcmp (u->hash, self->want_hash, 32) == 0)
        return false;
    return true;
}

static void run_unit (worker_t *self, unit_t u)
{
    char err[512] = "";
    if (!self->have_study || u.hash_len != 32 || memcmp (u.hash, self->hash, 32) != 0) {
        send_unit_error (self, &u, WIRE_ERR_UNIT, "unit for an unknown blob hash");
        return;
    }
    if (u.event >= self->n_events || u.config >= self->study.n_configs
        || u.episode_count == 0 || u.episode_start > self->study.episodes
        || u.episode_count > self->study.episodes - u.episode_start) {
        snprintf (err, sizeof err,
                  "unit out of range: event %u of %u, config %u of %u, episodes %u+%u of %u",
                  u.event, self->n_events, u.config, self->study.n_configs, u.episode_start,
                  u.episode_count, self->study.episodes);
        send_unit_error (self, &u, WIRE_ERR_UNIT, err);
        return;
    }
    if (!self->push) {
        send_unit_error (self, &u, WIRE_ERR_UNIT, "no collector endpoint known");
        return;
    }
    const config_t *cfg = &self->study.configs[u.config];
    const event_t *ev = &self->events[u.event];
    const damage_t *dmg = damage_for (self, u.event, cfg, err, sizeof err);
    if (!dmg) {
        send_unit_error (self, &u, WIRE_ERR_ENGINE, err);
        return;
    }

    uint32_t n = u.episode_count;
    Resil__EpisodeResult *eps = calloc (n, sizeof *eps);
    Resil__EpisodeResult **ptrs = calloc (n, sizeof *ptrs);
    if (!eps || !ptrs) {
        free (eps);
        free (ptrs);
        send_unit_error (self, &u, WIRE_ERR_ENGINE, "worker out of memory");
        return;
    }
    int64_t t0 = zclock_mono ();
    uint32_t done = 0;
    bool failed = false;
    self->busy = true;
    for (uint32_t i = 0; i < n && !failed; i++) {
        uint32_t ep = u.episode_start + i;
        if (engine_run_episode (self->engine, dmg, ev, cfg, self->study.seed, ep, &self->res,
                                err, sizeof err) != 0) {
            failed = true;
            break;
        }
        Resil__EpisodeResult *r = &eps[i];
        resil__episode_result__init (r);
        r->episode = ep;
        r->peak = self->res.peak;
        r->duration = self->res.duration;
        r->auc = self->res.auc;
        r->n_failed = self->res.n_failed;
        r->n_trajectory = self->res.n_traj;
        if (self->res.n_traj > 0) {
            r->trajectory = malloc (self->res.n_traj * sizeof (uint32_t));
            if (!r->trajectory) {
                snprintf (err, sizeof err, "worker out of memory");
                failed = true;
                break;
            }
            memcpy (r->trajectory, self->res.traj, self->res.n_traj * sizeof (uint32_t));
        }
        ptrs[i] = r;
        done = i + 1;
        service (self);
        if (self->stop || zsys_interrupted)
            break;
    }
    self->busy = false;

    if (failed)
        send_unit_error (self, &u, WIRE_ERR_ENGINE, err);
    else if (done == n) {
        Resil__UnitResult ur = RESIL__UNIT_RESULT__INIT;
        ur.unit_id = u.unit_id;
        ur.study_id = u.study_id;
        ur.event = u.event;
        ur.config = u.config;
        ur.n_episodes = n;
        ur.episodes = ptrs;
        ur.worker = self->name;
        Resil__Envelope env = RESIL__ENVELOPE__INIT;
        env.body_case = RESIL__ENVELOPE__BODY_RESULT;
        env.result = &ur;
        if (wire_send (self->push, &env) != 0)
            log_warn ("results not delivered to the collector; the lease will reissue",
                      "unit=%" PRIu64 " collector=%s", u.unit_id, self->collector_ep);
        else
            log_debug ("unit done", "unit=%" PRIu64 " episodes=%u ms=%" PRId64, u.unit_id, n,
                       zclock_mono () - t0);
        send_credit (self, u.unit_id);
    }
    /* else: stopped mid-unit; the broker reissues it. */
    for (uint32_t i = 0; i < n; i++)
        free (eps[i].trajectory);
    free (eps);
    free (ptrs);
}

/* ---- Connection ---------------------------------------------------------- */

static int connect_broker (worker_t *self)
{
    zsock_destroy (&self->dealer);
    self->dealer = zsock_new (ZMQ_DEALER);
    if (!self->dealer)
        return -1;
    zsock_set_linger (self->dealer, 0);
    zsock_set_rcvhwm (self->dealer, 0);
    if (zsock_connect (self->dealer, "%s", self->args->broker) != 0) {
        log_error ("bad broker endpoint", "endpoint=%s", self->args->broker);
        return -1;
    }
    session_reset (self);
    send_hello (self);
    int64_t now = zclock_mono ();
    self->expiry_ms = now + (int64_t) WIRE_LIVENESS * self->hb_ms;
    self->next_hb_ms = now + self->hb_ms;
    return 0;
}

/* Sleeps ms, waking early on interruption. Returns -1 when interrupted. */
static int nap (worker_t *self, uint32_t ms)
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

static void worker_free (worker_t *self)
{
    study_drop (self);
    fetch_cancel (self);
    free (self->queue);
    episode_result_free (&self->res);
    zsock_destroy (&self->push);
    zsock_destroy (&self->dealer);
}

static int worker_main (const worker_args_t *args, zsock_t *pipe)
{
    if (!args || !args->broker || !*args->broker) {
        log_error ("worker needs a broker endpoint", NULL);
        return 1;
    }
    worker_t self;
    memset (&self, 0, sizeof self);
    self.args = args;
    self.pipe = pipe;
    self.credit = args->credit ? args->credit : 2;
    self.hb_ms = args->heartbeat_ms ? args->heartbeat_ms : 1000;
    self.backoff_ms = WORKER_BACKOFF_MIN_MS;
    if (args->name && *args->name)
        snprintf (self.name, sizeof self.name, "%s", args->name);
    else {
        char host[64] = "localhost";
        gethostname (host, sizeof host - 1);
        host[sizeof host - 1] = '\0';
        snprintf (self.name, sizeof self.name, "%s:%d", host, (int) getpid ());
    }
    if (connect_broker (&self) != 0) {
        worker_free (&self);
        return 1;
    }
    log_info ("worker started", "worker=%s broker=%s credit=%u", self.name, args->broker,
              self.credit);
    self.rc = 4;
    while (!self.stop) {
        if (zsys_interrupted)
            break;
        if (self.fetch_ready && !self.busy)
            fetch_install (&self);
        if (head_ready (&self)) {
            unit_t u = self.queue[self.q_head];
            self.q_head = (self.q_head + 1) % self.q_cap;
            self.q_len--;
            run_unit (&self, u);
            continue;
        }
        int64_t now = zclock_mono ();
        int64_t wait = self.next_hb_ms - now;
        if (wait < 0)
            wait = 0;
        zpoller_t *poller = zpoller_new (self.dealer, self.pipe, NULL);
        void *which = poller ? zpoller_wait (poller, (int) wait) : NULL;
        bool term = poller && zpoller_terminated (poller);
        zpoller_destroy (&poller);
        if (term || zsys_interrupted)
            break;
        if (which && which == self.pipe) {
            char *cmd = zstr_recv (self.pipe);
            bool stop = !cmd || streq (cmd, "$TERM");
            zstr_free (&cmd);
            if (stop)
                break;
        }
        if (which == self.dealer)
            drain (&self);
        now = zclock_mono ();
        if (now >= self.next_hb_ms) {
            send_heartbeat (&self);
            self.next_hb_ms = now + self.hb_ms;
        }
        if (!self.stop && now >= self.expiry_ms) {
            if (args->max_retries && self.retries >= args->max_retries) {
                log_error ("broker unreachable; giving up", "broker=%s retries=%u",
                           args->broker, self.retries);
                self.rc = 5;
                break;
            }
            log_warn ("broker silent; reconnecting", "broker=%s backoff_ms=%u retry=%u",
                      args->broker, self.backoff_ms, self.retries + 1);
            if (nap (&self, self.backoff_ms) != 0)
                break;
            self.backoff_ms = self.backoff_ms * 2 > WORKER_BACKOFF_MAX_MS
                                  ? WORKER_BACKOFF_MAX_MS
                                  : self.backoff_ms * 2;
            self.retries++;
            if (connect_broker (&self) != 0) {
                self.rc = 3;
                break;
            }
        }
    }
    if (self.rc == 4) {
        log_info ("interrupted", "worker=%s", self.name);
        Resil__Bye b = RESIL__BYE__INIT;
        b.reason = "interrupted";
        Resil__Envelope env = RESIL__ENVELOPE__INIT;
        env.body_case = RESIL__ENVELOPE__BODY_BYE;
        env.bye = &b;
        send_broker (&self, &env);
        zsock_set_linger (self.dealer, 200); /* let the Bye leave */
        if (self.push)
            zsock_set_linger (self.push, 0);
    }
    worker_free (&self);
    return self.rc;
}

int worker_run (const worker_args_t *args)
{
    return worker_main (args, NULL);
}

void worker_actor (zsock_t *pipe, void *args)
{
    zsock_signal (pipe, 0);
    int rc = worker_main ((const worker_args_t *) args, pipe);
    zstr_sendf (pipe, "DONE %d", rc);
}
