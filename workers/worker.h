/*
 * worker.h - a stateless worker: connects to a broker, learns the study and
 * the collector from it, fetches and caches the study blob by content hash,
 * runs the episode units it is leased and pushes results to the collector.
 */
#ifndef RESIL_WORKER_H
#define RESIL_WORKER_H

#include "trust.h"

#include <czmq.h>
#include <signal.h>
#include <stdint.h>

typedef struct {
    const char *broker;       /* broker ROUTER endpoint, e.g. "tcp://host:5555" */
    const char *name;         /* for logs; NULL = host:pid */
    uint32_t credit;          /* units held at once (pipeline depth); default 2 */
    uint32_t heartbeat_ms;    /* default 1000; liveness 3, back-off to 32 s */
    uint32_t max_retries;     /* reconnects before giving up; 0 = forever */
    trust_args_t trust;       /* its certificate and the broker's key (trust.h) */
} worker_args_t;

/* Fills args with the defaults above: no broker, named host:pid, credit 2,
 * heartbeat 1000 ms (WIRE_HEARTBEAT_MS), reconnect forever. */
void worker_args_defaults (worker_args_t *args);

/* Runs until the broker says Bye (returns 0), or until interrupted (4), or
 * until max_retries reconnects failed (5). */
int worker_run (const worker_args_t *args);

/* zactor body running worker_run; args must outlive the actor. Signals
 * the pipe when ready, and "DONE <code>" before exiting. */
void worker_actor (zsock_t *pipe, void *args);

/* Set (from a signal handler: resil-worker --drain on SIGTERM) to make the
 * worker finish the units it holds, take no more, say Bye and return 0. */
extern volatile sig_atomic_t worker_drain_requested;

#endif
