/*
 * lease.c - the broker's book of work units and their leases (lease.h).
 *
 * Units are never listed: a unit's episodes follow from its index
 * (id - 1) and the study's shape. What is kept is one done bit per unit,
 * a cursor over the never-issued units, and records for the active units
 * only - issued, or back on the queue - in id order. Fresh units are
 * issued in id order, so a new record always goes at the end of that
 * array and lookups are binary searches; a record whose unit is done is
 * left in place (state LEASE_DONE) and swept out once such records
 * outnumber the live ones. Units that come back (expired, dead worker,
 * worker error) go on a FIFO of ids that is served first, so a unit that
 * was unlucky does not wait behind the whole remaining study.
 */
#include "lease.h"
#include "vec.h"

#include <stdlib.h>
#include <string.h>

/* Done records swept out once there are this many and more than live ones. */
#define LEASE_SWEEP_MIN 64

struct lease_t {
    int64_t lease_ms;
    uint32_t n_configs, episodes, per;
    uint64_t units_per_pair, n_units;
    uint64_t *done;           /* bit per unit index: done, skipped or held */
    uint64_t *held;           /* bit per unit index: held back (lease_hold); NULL until then */
    uint64_t n_skipped, skipped_episodes;
    uint64_t n_done, done_episodes;
    uint64_t next_fresh;      /* index of the next never-issued unit */
    uint64_t fresh_hwm;       /* one past the highest index ever issued fresh: below it
                                 (after lease_release moved the cursor back) a unit with a
                                 clear bit may be out already, with a record */
    lease_unit_t *act;        /* active units, ascending id */
    size_t n_act, cap_act, n_act_done;
    uint64_t *requeue;        /* FIFO of unit ids waiting to be reissued */
    size_t rq_head, rq_len, rq_cap;
    size_t n_issued;
    size_t sink_issued[LEASE_MAX_SINKS];
    int64_t min_deadline;     /* no issued unit expires before this */
    lease_unit_t scratch;     /* lease_get of a unit with no record */
};

lease_t *lease_new (int64_t lease_ms, uint32_t n_events, uint32_t n_configs,
                    uint32_t episodes, uint32_t unit_episodes)
{
    if (n_events == 0 || n_configs == 0 || episodes == 0 || unit_episodes == 0)
        return NULL;
    lease_t *self = calloc (1, sizeof *self);
    if (!self)
        return NULL;
    self->lease_ms = lease_ms > 0 ? lease_ms : 1;
    self->n_configs = n_configs;
    self->episodes = episodes;
    self->per = unit_episodes;
    self->units_per_pair = ((uint64_t) episodes + unit_episodes - 1) / unit_episodes;
    self->n_units = (uint64_t) n_events * n_configs * self->units_per_pair;
    self->done = calloc ((size_t) ((self->n_units + 63) / 64), sizeof *self->done);
    if (!self->done) {
        free (self);
        return NULL;
    }
    self->min_deadline = INT64_MAX;
    return self;
}

void lease_destroy (lease_t **self_p)
{
    if (!self_p || !*self_p)
        return;
    lease_t *self = *self_p;
    free (self->done);
    free (self->held);
    free (self->act);
    free (self->requeue);
    free (self);
    *self_p = NULL;
}

static int s_bit (const lease_t *self, uint64_t i)
{
    return (int) ((self->done[i / 64] >> (i % 64)) & 1u);
}

static void s_set_bit (lease_t *self, uint64_t i)
{
    self->done[i / 64] |= (uint64_t) 1 << (i % 64);
}

/* Unit index i's pair and episodes, into u (the rest left as it is). */
static void s_shape (const lease_t *self, uint64_t i, lease_unit_t *u)
{
    uint64_t pair = i / self->units_per_pair, k = i % self->units_per_pair;
    u->id = i + 1;
    u->event = (uint32_t) (pair / self->n_configs);
    u->config = (uint32_t) (pair % self->n_configs);
    u->episode_start = (uint32_t) (k * self->per);
    uint32_t left = self->episodes - u->episode_start;
    u->episode_count = left < self->per ? left : self->per;
}

uint64_t lease_skip_stored (lease_t *self, uint32_t event, uint32_t config, uint32_t first,
                            uint32_t last)
{
    if (!self)
        return 0;
    uint64_t n_pairs = self->n_units / self->units_per_pair;
    uint64_t pair = (uint64_t) event * self->n_configs + config;
    if (config >= self->n_configs || pair >= n_pairs || first > last || first >= self->episodes)
        return 0;
    /* Units wholly inside first..last: from the first one starting at or
     * after first, up to the last one ending at or before last (the short
     * last unit of the pair ends at episodes - 1). */
    uint64_t k_lo = ((uint64_t) first + self->per - 1) / self->per;
    uint64_t k_end = last >= self->episodes - 1 ? self->units_per_pair
                                                : ((uint64_t) last + 1) / self->per;
    uint64_t n = 0;
    for (uint64_t k = k_lo; k < k_end; k++) {
        uint64_t i = pair * self->units_per_pair + k;
        if (s_bit (self, i))
            continue;
        lease_unit_t u;
        s_shape (self, i, &u);
        s_set_bit (self, i);
        self->n_skipped++;
        self->skipped_episodes += u.episode_count;
        n++;
    }
    return n;
}

/* The unit range [k_lo, k_end) of pair's units whose first episode is at
 * or after from (k_lo) and before to (k_end); 0 when the pair is out of range. */
static int s_units_from (const lease_t *self, uint32_t event, uint32_t config, uint32_t from,
                         uint32_t to, uint64_t *pair, uint64_t *k_lo, uint64_t *k_end)
{
    uint64_t n_pairs = self->n_units / self->units_per_pair;
    *pair = (uint64_t) event * self->n_configs + config;
    if (config >= self->n_configs || *pair >= n_pairs)
        return 0;
    *k_lo = ((uint64_t) from + self->per - 1) / self->per;
    *k_end = ((uint64_t) to + self->per - 1) / self->per;
    if (*k_end > self->units_per_pair)
        *k_end = self->units_per_pair;
    return *k_lo < *k_end;
}

uint64_t lease_hold (lease_t *self, uint32_t event, uint32_t config, uint32_t from)
{
    uint64_t pair, k_lo, k_end, n = 0;
    if (!self || !s_units_from (self, event, config, from, self->episodes, &pair, &k_lo, &k_end))
        return 0;
    if (!self->held) {
        self->held = calloc ((size_t) ((self->n_units + 63) / 64), sizeof *self->held);
        if (!self->held)
            return 0;
    }
    for (uint64_t k = k_lo; k < k_end; k++) {
        uint64_t i = pair * self->units_per_pair + k;
        if (s_bit (self, i))
            continue; /* done, stored or held already */
        lease_unit_t u;
        s_shape (self, i, &u);
        s_set_bit (self, i);
        self->held[i / 64] |= (uint64_t) 1 << (i % 64);
        self->n_skipped++;
        self->skipped_episodes += u.episode_count;
        n++;
    }
    return n;
}

uint64_t lease_release (lease_t *self, uint32_t event, uint32_t config, uint32_t to)
{
    uint64_t pair, k_lo, k_end, n = 0;
    if (!self || !self->held || !s_units_from (self, event, config, 0, to, &pair, &k_lo, &k_end))
        return 0;
    for (uint64_t k = k_lo; k < k_end; k++) {
        uint64_t i = pair * self->units_per_pair + k, bit = (uint64_t) 1 << (i % 64);
        if (!(self->held[i / 64] & bit))
            continue;
        lease_unit_t u;
        s_shape (self, i, &u);
        self->held[i / 64] &= ~bit;
        self->done[i / 64] &= ~bit;
        self->n_skipped--;
        self->skipped_episodes -= u.episode_count;
        if (i < self->next_fresh)
            self->next_fresh = i;
        n++;
    }
    return n;
}

/* The record of unit id, or NULL when the unit has none. */
static lease_unit_t *s_find (const lease_t *self, uint64_t id)
{
    size_t lo = 0, hi = self->n_act;
    while (lo < hi) {
        size_t mid = lo + (hi - lo) / 2;
        if (self->act[mid].id < id)
            lo = mid + 1;
        else
            hi = mid;
    }
    return lo < self->n_act && self->act[lo].id == id ? &self->act[lo] : NULL;
}

/* Drops the records of done units, keeping id order. */
static void s_sweep (lease_t *self)
{
    size_t w = 0;
    for (size_t r = 0; r < self->n_act; r++)
        if (self->act[r].state != LEASE_DONE)
            self->act[w++] = self->act[r];
    self->n_act = w;
    self->n_act_done = 0;
}

/* Appends a unit index to the requeue FIFO (a ring buffer). */
static int s_rq_push (lease_t *self, uint64_t id)
{
    if (self->rq_len == self->rq_cap
        && VEC_RING_GROW (self->requeue, self->rq_cap, self->rq_head) != 0)
        return -1;
    self->requeue[(self->rq_head + self->rq_len) % self->rq_cap] = id;
    self->rq_len++;
    return 0;
}

static uint64_t s_rq_at (const lease_t *self, size_t pos)
{
    return self->requeue[(self->rq_head + pos) % self->rq_cap];
}

/* Removes the FIFO element at position pos (0 = head), keeping order. */
static uint64_t s_rq_take (lease_t *self, size_t pos)
{
    size_t cap = self->rq_cap;
    uint64_t id = s_rq_at (self, pos);
    for (size_t i = pos; i + 1 < self->rq_len; i++)
        self->requeue[(self->rq_head + i) % cap] = self->requeue[(self->rq_head + i + 1) % cap];
    self->rq_len--;
    return id;
}

static int s_sink_ok (int sink)
{
    return sink >= 0 && sink < LEASE_MAX_SINKS;
}

/* An issued unit stops being issued (requeued or done). */
static void s_unissue (lease_t *self, const lease_unit_t *u)
{
    self->n_issued--;
    if (s_sink_ok (u->sink))
        self->sink_issued[u->sink]--;
}

/* Puts an issued unit back on the queue. If the FIFO cannot grow the unit
 * stays issued and simply expires again later, which loses nothing. */
static int s_requeue_unit (lease_t *self, lease_unit_t *u)
{
    if (u->state != LEASE_ISSUED)
        return 0;
    if (s_rq_push (self, u->id) != 0)
        return 0;
    u->state = LEASE_QUEUED;
    s_unissue (self, u);
    return 1;
}

static void s_issue (lease_t *self, lease_unit_t *u, const char *holder, int sink,
                     int64_t now_ms)
{
    u->state = LEASE_ISSUED;
    u->attempt++;
    u->deadline_ms = now_ms + self->lease_ms;
    if (u->deadline_ms < self->min_deadline)
        self->min_deadline = u->deadline_ms;
    size_t n = strlen (holder);
    if (n >= sizeof u->holder)
        n = sizeof u->holder - 1;
    memcpy (u->holder, holder, n);
    u->holder[n] = '\0';
    u->sink = s_sink_ok (sink) ? sink : -1;
    if (s_sink_ok (sink))
        self->sink_issued[sink]++;
    self->n_issued++;
}

/* The next never-issued unit that is not done, as a new record issued to
 * holder; NULL when there is none (or no memory for its record: it is
 * then issued on a later call). A unit acknowledged before it was issued
 * has its bit set and is passed over. */
static const lease_unit_t *s_next_fresh (lease_t *self, const char *holder, int sink,
                                         int64_t now_ms)
{
    /* The first unit at or after the cursor whose done bit is clear, a
     * word of bits at a time (most of a resumed study may be done). Bits
     * past the last unit are clear, so a find there means none is left. */
    uint64_t i = self->next_fresh;
    for (;;) {
        while (i < self->n_units) {
            uint64_t w = self->done[i / 64] | (((uint64_t) 1 << (i % 64)) - 1);
            if (w != UINT64_MAX) {
                i = i / 64 * 64 + (uint64_t) __builtin_ctzll (~w);
                break;
            }
            i = (i / 64 + 1) * 64;
        }
        /* Below the high-water mark a clear bit may belong to a unit out
         * with a worker or waiting to be reissued: not fresh. */
        if (i < self->n_units && i < self->fresh_hwm && s_find (self, i + 1)) {
            i++;
            continue;
        }
        break;
    }
    self->next_fresh = i;
    if (i >= self->n_units)
        return NULL;
    if (VEC_RESERVE (self->act, self->cap_act, self->n_act + 1) != 0)
        return NULL;
    /* In id order: fresh units go out in id order, except that a released
     * unit (lease_release) can come after higher ids; insert it in place. */
    size_t at = self->n_act;
    while (at > 0 && self->act[at - 1].id > i + 1)
        at--;
    if (at < self->n_act)
        memmove (&self->act[at + 1], &self->act[at], (self->n_act - at) * sizeof *self->act);
    self->n_act++;
    lease_unit_t *u = &self->act[at];
    memset (u, 0, sizeof *u);
    s_shape (self, i, u);
    self->next_fresh = i + 1;
    if (i + 1 > self->fresh_hwm)
        self->fresh_hwm = i + 1;
    s_issue (self, u, holder, sink, now_ms);
    return u;
}

static int s_is_holder (const lease_unit_t *u, const char *who)
{
    return strncmp (u->holder, who, sizeof u->holder) == 0;
}

const lease_unit_t *lease_next (lease_t *self, const char *holder, int sink,
                                int64_t now_ms)
{
    if (!self)
        return NULL;
    const char *who = holder ? holder : "";
    /* Drop requeued entries that were acknowledged meanwhile (a late Ack
     * from the worker whose lease had expired). */
    for (size_t pos = 0; pos < self->rq_len;) {
        const lease_unit_t *u = s_find (self, s_rq_at (self, pos));
        if (!u || u->state != LEASE_QUEUED)
            s_rq_take (self, pos);
        else
            pos++;
    }
    if (self->rq_len > 0) {
        size_t pick = 0;
        for (size_t pos = 0; pos < self->rq_len; pos++)
            if (!s_is_holder (s_find (self, s_rq_at (self, pos)), who)) {
                pick = pos;
                break;
            }
        /* With no other candidate, take the head: going back to the same
         * worker is better than leaving the unit unworked. Fresh units are
         * still served before a unit this worker already failed to finish. */
        if (s_is_holder (s_find (self, s_rq_at (self, pick)), who)) {
            const lease_unit_t *f = s_next_fresh (self, who, sink, now_ms);
            if (f)
                return f;
        }
        lease_unit_t *u = s_find (self, s_rq_take (self, pick));
        s_issue (self, u, who, sink, now_ms);
        return u;
    }
    return s_next_fresh (self, who, sink, now_ms);
}

int lease_ack (lease_t *self, uint64_t id)
{
    if (!self)
        return -1;
    if (id == 0 || id > self->n_units)
        return -1;
    uint64_t i = id - 1;
    if (s_bit (self, i))
        return 0;
    s_set_bit (self, i);
    lease_unit_t *u = s_find (self, id);
    lease_unit_t shape;
    if (!u) {
        /* Never issued by this book (an Ack for its predecessor's lease):
         * the fresh cursor skips it. */
        s_shape (self, i, &shape);
        u = &shape;
    } else {
        if (u->state == LEASE_ISSUED)
            s_unissue (self, u);
        /* A queued unit (expired lease, results arrived after all) is done
         * too; lease_next drops it from the FIFO. */
        u->state = LEASE_DONE;
        self->n_act_done++;
    }
    self->n_done++;
    self->done_episodes += u->episode_count;
    if (self->n_act_done >= LEASE_SWEEP_MIN && 2 * self->n_act_done > self->n_act)
        s_sweep (self);
    return 1;
}

int lease_fail (lease_t *self, uint64_t id)
{
    if (!self)
        return -1;
    if (id == 0 || id > self->n_units)
        return -1;
    lease_unit_t *u = s_find (self, id);
    if (!u || u->state != LEASE_ISSUED)
        return 0;
    u->errors++;
    s_requeue_unit (self, u);
    return (int) u->errors;
}

size_t lease_expire (lease_t *self, int64_t now_ms)
{
    if (!self)
        return 0;
    if (self->n_issued == 0 || now_ms < self->min_deadline)
        return 0;
    size_t n = 0;
    int64_t next = INT64_MAX;
    for (size_t r = 0; r < self->n_act; r++) {
        lease_unit_t *u = &self->act[r];
        if (u->state != LEASE_ISSUED)
            continue;
        if (u->deadline_ms <= now_ms && s_requeue_unit (self, u))
            n++;
        else if (u->deadline_ms < next)
            next = u->deadline_ms;
    }
    self->min_deadline = next;
    return n;
}

size_t lease_requeue (lease_t *self, uint64_t id)
{
    if (!self || id == 0 || id > self->n_units)
        return 0;
    lease_unit_t *u = s_find (self, id);
    return u && u->state == LEASE_ISSUED ? (size_t) s_requeue_unit (self, u) : 0;
}

size_t lease_requeue_holder (lease_t *self, const char *holder)
{
    if (!self)
        return 0;
    size_t n = 0;
    const char *who = holder ? holder : "";
    if (self->n_issued == 0)
        return 0;
    for (size_t r = 0; r < self->n_act; r++)
        if (self->act[r].state == LEASE_ISSUED && s_is_holder (&self->act[r], who))
            n += (size_t) s_requeue_unit (self, &self->act[r]);
    return n;
}

size_t lease_requeue_sink (lease_t *self, int sink)
{
    if (!self)
        return 0;
    if (!s_sink_ok (sink) || self->sink_issued[sink] == 0)
        return 0;
    size_t n = 0;
    for (size_t r = 0; r < self->n_act; r++)
        if (self->act[r].state == LEASE_ISSUED && self->act[r].sink == sink)
            n += (size_t) s_requeue_unit (self, &self->act[r]);
    return n;
}

size_t lease_sink_issued (const lease_t *self, int sink)
{
    return self && s_sink_ok (sink) ? self->sink_issued[sink] : 0;
}

const lease_unit_t *lease_get (lease_t *self, uint64_t id)
{
    if (!self)
        return NULL;
    if (id == 0 || id > self->n_units)
        return NULL;
    const lease_unit_t *u = s_find (self, id);
    if (u)
        return u;
    memset (&self->scratch, 0, sizeof self->scratch);
    s_shape (self, id - 1, &self->scratch);
    self->scratch.state = s_bit (self, id - 1) ? LEASE_DONE : LEASE_QUEUED;
    self->scratch.sink = -1;
    return &self->scratch;
}

size_t lease_total (const lease_t *self)
{
    return self ? (size_t) (self->n_units - self->n_skipped) : 0;
}
size_t lease_done (const lease_t *self) { return self ? (size_t) self->n_done : 0; }
size_t lease_issued (const lease_t *self) { return self ? self->n_issued : 0; }

size_t lease_queued (const lease_t *self)
{
    return lease_total (self) - lease_done (self) - lease_issued (self);
}

uint64_t lease_total_episodes (const lease_t *self)
{
    if (!self)
        return 0;
    uint64_t n_pairs = self->n_units / self->units_per_pair;
    return n_pairs * self->episodes - self->skipped_episodes;
}

uint64_t lease_done_episodes (const lease_t *self) { return self ? self->done_episodes : 0; }
