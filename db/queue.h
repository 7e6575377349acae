/*
 * queue.h - the queue of studies a long-running broker serves
 * (resil.queue, schemas/012_queue.sql): resil submit adds to it, the
 * broker takes from it and reports progress into it, resil studies and
 * resil cancel read and change it.
 *
 * Same conventions as db.h: 0 / -1 with a message in err, connection
 * borrowed; each call is one statement (or one transaction) of its own.
 */
#ifndef RESIL_QUEUE_H
#define RESIL_QUEUE_H

#include "study.h"

#include <libpq-fe.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

/* A row's state, as stored ("queued", "running", "done", "failed",
 * "cancelled"). */
#define QUEUE_STATE_LEN 16

/* Queues study s (resolved, with its id) with its canonical spec json at
 * priority. A study already queued, running or done is left as it is; one
 * that failed or was cancelled is queued again (with the new priority).
 * *state gets the row's state afterwards, *added whether this call queued
 * it. */
int db_queue_submit (PGconn *conn, const study_t *s, const char *json, int priority,
                     bool *added, char state[QUEUE_STATE_LEN], char *err, size_t err_len);

/* Takes the lock that makes this session the one broker serving the
 * queue. 1 taken (held until the session ends), 0 another session holds
 * it, -1 error. */
int db_queue_lock (PGconn *conn, char *err, size_t err_len);

/* Takes the next study: a 'running' one first (its broker stopped: it is
 * resumed), else the queued one of highest priority, earliest submitted.
 * Marks it running by broker (host:pid) and returns its canonical spec
 * (caller frees) with its id in study_id; NULL with err empty when nothing
 * waits, NULL with err set on error. */
char *db_queue_take (PGconn *conn, const char *broker, char *study_id, size_t id_len,
                     char *err, size_t err_len);

/* Records progress of a running study. */
int db_queue_progress (PGconn *conn, const char *study_id, uint64_t done, uint64_t total,
                       char *err, size_t err_len);

/* Ends a running study: state "done" or "failed" (with reason). A study
 * cancelled meanwhile stays cancelled. */
int db_queue_finish (PGconn *conn, const char *study_id, const char *state, const char *reason,
                     char *err, size_t err_len);

/* The state of study_id into state; "" when it is not in the queue. */
int db_queue_state (PGconn *conn, const char *study_id, char state[QUEUE_STATE_LEN], char *err,
                    size_t err_len);

/* Cancels a queued or running study (a running one stops at its broker's
 * next look, within seconds; what it stored stays stored). *was gets the
 * state before ("" when there is no such study); a study that had ended is
 * left as it is. */
int db_queue_cancel (PGconn *conn, const char *study_id, char was[QUEUE_STATE_LEN], char *err,
                     size_t err_len);

/* The number of studies waiting (state queued) into *n. */
int db_queue_depth (PGconn *conn, int64_t *n, char *err, size_t err_len);

/* One row of resil.v_queue, for listing. Times are as PostgreSQL prints
 * them ("" when NULL); counts -1 when NULL. */
typedef struct {
    char study_id[128], name[128], state[QUEUE_STATE_LEN];
    int priority;
    char submitted_at[40], started_at[40], finished_at[40], updated_at[40];
    char broker[128], reason[256];
    int64_t episodes_total, episodes_done;
} queue_row_t;

/* Every row of the queue, waiting and running first (by priority and
 * submission), then the ended ones, newest first; at most limit of the
 * ended (0: all). *rows (caller frees) and *n. */
int db_queue_list (PGconn *conn, size_t limit, queue_row_t **rows, size_t *n, char *err,
                   size_t err_len);

#endif
