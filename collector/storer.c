/*
 * storer.c - one of the collector's database sessions (storer.h).
 *
 * A joined thread. The job passes between the threads under a mutex (the
 * collector's thread puts it in `handed` and signals; the session's thread
 * takes it, stores it, puts it in `stored`); a PAIR socket over inproc is only
 * the doorbell that wakes the collector's poller when a job is done. Every
 * byte both threads touch is ordered by the mutex, which ThreadSanitizer
 * sees (a pointer sent through libzmq would order them too, but invisibly).
 */
#include "storer.h"

#include "db.h"
#include "log.h"
#include "wire.h"

#include <pthread.h>
#include <stdbool.h>
#include <stdlib.h>
#include <string.h>

struct storer_t {
    pthread_t thread;
    pthread_mutex_t lock;
    pthread_cond_t wake;
    storer_job_t *handed;     /* handed over, not taken by the session yet */
    storer_job_t *stored;     /* back from the session, not received yet */
    bool stop;
    bool busy;                /* the collector's view: a job is out (its thread only) */
    zsock_t *bell_rx;         /* the collector's end of the doorbell */
    zsock_t *bell_tx;         /* the session's end */
    char *conninfo;
    int id;
};

typedef struct {
    const char *conninfo;     /* the storer's, or NULL */
    int id;
    PGconn *db;
} session_t;

void storer_job_free (storer_job_t **job_p)
{
    if (!job_p || !*job_p)
        return;
    storer_job_t *job = *job_p;
    for (size_t i = 0; i < job->n; i++)
        wire_free (job->units[i]);
    free (job->units);
    free (job->state);
    free (job);
    *job_p = NULL;
}

/* Connects and applies migrations when there is no connection. 0 / -1
 * with job->err set. */
static int s_session_open (session_t *s, storer_job_t *job)
{
    if (s->db && PQstatus (s->db) == CONNECTION_OK)
        return 0;
    if (s->db)
        PQfinish (s->db);
    s->db = db_connect (s->conninfo, job->err, sizeof job->err);
    if (s->db && db_migrate (s->db, job->err, sizeof job->err) != 0) {
        PQfinish (s->db);
        s->db = NULL;
    }
    if (!s->db)
        return -1;
    log_debug ("storing session connected", "session=%d", s->id);
    return 0;
}

/* The database went away during the job: the units not marked stored stay
 * pending, for the collector to send again. */
static void s_lost (session_t *s, storer_job_t *job)
{
    job->db_lost = 1;
    PQfinish (s->db);
    s->db = NULL;
}

/* Stores the job's units as one transaction; a batch the server refuses for
 * its data is stored unit by unit, so that one bad unit cannot hold back the
 * others, and a unit refused alone is marked refused. */
static void s_store (session_t *s, storer_job_t *job)
{
    if (s_session_open (s, job) != 0) {
        job->db_lost = 1;
        return;
    }
    const Resil__UnitResult **units = malloc (job->n * sizeof *units);
    if (!units) {
        snprintf (job->err, sizeof job->err, "storing session %d: out of memory", s->id);
        job->db_lost = 1;
        return;
    }
    for (size_t i = 0; i < job->n; i++)
        units[i] = job->units[i]->result;
    int64_t t0 = zclock_mono ();
    int rc = db_store_units (s->db, units, job->n, &job->n_new, job->err, sizeof job->err);
    job->ms = (uint32_t) (zclock_mono () - t0);
    if (rc == 0) {
        memset (job->state, STORER_STORED, job->n);
        free (units);
        return;
    }
    if (PQstatus (s->db) == CONNECTION_BAD) {
        free (units);
        s_lost (s, job);
        return;
    }
    log_warn ("batch refused; storing its units one by one", "session=%d units=%zu reason=\"%s\"",
              s->id, job->n, job->err);
    for (size_t i = 0; i < job->n; i++) {
        uint64_t n_new = 0;
        char err[512];
        if (db_store_units (s->db, units + i, 1, &n_new, err, sizeof err) == 0) {
            job->state[i] = STORER_STORED;
            job->n_new += n_new;
        }
        else if (PQstatus (s->db) == CONNECTION_BAD) {
            snprintf (job->err, sizeof job->err, "%s", err);
            s_lost (s, job);
            break;
        }
        else {
            job->state[i] = STORER_REFUSED;
            snprintf (job->err, sizeof job->err, "%s", err);
        }
    }
    free (units);
}

/* Writes the study's summaries (db_finalize); job->finalized on success. */
static void s_finalize (session_t *s, storer_job_t *job)
{
    if (s_session_open (s, job) != 0) {
        job->db_lost = 1;
        return;
    }
    int64_t t0 = zclock_mono ();
    if (db_finalize (s->db, job->finalize, job->err, sizeof job->err) != 0) {
        log_error ("summaries failed", "study=%s reason=\"%s\"", job->finalize, job->err);
        if (PQstatus (s->db) == CONNECTION_BAD)
            s_lost (s, job);
        return;
    }
    job->finalized = 1;
    log_info ("summaries stored", "study=%s ms=%lld", job->finalize,
              (long long) (zclock_mono () - t0));
}

static void *s_thread (void *arg)
{
    storer_t *self = arg;
    session_t s = {self->conninfo, self->id, NULL};
    pthread_mutex_lock (&self->lock);
    while (!self->stop) {
        if (!self->handed) {
            pthread_cond_wait (&self->wake, &self->lock);
            continue;
        }
        storer_job_t *job = self->handed;
        self->handed = NULL;
        pthread_mutex_unlock (&self->lock);
        if (job->finalize[0])
            s_finalize (&s, job);
        else
            s_store (&s, job);
        pthread_mutex_lock (&self->lock);
        self->stored = job;
        pthread_mutex_unlock (&self->lock);
        zstr_send (self->bell_tx, "DONE");
        pthread_mutex_lock (&self->lock);
    }
    pthread_mutex_unlock (&self->lock);
    if (s.db)
        PQfinish (s.db);
    wire_thread_stop ();
    return NULL;
}

/* Frees what storer_new made (the thread is not running). */
static void s_free (storer_t *self)
{
    storer_job_free (&self->handed);
    storer_job_free (&self->stored);
    zsock_destroy (&self->bell_rx);
    zsock_destroy (&self->bell_tx);
    pthread_mutex_destroy (&self->lock);
    pthread_cond_destroy (&self->wake);
    free (self->conninfo);
    free (self);
}

storer_t *storer_new (const char *conninfo, int id)
{
    storer_t *self = calloc (1, sizeof *self);
    if (!self)
        return NULL;
    self->id = id;
    self->conninfo = conninfo ? strdup (conninfo) : NULL;
    char ep[64];
    snprintf (ep, sizeof ep, "inproc://resil-storer-%p", (void *) self);
    self->bell_rx = zsock_new (ZMQ_PAIR);
    self->bell_tx = zsock_new (ZMQ_PAIR);
    bool ok = (!conninfo || self->conninfo) && self->bell_rx && self->bell_tx
              && zsock_bind (self->bell_rx, "%s", ep) == 0
              && zsock_connect (self->bell_tx, "%s", ep) == 0;
    pthread_mutex_init (&self->lock, NULL);
    pthread_cond_init (&self->wake, NULL);
    if (!ok || pthread_create (&self->thread, NULL, s_thread, self) != 0) {
        s_free (self);
        return NULL;
    }
    return self;
}

void storer_destroy (storer_t **self_p)
{
    if (!self_p || !*self_p)
        return;
    storer_t *self = *self_p;
    /* The job being stored, if any, is finished first (the thread checks
     * stop between jobs); whatever was not received is freed here. */
    pthread_mutex_lock (&self->lock);
    self->stop = true;
    pthread_cond_signal (&self->wake);
    pthread_mutex_unlock (&self->lock);
    pthread_join (self->thread, NULL);
    s_free (self);
    *self_p = NULL;
}

static void s_hand (storer_t *self, storer_job_t *job)
{
    pthread_mutex_lock (&self->lock);
    self->handed = job;
    pthread_cond_signal (&self->wake);
    pthread_mutex_unlock (&self->lock);
    self->busy = true;
}

int storer_send_finalize (storer_t *self, const char *study_id)
{
    if (self->busy || !study_id || !*study_id)
        return -1;
    storer_job_t *job = calloc (1, sizeof *job);
    if (!job)
        return -1;
    snprintf (job->finalize, sizeof job->finalize, "%s", study_id);
    s_hand (self, job);
    return 0;
}

int storer_send (storer_t *self, Resil__Envelope **units, size_t n)
{
    if (self->busy || n == 0)
        return -1;
    storer_job_t *job = calloc (1, sizeof *job);
    Resil__Envelope **copy = malloc (n * sizeof *copy);
    uint8_t *state = calloc (n, 1);
    if (!job || !copy || !state) {
        free (job);
        free (copy);
        free (state);
        return -1;
    }
    memcpy (copy, units, n * sizeof *copy);
    job->units = copy;
    job->n = n;
    job->state = state;
    s_hand (self, job);
    return 0;
}

zsock_t *storer_sock (storer_t *self)
{
    return self->bell_rx;
}

storer_job_t *storer_recv (storer_t *self)
{
    if (!self->busy || !(zsock_events (self->bell_rx) & ZMQ_POLLIN))
        return NULL;
    char *bell = zstr_recv (self->bell_rx);
    zstr_free (&bell);
    pthread_mutex_lock (&self->lock);
    storer_job_t *job = self->stored;
    self->stored = NULL;
    pthread_mutex_unlock (&self->lock);
    if (job)
        self->busy = false;
    return job;
}

int storer_busy (const storer_t *self)
{
    return self->busy;
}
