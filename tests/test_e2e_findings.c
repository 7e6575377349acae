/*
 * test_e2e_findings.c - `resil findings` end to end: a small study with
 * the configuration names of studies/paper.json (tiny area, 64 episodes) is
 * run by `resil run`, and `resil findings` writes every finding with a
 * verdict (seven: finding 5 has a within-event part for the configuration
 * with an uncertain fragility factor); the numbers it prints are the database's (the F sweep's mean
 * ratios, the flood share, the stabilisation counts), and a study without
 * the paper's setups says "not testable here" instead of guessing.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <sys/stat.h>
#include <cmocka.h>

#include "testutil.h"

static char s_dir[256], s_db[64], s_ci[1024];

static int run_logged (char *const argv[], const char *tag)
{
    char log[4200], out[4200];
    snprintf (log, sizeof log, "%s/%s.log", s_dir, tag);
    snprintf (out, sizeof out, "%s/%s.out", s_dir, tag);
    int rc = tu_wait (tu_spawn (argv, log, out), 300);
    if (rc != 0) {
        tu_dump_file (out);
        tu_dump_file (log);
    }
    return rc;
}

static int setup (void **state)
{
    (void) state;
    snprintf (s_dir, sizeof s_dir, "/tmp/resil-findings-%d", (int) getpid ());
    mkdir (s_dir, 0700);
    return tu_db_create ("resil_findings", s_db, sizeof s_db, s_ci, sizeof s_ci);
}

static int teardown (void **state)
{
    (void) state;
    tu_db_drop (s_db);
    char cmd[300];
    snprintf (cmd, sizeof cmd, "rm -rf '%s'", s_dir);
    return system (cmd) == 0 ? 0 : -1;
}

static char *s_findings (const char *spec_path, const char *tag)
{
    char *argv[] = {"resil", "findings", "--db", s_ci, (char *) (uintptr_t) spec_path, NULL};
    assert_int_equal (run_logged (argv, tag), 0);
    char out[4200];
    snprintf (out, sizeof out, "%s/%s.out", s_dir, tag);
    char *text = tu_read_file (out);
    assert_non_null (text);
    return text;
}

static void test_paper_names (void **state)
{
    (void) state;
    char spec[4200];
    snprintf (spec, sizeof spec, "%s/paper-small.json", s_dir);
    FILE *f = fopen (spec, "w");
    assert_non_null (f);
    fputs ("{\"name\": \"paper-small\", \"seed\": 5, \"episodes\": 64, \"unit_episodes\": 16,"
           " \"area\": {\"generator\": \"synthetic\", \"preset\": \"tiny\", \"seed\": 7},"
           " \"events\": [\"all\"], \"baseline\": \"reference\", \"configs\": ["
           " {\"name\": \"reference\"}, {\"name\": \"overhead-services\", \"services_overhead\": true},"
           " {\"name\": \"crews6-u2-4\", \"crews\": 6, \"repair_hours\": [2, 4]},"
           " {\"name\": \"random\", \"policy\": \"random\"},"
           " {\"name\": \"criticality\", \"policy\": \"criticality\"},"
           " {\"name\": \"hybrid\", \"policy\": \"hybrid\"},"
           " {\"name\": \"fragility\", \"fragility_factor\": [0.7, 0.9]},"
           " {\"name\": \"coupled\", \"flood\": {\"enabled\": true}},"
           " {\"name\": \"coupled-uncertain-F\", \"flood\": {\"enabled\": true},"
           " \"fragility_factor\": {\"lognormal\": {\"median\": 0.8, \"sigma\": 0.1}}}]}\n", f);
    fclose (f);
    char *run[] = {"resil", "run", "--db", s_ci, "--workers", "2", "--quiet", spec, NULL};
    assert_int_equal (run_logged (run, "run"), 0);
    char *md = s_findings (spec, "findings");
    static const char *sections[] = {"## 1. The convergence ladders", "## 2. Simulated-to-observed",
                                     "## 3. Topology and crew", "## 4. Random ordering",
                                     "## 5. Flood episodes", "### 5b. Within one event",
                                     "## 6. The survey comparison"};
    int verdicts = 0;
    for (const char *p = md; (p = strstr (p, "**Verdict: ")); p++)
        verdicts++;
    assert_int_equal (verdicts, 7);
    for (size_t i = 0; i < 7; i++)
        if (!strstr (md, sections[i]))
            fail_msg ("no section '%s' in:\n%s", sections[i], md);
    /* The sweep's F = 0.9 mean AUC ratio as the database has it. */
    char *want = tu_query_text (
        s_ci, "SELECT format ('| auc | 0.90 | %s |', to_char (mean_ratio, 'FM990.000')) FROM "
              "resil.v_sensitivity WHERE metric = 'auc' AND fragility_factor = 0.9");
    assert_non_null (want);
    if (!strstr (md, want))
        fail_msg ("'%s' not in the findings:\n%s", want, md);
    free (want);
    /* The flood share and the stabilisation total. */
    want = tu_query_text (s_ci, "SELECT format ('Any flooded customer: %s %% of %s episodes',"
                                " to_char (100.0 * sum (n_any_cust) / sum (n), 'FM990.00'), "
                                "sum (n)) FROM resil.flood_overall o JOIN resil.configs c USING "
                                "(study_id, config_idx) WHERE c.name = 'coupled'");
    assert_non_null (want);
    want[strcspn (want, "\n")] = '\0';
    if (!strstr (md, want))
        fail_msg ("'%s' not in the findings:\n%s", want, md);
    free (want);
    /* Common random numbers at work: for every configuration and metric
     * where the two samples vary, the paired interval is narrower than the
     * unpaired one in most events, and never wider for criticality against
     * the reference on peak (their failures are the same). */
    assert_int_equal (tu_query_long (s_ci, "SELECT count (*) FROM resil.v_paired_differences "
                                           "WHERE config = 'criticality' AND metric = 'peak' AND "
                                           "ci_hi - ci_lo > unpaired_ci_hi - unpaired_ci_lo"),
                      0);
    assert_true (tu_query_long (s_ci, "SELECT count (*) FILTER (WHERE ci_hi - ci_lo < "
                                      "unpaired_ci_hi - unpaired_ci_lo) * 10 - count (*) * 8 FROM "
                                      "resil.paired_differences WHERE unpaired_ci_hi > "
                                      "unpaired_ci_lo") >= 0);
    long groups = tu_query_long (s_ci, "SELECT count (*) FROM resil.stabilisation");
    char frag[64];
    snprintf (frag, sizeof frag, "of %ld groups are stable by 256", groups);
    assert_non_null (strstr (md, frag));
    free (md);

    /* The bundled tiny study lacks the paper's setups: not testable. */
    const char *src = getenv ("RESIL_SOURCE_DIR");
    assert_non_null (src);
    char tiny[4200];
    snprintf (tiny, sizeof tiny, "%s/studies/tiny.json", src);
    char *run2[] = {"resil", "run", "--db", s_ci, "--workers", "1", "--quiet", tiny, NULL};
    assert_int_equal (run_logged (run2, "run-tiny"), 0);
    md = s_findings (tiny, "findings-tiny");
    assert_non_null (strstr (md, "**Verdict: not testable here.** The study lacks the "
                                 "overhead-services or crews6-u2-4 setup."));
    assert_non_null (strstr (md, "**Verdict: not testable here.** The study lacks one of the "
                                 "four orderings."));
    free (md);
}

int main (void)
{
    const struct CMUnitTest tests[] = {cmocka_unit_test (test_paper_names)};
    return cmocka_run_group_tests (tests, setup, teardown);
}
