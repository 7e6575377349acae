/*
 * test_feeder_hours.c - per-feeder customer-hours of an episode
 * (engine_feeder_hours, the simulated side of the survey comparison).
 *
 * Checked against two things computed another way:
 *   - engine_node_outages, which walks each customer's path to its
 *     substation: customers x measure of its node's outage intervals,
 *     summed per feeder, must equal engine_feeder_hours per feeder;
 *   - the episode's AUC (metrics from the system step function): the
 *     per-feeder values must sum to it.
 * Plus the contract: ascending feeder ids, positive values only, a refusal
 * before any episode, and identical values when the episode is rerun after
 * others (no state leaks between episodes).
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "area.h"
#include "damage.h"
#include "engine.h"
#include "storms.h"
#include "study.h"
#include "synth.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

static char err[256];

typedef struct {
    area_t *area;
    engine_t *eng;
    event_t ev;
    config_t cfg;
    damage_t *dmg;
} fx_t;

static int setup (void **state)
{
    fx_t *f = calloc (1, sizeof *f);
    f->area = synth_area ("tiny", 3, err, sizeof err);
    assert_non_null (f->area);
    f->eng = engine_new (f->area, err, sizeof err);
    assert_non_null (f->eng);
    config_defaults (&f->cfg);
    /* A high fragility factor so that most episodes fail something on
     * several feeders of the small area. */
    f->cfg.fragility_factor = 2.0;
    assert_int_equal (storms_event (storms_strongest (), f->area, &f->ev, err, sizeof err), 0);
    f->dmg = damage_new (engine_area (f->eng), &f->ev, &f->cfg, err, sizeof err);
    assert_non_null (f->dmg);
    *state = f;
    return 0;
}

static int teardown (void **state)
{
    fx_t *f = *state;
    damage_destroy (&f->dmg);
    event_free (&f->ev);
    engine_destroy (&f->eng);
    area_destroy (&f->area);
    free (f);
    return 0;
}

static void test_before_episode (void **state)
{
    (void) state;
    area_t *a = synth_area ("tiny", 3, err, sizeof err);
    engine_t *e = engine_new (a, err, sizeof err);
    uint32_t *ids = NULL, n = 7;
    size_t cap = 0;
    double *v = NULL;
    assert_int_equal (engine_feeder_hours (e, &ids, &v, &n, &cap, err, sizeof err), -1);
    assert_int_equal (n, 0);
    assert_non_null (strstr (err, "no completed episode"));
    engine_destroy (&e);
    area_destroy (&a);
}

static void test_against_paths_and_auc (void **state)
{
    fx_t *f = *state;
    const area_t *a = f->area;
    episode_result_t r;
    memset (&r, 0, sizeof r);
    uint32_t *ids = NULL, n = 0;
    size_t cap = 0;
    double *v = NULL;
    double *by_path = calloc (a->n_feeders, sizeof *by_path);
    interval_t **iv = calloc (a->n_customers, sizeof *iv);
    uint32_t *niv = calloc (a->n_customers, sizeof *niv);
    size_t *caps = calloc (a->n_customers, sizeof *caps);
    uint32_t multi = 0, nested = 0;
    for (uint32_t ep = 0; ep < 40; ep++) {
        assert_int_equal (engine_run_episode (f->eng, f->dmg, &f->ev, &f->cfg, 5, ep, &r, err,
                                              sizeof err), 0);
        assert_int_equal (engine_feeder_hours (f->eng, &ids, &v, &n, &cap, err, sizeof err), 0);
        assert_int_equal (engine_node_outages (f->eng, a->cust_node, a->n_customers, iv, niv,
                                               caps, err, sizeof err), 0);
        memset (by_path, 0, a->n_feeders * sizeof *by_path);
        for (uint32_t c = 0; c < a->n_customers; c++) {
            double len = 0;
            for (uint32_t k = 0; k < niv[c]; k++)
                len += iv[c][k].end - iv[c][k].start;
            if (niv[c] > 1)
                nested++;
            /* The customer's feeder: that of the edge into its node. */
            uint32_t fe = UINT32_MAX;
            for (uint32_t e = 0; e < a->n_edges; e++)
                if (a->edge_to[e] == a->cust_node[c]) {
                    fe = a->edge_feeder[e];
                    break;
                }
            assert_true (fe < a->n_feeders);
            by_path[fe] += (double) a->cust_count[c] * len;
        }
        double sum = 0;
        uint32_t k = 0;
        for (uint32_t fd = 0; fd < a->n_feeders; fd++) {
            if (by_path[fd] <= 0) {
                /* Not listed when nothing was out on it. */
                assert_true (k >= n || ids[k] != fd);
                continue;
            }
            assert_true (k < n);
            assert_int_equal (ids[k], fd);
            assert_true (v[k] > 0);
            assert_true (fabs (v[k] - by_path[fd]) <= 1e-9 * by_path[fd]);
            sum += v[k];
            k++;
        }
        assert_int_equal (k, n);
        assert_true (fabs (sum - r.auc) <= 1e-9 * (r.auc > 1 ? r.auc : 1));
        if (n > 1)
            multi++;
    }
    /* The episodes exercised what matters: several feeders at once and
     * customers under more than one failure (nested outages). */
    assert_true (multi > 10);
    assert_true (nested > 0);
    for (uint32_t c = 0; c < a->n_customers; c++)
        free (iv[c]);
    free (iv);
    free (niv);
    free (caps);
    free (by_path);
    free (ids);
    free (v);
    episode_result_free (&r);
}

static void test_rerun_identical (void **state)
{
    fx_t *f = *state;
    episode_result_t r;
    memset (&r, 0, sizeof r);
    uint32_t *i1 = NULL, *i2 = NULL, n1 = 0, n2 = 0;
    size_t c1 = 0, c2 = 0;
    double *v1 = NULL, *v2 = NULL;
    assert_int_equal (engine_run_episode (f->eng, f->dmg, &f->ev, &f->cfg, 9, 3, &r, err,
                                          sizeof err), 0);
    assert_int_equal (engine_feeder_hours (f->eng, &i1, &v1, &n1, &c1, err, sizeof err), 0);
    for (uint32_t ep = 10; ep < 15; ep++) {
        assert_int_equal (engine_run_episode (f->eng, f->dmg, &f->ev, &f->cfg, 9, ep, &r, err,
                                              sizeof err), 0);
        assert_int_equal (engine_feeder_hours (f->eng, &i2, &v2, &n2, &c2, err, sizeof err), 0);
    }
    assert_int_equal (engine_run_episode (f->eng, f->dmg, &f->ev, &f->cfg, 9, 3, &r, err,
                                          sizeof err), 0);
    assert_int_equal (engine_feeder_hours (f->eng, &i2, &v2, &n2, &c2, err, sizeof err), 0);
    assert_true (n1 > 0);
    assert_int_equal (n1, n2);
    assert_memory_equal (i1, i2, n1 * sizeof *i1);
    assert_memory_equal (v1, v2, n1 * sizeof *v1);
    free (i1), free (i2), free (v1), free (v2);
    episode_result_free (&r);
}

int main (void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test (test_before_episode),
        cmocka_unit_test (test_against_paths_and_auc),
        cmocka_unit_test (test_rerun_identical),
    };
    return cmocka_run_group_tests (tests, setup, teardown);
}
