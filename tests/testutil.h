/*
 * testutil.h - what the database and end-to-end tests share: a fresh
 * database per test (created from $RESIL_TEST_DB, dropped at the end), real
 * child processes of the built programs, free loopback ports, and query
 * results and whole files as text for exact comparison.
 *
 * Header-only on purpose: each test program is one translation unit.
 */
#ifndef RESIL_TESTUTIL_H
#define RESIL_TESTUTIL_H

#include <arpa/inet.h>
#include <errno.h>
#include <fcntl.h>
#include <libpq-fe.h>
#include <netinet/in.h>
#include <signal.h>
#include <spawn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <time.h>
#include <stdint.h>
#include <unistd.h>

extern char **environ;

/* A borrowed string as an element of an exec-style argument vector
 * (char *const argv[]): exec only reads it. */
static inline char *tu_arg (const char *s)
{
    return (char *) (uintptr_t) s;
}

/* The heartbeat interval (ms, as an argument) the end-to-end tests give
 * the programs: 200, or $RESIL_TEST_HEARTBEAT_MS. scripts/test.sh sets a
 * longer one for the sanitizer trees, whose programs run several times
 * slower: with liveness 3 a busy peer must still be told from a dead one. */
static inline char *tu_heartbeat (void)
{
    const char *v = getenv ("RESIL_TEST_HEARTBEAT_MS");
    return tu_arg (v && *v ? v : "200");
}

/* The base conninfo, or a test failure when the suite was started without
 * a database (scripts/test.sh sets it). */
static inline const char *tu_base_conninfo (void)
{
    const char *c = getenv ("RESIL_TEST_DB");
    if (!c || !*c) {
        fprintf (stderr, "RESIL_TEST_DB is not set: run the suite through scripts/test.sh, "
                         "which starts PostgreSQL/PostGIS\n");
        exit (1);
    }
    return c;
}

static inline int tu_exec (const char *conninfo, const char *sql)
{
    PGconn *c = PQconnectdb (conninfo);
    if (PQstatus (c) != CONNECTION_OK) {
        fprintf (stderr, "tu_exec: %s\n", PQerrorMessage (c));
        PQfinish (c);
        return -1;
    }
    PGresult *r = PQexec (c, sql);
    int ok = PQresultStatus (r) == PGRES_COMMAND_OK || PQresultStatus (r) == PGRES_TUPLES_OK;
    if (!ok)
        fprintf (stderr, "tu_exec: %s: %s\n", sql, PQerrorMessage (c));
    PQclear (r);
    PQfinish (c);
    return ok ? 0 : -1;
}

/* Creates database <prefix>_<pid> with postgis and writes its conninfo
 * (the base conninfo with dbname overridden; libpq keeps the last value). */
static inline int tu_db_create (const char *prefix, char *name, size_t name_len,
                                char *conninfo, size_t ci_len)
{
    const char *base = tu_base_conninfo ();
    snprintf (name, name_len, "%s_%d", prefix, (int) getpid ());
    char sql[512];
    snprintf (sql, sizeof sql, "DROP DATABASE IF EXISTS %s", name);
    tu_exec (base, sql);
    snprintf (sql, sizeof sql, "CREATE DATABASE %s", name);
    if (tu_exec (base, sql) != 0)
        return -1;
    snprintf (conninfo, ci_len, "%s dbname=%s", base, name);
    return tu_exec (conninfo, "CREATE EXTENSION IF NOT EXISTS postgis");
}

static inline void tu_db_drop (const char *name)
{
    char sql[512];
    snprintf (sql, sizeof sql, "DROP DATABASE IF EXISTS %s WITH (FORCE)", name);
    tu_exec (tu_base_conninfo (), sql);
}

/* Every row of a query as one text block ("a|b|c\n" per row); NULL on error.
 * Caller frees. */
static inline char *tu_query_text (const char *conninfo, const char *sql)
{
    PGconn *c = PQconnectdb (conninfo);
    if (PQstatus (c) != CONNECTION_OK) {
        fprintf (stderr, "tu_query_text: %s\n", PQerrorMessage (c));
        PQfinish (c);
        return NULL;
    }
    PGresult *r = PQexec (c, sql);
    if (PQresultStatus (r) != PGRES_TUPLES_OK) {
        fprintf (stderr, "tu_query_text: %s: %s\n", sql, PQerrorMessage (c));
        PQclear (r);
        PQfinish (c);
        return NULL;
    }
    size_t cap = 1024, len = 0;
    char *out = malloc (cap);
    out[0] = '\0';
    for (int i = 0; i < PQntuples (r); i++)
        for (int j = 0; j < PQnfields (r); j++) {
            const char *v = PQgetisnull (r, i, j) ? "<null>" : PQgetvalue (r, i, j);
            size_t need = len + strlen (v) + 2;
            if (need >= cap) {
                while (need >= cap)
                    cap *= 2;
                out = realloc (out, cap);
            }
            len += (size_t) sprintf (out + len, "%s%c", v, j + 1 < PQnfields (r) ? '|' : '\n');
        }
    PQclear (r);
    PQfinish (c);
    return out;
}

/* A single integer from a query; -1 on error. */
static inline long tu_query_long (const char *conninfo, const char *sql)
{
    char *t = tu_query_text (conninfo, sql);
    long v = t && *t ? strtol (t, NULL, 10) : -1;
    free (t);
    return v;
}

/* A whole file as a NUL-terminated string (what could be read of it); NULL
 * when it cannot be opened. Caller frees. */
static inline char *tu_read_file (const char *path)
{
    FILE *f = fopen (path, "r");
    if (!f)
        return NULL;
    fseek (f, 0, SEEK_END);
    long n = ftell (f);
    fseek (f, 0, SEEK_SET);
    char *s = n >= 0 ? malloc ((size_t) n + 1) : NULL;
    if (s) {
        size_t got = fread (s, 1, (size_t) n, f);
        s[got] = '\0';
    }
    fclose (f);
    return s;
}

/* How many times needle occurs in the file at path (0 when it is missing). */
static inline int tu_count_in_file (const char *path, const char *needle)
{
    char *text = tu_read_file (path);
    int n = 0;
    for (const char *q = text; q && *needle && (q = strstr (q, needle)) != NULL;
         q += strlen (needle))
        n++;
    free (text);
    return n;
}

/* A free TCP port on 127.0.0.1 (bound then released). */
static inline int tu_free_port (void)
{
    int s = socket (AF_INET, SOCK_STREAM, 0);
    struct sockaddr_in a = {.sin_family = AF_INET, .sin_addr.s_addr = htonl (INADDR_LOOPBACK)};
    socklen_t len = sizeof a;
    if (s < 0 || bind (s, (struct sockaddr *) &a, sizeof a) != 0 ||
        getsockname (s, (struct sockaddr *) &a, &len) != 0) {
        if (s >= 0)
            close (s);
        return -1;
    }
    int port = ntohs (a.sin_port);
    close (s);
    return port;
}

/* Path of a built program. */
static inline void tu_program (const char *name, char *buf, size_t len)
{
    const char *bin = getenv ("RESIL_BIN_DIR");
    snprintf (buf, len, "%s/%s", bin ? bin : "..", name);
}

/* Spawns argv (argv[0] is a program name under RESIL_BIN_DIR) with stdout
 * and stderr appended to log_path (stdout to out_path when given). Returns
 * the pid or -1. */
static inline pid_t tu_spawn (char *const argv[], const char *log_path, const char *out_path)
{
    char prog[4096];
    tu_program (argv[0], prog, sizeof prog);
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init (&fa);
    posix_spawn_file_actions_addopen (&fa, 2, log_path, O_WRONLY | O_CREAT | O_APPEND, 0644);
    posix_spawn_file_actions_addopen (&fa, 1, out_path ? out_path : log_path,
                                      O_WRONLY | O_CREAT | O_APPEND, 0644);
    pid_t pid;
    int rc = posix_spawn (&pid, prog, &fa, NULL, argv, environ);
    posix_spawn_file_actions_destroy (&fa);
    if (rc != 0) {
        fprintf (stderr, "tu_spawn %s: %s\n", prog, strerror (rc));
        return -1;
    }
    return pid;
}

/* Waits for pid up to timeout_s; returns its exit status, 128+signal when
 * signalled, or -1 on timeout (the process is then killed). */
static inline int tu_wait (pid_t pid, double timeout_s)
{
    struct timespec t0, t;
    clock_gettime (CLOCK_MONOTONIC, &t0);
    for (;;) {
        int st;
        pid_t r = waitpid (pid, &st, WNOHANG);
        if (r == pid)
            return WIFEXITED (st) ? WEXITSTATUS (st) : 128 + WTERMSIG (st);
        clock_gettime (CLOCK_MONOTONIC, &t);
        if ((double) (t.tv_sec - t0.tv_sec) + (double) (t.tv_nsec - t0.tv_nsec) / 1e9 > timeout_s) {
            kill (pid, SIGKILL);
            waitpid (pid, &st, 0);
            return -1;
        }
        usleep (20000);
    }
}

static inline void tu_kill (pid_t pid)
{
    if (pid > 0) {
        kill (pid, SIGKILL);
        waitpid (pid, NULL, 0);
    }
}

/* Prints a log file to stderr (for a failing test's output). */
static inline void tu_dump_file (const char *path)
{
    FILE *f = fopen (path, "r");
    if (!f)
        return;
    char line[2048];
    fprintf (stderr, "---- %s ----\n", path);
    while (fgets (line, sizeof line, f))
        fputs (line, stderr);
    fclose (f);
}

#endif
