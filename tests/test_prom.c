/*
 * test_prom.c - the Prometheus text a program serves (wire/prom.h): the
 * exposition format exactly (HELP, TYPE, labels escaped, integers without
 * a fraction, NaN and infinities), families in declaration order, cleared
 * families, refused names, and the HTTP endpoint over a real socket
 * (/metrics answered, other paths 404, a port in use refused).
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "prom.h"

#include <arpa/inet.h>
#include <math.h>
#include <netinet/in.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <unistd.h>

static void test_render (void **state)
{
    (void) state;
    prom_t *m = prom_new ();
    assert_non_null (m);
    assert_int_equal (prom_declare (m, "resil_a_total", PROM_COUNTER, "Things done"), 0);
    assert_int_equal (prom_declare (m, "resil_b", PROM_GAUGE, "A level"), 0);
    assert_int_equal (prom_declare (m, "9bad", PROM_GAUGE, "x"), -1);
    assert_int_equal (prom_declare (m, "bad-name", PROM_GAUGE, "x"), -1);
    prom_set (m, "resil_a_total", NULL, NULL, 42);
    prom_set (m, "resil_b", "worker", "w\"1\\\n", 0.25);
    prom_set (m, "resil_b", "worker", "w2", NAN);
    prom_set (m, "resil_b", "worker", "w2", INFINITY); /* replaces, not appends */
    prom_set (m, "resil_undeclared", NULL, NULL, 1);  /* ignored */
    char *t = prom_render (m);
    assert_string_equal (t, "# HELP resil_a_total Things done\n"
                            "# TYPE resil_a_total counter\n"
                            "resil_a_total 42\n"
                            "# HELP resil_b A level\n"
                            "# TYPE resil_b gauge\n"
                            "resil_b{worker=\"w\\\"1\\\\\\n\"} 0.25\n"
                            "resil_b{worker=\"w2\"} +Inf\n");
    free (t);
    prom_clear (m, "resil_b");
    t = prom_render (m);
    assert_string_equal (t, "# HELP resil_a_total Things done\n"
                            "# TYPE resil_a_total counter\n"
                            "resil_a_total 42\n"
                            "# HELP resil_b A level\n"
                            "# TYPE resil_b gauge\n");
    free (t);
    prom_destroy (&m);
    assert_null (m);
}

static int s_free_port (void)
{
    int s = socket (AF_INET, SOCK_STREAM, 0);
    struct sockaddr_in a = {.sin_family = AF_INET};
    a.sin_addr.s_addr = htonl (INADDR_LOOPBACK);
    socklen_t l = sizeof a;
    if (s < 0 || bind (s, (struct sockaddr *) &a, sizeof a) != 0
        || getsockname (s, (struct sockaddr *) &a, &l) != 0)
        return -1;
    close (s);
    return ntohs (a.sin_port);
}

/* The whole HTTP answer to GET path. Caller frees. */
static char *s_get (int port, const char *path)
{
    int fd = socket (AF_INET, SOCK_STREAM, 0);
    struct sockaddr_in a = {.sin_family = AF_INET, .sin_port = htons ((uint16_t) port)};
    a.sin_addr.s_addr = htonl (INADDR_LOOPBACK);
    if (connect (fd, (struct sockaddr *) &a, sizeof a) != 0) {
        close (fd);
        return NULL;
    }
    char req[256];
    int n = snprintf (req, sizeof req, "GET %s HTTP/1.0\r\n\r\n", path);
    assert_int_equal (write (fd, req, (size_t) n), n);
    char *buf = calloc (1, 65536);
    size_t len = 0;
    ssize_t got;
    while ((got = read (fd, buf + len, 65535 - len)) > 0)
        len += (size_t) got;
    close (fd);
    return buf;
}

static void test_serve (void **state)
{
    (void) state;
    prom_t *m = prom_new ();
    assert_int_equal (prom_declare (m, "resil_up", PROM_GAUGE, "Up"), 0);
    prom_set (m, "resil_up", NULL, NULL, 1);
    int port = s_free_port ();
    char addr[32], err[256];
    snprintf (addr, sizeof addr, "127.0.0.1:%d", port);
    assert_int_equal (prom_serve (m, addr, err, sizeof err), 0);
    char *r = s_get (port, "/metrics");
    assert_non_null (r);
    assert_non_null (strstr (r, " 200 "));
    assert_non_null (strstr (r, "text/plain; version=0.0.4"));
    assert_non_null (strstr (r, "\r\n\r\n# HELP resil_up Up\n# TYPE resil_up gauge\nresil_up 1\n"));
    free (r);
    r = s_get (port, "/other");
    assert_non_null (strstr (r, " 404 "));
    free (r);
    /* The port is taken now: a second server is refused, naming it. */
    prom_t *m2 = prom_new ();
    assert_int_equal (prom_serve (m2, addr, err, sizeof err), -1);
    assert_non_null (strstr (err, addr));
    assert_int_equal (prom_serve (m2, "no-port", err, sizeof err), -1);
    assert_non_null (strstr (err, "HOST:PORT"));
    assert_int_equal (prom_serve (m2, ":99999", err, sizeof err), -1);
    assert_non_null (strstr (err, "1..65535"));
    prom_destroy (&m2);
    prom_destroy (&m);
}

int main (void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test (test_render),
        cmocka_unit_test (test_serve),
    };
    return cmocka_run_group_tests (tests, NULL, NULL);
}
