/*
 * runner.h - a worker's compute thread: it owns the unpacked study, the
 * engine and the damage-sampler cache, and runs one unit at a time.
 *
 * Building the engine for a city area, building a damage sampler and
 * running a unit's episodes each take long enough to miss heartbeats, so
 * they run here while the worker's socket thread (worker.c) keeps talking
 * to the broker. The two threads share nothing but a pipe (a pair of
 * inproc PAIR sockets, zsys_create_pipe): one command goes in, exactly one
 * reply comes out, and the worker sends the next command only after the
 * reply.
 */
#ifndef RESIL_RUNNER_H
#define RESIL_RUNNER_H

#include <czmq.h>
#include <stddef.h>
#include <stdint.h>

typedef struct {
    uint64_t unit_id;
    char study_id[128];
    uint32_t event, config, episode_start, episode_count;
    uint8_t token[32];        /* the lease token, echoed in the UnitResult */
    uint32_t token_len;
} runner_unit_t;

typedef enum { RUNNER_READY = 1, RUNNER_RESULT = 2 } runner_kind_t;

typedef struct {
    runner_kind_t kind;
    int ok;               /* 1 on success */
    uint64_t unit_id;     /* RUNNER_RESULT */
    uint32_t code;        /* WIRE_ERR_* when a unit failed */
    char reason[512];     /* why it failed */
    char study_id[128];   /* RUNNER_READY: the id inside the blob */
} runner_reply_t;

/* The compute thread's body, with a zactor's signature: pipe is its end of
 * the pipe (signalled once ready; any message while a unit runs, such as
 * $TERM, stops it between episodes, and $TERM ends it), args the worker's
 * name (a const char * that outlives the thread), written into every
 * UnitResult. The caller keeps pipe. */
void runner_actor (zsock_t *pipe, void *args);

/* runner below is the worker's end of the pipe. */

/* Hands a fetched blob to the runner, which verifies that its SHA-256 is
 * hash, unpacks it and builds the engine, replacing any previous study.
 * Takes ownership of blob (malloc'd) whatever the outcome. Replies
 * RUNNER_READY. Returns 0, or -1 when the command could not be sent. */
int runner_send_study (zsock_t *runner, uint8_t *blob, size_t len, const uint8_t hash[32]);

/* Asks the runner to run a unit of the current study. Replies
 * RUNNER_RESULT, with the packed result Envelope when ok. 0 / -1. */
int runner_send_unit (zsock_t *runner, const runner_unit_t *unit);

/* Receives one reply into *out; *result (may be NULL) gets the packed
 * Envelope of a successful unit, owned by the caller. 0 / -1. */
int runner_recv (zsock_t *runner, runner_reply_t *out, zframe_t **result);

#endif
