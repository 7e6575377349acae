/*
 * stopper.h - adaptive stopping for the broker (spec field "stopping",
 * study.h stopping_t): each (event, configuration) cell is issued rung by
 * rung (min, 2 min, ..., max). When every unit below a cell's rung is
 * acknowledged, the stopper reads the cell's first n episodes back from the
 * database and either stops the cell (the 95 % interval of the mean of every
 * listed metric is within rel_half_width of the mean, or n is max) or lets
 * the units of the next rung go. Decisions look only at the first n
 * episodes in episode order, so a study's results do not depend on which
 * worker finished first or how many there were.
 *
 * The stopper holds its own database connection (the broker's planning
 * connection is closed after planning) and borrows the book.
 */
#ifndef RESIL_STOPPER_H
#define RESIL_STOPPER_H

#include "lease.h"
#include "study.h"

#include <libpq-fe.h>
#include <stdint.h>

typedef struct stopper_t stopper_t;

/* Plans the study's stopping over book: for each cell, the stored episodes
 * are read rung by rung to find where it stands (a restarted broker
 * resumes every cell at its rung, stopped cells stay stopped), and the
 * units beyond each cell's rung are held. Takes ownership of conn (also on
 * failure). NULL with a message in err on a database failure. */
stopper_t *stopper_new (const study_t *study, uint32_t n_events, lease_t *book, PGconn *conn,
                        char *err, size_t err_len);

/* Frees the stopper and closes its connection. Safe on NULL. */
void stopper_destroy (stopper_t **self_p);

/* Unit u (just acknowledged, newly done) counts towards its cell's rung;
 * when it completes the rung the cell is decided as above. 0, or -1 with a
 * message in err when the database could not be read (the cell then waits:
 * the next ack of any unit of it, or none, retries nothing - the broker logs
 * and the study stays unfinished rather than wrong). */
int stopper_on_done (stopper_t *self, const lease_unit_t *u, char *err, size_t err_len);

/* Cells stopped so far, and of them those that met the precision target. */
uint32_t stopper_stopped (const stopper_t *self);
uint32_t stopper_precise (const stopper_t *self);

#endif
