/*
 * collector.h - receives episode results from workers, stores each episode
 * exactly once in PostgreSQL, acknowledges units to the broker only after
 * their transaction commits, and writes the study's summaries when the
 * broker says every unit is stored.
 */
#ifndef RESIL_COLLECTOR_H
#define RESIL_COLLECTOR_H

#include "trust.h"

#include <czmq.h>
#include <stdint.h>

/* Database sessions storing batches side by side, unless told otherwise,
 * and the most a collector opens. */
#define COLLECTOR_SESSIONS 2
#define COLLECTOR_MAX_SESSIONS 16

typedef struct {
    const char *broker;       /* broker ROUTER endpoint */
    const char *bind;         /* PULL endpoint workers push results to */
    const char *advertise;    /* endpoint given to workers; NULL = bind */
    const char *db_conninfo;  /* libpq conninfo; NULL = PG* environment */
    uint32_t heartbeat_ms;    /* default 1000 */
    uint32_t window;          /* units out at once with results for this
                                 collector; 0 = the broker's default (512) */
    uint32_t sessions;        /* database sessions storing batches, 1..16 */
    trust_args_t trust;       /* its certificate, the workers let in, the broker's key */
    const char *metrics;      /* HOST:PORT to serve Prometheus metrics on; NULL none */
} collector_args_t;

/* Fills args with the defaults above: no endpoints, the PG* environment,
 * heartbeat 1000 ms (WIRE_HEARTBEAT_MS), the broker's window, 2 sessions. */
void collector_args_defaults (collector_args_t *args);

/* Runs until the broker says Bye after Finalized (0), interrupted (4), or a
 * database failure it cannot recover from (2). */
int collector_run (const collector_args_t *args);

/* zactor body running collector_run; signals ready, then "DONE <code>". */
void collector_actor (zsock_t *pipe, void *args);

#endif
