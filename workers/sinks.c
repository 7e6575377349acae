/*
 * sinks.c - a worker's PUSH sockets to the collectors (sinks.h).
 */
#include "sinks.h"

#include "log.h"

#include <stdint.h>
#include <stdlib.h>
#include <string.h>

/* A result that cannot be queued within this long is reported undelivered
 * (the broker's lease reissues the unit). */
#define SINKS_SNDTIMEO_MS 10000

typedef struct {
    char endpoint[256];
    char key[TRUST_KEY_TXT + 1];
    zsock_t *push;
    uint64_t used;            /* the set's clock at the last sinks_get */
} sink_t;

struct sinks_t {
    sink_t sink[SINKS_MAX];
    size_t n;
    uint64_t clock;
    int linger_ms;
    const trust_t *trust;
};

sinks_t *sinks_new (int linger_ms, const trust_t *trust)
{
    sinks_t *self = calloc (1, sizeof *self);
    if (self) {
        self->linger_ms = linger_ms;
        self->trust = trust;
    }
    return self;
}

void sinks_destroy (sinks_t **self_p)
{
    if (!self_p || !*self_p)
        return;
    sinks_t *self = *self_p;
    for (size_t i = 0; i < self->n; i++)
        zsock_destroy (&self->sink[i].push);
    free (self);
    *self_p = NULL;
}

zsock_t *sinks_get (sinks_t *self, const char *endpoint, const char *key)
{
    if (!endpoint || !*endpoint || strlen (endpoint) >= sizeof self->sink[0].endpoint)
        return NULL;
    if (!key)
        key = "";
    if (strlen (key) >= sizeof self->sink[0].key)
        return NULL;
    self->clock++;
    for (size_t i = 0; i < self->n; i++)
        if (strcmp (self->sink[i].endpoint, endpoint) == 0 && strcmp (self->sink[i].key, key) == 0) {
            self->sink[i].used = self->clock;
            return self->sink[i].push;
        }
    zsock_t *push = zsock_new (ZMQ_PUSH);
    if (!push)
        return NULL;
    zsock_set_linger (push, self->linger_ms);
    zsock_set_sndtimeo (push, SINKS_SNDTIMEO_MS);
    char err[256];
    if (trust_client (self->trust, push, key, err, sizeof err) != 0) {
        log_error ("cannot secure the link to the collector", "endpoint=%s reason=\"%s\"",
                   endpoint, err);
        zsock_destroy (&push);
        return NULL;
    }
    if (zsock_connect (push, "%s", endpoint) != 0) {
        log_error ("cannot connect to the collector", "endpoint=%s", endpoint);
        zsock_destroy (&push);
        return NULL;
    }
    size_t slot = self->n;
    if (slot == SINKS_MAX) {
        slot = 0;
        for (size_t i = 1; i < self->n; i++)
            if (self->sink[i].used < self->sink[slot].used)
                slot = i;
        log_info ("closing the least recently used collector socket", "endpoint=%s",
                  self->sink[slot].endpoint);
        zsock_destroy (&self->sink[slot].push);
    }
    else
        self->n++;
    sink_t *s = &self->sink[slot];
    snprintf (s->endpoint, sizeof s->endpoint, "%s", endpoint);
    snprintf (s->key, sizeof s->key, "%s", key);
    s->push = push;
    s->used = self->clock;
    log_info ("collector connected", "endpoint=%s", endpoint);
    return push;
}

void sinks_set_linger (sinks_t *self, int linger_ms)
{
    self->linger_ms = linger_ms;
    for (size_t i = 0; i < self->n; i++)
        zsock_set_linger (self->sink[i].push, linger_ms);
}
