/*
 * sinks.h - a worker's PUSH sockets to the collectors, one per endpoint.
 *
 * Each work unit names the collector its results go to (the broker spreads
 * units over every registered collector), so a worker pushes to several
 * endpoints over a study. The set connects a socket the first time an
 * endpoint is named and keeps it for later units (ZeroMQ reconnects it if
 * the collector restarts, and delivers what was queued meanwhile); beyond
 * SINKS_MAX endpoints the least recently used socket is closed.
 *
 * Owned by the worker's main thread; not thread-safe.
 */
#ifndef RESIL_SINKS_H
#define RESIL_SINKS_H

#include "trust.h"

#include <czmq.h>

#define SINKS_MAX 16

typedef struct sinks_t sinks_t;

/* An empty set whose sockets linger linger_ms on close and are secured
 * with trust (borrowed; it must outlive the set). NULL on allocation
 * failure. Caller owns the result. */
sinks_t *sinks_new (int linger_ms, const trust_t *trust);
void sinks_destroy (sinks_t **self_p);

/* The PUSH socket to the collector at endpoint whose CURVE key is key (""
 * when it runs unsecured), connected now if none is: a collector restarted
 * on the same endpoint with another key gets a socket of its own. Returns
 * NULL when it cannot be connected (not a ZeroMQ endpoint, a keyed
 * collector and no certificate here, or no memory). The socket is owned by
 * the set and valid until the next sinks_get. */
zsock_t *sinks_get (sinks_t *self, const char *endpoint, const char *key);

/* Sets every socket's linger (0 when leaving: whatever is still queued is
 * for units the broker reissues). */
void sinks_set_linger (sinks_t *self, int linger_ms);

#endif
