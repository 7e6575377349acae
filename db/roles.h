/*
 * roles.h - the database roles of a resil database (schemas/011_roles.sql,
 * docs/security.md): the groups resil_writer (broker, collector, importers)
 * and resil_analyst (read only), and login roles that belong to one of them.
 *
 * Creating roles needs a login with CREATEROLE (the cluster's superuser or
 * the database's owner, if it has that right); the grants need the schema's
 * owner. Same conventions as db.h: 0 / -1 with a message in err, connection
 * borrowed.
 */
#ifndef RESIL_ROLES_H
#define RESIL_ROLES_H

#include <libpq-fe.h>
#include <stddef.h>

typedef enum { DB_ROLE_WRITER, DB_ROLE_ANALYST } db_role_t;

/* "resil_writer" / "resil_analyst". */
const char *db_role_group (db_role_t role);

/* Creates the two group roles when missing (NOLOGIN; roles are the
 * cluster's, so a second database finds them made) and grants them their
 * rights on this database's schema as it is now (resil.apply_grants). The
 * schema must be migrated. */
int db_roles_setup (PGconn *conn, char *err, size_t err_len);

/* Creates login role name in the group of role, or, when it exists, gives
 * it the group and the new password. The password travels only as its
 * SCRAM-SHA-256 verifier, computed here (PQencryptPasswordConn), so it is in
 * no statement text or server log. name: 1-63 characters of [a-z0-9_],
 * not starting with a digit and not pg_ (PostgreSQL's own). */
int db_roles_add_login (PGconn *conn, const char *name, db_role_t role, const char *password,
                        char *err, size_t err_len);

#endif
