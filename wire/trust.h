/*
 * trust.h - who may speak on the wire (docs/security.md).
 *
 * Two mechanisms, one per question:
 *
 * Who is at the other end of a socket: CURVE (libzmq) with CZMQ's
 * certificates and its ZAP handler (zcert, zauth). Every program has one
 * certificate whose metadata names its role ("broker", "collector",
 * "worker"; `resil keygen` writes them). A server socket (the broker's
 * ROUTER, a collector's PULL) lets in only clients whose public certificate
 * is in its allow-list directory, and zauth hands each message that
 * certificate's metadata, so the receiver reads the sender's role and key
 * off the frame (trust_peer). A program given no certificate runs
 * unsecured, which is refused on anything but a loopback, ipc or inproc
 * endpoint unless the operator says --insecure.
 *
 * Whether a result is one the broker asked for: lease tokens. The broker
 * holds a random secret per run and gives it to each collector in its
 * Welcome (over the CURVE channel when secured); each WorkUnit carries
 * HMAC-SHA256 (secret, study, unit, event, configuration, episode range,
 * worker key), the worker echoes it in its UnitResult, and the collector
 * stores only a result whose token matches what it carries and the key it
 * came from. A forged, replayed-elsewhere or stretched result is refused
 * even from a keyed worker, and even when the study runs unsecured.
 *
 * Ownership: trust_new returns a trust_t the caller destroys; it owns the
 * certificates and the zauth actor (which must outlive the sockets it
 * guards: destroy the trust_t after them).
 */
#ifndef RESIL_TRUST_H
#define RESIL_TRUST_H

#include <czmq.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

typedef struct trust_t trust_t;

typedef enum {
    TRUST_ROLE_NONE = 0,   /* an authenticated peer whose certificate names no known role */
    TRUST_ROLE_BROKER,
    TRUST_ROLE_COLLECTOR,
    TRUST_ROLE_WORKER,
    TRUST_ROLE_OPERATOR,   /* asks a broker for its status (resil status) */
    TRUST_ROLE_ANY         /* unsecured: nobody is authenticated, any role is claimed freely */
} trust_role_t;

/* What a program was given on its command line; every field optional. */
typedef struct {
    const char *cert;       /* its own certificate: the secret file `resil keygen` wrote */
    const char *allow;      /* servers: directory of the public certificates let in */
    const char *broker_key; /* clients: the broker's public certificate file */
    bool insecure;          /* let an unsecured program bind a non-loopback endpoint */
} trust_args_t;

/* Length of the Z85 text of a public key, without its terminating NUL. */
#define TRUST_KEY_TXT 40
/* Length of a lease token and of the broker's lease secret. */
#define TRUST_TOKEN_LEN 32
#define TRUST_SECRET_LEN 32

/* Loads what args name for a program of role `self_role` (its certificate
 * must name that role), and starts the ZAP handler when an allow-list is
 * given. A program with no certificate is unsecured; an allow-list or a
 * broker key without a certificate is refused (a half-secured program would
 * be a surprise). Returns NULL with a reason in err naming the file. */
trust_t *trust_new (const trust_args_t *args, trust_role_t self_role, char *err,
                    size_t err_len);
void trust_destroy (trust_t **self_p);

/* Whether the program has a certificate (its sockets use CURVE). */
bool trust_secured (const trust_t *self);

/* The program's public key as Z85 text, or "" when unsecured. */
const char *trust_public_txt (const trust_t *self);

/* Prepares a socket that will bind endpoint: CURVE server with the
 * program's certificate, its clients checked against the allow-list. An
 * unsecured program may bind only loopback, ipc:// and inproc:// endpoints
 * unless args.insecure. sock NULL only asks whether it may (before the
 * socket exists). Returns 0, or -1 with a reason in err. */
int trust_server (const trust_t *self, zsock_t *sock, const char *endpoint, char *err,
                  size_t err_len);

/* Prepares a socket that will connect to a server whose public key is
 * server_key (Z85 text; NULL or "" = the broker's key from args). Secured:
 * CURVE client with the program's certificate. Unsecured: nothing to do,
 * but a server that has a key cannot be reached without one (-1). */
int trust_client (const trust_t *self, zsock_t *sock, const char *server_key, char *err,
                  size_t err_len);

/* The sender of a received frame: its role from its certificate and its
 * public key (Z85, "" when unsecured) into key (TRUST_KEY_TXT + 1 bytes).
 * TRUST_ROLE_ANY when the program is unsecured. */
trust_role_t trust_peer (const trust_t *self, zframe_t *frame, char *key);

/* The role's name ("broker", ...; "none", "any"). */
const char *trust_role_name (trust_role_t role);
/* The role a certificate names: "broker", "collector" or "worker";
 * TRUST_ROLE_NONE for anything else (NULL included). */
trust_role_t trust_role_from_name (const char *name);

/* What a lease token binds. */
typedef struct {
    const char *study_id;
    uint64_t unit_id;
    uint32_t event, config, episode_start, episode_count;
    const char *worker_key; /* Z85 public key of the worker leased to; "" unsecured */
} trust_lease_t;

/* The token of lease l under secret. Returns 0, or -1 (libcrypto failed). */
int trust_token (const uint8_t secret[TRUST_SECRET_LEN], const trust_lease_t *l,
                 uint8_t token[TRUST_TOKEN_LEN]);

/* Whether token (len bytes) is lease l's under secret (constant time). */
bool trust_token_ok (const uint8_t secret[TRUST_SECRET_LEN], const trust_lease_t *l,
                     const uint8_t *token, size_t len);

/* Reads a lease secret written as 64 hex digits (a trailing newline
 * allowed) from path, which must be a regular file no one else can read.
 * 0, or -1 with a reason in err. */
int trust_secret_load (const char *path, uint8_t secret[TRUST_SECRET_LEN], char *err,
                       size_t err_len);

/* n random bytes from the operating system's generator. Returns 0 or -1. */
int trust_random (uint8_t *buf, size_t n);

/* Writes a new certificate for role into dir as NAME.key (public, for the
 * allow-lists and the clients) and NAME.key_secret (mode 0600, for the
 * program itself). Refuses to overwrite an existing one. Returns 0, or -1
 * with a reason in err. */
int trust_keygen (const char *dir, const char *name, trust_role_t role, char *err,
                  size_t err_len);

/* The command-line options every program shares for its keys: getopt_long
 * entries (put TRUST_LONG_OPTIONS in a struct option array; <getopt.h>)
 * and trust_option, which applies one and says whether it was one. */
enum { TRUST_OPT_CERT = 0x7401, TRUST_OPT_ALLOW, TRUST_OPT_BROKER_KEY, TRUST_OPT_INSECURE };
#define TRUST_LONG_OPTIONS                                          \
    {"cert", required_argument, NULL, TRUST_OPT_CERT},              \
    {"allow", required_argument, NULL, TRUST_OPT_ALLOW},            \
    {"broker-key", required_argument, NULL, TRUST_OPT_BROKER_KEY},  \
    {"insecure", no_argument, NULL, TRUST_OPT_INSECURE}
bool trust_option (trust_args_t *args, int code, const char *arg);

/* Whether endpoint stays on this machine (loopback tcp, ipc, inproc). */
bool trust_endpoint_local (const char *endpoint);

#endif
