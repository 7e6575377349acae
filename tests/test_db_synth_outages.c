/*
 * test_db_synth_outages.c - common/synth_outages.c through the real
 * curation path: a synthetic area stored in a fresh PostgreSQL/PostGIS
 * database (db_store_area), the hourly outage-polygon snapshots of its
 * events written by synth_outages_write_event, then outages_import_geojson.
 *
 * The reference is computed here independently of synth_outages.c: from the
 * truth episode's failure and restoration times (truth_outage), each
 * customer is out at mark h when some component on its path to the root
 * (walked edge by edge) has fail_t <= h < rest_t; that gives per-feeder
 * hourly truth counts, whose sum must equal the engine's trajectory, and
 * curate_run on them gives the truth events. Polygons drawn around the
 * dark customers may add in-service neighbours but must never miss a dark
 * one, so in PostGIS every hour's per-feeder count is >= the truth count,
 * every truth event lies inside a curated event, and the curated
 * trajectories are >= the truth hour by hour. The over-coverage is bounded
 * by the tolerance documented in docs/synthetic.md ("Outage polygons and
 * curation"): hourly counts at most OVER_HOUR x truth + OVER_SLACK, and the
 * curated AUC at most OVER_AUC x the truth AUC over the same hours.
 *
 * Areas: `tiny` with the bundled events' gusts scaled by TINY_GUST_SCALE
 * (at the bundled strength the tiny truth has one failure on one feeder and
 * no hour with the two feeders over 5 % that curation needs), and `city`
 * with the strongest bundled storm at its own strength.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdlib.h>
#include <sys/stat.h>

#include <cmocka.h>
#include <dirent.h>
#include <math.h>

#include "curate.h"
#include "db.h"
#include "outages.h"
#include "snapshot.h"
#include "storms.h"
#include "synth.h"
#include "synth_outages.h"
#include "testdb.h"
#include "truth.h"

#define TINY_GUST_SCALE 1.4f
/* Over-coverage bounds (docs/synthetic.md). A hull + 30 m polygon around a
 * dark subtree on the synthetic street grid takes in at most the premises
 * facing it across its streets and those of sibling secondaries inside its
 * hull, about as many again as it drops, so an hour holds at most twice
 * the dark customers (plus a few premises of slack for single-drop
 * outages); over an event the measured excess is 0-12 % (tiny 0 %, the
 * city crop 6 %, the whole city 12 %), bounded here at 50 %. */
#define OVER_HOUR 2.0
#define OVER_SLACK 30.0
#define OVER_AUC 1.5

static char s_db[128], s_ci[4096], s_root[256];
static PGconn *s_conn;

static int setup (void **state)
{
    if (tu_db_open ("resil_test_synth_outages", s_db, sizeof s_db, s_ci, sizeof s_ci, &s_conn) != 0)
        return -1;
    snprintf (s_root, sizeof s_root, "/tmp/resil_test_synth_outages_%d", (int) getpid ());
    return mkdir (s_root, 0755);
}

static int teardown (void **state)
{
    char cmd[512];
    snprintf (cmd, sizeof cmd, "rm -rf %s", s_root);
    if (system (cmd) != 0)
        fprintf (stderr, "teardown: could not remove %s\n", s_root);
    tu_db_close (s_db, &s_conn);
    return 0;
}

/* ---- the independent truth counts ---------------------------------------- */

typedef struct {
    event_t ev;
    truth_outage_t tr;
    uint32_t *out;      /* n_traj * n_feeders truth customers out */
    uint32_t *feeder_customers;
    curate_result_t *cur; /* curation of the truth counts */
} truth_case_t;

static void truth_case_free (truth_case_t *t)
{
    event_free (&t->ev);
    truth_outage_free (&t->tr);
    free (t->out);
    free (t->feeder_customers);
    curate_result_destroy (&t->cur);
}

/* Per-feeder truth counts by walking each customer's path to its root. */
static void truth_counts (const area_t *a, truth_case_t *t)
{
    uint32_t *in = malloc (a->n_nodes * sizeof *in);
    int64_t *job = malloc (a->n_edges * sizeof *job);
    assert_non_null (in);
    assert_non_null (job);
    for (uint32_t v = 0; v < a->n_nodes; v++)
        in[v] = UINT32_MAX;
    for (uint32_t e = 0; e < a->n_edges; e++) {
        in[a->edge_to[e]] = e;
        job[e] = -1;
    }
    for (uint32_t i = 0; i < t->tr.n_failed; i++)
        job[t->tr.edge[i]] = i;
    uint32_t nf = a->n_feeders, nh = t->tr.n_traj;
    t->out = calloc ((size_t) nh * nf, sizeof *t->out);
    t->feeder_customers = calloc (nf, sizeof *t->feeder_customers);
    assert_non_null (t->out);
    for (uint32_t c = 0; c < a->n_customers; c++) {
        uint32_t v = a->cust_node[c];
        if (in[v] == UINT32_MAX)
            continue; /* on a root bus: never out, on no feeder's lines */
        uint32_t f = a->edge_feeder[in[v]];
        t->feeder_customers[f] += a->cust_count[c];
        for (uint32_t h = 0; h < nh; h++) {
            int dark = 0;
            for (uint32_t e = in[v]; e != UINT32_MAX && !dark; e = in[a->edge_from[e]]) {
                int64_t j = job[e];
                dark = j >= 0 && t->tr.fail_t[j] <= h && h < t->tr.rest_t[j];
            }
            if (dark)
                t->out[(size_t) h * nf + f] += a->cust_count[c];
        }
    }
    for (uint32_t h = 0; h < nh; h++) {
        uint64_t s = 0;
        for (uint32_t f = 0; f < nf; f++)
            s += t->out[(size_t) h * nf + f];
        assert_int_equal (s, t->tr.traj[h]); /* the engine's own trajectory */
    }
    curate_params_t p;
    curate_params_defaults (&p);
    char err[256];
    assert_int_equal (curate_run (t->out, nh, nf, t->feeder_customers, &p, &t->cur, err,
                                  sizeof err), 0);
    free (in);
    free (job);
}

/* ---- files ------------------------------------------------------------- */

static int cmp_str (const void *a, const void *b)
{
    return strcmp (*(char *const *) a, *(char *const *) b);
}

/* The .geojson files of dir, sorted; *n gets their count. Caller frees. */
static char **list_files (const char *dir, size_t *n)
{
    DIR *d = opendir (dir);
    assert_non_null (d);
    size_t cap = 64, k = 0;
    char **v = malloc (cap * sizeof *v);
    struct dirent *de;
    while ((de = readdir (d))) {
        size_t len = strlen (de->d_name);
        if (len < 8 || strcmp (de->d_name + len - 8, ".geojson") != 0)
            continue;
        if (k == cap)
            v = realloc (v, (cap *= 2) * sizeof *v);
        v[k] = malloc (strlen (dir) + len + 2);
        sprintf (v[k++], "%s/%s", dir, de->d_name);
    }
    closedir (d);
    qsort (v, k, sizeof *v, cmp_str);
    *n = k;
    return v;
}

static void free_files (char **v, size_t n)
{
    for (size_t i = 0; i < n; i++)
        free (v[i]);
    free (v);
}

static char *slurp (const char *path, size_t *len)
{
    FILE *f = fopen (path, "rb");
    assert_non_null (f);
    fseek (f, 0, SEEK_END);
    long n = ftell (f);
    fseek (f, 0, SEEK_SET);
    char *b = malloc ((size_t) n + 1);
    assert_int_equal (fread (b, 1, (size_t) n, f), (size_t) n);
    b[n] = '\0';
    fclose (f);
    *len = (size_t) n;
    return b;
}

/* ---- the check --------------------------------------------------------- */

/* Writes the events' snapshots into a fresh folder, checks the files
 * (count, timestamps, identical bytes on a second write), imports them
 * for the stored area and compares PostGIS's counts and curated events
 * with the truth. */
static void run_case (const area_t *area, truth_case_t *cases, uint32_t n_cases,
                      const char *tag)
{
    char err[1024], dir[512], dir2[512];
    snprintf (dir, sizeof dir, "%s/%s", s_root, tag);
    snprintf (dir2, sizeof dir2, "%s/%s-again", s_root, tag);
    assert_int_equal (mkdir (dir, 0755), 0);
    assert_int_equal (mkdir (dir2, 0755), 0);
    int32_t area_id = 0;
    struct timespec t0, t1, t2;
    clock_gettime (CLOCK_MONOTONIC, &t0);
    if (db_store_area (s_conn, area, &area_id, err, sizeof err) != 0)
        fail_msg ("db_store_area: %s", err);
    clock_gettime (CLOCK_MONOTONIC, &t1);

    synth_outages_t *so = synth_outages_new (area, SYNTH_OUTAGES_BUFFER_M, err, sizeof err);
    if (!so)
        fail_msg ("synth_outages_new: %s", err);
    uint32_t expect_files = 0;
    for (uint32_t k = 0; k < n_cases; k++) {
        synth_outages_report_t r;
        if (synth_outages_write_event (so, &cases[k].ev, dir, &r, err, sizeof err) != 0)
            fail_msg ("synth_outages_write_event: %s", err);
        assert_int_equal (r.n_files, cases[k].tr.n_traj);
        assert_int_equal (r.n_failed, cases[k].tr.n_failed);
        assert_int_equal (r.first_unix, cases[k].ev.start_unix);
        if (synth_outages_write_event (so, &cases[k].ev, dir2, NULL, err, sizeof err) != 0)
            fail_msg ("second write: %s", err);
        expect_files += r.n_files;
    }
    synth_outages_destroy (&so);
    assert_null (so);

    size_t n = 0, n2 = 0;
    char **paths = list_files (dir, &n);
    char **paths2 = list_files (dir2, &n2);
    assert_int_equal (n, expect_files);
    assert_int_equal (n2, n);
    for (size_t i = 0; i < n; i++) {
        size_t l1, l2;
        char *a = slurp (paths[i], &l1), *b = slurp (paths2[i], &l2);
        assert_int_equal (l1, l2); /* same area and event: the same bytes */
        assert_memory_equal (a, b, l1);
        /* The top-level timestamp is the one the importer reads. */
        const char *ts = strstr (a, "\"timestamp\":\"");
        assert_non_null (ts);
        char text[40];
        assert_int_equal (sscanf (ts + 13, "%39[^\"]", text), 1);
        int64_t t_ts, t_name;
        assert_int_equal (snapshot_parse_time (text, NULL, &t_ts), 0);
        assert_int_equal (snapshot_parse_time (NULL, paths[i], &t_name), 0);
        assert_int_equal (t_ts, t_name);
        free (a);
        free (b);
    }
    free_files (paths2, n2);

    outages_report_t rep;
    clock_gettime (CLOCK_MONOTONIC, &t2);
    if (outages_import_geojson (s_conn, area->name, (const char *const *) paths, n, NULL, &rep,
                                err, sizeof err) != 0)
        fail_msg ("outages_import_geojson: %s", err);
    free_files (paths, n);
    struct timespec t3;
    clock_gettime (CLOCK_MONOTONIC, &t3);
    fprintf (stderr, "%s: store area %.1f s, write %.1f s, import %.1f s\n", tag,
             (t1.tv_sec - t0.tv_sec) + 1e-9 * (t1.tv_nsec - t0.tv_nsec),
             (t2.tv_sec - t1.tv_sec) + 1e-9 * (t2.tv_nsec - t1.tv_nsec),
             (t3.tv_sec - t2.tv_sec) + 1e-9 * (t3.tv_nsec - t2.tv_nsec));
    assert_int_equal (rep.n_files, n);
    assert_int_equal (rep.n_artifact_hours, 0);

    uint32_t nf = area->n_feeders;
    char sql[1024];
    uint32_t truth_events = 0;
    for (uint32_t k = 0; k < n_cases; k++) {
        truth_case_t *t = &cases[k];
        uint32_t nh = t->tr.n_traj;
        /* Every hour, every feeder: PostGIS's count >= the truth. */
        uint32_t *got = calloc ((size_t) nh * nf, sizeof *got);
        snprintf (sql, sizeof sql,
                  "SELECT (extract (epoch FROM hour)::bigint - %lld) / 3600, feeder, "
                  "customers_out FROM resil.outage_counts WHERE area_id = %d "
                  "AND hour >= to_timestamp (%lld) AND hour < to_timestamp (%lld)",
                  (long long) t->ev.start_unix, (int) area_id, (long long) t->ev.start_unix,
                  (long long) t->ev.start_unix + 3600LL * nh);
        char *rows = tu_query_text (s_ci, sql);
        assert_non_null (rows);
        for (char *line = strtok (rows, "\n"); line; line = strtok (NULL, "\n")) {
            long long h;
            unsigned f, c;
            assert_int_equal (sscanf (line, "%lld|%u|%u", &h, &f, &c), 3);
            assert_true (h >= 0 && h < nh && f < nf);
            got[(size_t) h * nf + f] = c;
        }
        free (rows);
        double truth_auc = 0, got_auc = 0, worst = 1.0;
        for (uint32_t h = 0; h < nh; h++) {
            uint64_t tot = 0, gtot = 0;
            for (uint32_t f = 0; f < nf; f++) {
                uint32_t want = t->out[(size_t) h * nf + f], have = got[(size_t) h * nf + f];
                if (have < want)
                    fail_msg ("%s hour %u feeder %u: polygons hold %u customers, %u are out",
                              t->ev.name, h, f, have, want);
                tot += want;
                gtot += have;
            }
            if ((double) gtot > OVER_HOUR * (double) tot + OVER_SLACK)
                fail_msg ("%s hour %u: polygons hold %llu customers for %llu out", t->ev.name,
                          h, (unsigned long long) gtot, (unsigned long long) tot);
            truth_auc += (double) tot;
            got_auc += (double) gtot;
            if (tot > 0 && (double) gtot / (double) tot > worst)
                worst = (double) gtot / (double) tot;
        }
        fprintf (stderr, "%s %s: truth customer-hours %.0f, in polygons %.0f (x%.3f), "
                 "worst hour x%.3f, %u failures, %u truth events\n", tag, t->ev.name, truth_auc,
                 got_auc, truth_auc > 0 ? got_auc / truth_auc : 0.0, worst, t->tr.n_failed, t->cur->n_events);
        if (truth_auc > 0)
            assert_true (got_auc <= OVER_AUC * truth_auc);
        else
            assert_true (got_auc == 0); /* nothing out: empty snapshots */

        /* Each truth event lies inside one curated event whose trajectory
         * is >= the truth hour by hour. */
        for (uint32_t e = 0; e < t->cur->n_events; e++) {
            const curate_event_t *te = &t->cur->events[e];
            snprintf (sql, sizeof sql,
                      "SELECT (extract (epoch FROM start_time)::bigint - %lld) / 3600, n_hours, "
                      "array_to_string (observed, ' ') FROM resil.curated_events "
                      "WHERE area_id = %d AND start_time <= to_timestamp (%lld) "
                      "AND start_time + n_hours * interval '1 hour' > to_timestamp (%lld)",
                      (long long) t->ev.start_unix, (int) area_id,
                      (long long) t->ev.start_unix + 3600LL * te->first_hour,
                      (long long) t->ev.start_unix + 3600LL * te->last_hour);
            char *row = tu_query_text (s_ci, sql);
            assert_non_null (row);
            long long first;
            unsigned len;
            int used = 0;
            if (sscanf (row, "%lld|%u|%n", &first, &len, &used) != 2)
                fail_msg ("%s: no curated event covers truth hours %u..%u", t->ev.name,
                          te->first_hour, te->last_hour);
            assert_true (first >= 0 && first + len <= nh); /* inside the event's hours */
            const char *p = row + used;
            double auc = 0, tauc = 0;
            for (unsigned i = 0; i < len; i++) {
                char *end;
                unsigned long v = strtoul (p, &end, 10);
                assert_true (end != p);
                p = end;
                uint32_t h = (uint32_t) first + i;
                if (v < t->tr.traj[h])
                    fail_msg ("%s curated hour %u: observed %lu < truth %u", t->ev.name, h, v,
                              t->tr.traj[h]);
                auc += (double) v;
                tauc += t->tr.traj[h];
            }
            assert_true (auc <= OVER_AUC * tauc);
            free (row);
            truth_events++;
        }
        free (got);
    }
    /* Every curated event lies inside the hours of one event's truth
     * outage: the empty snapshots around them invent nothing. */
    snprintf (sql, sizeof sql,
              "SELECT extract (epoch FROM start_time)::bigint, n_hours FROM "
              "resil.curated_events WHERE area_id = %d ORDER BY event_no", (int) area_id);
    char *evs = tu_query_text (s_ci, sql);
    assert_non_null (evs);
    long n_cur = 0;
    for (char *line = strtok (evs, "\n"); line; line = strtok (NULL, "\n"), n_cur++) {
        long long st;
        unsigned len;
        assert_int_equal (sscanf (line, "%lld|%u", &st, &len), 2);
        int inside = 0;
        for (uint32_t k = 0; k < n_cases && !inside; k++)
            inside = st >= cases[k].ev.start_unix
                     && st + 3600LL * len <= cases[k].ev.start_unix + 3600LL * cases[k].tr.n_traj;
        if (!inside)
            fail_msg ("curated event at %lld (%u h) is outside every truth outage", st, len);
    }
    free (evs);
    assert_true (n_cur >= 1);
    snprintf (sql, sizeof sql,
              "SELECT count(*) FROM resil.catalogue_events WHERE area_id = %d "
              "AND observed_source = 'curated'", (int) area_id);
    assert_int_equal (tu_query_long (s_ci, sql), n_cur);
    assert_true (truth_events >= 1);
}

static void load_case (const area_t *area, const char *name, float scale, truth_case_t *t)
{
    char err[512];
    memset (t, 0, sizeof *t);
    assert_int_equal (storms_event (name, area, &t->ev, err, sizeof err), 0);
    for (size_t i = 0; i < (size_t) t->ev.n_hours * t->ev.n_patches; i++)
        t->ev.gust[i] *= scale;
    if (truth_outage (area, &t->ev, &t->tr, err, sizeof err) != 0)
        fail_msg ("truth_outage: %s", err);
    truth_counts (area, t);
}

/* truth_outage is the episode truth_observe uses: the same trajectory
 * before the observation effect (peak and hours of the observed series
 * follow from it within the coverage bias and noise). */
static void test_truth_outage_matches_observe (void **state)
{
    char err[512];
    area_t *a = synth_area ("tiny", 7, err, sizeof err);
    assert_non_null (a);
    event_t ev;
    memset (&ev, 0, sizeof ev);
    assert_int_equal (storms_event ("2023-03-03-front", a, &ev, err, sizeof err), 0);
    truth_outage_t tr;
    assert_int_equal (truth_outage (a, &ev, &tr, err, sizeof err), 0);
    assert_int_equal (truth_observe (a, &ev, err, sizeof err), 0);
    assert_int_equal (ev.n_observed, tr.n_traj);
    /* The observation effect is a multiplier 0.93 x lognormal(log-sd 0.12)
     * (docs/synthetic.md): within 5 sd it lies in [0.51, 1.69], so the
     * observed hours are the truth's scaled within those bounds. */
    for (uint32_t h = 0; h < tr.n_traj; h++) {
        double lo = 0.93 * exp (-5 * 0.12) * tr.traj[h], hi = 0.93 * exp (5 * 0.12) * tr.traj[h];
        assert_true (ev.observed[h] >= floor (lo) && ev.observed[h] <= ceil (hi));
    }
    for (uint32_t i = 0; i < tr.n_failed; i++) {
        assert_true (tr.rest_t[i] >= tr.fail_t[i]);
        assert_true (tr.fail_t[i] == floor (tr.fail_t[i])); /* failures at hour marks */
    }
    truth_outage_free (&tr);
    assert_null (tr.traj);
    event_free (&ev);
    area_destroy (&a);
}

static void test_tiny_strong_events (void **state)
{
    char err[512];
    area_t *a = synth_area ("tiny", 7, err, sizeof err);
    assert_non_null (a);
    /* The two events that give the tiny truth a curatable outage at this
     * strength (four feeders of about 55 customers). */
    truth_case_t c[2];
    load_case (a, "2023-03-03-front", TINY_GUST_SCALE, &c[0]);
    load_case (a, "2023-08-24-derecho", TINY_GUST_SCALE, &c[1]);
    run_case (a, c, 2, "tiny");
    truth_case_free (&c[0]);
    truth_case_free (&c[1]);
    area_destroy (&a);
}

/* The feeders of the city whose root lies within half_m of the city's
 * centre (Chebyshev distance), with their nodes, components and customers
 * renumbered in the same order, every patch and depot kept (so the city's
 * events fit it). A city-built area small enough for PostGIS to curate in
 * a few seconds. Caller owns the result. */
static area_t *city_crop (const area_t *c, double half_m)
{
    double cx = 0.5 * (c->patch_box[0] + c->patch_box[4 * (c->n_patches - 1) + 2]);
    double cy = 0.5 * (c->patch_box[1] + c->patch_box[4 * (c->n_patches - 1) + 3]);
    int32_t *fmap = malloc (c->n_feeders * sizeof *fmap);
    int32_t *nfeed = malloc (c->n_nodes * sizeof *nfeed);
    int64_t *nmap = malloc (c->n_nodes * sizeof *nmap);
    assert_true (fmap && nfeed && nmap);
    uint32_t nf = 0, nn = 0, ne = 0, nc = 0;
    for (uint32_t f = 0; f < c->n_feeders; f++) {
        uint32_t r = c->feeder_root[f];
        int in = fabs (c->node_x[r] - cx) <= half_m && fabs (c->node_y[r] - cy) <= half_m;
        fmap[f] = in ? (int32_t) nf++ : -1;
    }
    for (uint32_t v = 0; v < c->n_nodes; v++)
        nfeed[v] = -1;
    for (uint32_t f = 0; f < c->n_feeders; f++)
        nfeed[c->feeder_root[f]] = (int32_t) f;
    for (uint32_t e = 0; e < c->n_edges; e++)
        nfeed[c->edge_to[e]] = (int32_t) c->edge_feeder[e];
    for (uint32_t v = 0; v < c->n_nodes; v++)
        nmap[v] = nfeed[v] >= 0 && fmap[nfeed[v]] >= 0 ? (int64_t) nn++ : -1;
    for (uint32_t e = 0; e < c->n_edges; e++)
        ne += fmap[c->edge_feeder[e]] >= 0;
    for (uint32_t k = 0; k < c->n_customers; k++)
        nc += nmap[c->cust_node[k]] >= 0;
    area_t *a = area_new (nn, ne, nf, nc, c->n_patches, c->n_depots);
    assert_non_null (a);
    snprintf (a->name, sizeof a->name, "%.50s-crop", c->name);
    a->srid = c->srid;
    for (uint32_t v = 0; v < c->n_nodes; v++)
        if (nmap[v] >= 0) {
            a->node_x[nmap[v]] = c->node_x[v];
            a->node_y[nmap[v]] = c->node_y[v];
        }
    for (uint32_t e = 0, k = 0; e < c->n_edges; e++) {
        if (fmap[c->edge_feeder[e]] < 0)
            continue;
        a->edge_from[k] = (uint32_t) nmap[c->edge_from[e]];
        a->edge_to[k] = (uint32_t) nmap[c->edge_to[e]];
        a->edge_kind[k] = c->edge_kind[e];
        a->edge_overhead[k] = c->edge_overhead[e];
        a->edge_veg[k] = c->edge_veg[e];
        a->edge_length[k] = c->edge_length[e];
        a->edge_patch[k] = c->edge_patch[e];
        a->edge_feeder[k] = (uint32_t) fmap[c->edge_feeder[e]];
        k++;
    }
    for (uint32_t f = 0; f < c->n_feeders; f++)
        if (fmap[f] >= 0)
            a->feeder_root[fmap[f]] = (uint32_t) nmap[c->feeder_root[f]];
    for (uint32_t i = 0, k = 0; i < c->n_customers; i++) {
        if (nmap[c->cust_node[i]] < 0)
            continue;
        a->cust_x[k] = c->cust_x[i];
        a->cust_y[k] = c->cust_y[i];
        a->cust_count[k] = c->cust_count[i];
        a->cust_node[k] = (uint32_t) nmap[c->cust_node[i]];
        k++;
    }
    memcpy (a->patch_box, c->patch_box, 4 * sizeof (double) * c->n_patches);
    memcpy (a->depot_x, c->depot_x, sizeof (double) * c->n_depots);
    memcpy (a->depot_y, c->depot_y, sizeof (double) * c->n_depots);
    free (fmap);
    free (nfeed);
    free (nmap);
    char err[256];
    if (area_validate (a, err, sizeof err) != 0)
        fail_msg ("city crop: %s", err);
    return a;
}

/* The strongest storm on the centre of the city (about 3 x 3 substations;
 * RESIL_TEST_CITY_FULL=1 runs the whole city instead: about a minute,
 * mostly PostGIS storing 336,000 customers and curating). */
static void test_city_strongest (void **state)
{
    char err[512];
    area_t *city = synth_area ("city", 7, err, sizeof err);
    assert_non_null (city);
    const char *full = getenv ("RESIL_TEST_CITY_FULL");
    area_t *a = city;
    if (!full || strcmp (full, "1") != 0) {
        a = city_crop (city, 3800.0);
        area_destroy (&city);
    }
    truth_case_t c;
    load_case (a, storms_strongest (), 1.0f, &c);
    run_case (a, &c, 1, "city");
    truth_case_free (&c);
    area_destroy (&a);
}

static void test_bad_input (void **state)
{
    char err[512];
    area_t *a = synth_area ("tiny", 7, err, sizeof err);
    assert_non_null (a);
    assert_null (synth_outages_new (a, 0.0, err, sizeof err));
    assert_non_null (strstr (err, "buffer"));
    assert_null (synth_outages_new (a, NAN, err, sizeof err));
    a->srid = 999999;
    assert_null (synth_outages_new (a, 30.0, err, sizeof err));
    assert_non_null (strstr (err, "EPSG:999999"));
    a->srid = 32617;
    synth_outages_t *so = synth_outages_new (a, 30.0, err, sizeof err);
    assert_non_null (so);
    event_t ev;
    memset (&ev, 0, sizeof ev);
    assert_int_equal (storms_event ("2023-03-03-front", a, &ev, err, sizeof err), 0);
    assert_int_equal (synth_outages_write_event (so, &ev, "/nonexistent/folder", NULL, err,
                                                 sizeof err), -1);
    assert_non_null (strstr (err, "/nonexistent/folder"));
    event_free (&ev);
    synth_outages_destroy (&so);
    synth_outages_destroy (&so); /* safe twice */
    area_destroy (&a);
}

int main (void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test (test_truth_outage_matches_observe),
        cmocka_unit_test (test_bad_input),
        cmocka_unit_test (test_tiny_strong_events),
        cmocka_unit_test (test_city_strongest),
    };
    return cmocka_run_group_tests (tests, setup, teardown);
}
