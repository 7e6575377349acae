/*
 * trust.c - CURVE certificates, the ZAP handler and lease tokens (trust.h).
 */
#include "trust.h"

#include "errmsg.h"

#include <arpa/inet.h>
#include <errno.h>
#include <netinet/in.h>
#include <openssl/crypto.h>
#include <openssl/hmac.h>
#include <openssl/rand.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

/* The ZAP domain of every secured server socket. */
#define TRUST_DOMAIN "resil"
/* The certificate metadata field that names a program's role. */
#define TRUST_META_ROLE "role"

struct trust_t {
    zcert_t *cert;            /* own certificate; NULL = unsecured */
    zcert_t *broker;          /* the broker's public certificate, if given */
    zactor_t *auth;           /* zauth, when an allow-list is given */
    bool insecure;
};

static const char *const s_role_names[] = {"none",   "broker",   "collector",
                                           "worker", "operator", "any"};

const char *trust_role_name (trust_role_t role)
{
    return (unsigned) role < sizeof s_role_names / sizeof s_role_names[0] ? s_role_names[role]
                                                                         : "none";
}

trust_role_t trust_role_from_name (const char *name)
{
    for (int r = TRUST_ROLE_BROKER; r <= TRUST_ROLE_OPERATOR; r++)
        if (name && strcmp (name, s_role_names[r]) == 0)
            return (trust_role_t) r;
    return TRUST_ROLE_NONE;
}

/* A certificate file that exists and is a regular file; zcert_load itself
 * says nothing about why it failed. */
static zcert_t *s_load (const char *path, const char *what, char *err, size_t err_len)
{
    struct stat st;
    if (stat (path, &st) != 0) {
        err_set (err, err_len, "%s %s: %s", what, path, strerror (errno));
        return NULL;
    }
    if (!S_ISREG (st.st_mode)) {
        err_set (err, err_len, "%s %s is not a regular file", what, path);
        return NULL;
    }
    zcert_t *c = zcert_load (path);
    if (!c)
        err_set (err, err_len, "%s %s is not a CURVE certificate (write one with resil keygen)",
                 what, path);
    return c;
}

static bool s_has_secret (zcert_t *c)
{
    static const uint8_t zero[32] = {0};
    return memcmp (zcert_secret_key (c), zero, 32) != 0;
}

trust_t *trust_new (const trust_args_t *args, trust_role_t self_role, char *err,
                    size_t err_len)
{
    trust_args_t none = {0};
    if (!args)
        args = &none;
    trust_t *self = calloc (1, sizeof *self);
    if (!self) {
        err_set (err, err_len, "out of memory");
        return NULL;
    }
    self->insecure = args->insecure;
    if (!args->cert) {
        if (args->allow || args->broker_key) {
            err_set (err, err_len, "%s given without --cert: a program's own certificate "
                     "is needed to use keys", args->allow ? "--allow" : "--broker-key");
            goto fail;
        }
        return self;
    }
    if (!zsys_has_curve ()) {
        err_set (err, err_len, "this libzmq has no CURVE support");
        goto fail;
    }
    self->cert = s_load (args->cert, "certificate", err, err_len);
    if (!self->cert)
        goto fail;
    if (!s_has_secret (self->cert)) {
        err_set (err, err_len, "certificate %s holds no secret key: give the program its "
                 "NAME.key_secret file, not the public NAME.key", args->cert);
        goto fail;
    }
    trust_role_t got = trust_role_from_name (zcert_meta (self->cert, TRUST_META_ROLE));
    if (got != self_role) {
        err_set (err, err_len, "certificate %s is for role \"%s\", this program is a %s",
                 args->cert, zcert_meta (self->cert, TRUST_META_ROLE)
                                 ? zcert_meta (self->cert, TRUST_META_ROLE) : "",
                 trust_role_name (self_role));
        goto fail;
    }
    if (args->broker_key) {
        self->broker = s_load (args->broker_key, "broker key", err, err_len);
        if (!self->broker)
            goto fail;
    }
    if (args->allow) {
        struct stat st;
        if (stat (args->allow, &st) != 0 || !S_ISDIR (st.st_mode)) {
            err_set (err, err_len, "allow-list %s is not a directory", args->allow);
            goto fail;
        }
        self->auth = zactor_new (zauth, NULL);
        if (self->auth && getenv ("RESIL_ZAUTH_VERBOSE")) {
            zstr_sendx (self->auth, "VERBOSE", NULL);
            zsock_wait (self->auth);
        }
        if (!self->auth || zstr_sendx (self->auth, "CURVE", args->allow, NULL) != 0
            || zsock_wait (self->auth) != 0) {
            err_set (err, err_len, "cannot start the authenticator for %s", args->allow);
            goto fail;
        }
    }
    return self;
fail:
    trust_destroy (&self);
    return NULL;
}

void trust_destroy (trust_t **self_p)
{
    if (!self_p || !*self_p)
        return;
    trust_t *self = *self_p;
    zactor_destroy (&self->auth);
    zcert_destroy (&self->cert);
    zcert_destroy (&self->broker);
    free (self);
    *self_p = NULL;
}

bool trust_secured (const trust_t *self)
{
    return self && self->cert;
}

const char *trust_public_txt (const trust_t *self)
{
    return trust_secured (self) ? zcert_public_txt (self->cert) : "";
}

bool trust_option (trust_args_t *args, int code, const char *arg)
{
    switch (code) {
    case TRUST_OPT_CERT: args->cert = arg; return true;
    case TRUST_OPT_ALLOW: args->allow = arg; return true;
    case TRUST_OPT_BROKER_KEY: args->broker_key = arg; return true;
    case TRUST_OPT_INSECURE: args->insecure = true; return true;
    default: return false;
    }
}

bool trust_endpoint_local (const char *ep)
{
    if (!ep)
        return false;
    if (strncmp (ep, "ipc://", 6) == 0 || strncmp (ep, "inproc://", 9) == 0)
        return true;
    if (strncmp (ep, "tcp://", 6) != 0 || strchr (ep, ';'))
        return false; /* ';' names a source address: not a bind */
    /* The host is what comes before the last ':' (the port). */
    const char *h = ep + 6, *colon = strrchr (h, ':');
    if (!colon || colon == h || (size_t) (colon - h) >= 64)
        return false;
    char host[64];
    memcpy (host, h, (size_t) (colon - h));
    host[colon - h] = '\0';
    if (strcmp (host, "localhost") == 0 || strcmp (host, "lo") == 0)
        return true;
    struct in_addr v4;
    if (inet_pton (AF_INET, host, &v4) == 1)
        return (ntohl (v4.s_addr) >> 24) == 127;
    size_t n = strlen (host);
    if (n > 2 && host[0] == '[' && host[n - 1] == ']') {
        host[n - 1] = '\0';
        struct in6_addr v6;
        return inet_pton (AF_INET6, host + 1, &v6) == 1 && IN6_IS_ADDR_LOOPBACK (&v6);
    }
    return false;
}

int trust_server (const trust_t *self, zsock_t *sock, const char *endpoint, char *err,
                  size_t err_len)
{
    if (!trust_secured (self)) {
        if (self && self->insecure)
            return 0;
        if (trust_endpoint_local (endpoint))
            return 0;
        return err_fail (err, err_len,
                         "refusing to bind %s without keys: anyone who can reach it could "
                         "join the study (give --cert and --allow, or --insecure)",
                         endpoint ? endpoint : "(none)");
    }
    if (!self->auth)
        return err_fail (err, err_len, "binding %s needs --allow, the directory of the "
                         "public certificates let in", endpoint ? endpoint : "(none)");
    if (!sock)
        return 0; /* only asked whether it may */
    zcert_apply (self->cert, sock);
    zsock_set_curve_server (sock, 1);
    zsock_set_zap_domain (sock, TRUST_DOMAIN);
    return 0;
}

int trust_client (const trust_t *self, zsock_t *sock, const char *server_key, char *err,
                  size_t err_len)
{
    bool have = server_key && *server_key;
    if (!trust_secured (self)) {
        if (have)
            return err_fail (err, err_len, "the server has a CURVE key and this program has "
                             "no certificate (--cert)");
        return 0;
    }
    if (!have) {
        if (!self->broker)
            return err_fail (err, err_len, "a secured program needs --broker-key, the "
                             "broker's public certificate");
        server_key = zcert_public_txt (self->broker);
    }
    if (strlen (server_key) != TRUST_KEY_TXT)
        return err_fail (err, err_len, "server key \"%.48s\" is not a Z85 CURVE key",
                         server_key);
    zcert_apply (self->cert, sock);
    zsock_set_curve_serverkey (sock, server_key);
    return 0;
}

trust_role_t trust_peer (const trust_t *self, zframe_t *frame, char *key)
{
    key[0] = '\0';
    if (!trust_secured (self))
        return TRUST_ROLE_ANY;
    const char *id = frame ? zframe_meta (frame, "User-Id") : NULL;
    if (!id || strlen (id) != TRUST_KEY_TXT)
        return TRUST_ROLE_NONE;
    memcpy (key, id, TRUST_KEY_TXT + 1);
    return trust_role_from_name (zframe_meta (frame, TRUST_META_ROLE));
}

/* ---- Lease tokens -------------------------------------------------------- */

static void s_put_u64 (uint8_t *p, uint64_t v)
{
    for (int i = 0; i < 8; i++)
        p[i] = (uint8_t) (v >> (8 * i));
}

static size_t s_put_str (uint8_t *p, const char *s, size_t max)
{
    size_t n = s ? strlen (s) : 0;
    if (n > max)
        n = max;
    s_put_u64 (p, n);
    if (n)
        memcpy (p + 8, s, n);
    return 8 + n;
}

int trust_token (const uint8_t secret[TRUST_SECRET_LEN], const trust_lease_t *l,
                 uint8_t token[TRUST_TOKEN_LEN])
{
    /* Length-prefixed strings and fixed-width integers: no two leases
     * serialize alike. Study ids and keys are short; longer ones are cut
     * (and then cannot match the broker's, which never cuts them). */
    uint8_t buf[8 + 128 + 8 + 4 * 8 + 8 + 64];
    size_t n = s_put_str (buf, l->study_id, 128);
    s_put_u64 (buf + n, l->unit_id);
    n += 8;
    uint32_t v[4] = {l->event, l->config, l->episode_start, l->episode_count};
    for (int i = 0; i < 4; i++, n += 8)
        s_put_u64 (buf + n, v[i]);
    n += s_put_str (buf + n, l->worker_key, 64);
    unsigned int out = 0;
    if (!HMAC (EVP_sha256 (), secret, TRUST_SECRET_LEN, buf, n, token, &out)
        || out != TRUST_TOKEN_LEN)
        return -1;
    return 0;
}

bool trust_token_ok (const uint8_t secret[TRUST_SECRET_LEN], const trust_lease_t *l,
                     const uint8_t *token, size_t len)
{
    uint8_t want[TRUST_TOKEN_LEN];
    if (!token || len != TRUST_TOKEN_LEN || trust_token (secret, l, want) != 0)
        return false;
    return CRYPTO_memcmp (want, token, TRUST_TOKEN_LEN) == 0;
}

int trust_secret_load (const char *path, uint8_t secret[TRUST_SECRET_LEN], char *err,
                       size_t err_len)
{
    struct stat st;
    if (stat (path, &st) != 0)
        return err_fail (err, err_len, "lease secret %s: %s", path, strerror (errno));
    if (!S_ISREG (st.st_mode) || (st.st_mode & 077))
        return err_fail (err, err_len, "lease secret %s must be a regular file only its owner "
                         "can read (chmod 600)", path);
    FILE *f = fopen (path, "r");
    if (!f)
        return err_fail (err, err_len, "lease secret %s: %s", path, strerror (errno));
    char text[2 * TRUST_SECRET_LEN + 3] = "";
    size_t n = fread (text, 1, sizeof text - 1, f);
    fclose (f);
    text[n] = '\0';
    text[strcspn (text, "\r\n")] = '\0';
    if (strlen (text) != 2 * TRUST_SECRET_LEN
        || strspn (text, "0123456789abcdefABCDEF") != 2 * TRUST_SECRET_LEN)
        return err_fail (err, err_len, "lease secret %s must hold 64 hex digits", path);
    for (size_t i = 0; i < TRUST_SECRET_LEN; i++) {
        unsigned v;
        sscanf (text + 2 * i, "%2x", &v);
        secret[i] = (uint8_t) v;
    }
    return 0;
}

int trust_random (uint8_t *buf, size_t n)
{
    return RAND_bytes (buf, (int) n) == 1 ? 0 : -1;
}

int trust_keygen (const char *dir, const char *name, trust_role_t role, char *err,
                  size_t err_len)
{
    if (role < TRUST_ROLE_BROKER || role > TRUST_ROLE_OPERATOR)
        return err_fail (err, err_len, "a certificate is for a broker, a collector or a worker");
    if (!name || !*name || strchr (name, '/') || name[0] == '.')
        return err_fail (err, err_len, "certificate name \"%s\" must be a plain file name",
                         name ? name : "");
    char pub[4096], sec[4096 + 8];
    if (snprintf (pub, sizeof pub, "%s/%s.key", dir, name) >= (int) sizeof pub)
        return err_fail (err, err_len, "path too long");
    snprintf (sec, sizeof sec, "%s_secret", pub);
    if (access (pub, F_OK) == 0 || access (sec, F_OK) == 0)
        return err_fail (err, err_len, "%s already exists; remove it first to replace it", pub);
    if (zsys_dir_create ("%s", dir) != 0)
        return err_fail (err, err_len, "cannot create %s: %s", dir, strerror (errno));
    zcert_t *c = zcert_new ();
    if (!c)
        return err_fail (err, err_len, "cannot make a key pair (no CURVE in libzmq?)");
    zcert_set_meta (c, TRUST_META_ROLE, "%s", trust_role_name (role));
    zcert_set_meta (c, "name", "%s", name);
    /* The secret file must never be readable by others, not even briefly. */
    mode_t old = umask (077);
    int rc = zcert_save (c, pub);
    umask (old);
    zcert_destroy (&c);
    if (rc != 0)
        return err_fail (err, err_len, "cannot write %s: %s", pub, strerror (errno));
    if (chmod (pub, 0644) != 0)
        return err_fail (err, err_len, "cannot make %s readable: %s", pub, strerror (errno));
    return 0;
}
