/*
 * lease.h - the broker's book of work units and their leases.
 *
 * A study's units are arithmetic, not a list: for each (event, config)
 * pair in order, its episodes cut into units of unit_episodes (the last
 * one shorter). Unit k of pair p = event * n_configs + config has id
 * p * units_per_pair + k + 1, a pure function of the study's shape, so an
 * Ack reaching a restarted broker for a unit its predecessor issued still
 * names the right episodes. The book keeps one bit per unit (done, or
 * skipped because the database already held it when the study was
 * planned) and a record only for the units out with a worker or waiting to
 * be reissued, so its memory does not grow with the study: 10^7 episodes in
 * units of 10 are 125 KB of bits.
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

/* Sinks: where an issued unit's results go (the broker's collector slots),
 * 0 .. LEASE_MAX_SINKS - 1. The book counts the units issued per sink so
 * that the broker can keep each collector's share within its window. */
#define LEASE_MAX_SINKS 16

typedef enum {
    LEASE_QUEUED = 0,
    LEASE_ISSUED = 1,
    LEASE_DONE = 2
} lease_state_t;

typedef struct {
    uint64_t id;              /* 1 .. number of units */
    uint32_t event, config;
    uint32_t episode_start, episode_count;
    uint32_t attempt;         /* times issued so far */
    uint32_t errors;          /* worker-reported failures (lease_fail) */
    lease_state_t state;
    int64_t deadline_ms;      /* while issued */
    char holder[64];          /* worker holding (or last holding) the unit */
    int sink;                 /* sink of the current (or last) issue; -1 none */
} lease_unit_t;

typedef struct lease_t lease_t;

/* Every function below takes a NULL book as an empty one (a broker between
 * studies): nothing to issue or requeue, every count 0, every id unknown. */

/* A book of the units of n_events x n_configs pairs of `episodes` episodes
 * each in units of unit_episodes, every unit queued, whose leases last
 * lease_ms. Returns NULL for an empty shape (a zero count) or on allocation
 * failure. Caller owns the result. */
lease_t *lease_new (int64_t lease_ms, uint32_t n_events, uint32_t n_configs,
                    uint32_t episodes, uint32_t unit_episodes);
void lease_destroy (lease_t **self_p);

/* Planning, before any unit is issued: episodes first..last (inclusive)
 * of (event, config) are already stored, so every unit lying wholly inside
 * them is skipped - never issued, and not counted in lease_total. A unit
 * only partly inside stays queued (it is run whole; the collector stores
 * each episode once). Ranges beyond the shape are clipped, out-of-range
 * pairs ignored. Returns the units newly skipped. */
uint64_t lease_skip_stored (lease_t *self, uint32_t event, uint32_t config, uint32_t first,
                            uint32_t last);

/* Adaptive stopping (docs/broker.md): the units of (event, config) whose
 * first episode is at or after `from` are held back - not issued, and not
 * counted in lease_total - until lease_release lets them go. Units done,
 * stored or held already are left as they are. Returns the units newly
 * held. A pair that stops for good simply stays held. */
uint64_t lease_hold (lease_t *self, uint32_t event, uint32_t config, uint32_t from);

/* Lets go the held units of (event, config) whose first episode is before
 * `to`: they are queued again (issued in id order among the fresh ones).
 * Returns how many. */
uint64_t lease_release (lease_t *self, uint32_t event, uint32_t config, uint32_t to);

/* Issues the next unit to `holder` with deadline now_ms + lease_ms, its
 * results going to `sink` (-1 for none counted): reissued units first (one
 * last held by someone else if there is one), then fresh units in id
 * order. Returns the unit (owned by the book, valid until the next call on
 * the book), or NULL when nothing is queued. */
const lease_unit_t *lease_next (lease_t *self, const char *holder, int sink,
                                int64_t now_ms);

/* The collector acknowledged the unit. Returns 1 when it became done now,
 * 0 when it was already done (duplicate Ack, or a unit skipped at
 * planning), -1 for an id that is no unit. */
int lease_ack (lease_t *self, uint64_t id);

/* A worker reported that it could not run the unit: if the unit is still
 * issued, it goes back on the queue now. Returns the unit's error count
 * after this report, 0 when the unit is not issued (already done, queued,
 * or requeued meanwhile), -1 for an id that is no unit. */
int lease_fail (lease_t *self, uint64_t id);

/* Requeues every issued unit whose deadline is <= now_ms, in id order.
 * Returns how many. Cheap when none can have expired yet. */
size_t lease_expire (lease_t *self, int64_t now_ms);

/* Requeues every unit issued to holder (a dead or departed worker), in id
 * order. Returns how many. */
size_t lease_requeue_holder (lease_t *self, const char *holder);

/* Requeues the unit if it is issued (a drained worker left holding it).
 * Returns 1 when it did, else 0. */
size_t lease_requeue (lease_t *self, uint64_t id);

/* Requeues every unit issued with results going to sink (a collector
 * that is gone), in id order. Returns how many. */
size_t lease_requeue_sink (lease_t *self, int sink);

/* Units issued now whose results go to sink; 0 for a sink out of range. */
size_t lease_sink_issued (const lease_t *self, int sink);

/* The unit with this id (its state, range and, while it is issued or
 * waiting to be reissued, its attempt, errors and holder; for a unit never
 * issued or already done those may read 0), or NULL for an id that is no
 * unit. The pointer is valid until the next call on the book. */
const lease_unit_t *lease_get (lease_t *self, uint64_t id);

/* Units to run (every unit but those skipped at planning), and of them
 * those done, queued and issued. */
size_t lease_total (const lease_t *self);
size_t lease_done (const lease_t *self);
size_t lease_queued (const lease_t *self);
size_t lease_issued (const lease_t *self);
/* Episodes in the units to run, and in those of them that are done. */
uint64_t lease_total_episodes (const lease_t *self);
uint64_t lease_done_episodes (const lease_t *self);

#endif
