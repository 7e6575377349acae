/*
 * roles.c - group and login roles of a resil database (see roles.h).
 */
#include "roles.h"

#include "db_int.h"
#include "errmsg.h"

#include <stdbool.h>
#include <stdio.h>
#include <string.h>

const char *db_role_group (db_role_t role)
{
    return role == DB_ROLE_WRITER ? "resil_writer" : "resil_analyst";
}

int db_roles_setup (PGconn *conn, char *err, size_t err_len)
{
    /* CREATE ROLE has no IF NOT EXISTS; two setups at once (in two
     * databases of one cluster) may both find it missing, hence the
     * duplicate_object handler. */
    static const char *const create[2] = {
        "DO $$ BEGIN CREATE ROLE resil_writer NOLOGIN;"
        " EXCEPTION WHEN duplicate_object THEN NULL; END $$",
        "DO $$ BEGIN CREATE ROLE resil_analyst NOLOGIN;"
        " EXCEPTION WHEN duplicate_object THEN NULL; END $$"};
    for (int i = 0; i < 2; i++)
        if (db_exec_cmd (conn, create[i], "roles: creating the group roles", err, err_len) != 0)
            return -1;
    return db_exec_cmd (conn, "SELECT resil.apply_grants ()",
                        "roles: granting (is the schema migrated and this login its owner?)",
                        err, err_len);
}

static bool s_name_ok (const char *name)
{
    size_t n = name ? strlen (name) : 0;
    if (n == 0 || n > 63 || (name[0] >= '0' && name[0] <= '9') || strncmp (name, "pg_", 3) == 0)
        return false;
    for (size_t i = 0; i < n; i++) {
        char c = name[i];
        if (!((c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_'))
            return false;
    }
    return true;
}

int db_roles_add_login (PGconn *conn, const char *name, db_role_t role, const char *password,
                        char *err, size_t err_len)
{
    if (!s_name_ok (name))
        return err_fail (err, err_len,
                         "roles: login name '%s' is not 1-63 characters of a-z, 0-9 and _ "
                         "(not starting with a digit or pg_)",
                         name ? name : "");
    if (!password || strlen (password) < 16)
        return err_fail (err, err_len, "roles: the password for '%s' is shorter than 16", name);
    char *verifier = PQencryptPasswordConn (conn, password, name, "scram-sha-256");
    if (!verifier) {
        char why[512];
        return err_fail (err, err_len, "roles: cannot compute the password verifier for '%s': %s",
                         name, pq_reason (conn, NULL, why, sizeof why));
    }
    char *lit = PQescapeLiteral (conn, verifier, strlen (verifier));
    PQfreemem (verifier);
    char *id = PQescapeIdentifier (conn, name, strlen (name));
    int rc = -1;
    if (lit && id) {
        const char *group = db_role_group (role);
        char sql[1024], step[128];
        snprintf (step, sizeof step, "roles: creating login '%s'", name);
        /* The same statement creates or updates: a login made before gets
         * the new password and the group. */
        int len = snprintf (sql, sizeof sql,
                            "DO $$ BEGIN CREATE ROLE %s LOGIN;"
                            " EXCEPTION WHEN duplicate_object THEN NULL; END $$;"
                            " ALTER ROLE %s LOGIN PASSWORD %s; GRANT %s TO %s",
                            id, id, lit, group, id);
        if (len < 0 || (size_t) len >= sizeof sql)
            err_set (err, err_len, "%s: statement too long", step);
        else
            rc = db_exec_cmd (conn, sql, step, err, err_len);
    } else {
        err_set (err, err_len, "roles: out of memory quoting '%s'", name);
    }
    PQfreemem (lit);
    PQfreemem (id);
    return rc;
}
