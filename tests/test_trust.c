/*
 * test_trust.c - the trust module (wire/trust.h): certificates written by
 * trust_keygen load for their own role only and never overwrite; a public
 * file is refused as a program's own certificate; a half-secured program is
 * refused; unsecured programs bind loopback, ipc and inproc endpoints only
 * (unless insecure); over real tcp sockets a client whose key is in the
 * allow-list gets through and its messages carry its role and key, while a
 * client with a key outside the list and a client with no key at all get
 * nothing; lease tokens match only their own lease under their own secret.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "trust.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

typedef struct {
    char dir[64];   /* the certificates */
    char allow[96]; /* the allow-list: the public files of those let in */
} keys_t;

static void s_path (char *out, size_t len, const char *dir, const char *file)
{
    snprintf (out, len, "%s/%s", dir, file);
}

static int s_setup (void **state)
{
    keys_t *k = calloc (1, sizeof *k);
    snprintf (k->dir, sizeof k->dir, "/tmp/resil-trust-XXXXXX");
    if (!k || !mkdtemp (k->dir))
        return -1;
    snprintf (k->allow, sizeof k->allow, "%s/allow", k->dir);
    char err[256];
    if (trust_keygen (k->dir, "broker", TRUST_ROLE_BROKER, err, sizeof err) != 0
        || trust_keygen (k->dir, "w1", TRUST_ROLE_WORKER, err, sizeof err) != 0
        || trust_keygen (k->dir, "c1", TRUST_ROLE_COLLECTOR, err, sizeof err) != 0
        || trust_keygen (k->dir, "stranger", TRUST_ROLE_WORKER, err, sizeof err) != 0)
        return -1;
    /* Only w1 and c1 are let in. */
    mkdir (k->allow, 0755);
    char from[160], to[160];
    const char *in[] = {"w1.key", "c1.key"};
    for (int i = 0; i < 2; i++) {
        s_path (from, sizeof from, k->dir, in[i]);
        s_path (to, sizeof to, k->allow, in[i]);
        FILE *a = fopen (from, "rb"), *b = fopen (to, "wb");
        if (!a || !b)
            return -1;
        int c;
        while ((c = fgetc (a)) != EOF)
            fputc (c, b);
        fclose (a);
        fclose (b);
    }
    *state = k;
    return 0;
}

static int s_teardown (void **state)
{
    keys_t *k = *state;
    zdir_t *d = zdir_new (k->dir, NULL);
    if (d) {
        zdir_remove (d, true);
        zdir_destroy (&d);
    }
    free (k);
    return 0;
}

static trust_t *s_trust (const keys_t *k, const char *cert, trust_role_t role, bool allow,
                         bool broker_key, char *err, size_t err_len)
{
    static char certp[160], brokerp[160];
    trust_args_t a = {0};
    if (cert) {
        s_path (certp, sizeof certp, k->dir, cert);
        a.cert = certp;
    }
    if (allow)
        a.allow = k->allow;
    if (broker_key) {
        s_path (brokerp, sizeof brokerp, k->dir, "broker.key");
        a.broker_key = brokerp;
    }
    return trust_new (&a, role, err, err_len);
}

static void test_certificates (void **state)
{
    keys_t *k = *state;
    char err[256] = "";
    trust_t *t = s_trust (k, "w1.key_secret", TRUST_ROLE_WORKER, false, true, err, sizeof err);
    assert_non_null (t);
    assert_true (trust_secured (t));
    assert_int_equal (strlen (trust_public_txt (t)), TRUST_KEY_TXT);
    trust_destroy (&t);
    assert_null (t);

    /* The secret file is the owner's alone. */
    char p[160];
    struct stat st;
    s_path (p, sizeof p, k->dir, "w1.key_secret");
    assert_int_equal (stat (p, &st), 0);
    assert_int_equal (st.st_mode & 077, 0);

    /* A worker's certificate does not make a collector. */
    assert_null (s_trust (k, "w1.key_secret", TRUST_ROLE_COLLECTOR, false, true, err, sizeof err));
    assert_non_null (strstr (err, "is for role \"worker\", this program is a collector"));
    /* The public half alone is not a program's certificate (zcert_load
     * reads NAME.key_secret when it lies beside NAME.key; in the allow-list
     * it does not). */
    assert_null (s_trust (k, "allow/w1.key", TRUST_ROLE_WORKER, false, true, err, sizeof err));
    assert_non_null (strstr (err, "holds no secret key"));
    /* A missing file is named. */
    assert_null (s_trust (k, "nobody.key_secret", TRUST_ROLE_WORKER, false, false, err,
                          sizeof err));
    assert_non_null (strstr (err, "nobody.key_secret"));
    /* Keys without a certificate of its own. */
    assert_null (s_trust (k, NULL, TRUST_ROLE_WORKER, false, true, err, sizeof err));
    assert_non_null (strstr (err, "--broker-key given without --cert"));
    /* keygen never overwrites, and refuses odd names and roles. */
    assert_int_equal (trust_keygen (k->dir, "w1", TRUST_ROLE_WORKER, err, sizeof err), -1);
    assert_non_null (strstr (err, "already exists"));
    assert_int_equal (trust_keygen (k->dir, "../x", TRUST_ROLE_WORKER, err, sizeof err), -1);
    assert_int_equal (trust_keygen (k->dir, "x", TRUST_ROLE_ANY, err, sizeof err), -1);
}

static void test_unsecured_binds (void **state)
{
    (void) state;
    char err[256] = "";
    trust_t *t = trust_new (NULL, TRUST_ROLE_BROKER, err, sizeof err);
    assert_non_null (t);
    assert_false (trust_secured (t));
    assert_string_equal (trust_public_txt (t), "");
    const char *ok[] = {"tcp://127.0.0.1:5555", "tcp://localhost:1", "tcp://[::1]:9",
                        "ipc:///tmp/x", "inproc://y", "tcp://lo:5"};
    for (size_t i = 0; i < sizeof ok / sizeof ok[0]; i++)
        assert_int_equal (trust_server (t, NULL, ok[i], err, sizeof err), 0);
    const char *no[] = {"tcp://*:5555", "tcp://0.0.0.0:5555", "tcp://10.1.2.3:5",
                        "tcp://eth0:5", "tcp://127.0.0.1.example.org:5", "udp://127.0.0.1:5"};
    for (size_t i = 0; i < sizeof no / sizeof no[0]; i++) {
        assert_int_equal (trust_server (t, NULL, no[i], err, sizeof err), -1);
        assert_non_null (strstr (err, "without keys"));
    }
    /* A keyed server cannot be reached without a certificate. */
    assert_int_equal (trust_client (t, NULL, "0123456789012345678901234567890123456789", err,
                                    sizeof err), -1);
    trust_destroy (&t);
    trust_args_t a = {.insecure = true};
    t = trust_new (&a, TRUST_ROLE_BROKER, err, sizeof err);
    assert_int_equal (trust_server (t, NULL, "tcp://*:5555", err, sizeof err), 0);
    assert_int_equal (trust_peer (t, NULL, err), TRUST_ROLE_ANY);
    trust_destroy (&t);
}

/* Whether client's "hi" reaches server within 1 s; fills role and key
 * from what the server received. */
static bool s_reaches (zsock_t *server, zsock_t *client, trust_t *srv, trust_role_t *role,
                       char *key)
{
    zstr_send (client, "hi");
    zpoller_t *p = zpoller_new (server, NULL);
    bool got = zpoller_wait (p, 1000) == server;
    zpoller_destroy (&p);
    if (got) {
        zmsg_t *m = zmsg_recv (server);
        *role = trust_peer (srv, zmsg_last (m), key);
        zmsg_destroy (&m);
    }
    return got;
}

static void test_sockets (void **state)
{
    keys_t *k = *state;
    char err[256] = "";
    trust_t *srv = s_trust (k, "broker.key_secret", TRUST_ROLE_BROKER, true, false, err,
                            sizeof err);
    assert_non_null (srv);
    zsock_t *server = zsock_new (ZMQ_PULL);
    assert_int_equal (trust_server (srv, server, "tcp://127.0.0.1:*", err, sizeof err), 0);
    int port = zsock_bind (server, "tcp://127.0.0.1:*");
    assert_true (port > 0);
    char ep[64];
    snprintf (ep, sizeof ep, "tcp://127.0.0.1:%d", port);

    struct {
        const char *cert;
        trust_role_t role;
        bool in;
    } cases[] = {
        {"w1.key_secret", TRUST_ROLE_WORKER, true},
        {"c1.key_secret", TRUST_ROLE_COLLECTOR, true},
        {"stranger.key_secret", TRUST_ROLE_WORKER, false}, /* not in the allow-list */
        {NULL, TRUST_ROLE_WORKER, false},                    /* no key at all */
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        trust_t *cli = s_trust (k, cases[i].cert, cases[i].role, false, cases[i].cert != NULL,
                                err, sizeof err);
        assert_non_null (cli);
        zsock_t *client = zsock_new (ZMQ_PUSH);
        zsock_set_linger (client, 0);
        assert_int_equal (trust_client (cli, client, NULL, err, sizeof err), 0);
        assert_int_equal (zsock_connect (client, "%s", ep), 0);
        trust_role_t role = TRUST_ROLE_NONE;
        char key[TRUST_KEY_TXT + 1] = "";
        bool got = s_reaches (server, client, srv, &role, key);
        assert_int_equal (got, cases[i].in);
        if (got) {
            assert_int_equal (role, cases[i].role);
            assert_string_equal (key, trust_public_txt (cli));
        }
        zsock_destroy (&client);
        trust_destroy (&cli);
    }
    zsock_destroy (&server);
    trust_destroy (&srv);
}

static void test_tokens (void **state)
{
    (void) state;
    uint8_t secret[TRUST_SECRET_LEN], other[TRUST_SECRET_LEN];
    assert_int_equal (trust_random (secret, sizeof secret), 0);
    assert_int_equal (trust_random (other, sizeof other), 0);
    assert_memory_not_equal (secret, other, sizeof secret);
    trust_lease_t l = {"study-1", 42, 1, 2, 100, 10, "key-of-w1"};
    uint8_t tok[TRUST_TOKEN_LEN];
    assert_int_equal (trust_token (secret, &l, tok), 0);
    assert_true (trust_token_ok (secret, &l, tok, sizeof tok));
    assert_false (trust_token_ok (other, &l, tok, sizeof tok));
    assert_false (trust_token_ok (secret, &l, tok, sizeof tok - 1));
    assert_false (trust_token_ok (secret, &l, NULL, 0));
    /* Every field is bound. */
    trust_lease_t m[] = {
        {"study-2", 42, 1, 2, 100, 10, "key-of-w1"}, {"study-1", 43, 1, 2, 100, 10, "key-of-w1"},
        {"study-1", 42, 0, 2, 100, 10, "key-of-w1"}, {"study-1", 42, 1, 3, 100, 10, "key-of-w1"},
        {"study-1", 42, 1, 2, 101, 10, "key-of-w1"}, {"study-1", 42, 1, 2, 100, 11, "key-of-w1"},
        {"study-1", 42, 1, 2, 100, 10, "key-of-w2"}, {"study-1", 42, 1, 2, 100, 10, ""},
    };
    for (size_t i = 0; i < sizeof m / sizeof m[0]; i++)
        assert_false (trust_token_ok (secret, &m[i], tok, sizeof tok));
    /* A flipped bit anywhere is refused. */
    for (size_t b = 0; b < sizeof tok * 8; b += 7) {
        tok[b / 8] ^= (uint8_t) (1u << (b % 8));
        assert_false (trust_token_ok (secret, &l, tok, sizeof tok));
        tok[b / 8] ^= (uint8_t) (1u << (b % 8));
    }
    assert_true (trust_token_ok (secret, &l, tok, sizeof tok));
}

/* A lease secret from a file: 64 hex digits, owner-only, nothing else. */
static void test_secret_file (void **state)
{
    keys_t *k = *state;
    char path[160], err[256];
    s_path (path, sizeof path, k->dir, "lease.secret");
    const char *hex = "000102030405060708090a0b0c0d0e0f101112131415161718191a1b1c1d1e1F\n";
    FILE *f = fopen (path, "w");
    fputs (hex, f);
    fclose (f);
    chmod (path, 0600);
    uint8_t secret[TRUST_SECRET_LEN];
    assert_int_equal (trust_secret_load (path, secret, err, sizeof err), 0);
    for (int i = 0; i < TRUST_SECRET_LEN; i++)
        assert_int_equal (secret[i], i);
    chmod (path, 0644);
    assert_int_equal (trust_secret_load (path, secret, err, sizeof err), -1);
    assert_non_null (strstr (err, "only its owner can read"));
    f = fopen (path, "w");
    fputs ("0001zz", f);
    fclose (f);
    chmod (path, 0600);
    assert_int_equal (trust_secret_load (path, secret, err, sizeof err), -1);
    assert_non_null (strstr (err, "must hold 64 hex digits"));
    s_path (path, sizeof path, k->dir, "none.secret");
    assert_int_equal (trust_secret_load (path, secret, err, sizeof err), -1);
    assert_non_null (strstr (err, "none.secret"));
}

int main (void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test (test_certificates),
        cmocka_unit_test (test_unsecured_binds),
        cmocka_unit_test (test_sockets),
        cmocka_unit_test (test_tokens),
        cmocka_unit_test (test_secret_file),
    };
    return cmocka_run_group_tests (tests, s_setup, s_teardown);
}
