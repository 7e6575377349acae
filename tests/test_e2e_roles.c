/*
 * test_e2e_roles.c - the database roles (schemas/011_roles.sql,
 * docs/security.md) with the real programs: the owner migrates a fresh
 * database (resil migrate) and makes a writer and an analyst login
 * (resil roles); the writer's login runs the tiny study end to end and
 * imports a feeder (new area partitions, finalize's ANALYZE: the owner's
 * functions), and cannot change the schema; the analyst reads every result
 * and writes nothing; neither logs in without its password; a writer
 * meeting a database that needs a migration is told who may apply it.
 */
#include <setjmp.h>
#include <stdbool.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <sys/stat.h>
#include <cmocka.h>

#include "testutil.h"

static char s_dir[256], s_db[64], s_owner[1024], s_writer[1536], s_analyst[1536];
static char s_wname[32], s_aname[32];

/* Runs argv (a program under RESIL_BIN_DIR) with its output in
 * s_dir/tag.log (stdout in tag.out); returns its exit status. */
static int run_logged (char *const argv[], const char *tag, bool dump)
{
    char log[4200], out[4200];
    snprintf (log, sizeof log, "%s/%s.log", s_dir, tag);
    snprintf (out, sizeof out, "%s/%s.out", s_dir, tag);
    pid_t pid = tu_spawn (argv, log, out);
    int rc = tu_wait (pid, 300);
    if (rc != 0 && dump) {
        tu_dump_file (out);
        tu_dump_file (log);
    }
    return rc;
}

/* The server's error for sql run as conninfo, or NULL when it succeeded
 * (or the connection's error when it could not connect). Caller frees. */
static char *sql_error (const char *conninfo, const char *sql)
{
    PGconn *c = PQconnectdb (conninfo);
    char *why = NULL;
    if (PQstatus (c) != CONNECTION_OK) {
        why = strdup (PQerrorMessage (c));
    } else {
        PGresult *r = PQexec (c, sql);
        if (PQresultStatus (r) != PGRES_COMMAND_OK && PQresultStatus (r) != PGRES_TUPLES_OK)
            why = strdup (PQerrorMessage (c));
        PQclear (r);
    }
    PQfinish (c);
    return why;
}

static void assert_refused (const char *conninfo, const char *sql, const char *needle)
{
    char *why = sql_error (conninfo, sql);
    if (!why)
        fail_msg ("'%s' was allowed", sql);
    if (!strstr (why, needle))
        fail_msg ("'%s' failed with '%s', not '%s'", sql, why, needle);
    free (why);
}

static int setup (void **state)
{
    (void) state;
    snprintf (s_dir, sizeof s_dir, "/tmp/resil-roles-%d", (int) getpid ());
    mkdir (s_dir, 0700);
    snprintf (s_wname, sizeof s_wname, "writer_%d", (int) getpid ());
    snprintf (s_aname, sizeof s_aname, "analyst_%d", (int) getpid ());
    if (tu_db_create ("resil_roles", s_db, sizeof s_db, s_owner, sizeof s_owner) != 0)
        return -1;
    /* Each login's conninfo: the owner's with user and passfile replaced
     * (libpq keeps the last value of a keyword). */
    snprintf (s_writer, sizeof s_writer, "%s user=%s passfile=%s/%s.pgpass", s_owner, s_wname,
              s_dir, s_wname);
    snprintf (s_analyst, sizeof s_analyst, "%s user=%s passfile=%s/%s.pgpass", s_owner, s_aname,
              s_dir, s_aname);
    return 0;
}

static int teardown (void **state)
{
    (void) state;
    tu_db_drop (s_db);
    char sql[256];
    snprintf (sql, sizeof sql, "DROP ROLE IF EXISTS %s, %s", s_wname, s_aname);
    tu_exec (tu_base_conninfo (), sql);
    char cmd[4200];
    snprintf (cmd, sizeof cmd, "rm -rf '%s'", s_dir);
    if (system (cmd) != 0)
        fprintf (stderr, "teardown: could not remove %s\n", s_dir);
    return 0;
}

/* The owner migrates and makes the two logins; their password files are
 * the owner's to read only, and the printed conninfo names them. */
static void test_owner_sets_up (void **state)
{
    (void) state;
    char *m1[] = {"resil", "migrate", "--db", s_owner, NULL};
    assert_int_equal (run_logged (m1, "migrate", true), 0);
    char path[4300];
    snprintf (path, sizeof path, "%s/migrate.out", s_dir);
    char *out = tu_read_file (path);
    assert_non_null (out);
    assert_non_null (strstr (out, "migrations applied now"));
    free (out);
    /* Twice is a no-op. */
    assert_int_equal (run_logged (m1, "migrate2", true), 0);
    snprintf (path, sizeof path, "%s/migrate2.out", s_dir);
    out = tu_read_file (path);
    assert_non_null (strstr (out, "(0 migrations applied now)"));
    free (out);

    char *r1[] = {"resil", "roles", "--db", s_owner, "--dir", s_dir, "--writer", s_wname,
                  "--analyst", s_aname, NULL};
    assert_int_equal (run_logged (r1, "roles", true), 0);
    snprintf (path, sizeof path, "%s/%s.pgpass", s_dir, s_wname);
    struct stat st;
    assert_int_equal (stat (path, &st), 0);
    assert_int_equal (st.st_mode & 0777, 0600);
    snprintf (path, sizeof path, "%s/roles.out", s_dir);
    out = tu_read_file (path);
    char want[512];
    snprintf (want, sizeof want, "user=%s passfile=%s/%s.pgpass", s_wname, s_dir, s_wname);
    if (!strstr (out, want))
        fail_msg ("resil roles printed '%s', without '%s'", out, want);
    free (out);
    /* A second run refuses to overwrite a password file. */
    assert_int_not_equal (run_logged (r1, "roles-again", false), 0);
}

/* No password, no login: the cluster trusts no one by name alone. */
static void test_password_needed (void **state)
{
    (void) state;
    char ci[1200];
    snprintf (ci, sizeof ci, "%s user=%s passfile=/nonexistent", s_owner, s_wname);
    char *why = sql_error (ci, "SELECT 1");
    assert_non_null (why);
    if (!strstr (why, "password"))
        fail_msg ("connecting without a password failed with '%s'", why);
    free (why);
}

/* The writer's login runs a whole study and imports a feeder. */
static void test_writer_runs_study (void **state)
{
    (void) state;
    const char *src = getenv ("RESIL_SOURCE_DIR");
    const char *data = getenv ("RESIL_DATA_DIR");
    if (!src || !data)
        fail_msg ("RESIL_SOURCE_DIR / RESIL_DATA_DIR not set: run the test through ctest");
    char study[4200], master[4200];
    snprintf (study, sizeof study, "%s/studies/tiny.json", src);
    snprintf (master, sizeof master, "%s/opendss/ieee/13Bus/IEEE13Nodeckt.dss", data);
    char *run[] = {"resil", "run", "--db", s_writer, "--workers", "2", "--quiet", study, NULL};
    assert_int_equal (run_logged (run, "run", true), 0);
    long stored = tu_query_long (s_analyst, "SELECT count(*) FROM resil.episodes");
    long planned = tu_query_long (
        s_analyst, "SELECT sum(s.episodes) FROM resil.studies s JOIN resil.events e USING "
                   "(study_id) JOIN resil.configs c USING (study_id)");
    assert_true (stored > 0);
    assert_int_equal (stored, planned);
    assert_true (tu_query_long (s_analyst, "SELECT count(*) FROM resil.v_summaries") > 0);
    /* finalize analysed the episodes through the owner's function. */
    assert_true (tu_query_long (s_owner, "SELECT count(*) FROM pg_stat_user_tables WHERE "
                                         "relname = 'episodes' AND last_analyze IS NOT NULL") == 1);

    char *imp[] = {"resil", "import", "opendss", "--name", "ieee13", "--srid", "32617", master,
                   "--db", s_writer,
                   NULL};
    assert_int_equal (run_logged (imp, "import", true), 0);
    assert_true (tu_query_long (s_analyst, "SELECT count(*) FROM resil.customers c JOIN "
                                           "resil.areas a USING (area_id) WHERE a.name = "
                                           "'ieee13'") > 0);
    /* The new partitions are the owner's, and the writer kept no right to
     * insert into them past the parent. */
    assert_int_equal (tu_query_long (s_owner, "SELECT count(*) FROM pg_tables WHERE schemaname = "
                                              "'resil_parts' AND tableowner <> current_user"),
                      0);
    char sql[256];
    snprintf (sql, sizeof sql,
              "SELECT count(*) FROM information_schema.role_table_grants WHERE grantee = '%s' "
              "AND table_schema = 'resil_parts' AND privilege_type = 'INSERT'",
              s_wname);
    assert_int_equal (tu_query_long (s_owner, sql), 0);
}

/* The writer stores rows and changes no schema. */
static void test_writer_limits (void **state)
{
    (void) state;
    assert_refused (s_writer, "DROP TABLE resil.summaries", "must be owner");
    assert_refused (s_writer, "TRUNCATE resil.episodes", "permission denied");
    assert_refused (s_writer, "CREATE TABLE resil.x (a int)", "permission denied");
    assert_refused (s_writer, "ALTER TABLE resil.episodes ADD COLUMN x int", "must be owner");
    assert_refused (s_writer, "DELETE FROM resil.schema_migrations", "permission denied");
    assert_refused (s_writer, "SELECT resil.apply_grants ()", "permission denied");
    assert_refused (s_writer, "SELECT resil.new_area_partition ('studies', 1)",
                    "not a table partitioned by area");
}

/* The analyst reads and writes nothing. */
static void test_analyst_reads_only (void **state)
{
    (void) state;
    assert_true (tu_query_long (s_analyst, "SELECT count(*) FROM resil.v_flood_overall") >= 0);
    assert_true (tu_query_long (s_analyst, "SELECT count(*) FROM resil.nodes") > 0);
    assert_refused (s_analyst, "DELETE FROM resil.episodes", "permission denied");
    assert_refused (s_analyst, "UPDATE resil.summaries SET mean = 0", "permission denied");
    assert_refused (s_analyst, "INSERT INTO resil.studies (study_id) VALUES ('x')",
                    "permission denied");
    assert_refused (s_analyst, "SELECT resil.analyze_results ()", "permission denied");
}

/* A database that needs a migration stops a writer's program with the
 * migration named and who may apply it; the owner's resil migrate then
 * brings it up to date. */
static void test_writer_cannot_migrate (void **state)
{
    (void) state;
    assert_int_equal (tu_exec (s_owner, "DELETE FROM resil.schema_migrations WHERE version = 11"),
                      0);
    char *m[] = {"resil", "migrate", "--db", s_writer, NULL};
    assert_int_equal (run_logged (m, "migrate-writer", false), 2);
    char path[4300];
    snprintf (path, sizeof path, "%s/migrate-writer.log", s_dir);
    char *log = tu_read_file (path);
    assert_non_null (log);
    if (!strstr (log, "011_roles.sql") || !strstr (log, "resil migrate --db OWNER_CONNINFO"))
        fail_msg ("the writer's migrate said '%s'", log);
    free (log);
    assert_int_equal (tu_exec (s_owner, "INSERT INTO resil.schema_migrations (version, name) "
                                        "VALUES (11, '011_roles.sql')"),
                      0);
    assert_int_equal (run_logged (m, "migrate-writer2", true), 0);
}

int main (void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test (test_owner_sets_up),      cmocka_unit_test (test_password_needed),
        cmocka_unit_test (test_writer_runs_study),  cmocka_unit_test (test_writer_limits),
        cmocka_unit_test (test_analyst_reads_only), cmocka_unit_test (test_writer_cannot_migrate),
    };
    return cmocka_run_group_tests (tests, setup, teardown);
}
