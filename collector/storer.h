/*
 * storer.h - one of the collector's database sessions: a thread with its own
 * PostgreSQL connection that stores the batches of unit results handed to
 * it, one batch at a time, and hands each back with what became of every
 * unit.
 *
 * Why threads: storing a batch is a chain of round trips (COPY, insert,
 * per-feeder sums, COMMIT) during which one session's server backend and
 * the collector take turns. With several sessions, one batch is being
 * committed while the next is copied and the one after is received, and
 * the server runs one backend per session on its own core. Each session adds
 * per-feeder sums into rows of its own (db_compare.c), so the sessions never
 * wait on one another; two batches holding the same episode (a reissued
 * unit) are resolved by the episodes' primary key, the later insert adding
 * nothing, so every episode is still stored exactly once.
 *
 * Ownership: a job and its units belong to the storer from storer_send until
 * storer_recv returns it, then to the caller again. The storer connects (and
 * applies migrations) when it first needs the database and again after the
 * connection is lost; it never retries on its own: a job it cannot finish
 * comes back with the units it did not store, and the caller decides when
 * to send them again.
 */
#ifndef RESIL_STORER_H
#define RESIL_STORER_H

#include "resil.pb-c.h"

#include <czmq.h>
#include <stddef.h>
#include <stdint.h>

typedef enum {
    STORER_PENDING = 0,       /* not stored: send it again later */
    STORER_STORED = 1,        /* committed (or already stored): acknowledge it */
    STORER_REFUSED = 2        /* refused by the database for its data: drop it */
} storer_unit_state_t;

typedef struct {
    Resil__Envelope **units;  /* each holds a UnitResult; owned by the job */
    size_t n;
    char finalize[128];       /* a finalize job (n == 0): the study to summarise */
    int finalized;            /* filled: the summaries are committed */
    /* Filled by the storer: */
    uint8_t *state;           /* storer_unit_state_t per unit */
    uint64_t n_new;           /* episodes the batch added */
    int db_lost;              /* the database went away; err says why */
    uint32_t ms;              /* how long storing the batch took */
    char err[512];            /* the last refusal or the loss */
} storer_job_t;

typedef struct storer_t storer_t;

/* A session for conninfo (NULL: the PG* environment), its thread started;
 * id names it in logs. NULL when the thread cannot start. */
storer_t *storer_new (const char *conninfo, int id);
/* Stops the thread (after the job it is storing, if any) and frees it; a
 * job not received yet is freed with it. */
void storer_destroy (storer_t **self_p);

/* Hands a batch over: the job's units (all of them) move into a new job.
 * Returns 0, or -1 (out of memory, or the storer is busy) with the units
 * left to the caller. One job at a time. */
int storer_send (storer_t *self, Resil__Envelope **units, size_t n);
/* Hands over the study's finalisation (db_finalize: the summaries, in one
 * transaction) as a job of its own, so that the collector's thread keeps
 * its heartbeats while it runs. 0, or -1 (busy, out of memory). */
int storer_send_finalize (storer_t *self, const char *study_id);
/* The socket that becomes readable when the job is done (for a poller). */
zsock_t *storer_sock (storer_t *self);
/* The finished job, or NULL when none is ready. The caller owns it and
 * frees it with storer_job_free. */
storer_job_t *storer_recv (storer_t *self);
void storer_job_free (storer_job_t **job_p);
/* Whether a job is out with this storer. */
int storer_busy (const storer_t *self);

#endif
