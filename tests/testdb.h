/*
 * testdb.h - the opening every database test shares: a fresh database of
 * its own (testutil.h) with the project's migrations applied, and a
 * connection to it for the test's checks.
 *
 * Header-only on purpose, like testutil.h; it adds db.h to testutil.h's
 * plain libpq so that end-to-end tests, which let the programs migrate,
 * need not take it.
 */
#ifndef RESIL_TESTDB_H
#define RESIL_TESTDB_H

#include "db.h"
#include "testutil.h"

/* Creates database <prefix>_<pid> (tu_db_create), connects and migrates it.
 * Fills name and conninfo as tu_db_create does, and *conn with the open
 * connection when conn is given (else it is closed again). 0, or -1 with
 * the reason on stderr; a connection already made is then in *conn for
 * the teardown to close. */
static inline int tu_db_open (const char *prefix, char *name, size_t name_len, char *conninfo,
                              size_t ci_len, PGconn **conn)
{
    if (tu_db_create (prefix, name, name_len, conninfo, ci_len) != 0)
        return -1;
    char err[1024];
    PGconn *c = db_connect (conninfo, err, sizeof err);
    int rc = c && db_migrate (c, err, sizeof err) == 0 ? 0 : -1;
    if (rc != 0)
        fprintf (stderr, "setup: %s\n", err);
    if (conn)
        *conn = c;
    else if (c)
        PQfinish (c);
    return rc;
}

/* Closes the connection (when open) and drops the database. */
static inline void tu_db_close (const char *name, PGconn **conn)
{
    if (conn && *conn) {
        PQfinish (*conn);
        *conn = NULL;
    }
    tu_db_drop (name);
}

#endif
