/*
 * test_spec.c - the study spec parser (common/spec.c) and the plain-data
 * helpers of common/study.c: the bundled studies parse, defaults are those
 * of MODEL.md, sweeps expand in the documented order and names, the study
 * id is deterministic and follows the content, and every validation error
 * gives its exact message; distributions on fields (parameter uncertainty)
 * parse, name, sweep, hash and fail as documented.
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <cmocka.h>

#include <errno.h>
#include <jansson.h>
#include <openssl/evp.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "dist.h"
#include "params.h"
#include "spec.h"
#include "study.h"

#include <math.h>

#define AREA_TINY "\"area\":{\"generator\":\"synthetic\",\"preset\":\"tiny\",\"seed\":3}"
#define HEAD "{\"name\":\"t\",\"seed\":1,\"episodes\":10," AREA_TINY ",\"events\":[\"all\"]"

/* A minimal valid spec, as a JSON object the root-level cases edit. */
static const char *s_base =
    HEAD ",\"configs\":[{\"name\":\"reference\"}]}";

static int parse_fmt (study_t *s, char *err, size_t err_len, const char *fmt, ...)
    __attribute__ ((format (printf, 4, 5)));

static int parse_fmt (study_t *s, char *err, size_t err_len, const char *fmt, ...)
{
    char text[8192];
    va_list ap;
    va_start (ap, fmt);
    int n = vsnprintf (text, sizeof text, fmt, ap);
    va_end (ap);
    assert_true (n > 0 && (size_t) n < sizeof text);
    return spec_parse_string (text, s, err, err_len);
}

/* Parses text, expecting failure with exactly the message expect, and
 * checks that the study handed back is empty. */
static void expect_error_text (const char *text, const char *expect)
{
    study_t s;
    memset (&s, 0x5a, sizeof s); /* garbage in: the parser must not free it */
    char err[1024] = "";
    int rc = spec_parse_string (text, &s, err, sizeof err);
    if (rc != -1 || strcmp (err, expect) != 0)
        fprintf (stderr, "spec:   %s\nwanted: %s\ngot:    %s (rc %d)\n", text, expect, err, rc);
    assert_int_equal (rc, -1);
    assert_string_equal (err, expect);
    assert_null (s.configs);
    assert_null (s.event_names);
    assert_int_equal (s.n_configs, 0);
    assert_int_equal (s.n_event_names, 0);
}

/* The spec with configs = [configs_json]. */
static void expect_config_error (const char *configs_json, const char *expect)
{
    char text[8192];
    snprintf (text, sizeof text, HEAD ",\"configs\":[%s]}", configs_json);
    expect_error_text (text, expect);
}

/* The base spec with root member key set to value_json (NULL: removed). */
static void expect_root_error (const char *key, const char *value_json, const char *expect)
{
    json_error_t jerr;
    json_t *root = json_loads (s_base, 0, &jerr);
    assert_non_null (root);
    if (value_json) {
        json_t *v = json_loads (value_json, JSON_DECODE_ANY, &jerr);
        assert_non_null (v);
        json_object_set_new (root, key, v);
    }
    else
        json_object_del (root, key);
    char *text = json_dumps (root, JSON_COMPACT);
    json_decref (root);
    expect_error_text (text, expect);
    free (text);
}

static void parse_ok (const char *text, study_t *s)
{
    char err[1024] = "";
    int rc = spec_parse_string (text, s, err, sizeof err);
    if (rc != 0)
        fprintf (stderr, "spec: %s\nerror: %s\n", text, err);
    assert_int_equal (rc, 0);
}

/* True when two configurations agree on every model field (names aside). */
static bool same_model (const config_t *a, const config_t *b)
{
    config_t x = *a, y = *b;
    memset (x.name, 0, sizeof x.name);
    memset (y.name, 0, sizeof y.name);
    return memcmp (&x, &y, sizeof x) == 0;
}

static bool is_hex12_id (const char *id, const char *name)
{
    size_t n = strlen (name);
    if (strncmp (id, name, n) != 0 || id[n] != '-' || strlen (id) != n + 13)
        return false;
    for (size_t i = n + 1; id[i]; i++)
        if (!strchr ("0123456789abcdef", id[i]))
            return false;
    return true;
}

/* ---- study.c ---------------------------------------------------------- */

static void test_config_defaults (void **state)
{
    (void) state;
    config_t c;
    memset (&c, 0x77, sizeof c);
    config_defaults (&c);
    /* MODEL.md and the spec brief state these; they are typed in here
     * independently of study.c's table. */
    assert_string_equal (c.name, "reference");
    assert_true (c.fragility_factor == 0.80);
    assert_true (c.k_v == 0.5);
    assert_true (c.l_ref == 100.0);
    assert_false (c.services_overhead);
    assert_int_equal (c.crews, 12);
    assert_true (c.repair_min_h == 2.0 && c.repair_max_h == 3.0);
    assert_true (c.speed_kmh == 40.0);
    assert_int_equal (c.policy, POLICY_PROXIMITY);
    assert_true (c.w_c == 1.0 && c.w_b == 1.0 && c.w_d == 1.0);
    assert_true (c.backlog_ramp_h == 24.0);
    assert_int_equal (c.repair_start, REPAIR_AFTER);
    assert_true (c.safety_gust == 17.0);
    /* MODEL.md section 7 defaults; flooding is off unless asked for. */
    assert_false (c.flood);
    assert_true (c.flood_delay_h == 1.0);
    assert_true (c.front_min_m == 100.0 && c.front_extra_m == 0.0);
    assert_true (c.grow_min_m == 30.0 && c.grow_max_m == 60.0);
    assert_true (c.r_max_m == 250.0);
    assert_true (c.shrink_min_m == 30.0 && c.shrink_max_m == 60.0);
    for (int k = 0; k < KIND_COUNT; k++)
        assert_true (c.kind[k].theta > 0 && c.kind[k].beta > 0);
    /* Heavier construction needs a stronger gust to fail. */
    assert_true (c.kind[KIND_PRIMARY].theta > c.kind[KIND_LATERAL].theta);
    assert_true (c.kind[KIND_LATERAL].theta > c.kind[KIND_SECONDARY].theta);
    assert_true (c.kind[KIND_SECONDARY].theta > c.kind[KIND_SERVICE].theta);
}

static void test_name_tables (void **state)
{
    (void) state;
    const char *pol[] = { "proximity", "random", "criticality", "hybrid" };
    for (int i = 0; i < POLICY_COUNT; i++) {
        assert_string_equal (policy_name (i), pol[i]);
        assert_int_equal (policy_from_name (pol[i]), i);
    }
    assert_null (policy_name (-1));
    assert_null (policy_name (POLICY_COUNT));
    assert_int_equal (policy_from_name ("nearest"), -1);
    assert_int_equal (policy_from_name (NULL), -1);
    assert_string_equal (repair_start_name (REPAIR_AFTER), "after");
    assert_string_equal (repair_start_name (REPAIR_DURING), "during");
    assert_null (repair_start_name (2));
    assert_int_equal (repair_start_from_name ("after"), REPAIR_AFTER);
    assert_int_equal (repair_start_from_name ("during"), REPAIR_DURING);
    assert_int_equal (repair_start_from_name ("always"), -1);
}

static void test_event_alloc (void **state)
{
    (void) state;
    event_t ev;
    memset (&ev, 0, sizeof ev);
    assert_int_equal (event_alloc (&ev, 5, 7, 3), 0);
    assert_int_equal (ev.n_hours, 5);
    assert_int_equal (ev.n_patches, 7);
    assert_int_equal (ev.n_observed, 3);
    for (int i = 0; i < 35; i++)
        assert_true (ev.gust[i] == 0.0f);
    for (int i = 0; i < 3; i++)
        assert_int_equal (ev.observed[i], 0);
    event_free (&ev);
    assert_null (ev.gust);
    assert_null (ev.observed);
    assert_int_equal (ev.n_hours, 0);
    /* An event without an observation keeps observed NULL. */
    assert_int_equal (event_alloc (&ev, 2, 2, 0), 0);
    assert_null (ev.observed);
    event_free (&ev);
    event_free (NULL);
    study_clear (NULL);
}

/* ---- bundled studies -------------------------------------------------- */

static void bundled_path (const char *file, char *buf, size_t len)
{
    const char *src = getenv ("RESIL_SOURCE_DIR");
    snprintf (buf, len, "%s/studies/%s", src ? src : RESIL_SOURCE_DIR, file);
}

static void test_default_study (void **state)
{
    (void) state;
    char path[4096], err[1024] = "";
    bundled_path ("default.json", path, sizeof path);
    study_t s;
    int rc = spec_load_file (path, &s, err, sizeof err);
    if (rc)
        fprintf (stderr, "%s\n", err);
    assert_int_equal (rc, 0);
    assert_string_equal (s.name, "default");
    assert_true (is_hex12_id (s.id, "default"));
    assert_int_equal (s.episodes, 1000);
    assert_string_equal (s.area_source.generator, "synthetic");
    assert_string_equal (s.area_source.preset, "city");
    assert_int_equal (s.n_event_names, 1);
    assert_string_equal (s.event_names[0], "all");
    assert_true (s.ladder_tolerance == 0.05);

    const char *names[] = { "reference", "overhead-services", "crews6-u2-4",
                            "random", "criticality", "hybrid", "coupled", "coupled-uncertain-F" };
    assert_int_equal (s.n_configs, 8);
    for (int i = 0; i < 8; i++)
        assert_string_equal (s.configs[i].name, names[i]);

    config_t want;
    config_defaults (&want);
    assert_true (same_model (&s.configs[0], &want));
    want.services_overhead = true;
    assert_true (same_model (&s.configs[1], &want));
    config_defaults (&want);
    want.crews = 6;
    want.repair_min_h = 2;
    want.repair_max_h = 4;
    assert_true (same_model (&s.configs[2], &want));
    config_defaults (&want);
    want.policy = POLICY_RANDOM;
    assert_true (same_model (&s.configs[3], &want));
    want.policy = POLICY_CRITICALITY;
    assert_true (same_model (&s.configs[4], &want));
    want.policy = POLICY_HYBRID;
    assert_true (same_model (&s.configs[5], &want));
    /* The paper's coupled run: the reference with the sewer layer on. */
    config_defaults (&want);
    want.flood = true;
    assert_true (same_model (&s.configs[6], &want));
    /* And with the fragility factor drawn per episode: lognormal, median 0.8,
     * sigma 0.1 (issue 13's parameter uncertainty). */
    const dist_t *d = &s.configs[7].dist[PARAM_FRAGILITY_FACTOR];
    assert_int_equal (d->kind, DIST_LOGNORMAL);
    assert_true (d->p[0] == 0.8 && d->p[1] == 0.1);
    assert_true (s.configs[7].flood);
    study_clear (&s);
    assert_null (s.configs);
}

static void test_tiny_study (void **state)
{
    (void) state;
    char path[4096], err[1024] = "";
    bundled_path ("tiny.json", path, sizeof path);
    study_t s;
    int rc = spec_load_file (path, &s, err, sizeof err);
    if (rc)
        fprintf (stderr, "%s\n", err);
    assert_int_equal (rc, 0);
    assert_string_equal (s.area_source.preset, "tiny");
    assert_int_equal (s.episodes, 64);
    assert_int_equal (s.unit_episodes, 16);
    assert_int_equal (s.n_event_names, 1);
    assert_string_equal (s.event_names[0], "all");
    assert_int_equal (s.n_configs, 6);
    assert_string_equal (s.configs[0].name, "reference");
    assert_string_equal (s.configs[1].name, "criticality");
    assert_int_equal (s.configs[1].policy, POLICY_CRITICALITY);
    const double ff[] = { 0.7, 0.8, 0.9 };
    for (int i = 0; i < 3; i++) {
        char want[96];
        snprintf (want, sizeof want, "sweep[fragility_factor=%g]", ff[i]);
        assert_string_equal (s.configs[2 + i].name, want);
        assert_true (s.configs[2 + i].fragility_factor == ff[i]);
    }
    config_t want;
    config_defaults (&want);
    want.flood = true;
    assert_string_equal (s.configs[5].name, "coupled");
    assert_true (same_model (&s.configs[5], &want));
    study_clear (&s);
}

/* ---- defaults, merging and sweeps ------------------------------------- */

static void test_defaults_applied (void **state)
{
    (void) state;
    study_t s;
    parse_ok (s_base, &s);
    assert_int_equal (s.unit_episodes, 50);
    assert_true (s.ladder_tolerance == 0.05);
    assert_int_equal (s.seed, 1);
    assert_int_equal (s.area_source.seed, 3);
    config_t want;
    config_defaults (&want);
    assert_int_equal (s.n_configs, 1);
    assert_true (same_model (&s.configs[0], &want));
    study_clear (&s);
}

static void test_defaults_block_and_partial_fragility (void **state)
{
    (void) state;
    study_t s;
    char err[1024];
    int rc = parse_fmt (&s, err, sizeof err, HEAD
        ",\"defaults\":{\"crews\":8,\"fragility\":{\"primary\":{\"theta\":70}},"
        "\"hybrid\":{\"w_d\":0.5}}"
        ",\"configs\":[{\"name\":\"a\",\"fragility\":{\"service\":{\"beta\":0.3}}},"
        "{\"name\":\"b\",\"crews\":4,\"fragility\":{\"primary\":{\"theta\":65}}}]}");
    assert_int_equal (rc, 0);
    config_t d;
    config_defaults (&d);
    const config_t *a = &s.configs[0], *b = &s.configs[1];
    assert_int_equal (a->crews, 8);
    assert_true (a->kind[KIND_PRIMARY].theta == 70);
    assert_true (a->kind[KIND_PRIMARY].beta == d.kind[KIND_PRIMARY].beta);
    assert_true (a->kind[KIND_SERVICE].beta == 0.3);
    assert_true (a->kind[KIND_SERVICE].theta == d.kind[KIND_SERVICE].theta);
    assert_true (a->w_d == 0.5 && a->w_c == 1.0);
    assert_int_equal (b->crews, 4);
    assert_true (b->kind[KIND_PRIMARY].theta == 65);
    assert_true (b->kind[KIND_SERVICE].beta == d.kind[KIND_SERVICE].beta);
    assert_true (b->w_d == 0.5);
    study_clear (&s);
}

static void test_every_field_set (void **state)
{
    (void) state;
    study_t s;
    char err[1024];
    int rc = parse_fmt (&s, err, sizeof err, HEAD
        ",\"unit_episodes\":7,\"ladder_tolerance\":0.1"
        ",\"configs\":[{\"name\":\"all-fields\",\"fragility_factor\":1.1,"
        "\"fragility\":{\"primary\":{\"theta\":61,\"beta\":0.2},\"lateral\":{\"theta\":57,"
        "\"beta\":0.21},\"secondary\":{\"theta\":53,\"beta\":0.23},\"service\":{\"theta\":49,"
        "\"beta\":0.25}},\"k_v\":0,\"l_ref\":50,\"services_overhead\":true,\"crews\":10000,"
        "\"repair_hours\":[1.5,1.5],\"speed_kmh\":30,\"policy\":\"hybrid\","
        "\"hybrid\":{\"w_c\":2,\"w_b\":0,\"w_d\":3,\"backlog_ramp_h\":12},"
        "\"repair_start\":\"during\",\"safety_gust\":20}]}");
    if (rc)
        fprintf (stderr, "%s\n", err);
    assert_int_equal (rc, 0);
    assert_int_equal (s.unit_episodes, 7);
    assert_true (s.ladder_tolerance == 0.1);
    const config_t *c = &s.configs[0];
    assert_string_equal (c->name, "all-fields");
    assert_true (c->fragility_factor == 1.1);
    const double th[] = { 61, 57, 53, 49 }, be[] = { 0.2, 0.21, 0.23, 0.25 };
    for (int k = 0; k < KIND_COUNT; k++)
        assert_true (c->kind[k].theta == th[k] && c->kind[k].beta == be[k]);
    assert_true (c->k_v == 0 && c->l_ref == 50 && c->services_overhead);
    assert_int_equal (c->crews, 10000);
    assert_true (c->repair_min_h == 1.5 && c->repair_max_h == 1.5);
    assert_true (c->speed_kmh == 30);
    assert_int_equal (c->policy, POLICY_HYBRID);
    assert_true (c->w_c == 2 && c->w_b == 0 && c->w_d == 3 && c->backlog_ramp_h == 12);
    assert_int_equal (c->repair_start, REPAIR_DURING);
    assert_true (c->safety_gust == 20);
    study_clear (&s);
}

/* A baseline is kept and makes another study (id); without it the id is
 * what it always was. */
static void test_baseline (void **state)
{
    (void) state;
    study_t a, b;
    char err[1024];
    assert_int_equal (parse_fmt (&a, err, sizeof err, "%s", s_base), 0);
    assert_int_equal (parse_fmt (&b, err, sizeof err, HEAD ",\"baseline\":\"reference\","
                                                          "\"configs\":[{\"name\":\"reference\"}]}"),
                      0);
    assert_string_equal (a.baseline, "");
    assert_string_equal (b.baseline, "reference");
    assert_string_not_equal (a.id, b.id);
    study_clear (&a);
    study_clear (&b);
}

static void test_sweep_expansion (void **state)
{
    (void) state;
    study_t s;
    char err[1024];
    int rc = parse_fmt (&s, err, sizeof err, HEAD ",\"configs\":[{\"name\":\"first\"},"
        "{\"name\":\"s\",\"fragility_factor\":[0.7,0.9],\"crews\":[6,12,18],\"k_v\":0.4},"
        "{\"name\":\"last\"}]}");
    assert_int_equal (rc, 0);
    assert_int_equal (s.n_configs, 8);
    assert_string_equal (s.configs[0].name, "first");
    assert_string_equal (s.configs[7].name, "last");
    /* First field varies slowest, like nested loops in field order. */
    const double ff[] = { 0.7, 0.7, 0.7, 0.9, 0.9, 0.9 };
    const unsigned crews[] = { 6, 12, 18, 6, 12, 18 };
    for (int i = 0; i < 6; i++) {
        char want[96];
        snprintf (want, sizeof want, "s[fragility_factor=%g,crews=%u]", ff[i], crews[i]);
        assert_string_equal (s.configs[1 + i].name, want);
        assert_true (s.configs[1 + i].fragility_factor == ff[i]);
        assert_int_equal (s.configs[1 + i].crews, crews[i]);
        assert_true (s.configs[1 + i].k_v == 0.4); /* unswept fields stay out of names */
    }
    study_clear (&s);

    /* Field order is the order of appearance, not a fixed one. */
    rc = parse_fmt (&s, err, sizeof err, HEAD ",\"configs\":[{\"name\":\"s\","
                    "\"crews\":[6,12],\"fragility_factor\":[0.7,0.9]}]}");
    assert_int_equal (rc, 0);
    assert_int_equal (s.n_configs, 4);
    assert_string_equal (s.configs[0].name, "s[crews=6,fragility_factor=0.7]");
    assert_string_equal (s.configs[1].name, "s[crews=6,fragility_factor=0.9]");
    assert_string_equal (s.configs[2].name, "s[crews=12,fragility_factor=0.7]");
    study_clear (&s);
}

static void test_sweep_kinds (void **state)
{
    (void) state;
    study_t s;
    char err[1024];
    int rc = parse_fmt (&s, err, sizeof err, HEAD ",\"configs\":[{\"name\":\"s\","
        "\"repair_hours\":[[2,3],[2,4]],\"fragility\":{\"primary\":{\"theta\":[60,64]}},"
        "\"policy\":[\"random\"]},"
        "{\"name\":\"t\",\"services_overhead\":[false,true],\"hybrid\":{\"w_c\":[0.5]}}]}");
    if (rc)
        fprintf (stderr, "%s\n", err);
    assert_int_equal (rc, 0);
    assert_int_equal (s.n_configs, 6);
    assert_string_equal (s.configs[0].name,
        "s[repair_hours=2-3,fragility.primary.theta=60,policy=random]");
    assert_string_equal (s.configs[3].name,
        "s[repair_hours=2-4,fragility.primary.theta=64,policy=random]");
    assert_true (s.configs[0].repair_max_h == 3);
    assert_true (s.configs[3].repair_max_h == 4);
    assert_true (s.configs[1].kind[KIND_PRIMARY].theta == 64);
    assert_true (s.configs[3].kind[KIND_PRIMARY].theta == 64);
    assert_int_equal (s.configs[3].policy, POLICY_RANDOM);
    assert_string_equal (s.configs[4].name, "t[services_overhead=false,hybrid.w_c=0.5]");
    assert_string_equal (s.configs[5].name, "t[services_overhead=true,hybrid.w_c=0.5]");
    assert_false (s.configs[4].services_overhead);
    assert_true (s.configs[5].services_overhead);
    assert_true (s.configs[5].w_c == 0.5);
    study_clear (&s);

    /* A sweep in defaults sweeps every configuration, defaults' fields first. */
    rc = parse_fmt (&s, err, sizeof err, HEAD ",\"defaults\":{\"fragility_factor\":[0.7,0.9]},"
                    "\"configs\":[{\"name\":\"c\",\"crews\":[6,12]},{\"name\":\"d\"}]}");
    assert_int_equal (rc, 0);
    assert_int_equal (s.n_configs, 6);
    assert_string_equal (s.configs[0].name, "c[fragility_factor=0.7,crews=6]");
    assert_string_equal (s.configs[3].name, "c[fragility_factor=0.9,crews=12]");
    assert_string_equal (s.configs[4].name, "d[fragility_factor=0.7]");
    assert_string_equal (s.configs[5].name, "d[fragility_factor=0.9]");
    study_clear (&s);

    /* A configuration's plain value replaces a defaults sweep. */
    rc = parse_fmt (&s, err, sizeof err, HEAD ",\"defaults\":{\"fragility_factor\":[0.7,0.9]},"
                    "\"configs\":[{\"name\":\"c\",\"fragility_factor\":1}]}");
    assert_int_equal (rc, 0);
    assert_int_equal (s.n_configs, 1);
    assert_string_equal (s.configs[0].name, "c");
    assert_true (s.configs[0].fragility_factor == 1);
    study_clear (&s);
}

/* Builds a spec whose single configuration sweeps fragility_factor over
 * n_ff values and crews over n_crews values. */
static char *grid_spec (int n_ff, int n_crews)
{
    size_t cap = 64 + (size_t) (n_ff + n_crews) * 16 + sizeof HEAD;
    char *t = malloc (cap);
    size_t len = (size_t) snprintf (t, cap, HEAD ",\"configs\":[{\"name\":\"g\","
                                    "\"fragility_factor\":[");
    for (int i = 0; i < n_ff; i++)
        len += (size_t) snprintf (t + len, cap - len, "%s%d", i ? "," : "", i + 1);
    len += (size_t) snprintf (t + len, cap - len, "],\"crews\":[");
    for (int i = 0; i < n_crews; i++)
        len += (size_t) snprintf (t + len, cap - len, "%s%d", i ? "," : "", i + 1);
    snprintf (t + len, cap - len, "]}]}");
    return t;
}

static void test_config_limit (void **state)
{
    (void) state;
    char *t = grid_spec (100, 100);
    study_t s;
    parse_ok (t, &s);
    assert_int_equal (s.n_configs, SPEC_MAX_CONFIGS);
    assert_string_equal (s.configs[SPEC_MAX_CONFIGS - 1].name,
                         "g[fragility_factor=100,crews=100]");
    study_clear (&s);
    free (t);

    t = grid_spec (101, 100);
    expect_error_text (t, "configs: the sweeps expand to more than 10000 configurations");
    free (t);
    /* The limit counts across configurations too. */
    expect_config_error ("{\"name\":\"a\",\"crews\":[1,2,3,4,5,6,7,8,9,10],"
                         "\"k_v\":[0,1,2,3,4,5,6,7,8,9],\"l_ref\":[1,2,3,4,5,6,7,8,9,10],"
                         "\"speed_kmh\":[1,2,3,4,5,6,7,8,9,10]},{\"name\":\"b\"}",
                         "configs: the sweeps expand to more than 10000 configurations");
}

/* ---- the study id ----------------------------------------------------- */

static void test_id (void **state)
{
    (void) state;
    study_t a, b;
    char err[1024];
    parse_ok (s_base, &a);
    assert_true (is_hex12_id (a.id, "t"));

    /* Same text, same id; the id is the documented hash of the canonical JSON. */
    parse_ok (s_base, &b);
    assert_string_equal (a.id, b.id);
    study_clear (&b);
    char *canon = spec_canonical_json (&a, err, sizeof err);
    assert_non_null (canon);
    unsigned char md[EVP_MAX_MD_SIZE];
    unsigned int md_len = 0;
    assert_int_equal (EVP_Digest (canon, strlen (canon), md, &md_len, EVP_sha256 (), NULL), 1);
    char want[64];
    snprintf (want, sizeof want, "t-%02x%02x%02x%02x%02x%02x", md[0], md[1], md[2], md[3],
              md[4], md[5]);
    assert_string_equal (a.id, want);

    /* The canonical JSON is a spec of the same study. */
    parse_ok (canon, &b);
    assert_string_equal (a.id, b.id);
    study_clear (&b);
    free (canon);

    /* Key order, whitespace and spelled-out defaults do not change it. */
    assert_int_equal (spec_parse_string (
        "{ \"configs\": [ {\"crews\": 12, \"name\": \"reference\", \"policy\": \"proximity\"} ],\n"
        "  \"events\": [\"all\"], \"episodes\": 10, \"seed\": 1, \"unit_episodes\": 50,\n"
        "  \"area\": {\"seed\": 3, \"preset\": \"tiny\", \"generator\": \"synthetic\"},\n"
        "  \"name\": \"t\", \"ladder_tolerance\": 0.05 }", &b, err, sizeof err), 0);
    assert_string_equal (a.id, b.id);
    study_clear (&b);

    /* A value given in defaults or in the configuration is the same study. */
    assert_int_equal (parse_fmt (&b, err, sizeof err, HEAD ",\"defaults\":{\"crews\":7},"
                                 "\"configs\":[{\"name\":\"reference\"}]}"), 0);
    study_t c;
    assert_int_equal (parse_fmt (&c, err, sizeof err, HEAD
                                 ",\"configs\":[{\"name\":\"reference\",\"crews\":7}]}"), 0);
    assert_string_equal (b.id, c.id);
    assert_string_not_equal (a.id, b.id);
    study_clear (&b);
    study_clear (&c);

    /* Anything that changes what would be simulated changes it. */
    const char *changed[] = {
        HEAD ",\"configs\":[{\"name\":\"reference\",\"crews\":13}]}",
        HEAD ",\"configs\":[{\"name\":\"reference\",\"fragility\":{\"service\":{\"beta\":0.29}}}]}",
        HEAD ",\"configs\":[{\"name\":\"other\"}]}",
        "{\"name\":\"t\",\"seed\":1,\"episodes\":11," AREA_TINY
        ",\"events\":[\"all\"],\"configs\":[{\"name\":\"reference\"}]}",
        "{\"name\":\"t\",\"seed\":2,\"episodes\":10," AREA_TINY
        ",\"events\":[\"all\"],\"configs\":[{\"name\":\"reference\"}]}",
        "{\"name\":\"t\",\"seed\":1,\"episodes\":10," AREA_TINY
        ",\"events\":[\"e1\"],\"configs\":[{\"name\":\"reference\"}]}",
    };
    for (size_t i = 0; i < sizeof changed / sizeof changed[0]; i++) {
        parse_ok (changed[i], &b);
        assert_string_not_equal (a.id, b.id);
        study_clear (&b);
    }
    study_clear (&a);
}

static void test_id_of_expanded_sweep (void **state)
{
    (void) state;
    study_t a, b;
    char err[1024];
    assert_int_equal (parse_fmt (&a, err, sizeof err, HEAD ",\"configs\":[{\"name\":\"s\","
                                 "\"fragility_factor\":[0.7,0.9]}]}"), 0);
    char *canon = spec_canonical_json (&a, err, sizeof err);
    assert_non_null (canon);
    parse_ok (canon, &b);
    assert_int_equal (b.n_configs, 2);
    assert_string_equal (b.configs[0].name, "s[fragility_factor=0.7]");
    assert_string_equal (a.id, b.id);
    free (canon);
    study_clear (&a);
    study_clear (&b);

    /* Expanded names longer than a plain name's 64 characters read back too. */
    assert_int_equal (parse_fmt (&a, err, sizeof err, HEAD ",\"configs\":[{\"name\":"
        "\"a-fairly-long-configuration-name\",\"fragility\":{\"secondary\":"
        "{\"theta\":[50.5,52]}},\"crews\":[6]}]}"), 0);
    assert_true (strlen (a.configs[0].name) > 64);
    canon = spec_canonical_json (&a, err, sizeof err);
    assert_non_null (canon);
    parse_ok (canon, &b);
    assert_string_equal (a.id, b.id);
    assert_string_equal (a.configs[1].name, b.configs[1].name);
    free (canon);
    study_clear (&a);
    study_clear (&b);
}

/* ---- validation errors ------------------------------------------------ */

static void test_errors_root (void **state)
{
    (void) state;
    expect_error_text ("[1,2]", "study spec: must be a JSON object, got [1,2]");
    expect_root_error ("episode", "5", "episode: unknown field (did you mean \"episodes\"?)");
    expect_root_error ("colour", "5", "colour: unknown field");
    expect_root_error ("name", NULL, "name: missing");
    expect_root_error ("name", "\"a b\"",
        "name: must be a name of 1-64 characters from A-Za-z0-9_.-, got \"a b\"");
    expect_root_error ("name", "\"\"",
        "name: must be a name of 1-64 characters from A-Za-z0-9_.-, got \"\"");
    expect_root_error ("name",
        "\"x1234567890123456789012345678901234567890123456789012345678901234\"",
        "name: must be a name of 1-64 characters from A-Za-z0-9_.-, got "
        "\"x1234567890123456789012345678901234567890123456789012345678...");
    expect_root_error ("name", "7",
        "name: must be a name of 1-64 characters from A-Za-z0-9_.-, got 7");
    expect_root_error ("seed", NULL, "seed: missing");
    expect_root_error ("seed", "-1", "seed: must be an integer >= 0, got -1");
    expect_root_error ("seed", "1.5", "seed: must be an integer >= 0, got 1.5");
    expect_root_error ("seed", "\"1\"", "seed: must be an integer >= 0, got \"1\"");
    expect_root_error ("episodes", NULL, "episodes: missing");
    expect_root_error ("episodes", "0", "episodes: must be an integer in 1..1000000, got 0");
    expect_root_error ("episodes", "1000001",
                       "episodes: must be an integer in 1..1000000, got 1000001");
    expect_root_error ("episodes", "10.0",
                       "episodes: must be an integer in 1..1000000, got 10.0");
    expect_root_error ("unit_episodes", "0",
                       "unit_episodes: must be an integer in 1..10000, got 0");
    expect_root_error ("unit_episodes", "10001",
                       "unit_episodes: must be an integer in 1..10000, got 10001");
    expect_root_error ("ladder_tolerance", "0",
        "ladder_tolerance: must be a number strictly between 0 and 1, got 0");
    expect_root_error ("ladder_tolerance", "1",
        "ladder_tolerance: must be a number strictly between 0 and 1, got 1");
    expect_root_error ("ladder_tolerance", "null",
        "ladder_tolerance: must be a number strictly between 0 and 1, got null");
    expect_root_error ("defaults", "[]", "defaults: must be an object, got []");
    expect_root_error ("baseline", "\"nope\"",
                       "baseline: 'nope' is not one of the study's configurations");
    expect_root_error ("baseline", "3", "baseline: must be the name of a configuration, got 3");
    expect_root_error ("stopping", "[]", "stopping: must be an object, got []");
    expect_root_error ("stopping", "{\"min\": 4}", "stopping.rel_half_width: missing");
    expect_root_error ("stopping", "{\"rel_half_width\": 0, \"min\": 4}",
                       "stopping.rel_half_width: must be a number strictly between 0 and 1, got 0");
    expect_root_error ("stopping", "{\"rel_half_width\": 0.1}", "stopping.min: missing");
    expect_root_error ("stopping", "{\"rel_half_width\": 0.1, \"min\": 1}",
                       "stopping.min: must be an integer >= 2, got 1");
    expect_root_error ("stopping", "{\"rel_half_width\": 0.1, \"min\": 4, \"metrics\": [\"area\"]}",
                       "stopping.metrics[0]: must be peak, duration or auc, got \"area\"");
    expect_root_error ("stopping", "{\"rel_half_width\": 0.1, \"min\": 4, \"metrics\": []}",
                       "stopping.metrics: must be a non-empty list of peak, duration, auc, got []");
    expect_root_error ("stopping", "{\"rel_half_width\": 0.1, \"min\": 4, \"max\": 7}",
                       "stopping.max: must equal episodes (10), the most a cell runs, got 7");
    expect_root_error ("stopping", "{\"rel_half_width\": 0.1, \"min\": 32}",
                       "stopping.min: 32 is more than the 10 episodes of a cell");
    expect_root_error ("stopping", "{\"rel_half_width\": 0.1, \"min\": 5}",
                       "stopping.min: 5 must be a multiple of unit_episodes (50), so that every "
                       "rung ends on a unit");
    expect_root_error ("stopping", "{\"rel_half_width\": 0.1, \"min\": 20, \"mx\": 1}",
                       "stopping.mx: unknown field (did you mean \"max\"?)");
    expect_root_error ("baseline", "\"\"",
                       "baseline: must be the name of a configuration, got \"\"");
}

static void test_errors_area (void **state)
{
    (void) state;
    expect_root_error ("area", NULL, "area: missing");
    expect_root_error ("area", "\"city\"", "area: must be an object, got \"city\"");
    expect_root_error ("area", "{\"generator\":\"synthetic\",\"preset\":\"tiny\",\"sead\":1}",
                       "area.sead: unknown field (did you mean \"seed\"?)");
    expect_root_error ("area", "{\"preset\":\"tiny\",\"seed\":1}", "area.generator: missing");
    expect_root_error ("area", "{\"generator\":\"osm\",\"preset\":\"tiny\",\"seed\":1}",
        "area.generator: must be \"synthetic\" or \"database\", got \"osm\"");
    expect_root_error ("area", "{\"generator\":\"synthetic\",\"seed\":1}",
                       "area.preset: missing");
    expect_root_error ("area", "{\"generator\":\"synthetic\",\"preset\":\"town\",\"seed\":1}",
                       "area.preset: must be one of tiny, city, got \"town\"");
    expect_root_error ("area", "{\"generator\":\"synthetic\",\"preset\":\"tiny\"}",
                       "area.seed: missing");
    expect_root_error ("area", "{\"generator\":\"synthetic\",\"preset\":\"tiny\",\"seed\":-2}",
                       "area.seed: must be an integer >= 0, got -2");
}

/* An imported area is named; preset and seed belong to the generator and
 * are refused there; the name keeps to the importer's character set. */
static void test_database_area (void **state)
{
    (void) state;
    study_t a, b, c;
    char err[1024];
    const char *tail = ",\"events\":[\"storm-1\"],\"configs\":[{\"name\":\"reference\"}]}";
    assert_int_equal (parse_fmt (&a, err, sizeof err,
                                 "{\"name\":\"t\",\"seed\":1,\"episodes\":10,\"area\":"
                                 "{\"generator\":\"database\",\"name\":\"j1\"}%s", tail), 0);
    assert_string_equal (a.area_source.generator, "database");
    assert_string_equal (a.area_source.name, "j1");
    assert_string_equal (a.area_source.preset, "");
    assert_true (is_hex12_id (a.id, "t"));

    /* The canonical JSON names the area and parses to the same study. */
    char *canon = spec_canonical_json (&a, err, sizeof err);
    assert_non_null (canon);
    assert_non_null (strstr (canon, "\"area\":{\"generator\":\"database\",\"name\":\"j1\"}"));
    parse_ok (canon, &b);
    assert_string_equal (a.id, b.id);
    free (canon);

    /* Another area is another study. */
    assert_int_equal (parse_fmt (&c, err, sizeof err,
                                 "{\"name\":\"t\",\"seed\":1,\"episodes\":10,\"area\":"
                                 "{\"generator\":\"database\",\"name\":\"ieee13\"}%s",
                                 tail), 0);
    assert_string_not_equal (a.id, c.id);
    study_clear (&a);
    study_clear (&b);
    study_clear (&c);

    expect_root_error ("area", "{\"generator\":\"database\"}",
        "area.name: missing (the name of an imported area)");
    expect_root_error ("area", "{\"generator\":\"database\",\"name\":\"j 1\"}",
        "area.name: must be an area name of 1-63 characters from A-Za-z0-9_.-, got \"j 1\"");
    expect_root_error ("area", "{\"generator\":\"database\",\"name\":7}",
        "area.name: must be an area name of 1-63 characters from A-Za-z0-9_.-, got 7");
    expect_root_error ("area", "{\"generator\":\"database\",\"name\":\"j1\",\"seed\":3}",
        "area.seed: not allowed with generator \"database\" (the area is the one stored "
        "under area.name)");
    expect_root_error ("area", "{\"generator\":\"database\",\"name\":\"j1\",\"preset\":\"tiny\"}",
        "area.preset: not allowed with generator \"database\" (the area is the one stored "
        "under area.name)");
    expect_root_error ("area", "{\"generator\":\"database\",\"name\":\"j1\",\"nmae\":1}",
        "area.nmae: unknown field (did you mean \"name\"?)");
    expect_root_error ("area", "{\"generator\":\"synthetic\",\"preset\":\"tiny\",\"seed\":1,"
                       "\"name\":\"j1\"}", "area.name: unknown field");
}

static void test_errors_events (void **state)
{
    (void) state;
    expect_root_error ("events", NULL, "events: missing");
    expect_root_error ("events", "[]",
        "events: must be a non-empty list of event names (or [\"all\"]), got []");
    expect_root_error ("events", "\"all\"",
        "events: must be a non-empty list of event names (or [\"all\"]), got \"all\"");
    expect_root_error ("events", "[\"front\",\"a b\"]",
        "events[1]: must be an event name of 1-63 characters from A-Za-z0-9_.-, got \"a b\"");
    expect_root_error ("events", "[3]",
        "events[0]: must be an event name of 1-63 characters from A-Za-z0-9_.-, got 3");
    expect_root_error ("events", "[\"2023-03-03-front\",\"all\"]",
                       "events[1]: \"all\" must be the only entry when given");
    expect_root_error ("events", "[\"a\",\"b\",\"a\"]",
                       "events[2]: duplicate event name \"a\" (also events[0])");
    /* A study too large to plan is refused before anything is stored, by
     * episodes (2 events x 600 configurations x 10^6) and by work units
     * (2 x 100 x 10^6 at one episode a unit). */
    char *big = malloc (64 * 1024);
    assert_non_null (big);
    const int n_cfg[] = {600, 100};
    const char *unit[] = {"", ",\"unit_episodes\":1"};
    const char *want[] = {
        "the study has 1200000000 episodes (2 events x 600 configurations x 1000000 episodes); "
        "at most 1000000000",
        "the study has 200000000 work units (unit_episodes 1); at most 100000000: raise "
        "unit_episodes"};
    for (int t = 0; t < 2; t++) {
        int n = snprintf (big, 64 * 1024, "{\"name\":\"t\",\"seed\":1,\"episodes\":1000000%s,"
                          AREA_TINY ",\"events\":[\"e1\",\"e2\"],\"configs\":[{\"name\":\"r\","
                          "\"fragility_factor\":[", unit[t]);
        for (int i = 0; i < n_cfg[t]; i++)
            n += snprintf (big + n, (size_t) (64 * 1024 - n), "%s%g", i ? "," : "", 0.01 * (i + 1));
        snprintf (big + n, (size_t) (64 * 1024 - n), "]}]}");
        expect_error_text (big, want[t]);
    }
    free (big);
    /* Well-formed names pass; the catalogue check belongs to compile.c. */
    study_t s;
    char err[1024];
    assert_int_equal (parse_fmt (&s, err, sizeof err,
        "{\"name\":\"t\",\"seed\":1,\"episodes\":10," AREA_TINY
        ",\"events\":[\"2023-03-03-front\",\"no.such_event\"],\"configs\":[{\"name\":\"r\"}]}"),
        0);
    assert_int_equal (s.n_event_names, 2);
    assert_string_equal (s.event_names[1], "no.such_event");
    study_clear (&s);
}

static void test_errors_configs_list (void **state)
{
    (void) state;
    expect_root_error ("configs", NULL, "configs: missing");
    expect_root_error ("configs", "[]",
                       "configs: must be a non-empty list of configurations, got []");
    expect_root_error ("configs", "{\"name\":\"a\"}",
        "configs: must be a non-empty list of configurations, got {\"name\":\"a\"}");
    expect_config_error ("{\"name\":\"a\"},7", "configs[1]: must be an object, got 7");
    expect_config_error ("{\"crews\":3}", "configs[0].name: missing");
    expect_config_error ("{\"name\":\"a b\"}",
        "configs[0].name: must be a name of 1-95 characters from A-Za-z0-9_.-[]=,+, "
        "got \"a b\"");
    expect_config_error ("{\"name\":\"a\"},{\"name\":\"b\"},{\"name\":\"a\"}",
        "configs[2].name: duplicate configuration name \"a\" (also made by configs[0])");
    /* Duplicates made by a sweep, within one configuration and across two. */
    expect_config_error ("{\"name\":\"a\",\"crews\":[6,6]}",
        "configs[0]: duplicate configuration name \"a[crews=6]\" (also made by configs[0])");
    expect_config_error ("{\"name\":\"a[crews=6]\"},{\"name\":\"a\",\"crews\":[6]}",
        "configs[1]: duplicate configuration name \"a[crews=6]\" (also made by configs[0])");
    expect_config_error (
        "{\"name\":\"n123456789012345678901234567890123456789012345678901234567890123\","
        "\"fragility\":{\"secondary\":{\"theta\":[50.5]}}}",
        "configs[0]: expanded configuration name "
        "\"n123456789012345678901234567890123456789012345678901234567890123"
        "[fragility.secondary.theta=50.5]\" is longer than 95 characters");
}

static void test_errors_config_fields (void **state)
{
    (void) state;
    expect_config_error ("{\"name\":\"a\"},{\"name\":\"b\"},{\"name\":\"c\",\"crews\":-3}",
                         "configs[2].crews: must be a positive integer, got -3");
    expect_config_error ("{\"name\":\"a\",\"crews\":0}",
                         "configs[0].crews: must be a positive integer, got 0");
    expect_config_error ("{\"name\":\"a\",\"crews\":6.0}",
                         "configs[0].crews: must be a positive integer, got 6.0");
    expect_config_error ("{\"name\":\"a\",\"crews\":10001}",
                         "configs[0].crews: must be at most 10000, got 10001");
    expect_config_error ("{\"name\":\"a\",\"crew\":6}",
                         "configs[0].crew: unknown field (did you mean \"crews\"?)");
    expect_config_error ("{\"name\":\"a\",\"weather\":6}", "configs[0].weather: unknown field");
    expect_config_error ("{\"name\":\"a\",\"policy\":\"nearest\"}",
        "configs[0].policy: must be one of proximity, random, criticality, hybrid, "
        "got \"nearest\"");
    expect_config_error ("{\"name\":\"a\",\"repair_start\":\"always\"}",
        "configs[0].repair_start: must be one of after, during, got \"always\"");
    expect_config_error ("{\"name\":\"a\",\"services_overhead\":1}",
                         "configs[0].services_overhead: must be true or false, got 1");
    expect_config_error ("{\"name\":\"a\",\"fragility_factor\":0}",
                         "configs[0].fragility_factor: must be a positive number, got 0");
    expect_config_error ("{\"name\":\"a\",\"fragility_factor\":\"high\"}",
                         "configs[0].fragility_factor: must be a positive number, got \"high\"");
    expect_config_error ("{\"name\":\"a\",\"k_v\":-0.1}",
                         "configs[0].k_v: must be a number >= 0, got -0.1");
    expect_config_error ("{\"name\":\"a\",\"l_ref\":-100}",
                         "configs[0].l_ref: must be a positive number, got -100");
    expect_config_error ("{\"name\":\"a\",\"speed_kmh\":0.0}",
                         "configs[0].speed_kmh: must be a positive number, got 0.0");
    /* Positive but beyond what the model can run (issue 10): refused with
     * the bounds, in a single value, a sweep element and a pair. */
    expect_config_error ("{\"name\":\"a\",\"speed_kmh\":1e-300}",
                         "configs[0].speed_kmh: value 1e-300 is outside 0.01..10000, what the "
                         "model can run");
    expect_config_error ("{\"name\":\"a\",\"flood\":{\"enabled\":true,\"r_max_m\":1e300}}",
                         "configs[0].flood.r_max_m: value 1e+300 is outside 0.001..100000, what "
                         "the model can run");
    expect_config_error ("{\"name\":\"a\",\"fragility_factor\":[1,2,5000]}",
                         "configs[0].fragility_factor[2]: value 5000 is outside 0.001..1000, "
                         "what the model can run");
    expect_config_error ("{\"name\":\"a\",\"repair_hours\":[1,1e9]}",
                         "configs[0].repair_hours: max 1e+09 is outside 0.001..10000, what the "
                         "model can run");
    expect_config_error ("{\"name\":\"a\",\"safety_gust\":null}",
                         "configs[0].safety_gust: must be a positive number, got null");
}

static void test_errors_repair_hours (void **state)
{
    (void) state;
    expect_config_error ("{\"name\":\"a\"},{\"name\":\"b\",\"repair_hours\":[4,2]}",
                         "configs[1].repair_hours: min 4 must not exceed max 2");
    expect_config_error ("{\"name\":\"a\",\"repair_hours\":[0,2]}",
                         "configs[0].repair_hours: min must be a positive number, got 0");
    expect_config_error ("{\"name\":\"a\",\"repair_hours\":[2]}",
        "configs[0].repair_hours: must be a [min, max] pair of numbers, got [2]");
    expect_config_error ("{\"name\":\"a\",\"repair_hours\":[2,\"3\"]}",
        "configs[0].repair_hours: must be a [min, max] pair of numbers, got [2,\"3\"]");
    expect_config_error ("{\"name\":\"a\",\"repair_hours\":3}",
        "configs[0].repair_hours: must be a [min, max] pair of numbers, got 3");
    expect_config_error ("{\"name\":\"a\",\"repair_hours\":[]}",
        "configs[0].repair_hours: must be a [min, max] pair or a non-empty list of pairs, "
        "got []");
    expect_config_error ("{\"name\":\"a\",\"repair_hours\":[[2,3],[5,4]]}",
                         "configs[0].repair_hours[1]: min 5 must not exceed max 4");
    expect_config_error ("{\"name\":\"a\",\"repair_hours\":[[2,3],5]}",
        "configs[0].repair_hours[1]: must be a [min, max] pair of numbers, got 5");
}

static void test_errors_nested (void **state)
{
    (void) state;
    expect_config_error ("{\"name\":\"a\",\"fragility\":\"x\"}",
                         "configs[0].fragility: must be an object, got \"x\"");
    expect_config_error ("{\"name\":\"a\",\"fragility\":{\"primery\":{\"theta\":60}}}",
                         "configs[0].fragility.primery: unknown field (did you mean \"primary\"?)");
    expect_config_error ("{\"name\":\"a\",\"fragility\":{\"primary\":5}}",
                         "configs[0].fragility.primary: must be an object, got 5");
    expect_config_error ("{\"name\":\"a\",\"fragility\":{\"lateral\":{\"tehta\":60}}}",
        "configs[0].fragility.lateral.tehta: unknown field (did you mean \"theta\"?)");
    expect_config_error ("{\"name\":\"a\",\"fragility\":{\"service\":{\"theta\":-1}}}",
        "configs[0].fragility.service.theta: must be a positive number, got -1");
    expect_config_error ("{\"name\":\"a\",\"fragility\":{\"secondary\":{\"beta\":0}}}",
        "configs[0].fragility.secondary.beta: must be a positive number, got 0");
    expect_config_error ("{\"name\":\"a\",\"hybrid\":[1,1,1]}",
                         "configs[0].hybrid: must be an object, got [1,1,1]");
    expect_config_error ("{\"name\":\"a\",\"hybrid\":{\"w_c\":-1}}",
                         "configs[0].hybrid.w_c: must be a number >= 0, got -1");
    expect_config_error ("{\"name\":\"a\",\"hybrid\":{\"backlog_ramp_h\":0}}",
                         "configs[0].hybrid.backlog_ramp_h: must be a positive number, got 0");
    expect_config_error ("{\"name\":\"a\",\"hybrid\":{\"w_e\":1}}",
                         "configs[0].hybrid.w_e: unknown field (did you mean \"w_c\"?)");
}


/* ---- flood settings ----------------------------------------------------- */

static void test_flood_fields (void **state)
{
    (void) state;
    study_t s;
    char err[1024];
    assert_int_equal (parse_fmt (&s, err, sizeof err, HEAD ",\"configs\":[{\"name\":\"f\","
        "\"flood\":{\"enabled\":true,\"delay_h\":2.5,\"front_min_m\":150,\"front_extra_m\":20,"
        "\"grow_m\":[10,40],\"r_max_m\":300,\"shrink_m\":[5,15]}},"
        "{\"name\":\"g\",\"flood\":{\"enabled\":true}}]}"), 0);
    assert_int_equal (s.n_configs, 2);
    config_t want;
    config_defaults (&want);
    want.flood = true;
    want.flood_delay_h = 2.5;
    want.front_min_m = 150;
    want.front_extra_m = 20;
    want.grow_min_m = 10;
    want.grow_max_m = 40;
    want.r_max_m = 300;
    want.shrink_min_m = 5;
    want.shrink_max_m = 15;
    assert_true (same_model (&s.configs[0], &want));
    /* Only "enabled" given: every other flood field keeps its default,
     * and nothing else in the configuration moves. */
    config_defaults (&want);
    want.flood = true;
    assert_true (same_model (&s.configs[1], &want));
    /* The repair-time pair is unaffected by the flood pairs sharing its code. */
    assert_true (s.configs[0].repair_min_h == 2.0 && s.configs[0].repair_max_h == 3.0);
    study_clear (&s);

    /* Flood fields sweep like any other, pairs as lists of pairs, and
     * merge from defaults field by field. */
    assert_int_equal (parse_fmt (&s, err, sizeof err, HEAD
        ",\"defaults\":{\"flood\":{\"enabled\":true,\"r_max_m\":200}},"
        "\"configs\":[{\"name\":\"s\",\"flood\":{\"delay_h\":[1,3],"
        "\"grow_m\":[[30,60],[50,80]]}}]}"), 0);
    assert_int_equal (s.n_configs, 4);
    const char *names[] = {
        "s[flood.delay_h=1,flood.grow_m=30-60]", "s[flood.delay_h=1,flood.grow_m=50-80]",
        "s[flood.delay_h=3,flood.grow_m=30-60]", "s[flood.delay_h=3,flood.grow_m=50-80]",
    };
    for (int i = 0; i < 4; i++) {
        assert_string_equal (s.configs[i].name, names[i]);
        assert_true (s.configs[i].flood);
        assert_true (s.configs[i].r_max_m == 200);
        assert_true (s.configs[i].flood_delay_h == (i < 2 ? 1.0 : 3.0));
        assert_true (s.configs[i].grow_min_m == (i % 2 ? 50.0 : 30.0));
        assert_true (s.configs[i].grow_max_m == (i % 2 ? 80.0 : 60.0));
        assert_true (s.configs[i].shrink_min_m == 30.0 && s.configs[i].shrink_max_m == 60.0);
    }
    study_clear (&s);

    assert_int_equal (parse_fmt (&s, err, sizeof err, HEAD ",\"configs\":[{\"name\":\"e\","
                                 "\"flood\":{\"enabled\":[false,true]}}]}"), 0);
    assert_int_equal (s.n_configs, 2);
    assert_string_equal (s.configs[0].name, "e[flood.enabled=false]");
    assert_string_equal (s.configs[1].name, "e[flood.enabled=true]");
    assert_false (s.configs[0].flood);
    assert_true (s.configs[1].flood);
    study_clear (&s);
}

static void test_flood_id (void **state)
{
    (void) state;
    study_t a, b;
    char err[1024];
    parse_ok (s_base, &a);
    /* Spelled-out flood defaults are the same study as none at all. */
    assert_int_equal (parse_fmt (&b, err, sizeof err, HEAD ",\"configs\":[{\"name\":\"reference\","
        "\"flood\":{\"enabled\":false,\"delay_h\":1,\"front_min_m\":100,\"front_extra_m\":0,"
        "\"grow_m\":[30,60],\"r_max_m\":250,\"shrink_m\":[30,60]}}]}"), 0);
    assert_string_equal (a.id, b.id);
    study_clear (&b);
    /* The canonical form carries the flood settings, and parses back to
     * the same study. */
    char *canon = spec_canonical_json (&a, err, sizeof err);
    assert_non_null (canon);
    assert_non_null (strstr (canon, "\"flood\":{\"delay_h\":1.0,\"enabled\":false,"));
    parse_ok (canon, &b);
    assert_string_equal (a.id, b.id);
    assert_true (same_model (&a.configs[0], &b.configs[0]));
    study_clear (&b);
    free (canon);
    /* Every flood field changes the id. */
    const char *changed[] = {
        "{\"enabled\":true}", "{\"delay_h\":2}", "{\"front_min_m\":120}",
        "{\"front_extra_m\":10}", "{\"grow_m\":[30,61]}", "{\"r_max_m\":200}",
        "{\"shrink_m\":[29,60]}",
    };
    for (size_t i = 0; i < sizeof changed / sizeof changed[0]; i++) {
        assert_int_equal (parse_fmt (&b, err, sizeof err, HEAD
                                     ",\"configs\":[{\"name\":\"reference\",\"flood\":%s}]}",
                                     changed[i]), 0);
        assert_string_not_equal (a.id, b.id);
        study_clear (&b);
    }
    study_clear (&a);
}

static void test_errors_flood (void **state)
{
    (void) state;
    expect_config_error ("{\"name\":\"a\",\"flood\":true}",
                         "configs[0].flood: must be an object, got true");
    expect_config_error ("{\"name\":\"a\",\"flood\":{\"enable\":true}}",
                         "configs[0].flood.enable: unknown field (did you mean \"enabled\"?)");
    expect_config_error ("{\"name\":\"a\",\"flood\":{\"depth\":1}}",
                         "configs[0].flood.depth: unknown field");
    expect_config_error ("{\"name\":\"a\",\"flood\":{\"enabled\":1}}",
                         "configs[0].flood.enabled: must be true or false, got 1");
    expect_config_error ("{\"name\":\"a\",\"flood\":{\"delay_h\":0}}",
                         "configs[0].flood.delay_h: must be a positive number, got 0");
    expect_config_error ("{\"name\":\"a\",\"flood\":{\"front_min_m\":-5}}",
                         "configs[0].flood.front_min_m: must be a positive number, got -5");
    expect_config_error ("{\"name\":\"a\",\"flood\":{\"front_extra_m\":-0.5}}",
                         "configs[0].flood.front_extra_m: must be a number >= 0, got -0.5");
    expect_config_error ("{\"name\":\"a\",\"flood\":{\"r_max_m\":\"big\"}}",
                         "configs[0].flood.r_max_m: must be a positive number, got \"big\"");
    expect_config_error ("{\"name\":\"a\",\"flood\":{\"grow_m\":[60,30]}}",
                         "configs[0].flood.grow_m: min 60 must not exceed max 30");
    expect_config_error ("{\"name\":\"a\",\"flood\":{\"grow_m\":[0,30]}}",
                         "configs[0].flood.grow_m: min must be a positive number, got 0");
    expect_config_error ("{\"name\":\"a\",\"flood\":{\"grow_m\":40}}",
        "configs[0].flood.grow_m: must be a [min, max] pair of numbers, got 40");
    expect_config_error ("{\"name\":\"a\",\"flood\":{\"shrink_m\":[-1,30]}}",
                         "configs[0].flood.shrink_m: min must be a positive number, got -1");
    expect_config_error ("{\"name\":\"a\",\"flood\":{\"shrink_m\":[40,30]}}",
                         "configs[0].flood.shrink_m: min 40 must not exceed max 30");
    expect_config_error ("{\"name\":\"a\",\"flood\":{\"shrink_m\":[]}}",
        "configs[0].flood.shrink_m: must be a [min, max] pair or a non-empty list of pairs, "
        "got []");
    expect_config_error ("{\"name\":\"a\",\"flood\":{\"shrink_m\":[[30,60],[2]]}}",
        "configs[0].flood.shrink_m[1]: must be a [min, max] pair of numbers, got [2]");
    expect_config_error ("{\"name\":\"a\",\"flood\":{\"delay_h\":[1,-2]}}",
                         "configs[0].flood.delay_h[1]: must be a positive number, got -2");
    expect_config_error ("{\"name\":\"a\",\"flood\":{\"enabled\":[]}}",
                         "configs[0].flood.enabled: a sweep list must not be empty");
    char text[1024];
    snprintf (text, sizeof text, HEAD ",\"defaults\":{\"flood\":{\"r_max_m\":0}},"
              "\"configs\":[{\"name\":\"a\"}]}");
    expect_error_text (text, "defaults.flood.r_max_m: must be a positive number, got 0");
}

static void test_errors_defaults (void **state)
{
    (void) state;
    char text[1024];
    snprintf (text, sizeof text, HEAD ",\"defaults\":{\"crews\":-3},\"configs\":[{\"name\":\"a\"}]}");
    expect_error_text (text, "defaults.crews: must be a positive integer, got -3");
    snprintf (text, sizeof text, HEAD ",\"defaults\":{\"name\":\"x\"},\"configs\":[{\"name\":\"a\"}]}");
    expect_error_text (text, "defaults.name: not allowed in defaults (each configuration is "
                             "named in configs)");
    snprintf (text, sizeof text, HEAD ",\"defaults\":{\"polcy\":\"random\"},"
              "\"configs\":[{\"name\":\"a\"}]}");
    expect_error_text (text, "defaults.polcy: unknown field (did you mean \"policy\"?)");
    snprintf (text, sizeof text, HEAD ",\"defaults\":{\"fragility_factor\":[0.7,-1]},"
              "\"configs\":[{\"name\":\"a\"}]}");
    expect_error_text (text, "defaults.fragility_factor[1]: must be a positive number, got -1");
}

static void test_errors_sweeps (void **state)
{
    (void) state;
    expect_config_error ("{\"name\":\"a\",\"fragility_factor\":[0.7,\"x\"]}",
                         "configs[0].fragility_factor[1]: must be a positive number, got \"x\"");
    expect_config_error ("{\"name\":\"a\",\"crews\":[6,12,-1]}",
                         "configs[0].crews[2]: must be a positive integer, got -1");
    expect_config_error ("{\"name\":\"a\",\"crews\":[]}",
                         "configs[0].crews: a sweep list must not be empty");
    expect_config_error ("{\"name\":\"a\",\"policy\":[\"random\",\"nearest\"]}",
        "configs[0].policy[1]: must be one of proximity, random, criticality, hybrid, "
        "got \"nearest\"");
    expect_config_error ("{\"name\":\"a\",\"services_overhead\":[true,[false]]}",
                         "configs[0].services_overhead[1]: must be true or false, got [false]");
    expect_config_error ("{\"name\":\"a\",\"fragility\":{\"primary\":{\"beta\":[0.2,0]}}}",
        "configs[0].fragility.primary.beta[1]: must be a positive number, got 0");
    expect_config_error ("{\"name\":\"a\",\"hybrid\":{\"w_b\":[1,-2]}}",
                         "configs[0].hybrid.w_b[1]: must be a number >= 0, got -2");
}

static void test_errors_syntax (void **state)
{
    (void) state;
    /* jansson reports the 1-based line and the column of the last
     * character it read: the '}' in column 10 of line 2. */
    expect_error_text ("{\"name\": \"t\",\n \"seed\": }",
                       "line 2, column 10: unexpected token near '}'");
    /* A repeated key is refused (JSON_REJECT_DUPLICATES) at its line. */
    expect_error_text ("{\"name\":\"a\",\n\"name\":\"b\"}",
                       "line 2, column 6: duplicate object key near '\"name\"'");
    expect_error_text ("", "line 1, column 0: '[' or '{' expected near end of file");
}

static void test_errors_files (void **state)
{
    (void) state;
    study_t s;
    char err[1024], want[1024];
    const char *missing = "/nonexistent-dir/study.json";
    assert_int_equal (spec_load_file (missing, &s, err, sizeof err), -1);
    snprintf (want, sizeof want, "%s: cannot open: %s", missing, strerror (ENOENT));
    assert_string_equal (err, want);
    assert_null (s.configs);

    char path[] = "/tmp/test_spec_XXXXXX";
    int fd = mkstemp (path);
    assert_true (fd >= 0);
    const char *text = "{\"name\":\"t\",\n\"seed\":1}\n";
    assert_int_equal (write (fd, text, strlen (text)), (ssize_t) strlen (text));
    close (fd);
    assert_int_equal (spec_load_file (path, &s, err, sizeof err), -1);
    snprintf (want, sizeof want, "%s: episodes: missing", path);
    assert_string_equal (err, want);

    FILE *f = fopen (path, "w");
    assert_non_null (f);
    fputs ("{\"name\":\"t\",\n\n  \"seed\": 1,,}", f);
    fclose (f);
    assert_int_equal (spec_load_file (path, &s, err, sizeof err), -1);
    snprintf (want, sizeof want, "%s: line 3, column 13: string or '}' expected near ','", path);
    assert_string_equal (err, want);
    unlink (path);
}

/* ---- parameter uncertainty -------------------------------------------- */

#define LOGN(m, sg) "{\"lognormal\":{\"median\":" #m ",\"sigma\":" #sg "}}"

/* Distributions on fields of every level of nesting: each field keeps its
 * distribution and holds its median; the rest of the configuration is the
 * model defaults. */
static void test_distributions (void **state)
{
    (void) state;
    study_t s;
    char err[1024];
    assert_int_equal (parse_fmt (&s, err, sizeof err, HEAD ",\"configs\":[{\"name\":\"u\","
        "\"fragility_factor\":" LOGN (0.8, 0.1) ","
        "\"speed_kmh\":{\"uniform\":{\"min\":20,\"max\":60}},"
        "\"flood\":{\"delay_h\":{\"triangular\":{\"min\":0.5,\"mode\":1,\"max\":3}}},"
        "\"fragility\":{\"primary\":{\"theta\":{\"uniform\":{\"max\":90,\"min\":60}}}},"
        "\"hybrid\":{\"w_b\":{\"uniform\":{\"min\":0,\"max\":2}}}}]}"), 0);
    assert_int_equal (s.n_configs, 1);
    const config_t *c = &s.configs[0];
    assert_string_equal (c->name, "u");
    assert_int_equal (params_count (c), 5);
    assert_int_equal (c->dist[PARAM_FRAGILITY_FACTOR].kind, DIST_LOGNORMAL);
    assert_true (c->dist[PARAM_FRAGILITY_FACTOR].p[0] == 0.8);
    assert_true (c->dist[PARAM_FRAGILITY_FACTOR].p[1] == 0.1);
    assert_true (c->fragility_factor == 0.8);
    assert_int_equal (c->dist[PARAM_SPEED_KMH].kind, DIST_UNIFORM);
    assert_true (c->speed_kmh == 40.0);
    assert_int_equal (c->dist[PARAM_FLOOD_DELAY_H].kind, DIST_TRIANGULAR);
    assert_true (c->dist[PARAM_FLOOD_DELAY_H].p[1] == 1.0);
    assert_true (fabs (c->flood_delay_h - (3.0 - sqrt (2.5))) < 1e-15);
    assert_true (c->dist[PARAM_THETA_PRIMARY].p[0] == 60 && c->dist[PARAM_THETA_PRIMARY].p[1] == 90);
    assert_true (c->kind[KIND_PRIMARY].theta == 75.0);
    assert_true (c->w_b == 1.0);
    /* Everything else is the reference. */
    config_t want;
    config_defaults (&want);
    config_t got = *c;
    memset (got.dist, 0, sizeof got.dist);
    got.fragility_factor = want.fragility_factor;
    got.speed_kmh = want.speed_kmh;
    got.flood_delay_h = want.flood_delay_h;
    got.kind[KIND_PRIMARY].theta = want.kind[KIND_PRIMARY].theta;
    got.w_b = want.w_b;
    strcpy (got.name, want.name);
    assert_memory_equal (&got, &want, sizeof got);
    study_clear (&s);

    /* From defaults into every configuration; a configuration's number
     * replaces the distribution. */
    assert_int_equal (parse_fmt (&s, err, sizeof err, HEAD ",\"defaults\":{\"k_v\":"
        "{\"uniform\":{\"min\":0,\"max\":1}}},\"configs\":[{\"name\":\"a\"},"
        "{\"name\":\"b\",\"k_v\":0.25}]}"), 0);
    assert_int_equal (s.configs[0].dist[PARAM_K_V].kind, DIST_UNIFORM);
    assert_true (s.configs[0].k_v == 0.5);
    assert_int_equal (s.configs[1].dist[PARAM_K_V].kind, DIST_NONE);
    assert_int_equal (params_count (&s.configs[1]), 0);
    assert_true (s.configs[1].k_v == 0.25);
    study_clear (&s);

    /* A sweep may mix numbers and distributions; each is named by kind
     * and parameters. */
    assert_int_equal (parse_fmt (&s, err, sizeof err, HEAD ",\"configs\":[{\"name\":\"s\","
        "\"fragility_factor\":[0.8," LOGN (0.8, 0.1) ",{\"uniform\":{\"min\":0.7,\"max\":0.9}},"
        "{\"triangular\":{\"min\":0.7,\"mode\":0.8,\"max\":0.9}}]}]}"), 0);
    const char *names[] = {"s[fragility_factor=0.8]", "s[fragility_factor=lognormal-0.8-0.1]",
                           "s[fragility_factor=uniform-0.7-0.9]",
                           "s[fragility_factor=triangular-0.7-0.8-0.9]"};
    assert_int_equal (s.n_configs, 4);
    for (int i = 0; i < 4; i++)
        assert_string_equal (s.configs[i].name, names[i]);
    assert_int_equal (s.configs[0].dist[PARAM_FRAGILITY_FACTOR].kind, DIST_NONE);
    assert_int_equal (s.configs[3].dist[PARAM_FRAGILITY_FACTOR].kind, DIST_TRIANGULAR);
    assert_true (fabs (s.configs[3].fragility_factor - 0.8) < 1e-15);
    study_clear (&s);
}

/* The canonical form holds the distributions, reads back as the same
 * study, and the id follows them; a study without any keeps the id it had
 * before distributions existed. */
static void test_distribution_id (void **state)
{
    (void) state;
    study_t a, b;
    char err[1024];
    const char *spec = HEAD ",\"configs\":[{\"name\":\"u\",\"fragility_factor\":" LOGN (0.8, 0.1)
                       ",\"flood\":{\"r_max_m\":{\"uniform\":{\"min\":200,\"max\":300}}}}]}";
    parse_ok (spec, &a);
    char *canon = spec_canonical_json (&a, err, sizeof err);
    assert_non_null (canon);
    assert_non_null (strstr (canon, "\"fragility_factor\":{\"lognormal\":{\"median\":0.80000000000000004,"
                                    "\"sigma\":0.10000000000000001}}"));
    assert_non_null (strstr (canon, "\"r_max_m\":{\"uniform\":{\"max\":300.0,\"min\":200.0}}"));
    parse_ok (canon, &b);
    assert_string_equal (a.id, b.id);
    assert_memory_equal (a.configs[0].dist, b.configs[0].dist, sizeof a.configs[0].dist);
    assert_true (a.configs[0].fragility_factor == b.configs[0].fragility_factor);
    study_clear (&b);
    free (canon);

    /* The same study spelt otherwise: integers for reals, other key order,
     * the distribution from defaults. */
    parse_ok (HEAD ",\"defaults\":{\"fragility_factor\":{\"lognormal\":{\"sigma\":0.1,"
              "\"median\":0.8}}},\"configs\":[{\"name\":\"u\",\"flood\":{\"r_max_m\":"
              "{\"uniform\":{\"max\":300,\"min\":200.0}}}}]}", &b);
    assert_string_equal (a.id, b.id);
    study_clear (&b);

    /* Different distributions, or a number in its place, are different
     * studies. */
    const char *others[] = {
        HEAD ",\"configs\":[{\"name\":\"u\",\"fragility_factor\":0.8,"
        "\"flood\":{\"r_max_m\":{\"uniform\":{\"min\":200,\"max\":300}}}}]}",
        HEAD ",\"configs\":[{\"name\":\"u\",\"fragility_factor\":" LOGN (0.8, 0.2)
        ",\"flood\":{\"r_max_m\":{\"uniform\":{\"min\":200,\"max\":300}}}}]}",
        HEAD ",\"configs\":[{\"name\":\"u\",\"fragility_factor\":" LOGN (0.8, 0.1)
        ",\"flood\":{\"r_max_m\":{\"uniform\":{\"min\":200,\"max\":301}}}}]}",
        HEAD ",\"configs\":[{\"name\":\"u\",\"fragility_factor\":"
        "{\"uniform\":{\"min\":0.8,\"max\":0.8}},"
        "\"flood\":{\"r_max_m\":{\"uniform\":{\"min\":200,\"max\":300}}}}]}",
        HEAD ",\"configs\":[{\"name\":\"u\",\"fragility_factor\":" LOGN (0.8, 0.1)
        ",\"flood\":{\"r_max_m\":250}}]}",
    };
    for (size_t i = 0; i < sizeof others / sizeof others[0]; i++) {
        parse_ok (others[i], &b);
        assert_string_not_equal (a.id, b.id);
        study_clear (&b);
    }
    study_clear (&a);

    /* Without distributions nothing changed: the bundled tiny study keeps
     * the id every stored tiny study has (the canonical JSON has no
     * distribution in it). A change of the shipped defaults changes this
     * id on purpose; anything else that does is a bug. */
    char path[4096];
    bundled_path ("tiny.json", path, sizeof path);
    assert_int_equal (spec_load_file (path, &a, err, sizeof err), 0);
    assert_string_equal (a.id, "tiny-abcf784cac1a");
    canon = spec_canonical_json (&a, err, sizeof err);
    assert_null (strstr (canon, "uniform"));
    assert_null (strstr (canon, "lognormal"));
    free (canon);
    study_clear (&a);
}

static void test_errors_distributions (void **state)
{
    (void) state;
    expect_config_error ("{\"name\":\"a\",\"fragility_factor\":" LOGN (0.8, -0.1) "}",
                         "configs[0].fragility_factor.lognormal: sigma must be >= 0, got -0.1");
    expect_config_error ("{\"name\":\"a\",\"fragility_factor\":" LOGN (0, 0.1) "}",
        "configs[0].fragility_factor.lognormal: median must be a positive number, got 0");
    expect_config_error ("{\"name\":\"a\",\"fragility_factor\":{\"uniform\":{\"min\":0.9,\"max\":0.7}}}",
                         "configs[0].fragility_factor.uniform: min 0.9 must not exceed max 0.7");
    expect_config_error ("{\"name\":\"a\",\"speed_kmh\":{\"triangular\":"
                         "{\"min\":20,\"mode\":70,\"max\":60}}}",
                         "configs[0].speed_kmh.triangular: mode 70 must lie between min 20 and "
                         "max 60");
    expect_config_error ("{\"name\":\"a\",\"fragility_factor\":{\"normal\":{\"mean\":0.8}}}",
                         "configs[0].fragility_factor: unknown distribution \"normal\" (uniform, "
                         "triangular or lognormal)");
    expect_config_error ("{\"name\":\"a\",\"fragility_factor\":{}}",
                         "configs[0].fragility_factor: a distribution is an object with one key, "
                         "uniform, triangular or lognormal, got {}");
    expect_config_error ("{\"name\":\"a\",\"fragility_factor\":{\"uniform\":{\"min\":1,\"max\":2},"
                         "\"lognormal\":{\"median\":1,\"sigma\":0}}}",
                         "configs[0].fragility_factor: a distribution is an object with one key, "
                         "uniform, triangular or lognormal, got {\"uniform\":{\"min\":1,\"max\":2},"
                         "\"lognormal\":{\"median\":1,\"sigma\"...");
    expect_config_error ("{\"name\":\"a\",\"fragility_factor\":{\"lognormal\":0.8}}",
        "configs[0].fragility_factor.lognormal: must be an object of median, sigma, got 0.8");
    expect_config_error ("{\"name\":\"a\",\"fragility_factor\":{\"triangular\":[1,2,3]}}",
        "configs[0].fragility_factor.triangular: must be an object of min, mode, max, got [1,2,3]");
    expect_config_error ("{\"name\":\"a\",\"fragility_factor\":{\"lognormal\":{\"median\":0.8}}}",
                         "configs[0].fragility_factor.lognormal.sigma: missing");
    expect_config_error ("{\"name\":\"a\",\"fragility_factor\":{\"lognormal\":{\"median\":0.8,"
                         "\"sigm\":0.1}}}",
                         "configs[0].fragility_factor.lognormal.sigm: unknown field (did you mean "
                         "\"sigma\"?)");
    expect_config_error ("{\"name\":\"a\",\"fragility_factor\":{\"uniform\":{\"min\":0.7,\"max\":\"x\"}}}",
                         "configs[0].fragility_factor.uniform.max: must be a number, got \"x\"");
    /* Every value a draw can take must be one the model can run. */
    expect_config_error ("{\"name\":\"a\",\"fragility_factor\":{\"uniform\":{\"min\":0.0005,\"max\":0.9}}}",
                         "configs[0].fragility_factor: the uniform's min 0.0005 is outside "
                         "0.001..1000, what the model can run");
    expect_config_error ("{\"name\":\"a\",\"k_v\":{\"triangular\":{\"min\":0,\"mode\":1,\"max\":2000}}}",
                         "configs[0].k_v: the triangular's max 2000 is outside 0..1000, what the "
                         "model can run");
    expect_config_error ("{\"name\":\"a\",\"fragility_factor\":" LOGN (10, 0.6) "}",
                         "configs[0].fragility_factor: the lognormal reaches 1377.89 at its most "
                         "extreme draw (median x exp (8.21 sigma)), outside 0.001..1000, what the "
                         "model can run");
    expect_config_error ("{\"name\":\"a\",\"speed_kmh\":" LOGN (0.05, 1) "}",
                         "configs[0].speed_kmh: the lognormal reaches 1.25211e-05 at its most "
                         "extreme draw (median / exp (8.29 sigma)), outside 0.01..10000, what the "
                         "model can run");
    /* Fields that may not be distributions say why. */
    expect_config_error ("{\"name\":\"a\",\"crews\":{\"uniform\":{\"min\":6,\"max\":12}}}",
                         "configs[0].crews: a distribution is not allowed on an integer count "
                         "(sweep it instead)");
    expect_config_error ("{\"name\":\"a\",\"repair_hours\":{\"uniform\":{\"min\":2,\"max\":3}}}",
                         "configs[0].repair_hours: a distribution is not allowed on a [min, max] "
                         "pair (each repair or hour already draws U(min, max); sweep it instead)");
    expect_config_error ("{\"name\":\"a\",\"flood\":{\"grow_m\":" LOGN (40, 0.1) "}}",
                         "configs[0].flood.grow_m: a distribution is not allowed on a [min, max] "
                         "pair (each repair or hour already draws U(min, max); sweep it instead)");
    expect_config_error ("{\"name\":\"a\",\"fragility\":{\"service\":{\"beta\":" LOGN (0.3, 0.1) "}}}",
                         "configs[0].fragility.service.beta: a distribution is not allowed on beta "
                         "(failure probabilities are not monotone in beta, so no failure sampler "
                         "can cover a range of it; sweep it instead)");
    expect_config_error ("{\"name\":\"a\",\"policy\":{\"uniform\":{\"min\":0,\"max\":3}}}",
                         "configs[0].policy: a distribution is not allowed on a field that is not "
                         "a number");
    expect_config_error ("{\"name\":\"a\",\"flood\":{\"enabled\":{\"uniform\":{\"min\":0,\"max\":1}}}}",
                         "configs[0].flood.enabled: a distribution is not allowed on a field that "
                         "is not a number");
    /* In a sweep and in defaults. */
    expect_config_error ("{\"name\":\"a\",\"fragility_factor\":[0.8," LOGN (0.8, -1) "]}",
                         "configs[0].fragility_factor[1].lognormal: sigma must be >= 0, got -1");
    char text[512];
    snprintf (text, sizeof text, HEAD ",\"defaults\":{\"k_v\":{\"uniform\":{\"min\":1,\"max\":0}}},"
              "\"configs\":[{\"name\":\"a\"}]}");
    expect_error_text (text, "defaults.k_v.uniform: min 1 must not exceed max 0");
}

int main (void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test (test_config_defaults),
        cmocka_unit_test (test_name_tables),
        cmocka_unit_test (test_event_alloc),
        cmocka_unit_test (test_default_study),
        cmocka_unit_test (test_tiny_study),
        cmocka_unit_test (test_defaults_applied),
        cmocka_unit_test (test_defaults_block_and_partial_fragility),
        cmocka_unit_test (test_every_field_set),
        cmocka_unit_test (test_baseline),
        cmocka_unit_test (test_sweep_expansion),
        cmocka_unit_test (test_sweep_kinds),
        cmocka_unit_test (test_config_limit),
        cmocka_unit_test (test_id),
        cmocka_unit_test (test_id_of_expanded_sweep),
        cmocka_unit_test (test_errors_root),
        cmocka_unit_test (test_errors_area),
        cmocka_unit_test (test_database_area),
        cmocka_unit_test (test_errors_events),
        cmocka_unit_test (test_errors_configs_list),
        cmocka_unit_test (test_errors_config_fields),
        cmocka_unit_test (test_errors_repair_hours),
        cmocka_unit_test (test_errors_nested),
        cmocka_unit_test (test_flood_fields),
        cmocka_unit_test (test_flood_id),
        cmocka_unit_test (test_errors_flood),
        cmocka_unit_test (test_errors_defaults),
        cmocka_unit_test (test_errors_sweeps),
        cmocka_unit_test (test_errors_syntax),
        cmocka_unit_test (test_errors_files),
        cmocka_unit_test (test_distributions),
        cmocka_unit_test (test_distribution_id),
        cmocka_unit_test (test_errors_distributions),
    };
    return cmocka_run_group_tests (tests, NULL, NULL);
}
