/*
 * dbadmin.c - `resil migrate` and `resil roles` (see dbadmin.h).
 *
 * A login's password goes into DIR/NAME.pgpass, a libpq password file
 * (mode 0600, one line "*:*:*:NAME:PASSWORD"), which the login's programs
 * name with passfile= in their conninfo; the password is printed nowhere.
 */
#include "dbadmin.h"

#include "conninfo.h"
#include "db.h"
#include "roles.h"
#include "trust.h"

#include <errno.h>
#include <fcntl.h>
#include <getopt.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

enum { EXIT_OK = 0, EXIT_USAGE = 1, EXIT_DB = 2 };

static void s_migrate_usage (FILE *out)
{
    fprintf (out,
             "usage: resil migrate [--db CONNINFO] [--data DIR]\n"
             "\n"
             "Applies the schema migrations this program was built with that the database\n"
             "has not had yet, and grants the resil_writer and resil_analyst roles (when\n"
             "they exist) their rights on what they added. Run it as the schema's owner;\n"
             "the broker, collector and importers then run as writer logins that cannot\n"
             "change the schema (resil roles, docs/security.md).\n"
             "\n"
             "  --db CONNINFO   the owner's conninfo (default: the local cluster)\n"
             "  --data DIR      folder of the local cluster (default: $RESIL_DATA, else ./var/pg)\n");
}

int cmd_migrate (int argc, char **argv)
{
    const char *db, *data;
    int opt = cli_db_options (argc, argv, 0, s_migrate_usage, &db, &data);
    if (opt >= 0)
        return opt;
    PGconn *conn = cli_db_connect ("migrate", db, data, 0);
    if (!conn)
        return EXIT_DB;
    char err[1024];
    int applied = 0, version = 0;
    int rc = db_migrate_report (conn, &applied, &version, err, sizeof err);
    PQfinish (conn);
    if (rc != 0) {
        fprintf (stderr, "resil migrate: %s\n", err);
        return EXIT_DB;
    }
    printf ("schema resil at version %d (%d migration%s applied now)\n", version, applied,
            applied == 1 ? "" : "s");
    return EXIT_OK;
}

static void s_roles_usage (FILE *out)
{
    fprintf (out,
             "usage: resil roles [--db CONNINFO] [--data DIR] [--dir DIR]\n"
             "                   [--writer NAME]... [--analyst NAME]...\n"
             "\n"
             "Creates the group roles resil_writer (the broker, collector and importers:\n"
             "rows in, no schema changes) and resil_analyst (read only) when missing,\n"
             "grants them their rights on this database, and creates (or gives a new\n"
             "password to) each login NAME in its group. Each login's password is written\n"
             "to DIR/NAME.pgpass (mode 0600), a libpq password file; the programs of that\n"
             "login use it with passfile= (printed, with the rest of the conninfo).\n"
             "Run it as the schema's owner with the right to create roles, after\n"
             "resil migrate. Existing password files are never overwritten.\n"
             "\n"
             "  --db CONNINFO   the owner's conninfo (default: the local cluster)\n"
             "  --data DIR      folder of the local cluster (default: $RESIL_DATA, else ./var/pg)\n"
             "  --dir DIR       where to write NAME.pgpass (default: the current directory)\n"
             "  --writer NAME   a login for programs that store (repeatable)\n"
             "  --analyst NAME  a read-only login (repeatable)\n");
}

/* One login asked for on the command line. */
typedef struct {
    const char *name;
    db_role_t role;
} login_t;

/* Writes DIR/NAME.pgpass with a new password in pw (48 hex digits), owner
 * read/write only, refusing to replace a file. 0 / -1 after saying why. */
static int s_write_passfile (const char *dir, const char *name, char *pw, size_t pw_len,
                             char *path, size_t path_len)
{
    uint8_t raw[24];
    if (pw_len < 2 * sizeof raw + 1 || trust_random (raw, sizeof raw) != 0) {
        fprintf (stderr, "resil roles: cannot draw a random password\n");
        return -1;
    }
    for (size_t i = 0; i < sizeof raw; i++)
        snprintf (pw + 2 * i, 3, "%02x", raw[i]);
    int len = snprintf (path, path_len, "%s/%s.pgpass", dir, name);
    if (len < 0 || (size_t) len >= path_len) {
        fprintf (stderr, "resil roles: the path of %s's password file is too long\n", name);
        return -1;
    }
    int fd = open (path, O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
    if (fd < 0) {
        fprintf (stderr, "resil roles: cannot create %s: %s%s\n", path, strerror (errno),
                 errno == EEXIST ? " (remove it to give the login a new password)" : "");
        return -1;
    }
    char line[160];
    int n = snprintf (line, sizeof line, "*:*:*:%s:%s\n", name, pw);
    bool ok = n > 0 && (size_t) n < sizeof line && write (fd, line, (size_t) n) == n;
    if (close (fd) != 0)
        ok = false;
    if (!ok) {
        fprintf (stderr, "resil roles: cannot write %s: %s\n", path, strerror (errno));
        unlink (path);
        return -1;
    }
    return 0;
}

/* Prints the conninfo a login uses: the owner connection's host, port and
 * database with the login's user and password file. */
static void s_print_conninfo (PGconn *conn, const login_t *l, const char *passfile)
{
    char abs[4096];
    const char *pf = realpath (passfile, abs) ? abs : passfile;
    const char *host = PQhost (conn);
    printf ("%s (%s): host=%s port=%s dbname=%s user=%s passfile=%s\n", l->name,
            db_role_group (l->role), host && *host ? host : "localhost", PQport (conn),
            PQdb (conn), l->name, pf);
}

int cmd_roles (int argc, char **argv)
{
    static struct option opts[] = {
        {"db", required_argument, NULL, 'd'},     {"data", required_argument, NULL, 'D'},
        {"dir", required_argument, NULL, 'o'},    {"writer", required_argument, NULL, 'w'},
        {"analyst", required_argument, NULL, 'a'}, {"help", no_argument, NULL, 'h'},
        {NULL, 0, NULL, 0}};
    const char *db = NULL, *data = getenv ("RESIL_DATA"), *dir = ".";
    login_t *logins = calloc ((size_t) argc, sizeof *logins);
    if (!logins) {
        fprintf (stderr, "resil roles: out of memory\n");
        return EXIT_USAGE;
    }
    size_t n = 0;
    int c;
    optind = 1;
    while ((c = getopt_long (argc, argv, "", opts, NULL)) != -1) {
        switch (c) {
        case 'd': db = optarg; break;
        case 'D': data = optarg; break;
        case 'o': dir = optarg; break;
        case 'w': logins[n++] = (login_t) {optarg, DB_ROLE_WRITER}; break;
        case 'a': logins[n++] = (login_t) {optarg, DB_ROLE_ANALYST}; break;
        case 'h': free (logins); s_roles_usage (stdout); return EXIT_OK;
        default: free (logins); s_roles_usage (stderr); return EXIT_USAGE;
        }
    }
    if (optind != argc) {
        free (logins);
        s_roles_usage (stderr);
        return EXIT_USAGE;
    }
    PGconn *conn = cli_db_connect ("roles", db, data, 0);
    if (!conn) {
        free (logins);
        return EXIT_DB;
    }
    char err[1024];
    int rc = EXIT_OK;
    if (db_roles_setup (conn, err, sizeof err) != 0) {
        fprintf (stderr, "resil roles: %s\n", err);
        rc = EXIT_DB;
    }
    for (size_t i = 0; rc == EXIT_OK && i < n; i++) {
        char pw[64], path[4096];
        if (s_write_passfile (dir, logins[i].name, pw, sizeof pw, path, sizeof path) != 0) {
            rc = EXIT_USAGE;
            break;
        }
        if (db_roles_add_login (conn, logins[i].name, logins[i].role, pw, err, sizeof err) != 0) {
            fprintf (stderr, "resil roles: %s\n", err);
            unlink (path);
            rc = EXIT_DB;
            break;
        }
        s_print_conninfo (conn, &logins[i], path);
    }
    PQfinish (conn);
    free (logins);
    return rc;
}
