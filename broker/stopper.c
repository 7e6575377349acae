/*
 * stopper.c - adaptive stopping (stopper.h).
 */
#include "stopper.h"
#include "db.h"
#include "errmsg.h"
#include "intervals.h"
#include "log.h"

#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef struct {
    uint32_t rung;     /* episodes issued so far: units starting below it */
    uint32_t pending;  /* of their units, those not done yet */
    bool stopped, precise;
} cell_t;

struct stopper_t {
    const study_t *study;
    lease_t *book;
    PGconn *conn;
    uint32_t n_events, n_cells, n_stopped, n_precise;
    cell_t *cells;
    double *vals[3];   /* room for max episodes of one cell */
};

void stopper_destroy (stopper_t **self_p)
{
    if (!self_p || !*self_p)
        return;
    stopper_t *self = *self_p;
    if (self->conn)
        PQfinish (self->conn);
    for (int m = 0; m < 3; m++)
        free (self->vals[m]);
    free (self->cells);
    free (self);
    *self_p = NULL;
}

/* Whether the first n episodes of cell (e, c) are all stored (*complete)
 * and, if so, precise enough (*met). 0 / -1. */
static int s_check (stopper_t *self, uint32_t e, uint32_t c, uint32_t n, bool *complete,
                    bool *met, char *err, size_t err_len)
{
    uint32_t got = 0;
    if (db_first_episodes (self->conn, self->study->id, e, c, n, self->vals, &got, err,
                           err_len) != 0)
        return -1;
    *complete = got >= n;
    *met = false;
    if (!*complete)
        return 0;
    stats_summary_t s[STATS_N_METRICS];
    double *scratch = malloc ((size_t) n * sizeof *scratch);
    if (!scratch)
        return err_fail (err, err_len, "stopping: out of memory");
    for (int m = 0; m < STATS_N_METRICS; m++)
        stats_summarise (self->vals[m], n, scratch, &s[m]);
    free (scratch);
    *met = ci_precise_enough (s, self->study->stopping.metrics,
                              self->study->stopping.rel_half_width);
    return 0;
}

/* Units of cell (e, c) starting below n that are not done. */
static uint32_t s_pending (stopper_t *self, uint32_t e, uint32_t c, uint32_t n)
{
    uint32_t per = self->study->unit_episodes, ep = self->study->stopping.max;
    uint64_t upp = ((uint64_t) ep + per - 1) / per;
    uint64_t pair = (uint64_t) e * self->study->n_configs + c;
    uint32_t k_end = (uint32_t) (((uint64_t) n + per - 1) / per), pending = 0;
    for (uint32_t k = 0; k < k_end && k < upp; k++) {
        const lease_unit_t *u = lease_get (self->book, pair * upp + k + 1);
        pending += u && u->state != LEASE_DONE;
    }
    return pending;
}

static void s_stop (stopper_t *self, cell_t *cl, uint32_t e, uint32_t c, bool precise)
{
    cl->stopped = true;
    cl->precise = precise;
    self->n_stopped++;
    self->n_precise += precise;
    log_info ("cell stopped", "event=%u config=%u episodes=%u reason=%s", e, c, cl->rung,
              precise ? "precision" : "max");
}

/* Decides cell (e, c) whose rung is complete; moves to later rungs as
 * long as their episodes are stored too (a resumed study). */
static int s_decide (stopper_t *self, uint32_t e, uint32_t c, char *err, size_t err_len)
{
    const stopping_t *st = &self->study->stopping;
    cell_t *cl = &self->cells[e * self->study->n_configs + c];
    while (!cl->stopped) {
        bool complete, met;
        if (s_check (self, e, c, cl->rung, &complete, &met, err, err_len) != 0)
            return -1;
        if (!complete) {
            cl->pending = s_pending (self, e, c, cl->rung);
            if (cl->pending > 0)
                return 0;
            /* Every unit acknowledged but episodes missing: the book knew
             * them done from a predecessor; they are rerun by nobody, so
             * say so rather than wait forever. */
            return err_fail (err, err_len, "stopping: cell event %u config %u has its units "
                             "done but only part of its first %u episodes stored", e, c,
                             cl->rung);
        }
        if (met || cl->rung >= st->max) {
            s_stop (self, cl, e, c, met);
            return 0;
        }
        uint32_t next = ci_next_rung (cl->rung, st->min, st->max);
        lease_release (self->book, e, c, next);
        log_debug ("cell continues", "event=%u config=%u from=%u to=%u", e, c, cl->rung, next);
        cl->rung = next;
        cl->pending = s_pending (self, e, c, cl->rung);
        if (cl->pending > 0)
            return 0;
    }
    return 0;
}

stopper_t *stopper_new (const study_t *study, uint32_t n_events, lease_t *book, PGconn *conn,
                        char *err, size_t err_len)
{
    stopper_t *self = calloc (1, sizeof *self);
    if (!self) {
        if (conn)
            PQfinish (conn);
        err_set (err, err_len, "stopping: out of memory");
        return NULL;
    }
    self->study = study;
    self->book = book;
    self->conn = conn;
    self->n_events = n_events;
    self->n_cells = n_events * study->n_configs;
    self->cells = calloc (self->n_cells ? self->n_cells : 1, sizeof *self->cells);
    for (int m = 0; m < 3; m++)
        self->vals[m] = malloc ((size_t) study->stopping.max * sizeof (double));
    if (!self->cells || !self->vals[0] || !self->vals[1] || !self->vals[2]) {
        err_set (err, err_len, "stopping: out of memory");
        stopper_destroy (&self);
        return NULL;
    }
    for (uint32_t e = 0; e < n_events; e++)
        for (uint32_t c = 0; c < study->n_configs; c++) {
            cell_t *cl = &self->cells[e * study->n_configs + c];
            cl->rung = study->stopping.min;
            lease_hold (book, e, c, cl->rung);
            if (s_pending (self, e, c, cl->rung) == 0 && s_decide (self, e, c, err, err_len) != 0) {
                stopper_destroy (&self);
                return NULL;
            }
            cl->pending = cl->stopped ? 0 : s_pending (self, e, c, cl->rung);
        }
    return self;
}

int stopper_on_done (stopper_t *self, const lease_unit_t *u, char *err, size_t err_len)
{
    if (!self || !u || u->event >= self->n_events || u->config >= self->study->n_configs)
        return 0;
    uint32_t e = u->event, c = u->config;
    cell_t *cl = &self->cells[e * self->study->n_configs + c];
    if (cl->stopped || u->episode_start >= cl->rung || cl->pending == 0)
        return 0;
    if (--cl->pending > 0)
        return 0;
    return s_decide (self, e, c, err, err_len);
}

uint32_t stopper_stopped (const stopper_t *self) { return self ? self->n_stopped : 0; }
uint32_t stopper_precise (const stopper_t *self) { return self ? self->n_precise : 0; }
