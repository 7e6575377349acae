/*
 * lease.h - the broker's book of work units and their leases.
 *
 * A unit is queued, then issued to a worker with a deadline, then done when
 * the collector acknowledges it (never earlier: a worker's Credit only means
 * the results left the worker). A lease that expires, or whose worker is
 * declared dead, puts the unit back on the queue to be issued again with
 * attempt + 1; reissued units go out before fresh ones, and preferably to a
 * worker other than the one that last held them.
 *
 * The module is plain data with no sockets and no clock of its own: every
 * call that depends on time takes now_ms, so the tests drive it with
 * explicit clock values.
 */
#ifndef RESIL_LEASE_H
#define RESIL_LEASE_H

#include <stddef.h>
#include <stdint.h>

typedef enum {
    LEASE_QUEUED = 0,
    LEASE_ISSUED = 1,
    LEASE_DONE = 2
} lease_state_t;

typedef struct {
    uint64_t id;              /* as given to lease_add */
    uint32_t event, config;
    uint32_t episode_start, episode_count;
    uint32_t attempt;         /* times issued so far */
    uint32_t errors;          /* worker-reported failures (lease_fail) */
    lease_state_t state;
    int64_t deadline_ms;      /* while issued */
    char holder[64];          /* worker holding (or last holding) the unit */
} lease_unit_t;

typedef struct lease_t lease_t;

/* A book whose leases last lease_ms. Returns NULL on allocation failure.
 * Caller owns the result. */
lease_t *lease_new (int64_t lease_ms);
void lease_destroy (lease_t **self_p);

/* Queues a new unit under id. Ids are chosen by the caller so that they
 * mean the same unit across broker restarts (an Ack that reaches a new
 * broker for a unit the old one issued still names the right episodes);
 * they must be > 0 and strictly increasing from one call to the next.
 * Returns 0, or -1 for a bad id or on allocation failure. */
int lease_add (lease_t *self, uint64_t id, uint32_t event, uint32_t config,
               uint32_t episode_start, uint32_t episode_count);

/* Issues the next unit to `holder` with deadline now_ms + lease_ms:
 * reissued units first (one last held by someone else if there is one),
 * then fresh units in lease_add order. Returns the unit (owned by the book,
 * valid until the next lease_add), or NULL when nothing is queued. */
const lease_unit_t *lease_next (lease_t *self, const char *holder,
                                int64_t now_ms);

/* The collector acknowledged the unit. Returns 1 when it became done now,
 * 0 when it was already done (duplicate Ack), -1 for an unknown id. */
int lease_ack (lease_t *self, uint64_t id);

/* A worker reported that it could not run the unit: if the unit is still
 * issued, it goes back on the queue now. Returns the unit's error count
 * after this report, 0 when the unit is not issued (already done, or
 * requeued meanwhile), -1 for an unknown id. */
int lease_fail (lease_t *self, uint64_t id);

/* Requeues every issued unit whose deadline is <= now_ms. Returns how many. */
size_t lease_expire (lease_t *self, int64_t now_ms);

/* Requeues every unit issued to holder (a dead or departed worker).
 * Returns how many. */
size_t lease_requeue_holder (lease_t *self, const char *holder);

/* The unit with this id, or NULL. */
const lease_unit_t *lease_get (const lease_t *self, uint64_t id);

size_t lease_total (const lease_t *self);
size_t lease_done (const lease_t *self);
size_t lease_queued (const lease_t *self);
size_t lease_issued (const lease_t *self);
/* Episodes in units that are done. */
uint64_t lease_done_episodes (const lease_t *self);

#endif
