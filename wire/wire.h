/*
 * wire.h - the one place the wire protocol is defined in C: its version,
 * envelope packing and checking, and the compiled-study blob that workers
 * fetch from the broker by content hash (docs/protocol.md).
 *
 * Every ZeroMQ message payload is one serialized resil.Envelope (on a
 * ROUTER socket it is preceded by the peer's routing id). wire_unpack is the
 * only door into a program: whatever it refuses is logged and dropped by the
 * caller, so a corrupt or foreign message can never crash a program.
 */
#ifndef RESIL_WIRE_H
#define RESIL_WIRE_H

#include "area.h"
#include "study.h"
#include "resil.pb-c.h"

#include <czmq.h>
#include <stddef.h>
#include <stdint.h>

/* protobuf-c declares string fields `char *` although packing only reads
 * them; this is the one place a borrowed const string is put into one. */
static inline char *wire_str (const char *s)
{
    return (char *) (uintptr_t) s;
}

/* The same for a borrowed const bytes field. */
static inline uint8_t *wire_bytes (const uint8_t *b)
{
    return (uint8_t *) (uintptr_t) b;
}

/* Protocol version carried in every Envelope. Defined here and only here. */
#define RESIL_PROTOCOL_VERSION 4

/* Largest BlobChunk payload a broker serves and a worker asks for. */
#define WIRE_CHUNK_MAX (1024u * 1024u)

/* The largest message each socket takes (ZMQ_MAXMSGSIZE; a peer that sends
 * more is disconnected by libzmq before the bytes are held): what peers
 * send the broker (Hello, BlobRequest, Credit, Ack, Error: small); what the
 * broker sends (a BlobChunk and its envelope at most); a UnitResult (a
 * worker reports a unit whose result is larger as failed, naming the limit,
 * rather than send it). */
#define WIRE_MAX_TO_BROKER (1024 * 1024)
#define WIRE_MAX_FROM_BROKER (WIRE_CHUNK_MAX + 64 * 1024)
#define WIRE_MAX_RESULT (64 * 1024 * 1024)

/* Liveness: a peer not heard from for this many heartbeats is dead. */
#define WIRE_LIVENESS 3

/* The heartbeat interval every program uses unless told otherwise, ms. */
#define WIRE_HEARTBEAT_MS 1000u

/* The longest wait between two reconnects of a worker or a collector whose
 * broker is silent (Paranoid Pirate back-off doubles up to it). A broker
 * that may have peers between reconnects when its study ends waits this
 * long for them to come back and hear Bye (broker.c, s_release_peers). */
#define WIRE_RECONNECT_MAX_MS 32000u

/* The next wait of an exponential back-off (Paranoid Pirate reconnects,
 * database retries): twice ms, at most max_ms. */
static inline uint32_t wire_backoff_next (uint32_t ms, uint32_t max_ms)
{
    return ms > max_ms / 2 ? max_ms : ms * 2;
}

/* Error.code values. */
enum {
    WIRE_ERR_BAD_MESSAGE = 1,  /* refused by wire_unpack or unexpected here */
    WIRE_ERR_UNKNOWN_PEER = 2, /* broker: say Hello first (e.g. broker restarted) */
    WIRE_ERR_BLOB = 3,         /* unknown blob hash or bad chunk request */
    WIRE_ERR_UNIT = 4,         /* unit for an unknown blob, event or config */
    WIRE_ERR_ENGINE = 5,       /* the engine failed on the unit */
    WIRE_ERR_FULL = 6,         /* broker: no room for another collector */
    WIRE_ERR_DENIED = 7        /* the sender's certificate does not allow it */
};

/* Serializes env into a new frame, stamping RESIL_PROTOCOL_VERSION whatever
 * env->version says (env itself is not modified). Returns NULL only on
 * allocation failure. Caller owns the frame. */
zframe_t *wire_pack (const Resil__Envelope *env);

/* Decodes and checks one frame. Returns NULL and writes the reason to err
 * when the bytes do not decode as an Envelope, the version is missing or not
 * RESIL_PROTOCOL_VERSION ("protocol version 7 not supported (this build
 * speaks 1)"), or the envelope has no body. The frame is only read (the
 * caller still owns it). Caller owns the result: wire_free it. */
Resil__Envelope *wire_unpack (zframe_t *frame, char *err, size_t err_len);

/* Frees an envelope returned by wire_unpack. Safe on NULL. */
void wire_free (Resil__Envelope *env);

/* Name of the envelope's body for logs ("hello", "work", ...; "none"). */
const char *wire_body_name (const Resil__Envelope *env);

/* Packs env and sends it as a single-frame message (DEALER, PUSH). Returns 0,
 * or -1 when the send failed (interrupted, timed out, no route). */
int wire_send (zsock_t *sock, const Resil__Envelope *env);

/* Sends env on a ROUTER socket to the peer with routing id `to` (not taken
 * over; the caller keeps it). Returns 0 or -1 (e.g. EHOSTUNREACH with
 * ZMQ_ROUTER_MANDATORY when the peer is gone). */
int wire_send_to (zsock_t *router, zframe_t *to, const Resil__Envelope *env);

/* Serializes a compiled study (the resolved study, its area and its events)
 * into the blob workers fetch, and its SHA-256 into hash. The serialization
 * is deterministic: the same inputs give the same bytes and hash. On success
 * the caller owns *blob (free()). Returns 0, or -1 with a reason in err
 * (arrays inconsistent with the counts, allocation failure). */
int wire_study_pack (const study_t *s, const area_t *a, const event_t *ev,
                     uint32_t n_ev, uint8_t **blob, size_t *len,
                     uint8_t hash[32], char *err, size_t err_len);

/* Rebuilds what wire_study_pack read, exactly: *s (previous contents are not
 * freed; release with study_clear), a new *a (area_destroy) and a new array
 * of *n_ev events (event_free each, then free the array). Returns 0, or -1
 * with a reason in err when the blob does not decode or its arrays are
 * inconsistent; nothing is allocated then. */
int wire_study_unpack (const uint8_t *blob, size_t len, study_t *s,
                       area_t **a, event_t **ev, uint32_t *n_ev,
                       char *err, size_t err_len);

/* Frees the per-thread state hashing left in this thread (OpenSSL's error
 * state). Actors call it last, before they signal that they are done: CZMQ
 * actor threads are detached, so OpenSSL's own thread-exit handler could
 * otherwise still be running when the process tears OpenSSL down. */
void wire_thread_stop (void);

/* SHA-256 of len bytes (through libcrypto EVP). Returns 0 or -1. */
int wire_sha256 (const uint8_t *data, size_t len, uint8_t hash[32]);

/* Lower-case hex of the first n bytes of hash into out (2n+1 bytes). */
void wire_hex (const uint8_t *hash, size_t n, char *out);

/* A program's default name towards the broker and in logs: "host:pid". */
void wire_peer_name (char *buf, size_t len);

#endif
