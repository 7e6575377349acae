/*
 * broker.h - plans a study into episode work units and leases them to
 * workers over ZeroMQ (zguide Paranoid Pirate with credit flow control).
 *
 * broker_run is the whole program's main loop as a function, so that
 * resil run and the tests can run it in a thread; resil-broker's main only
 * parses arguments into broker_args_t.
 */
#ifndef RESIL_BROKER_H
#define RESIL_BROKER_H

#include "trust.h"

#include <czmq.h>
#include <stdint.h>

typedef struct {
    const char *study_path;   /* study spec JSON; NULL: serve the database's queue of
                                 studies (resil.queue) until stopped */
    const char *db_conninfo;  /* libpq conninfo; NULL = PG* environment */
    const char *bind;         /* ROUTER endpoint; NULL = every interface, port 5555, when secured,
                                 tcp://127.0.0.1:5555 when not */
    double lease_s;           /* a unit not acknowledged by then is reissued; default 120 */
    uint32_t heartbeat_ms;    /* default 1000; liveness 3 */
    int quiet;                /* no progress lines on stderr */
    uint32_t min_workers;     /* issue nothing until this many workers are
                                 welcomed (0 or 1: start with the first);
                                 once started, workers may come and go */
    trust_args_t trust;       /* its certificate and allow-list (trust.h) */
    const char *lease_secret; /* file holding the lease secret as 64 hex digits;
                                 NULL = a random one per run */
    const char *metrics;      /* HOST:PORT to serve Prometheus metrics on; NULL none */
} broker_args_t;

/* Fills args with the defaults: no study, the PG* environment, the ROUTER
 * bound at port 5555 (every interface when secured, loopback when not),
 * lease 120 s, heartbeat 1000 ms (WIRE_HEARTBEAT_MS), progress lines on,
 * start with the first worker, no keys. */
void broker_args_defaults (broker_args_t *args);

/* With a study_path, runs that study to the end: plans units (skipping episodes the database
 * already holds), serves the study blob, leases units, reissues expired
 * leases, tells the collector to finalize, says Bye to every peer and waits
 * (briefly: they leave at once) until their connections have closed, returns.
 * Returns 0 when the study is complete and summarised, 1 on bad input
 * (spec, study area), 2 on a database error, 3 on an internal error; the
 * reason is logged. If interrupted (zsys_interrupted or a $TERM on the
 * actor pipe) it returns 4 with nothing lost: what was stored stays stored. */
/* Without one, serves the queue (queue.h): takes each study in turn,
 * runs it as above but without Bye (its peers are welcomed to the next
 * study, or to none while the queue is empty), records its progress and
 * how it ended in the queue, stops a study cancelled meanwhile, and returns
 * 0 when stopped (zsys_interrupted, $TERM), 1 when another broker holds the
 * queue, 2 when the database cannot be reached at start. */
int broker_run (const broker_args_t *args);

/* zactor body running broker_run; args is a broker_args_t* that must outlive
 * the actor. Signals the pipe when ready, sends "LISTENING" once its socket
 * is bound (a study that cannot be prepared never gets there), and its exit
 * code as "DONE <code>" before exiting. */
void broker_actor (zsock_t *pipe, void *args);

#endif
