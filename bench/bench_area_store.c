/*
 * bench_area_store.c - seconds to store a synthetic study area into a fresh
 * PostGIS database (db_store_area: the areas row, every area table, their
 * indexes and statistics, one transaction), not a test.
 *
 *   bench_area_store [REPEAT [PRESET [SEED]]] [--keep]
 *   defaults: 5 city 7
 *
 * The server is the one of $RESIL_BENCH_DB, else $RESIL_TEST_DB, else
 * libpq's PG* defaults (scripts/localdb.sh start prints a conninfo). Each
 * run creates database resil_bench_area_<pid>, migrates it, stores the
 * area once and drops the database again, so every run pays for a first
 * store; with --keep the last run's database is left for inspection and
 * its name printed (bench/area_rows.sql fingerprints its rows, to check
 * that two versions of the code store the same area identically). Prints
 * each run's time and the median.
 */
#include "db.h"
#include "synth.h"

#include <libpq-fe.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

static double s_now_s (void)
{
    struct timespec ts;
    clock_gettime (CLOCK_MONOTONIC, &ts);
    return (double) ts.tv_sec + 1e-9 * (double) ts.tv_nsec;
}

static void s_no_notice (void *arg, const char *message)
{
    (void) arg;
    (void) message;
}

/* Runs one statement on the server of base (a database-admin step of the
 * benchmark itself, not of the project). 0 / -1 with the reason on stderr. */
static int s_admin (const char *conninfo, const char *sql)
{
    PGconn *c = PQconnectdb (conninfo);
    int rc = -1;
    if (PQstatus (c) == CONNECTION_OK) {
        PQsetNoticeProcessor (c, s_no_notice, NULL); /* "does not exist, skipping" */
        PGresult *r = PQexec (c, sql);
        rc = PQresultStatus (r) == PGRES_COMMAND_OK ? 0 : -1;
        if (rc != 0)
            fprintf (stderr, "bench_area_store: %s: %s", sql, PQerrorMessage (c));
        PQclear (r);
    } else
        fprintf (stderr, "bench_area_store: %s", PQerrorMessage (c));
    PQfinish (c);
    return rc;
}

static int s_cmp_double (const void *a, const void *b)
{
    double x = *(const double *) a, y = *(const double *) b;
    return (x > y) - (x < y);
}

/* One run: a fresh database, migrated, and the area stored into it.
 * Returns the store's seconds, or a negative value on error. */
static double s_run (const char *base, const char *name, const area_t *area, int keep)
{
    char sql[256], ci[1024], err[1024];
    snprintf (sql, sizeof sql, "DROP DATABASE IF EXISTS %s WITH (FORCE)", name);
    if (s_admin (base, sql) != 0)
        return -1;
    snprintf (sql, sizeof sql, "CREATE DATABASE %s", name);
    if (s_admin (base, sql) != 0)
        return -1;
    snprintf (ci, sizeof ci, "%s dbname=%s", base, name);
    double secs = -1;
    PGconn *conn = db_connect (ci, err, sizeof err);
    if (conn && db_migrate (conn, err, sizeof err) == 0) {
        double t0 = s_now_s ();
        int32_t id = 0;
        if (db_store_area (conn, area, &id, err, sizeof err) == 0)
            secs = s_now_s () - t0;
    }
    if (secs < 0)
        fprintf (stderr, "bench_area_store: %s\n", err);
    if (conn)
        PQfinish (conn);
    if (!keep) {
        snprintf (sql, sizeof sql, "DROP DATABASE IF EXISTS %s WITH (FORCE)", name);
        s_admin (base, sql);
    }
    return secs;
}

int main (int argc, char **argv)
{
    int keep = 0, npos = 0;
    const char *pos[3] = {NULL, NULL, NULL};
    for (int i = 1; i < argc; i++) {
        if (!strcmp (argv[i], "--keep"))
            keep = 1;
        else if (npos < 3)
            pos[npos++] = argv[i];
        else {
            fprintf (stderr, "usage: bench_area_store [REPEAT [PRESET [SEED]]] [--keep]\n");
            return 2;
        }
    }
    int repeat = pos[0] ? atoi (pos[0]) : 5;
    const char *preset = pos[1] ? pos[1] : "city";
    uint64_t seed = pos[2] ? strtoull (pos[2], NULL, 10) : 7;
    if (repeat <= 0 || repeat > 100) {
        fprintf (stderr, "bench_area_store: REPEAT must be 1..100\n");
        return 2;
    }
    const char *base = getenv ("RESIL_BENCH_DB");
    if (!base || !*base)
        base = getenv ("RESIL_TEST_DB");
    if (!base)
        base = "";
    char err[512];
    area_t *area = synth_area (preset, seed, err, sizeof err);
    if (!area) {
        fprintf (stderr, "bench_area_store: %s\n", err);
        return 1;
    }
    printf ("area %s (seed %llu): %u nodes, %u components, %u customer points, %u patches, "
            "%u sewer nodes, %u conduits\n",
            preset, (unsigned long long) seed, area->n_nodes, area->n_edges, area->n_customers,
            area->n_patches, area->n_sewer_nodes, area->n_conduits);
    char name[64];
    snprintf (name, sizeof name, "resil_bench_area_%d", (int) getpid ());
    double *t = calloc ((size_t) repeat, sizeof *t);
    int rc = t ? 0 : 1;
    for (int r = 0; rc == 0 && r < repeat; r++) {
        t[r] = s_run (base, name, area, keep && r == repeat - 1);
        if (t[r] < 0)
            rc = 1;
        else
            printf ("run %d: %.3f s\n", r + 1, t[r]);
        fflush (stdout);
    }
    if (rc == 0) {
        qsort (t, (size_t) repeat, sizeof *t, s_cmp_double);
        double med = repeat % 2 ? t[repeat / 2] : 0.5 * (t[repeat / 2 - 1] + t[repeat / 2]);
        printf ("median of %d: %.3f s (min %.3f, max %.3f)\n", repeat, med, t[0],
                t[repeat - 1]);
        if (keep)
            printf ("kept database %s\n", name);
    }
    free (t);
    area_destroy (&area);
    return rc;
}
