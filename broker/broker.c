/*
 * broker.c - plans a study into episode work units and leases them to
 * workers over a ZeroMQ ROUTER socket (broker.h, docs/broker.md).
 *
 * The shape is zguide's Paranoid Pirate queue with fileio3-style credit:
 * peers (workers and collectors, DEALER sockets) say Hello; each worker
 * holds at most `credit` units; each unit names the collector its results
 * go to, one of those registered, the one with the smallest share of its
 * window in use, and a collector has at most its window of units out, so
 * adding collectors adds ingest capacity and a slow database holds the
 * workers back instead of filling a collector's memory. A unit is done
 * only when a collector acknowledges it after its database commit, so a
 * lease that expires, a worker that dies or a collector that dies loses
 * nothing - the unit is simply issued again (a lost collector's units at
 * once, to the others). Finalize goes to one collector.
 *
 * Unit ids are a pure function of (event, config, episode range) so that an
 * Ack reaching a restarted broker for a unit its predecessor issued still
 * names the right episodes; the lease book derives units from them on
 * demand (lease.h), so planning a 10^7-episode study takes a bit per unit.
 */
#include "broker.h"

#include "compile.h"
#include "db.h"
#include "lease.h"
#include "stopper.h"
#include "log.h"
#include "prom.h"
#include "queue.h"
#include "spec.h"
#include "vec.h"
#include "wire.h"

#include <inttypes.h>
#include <jansson.h>
#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Most units a worker may hold at once, whatever credit it asks for. */
#define BROKER_MAX_CREDIT 64
/* A unit reported failed this many times by workers ends the study: the
 * failure is in the study or the engine, and retrying forever hides it. */
#define BROKER_MAX_UNIT_ERRORS 3
/* Progress lines at most this often. */
#define BROKER_PROGRESS_MS 2000
/* A leased unit not acknowledged by then is reissued, s. */
#define BROKER_LEASE_S 120.0
/* Units out at once with results going to one collector, unless its Hello
 * asks for another window. */
#define BROKER_COLLECTOR_WINDOW 512
/* A broker serving the queue looks for a study this often when idle, and
 * records progress and looks for a cancel this often while one runs, ms. */
#define BROKER_QUEUE_POLL_MS 1000

typedef struct {
    zframe_t *rid;            /* ROUTER routing id */
    char key[64];             /* routing id in hex: the lease holder name */
    char name[64];            /* what the peer calls itself, for logs */
    int role;                 /* RESIL__ROLE__* */
    uint32_t credit;          /* worker: pipeline depth; collector: window */
    int sink;                 /* collector: its slot in sinks[]; -1 otherwise */
    char endpoint[256];       /* collector: where workers push its units */
    char pubkey[TRUST_KEY_TXT + 1]; /* its CURVE key ("" unsecured): tokens bind it */
    trust_role_t auth;        /* the role its certificate gives it (TRUST_ROLE_ANY unsecured) */
    uint32_t n_held;          /* units issued and not yet credited back */
    uint64_t held[BROKER_MAX_CREDIT];
    int64_t expiry_ms;        /* dead when not heard from by then */
    bool welcomed;
    bool draining;            /* worker: finishing its units, taking no more */
    /* For resil status and the metrics: */
    int64_t joined_ms, heard_ms; /* its Hello; its last message */
    uint64_t units_done, episodes_done; /* worker: units it credited back */
    uint32_t backlog, commit_ms; /* collector: from its heartbeats */
    uint64_t units_stored;
} peer_t;

typedef struct {
    const broker_args_t *args;
    const char *bind;         /* args->bind, or the default for its security */
    trust_t *trust;
    uint8_t lease_secret[TRUST_SECRET_LEN]; /* this run's; collectors get it in Welcome */
    uint64_t refused;         /* messages refused for who sent them (s_refuse) */
    zsock_t *pipe;            /* actor pipe, NULL when run as a program */
    zsock_t *router;
    zsock_t *monitor;         /* the router's connect/disconnect events */
    int connections;          /* peers connected to the router right now */
    uint32_t hb_ms;
    int64_t lease_ms;

    /* The study being run: a job. Between studies (a broker serving the
     * queue, idle) have_job is false, every field below is empty and the
     * book NULL, which lease.h takes as an empty one. */
    bool have_job;
    study_t study;
    area_t *area;
    event_t *events;
    uint32_t n_events;
    uint8_t *blob;
    size_t blob_len;
    uint8_t hash[32];
    char hash_hex[65];

    lease_t *book;
    stopper_t *stopper;       /* adaptive stopping; NULL when the study has none */
    uint64_t planned_episodes;

    peer_t **peers;
    size_t n_peers, cap_peers;
    size_t rr;                /* round-robin start for dispatch */
    peer_t *sinks[LEASE_MAX_SINKS]; /* registered collectors by slot */
    peer_t *finalizer;        /* the collector Finalize went to, if any */
    bool started;             /* min_workers reached once: dispatch freely */
    bool peers_in_doubt;      /* a peer may be between reconnects when the study
                                 ends: this broker resumed a study (its peers
                                 from before the restart come back with
                                 back-off), or more peers were lost than fit
                                 in lost[] */
    /* Peers lost to missed heartbeats that have not said Hello again (by
     * name): while one is missing at the end it may be in its back-off. */
    char lost[16][64];
    size_t n_lost;

    /* Recent "say hello first" answers, so that a burst of queued messages
     * from a peer that predates this broker gets one answer, not hundreds. */
    struct {
        char key[64];
        int64_t at_ms;
    } told[16];
    size_t told_next;

    int64_t next_hb_ms;
    uint64_t hb_seq;
    int64_t started_ms, last_progress_ms;

    /* Serving the queue (no study file): the session that holds the queue
     * lock, and when to look for the next study. */
    bool serving;
    PGconn *queue;
    bool queue_locked;        /* this session holds the queue lock */
    char name[64];            /* host:pid, recorded with each study it takes */
    char queue_id[128];       /* the queue row of the study being run */
    char job_err[512];        /* why the study being run failed, for the queue */
    int64_t next_queue_ms, next_tick_ms;
    bool queue_lost;          /* another broker took the queue over */

    /* Running totals, for resil status and the metrics (--metrics). */
    struct {
        uint64_t leased, reissued, expired, acked_units, acked_episodes, db_errors;
        uint64_t studies_done, studies_failed;
        int64_t queue_depth;  /* studies waiting, as last read (-1 unknown) */
    } n;
    prom_t *metrics;
    int64_t started_mono_ms;  /* when this broker started */
} broker_t;

static void s_send_status (broker_t *self, zframe_t *rid, int64_t now);
static void s_on_submit (broker_t *self, zframe_t *rid, const Resil__Submit *sub);

/* ---- Peers ----------------------------------------------------------- */

static peer_t *s_peer_find (broker_t *self, const char *key)
{
    for (size_t i = 0; i < self->n_peers; i++)
        if (strcmp (self->peers[i]->key, key) == 0)
            return self->peers[i];
    return NULL;
}

static peer_t *s_peer_add (broker_t *self, zframe_t *rid, const char *key)
{
    if (VEC_RESERVE (self->peers, self->cap_peers, self->n_peers + 1) != 0)
        return NULL;
    peer_t *peer = calloc (1, sizeof *peer);
    if (!peer)
        return NULL;
    peer->rid = zframe_dup (rid);
    peer->sink = -1;
    snprintf (peer->key, sizeof peer->key, "%s", key);
    snprintf (peer->name, sizeof peer->name, "%s", key);
    self->peers[self->n_peers++] = peer;
    return peer;
}

/* Gives up a collector's slot: the units whose results were to go to it
 * go back on the queue for the other collectors (what it had stored is
 * acknowledged or will be stored again as a no-op), and a Finalize it was
 * sent goes to another. Returns the units requeued. */
static size_t s_sink_release (broker_t *self, peer_t *peer)
{
    if (peer->sink < 0)
        return 0;
    size_t n = lease_requeue_sink (self->book, peer->sink);
    self->sinks[peer->sink] = NULL;
    peer->sink = -1;
    if (self->finalizer == peer)
        self->finalizer = NULL;
    return n;
}

/* Forgets a peer: its units go back on the queue at once (a dead worker's
 * leases need not run out, nor a dead collector's), and a lost collector
 * must say Hello again. */
static void s_peer_remove (broker_t *self, peer_t *peer, const char *why)
{
    /* A drained worker's finished units are at their collectors: only what
     * it still holds goes back (the leases cover the rest). */
    size_t requeued = 0;
    if (peer->draining)
        for (uint32_t i = 0; i < peer->n_held; i++)
            requeued += lease_requeue (self->book, peer->held[i]);
    else
        requeued = lease_requeue_holder (self->book, peer->key);
    requeued += s_sink_release (self, peer);
    log_info ("peer removed", "peer=%s role=%d reason=\"%s\" units_requeued=%zu",
              peer->name, peer->role, why, requeued);
    for (size_t i = 0; i < self->n_peers; i++)
        if (self->peers[i] == peer) {
            self->peers[i] = self->peers[--self->n_peers];
            break;
        }
    zframe_destroy (&peer->rid);
    free (peer);
}

static int s_send_env (broker_t *self, peer_t *peer, const Resil__Envelope *env)
{
    if (wire_send_to (self->router, peer->rid, env) != 0) {
        log_warn ("send failed", "peer=%s body=%s reason=\"%s\"", peer->name,
                  wire_body_name (env), zmq_strerror (zmq_errno ()));
        return -1;
    }
    return 0;
}

static void s_send_error_to (broker_t *self, zframe_t *rid, uint32_t code,
                           uint64_t unit_id, const char *reason)
{
    Resil__Error e = RESIL__ERROR__INIT;
    e.code = code;
    e.reason = wire_str (reason);
    e.unit_id = unit_id;
    Resil__Envelope env = RESIL__ENVELOPE__INIT;
    env.body_case = RESIL__ENVELOPE__BODY_ERROR;
    env.error = &e;
    wire_send_to (self->router, rid, &env);
}

/* Welcome names the study being run, or none (study_id "", no blob) when
 * the broker is between studies: the peer stays connected and waits. */
static void s_send_welcome (broker_t *self, peer_t *peer)
{
    Resil__Welcome w = RESIL__WELCOME__INIT;
    w.study_id = self->have_job ? self->study.id : wire_str ("");
    if (self->have_job) {
        w.blob_hash.data = self->hash;
        w.blob_hash.len = sizeof self->hash;
        w.blob_size = self->blob_len;
    }
    w.heartbeat_ms = self->hb_ms;
    if (peer->role == RESIL__ROLE__ROLE_COLLECTOR) {
        w.lease_secret.data = self->lease_secret;
        w.lease_secret.len = sizeof self->lease_secret;
    }
    Resil__Envelope env = RESIL__ENVELOPE__INIT;
    env.body_case = RESIL__ENVELOPE__BODY_WELCOME;
    env.welcome = &w;
    if (s_send_env (self, peer, &env) == 0)
        peer->welcomed = true;
}

/* ---- Planning -------------------------------------------------------- */

/* Reasons from libpq and the spec parser may hold double quotes, which
 * would end the quoted reason="..." value of a log line early. */
static void s_unquote (char *s)
{
    for (; *s; s++)
        if (*s == '"')
            *s = '\'';
        else if (*s == '\n')
            *s = ' ';
}

/* Connects to the database, logging where it tried to go when it cannot:
 * a wrong host or socket folder is the commonest cause, and libpq's
 * message alone does not always say. */
static PGconn *s_db_connect (const char *conninfo)
{
    char err[1024] = "";
    PGconn *conn = db_connect (conninfo, err, sizeof err);
    if (conn)
        return conn;
    const char *host = NULL;
    PQconninfoOption *opts = conninfo && *conninfo ? PQconninfoParse (conninfo, NULL) : NULL;
    for (PQconninfoOption *o = opts; o && o->keyword; o++)
        if (strcmp (o->keyword, "host") == 0 && o->val && *o->val)
            host = o->val;
    if (!host)
        host = getenv ("PGHOST");
    s_unquote (err);
    log_error ("database unreachable", "host=\"%s\" reason=\"%s\"",
               host ? host : "(libpq default socket)", err);
    PQconninfoFree (opts);
    return NULL;
}

/* Planning as the stored episodes stream in: each run of stored episodes
 * skips the units wholly inside it. */
typedef struct {
    broker_t *self;
    uint64_t stored;          /* stored episodes within the study's shape */
} plan_t;

static int s_plan_run (void *arg, uint32_t event, uint32_t config, uint32_t first,
                       uint32_t last, char *err, size_t err_len)
{
    (void) err;
    (void) err_len;
    plan_t *p = arg;
    const study_t *s = &p->self->study;
    /* Rows outside the study's current shape are not episodes it can
     * plan. */
    if (event >= p->self->n_events || config >= s->n_configs || first >= s->episodes)
        return 0;
    if (last >= s->episodes)
        last = s->episodes - 1;
    p->stored += (uint64_t) (last - first) + 1;
    lease_skip_stored (p->self->book, event, config, first, last);
    return 0;
}

/* Stores the study and plans its units: the book holds every unit of the
 * study arithmetically, and the episodes already stored - read as runs,
 * never one row per episode - skip the units they cover wholly, so a
 * restarted broker issues exactly the units with a missing episode.
 * Memory is a bit per unit whatever the study's size (docs/broker.md).
 * Returns 0 or the exit code. */
static int s_store_and_plan (broker_t *self, PGconn *conn)
{
    const study_t *s = &self->study;
    char err[1024] = "";
    if (db_migrate (conn, err, sizeof err) != 0
        || db_store_study (conn, s, self->area, self->events, self->n_events,
                           err, sizeof err) != 0) {
        s_unquote (err);
        log_error ("database error", "reason=\"%s\"", err);
        snprintf (self->job_err, sizeof self->job_err, "database error: %s", err);
        return 2;
    }
    int64_t t0 = zclock_usecs ();
    self->book = lease_new (self->lease_ms, self->n_events, s->n_configs, s->episodes,
                            s->unit_episodes);
    if (!self->book) {
        log_error ("cannot plan the study", "what=\"unit book\" events=%u configs=%u "
                   "episodes=%u", self->n_events, s->n_configs, s->episodes);
        return 3;
    }
    plan_t plan = {self, 0};
    if (db_stored_episode_runs (conn, s->id, s_plan_run, &plan, err, sizeof err) != 0) {
        s_unquote (err);
        log_error ("database error", "reason=\"%s\"", err);
        return 2;
    }
    if (s->stopping.on) {
        /* Its own connection: the planning one closes after planning. */
        PGconn *sc = s_db_connect (self->args->db_conninfo);
        if (!sc)
            return 2;
        self->stopper = stopper_new (s, self->n_events, self->book, sc, err, sizeof err);
        if (!self->stopper) {
            s_unquote (err);
            log_error ("database error", "reason=\"%s\"", err);
            return 2;
        }
        log_info ("adaptive stopping planned",
                  "min=%u max=%u rel_half_width=%g cells_stopped=%u",
                  s->stopping.min, s->stopping.max, s->stopping.rel_half_width,
                  stopper_stopped (self->stopper));
    }
    self->planned_episodes = lease_total_episodes (self->book);
    if (plan.stored > 0)
        self->peers_in_doubt = true;
    log_info ("study planned",
              "study=%s events=%u configs=%u episodes=%u units=%zu "
              "episodes_stored=%" PRIu64 " episodes_to_run=%" PRIu64 " plan_ms=%.1f",
              s->id, self->n_events, s->n_configs, s->episodes,
              lease_total (self->book), plan.stored, self->planned_episodes,
              (double) (zclock_usecs () - t0) / 1000.0);
    return 0;
}

/* Loads (from json, else from the study file), compiles and stores the
 * study and plans the units the database does not hold yet. Returns 0, or
 * the exit code (1 input, 2 database, 3 internal) after logging the
 * reason; the caller then clears the job (s_job_clear). */
static int s_broker_prepare (broker_t *self, const char *json)
{
    const broker_args_t *args = self->args;
    char err[1024] = "";
    int parsed = json ? spec_parse_string (json, &self->study, err, sizeof err)
                      : spec_load_file (args->study_path, &self->study, err, sizeof err);
    if (parsed != 0) {
        s_unquote (err);
        snprintf (self->job_err, sizeof self->job_err, "bad study spec: %s", err);
        log_error ("bad study spec", "reason=\"%s\"", err);
        return 1;
    }
    if (self->study.unit_episodes == 0)
        self->study.unit_episodes = 50;
    PGconn *conn = s_db_connect (args->db_conninfo);
    if (!conn)
        return 2;
    /* Compiled once connected, because an imported area and its events are
     * read from the database; a study that does not compile is still bad
     * input (exit 1) refused before anything is written. */
    if (study_compile (&self->study, conn, &self->area, &self->events, &self->n_events,
                       err, sizeof err) != 0) {
        s_unquote (err);
        log_error ("cannot compile the study", "study=%s reason=\"%s\"",
                   self->study.id, err);
        snprintf (self->job_err, sizeof self->job_err, "cannot compile the study: %s", err);
        PQfinish (conn);
        return 1;
    }
    int rc = s_store_and_plan (self, conn);
    PQfinish (conn);
    if (rc != 0)
        return rc;
    if (wire_study_pack (&self->study, self->area, self->events, self->n_events, &self->blob,
                         &self->blob_len, self->hash, err, sizeof err) != 0) {
        log_error ("cannot pack the study blob", "reason=\"%s\"", err);
        return 3;
    }
    wire_hex (self->hash, sizeof self->hash, self->hash_hex);
    log_info ("study blob ready", "bytes=%zu sha256=%s", self->blob_len, self->hash_hex);
    self->have_job = true;
    return 0;
}

/* Frees the study being run, if any, and everything planned for it. */
static void s_job_clear (broker_t *self)
{
    stopper_destroy (&self->stopper);
    lease_destroy (&self->book);
    free (self->blob);
    self->blob = NULL;
    self->blob_len = 0;
    study_compiled_free (&self->area, &self->events, &self->n_events);
    study_clear (&self->study);
    memset (self->hash, 0, sizeof self->hash);
    self->hash_hex[0] = '\0';
    self->planned_episodes = 0;
    self->finalizer = NULL;
    self->started = false;
    self->have_job = false;
}

/* ---- Messages -------------------------------------------------------- */

/* Registers a collector in a free slot; a collector already registered
 * (a second Hello on its socket: a new session) keeps its slot, but the
 * units of its old session go back on the queue. */
/* Drops a message its sender may not send (the wrong role, a unit it does
 * not hold): counted, and logged as log_sampled says. */
static void s_refuse (broker_t *self, const char *who, const char *what, const char *why)
{
    uint64_t n = ++self->refused;
    if (log_sampled (n))
        log_warn ("message refused", "peer=%s body=%s reason=\"%s\" refused=%" PRIu64, who,
                  what, why, n);
}

/* Whether peer's certificate lets it say Hello as role (RESIL__ROLE__*). */
static bool s_role_allowed (const peer_t *peer, int role)
{
    if (peer->auth == TRUST_ROLE_ANY)
        return true;
    return (role == RESIL__ROLE__ROLE_WORKER && peer->auth == TRUST_ROLE_WORKER)
           || (role == RESIL__ROLE__ROLE_COLLECTOR && peer->auth == TRUST_ROLE_COLLECTOR);
}

static void s_collector_hello (broker_t *self, peer_t *peer, const Resil__Hello *h)
{
    if (!h->endpoint || !*h->endpoint || strlen (h->endpoint) >= sizeof peer->endpoint) {
        log_warn ("collector hello without a usable endpoint dropped", "peer=%s", peer->name);
        s_send_error_to (self, peer->rid, WIRE_ERR_BAD_MESSAGE, 0,
                         "a collector's hello needs the endpoint workers push to");
        return;
    }
    int slot = peer->sink;
    if (slot >= 0)
        lease_requeue_sink (self->book, slot);
    for (int i = 0; slot < 0 && i < LEASE_MAX_SINKS; i++)
        if (!self->sinks[i])
            slot = i;
    if (slot < 0) {
        log_warn ("collector refused: every slot is taken", "collector=%s slots=%d",
                  peer->name, LEASE_MAX_SINKS);
        s_send_error_to (self, peer->rid, WIRE_ERR_FULL, 0, "no room for another collector");
        return;
    }
    self->sinks[slot] = peer;
    peer->sink = slot;
    peer->credit = h->credit ? h->credit : BROKER_COLLECTOR_WINDOW;
    snprintf (peer->endpoint, sizeof peer->endpoint, "%s", h->endpoint);
    if (self->finalizer == peer)
        self->finalizer = NULL; /* its new session has not been asked */
    log_info ("collector joined", "collector=%s endpoint=%s slot=%d window=%u", peer->name,
              peer->endpoint, slot, peer->credit);
    s_send_welcome (self, peer);
}

static void s_on_hello (broker_t *self, peer_t *peer, const Resil__Hello *h)
{
    if (h->role != RESIL__ROLE__ROLE_WORKER && h->role != RESIL__ROLE__ROLE_COLLECTOR) {
        log_warn ("hello with unknown role dropped", "peer=%s role=%d", peer->key, h->role);
        return;
    }
    if (!s_role_allowed (peer, (int) h->role)) {
        char why[96];
        snprintf (why, sizeof why, "hello as a %s from a %s certificate",
                  h->role == RESIL__ROLE__ROLE_WORKER ? "worker" : "collector",
                  trust_role_name (peer->auth));
        s_refuse (self, peer->name, "hello", why);
        s_send_error_to (self, peer->rid, WIRE_ERR_DENIED, 0, why);
        return;
    }
    /* A peer lost before is back: no need to wait for it at the end. */
    for (size_t i = 0; h->name && i < self->n_lost; i++)
        if (strcmp (self->lost[i], h->name) == 0) {
            memmove (self->lost[i], self->lost[i + 1],
                     (self->n_lost - i - 1) * sizeof self->lost[0]);
            self->n_lost--;
            break;
        }
    /* A second Hello on the same socket restarts that peer's session. */
    lease_requeue_holder (self->book, peer->key);
    peer->n_held = 0;
    peer->draining = false;
    peer->joined_ms = zclock_mono ();
    peer->welcomed = false;
    if (peer->role != (int) h->role)
        s_sink_release (self, peer);
    peer->role = h->role;
    if (h->name && *h->name)
        snprintf (peer->name, sizeof peer->name, "%s", h->name);
    if (peer->role == RESIL__ROLE__ROLE_COLLECTOR) {
        s_collector_hello (self, peer, h);
        return;
    }
    peer->credit = h->credit == 0 ? 1 : h->credit;
    if (peer->credit > BROKER_MAX_CREDIT)
        peer->credit = BROKER_MAX_CREDIT;
    log_info ("worker joined", "worker=%s credit=%u", peer->name, peer->credit);
    s_send_welcome (self, peer);
}

static void s_on_blob_request (broker_t *self, peer_t *peer, const Resil__BlobRequest *r)
{
    if (peer->role != RESIL__ROLE__ROLE_WORKER || !peer->welcomed) {
        s_refuse (self, peer->name, "blob_request", "the study blob is for welcomed workers");
        return;
    }
    if (!self->have_job || r->blob_hash.len != sizeof self->hash
        || memcmp (r->blob_hash.data, self->hash, sizeof self->hash) != 0) {
        s_send_error_to (self, peer->rid, WIRE_ERR_BLOB, 0, "unknown blob hash");
        return;
    }
    if (r->offset > self->blob_len || r->size == 0 || r->size > WIRE_CHUNK_MAX) {
        char why[128];
        snprintf (why, sizeof why, "bad chunk request offset=%" PRIu64 " size=%u",
                  r->offset, r->size);
        s_send_error_to (self, peer->rid, WIRE_ERR_BLOB, 0, why);
        return;
    }
    size_t n = self->blob_len - (size_t) r->offset;
    if (n > r->size)
        n = r->size;
    Resil__BlobChunk c = RESIL__BLOB_CHUNK__INIT;
    c.blob_hash.data = self->hash;
    c.blob_hash.len = sizeof self->hash;
    c.offset = r->offset;
    c.total = self->blob_len;
    c.data.data = self->blob + r->offset;
    c.data.len = n;
    Resil__Envelope env = RESIL__ENVELOPE__INIT;
    env.body_case = RESIL__ENVELOPE__BODY_BLOB_CHUNK;
    env.blob_chunk = &c;
    s_send_env (self, peer, &env);
}

static void s_on_credit (broker_t *self, peer_t *peer, const Resil__Credit *c)
{
    /* Credit 0 is a draining worker's: it finishes what it holds and takes
     * nothing more. */
    if (c->credit == 0 && peer->role == RESIL__ROLE__ROLE_WORKER) {
        if (!peer->draining)
            log_info ("worker draining", "worker=%s units_held=%u", peer->name, peer->n_held);
        peer->draining = true;
        peer->credit = 0;
        /* The answer tells it every unit sent its way is already ahead of
         * this one on its socket: once idle it may leave. */
        Resil__Credit ack = RESIL__CREDIT__INIT;
        Resil__Envelope env = RESIL__ENVELOPE__INIT;
        env.body_case = RESIL__ENVELOPE__BODY_CREDIT;
        env.credit = &ack;
        s_send_env (self, peer, &env);
        return;
    }
    /* Only a unit this worker holds returns credit: a Credit for a unit from
     * an earlier session (before a reconnect or a broker restart) must not
     * let the worker be given more than its pipeline depth. */
    for (uint32_t i = 0; i < peer->n_held; i++)
        if (peer->held[i] == c->unit_id) {
            peer->held[i] = peer->held[--peer->n_held];
            const lease_unit_t *u = lease_get (self->book, c->unit_id);
            peer->units_done++;
            peer->episodes_done += u ? u->episode_count : 0;
            return;
        }
    log_debug ("credit for a unit not held ignored", "worker=%s unit=%" PRIu64,
               peer->name, c->unit_id);
}

static void s_on_ack (broker_t *self, peer_t *peer, const Resil__Ack *a)
{
    /* An Ack is a fact about the database, so only a collector may state
     * it: one that said Hello to this broker and holds a slot. */
    if (!peer || peer->role != RESIL__ROLE__ROLE_COLLECTOR || peer->sink < 0) {
        s_refuse (self, peer ? peer->name : "unknown", "ack",
                  "an ack from a peer that is not a registered collector");
        return;
    }
    if (!self->have_job || !a->study_id || strcmp (a->study_id, self->study.id) != 0) {
        log_warn ("ack for another study ignored", "from=%s study=%s unit=%" PRIu64,
                  peer ? peer->name : "unknown", a->study_id ? a->study_id : "",
                  a->unit_id);
        return;
    }
    int r = lease_ack (self->book, a->unit_id);
    if (r == 1) {
        const lease_unit_t *u = lease_get (self->book, a->unit_id);
        self->n.acked_units++;
        self->n.acked_episodes += u ? u->episode_count : 0;
        if (self->stopper && u) {
            lease_unit_t done = *u;
            char err[1024] = "";
            if (stopper_on_done (self->stopper, &done, err, sizeof err) != 0) {
                s_unquote (err);
                log_error ("adaptive stopping", "reason=\"%s\"", err);
            }
            self->planned_episodes = lease_total_episodes (self->book);
        }
    }
    if (r == 0)
        log_info ("duplicate ack ignored", "unit=%" PRIu64, a->unit_id);
    else if (r < 0)
        log_info ("ack for an unknown unit ignored", "unit=%" PRIu64, a->unit_id);
}

/* Asks an unknown peer to say Hello, at most once per heartbeat interval. */
static void s_tell_unknown (broker_t *self, zframe_t *rid, const char *key, int64_t now)
{
    size_t n = sizeof self->told / sizeof self->told[0];
    for (size_t i = 0; i < n; i++)
        if (strcmp (self->told[i].key, key) == 0 && now - self->told[i].at_ms < self->hb_ms)
            return;
    snprintf (self->told[self->told_next].key, sizeof self->told[0].key, "%s", key);
    self->told[self->told_next].at_ms = now;
    self->told_next = (self->told_next + 1) % n;
    s_send_error_to (self, rid, WIRE_ERR_UNKNOWN_PEER, 0, "say hello first");
}

/* Returns 0, or 3 when a unit failed too often to go on. */
static int s_on_error (broker_t *self, peer_t *peer, const Resil__Error *e)
{
    if (e->unit_id != 0) {
        /* Only the worker a unit is leased to may say it failed. */
        const lease_unit_t *u = lease_get (self->book, e->unit_id);
        if (!u || u->state != LEASE_ISSUED || strcmp (u->holder, peer->key) != 0) {
            s_refuse (self, peer->name, "error", "an error about a unit the peer does not hold");
            return 0;
        }
    }
    log_warn ("peer reported an error", "peer=%s code=%u unit=%" PRIu64 " reason=\"%s\"",
              peer->name, e->code, e->unit_id, e->reason ? e->reason : "");
    if (e->unit_id == 0)
        return 0;
    int n = lease_fail (self->book, e->unit_id);
    if (n >= BROKER_MAX_UNIT_ERRORS) {
        log_error ("unit failed too many times; stopping the study",
                   "unit=%" PRIu64 " errors=%d reason=\"%s\"", e->unit_id, n,
                   e->reason ? e->reason : "");
        snprintf (self->job_err, sizeof self->job_err, "unit %" PRIu64 " failed %d times: %s",
                  e->unit_id, n, e->reason ? e->reason : "");
        return 3;
    }
    return 0;
}

/* Receives and handles one message. Returns -1 to go on, or an exit code
 * when the study is over (0 done, 2 finalize failed, 3 internal). */
static int s_broker_recv (broker_t *self, int64_t now)
{
    zmsg_t *msg = zmsg_recv (self->router);
    if (!msg)
        return -1;
    if (zmsg_size (msg) != 2) {
        log_warn ("message with a bad frame count dropped", "frames=%zu", zmsg_size (msg));
        zmsg_destroy (&msg);
        return -1;
    }
    zframe_t *rid = zmsg_pop (msg);
    zframe_t *body = zmsg_pop (msg);
    zmsg_destroy (&msg);
    char *key = zframe_strhex (rid);
    char err[256];
    char pubkey[TRUST_KEY_TXT + 1];
    trust_role_t auth = trust_peer (self->trust, body, pubkey);
    Resil__Envelope *env = wire_unpack (body, err, sizeof err);
    zframe_destroy (&body);
    int rc = -1;
    if (!env) {
        log_warn ("message refused", "peer=%s reason=\"%s\"", key, err);
        s_send_error_to (self, rid, WIRE_ERR_BAD_MESSAGE, 0, err);
        goto out;
    }
    /* A status request needs no Hello: it is answered at once, to an
     * operator certificate (anyone, unsecured on loopback). */
    if (env->body_case == RESIL__ENVELOPE__BODY_STATUS_REQUEST
        || env->body_case == RESIL__ENVELOPE__BODY_SUBMIT) {
        if (auth != TRUST_ROLE_OPERATOR && auth != TRUST_ROLE_ANY) {
            s_refuse (self, key, wire_body_name (env), "for operator certificates only");
            s_send_error_to (self, rid, WIRE_ERR_DENIED, 0,
                             "status and submit are for operator certificates");
        }
        else if (env->body_case == RESIL__ENVELOPE__BODY_STATUS_REQUEST)
            s_send_status (self, rid, now);
        else
            s_on_submit (self, rid, env->submit);
        goto out;
    }
    peer_t *peer = s_peer_find (self, key);
    if (!peer && env->body_case == RESIL__ENVELOPE__BODY_HELLO) {
        peer = s_peer_add (self, rid, key);
        if (peer) {
            peer->auth = auth;
            memcpy (peer->pubkey, pubkey, sizeof pubkey);
        }
    }
    if (!peer) {
        if (env->body_case != RESIL__ENVELOPE__BODY_BYE) {
            log_debug ("message from an unknown peer", "peer=%s body=%s", key,
                       wire_body_name (env));
            s_tell_unknown (self, rid, key, now);
        }
        goto out;
    }
    peer->expiry_ms = now + (int64_t) WIRE_LIVENESS * self->hb_ms;
    peer->heard_ms = now;
    switch (env->body_case) {
    case RESIL__ENVELOPE__BODY_HELLO:
        s_on_hello (self, peer, env->hello);
        break;
    case RESIL__ENVELOPE__BODY_BLOB_REQUEST:
        s_on_blob_request (self, peer, env->blob_request);
        break;
    case RESIL__ENVELOPE__BODY_CREDIT:
        s_on_credit (self, peer, env->credit);
        break;
    case RESIL__ENVELOPE__BODY_ACK:
        s_on_ack (self, peer, env->ack);
        break;
    case RESIL__ENVELOPE__BODY_HEARTBEAT:
        if (peer->role == RESIL__ROLE__ROLE_COLLECTOR) {
            peer->backlog = env->heartbeat->backlog;
            peer->commit_ms = env->heartbeat->commit_ms;
            peer->units_stored = env->heartbeat->units_stored;
        }
        break;
    case RESIL__ENVELOPE__BODY_ERROR:
        if (s_on_error (self, peer, env->error) != 0)
            rc = 3;
        break;
    case RESIL__ENVELOPE__BODY_FINALIZED: {
        const Resil__Finalized *f = env->finalized;
        if (peer != self->finalizer) {
            log_warn ("unexpected finalized ignored", "peer=%s", peer->name);
            break;
        }
        if (f->ok) {
            log_info ("study summarised", "study=%s", self->study.id);
            rc = 0;
        }
        else {
            log_error ("collector could not summarise the study", "study=%s reason=\"%s\"",
                       self->study.id, f->reason ? f->reason : "");
            snprintf (self->job_err, sizeof self->job_err, "summaries failed: %s",
                      f->reason ? f->reason : "");
            rc = 2;
        }
        break;
    }
    case RESIL__ENVELOPE__BODY_BYE:
        s_peer_remove (self, peer, "said bye");
        break;
    default:
        log_warn ("unexpected message dropped", "peer=%s body=%s", peer->name,
                  wire_body_name (env));
        s_send_error_to (self, rid, WIRE_ERR_BAD_MESSAGE, 0, "unexpected message");
        break;
    }
out:
    wire_free (env);
    zstr_free (&key);
    zframe_destroy (&rid);
    return rc;
}

/* ---- Timers and dispatch --------------------------------------------- */

static void s_send_heartbeats (broker_t *self)
{
    Resil__Heartbeat hb = RESIL__HEARTBEAT__INIT;
    hb.seq = ++self->hb_seq;
    Resil__Envelope env = RESIL__ENVELOPE__INIT;
    env.body_case = RESIL__ENVELOPE__BODY_HEARTBEAT;
    env.heartbeat = &hb;
    for (size_t i = 0; i < self->n_peers; i++)
        wire_send_to (self->router, self->peers[i]->rid, &env);
}

static void s_reap_dead (broker_t *self, int64_t now)
{
    for (size_t i = 0; i < self->n_peers;) {
        peer_t *p = self->peers[i];
        if (p->expiry_ms <= now) {
            if (self->n_lost < sizeof self->lost / sizeof self->lost[0])
                snprintf (self->lost[self->n_lost++], sizeof self->lost[0], "%s", p->name);
            else
                self->peers_in_doubt = true;
            s_peer_remove (self, p, "missed heartbeats"); /* swaps in the last */
        }
        else
            i++;
    }
}

/* The collector the next unit's results go to: of those with room in
 * their window, the one using the smallest share of it (lowest slot on a
 * tie). -1 when none has room, or none is registered. */
static int s_pick_sink (const broker_t *self)
{
    int best = -1;
    size_t best_out = 0;
    uint32_t best_win = 1;
    for (int i = 0; i < LEASE_MAX_SINKS; i++) {
        const peer_t *c = self->sinks[i];
        if (!c)
            continue;
        size_t out = lease_sink_issued (self->book, i);
        if (out >= c->credit)
            continue;
        /* out / credit < best_out / best_win, without division */
        if (best < 0 || (uint64_t) out * best_win < (uint64_t) best_out * c->credit) {
            best = i;
            best_out = out;
            best_win = c->credit;
        }
    }
    return best;
}

/* Gives queued units to workers with free credit, one unit per worker per
 * round so that every worker gets work early, each to the collector
 * s_pick_sink names. */
static void s_dispatch (broker_t *self, int64_t now)
{
    if (!self->have_job)
        return;
    if (!self->started) {
        size_t welcomed = 0;
        for (size_t i = 0; i < self->n_peers; i++)
            welcomed += self->peers[i]->role == RESIL__ROLE__ROLE_WORKER && self->peers[i]->welcomed;
        if (welcomed < self->args->min_workers)
            return;
        self->started = true;
    }
    bool any = true;
    while (any && lease_queued (self->book) > 0) {
        any = false;
        for (size_t k = 0; k < self->n_peers; k++) {
            peer_t *p = self->peers[(self->rr + k) % self->n_peers];
            if (p->role != RESIL__ROLE__ROLE_WORKER || !p->welcomed
                || p->n_held >= p->credit)
                continue;
            int sink = s_pick_sink (self);
            if (sink < 0)
                return;
            const lease_unit_t *u = lease_next (self->book, p->key, sink, now);
            if (!u)
                return;
            Resil__WorkUnit w = RESIL__WORK_UNIT__INIT;
            w.unit_id = u->id;
            w.study_id = self->study.id;
            w.blob_hash.data = self->hash;
            w.blob_hash.len = sizeof self->hash;
            w.event = u->event;
            w.config = u->config;
            w.episode_start = u->episode_start;
            w.episode_count = u->episode_count;
            w.attempt = u->attempt;
            w.collector = self->sinks[sink]->endpoint;
            w.collector_key = self->sinks[sink]->pubkey;
            uint8_t token[TRUST_TOKEN_LEN];
            trust_lease_t l = {self->study.id, u->id, u->event, u->config,
                               u->episode_start, u->episode_count, p->pubkey};
            if (trust_token (self->lease_secret, &l, token) != 0) {
                log_error ("cannot compute a lease token", "unit=%" PRIu64, u->id);
                return;
            }
            w.token.data = token;
            w.token.len = sizeof token;
            Resil__Envelope env = RESIL__ENVELOPE__INIT;
            env.body_case = RESIL__ENVELOPE__BODY_WORK;
            env.work = &w;
            p->held[p->n_held++] = u->id;
            self->n.leased++;
            self->n.reissued += u->attempt > 1;
            if (u->attempt > 1)
                log_info ("unit reissued", "unit=%" PRIu64 " attempt=%u worker=%s",
                          u->id, u->attempt, p->name);
            if (s_send_env (self, p, &env) != 0) {
                /* The peer is gone (ROUTER_MANDATORY): requeue at once. */
                s_peer_remove (self, p, "unreachable");
                any = true;
                break;
            }
            any = true;
        }
        if (self->n_peers > 0)
            self->rr = (self->rr + 1) % self->n_peers;
    }
}

static size_t s_live (const broker_t *self, int role)
{
    size_t n = 0;
    for (size_t i = 0; i < self->n_peers; i++)
        n += self->peers[i]->role == role;
    return n;
}

static void s_progress (broker_t *self, int64_t now, bool force)
{
    if (!self->have_job || self->args->quiet
        || (!force && now - self->last_progress_ms < BROKER_PROGRESS_MS))
        return;
    self->last_progress_ms = now;
    double secs = (double) (now - self->started_ms) / 1000.0;
    uint64_t eps = lease_done_episodes (self->book);
    double rate = secs > 0 ? (double) eps / secs : 0;
    uint64_t left = self->planned_episodes - eps;
    char eta[32];
    if (left == 0)
        snprintf (eta, sizeof eta, "0");
    else if (rate > 0)
        snprintf (eta, sizeof eta, "%.0f", (double) left / rate);
    else
        snprintf (eta, sizeof eta, "unknown");
    log_info ("progress",
              "units_done=%zu units_total=%zu episodes_done=%" PRIu64
              " episodes_per_s=%.1f eta_s=%s live_workers=%zu live_collectors=%zu",
              lease_done (self->book), lease_total (self->book), eps, rate, eta,
              s_live (self, RESIL__ROLE__ROLE_WORKER), s_live (self, RESIL__ROLE__ROLE_COLLECTOR));
}

/* ---- Main loop -------------------------------------------------------- */

static void s_broker_free (broker_t *self)
{
    while (self->n_peers > 0) {
        peer_t *p = self->peers[--self->n_peers];
        zframe_destroy (&p->rid);
        free (p);
    }
    free (self->peers);
    if (self->monitor)
        zmq_socket_monitor (zsock_resolve (self->router), NULL, 0);
    zsock_destroy (&self->monitor);
    zsock_destroy (&self->router);
    trust_destroy (&self->trust); /* its authenticator outlived the socket */
    s_job_clear (self);
    if (self->queue)
        PQfinish (self->queue);
    self->queue = NULL;
    prom_destroy (&self->metrics);
}

/* ---- Connections and the way out ------------------------------------- */

/* Watches the router's connections (libzmq's socket monitor, read in this
 * thread): the way out waits for the peers to hang up, and only while one
 * is still connected. Returns 0 or -1. */
static int s_monitor_start (broker_t *self)
{
    char ep[64];
    snprintf (ep, sizeof ep, "inproc://resil-broker-monitor-%p", (void *) self);
    if (zmq_socket_monitor (zsock_resolve (self->router), ep,
                            ZMQ_EVENT_ACCEPTED | ZMQ_EVENT_DISCONNECTED) != 0)
        return -1;
    self->monitor = zsock_new (ZMQ_PAIR);
    if (!self->monitor || zsock_connect (self->monitor, "%s", ep) != 0)
        return -1;
    return 0;
}

/* Reads the monitor's waiting events and counts connections in and out.
 * Called on every turn, not only when the poller names the monitor: the
 * poller names the first ready socket, and a busy router would otherwise
 * keep the monitor's queue growing. */
static void s_on_monitor (broker_t *self)
{
    while (zsock_events (self->monitor) & ZMQ_POLLIN) {
        zmsg_t *msg = zmsg_recv (self->monitor);
        if (!msg)
            break; /* interrupted */
        zframe_t *f = zmsg_first (msg);
        if (f && zframe_size (f) >= sizeof (uint16_t)) {
            uint16_t event;
            memcpy (&event, zframe_data (f), sizeof event);
            if (event == ZMQ_EVENT_ACCEPTED)
                self->connections++;
            else if (event == ZMQ_EVENT_DISCONNECTED && self->connections > 0)
                self->connections--;
        }
        zmsg_destroy (&msg);
    }
}

/* Answers a message that arrives after the study ended with Bye, if it
 * comes from a peer this broker has not released yet: one still connected
 * from before a broker restart that never said Hello here. */
static void s_answer_bye (broker_t *self, const Resil__Envelope *bye)
{
    zmsg_t *msg = zmsg_recv (self->router);
    zframe_t *rid = msg ? zmsg_pop (msg) : NULL;
    zframe_t *body = msg ? zmsg_pop (msg) : NULL;
    Resil__Envelope *in = body ? wire_unpack (body, NULL, 0) : NULL;
    if (rid && in && in->body_case != RESIL__ENVELOPE__BODY_BYE) {
        char *key = zframe_strhex (rid);
        if (!s_peer_find (self, key) && s_peer_add (self, rid, key)
            && wire_send_to (self->router, rid, bye) != 0)
            log_debug ("bye not delivered; the peer has gone", "peer=%s", key);
        zstr_free (&key);
    }
    wire_free (in);
    zframe_destroy (&body);
    zframe_destroy (&rid);
    zmsg_destroy (&msg);
}

/* The study is over: says Bye to every peer, then waits until every
 * connection to the router has closed, at most 2 x liveness heartbeats.
 * Workers and the collector leave at once on Bye, so in a clean run this
 * takes a few milliseconds; a peer that has gone has no connection and is
 * not waited for, and a Bye to it failing (ROUTER_MANDATORY) is expected,
 * not a warning. While waiting, a connected peer this broker does not know
 * (still connected from before a broker restart, it has not said Hello
 * here) is answered with Bye at its next message, which comes within a
 * heartbeat. A peer still connected when the wait ends (frozen, or
 * ignoring Bye) is left to notice by liveness that the broker is gone. */
static void s_release_peers (broker_t *self, zpoller_t *poller, const char *why)
{
    Resil__Bye b = RESIL__BYE__INIT;
    b.reason = wire_str (why);
    Resil__Envelope env = RESIL__ENVELOPE__INIT;
    env.body_case = RESIL__ENVELOPE__BODY_BYE;
    env.bye = &b;
    for (size_t i = 0; i < self->n_peers; i++)
        if (wire_send_to (self->router, self->peers[i]->rid, &env) != 0)
            log_debug ("bye not delivered; the peer has gone", "peer=%s",
                       self->peers[i]->name);
    int64_t window = 2 * (int64_t) WIRE_LIVENESS * self->hb_ms;
    if (window < 1000)
        window = 1000;
    /* A peer that may be between reconnects comes back within its longest
     * back-off: then the broker waits that long whether or not anyone is
     * connected, so that it is answered with Bye instead of retrying into
     * the void. A clean study has no such peer and ends at once. */
    bool doubt = self->peers_in_doubt || self->n_lost > 0;
    if (doubt)
        window += WIRE_RECONNECT_MAX_MS;
    int64_t start = zclock_mono (), end = start + window;
    while (self->connections > 0 || (doubt && zclock_mono () < end)) {
        int64_t left = end - zclock_mono ();
        if (left <= 0 || zsys_interrupted) {
            log_info ("peers still connected at exit are left to their liveness",
                      "connections=%d", self->connections);
            break;
        }
        void *which = zpoller_wait (poller, (int) left);
        if (zpoller_terminated (poller))
            break;
        if (which == self->pipe && self->pipe) {
            char *cmd = zstr_recv (self->pipe);
            bool term = !cmd || streq (cmd, "$TERM");
            zstr_free (&cmd);
            if (term)
                break;
        }
        else if (which == self->router)
            s_answer_bye (self, &env);
        s_on_monitor (self);
    }
    log_debug ("peers released", "ms=%lld connections=%d",
               (long long) (zclock_mono () - start), self->connections);
}

/* Sends Finalize, once every unit is acknowledged, to one collector: the
 * one in the lowest slot (the summaries are computed from the database, so
 * any collector gives the same). If that collector is lost before it
 * answers, the next call sends Finalize to another. */
static void s_finalize_if_done (broker_t *self, int64_t now)
{
    if (!self->have_job || lease_done (self->book) != lease_total (self->book)
        || self->finalizer)
        return;
    peer_t *c = NULL;
    for (int i = 0; !c && i < LEASE_MAX_SINKS; i++)
        c = self->sinks[i];
    if (!c)
        return;
    Resil__Finalize f = RESIL__FINALIZE__INIT;
    f.study_id = self->study.id;
    Resil__Envelope env = RESIL__ENVELOPE__INIT;
    env.body_case = RESIL__ENVELOPE__BODY_FINALIZE;
    env.finalize = &f;
    if (s_send_env (self, c, &env) == 0) {
        self->finalizer = c;
        s_progress (self, now, true);
        log_info ("every unit stored; finalizing", "study=%s", self->study.id);
    }
}


/* ---- Serving the queue ------------------------------------------------ */

static bool s_queue_ready (broker_t *self);

/* A broker serving the queue starts with its schema up to date and the
 * queue lock: one broker per database's queue. Returns 0 or the exit code. */
static int s_queue_open (broker_t *self)
{
    if (!s_queue_ready (self))
        return self->queue_lost ? 1 : 2;
    char err[1024];
    if (db_migrate (self->queue, err, sizeof err) != 0) {
        s_unquote (err);
        log_error ("database error", "reason=\"%s\"", err);
        return 2;
    }
    return 0;
}

/* Welcomes again every peer that said Hello, for the study now being run
 * or for none: workers drop units of the study before and fetch the new
 * one's blob unless they hold it, collectors learn the new study. */
static void s_welcome_all (broker_t *self)
{
    for (size_t i = 0; i < self->n_peers; i++) {
        peer_t *p = self->peers[i];
        if (p->role != RESIL__ROLE__ROLE_WORKER && p->role != RESIL__ROLE__ROLE_COLLECTOR)
            continue;
        p->n_held = 0;
        s_send_welcome (self, p);
    }
}

/* The queue's session, reconnected when it was lost, with the queue lock
 * (taken again after a reconnect: a lock dies with its session). false
 * when the database cannot be reached now (the next look tries again), or
 * when another broker took the queue meanwhile (queue_lost: this one
 * stops). */
static bool s_queue_ready (broker_t *self)
{
    if (self->queue && PQstatus (self->queue) != CONNECTION_OK) {
        PQreset (self->queue);
        self->queue_locked = false;
    }
    if (!self->queue)
        self->queue = s_db_connect (self->args->db_conninfo);
    if (!self->queue || PQstatus (self->queue) != CONNECTION_OK)
        return false;
    if (self->queue_locked)
        return true;
    char err[1024];
    int got = db_queue_lock (self->queue, err, sizeof err);
    if (got == 1) {
        self->queue_locked = true;
        log_info ("serving the queue", "broker=%s", self->name);
        return true;
    }
    if (got == 0) {
        log_error ("another broker serves this database's queue; stopping", NULL);
        self->queue_lost = true;
    }
    else {
        s_unquote (err);
        log_warn ("cannot take the queue lock", "reason=\"%s\"", err);
    }
    return false;
}

/* The study's episodes in all, and those stored (before this broker took
 * it, and since). */
static void s_job_counts (const broker_t *self, uint64_t *done, uint64_t *total)
{
    *total = (uint64_t) self->n_events * self->study.n_configs * self->study.episodes;
    *done = *total - self->planned_episodes + lease_done_episodes (self->book);
}

/* Takes the next study from the queue, prepares it and welcomes every peer
 * to it. A study that cannot be prepared is marked failed with the reason. */
static void s_queue_next (broker_t *self, int64_t now)
{
    self->next_queue_ms = now + BROKER_QUEUE_POLL_MS;
    if (!s_queue_ready (self))
        return;
    char err[1024];
    char *json = db_queue_take (self->queue, self->name, self->queue_id, sizeof self->queue_id,
                                err, sizeof err);
    if (!json) {
        if (*err) {
            s_unquote (err);
            log_warn ("cannot read the queue", "reason=\"%s\"", err);
            self->n.db_errors++;
        }
        else
            self->n.queue_depth = 0;
        return;
    }
    log_info ("study taken from the queue", "study=%s", self->queue_id);
    self->job_err[0] = '\0';
    int rc = s_broker_prepare (self, json);
    free (json);
    if (rc != 0) {
        s_job_clear (self);
        if (db_queue_finish (self->queue, self->queue_id, "failed",
                             *self->job_err ? self->job_err : "could not be prepared", err,
                             sizeof err) != 0)
            log_warn ("cannot record the failed study", "study=%s", self->queue_id);
        self->next_queue_ms = now; /* the next one at once */
        return;
    }
    uint64_t done, total;
    s_job_counts (self, &done, &total);
    if (db_queue_progress (self->queue, self->queue_id, done, total, err, sizeof err) != 0)
        log_warn ("cannot record progress", "study=%s", self->queue_id);
    self->started_ms = self->last_progress_ms = now;
    self->next_tick_ms = now + BROKER_QUEUE_POLL_MS;
    s_welcome_all (self);
}

/* Ends the study being run from the queue with exit code rc (0 done, else
 * failed), records it, and welcomes every peer to nothing until the next. */
static void s_queue_end (broker_t *self, int rc, int64_t now)
{
    char err[1024];
    uint64_t done, total;
    s_job_counts (self, &done, &total);
    const char *state = rc == 0 ? "done" : "failed";
    if (!s_queue_ready (self)
        || db_queue_progress (self->queue, self->queue_id, done, total, err, sizeof err) != 0
        || db_queue_finish (self->queue, self->queue_id, state,
                            rc == 0 ? NULL : *self->job_err ? self->job_err : "stopped", err,
                            sizeof err) != 0)
        log_warn ("cannot record the study's end; the next broker looks at it again",
                  "study=%s state=%s", self->queue_id, state);
    log_info ("study ended", "study=%s state=%s episodes=%" PRIu64, self->queue_id, state, done);
    if (rc == 0)
        self->n.studies_done++;
    else
        self->n.studies_failed++;
    s_job_clear (self);
    s_welcome_all (self);
    self->next_queue_ms = now;
}

/* While a study from the queue runs: records its progress every second
 * and stops it when it was cancelled (what is stored stays). */
static void s_queue_tick (broker_t *self, int64_t now)
{
    if (now < self->next_tick_ms)
        return;
    self->next_tick_ms = now + BROKER_QUEUE_POLL_MS;
    if (!s_queue_ready (self))
        return;
    char err[1024], state[QUEUE_STATE_LEN];
    uint64_t done, total;
    s_job_counts (self, &done, &total);
    if (db_queue_progress (self->queue, self->queue_id, done, total, err, sizeof err) != 0
        || db_queue_state (self->queue, self->queue_id, state, err, sizeof err) != 0
        || db_queue_depth (self->queue, &self->n.queue_depth, err, sizeof err) != 0) {
        self->n.db_errors++;
        return;
    }
    if (strcmp (state, "cancelled") == 0) {
        log_info ("study cancelled; stopping it", "study=%s episodes=%" PRIu64, self->queue_id,
                  done);
        s_job_clear (self);
        s_welcome_all (self);
        self->next_queue_ms = now;
    }
}

/* ---- Status and metrics ----------------------------------------------- */

static double s_rate (uint64_t n, int64_t since_ms, int64_t now)
{
    double secs = (double) (now - since_ms) / 1000.0;
    return secs > 0 ? (double) n / secs : 0.0;
}

/* The broker's state as JSON for resil status (docs/broker.md "Status").
 * Caller frees; NULL when out of memory. */
static char *s_status_json (broker_t *self, int64_t now)
{
    json_t *root = json_object ();
    json_object_set_new (root, "broker", json_string (self->name));
    json_object_set_new (root, "serving_queue", json_boolean (self->serving));
    json_object_set_new (root, "uptime_s",
                         json_real ((double) (now - self->started_mono_ms) / 1000.0));
    if (self->have_job) {
        uint64_t done, total;
        s_job_counts (self, &done, &total);
        double rate = s_rate (lease_done_episodes (self->book), self->started_ms, now);
        uint64_t left = self->planned_episodes - lease_done_episodes (self->book);
        json_t *st = json_object ();
        json_object_set_new (st, "id", json_string (self->study.id));
        json_object_set_new (st, "name", json_string (self->study.name));
        json_object_set_new (st, "units_done", json_integer ((json_int_t) lease_done (self->book)));
        json_object_set_new (st, "units_total",
                             json_integer ((json_int_t) lease_total (self->book)));
        json_object_set_new (st, "episodes_done", json_integer ((json_int_t) done));
        json_object_set_new (st, "episodes_total", json_integer ((json_int_t) total));
        json_object_set_new (st, "episodes_per_s", json_real (rate));
        json_object_set_new (st, "eta_s", left == 0 ? json_real (0)
                                          : rate > 0 ? json_real ((double) left / rate)
                                                     : json_null ());
        json_object_set_new (root, "study", st);
    }
    else
        json_object_set_new (root, "study", json_null ());
    json_t *waiting = json_array ();
    queue_row_t *rows = NULL;
    size_t n = 0;
    char err[512];
    if (self->serving && s_queue_ready (self)
        && db_queue_list (self->queue, 1, &rows, &n, err, sizeof err) == 0) {
        for (size_t i = 0; i < n; i++) {
            if (strcmp (rows[i].state, "queued") != 0)
                continue;
            json_t *q = json_object ();
            json_object_set_new (q, "id", json_string (rows[i].study_id));
            json_object_set_new (q, "name", json_string (rows[i].name));
            json_object_set_new (q, "priority", json_integer (rows[i].priority));
            json_object_set_new (q, "submitted_at", json_string (rows[i].submitted_at));
            json_array_append_new (waiting, q);
        }
    }
    free (rows);
    json_object_set_new (root, "queued", waiting);
    json_t *workers = json_array (), *collectors = json_array ();
    for (size_t i = 0; i < self->n_peers; i++) {
        const peer_t *p = self->peers[i];
        json_t *o = json_object ();
        json_object_set_new (o, "name", json_string (p->name));
        json_object_set_new (o, "last_heard_ms", json_integer ((json_int_t) (now - p->heard_ms)));
        if (p->role == RESIL__ROLE__ROLE_WORKER) {
            json_object_set_new (o, "units_held", json_integer (p->n_held));
            json_object_set_new (o, "units_done", json_integer ((json_int_t) p->units_done));
            json_object_set_new (o, "episodes_done",
                                 json_integer ((json_int_t) p->episodes_done));
            json_object_set_new (o, "episodes_per_s",
                                 json_real (s_rate (p->episodes_done, p->joined_ms, now)));
            json_array_append_new (workers, o);
        }
        else if (p->role == RESIL__ROLE__ROLE_COLLECTOR) {
            json_object_set_new (o, "endpoint", json_string (p->endpoint));
            json_object_set_new (o, "slot", json_integer (p->sink));
            json_object_set_new (o, "window", json_integer (p->credit));
            json_object_set_new (o, "units_out",
                                 json_integer ((json_int_t) lease_sink_issued (self->book,
                                                                               p->sink)));
            json_object_set_new (o, "backlog", json_integer (p->backlog));
            json_object_set_new (o, "commit_ms", json_integer (p->commit_ms));
            json_object_set_new (o, "units_stored", json_integer ((json_int_t) p->units_stored));
            json_array_append_new (collectors, o);
        }
        else
            json_decref (o);
    }
    json_object_set_new (root, "workers", workers);
    json_object_set_new (root, "collectors", collectors);
    char *text = json_dumps (root, JSON_COMPACT);
    json_decref (root);
    return text;
}

static void s_send_status (broker_t *self, zframe_t *rid, int64_t now)
{
    char *json = s_status_json (self, now);
    if (!json) {
        s_send_error_to (self, rid, WIRE_ERR_BAD_MESSAGE, 0, "out of memory");
        return;
    }
    Resil__StatusReply r = RESIL__STATUS_REPLY__INIT;
    r.json = json;
    Resil__Envelope env = RESIL__ENVELOPE__INIT;
    env.body_case = RESIL__ENVELOPE__BODY_STATUS_REPLY;
    env.status_reply = &r;
    if (wire_send_to (self->router, rid, &env) != 0)
        log_debug ("status reply not delivered", NULL);
    free (json);
}

/* Queues a study an operator sent (resil submit --broker): checked as a
 * study file is, then stored as resil submit --db stores it; answered at
 * once with its id and state, or why it was refused. */
static void s_on_submit (broker_t *self, zframe_t *rid, const Resil__Submit *sub)
{
    Resil__SubmitReply r = RESIL__SUBMIT_REPLY__INIT;
    char err[1024] = "", state[QUEUE_STATE_LEN] = "", id[sizeof self->study.id] = "";
    study_t st;
    memset (&st, 0, sizeof st);
    char *json = NULL;
    bool added = false;
    if (!self->serving)
        snprintf (err, sizeof err, "this broker runs one study file; it serves no queue");
    else if (!sub->spec || spec_parse_string (sub->spec, &st, err, sizeof err) != 0) {
        if (!sub->spec)
            snprintf (err, sizeof err, "no spec");
    }
    else if (!(json = spec_canonical_json (&st, err, sizeof err)))
        ;
    else if (!s_queue_ready (self))
        snprintf (err, sizeof err, "the broker cannot reach its database now");
    else if (db_queue_submit (self->queue, &st, json, sub->priority, &added, state, err,
                              sizeof err) != 0)
        self->n.db_errors++;
    else {
        snprintf (id, sizeof id, "%s", st.id);
        err[0] = '\0';
        self->next_queue_ms = 0; /* look at once when idle */
        log_info ("study submitted", "study=%s state=%s added=%s", id, state,
                  added ? "yes" : "no");
    }
    free (json);
    study_clear (&st);
    r.study_id = id;
    r.state = state;
    r.added = added;
    r.error = err;
    Resil__Envelope env = RESIL__ENVELOPE__INIT;
    env.body_case = RESIL__ENVELOPE__BODY_SUBMIT_REPLY;
    env.submit_reply = &r;
    if (wire_send_to (self->router, rid, &env) != 0)
        log_debug ("submit reply not delivered", NULL);
}

/* The families the broker's --metrics serves (docs/broker.md "Metrics"). */
static const prom_family_t s_families[] = {
    {"resil_broker_units_leased_total", PROM_COUNTER, "Work units leased to workers"},
    {"resil_broker_units_reissued_total", PROM_COUNTER, "Leases of units leased before"},
    {"resil_broker_units_expired_total", PROM_COUNTER, "Leases that ran out unacknowledged"},
    {"resil_broker_units_stored_total", PROM_COUNTER, "Units a collector acknowledged"},
    {"resil_broker_episodes_stored_total", PROM_COUNTER, "Episodes in acknowledged units"},
    {"resil_broker_messages_refused_total", PROM_COUNTER,
     "Messages refused for who sent them"},
    {"resil_broker_db_errors_total", PROM_COUNTER, "Failed queue reads and writes"},
    {"resil_broker_studies_total", PROM_COUNTER, "Studies ended, by state"},
    {"resil_broker_queue_depth", PROM_GAUGE, "Studies waiting in the queue"},
    {"resil_broker_study_episodes_done", PROM_GAUGE, "Episodes stored of the running study"},
    {"resil_broker_study_episodes_total", PROM_GAUGE, "Episodes of the running study"},
    {"resil_broker_workers", PROM_GAUGE, "Workers connected"},
    {"resil_broker_collectors", PROM_GAUGE, "Collectors connected"},
    {"resil_broker_worker_episodes_total", PROM_COUNTER, "Episodes run, by worker"},
    {"resil_broker_worker_episodes_per_second", PROM_GAUGE,
     "Episodes per second since it joined, by worker"},
    {"resil_broker_collector_backlog", PROM_GAUGE,
     "Units received by a collector, not yet committed"},
    {"resil_broker_collector_commit_seconds", PROM_GAUGE,
     "A collector's last batch commit"},
};

/* --metrics ADDR: the families above, served. 0, or 1 (logged). */
static int s_metrics_start (broker_t *self)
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

/* Sets every metric from the broker's state (each heartbeat). */
static void s_metrics_update (broker_t *self, int64_t now)
{
    prom_t *m = self->metrics;
    if (!m)
        return;
    prom_set (m, "resil_broker_units_leased_total", NULL, NULL, (double) self->n.leased);
    prom_set (m, "resil_broker_units_reissued_total", NULL, NULL, (double) self->n.reissued);
    prom_set (m, "resil_broker_units_expired_total", NULL, NULL, (double) self->n.expired);
    prom_set (m, "resil_broker_units_stored_total", NULL, NULL, (double) self->n.acked_units);
    prom_set (m, "resil_broker_episodes_stored_total", NULL, NULL,
                 (double) self->n.acked_episodes);
    prom_set (m, "resil_broker_messages_refused_total", NULL, NULL, (double) self->refused);
    prom_set (m, "resil_broker_db_errors_total", NULL, NULL, (double) self->n.db_errors);
    prom_set (m, "resil_broker_studies_total", "state", "done", (double) self->n.studies_done);
    prom_set (m, "resil_broker_studies_total", "state", "failed",
                 (double) self->n.studies_failed);
    if (self->serving)
        prom_set (m, "resil_broker_queue_depth", NULL, NULL, (double) self->n.queue_depth);
    uint64_t done = 0, total = 0;
    if (self->have_job)
        s_job_counts (self, &done, &total);
    prom_set (m, "resil_broker_study_episodes_done", NULL, NULL, (double) done);
    prom_set (m, "resil_broker_study_episodes_total", NULL, NULL, (double) total);
    prom_set (m, "resil_broker_workers", NULL, NULL,
                 (double) s_live (self, RESIL__ROLE__ROLE_WORKER));
    prom_set (m, "resil_broker_collectors", NULL, NULL,
                 (double) s_live (self, RESIL__ROLE__ROLE_COLLECTOR));
    prom_clear (m, "resil_broker_worker_episodes_total");
    prom_clear (m, "resil_broker_worker_episodes_per_second");
    prom_clear (m, "resil_broker_collector_backlog");
    prom_clear (m, "resil_broker_collector_commit_seconds");
    for (size_t i = 0; i < self->n_peers; i++) {
        const peer_t *p = self->peers[i];
        if (p->role == RESIL__ROLE__ROLE_WORKER) {
            prom_set (m, "resil_broker_worker_episodes_total", "worker", p->name,
                         (double) p->episodes_done);
            prom_set (m, "resil_broker_worker_episodes_per_second", "worker", p->name,
                         s_rate (p->episodes_done, p->joined_ms, now));
        }
        else if (p->role == RESIL__ROLE__ROLE_COLLECTOR) {
            prom_set (m, "resil_broker_collector_backlog", "collector", p->name,
                         (double) p->backlog);
            prom_set (m, "resil_broker_collector_commit_seconds", "collector", p->name,
                         (double) p->commit_ms / 1000.0);
        }
    }
}

static int s_broker_loop (broker_t *self)
{
    zpoller_t *poller = zpoller_new (self->router, self->monitor, self->pipe, NULL);
    if (!poller)
        return 3;
    int rc = -1;
    int64_t now = zclock_mono ();
    self->started_ms = self->last_progress_ms = now;
    self->next_hb_ms = now + self->hb_ms;
    while (rc < 0) {
        now = zclock_mono ();
        int64_t due = self->next_hb_ms;
        if (self->serving && !self->have_job && self->next_queue_ms < due)
            due = self->next_queue_ms;
        int64_t wait = due - now;
        if (wait < 0)
            wait = 0;
        void *which = zpoller_wait (poller, (int) wait);
        if (zsys_interrupted || zpoller_terminated (poller)) {
            log_info ("interrupted; stored results stay stored", "units_done=%zu",
                      lease_done (self->book));
            rc = 4;
            break;
        }
        now = zclock_mono ();
        if (which == self->pipe && self->pipe) {
            char *cmd = zstr_recv (self->pipe);
            bool term = !cmd || streq (cmd, "$TERM");
            zstr_free (&cmd);
            if (term) {
                rc = 4;
                break;
            }
        }
        s_on_monitor (self);
        /* Drain everything that is waiting before looking at timers. */
        while (rc < 0 && which == self->router) {
            rc = s_broker_recv (self, now);
            if (!(zsock_events (self->router) & ZMQ_POLLIN))
                break;
        }
        /* Serving the queue, the end of a study is the start of the next. */
        if (self->serving && rc >= 0 && rc != 4) {
            s_queue_end (self, rc, now);
            rc = -1;
        }
        if (rc >= 0)
            break;
        if (now >= self->next_hb_ms) {
            s_send_heartbeats (self);
            self->next_hb_ms = now + self->hb_ms;
            s_reap_dead (self, now);
            s_metrics_update (self, now);
        }
        size_t expired = lease_expire (self->book, now);
        self->n.expired += expired;
        if (expired > 0)
            log_info ("leases expired", "units=%zu", expired);
        if (self->serving) {
            if (!self->have_job && now >= self->next_queue_ms)
                s_queue_next (self, now);
            else if (self->have_job)
                s_queue_tick (self, now);
            if (self->queue_lost) {
                rc = 1;
                break;
            }
        }
        s_dispatch (self, now);
        s_progress (self, now, false);
        s_finalize_if_done (self, now);
    }
    /* The study is over one way or the other (an interrupted broker says
     * nothing: its peers wait for the next one). A broker serving the
     * queue ends only when stopped, which is its normal end. */
    if (!self->serving && (rc == 0 || rc == 2 || rc == 3))
        s_release_peers (self, poller, rc == 0 ? "study complete" : "study stopped");
    zpoller_destroy (&poller);
    if (self->serving && rc == 4) {
        log_info ("stopped; the queue and every stored result stay in the database", NULL);
        rc = 0;
    }
    return rc;
}

void broker_args_defaults (broker_args_t *args)
{
    memset (args, 0, sizeof *args);
    args->bind = NULL;
    args->lease_s = BROKER_LEASE_S;
    args->heartbeat_ms = WIRE_HEARTBEAT_MS;
}

/* The ROUTER, watched and bound. Returns 0 or the exit code. */
static int s_broker_listen (broker_t *self)
{
    self->router = zsock_new (ZMQ_ROUTER);
    if (!self->router)
        return 3;
    /* Sends to a vanished peer fail instead of vanishing silently. Linger
     * 0: the way out waits until the peers have read their Bye and hung up
     * (s_release_peers), so whatever is still queued when the socket closes
     * is for a peer that will not read it - a work unit its lease reissues,
     * a heartbeat, or the Bye of a peer frozen past the wait. */
    zsock_set_router_mandatory (self->router, 1);
    zsock_set_linger (self->router, 0);
    zsock_set_sndhwm (self->router, 0);
    zsock_set_rcvhwm (self->router, 0);
    zsock_set_maxmsgsize (self->router, WIRE_MAX_TO_BROKER);
    if (s_monitor_start (self) != 0) {
        log_error ("cannot watch the broker socket", "reason=\"%s\"",
                   zmq_strerror (zmq_errno ()));
        return 3;
    }
    char err[256];
    if (trust_server (self->trust, self->router, self->bind, err, sizeof err) != 0) {
        log_error ("cannot secure the broker socket", "reason=\"%s\"", err);
        return 1;
    }
    if (zsock_bind (self->router, "%s", self->bind) < 0) {
        log_error ("cannot bind", "endpoint=%s reason=\"%s\"", self->bind,
                   zmq_strerror (zmq_errno ()));
        return 1;
    }
    return 0;
}

static int s_broker_main (const broker_args_t *args, zsock_t *pipe)
{
    broker_t self;
    memset (&self, 0, sizeof self);
    self.args = args;
    self.pipe = pipe;
    self.hb_ms = args->heartbeat_ms ? args->heartbeat_ms : WIRE_HEARTBEAT_MS;
    double lease_s = args->lease_s > 0 ? args->lease_s : BROKER_LEASE_S;
    self.lease_ms = (int64_t) llround (lease_s * 1000.0);
    self.serving = args->study_path == NULL;
    wire_peer_name (self.name, sizeof self.name);
    /* Keys first: a broker that will not be allowed to listen must not
     * touch the database either. */
    char err[256];
    self.trust = trust_new (&args->trust, TRUST_ROLE_BROKER, err, sizeof err);
    if (!self.trust) {
        log_error ("cannot load the broker's keys", "reason=\"%s\"", err);
        return 1;
    }
    self.bind = args->bind ? args->bind
                           : trust_secured (self.trust) ? "tcp://*:5555" : "tcp://127.0.0.1:5555";
    if (trust_server (self.trust, NULL, self.bind, err, sizeof err) != 0
        || (args->lease_secret
                ? trust_secret_load (args->lease_secret, self.lease_secret, err, sizeof err)
                : trust_random (self.lease_secret, sizeof self.lease_secret))
               != 0) {
        log_error ("broker will not listen", "reason=\"%s\"", err);
        trust_destroy (&self.trust);
        return 1;
    }
    self.started_mono_ms = zclock_mono ();
    self.n.queue_depth = -1;
    int rc = self.serving ? s_queue_open (&self) : s_broker_prepare (&self, NULL);
    if (rc == 0)
        rc = s_broker_listen (&self);
    if (rc == 0)
        rc = s_metrics_start (&self);
    if (rc != 0) {
        s_broker_free (&self);
        return rc;
    }
    log_info ("broker listening", "endpoint=%s study=%s heartbeat_ms=%u lease_s=%.1f secured=%s",
              self.bind, self.serving ? "(the queue)" : self.study.id, self.hb_ms, lease_s,
              trust_secured (self.trust) ? "yes" : "no");
    /* resil run starts its workers and collector only now: before this they
     * would only wait, and a study that cannot be prepared needs none. */
    if (pipe)
        zstr_send (pipe, "LISTENING");
    rc = s_broker_loop (&self);
    s_broker_free (&self);
    return rc;
}

int broker_run (const broker_args_t *args)
{
    return s_broker_main (args, NULL);
}

void broker_actor (zsock_t *pipe, void *args)
{
    zsock_signal (pipe, 0);
    int rc = s_broker_main ((const broker_args_t *) args, pipe);
    wire_thread_stop ();
    zstr_sendf (pipe, "DONE %d", rc);
}
