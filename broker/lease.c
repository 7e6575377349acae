/*
 * lease.c - the broker's book of work units and their leases (lease.h).
 *
 * Units live in one array in id order (looked up by binary search). Fresh units are issued in
 * order through a cursor; units that come back (expired, dead worker,
 * worker error) go on a FIFO of indexes that is served first, so a unit
 * that was unlucky does not wait behind the whole remaining study.
 */
#include "lease.h"
#include "vec.h"

#include <stdlib.h>
#include <string.h>

struct lease_t {
    int64_t lease_ms;
    lease_unit_t *units;
    size_t n_units, cap_units;
    size_t next_fresh;      /* index of the next never-issued unit */
    size_t *requeue;        /* FIFO of unit indexes waiting to be reissued */
    size_t rq_head, rq_len, rq_cap;
    size_t n_done, n_issued;
    uint64_t done_episodes;
};

lease_t *lease_new (int64_t lease_ms)
{
    lease_t *self = calloc (1, sizeof *self);
    if (!self)
        return NULL;
    self->lease_ms = lease_ms > 0 ? lease_ms : 1;
    return self;
}

void lease_destroy (lease_t **self_p)
{
    if (!self_p || !*self_p)
        return;
    lease_t *self = *self_p;
    free (self->units);
    free (self->requeue);
    free (self);
    *self_p = NULL;
}

int lease_add (lease_t *self, uint64_t id, uint32_t event, uint32_t config,
               uint32_t episode_start, uint32_t episode_count)
{
    if (id == 0 || (self->n_units > 0 && id <= self->units[self->n_units - 1].id))
        return -1;
    if (VEC_RESERVE (self->units, self->cap_units, self->n_units + 1) != 0)
        return -1;
    lease_unit_t *u = &self->units[self->n_units];
    memset (u, 0, sizeof *u);
    u->id = id;
    u->event = event;
    u->config = config;
    u->episode_start = episode_start;
    u->episode_count = episode_count;
    u->state = LEASE_QUEUED;
    self->n_units++;
    return 0;
}

/* Index of the unit with this id (binary search: ids increase with the
 * index), or -1. */
static ptrdiff_t s_find (const lease_t *self, uint64_t id)
{
    size_t lo = 0, hi = self->n_units;
    while (lo < hi) {
        size_t mid = lo + (hi - lo) / 2;
        if (self->units[mid].id < id)
            lo = mid + 1;
        else
            hi = mid;
    }
    if (lo < self->n_units && self->units[lo].id == id)
        return (ptrdiff_t) lo;
    return -1;
}

/* Appends a unit index to the requeue FIFO (a ring buffer). */
static int s_rq_push (lease_t *self, size_t idx)
{
    if (self->rq_len == self->rq_cap
        && VEC_RING_GROW (self->requeue, self->rq_cap, self->rq_head) != 0)
        return -1;
    self->requeue[(self->rq_head + self->rq_len) % self->rq_cap] = idx;
    self->rq_len++;
    return 0;
}

/* Removes the FIFO element at position pos (0 = head), keeping order. */
static size_t s_rq_take (lease_t *self, size_t pos)
{
    size_t cap = self->rq_cap;
    size_t idx = self->requeue[(self->rq_head + pos) % cap];
    for (size_t i = pos; i + 1 < self->rq_len; i++)
        self->requeue[(self->rq_head + i) % cap] =
            self->requeue[(self->rq_head + i + 1) % cap];
    self->rq_len--;
    return idx;
}

/* Puts an issued unit back on the queue. If the FIFO cannot grow the unit
 * stays issued and simply expires again later, which loses nothing. */
static int s_requeue_unit (lease_t *self, size_t idx)
{
    lease_unit_t *u = &self->units[idx];
    if (u->state != LEASE_ISSUED)
        return 0;
    if (s_rq_push (self, idx) != 0)
        return 0;
    u->state = LEASE_QUEUED;
    self->n_issued--;
    return 1;
}

static void s_issue (lease_t *self, lease_unit_t *u, const char *holder,
                   int64_t now_ms)
{
    u->state = LEASE_ISSUED;
    u->attempt++;
    u->deadline_ms = now_ms + self->lease_ms;
    size_t n = holder ? strlen (holder) : 0;
    if (n >= sizeof u->holder)
        n = sizeof u->holder - 1;
    memcpy (u->holder, holder ? holder : "", n);
    u->holder[n] = '\0';
    self->n_issued++;
}

const lease_unit_t *lease_next (lease_t *self, const char *holder,
                                int64_t now_ms)
{
    const char *who = holder ? holder : "";
    /* Drop requeued entries that were acknowledged meanwhile (a late Ack
     * from the worker whose lease had expired). */
    for (size_t pos = 0; pos < self->rq_len;) {
        size_t idx = self->requeue[(self->rq_head + pos) % self->rq_cap];
        if (self->units[idx].state != LEASE_QUEUED)
            s_rq_take (self, pos);
        else
            pos++;
    }
    if (self->rq_len > 0) {
        size_t pick = 0;
        for (size_t pos = 0; pos < self->rq_len; pos++) {
            size_t idx = self->requeue[(self->rq_head + pos) % self->rq_cap];
            if (strncmp (self->units[idx].holder, who, sizeof self->units[idx].holder) != 0) {
                pick = pos;
                break;
            }
        }
        /* With no other candidate, take the head: going back to the same
         * worker is better than leaving the unit unworked. Fresh units are
         * still served before a unit this worker already failed to finish. */
        size_t idx = self->requeue[(self->rq_head + pick) % self->rq_cap];
        if (strncmp (self->units[idx].holder, who, sizeof self->units[idx].holder) == 0
            && self->next_fresh < self->n_units)
            goto fresh;
        s_rq_take (self, pick);
        s_issue (self, &self->units[idx], who, now_ms);
        return &self->units[idx];
    }
fresh:
    while (self->next_fresh < self->n_units) {
        lease_unit_t *u = &self->units[self->next_fresh++];
        if (u->state != LEASE_QUEUED)
            continue;
        s_issue (self, u, who, now_ms);
        return u;
    }
    /* Only units this holder held before are left. */
    if (self->rq_len > 0) {
        size_t idx = s_rq_take (self, 0);
        s_issue (self, &self->units[idx], who, now_ms);
        return &self->units[idx];
    }
    return NULL;
}

int lease_ack (lease_t *self, uint64_t id)
{
    ptrdiff_t i = s_find (self, id);
    if (i < 0)
        return -1;
    lease_unit_t *u = &self->units[i];
    if (u->state == LEASE_DONE)
        return 0;
    if (u->state == LEASE_ISSUED)
        self->n_issued--;
    /* A queued unit (expired lease, results arrived after all) is done too;
     * lease_next skips it and removes it from the FIFO. */
    u->state = LEASE_DONE;
    self->n_done++;
    self->done_episodes += u->episode_count;
    return 1;
}

int lease_fail (lease_t *self, uint64_t id)
{
    ptrdiff_t i = s_find (self, id);
    if (i < 0)
        return -1;
    lease_unit_t *u = &self->units[i];
    if (u->state != LEASE_ISSUED)
        return 0;
    u->errors++;
    s_requeue_unit (self, (size_t) i);
    return (int) u->errors;
}

size_t lease_expire (lease_t *self, int64_t now_ms)
{
    size_t n = 0;
    if (self->n_issued == 0)
        return 0;
    for (size_t i = 0; i < self->n_units; i++)
        if (self->units[i].state == LEASE_ISSUED
            && self->units[i].deadline_ms <= now_ms)
            n += (size_t) s_requeue_unit (self, i);
    return n;
}

size_t lease_requeue_holder (lease_t *self, const char *holder)
{
    size_t n = 0;
    const char *who = holder ? holder : "";
    if (self->n_issued == 0)
        return 0;
    for (size_t i = 0; i < self->n_units; i++)
        if (self->units[i].state == LEASE_ISSUED
            && strncmp (self->units[i].holder, who, sizeof self->units[i].holder) == 0)
            n += (size_t) s_requeue_unit (self, i);
    return n;
}

const lease_unit_t *lease_get (const lease_t *self, uint64_t id)
{
    ptrdiff_t i = s_find (self, id);
    return i < 0 ? NULL : &self->units[i];
}

size_t lease_total (const lease_t *self) { return self->n_units; }
size_t lease_done (const lease_t *self) { return self->n_done; }
size_t lease_issued (const lease_t *self) { return self->n_issued; }

size_t lease_queued (const lease_t *self)
{
    return self->n_units - self->n_done - self->n_issued;
}

uint64_t lease_done_episodes (const lease_t *self)
{
    return self->done_episodes;
}
