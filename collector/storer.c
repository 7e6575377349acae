/*
 * storer.c - one of the collector's database sessions (storer.h).
 *
 * A CZMQ actor: the collector's thread sends a job's address down the
 * actor's pipe, the actor stores the job and sends the same address back.
 * Nothing else crosses between the threads.
 */
#include "storer.h"

#include "db.h"
#include "log.h"
#include "wire.h"

#include <stdbool.h>
#include <stdlib.h>
#include <string.h>

struct storer_t {
    zactor_t *actor;
    bool busy;
};

typedef struct {
    const char *conninfo;
    int id;
} storer_args_t;

typedef struct {
    char *conninfo;           /* owned copy, or NULL */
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
    int rc = db_store_units (s->db, units, job->n, &job->n_new, job->err, sizeof job->err);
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

static void s_actor (zsock_t *pipe, void *arg)
{
    const storer_args_t *a = arg;
    session_t s = {a->conninfo ? strdup (a->conninfo) : NULL, a->id, NULL};
    zsock_signal (pipe, 0); /* a is the creator's; copied above */
    while (!zsys_interrupted) {
        char *cmd = NULL;
        storer_job_t *job = NULL;
        if (zsock_recv (pipe, "sp", &cmd, &job) != 0)
            break;
        bool term = !cmd || streq (cmd, "$TERM");
        if (!term && streq (cmd, "JOB")) {
            if (job)
                s_store (&s, job);
            zsock_send (pipe, "p", job);
        }
        zstr_free (&cmd);
        if (term)
            break;
    }
    if (s.db)
        PQfinish (s.db);
    free (s.conninfo);
    wire_thread_stop ();
}

storer_t *storer_new (const char *conninfo, int id)
{
    storer_t *self = calloc (1, sizeof *self);
    if (!self)
        return NULL;
    storer_args_t a = {conninfo, id};
    self->actor = zactor_new (s_actor, &a);
    if (!self->actor) {
        free (self);
        return NULL;
    }
    return self;
}

void storer_destroy (storer_t **self_p)
{
    if (!self_p || !*self_p)
        return;
    storer_t *self = *self_p;
    if (self->busy) {
        /* The job in flight comes back first; freed here. */
        storer_job_t *job = NULL;
        if (zsock_recv (self->actor, "p", &job) == 0)
            storer_job_free (&job);
    }
    zactor_destroy (&self->actor);
    free (self);
    *self_p = NULL;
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
    if (zsock_send (self->actor, "sp", "JOB", job) != 0) {
        job->n = 0; /* the units stay the caller's */
        storer_job_free (&job);
        return -1;
    }
    self->busy = true;
    return 0;
}

zsock_t *storer_sock (storer_t *self)
{
    return zactor_sock (self->actor);
}

storer_job_t *storer_recv (storer_t *self)
{
    if (!self->busy || !(zsock_events (zactor_sock (self->actor)) & ZMQ_POLLIN))
        return NULL;
    storer_job_t *job = NULL;
    if (zsock_recv (self->actor, "p", &job) != 0)
        return NULL;
    self->busy = false;
    return job;
}

int storer_busy (const storer_t *self)
{
    return self->busy;
}
