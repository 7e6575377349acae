/*
 * spec.c - parses a study spec (JSON), validates every field, expands the
 * sweeps and computes the study id (see spec.h, docs/study-spec.md).
 *
 * The work goes in three passes so that nothing half-built ever escapes:
 *   1. the run settings (name, seed, episodes, area, events, ...) are read
 *      and checked;
 *   2. "defaults" and every configuration are read into ordered lists of
 *      settings ("leaves", one per scalar field such as crews or
 *      fragility.primary.theta), each value or sweep element checked;
 *   3. each configuration's leaves are laid over the defaults' leaves and
 *      the sweeps multiplied out in field order into config_t values, whose
 *      names are then checked for uniqueness.
 * Only when all of that succeeded is the caller's study_t filled in.
 */
#include "spec.h"

#include "dist.h"
#include "params.h"
#include "strmap.h"
#include "errmsg.h"
#include "fileio.h"

#include <errno.h>
#include <jansson.h>
#include <limits.h>
#include <openssl/evp.h>
#include <stdarg.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

/* Spec files are small; the cap only keeps a wrong path (a data dump)
 * from being read whole into memory. */
#define SPEC_MAX_FILE_BYTES (16u * 1024u * 1024u)
#define NAME_MAX_LEN 64
#define CONFIG_NAME_MAX_LEN ((int) sizeof (((config_t *) 0)->name) - 1)
#define EVENT_NAME_MAX_LEN 63
#define EPISODES_MAX 1000000
#define UNIT_EPISODES_MAX 10000
#define UNIT_EPISODES_DEFAULT 50
#define CREWS_MAX 10000
#define LADDER_TOLERANCE_DEFAULT 0.05

/* Writes a short, human-readable rendering of a JSON value for the "got X"
 * part of a message: numbers as the user would write them, strings quoted,
 * containers compact and cut at a readable length. */
static const char *s_describe (const json_t *v, char *buf, size_t len)
{
    if (!v) {
        snprintf (buf, len, "nothing");
        return buf;
    }
    switch (json_typeof (v)) {
    case JSON_INTEGER:
        snprintf (buf, len, "%" JSON_INTEGER_FORMAT, json_integer_value (v));
        return buf;
    case JSON_REAL:
        /* Keep a real recognisable as one: 6.0 is not the integer 6. */
        snprintf (buf, len, "%.15g", json_real_value (v));
        if (!strpbrk (buf, ".eEn"))
            strncat (buf, ".0", len - strlen (buf) - 1);
        return buf;
    case JSON_TRUE:
        snprintf (buf, len, "true");
        return buf;
    case JSON_FALSE:
        snprintf (buf, len, "false");
        return buf;
    case JSON_NULL:
        snprintf (buf, len, "null");
        return buf;
    default:
        break;
    }
    char *s = json_dumps (v, JSON_ENCODE_ANY | JSON_COMPACT | JSON_REAL_PRECISION (15));
    if (!s) {
        snprintf (buf, len, "(unprintable value)");
        return buf;
    }
    const size_t cut = 60;
    if (strlen (s) > cut)
        snprintf (buf, len, "%.*s...", (int) cut, s);
    else
        snprintf (buf, len, "%s", s);
    free (s);
    return buf;
}

/* Levenshtein distance, for "did you mean" hints on unknown keys. Keys are
 * short, so a two-row table on the stack is enough. */
static size_t s_edit_distance (const char *a, const char *b)
{
    size_t la = strlen (a), lb = strlen (b);
    if (la > 63 || lb > 63)
        return 64;
    size_t prev[64], cur[64];
    for (size_t j = 0; j <= lb; j++)
        prev[j] = j;
    for (size_t i = 1; i <= la; i++) {
        cur[0] = i;
        for (size_t j = 1; j <= lb; j++) {
            size_t sub = prev[j - 1] + (a[i - 1] != b[j - 1]);
            size_t del = prev[j] + 1, ins = cur[j - 1] + 1;
            size_t m = sub < del ? sub : del;
            cur[j] = m < ins ? m : ins;
        }
        memcpy (prev, cur, (lb + 1) * sizeof prev[0]);
    }
    return prev[lb];
}

/* The error for a key that is not in known[] (NULL-terminated), with the
 * nearest known key suggested when it is a likely typo. */
static int s_unknown_field (char *err, size_t err_len, const char *where,
                          const char *key, const char *const *known)
{
    const char *best = NULL;
    size_t best_d = 3; /* suggest only within two edits */
    for (int i = 0; known[i]; i++) {
        size_t d = s_edit_distance (key, known[i]);
        if (d < best_d) {
            best_d = d;
            best = known[i];
        }
    }
    const char *dot = where[0] ? "." : "";
    if (best)
        return err_fail (err, err_len, "%s%s%s: unknown field (did you mean \"%s\"?)",
                     where, dot, key, best);
    return err_fail (err, err_len, "%s%s%s: unknown field", where, dot, key);
}

static int s_check_keys (const json_t *obj, const char *where, const char *const *known,
                       char *err, size_t err_len)
{
    const char *key;
    json_t *v;
    /* jansson iterates only non-const objects; iterating does not change it. */
    json_t *it = (json_t *) (uintptr_t) obj;
    json_object_foreach (it, key, v) {
        bool ok = false;
        for (int i = 0; known[i] && !ok; i++)
            ok = strcmp (key, known[i]) == 0;
        if (!ok)
            return s_unknown_field (err, err_len, where, key, known);
    }
    return 0;
}

/* Names are used as file, table and log keys, so they keep to a safe set.
 * Configuration names also admit the characters that sweep expansion puts
 * into them ("[", "]", "=", ",", "+"), so that the canonical JSON of an
 * expanded study parses again. */
static bool s_name_ok (const char *s, int max_len, bool config_chars)
{
    int n = 0;
    for (; s[n]; n++) {
        char c = s[n];
        bool ok = (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z')
                  || (c >= '0' && c <= '9') || c == '_' || c == '.' || c == '-';
        if (!ok && config_chars)
            ok = c == '[' || c == ']' || c == '=' || c == ',' || c == '+';
        if (!ok)
            return false;
    }
    return n >= 1 && n <= max_len;
}

/* ---- the run settings ----------------------------------------------- */

/* Reads an integer field key of obj in [min, max] into *out. A missing
 * field is an error when required, else *out keeps its default. */
static int s_get_int (const json_t *obj, const char *path, const char *key, bool required,
                    json_int_t min, json_int_t max, const char *rule,
                    json_int_t *out, char *err, size_t err_len)
{
    const char *dot = path[0] ? "." : "";
    json_t *v = json_object_get (obj, key);
    if (!v) {
        if (required)
            return err_fail (err, err_len, "%s%s%s: missing", path, dot, key);
        return 0;
    }
    char got[96];
    if (!json_is_integer (v) || json_integer_value (v) < min || json_integer_value (v) > max)
        return err_fail (err, err_len, "%s%s%s: must be %s, got %s", path, dot, key, rule,
                     s_describe (v, got, sizeof got));
    *out = json_integer_value (v);
    return 0;
}

static const char *const s_root_keys[] = {
    "name", "seed", "episodes", "unit_episodes", "area", "events",
    "ladder_tolerance", "defaults", "configs", "baseline", "stopping", NULL
};
static const char *const s_stopping_keys[] = {"rel_half_width", "metrics", "min", "max", NULL};
static const char *const s_area_keys[] = { "generator", "preset", "seed", NULL };
static const char *const s_db_area_keys[] = { "generator", "name", NULL };
static const char *const s_presets[] = { "tiny", "city", NULL };

/* An imported area: only its name, which must be one an importer accepts
 * (resil import opendss --name); the area itself is looked up when the
 * study is compiled, since only then is a database at hand. */
static int s_parse_database_area (const json_t *area, area_source_t *a, char *err,
                                size_t err_len)
{
    char got[96];
    if (json_object_get (area, "preset") || json_object_get (area, "seed"))
        return err_fail (err, err_len, "area.%s: not allowed with generator \"database\" (the "
                     "area is the one stored under area.name)",
                     json_object_get (area, "preset") ? "preset" : "seed");
    if (s_check_keys (area, "area", s_db_area_keys, err, err_len))
        return -1;
    json_t *name = json_object_get (area, "name");
    if (!name)
        return err_fail (err, err_len, "area.name: missing (the name of an imported area)");
    if (!json_is_string (name) || !s_name_ok (json_string_value (name), 63, false))
        return err_fail (err, err_len, "area.name: must be an area name of 1-63 characters from "
                     "A-Za-z0-9_.-, got %s", s_describe (name, got, sizeof got));
    snprintf (a->generator, sizeof a->generator, "database");
    snprintf (a->name, sizeof a->name, "%s", json_string_value (name));
    a->preset[0] = '\0';
    a->seed = 0;
    return 0;
}

static int s_parse_area (const json_t *root, area_source_t *a, char *err, size_t err_len)
{
    char got[96];
    json_t *area = json_object_get (root, "area");
    memset (a, 0, sizeof *a);
    if (!area)
        return err_fail (err, err_len, "area: missing");
    if (!json_is_object (area))
        return err_fail (err, err_len, "area: must be an object, got %s",
                     s_describe (area, got, sizeof got));
    json_t *gen = json_object_get (area, "generator");
    if (!gen)
        return err_fail (err, err_len, "area.generator: missing");
    if (json_is_string (gen) && strcmp (json_string_value (gen), "database") == 0)
        return s_parse_database_area (area, a, err, err_len);
    if (!json_is_string (gen) || strcmp (json_string_value (gen), "synthetic") != 0)
        return err_fail (err, err_len,
                     "area.generator: must be \"synthetic\" or \"database\", got %s",
                     s_describe (gen, got, sizeof got));
    if (s_check_keys (area, "area", s_area_keys, err, err_len))
        return -1;
    snprintf (a->generator, sizeof a->generator, "%s", json_string_value (gen));

    json_t *preset = json_object_get (area, "preset");
    if (!preset)
        return err_fail (err, err_len, "area.preset: missing");
    bool known = false;
    for (int i = 0; json_is_string (preset) && s_presets[i] && !known; i++)
        known = strcmp (json_string_value (preset), s_presets[i]) == 0;
    if (!known)
        return err_fail (err, err_len, "area.preset: must be one of tiny, city, got %s",
                     s_describe (preset, got, sizeof got));
    snprintf (a->preset, sizeof a->preset, "%s", json_string_value (preset));

    json_int_t seed = 0;
    if (s_get_int (area, "area", "seed", true, 0, LLONG_MAX, "an integer >= 0",
                 &seed, err, err_len))
        return -1;
    a->seed = (uint64_t) seed;
    return 0;
}

/* Reads "events" into a new array (caller frees) of *n names. */
static int s_parse_events (const json_t *root, char (**names_p)[64], uint32_t *n_p,
                         char *err, size_t err_len)
{
    char got[96];
    json_t *ev = json_object_get (root, "events");
    if (!ev)
        return err_fail (err, err_len, "events: missing");
    if (!json_is_array (ev) || json_array_size (ev) == 0)
        return err_fail (err, err_len,
                     "events: must be a non-empty list of event names (or [\"all\"]), got %s",
                     s_describe (ev, got, sizeof got));
    size_t n = json_array_size (ev);
    if (n > UINT32_MAX)
        return err_fail (err, err_len, "events: too many entries");
    char (*names)[64] = calloc (n, sizeof *names);
    if (!names)
        return err_fail (err, err_len, "events: out of memory");
    strmap_t seen = {0}; /* name -> first index: duplicates found in linear time */
    for (size_t i = 0; i < n; i++) {
        json_t *e = json_array_get (ev, i);
        if (!json_is_string (e) || !s_name_ok (json_string_value (e), EVENT_NAME_MAX_LEN, false)) {
            err_fail (err, err_len,
                  "events[%zu]: must be an event name of 1-%d characters from "
                  "A-Za-z0-9_.-, got %s", i, EVENT_NAME_MAX_LEN, s_describe (e, got, sizeof got));
            goto fail;
        }
        const char *s = json_string_value (e);
        if (strcmp (s, "all") == 0 && n > 1) {
            err_fail (err, err_len, "events[%zu]: \"all\" must be the only entry when given", i);
            goto fail;
        }
        uint32_t j = strmap_get (&seen, s);
        if (j != STRMAP_NONE) {
            err_fail (err, err_len, "events[%zu]: duplicate event name \"%s\" (also events[%u])",
                      i, s, j);
            goto fail;
        }
        if (strmap_put (&seen, s, (uint32_t) i) != 0) {
            err_fail (err, err_len, "events: out of memory");
            goto fail;
        }
        snprintf (names[i], sizeof names[i], "%s", s);
    }
    strmap_free (&seen);
    *names_p = names;
    *n_p = (uint32_t) n;
    return 0;
fail:
    strmap_free (&seen);
    free (names);
    return -1;
}

/* ---- configuration fields -------------------------------------------- */

typedef enum {
    FT_POSITIVE,   /* number > 0 */
    FT_NONNEG,     /* number >= 0 */
    FT_CREWS,      /* integer in 1..CREWS_MAX */
    FT_BOOL,
    FT_POLICY,
    FT_REPAIR_START,
    FT_PAIR        /* [min, max], 0 < min <= max; stored as two consecutive doubles */
} ftype_t;

typedef struct {
    const char *key;
    ftype_t type;
    size_t off; /* offset into config_t */
} field_t;

/* The scalar fields of a configuration, in the order docs/study-spec.md
 * lists them. "fragility" and "hybrid" are objects handled separately. */
static const field_t s_fields[] = {
    { "fragility_factor", FT_POSITIVE, offsetof (config_t, fragility_factor) },
    { "k_v", FT_NONNEG, offsetof (config_t, k_v) },
    { "l_ref", FT_POSITIVE, offsetof (config_t, l_ref) },
    { "services_overhead", FT_BOOL, offsetof (config_t, services_overhead) },
    { "crews", FT_CREWS, offsetof (config_t, crews) },
    { "repair_hours", FT_PAIR, offsetof (config_t, repair_min_h) },
    { "speed_kmh", FT_POSITIVE, offsetof (config_t, speed_kmh) },
    { "policy", FT_POLICY, offsetof (config_t, policy) },
    { "repair_start", FT_REPAIR_START, offsetof (config_t, repair_start) },
    { "safety_gust", FT_POSITIVE, offsetof (config_t, safety_gust) },
};
#define N_FIELDS (sizeof s_fields / sizeof s_fields[0])

static const field_t s_hybrid_fields[] = {
    { "w_c", FT_NONNEG, offsetof (config_t, w_c) },
    { "w_b", FT_NONNEG, offsetof (config_t, w_b) },
    { "w_d", FT_NONNEG, offsetof (config_t, w_d) },
    { "backlog_ramp_h", FT_POSITIVE, offsetof (config_t, backlog_ramp_h) },
};
#define N_HYBRID (sizeof s_hybrid_fields / sizeof s_hybrid_fields[0])

/* The "flood" object (MODEL.md section 7). The pairs are stored as
 * consecutive doubles (min then max), like repair_hours. */
_Static_assert (offsetof (config_t, grow_max_m) == offsetof (config_t, grow_min_m) + sizeof (double)
                && offsetof (config_t, shrink_max_m)
                       == offsetof (config_t, shrink_min_m) + sizeof (double)
                && offsetof (config_t, repair_max_h)
                       == offsetof (config_t, repair_min_h) + sizeof (double),
                "pair fields are consecutive doubles");
static const field_t s_flood_fields[] = {
    { "enabled", FT_BOOL, offsetof (config_t, flood) },
    { "delay_h", FT_POSITIVE, offsetof (config_t, flood_delay_h) },
    { "front_min_m", FT_POSITIVE, offsetof (config_t, front_min_m) },
    { "front_extra_m", FT_NONNEG, offsetof (config_t, front_extra_m) },
    { "grow_m", FT_PAIR, offsetof (config_t, grow_min_m) },
    { "r_max_m", FT_POSITIVE, offsetof (config_t, r_max_m) },
    { "shrink_m", FT_PAIR, offsetof (config_t, shrink_min_m) },
};
#define N_FLOOD (sizeof s_flood_fields / sizeof s_flood_fields[0])

static const char *const s_config_keys[] = {
    "name", "fragility_factor", "fragility", "k_v", "l_ref", "services_overhead",
    "crews", "repair_hours", "speed_kmh", "policy", "hybrid", "repair_start",
    "safety_gust", "flood", NULL
};
static const char *const s_hybrid_keys[] = { "w_c", "w_b", "w_d", "backlog_ramp_h", NULL };
static const char *const s_flood_keys[] = { "enabled", "delay_h", "front_min_m", "front_extra_m",
                                            "grow_m", "r_max_m", "shrink_m", NULL };
/* Indexed by comp_kind_t; kept here rather than taken from area.c so that
 * the spec layer links without the area module. */
static const char *const s_kind_keys[] = { "primary", "lateral", "secondary", "service", NULL };
_Static_assert (KIND_PRIMARY == 0 && KIND_LATERAL == 1 && KIND_SECONDARY == 2
                && KIND_SERVICE == 3 && KIND_COUNT == 4,
                "s_kind_keys follows comp_kind_t");
static const char *const s_frag_keys[] = { "theta", "beta", NULL };

/* One setting of a configuration: a field and either one value or a sweep
 * list of values, borrowed from the parsed document. */
typedef struct {
    char path[48];   /* "crews", "fragility.primary.theta", "hybrid.w_c" */
    ftype_t type;
    size_t off;
    json_t *value;   /* the value, or the sweep list */
    bool sweep;
    size_t n;        /* values: list length for a sweep, else 1 */
} leaf_t;

/* 10 scalar fields + 4 kinds x 2 + 4 hybrid fields + 7 flood fields is the
 * most a configuration can set. */
#define MAX_LEAVES 32
typedef struct {
    leaf_t leaf[MAX_LEAVES];
    int n;
} leafset_t;

/* What the model can run: the range of each numeric field, by its last
 * path component (so "fragility.primary.theta" is "theta"). Beyond it the
 * engine's arithmetic leaves the doubles (a speed of 1e-300 km/h makes
 * travel times infinite; a radius of 1e300 m, polygons no geometry library
 * can buffer), so a study asking for it is refused before anything is
 * stored rather than failing half-run. Generous: every real setting is far
 * inside. */
static const struct {
    const char *key;
    double lo, hi;
} s_bounds[] = {
    { "fragility_factor", 1e-3, 1e3 }, { "k_v", 0, 1e3 },         { "l_ref", 1e-3, 1e7 },
    { "repair_hours", 1e-3, 1e4 },     { "speed_kmh", 1e-2, 1e4 }, { "safety_gust", 1e-2, 500 },
    { "theta", 1e-2, 500 },            { "beta", 1e-3, 100 },      { "w_c", 0, 1e6 },
    { "w_b", 0, 1e6 },                 { "w_d", 0, 1e6 },          { "backlog_ramp_h", 1e-3, 1e5 },
    { "delay_h", 1e-3, 1e4 },          { "front_min_m", 1e-3, 1e5 },
    { "front_extra_m", 0, 1e5 },       { "grow_m", 1e-3, 1e5 },    { "r_max_m", 1e-3, 1e5 },
    { "shrink_m", 1e-3, 1e5 },
};

/* The bounds of the field at path; 0 when it has none. */
static int s_bounds_of (const char *path, double *lo, double *hi)
{
    const char *dot = strrchr (path, '.');
    const char *key = dot ? dot + 1 : path;
    size_t n = strcspn (key, "["); /* a sweep's element: "speed_kmh[3]" */
    for (size_t i = 0; i < sizeof s_bounds / sizeof s_bounds[0]; i++)
        if (strlen (s_bounds[i].key) == n && strncmp (s_bounds[i].key, key, n) == 0) {
            *lo = s_bounds[i].lo;
            *hi = s_bounds[i].hi;
            return 1;
        }
    return 0;
}

/* A number within the field's bounds (s_bounds), or -1 naming them. */
static int s_check_bounds (const char *path, double x, const char *what, char *err,
                           size_t err_len)
{
    double lo, hi;
    if (!s_bounds_of (path, &lo, &hi) || (x >= lo && x <= hi))
        return 0;
    return err_fail (err, err_len, "%s: %s %g is outside %g..%g, what the model can run",
                     path, what, x, lo, hi);
}

/* ---- distributions (parameter uncertainty) ---------------------------- */

/* Why a field that params.c leaves out may not be a distribution. */
static int s_no_dist (ftype_t type, const char *path, char *err, size_t err_len)
{
    switch (type) {
    case FT_CREWS:
        return err_fail (err, err_len, "%s: a distribution is not allowed on an integer count "
                         "(sweep it instead)", path);
    case FT_PAIR:
        return err_fail (err, err_len, "%s: a distribution is not allowed on a [min, max] pair "
                         "(each repair or hour already draws U(min, max); sweep it instead)",
                         path);
    case FT_POSITIVE:
    case FT_NONNEG:
        /* The per-kind beta, the only real field params.c leaves out. */
        return err_fail (err, err_len, "%s: a distribution is not allowed on beta (failure "
                         "probabilities are not monotone in beta, so no failure sampler can "
                         "cover a range of it; sweep it instead)", path);
    default:
        return err_fail (err, err_len, "%s: a distribution is not allowed on a field that is "
                         "not a number", path);
    }
}

/* The distribution a checked JSON object describes. */
static void s_dist_of (const json_t *obj, dist_t *d)
{
    const char *name;
    json_t *v;
    json_t *it = (json_t *) (uintptr_t) obj; /* as in check_keys */
    memset (d, 0, sizeof *d);
    json_object_foreach (it, name, v) {
        d->kind = (dist_kind_t) dist_from_name (name);
        for (int i = 0; i < dist_n_params ((int) d->kind); i++)
            d->p[i] = json_number_value (json_object_get (v, dist_param_name ((int) d->kind, i)));
    }
}

/* Checks a distribution given for a field at path (of type type, whose
 * bounds s_bounds gives): {"<kind>": {<its parameters>}}, valid
 * (dist_check), and every value it can draw within the field's bounds. */
static int s_check_dist (ftype_t type, const json_t *v, const char *path, char *err,
                         size_t err_len)
{
    char got[96], dpath[224];
    s_describe (v, got, sizeof got);
    if (json_object_size (v) != 1)
        return err_fail (err, err_len, "%s: a distribution is an object with one key, uniform, "
                         "triangular or lognormal, got %s", path, got);
    const char *name = json_object_iter_key (json_object_iter ((json_t *) (uintptr_t) v));
    json_t *pv = json_object_get (v, name);
    int kind = dist_from_name (name);
    if (kind < 0)
        return err_fail (err, err_len, "%s: unknown distribution \"%s\" (uniform, triangular "
                         "or lognormal)", path, name);
    snprintf (dpath, sizeof dpath, "%s.%s", path, name);
    int n = dist_n_params (kind);
    const char *known[4] = {NULL, NULL, NULL, NULL};
    for (int i = 0; i < n; i++)
        known[i] = dist_param_name (kind, i);
    if (!json_is_object (pv))
        return err_fail (err, err_len, "%s: must be an object of %s, %s%s%s, got %s", dpath,
                         known[0], known[1], n > 2 ? ", " : "", n > 2 ? known[2] : "",
                         s_describe (pv, got, sizeof got));
    if (s_check_keys (pv, dpath, known, err, err_len))
        return -1;
    for (int i = 0; i < n; i++) {
        json_t *x = json_object_get (pv, known[i]);
        if (!x)
            return err_fail (err, err_len, "%s.%s: missing", dpath, known[i]);
        if (!json_is_number (x))
            return err_fail (err, err_len, "%s.%s: must be a number, got %s", dpath, known[i],
                             s_describe (x, got, sizeof got));
    }
    dist_t d;
    s_dist_of (v, &d);
    char why[256];
    if (dist_check (&d, why, sizeof why) != 0)
        return err_fail (err, err_len, "%s: %s", dpath, why);
    /* Every value a draw can take must be one the field admits. */
    double lo, hi, blo, bhi;
    dist_extremes (&d, &lo, &hi);
    (void) type; /* every field a distribution may be on has bounds, positive or from 0 */
    if (!s_bounds_of (path, &blo, &bhi) || (lo >= blo && hi <= bhi))
        return 0;
    double bad = lo < blo ? lo : hi;
    if (kind == DIST_LOGNORMAL)
        return err_fail (err, err_len, "%s: the lognormal reaches %g at its most extreme draw "
                         "(median %s), outside %g..%g, what the model can run", path, bad,
                         bad == lo ? "/ exp (8.29 sigma)" : "x exp (8.21 sigma)", blo, bhi);
    return err_fail (err, err_len, "%s: the %s's %s %g is outside %g..%g, what the model can run",
                     path, name, bad == lo ? "min" : "max", bad, blo, bhi);
}

/* Checks one value (not a sweep list) of a field; off is where the field
 * sits in config_t, which says whether it may be a distribution. */
static int s_check_value (ftype_t type, size_t off, const json_t *v, const char *path,
                          char *err, size_t err_len)
{
    char got[96];
    s_describe (v, got, sizeof got);
    if (json_is_object (v)) {
        if (param_of_offset (off) < 0)
            return s_no_dist (type, path, err, err_len);
        return s_check_dist (type, v, path, err, err_len);
    }
    switch (type) {
    case FT_POSITIVE:
        if (!json_is_number (v) || !(json_number_value (v) > 0))
            return err_fail (err, err_len, "%s: must be a positive number, got %s", path, got);
        return s_check_bounds (path, json_number_value (v), "value", err, err_len);
    case FT_NONNEG:
        if (!json_is_number (v) || !(json_number_value (v) >= 0))
            return err_fail (err, err_len, "%s: must be a number >= 0, got %s", path, got);
        return s_check_bounds (path, json_number_value (v), "value", err, err_len);
    case FT_CREWS:
        if (!json_is_integer (v) || json_integer_value (v) < 1)
            return err_fail (err, err_len, "%s: must be a positive integer, got %s", path, got);
        if (json_integer_value (v) > CREWS_MAX)
            return err_fail (err, err_len, "%s: must be at most %d, got %s", path, CREWS_MAX, got);
        return 0;
    case FT_BOOL:
        if (!json_is_boolean (v))
            return err_fail (err, err_len, "%s: must be true or false, got %s", path, got);
        return 0;
    case FT_POLICY:
        if (!json_is_string (v) || policy_from_name (json_string_value (v)) < 0)
            return err_fail (err, err_len,
                         "%s: must be one of proximity, random, criticality, hybrid, got %s",
                         path, got);
        return 0;
    case FT_REPAIR_START:
        if (!json_is_string (v) || repair_start_from_name (json_string_value (v)) < 0)
            return err_fail (err, err_len, "%s: must be one of after, during, got %s", path, got);
        return 0;
    case FT_PAIR: {
        if (!json_is_array (v) || json_array_size (v) != 2
            || !json_is_number (json_array_get (v, 0))
            || !json_is_number (json_array_get (v, 1)))
            return err_fail (err, err_len, "%s: must be a [min, max] pair of numbers, got %s",
                         path, got);
        double lo = json_number_value (json_array_get (v, 0));
        double hi = json_number_value (json_array_get (v, 1));
        if (!(lo > 0))
            return err_fail (err, err_len, "%s: min must be a positive number, got %g", path, lo);
        if (lo > hi)
            return err_fail (err, err_len, "%s: min %g must not exceed max %g", path, lo, hi);
        if (s_check_bounds (path, lo, "min", err, err_len) != 0)
            return -1;
        return s_check_bounds (path, hi, "max", err, err_len);
    }
    }
    return err_fail (err, err_len, "%s: unhandled field type", path);
}

/* A field's value is a sweep when it is a list; for a pair (repair_hours,
 * flood.grow_m, flood.shrink_m), whose single value is itself a list, when
 * it is a list of lists. */
static bool s_is_sweep (ftype_t type, const json_t *v)
{
    if (!json_is_array (v))
        return false;
    if (type != FT_PAIR)
        return true;
    return json_array_size (v) > 0 && json_is_array (json_array_get (v, 0));
}

static int s_add_leaf (leafset_t *ls, const char *path, ftype_t type, size_t off,
                     json_t *v, char *err, size_t err_len)
{
    if (ls->n >= MAX_LEAVES)
        return err_fail (err, err_len, "%s: too many fields", path);
    leaf_t *l = &ls->leaf[ls->n];
    memset (l, 0, sizeof *l);
    snprintf (l->path, sizeof l->path, "%s", path);
    l->type = type;
    l->off = off;
    l->value = v;
    l->sweep = s_is_sweep (type, v);
    l->n = 1;
    if (l->sweep) {
        l->n = json_array_size (v);
        if (l->n == 0)
            return err_fail (err, err_len, "%s: a sweep list must not be empty", path);
        for (size_t i = 0; i < l->n; i++) {
            char ep[160];
            snprintf (ep, sizeof ep, "%s[%zu]", path, i);
            if (s_check_value (type, off, json_array_get (v, i), ep, err, err_len))
                return -1;
        }
    }
    else if (type == FT_PAIR && json_is_array (v) && json_array_size (v) == 0)
        return err_fail (err, err_len,
                     "%s: must be a [min, max] pair or a non-empty list of pairs, got []", path);
    else if (s_check_value (type, off, v, path, err, err_len))
        return -1;
    ls->n++;
    return 0;
}

/* Reads the fields of one configuration object (or of "defaults") into ls,
 * in document order. where is "configs[3]" or "defaults" for messages; the
 * leaf paths themselves are relative ("crews"). */
static int s_read_config (const json_t *obj, const char *where, bool is_defaults,
                        leafset_t *ls, char *err, size_t err_len)
{
    char got[96], path[160], full[224];
    ls->n = 0;
    const char *key;
    json_t *v;
    json_t *it = (json_t *) (uintptr_t) obj; /* as in check_keys */
    json_object_foreach (it, key, v) {
        if (strcmp (key, "name") == 0) {
            if (is_defaults)
                return err_fail (err, err_len,
                             "%s.name: not allowed in defaults (each configuration is "
                             "named in configs)", where);
            continue; /* checked by the caller */
        }
        bool done = false;
        for (size_t i = 0; i < N_FIELDS && !done; i++)
            if (strcmp (key, s_fields[i].key) == 0) {
                snprintf (full, sizeof full, "%s.%s", where, key);
                if (s_add_leaf (ls, full, s_fields[i].type, s_fields[i].off, v, err, err_len))
                    return -1;
                done = true;
            }
        if (done)
            continue;
        if (strcmp (key, "hybrid") == 0 || strcmp (key, "flood") == 0) {
            bool hybrid = key[0] == 'h';
            const field_t *fields = hybrid ? s_hybrid_fields : s_flood_fields;
            size_t n_fields = hybrid ? N_HYBRID : N_FLOOD;
            snprintf (path, sizeof path, "%s.%s", where, key);
            if (!json_is_object (v))
                return err_fail (err, err_len, "%s: must be an object, got %s", path,
                             s_describe (v, got, sizeof got));
            if (s_check_keys (v, path, hybrid ? s_hybrid_keys : s_flood_keys, err, err_len))
                return -1;
            const char *hk;
            json_t *hv;
            json_object_foreach (v, hk, hv) {
                for (size_t i = 0; i < n_fields; i++)
                    if (strcmp (hk, fields[i].key) == 0) {
                        snprintf (full, sizeof full, "%s.%s", path, hk);
                        if (s_add_leaf (ls, full, fields[i].type, fields[i].off, hv,
                                      err, err_len))
                            return -1;
                    }
            }
            continue;
        }
        if (strcmp (key, "fragility") == 0) {
            snprintf (path, sizeof path, "%s.fragility", where);
            if (!json_is_object (v))
                return err_fail (err, err_len, "%s: must be an object, got %s", path,
                             s_describe (v, got, sizeof got));
            if (s_check_keys (v, path, s_kind_keys, err, err_len))
                return -1;
            const char *kk;
            json_t *kv;
            json_object_foreach (v, kk, kv) {
                int kind = 0;
                while (strcmp (s_kind_keys[kind], kk) != 0)
                    kind++; /* check_keys admitted only the names in s_kind_keys */
                char kpath[192];
                snprintf (kpath, sizeof kpath, "%s.%s", path, kk);
                if (!json_is_object (kv))
                    return err_fail (err, err_len, "%s: must be an object, got %s", kpath,
                                 s_describe (kv, got, sizeof got));
                if (s_check_keys (kv, kpath, s_frag_keys, err, err_len))
                    return -1;
                const char *fk;
                json_t *fv;
                json_object_foreach (kv, fk, fv) {
                    size_t off = offsetof (config_t, kind) + (size_t) kind * sizeof (kind_frag_t)
                                 + (strcmp (fk, "theta") == 0 ? offsetof (kind_frag_t, theta)
                                                              : offsetof (kind_frag_t, beta));
                    snprintf (full, sizeof full, "%s.%s", kpath, fk);
                    if (s_add_leaf (ls, full, FT_POSITIVE, off, fv, err, err_len))
                        return -1;
                }
            }
            continue;
        }
        if (is_defaults) {
            /* "name" is valid in configs but not here; do not suggest it. */
            return s_unknown_field (err, err_len, where, key, s_config_keys + 1);
        }
        return s_unknown_field (err, err_len, where, key, s_config_keys);
    }
    /* Leaf paths carry the "configs[i]." prefix for messages; strip it so
     * that defaults and configurations can be matched field by field. */
    size_t plen = strlen (where) + 1;
    for (int i = 0; i < ls->n; i++)
        memmove (ls->leaf[i].path, ls->leaf[i].path + plen, strlen (ls->leaf[i].path + plen) + 1);
    return 0;
}

/* Lays a configuration's leaves over the defaults': a field set in both
 * keeps the defaults' position with the configuration's value, fields only
 * the configuration sets follow in its order. That order is the order of
 * the sweep product and of the name labels. */
static void s_merge_leaves (const leafset_t *defaults, const leafset_t *cfg, leafset_t *out)
{
    *out = *defaults;
    for (int i = 0; i < cfg->n; i++) {
        int j = 0;
        while (j < out->n && strcmp (out->leaf[j].path, cfg->leaf[i].path) != 0)
            j++;
        /* Both sets are bounded by the distinct fields, so out cannot overflow. */
        out->leaf[j] = cfg->leaf[i];
        if (j == out->n)
            out->n++;
    }
}

static void s_apply_value (config_t *c, const leaf_t *l, const json_t *v)
{
    char *base = (char *) c + l->off;
    switch (l->type) {
    case FT_POSITIVE:
    case FT_NONNEG:
        if (json_is_object (v)) {
            /* A distribution: the field holds its median (study.h). */
            dist_t *d = &c->dist[param_of_offset (l->off)];
            s_dist_of (v, d);
            *(double *) base = dist_median (d);
        } else
            *(double *) base = json_number_value (v);
        break;
    case FT_CREWS:
        *(uint32_t *) base = (uint32_t) json_integer_value (v);
        break;
    case FT_BOOL:
        *(bool *) base = json_is_true (v);
        break;
    case FT_POLICY:
        *(policy_t *) base = (policy_t) policy_from_name (json_string_value (v));
        break;
    case FT_REPAIR_START:
        *(repair_start_t *) base = (repair_start_t) repair_start_from_name (json_string_value (v));
        break;
    case FT_PAIR:
        ((double *) base)[0] = json_number_value (json_array_get (v, 0));
        ((double *) base)[1] = json_number_value (json_array_get (v, 1));
        break;
    }
}

/* Appends "path=value" to a name label; values print with %g. */
static void s_label_value (char *buf, size_t len, const leaf_t *l, const json_t *v)
{
    if (json_is_object (v)) {
        /* A distribution: its kind and parameters, "lognormal-0.8-0.1". */
        dist_t d;
        s_dist_of (v, &d);
        int n = snprintf (buf, len, "%s=%s", l->path, dist_name ((int) d.kind));
        for (int i = 0; i < dist_n_params ((int) d.kind) && n > 0 && (size_t) n < len; i++)
            n += snprintf (buf + n, len - (size_t) n, "-%g", d.p[i]);
        return;
    }
    switch (l->type) {
    case FT_POSITIVE:
    case FT_NONNEG:
    case FT_CREWS:
        snprintf (buf, len, "%s=%g", l->path, json_number_value (v));
        break;
    case FT_BOOL:
        snprintf (buf, len, "%s=%s", l->path, json_is_true (v) ? "true" : "false");
        break;
    case FT_POLICY:
    case FT_REPAIR_START:
        snprintf (buf, len, "%s=%s", l->path, json_string_value (v));
        break;
    case FT_PAIR:
        snprintf (buf, len, "%s=%g-%g", l->path, json_number_value (json_array_get (v, 0)),
                  json_number_value (json_array_get (v, 1)));
        break;
    }
}

/* Number of configurations a leaf set expands to, saturating above the
 * limit so that huge products cannot overflow. */
static size_t s_expansion_count (const leafset_t *ls)
{
    size_t n = 1;
    for (int i = 0; i < ls->n; i++) {
        n *= ls->leaf[i].n;
        if (n > SPEC_MAX_CONFIGS)
            return SPEC_MAX_CONFIGS + 1;
    }
    return n;
}

/* Writes the expanded configurations of one spec configuration into out
 * (room for expansion_count entries), first field varying slowest. */
static int s_expand (const leafset_t *ls, const char *base_name, const char *where,
                   config_t *out, char *err, size_t err_len)
{
    size_t idx[MAX_LEAVES] = { 0 };
    size_t count = s_expansion_count (ls);
    for (size_t k = 0; k < count; k++) {
        config_t *c = &out[k];
        config_defaults (c);
        char name[512];
        size_t used = (size_t) snprintf (name, sizeof name, "%s", base_name);
        bool any = false;
        for (int i = 0; i < ls->n; i++) {
            const leaf_t *l = &ls->leaf[i];
            const json_t *v = l->sweep ? json_array_get (l->value, idx[i]) : l->value;
            s_apply_value (c, l, v);
            if (l->sweep && used < sizeof name) {
                char lab[160];
                s_label_value (lab, sizeof lab, l, v);
                used += (size_t) snprintf (name + used, sizeof name - used, "%s%s",
                                           any ? "," : "[", lab);
                any = true;
            }
        }
        if (any && used < sizeof name)
            used += (size_t) snprintf (name + used, sizeof name - used, "]");
        if (used > (size_t) CONFIG_NAME_MAX_LEN)
            return err_fail (err, err_len,
                         "%s: expanded configuration name \"%.*s\" is longer than %d characters",
                         where, (int) (used < sizeof name ? used : sizeof name - 1), name,
                         CONFIG_NAME_MAX_LEN);
        memcpy (c->name, name, used + 1);
        /* Advance the odometer: the last field varies fastest. */
        for (int i = ls->n - 1; i >= 0; i--) {
            if (!ls->leaf[i].sweep)
                continue;
            if (++idx[i] < ls->leaf[i].n)
                break;
            idx[i] = 0;
        }
    }
    return 0;
}

typedef struct {
    const char *name;
    size_t index;  /* position among the expanded configurations */
} name_ref_t;

static int s_cmp_name_ref (const void *a, const void *b)
{
    const name_ref_t *x = a, *y = b;
    int c = strcmp (x->name, y->name);
    if (c)
        return c;
    return (x->index > y->index) - (x->index < y->index);
}

/* Reports the first configuration, in spec order, whose name an earlier
 * one already has. origin[k] is the spec configuration that made config k;
 * swept[i] tells whether spec configuration i was expanded. */
static int s_check_unique_names (const config_t *cfgs, size_t n, const size_t *origin,
                               const bool *swept, char *err, size_t err_len)
{
    name_ref_t *refs = malloc ((n ? n : 1) * sizeof *refs);
    if (!refs)
        return err_fail (err, err_len, "configs: out of memory");
    for (size_t k = 0; k < n; k++)
        refs[k] = (name_ref_t) { cfgs[k].name, k };
    qsort (refs, n, sizeof *refs, s_cmp_name_ref);
    size_t best_later = SIZE_MAX, best_first = 0;
    for (size_t k = 1; k < n; k++)
        if (strcmp (refs[k].name, refs[k - 1].name) == 0 && refs[k].index < best_later) {
            best_later = refs[k].index;
            /* refs is sorted by index within a name, so the first holder
             * of this name is the start of its run. */
            size_t j = k - 1;
            while (j > 0 && strcmp (refs[j - 1].name, refs[k].name) == 0)
                j--;
            best_first = refs[j].index;
        }
    free (refs);
    if (best_later == SIZE_MAX)
        return 0;
    size_t o = origin[best_later];
    return err_fail (err, err_len, "configs[%zu]%s: duplicate configuration name \"%s\" "
                 "(also made by configs[%zu])", o, swept[o] ? "" : ".name",
                 cfgs[best_later].name, origin[best_first]);
}

/* The "defaults" object, when there is one, into *defaults. */
static int s_parse_defaults (const json_t *root, leafset_t *defaults, char *err, size_t err_len)
{
    char got[96];
    defaults->n = 0;
    json_t *d = json_object_get (root, "defaults");
    if (!d)
        return 0;
    if (!json_is_object (d))
        return err_fail (err, err_len, "defaults: must be an object, got %s",
                         s_describe (d, got, sizeof got));
    return s_read_config (d, "defaults", true, defaults, err, err_len) ? -1 : 0;
}

/* "stopping": {"rel_half_width": x, "metrics": [...], "min": n, "max": N}.
 * max is the study's episodes (given or not); min a multiple of
 * unit_episodes, so that every rung ends on a unit boundary. */
static int s_parse_stopping (const json_t *root, study_t *s, char *err, size_t err_len)
{
    json_t *st = json_object_get (root, "stopping");
    char got[96];
    if (!st)
        return 0;
    if (!json_is_object (st))
        return err_fail (err, err_len, "stopping: must be an object, got %s",
                         s_describe (st, got, sizeof got));
    if (s_check_keys (st, "stopping", s_stopping_keys, err, err_len) != 0)
        return -1;
    stopping_t *p = &s->stopping;
    json_t *h = json_object_get (st, "rel_half_width");
    if (!h)
        return err_fail (err, err_len, "stopping.rel_half_width: missing");
    if (!json_is_number (h) || !(json_number_value (h) > 0) || !(json_number_value (h) < 1))
        return err_fail (err, err_len, "stopping.rel_half_width: must be a number strictly "
                         "between 0 and 1, got %s", s_describe (h, got, sizeof got));
    p->rel_half_width = json_number_value (h);
    json_t *ms = json_object_get (st, "metrics");
    p->metrics = 0;
    if (!ms)
        p->metrics = 1u << 2; /* auc */
    else if (!json_is_array (ms) || json_array_size (ms) == 0)
        return err_fail (err, err_len, "stopping.metrics: must be a non-empty list of peak, "
                         "duration, auc, got %s", s_describe (ms, got, sizeof got));
    else
        for (size_t i = 0; i < json_array_size (ms); i++) {
            const json_t *m = json_array_get (ms, i);
            const char *name = json_is_string (m) ? json_string_value (m) : "";
            int bit = !strcmp (name, "peak") ? 0 : !strcmp (name, "duration") ? 1
                                              : !strcmp (name, "auc") ? 2 : -1;
            if (bit < 0)
                return err_fail (err, err_len, "stopping.metrics[%zu]: must be peak, duration "
                                 "or auc, got %s", i, s_describe (m, got, sizeof got));
            p->metrics |= (uint8_t) (1u << bit);
        }
    json_int_t v = 0;
    if (s_get_int (st, "stopping", "max", false, 1, EPISODES_MAX, "an integer in 1..1000000",
                   &v, err, err_len))
        return -1;
    if (json_object_get (st, "max") && (uint32_t) v != s->episodes)
        return err_fail (err, err_len, "stopping.max: must equal episodes (%u), the most a "
                         "cell runs, got %lld", s->episodes, (long long) v);
    p->max = s->episodes;
    if (s_get_int (st, "stopping", "min", true, 2, EPISODES_MAX, "an integer >= 2", &v, err,
                   err_len))
        return -1;
    p->min = (uint32_t) v;
    if (p->min > p->max)
        return err_fail (err, err_len, "stopping.min: %u is more than the %u episodes of a "
                         "cell", p->min, p->max);
    if (p->min % s->unit_episodes != 0)
        return err_fail (err, err_len, "stopping.min: %u must be a multiple of unit_episodes "
                         "(%u), so that every rung ends on a unit", p->min, s->unit_episodes);
    p->on = true;
    return 0;
}

/* The "configs" list: present, a non-empty array, within the limit. */
static int s_config_list (const json_t *root, json_t **list_p, char *err, size_t err_len)
{
    char got[96];
    json_t *list = json_object_get (root, "configs");
    if (!list)
        return err_fail (err, err_len, "configs: missing");
    if (!json_is_array (list) || json_array_size (list) == 0)
        return err_fail (err, err_len,
                         "configs: must be a non-empty list of configurations, got %s",
                         s_describe (list, got, sizeof got));
    size_t n_spec = json_array_size (list);
    if (n_spec > SPEC_MAX_CONFIGS)
        return err_fail (err, err_len, "configs: %zu configurations, more than the limit of %d",
                         n_spec, SPEC_MAX_CONFIGS);
    *list_p = list;
    return 0;
}

/* Configuration i of the list: an object with a good name, its leaves
 * laid over the defaults' into *set, *swept when any leaf is a sweep. */
static int s_read_one_config (const json_t *list, size_t i, const leafset_t *defaults,
                              leafset_t *set, bool *swept, char *err, size_t err_len)
{
    char got[96], where[48];
    json_t *c = json_array_get (list, i);
    snprintf (where, sizeof where, "configs[%zu]", i);
    if (!json_is_object (c))
        return err_fail (err, err_len, "%s: must be an object, got %s", where,
                         s_describe (c, got, sizeof got));
    json_t *name = json_object_get (c, "name");
    if (!name)
        return err_fail (err, err_len, "%s.name: missing", where);
    /* Up to the full config_t name, so that expanded names read back. */
    if (!json_is_string (name)
        || !s_name_ok (json_string_value (name), CONFIG_NAME_MAX_LEN, true))
        return err_fail (err, err_len, "%s.name: must be a name of 1-%d characters from "
                         "A-Za-z0-9_.-[]=,+, got %s", where, CONFIG_NAME_MAX_LEN,
                         s_describe (name, got, sizeof got));
    leafset_t own;
    if (s_read_config (c, where, false, &own, err, err_len))
        return -1;
    s_merge_leaves (defaults, &own, set);
    *swept = false;
    for (int k = 0; k < set->n; k++)
        *swept = *swept || set->leaf[k].sweep;
    return 0;
}

/* Multiplies out configuration i's sweeps into cfgs, noting i as the
 * origin of each configuration made. */
static int s_expand_one (const json_t *list, size_t i, const leafset_t *set, size_t count,
                         config_t *cfgs, size_t *origin, char *err, size_t err_len)
{
    char where[48];
    snprintf (where, sizeof where, "configs[%zu]", i);
    const char *base = json_string_value (json_object_get (json_array_get (list, i), "name"));
    if (s_expand (set, base, where, cfgs, err, err_len))
        return -1;
    for (size_t k = 0; k < count; k++)
        origin[k] = i;
    return 0;
}

static int s_parse_configs (const json_t *root, config_t **cfgs_p, uint32_t *n_p,
                            char *err, size_t err_len)
{
    leafset_t defaults;
    json_t *list = NULL;
    if (s_parse_defaults (root, &defaults, err, err_len) != 0
        || s_config_list (root, &list, err, err_len) != 0)
        return -1;
    size_t n_spec = json_array_size (list);
    int rc = -1;
    leafset_t *sets = calloc (n_spec, sizeof *sets);
    size_t *counts = calloc (n_spec, sizeof *counts);
    bool *swept = calloc (n_spec, sizeof *swept);
    config_t *cfgs = NULL;
    size_t *origin = NULL;
    if (!sets || !counts || !swept) {
        err_set (err, err_len, "configs: out of memory");
        goto done;
    }
    /* Read and check every configuration before expanding any, so that a
     * field error is reported before a count error further on. */
    size_t total = 0;
    for (size_t i = 0; i < n_spec; i++) {
        if (s_read_one_config (list, i, &defaults, &sets[i], &swept[i], err, err_len) != 0)
            goto done;
        counts[i] = s_expansion_count (&sets[i]);
        total += counts[i];
        if (total > SPEC_MAX_CONFIGS)
            total = SPEC_MAX_CONFIGS + 1;
    }
    if (total > SPEC_MAX_CONFIGS) {
        err_set (err, err_len, "configs: the sweeps expand to more than %d configurations",
                 SPEC_MAX_CONFIGS);
        goto done;
    }
    cfgs = calloc (total, sizeof *cfgs);
    origin = calloc (total, sizeof *origin);
    if (!cfgs || !origin) {
        err_set (err, err_len, "configs: out of memory");
        goto done;
    }
    for (size_t i = 0, at = 0; i < n_spec; at += counts[i], i++)
        if (s_expand_one (list, i, &sets[i], counts[i], cfgs + at, origin + at,
                          err, err_len) != 0)
            goto done;
    if (s_check_unique_names (cfgs, total, origin, swept, err, err_len))
        goto done;
    *cfgs_p = cfgs;
    *n_p = (uint32_t) total;
    cfgs = NULL;
    rc = 0;
done:
    free (cfgs);
    free (origin);
    free (sets);
    free (counts);
    free (swept);
    return rc;
}

/* ---- the whole spec --------------------------------------------------- */

static int s_parse_document (const json_t *root, study_t *s, char *err, size_t err_len)
{
    char got[96];
    if (!json_is_object (root))
        return err_fail (err, err_len, "study spec: must be a JSON object, got %s",
                     s_describe (root, got, sizeof got));
    if (s_check_keys (root, "", s_root_keys, err, err_len))
        return -1;

    json_t *name = json_object_get (root, "name");
    if (!name)
        return err_fail (err, err_len, "name: missing");
    if (!json_is_string (name) || !s_name_ok (json_string_value (name), NAME_MAX_LEN, false))
        return err_fail (err, err_len, "name: must be a name of 1-%d characters from A-Za-z0-9_.-, got %s",
                     NAME_MAX_LEN, s_describe (name, got, sizeof got));
    snprintf (s->name, sizeof s->name, "%s", json_string_value (name));

    json_int_t v = 0;
    if (s_get_int (root, "", "seed", true, 0, LLONG_MAX, "an integer >= 0",
                 &v, err, err_len))
        return -1;
    s->seed = (uint64_t) v;
    if (s_get_int (root, "", "episodes", true, 1, EPISODES_MAX, "an integer in 1..1000000",
                 &v, err, err_len))
        return -1;
    s->episodes = (uint32_t) v;
    v = UNIT_EPISODES_DEFAULT;
    if (s_get_int (root, "", "unit_episodes", false, 1, UNIT_EPISODES_MAX,
                 "an integer in 1..10000", &v, err, err_len))
        return -1;
    s->unit_episodes = (uint32_t) v;

    if (s_parse_area (root, &s->area_source, err, err_len))
        return -1;
    if (s_parse_events (root, &s->event_names, &s->n_event_names, err, err_len))
        return -1;

    s->ladder_tolerance = LADDER_TOLERANCE_DEFAULT;
    json_t *tol = json_object_get (root, "ladder_tolerance");
    if (tol) {
        if (!json_is_number (tol) || !(json_number_value (tol) > 0)
            || !(json_number_value (tol) < 1))
            return err_fail (err, err_len,
                         "ladder_tolerance: must be a number strictly between 0 and 1, got %s",
                         s_describe (tol, got, sizeof got));
        s->ladder_tolerance = json_number_value (tol);
    }

    if (s_parse_configs (root, &s->configs, &s->n_configs, err, err_len))
        return -1;
    if (s_parse_stopping (root, s, err, err_len) != 0)
        return -1;
    json_t *base = json_object_get (root, "baseline");
    if (base) {
        if (!json_is_string (base) || !json_string_value (base)[0])
            return err_fail (err, err_len, "baseline: must be the name of a configuration, got %s",
                             s_describe (base, got, sizeof got));
        uint32_t k = 0;
        while (k < s->n_configs && strcmp (s->configs[k].name, json_string_value (base)) != 0)
            k++;
        if (k == s->n_configs)
            return err_fail (err, err_len, "baseline: '%s' is not one of the study's "
                             "configurations", json_string_value (base));
        snprintf (s->baseline, sizeof s->baseline, "%s", json_string_value (base));
    }
    if (spec_check_size (s, s->n_event_names, err, err_len) != 0)
        return -1;
    return spec_study_id (s, s->id, sizeof s->id, err, err_len);
}

int spec_check_size (const study_t *s, uint64_t n_events, char *err, size_t err_len)
{
    uint64_t pairs = n_events * s->n_configs; /* both far below 2^32 */
    uint64_t episodes = pairs * s->episodes;
    uint64_t per = s->unit_episodes ? s->unit_episodes : 1;
    uint64_t units = pairs * ((s->episodes + per - 1) / per);
    if (episodes > SPEC_MAX_STUDY_EPISODES)
        return err_fail (err, err_len,
                         "the study has %llu episodes (%llu events x %u configurations x %u "
                         "episodes); at most %llu", (unsigned long long) episodes,
                         (unsigned long long) n_events, s->n_configs, s->episodes,
                         (unsigned long long) SPEC_MAX_STUDY_EPISODES);
    if (units > SPEC_MAX_STUDY_UNITS)
        return err_fail (err, err_len,
                         "the study has %llu work units (unit_episodes %u); at most %llu: "
                         "raise unit_episodes", (unsigned long long) units, s->unit_episodes,
                         (unsigned long long) SPEC_MAX_STUDY_UNITS);
    return 0;
}

int spec_parse_string (const char *json_text, study_t *out, char *err, size_t err_len)
{
    memset (out, 0, sizeof *out);
    if (!json_text)
        return err_fail (err, err_len, "study spec: no text given");
    json_error_t jerr;
    json_t *root = json_loads (json_text, JSON_REJECT_DUPLICATES, &jerr);
    if (!root)
        return err_fail (err, err_len, "line %d, column %d: %s", jerr.line, jerr.column, jerr.text);
    study_t s;
    memset (&s, 0, sizeof s);
    int rc = s_parse_document (root, &s, err, err_len);
    json_decref (root);
    if (rc) {
        study_clear (&s);
        return -1;
    }
    *out = s;
    return 0;
}

/* file_read's messages ("cannot open PATH: why") in this module's form,
 * which leads with the path like every other spec error
 * ("PATH: cannot open: why", "PATH: out of memory"). */
static int s_file_error (const char *path, const char *msg, char *err, size_t err_len)
{
    static const char *const verbs[] = {"cannot open", "cannot read"};
    size_t pn = strlen (path);
    for (size_t i = 0; i < sizeof verbs / sizeof verbs[0]; i++) {
        size_t vn = strlen (verbs[i]);
        if (strncmp (msg, verbs[i], vn) != 0 || msg[vn] != ' '
            || strncmp (msg + vn + 1, path, pn) != 0 || strncmp (msg + vn + 1 + pn, ": ", 2) != 0)
            continue;
        const char *why = msg + vn + 1 + pn + 2;
        if (strcmp (why, "out of memory") == 0)
            return err_fail (err, err_len, "%s: out of memory", path);
        return err_fail (err, err_len, "%s: %s: %s", path, verbs[i], why);
    }
    return err_fail (err, err_len, "%s: %s", path, msg);
}

int spec_load_file (const char *path, study_t *out, char *err, size_t err_len)
{
    memset (out, 0, sizeof *out);
    if (!path)
        return err_fail (err, err_len, "study spec: no path given");
    /* Refused before reading when the size is known, after when not (a pipe). */
    struct stat st;
    bool too_large = stat (path, &st) == 0 && S_ISREG (st.st_mode)
                     && (uint64_t) st.st_size > SPEC_MAX_FILE_BYTES;
    char ferr[1024];
    size_t len = 0;
    char *text = too_large ? NULL : file_read (path, &len, ferr, sizeof ferr);
    if (!too_large && !text)
        return s_file_error (path, ferr, err, err_len);
    if (too_large || len > SPEC_MAX_FILE_BYTES) {
        free (text);
        return err_fail (err, err_len, "%s: larger than %u bytes; not a study spec",
                         path, SPEC_MAX_FILE_BYTES);
    }
    if (strlen (text) != len) {
        free (text);
        return err_fail (err, err_len, "%s: contains a NUL byte; not a JSON text", path);
    }
    char inner[1024];
    int rc = spec_parse_string (text, out, inner, sizeof inner);
    free (text);
    if (rc)
        return err_fail (err, err_len, "%s: %s", path, inner);
    return 0;
}

/* ---- canonical form and id -------------------------------------------- */

/* json_real refuses NaN and infinities; *ok records any refusal so that
 * the document is checked once at the end. */
static json_t *s_real_or_flag (double x, bool *ok)
{
    json_t *r = json_real (x);
    if (!r)
        *ok = false;
    return r;
}

static json_t *s_config_json (const config_t *c, bool *ok)
{
    json_t *frag = json_object ();
    for (int k = 0; k < KIND_COUNT; k++) {
        json_object_set_new (frag, s_kind_keys[k], json_pack ("{s:o*,s:o*}",
                             "theta", s_real_or_flag (c->kind[k].theta, ok),
                             "beta", s_real_or_flag (c->kind[k].beta, ok)));
    }
    const char *pol = policy_name (c->policy);
    const char *rs = repair_start_name (c->repair_start);
    if (!pol || !rs)
        *ok = false;
    json_t *j = json_pack (
        "{s:s, s:o*, s:o*, s:o*, s:o*, s:b, s:I, s:[o*,o*], s:o*, s:s, "
        "s:{s:o*,s:o*,s:o*,s:o*}, s:s, s:o*}",
        "name", c->name,
        "fragility_factor", s_real_or_flag (c->fragility_factor, ok),
        "fragility", frag,
        "k_v", s_real_or_flag (c->k_v, ok),
        "l_ref", s_real_or_flag (c->l_ref, ok),
        "services_overhead", (int) c->services_overhead,
        "crews", (json_int_t) c->crews,
        "repair_hours", s_real_or_flag (c->repair_min_h, ok), s_real_or_flag (c->repair_max_h, ok),
        "speed_kmh", s_real_or_flag (c->speed_kmh, ok),
        "policy", pol ? pol : "?",
        "hybrid", "w_c", s_real_or_flag (c->w_c, ok), "w_b", s_real_or_flag (c->w_b, ok),
        "w_d", s_real_or_flag (c->w_d, ok), "backlog_ramp_h", s_real_or_flag (c->backlog_ramp_h, ok),
        "repair_start", rs ? rs : "?",
        "safety_gust", s_real_or_flag (c->safety_gust, ok));
    /* The flood settings are always part of the canonical form, enabled or
     * not, so a study's id is a pure function of its resolved settings. */
    json_t *flood = json_pack (
        "{s:b, s:o*, s:o*, s:o*, s:[o*,o*], s:o*, s:[o*,o*]}",
        "enabled", (int) c->flood,
        "delay_h", s_real_or_flag (c->flood_delay_h, ok),
        "front_min_m", s_real_or_flag (c->front_min_m, ok),
        "front_extra_m", s_real_or_flag (c->front_extra_m, ok),
        "grow_m", s_real_or_flag (c->grow_min_m, ok), s_real_or_flag (c->grow_max_m, ok),
        "r_max_m", s_real_or_flag (c->r_max_m, ok),
        "shrink_m", s_real_or_flag (c->shrink_min_m, ok), s_real_or_flag (c->shrink_max_m, ok));
    if (!j || !flood) {
        json_decref (flood);
        *ok = false;
    } else if (json_object_set_new (j, "flood", flood) != 0)
        *ok = false;
    return j;
}

/* A distribution as the spec writes it, {"lognormal": {"median": m,
 * "sigma": s}}, reals exact. */
static json_t *s_dist_json (const dist_t *d, bool *ok)
{
    json_t *params = json_object ();
    for (int i = 0; i < dist_n_params ((int) d->kind); i++)
        if (!params || json_object_set_new (params, dist_param_name ((int) d->kind, i),
                                            s_real_or_flag (d->p[i], ok)) != 0)
            *ok = false;
    const char *name = dist_name ((int) d->kind);
    json_t *j = name && params ? json_pack ("{s:o}", name, params) : NULL;
    if (!j) {
        if (!name)
            json_decref (params);
        *ok = false;
    }
    return j;
}

/* Puts value (a new reference, taken) at the dotted path of obj, whose
 * objects on the way exist ("fragility.primary.theta"). */
static void s_set_path (json_t *obj, const char *path, json_t *value, bool *ok)
{
    char key[64];
    const char *dot;
    while (obj && (dot = strchr (path, '.')) != NULL) {
        snprintf (key, sizeof key, "%.*s", (int) (dot - path), path);
        obj = json_object_get (obj, key);
        path = dot + 1;
    }
    if (!obj || !value || json_object_set_new (obj, path, value) != 0)
        *ok = false;
}

/* s_config_json's configuration with its distributions in place of the
 * medians its fields hold; a configuration without any is unchanged, so
 * studies without parameter uncertainty keep their ids. */
static json_t *s_config_json_dists (const config_t *c, bool *ok)
{
    json_t *j = s_config_json (c, ok);
    for (int p = 0; j && p < PARAM_COUNT; p++)
        if (c->dist[p].kind != DIST_NONE)
            s_set_path (j, param_name (p), s_dist_json (&c->dist[p], ok), ok);
    return j;
}

char *spec_canonical_json (const study_t *s, char *err, size_t err_len)
{
    bool ok = true;
    json_t *events = json_array ();
    for (uint32_t i = 0; i < s->n_event_names; i++)
        json_array_append_new (events, json_string (s->event_names[i]));
    json_t *configs = json_array ();
    for (uint32_t i = 0; i < s->n_configs; i++) {
        json_t *c = s_config_json_dists (&s->configs[i], &ok);
        if (c)
            json_array_append_new (configs, c);
    }
    /* Seeds above 2^63 - 1 cannot come from a parsed spec (JSON integers
     * are int64 in jansson); a study built in code keeps its bits. */
    /* An imported area is named, not generated: its canonical form is the
     * name alone, so studies on different stored areas get different ids. */
    json_t *area = strcmp (s->area_source.generator, "database") == 0
                       ? json_pack ("{s:s,s:s}", "generator", s->area_source.generator,
                                    "name", s->area_source.name)
                       : json_pack ("{s:s,s:s,s:I}", "generator", s->area_source.generator,
                                    "preset", s->area_source.preset,
                                    "seed", (json_int_t) s->area_source.seed);
    json_t *doc = json_pack (
        "{s:s, s:I, s:I, s:I, s:o, s:o, s:o*, s:o}",
        "name", s->name,
        "seed", (json_int_t) s->seed,
        "episodes", (json_int_t) s->episodes,
        "unit_episodes", (json_int_t) s->unit_episodes,
        "area", area,
        "events", events,
        "ladder_tolerance", s_real_or_flag (s->ladder_tolerance, &ok),
        "configs", configs);
    /* Only when given, so that studies without one keep their ids. */
    if (doc && s->baseline[0])
        json_object_set_new (doc, "baseline", json_string (s->baseline));
    if (doc && s->stopping.on) {
        json_t *ms = json_array ();
        static const char *names[3] = {"peak", "duration", "auc"};
        for (int m = 0; m < 3; m++)
            if (s->stopping.metrics & (1u << m))
                json_array_append_new (ms, json_string (names[m]));
        json_object_set_new (doc, "stopping",
                             json_pack ("{s:o, s:o, s:I, s:I}", "rel_half_width",
                                        s_real_or_flag (s->stopping.rel_half_width, &ok),
                                        "metrics", ms, "min", (json_int_t) s->stopping.min,
                                        "max", (json_int_t) s->stopping.max));
    }
    char *text = NULL;
    if (doc && ok)
        text = json_dumps (doc, JSON_SORT_KEYS | JSON_COMPACT);
    json_decref (doc);
    if (!text)
        err_fail (err, err_len, "study %s: cannot be written as JSON (a value that is not a "
              "finite number, a bad enum, or out of memory)", s->name);
    return text;
}

int spec_study_id (const study_t *s, char *id, size_t id_len, char *err, size_t err_len)
{
    char *text = spec_canonical_json (s, err, err_len);
    if (!text)
        return -1;
    unsigned char md[EVP_MAX_MD_SIZE];
    unsigned int md_len = 0;
    int ok = EVP_Digest (text, strlen (text), md, &md_len, EVP_sha256 (), NULL);
    free (text);
    if (!ok || md_len < 6)
        return err_fail (err, err_len, "study %s: SHA-256 failed", s->name);
    int n = snprintf (id, id_len, "%s-%02x%02x%02x%02x%02x%02x", s->name,
                      md[0], md[1], md[2], md[3], md[4], md[5]);
    if (n < 0 || (size_t) n >= id_len)
        return err_fail (err, err_len, "study %s: id buffer too small", s->name);
    return 0;
}
