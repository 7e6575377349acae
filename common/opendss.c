/*
 * opendss.c - turns an OpenDSS circuit into a study area (opendss.h).
 *
 * Two phases. Reading interprets the commands dss_parse.c hands out and
 * keeps, per class the model needs (Line, LineCode, LineGeometry,
 * Transformer, XfmrCode, Load, the circuit's Vsource, SwtControl), the few
 * properties that matter for resilience: buses, length and units, phases,
 * overhead/underground evidence, winding voltages, customer counts, enabled
 * and open states. Building then joins elements into components between
 * buses, gives coordinate-less buses behind switches and transformers the
 * coordinates of their other side, merges parallel elements, opens loops,
 * orients the tree by breadth-first search from the source bus and fills
 * the area. docs/import-opendss.md states every rule for analysts.
 */
#include "opendss.h"
#include "dss_parse.h"

#include <ctype.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#define NONE UINT32_MAX
#define MAX_WDG 8

/* ---- small hash map: lower-case string -> index ------------------------- */

typedef struct {
    char **keys;
    uint32_t *vals;
    uint32_t cap, n;
} hmap_t;

static uint64_t s_hash (const char *s)
{
    uint64_t h = 1469598103934665603ULL;
    for (; *s; s++)
        h = (h ^ (unsigned char) *s) * 1099511628211ULL;
    return h;
}

static void hmap_free (hmap_t *m)
{
    for (uint32_t i = 0; i < m->cap; i++)
        free (m->keys[i]);
    free (m->keys);
    free (m->vals);
    memset (m, 0, sizeof *m);
}

static uint32_t hmap_get (const hmap_t *m, const char *key)
{
    if (!m->cap)
        return NONE;
    uint32_t i = (uint32_t) (s_hash (key) & (m->cap - 1));
    while (m->keys[i]) {
        if (strcmp (m->keys[i], key) == 0)
            return m->vals[i];
        i = (i + 1) & (m->cap - 1);
    }
    return NONE;
}

static int hmap_put (hmap_t *m, const char *key, uint32_t val)
{
    if ((m->n + 1) * 2 > m->cap) {
        uint32_t cap = m->cap ? m->cap * 2 : 64;
        char **keys = calloc (cap, sizeof *keys);
        uint32_t *vals = calloc (cap, sizeof *vals);
        if (!keys || !vals) {
            free (keys);
            free (vals);
            return -1;
        }
        for (uint32_t i = 0; i < m->cap; i++)
            if (m->keys[i]) {
                uint32_t j = (uint32_t) (s_hash (m->keys[i]) & (cap - 1));
                while (keys[j])
                    j = (j + 1) & (cap - 1);
                keys[j] = m->keys[i];
                vals[j] = m->vals[i];
            }
        free (m->keys);
        free (m->vals);
        m->keys = keys;
        m->vals = vals;
        m->cap = cap;
    }
    uint32_t i = (uint32_t) (s_hash (key) & (m->cap - 1));
    while (m->keys[i]) {
        if (strcmp (m->keys[i], key) == 0) {
            m->vals[i] = val;
            return 0;
        }
        i = (i + 1) & (m->cap - 1);
    }
    m->keys[i] = strdup (key);
    if (!m->keys[i])
        return -1;
    m->vals[i] = val;
    m->n++;
    return 0;
}

/* ---- the model read from the files ------------------------------------- */

typedef struct {
    const char *file;
    int line;
} where_t;

typedef struct {
    char *name; /* lower case, for messages */
    double x, y;
    int has_xy, inherited, referenced;
} bus_t;

typedef struct {
    char *label; /* "Line.L12" as written */
    where_t at;
    double unit_m;     /* 0 when none */
    double c_per_unit; /* positive-sequence or self capacitance, nF per unit; < 0 unknown */
    int ug;            /* -1 unknown, 0 overhead, 1 underground */
    int nphases;
} linecode_t;

typedef struct {
    char *label;
    where_t at;
    int ug;
} geometry_t;

typedef struct {
    char *label;
    where_t at;
    uint32_t bus[2];
    int node_phases[2]; /* nonzero node digits in the bus spec, 0 when none given */
    int phases;         /* 0 when not given */
    double length;
    int has_length;
    double unit_m;
    int has_units;
    char *linecode, *geometry;
    int ug;
    int is_switch, enabled, open, service_file;
} line_t;

typedef struct {
    char *label;
    where_t at;
    int nw, active_w, phases, enabled, open;
    uint32_t bus[MAX_WDG];
    double kv[MAX_WDG];
} xfmr_t;

typedef struct {
    char *label;
    where_t at;
    uint32_t bus;
    double numcust;
    int enabled;
} load_t;

typedef struct {
    char *label;
    where_t at;
    char *obj; /* switched object, lower case "line.x" */
    int normal, state, action; /* -1 unset, 0 closed, 1 open */
    int enabled;
} swt_t;

typedef struct {
    void *items;
    size_t size;
    uint32_t n, cap;
    hmap_t map;
} table_t;

enum {
    C_NONE = 0, C_IGNORED, C_LINE, C_LINECODE, C_GEOMETRY, C_XFMR, C_XFMRCODE, C_LOAD,
    C_CIRCUIT, C_SWT
};

typedef struct {
    const opendss_opts_t *opts;
    opendss_report_t *rep;
    char **pool;
    size_t n_pool, cap_pool;
    bus_t *bus;
    uint32_t n_bus, cap_bus;
    hmap_t bus_map;
    table_t lines, codes, geoms, xfmrs, xcodes, loads, swts;
    int has_circuit;
    char *circ_label;
    where_t circ_at;
    uint32_t circ_bus;
    double circ_kv;
    char circ_name[64];
    int act_cls;   /* class of the element ~ lines continue */
    uint32_t act_idx;
    int act_pos;   /* index of the last property set, for positional values */
    int coords_given;
} model_t;

static void s_warn (model_t *m, const char *fmt, ...) __attribute__ ((format (printf, 2, 3)));
static void s_warn (model_t *m, const char *fmt, ...)
{
    opendss_report_t *r = m->rep;
    if (r->n_warnings < OPENDSS_MAX_WARNINGS) {
        va_list ap;
        va_start (ap, fmt);
        vsnprintf (r->warning[r->n_warnings], sizeof r->warning[0], fmt, ap);
        va_end (ap);
    }
    r->n_warnings++;
}

static char *s_keep (model_t *m, const char *s)
{
    if (m->n_pool == m->cap_pool) {
        size_t cap = m->cap_pool ? m->cap_pool * 2 : 256;
        char **np = realloc (m->pool, cap * sizeof *np);
        if (!np)
            return NULL;
        m->pool = np;
        m->cap_pool = cap;
    }
    char *c = strdup (s);
    if (c)
        m->pool[m->n_pool++] = c;
    return c;
}

static void s_lower (char *dst, size_t len, const char *src)
{
    size_t i = 0;
    for (; src[i] && i + 1 < len; i++)
        dst[i] = (char) tolower ((unsigned char) src[i]);
    dst[i] = '\0';
}

/* Adds (or, for a name defined again, resets) an item; returns its index or
 * NONE when out of memory. *redefined tells which. */
static uint32_t s_tab_new (table_t *t, const char *key, int *redefined)
{
    uint32_t idx = hmap_get (&t->map, key);
    *redefined = idx != NONE;
    if (idx == NONE) {
        if (t->n == t->cap) {
            uint32_t cap = t->cap ? t->cap * 2 : 64;
            void *ni = realloc (t->items, (size_t) cap * t->size);
            if (!ni)
                return NONE;
            t->items = ni;
            t->cap = cap;
        }
        idx = t->n++;
        if (hmap_put (&t->map, key, idx) != 0)
            return NONE;
    }
    memset ((char *) t->items + (size_t) idx * t->size, 0, t->size);
    return idx;
}

#define ITEM(t, type, i) (&((type *) (t).items)[i])

static void s_tab_free (table_t *t)
{
    free (t->items);
    hmap_free (&t->map);
    size_t size = t->size;
    memset (t, 0, sizeof *t);
    t->size = size;
}

static void s_model_free (model_t *m)
{
    for (size_t i = 0; i < m->n_pool; i++)
        free (m->pool[i]);
    free (m->pool);
    m->pool = NULL;
    m->n_pool = m->cap_pool = 0;
    free (m->bus);
    m->bus = NULL;
    m->n_bus = m->cap_bus = 0;
    hmap_free (&m->bus_map);
    s_tab_free (&m->lines);
    s_tab_free (&m->codes);
    s_tab_free (&m->geoms);
    s_tab_free (&m->xfmrs);
    s_tab_free (&m->xcodes);
    s_tab_free (&m->loads);
    s_tab_free (&m->swts);
    m->has_circuit = 0;
    m->act_cls = C_NONE;
    m->coords_given = 0;
}

static void s_model_init (model_t *m, const opendss_opts_t *opts, opendss_report_t *rep)
{
    memset (m, 0, sizeof *m);
    m->opts = opts;
    m->rep = rep;
    m->lines.size = sizeof (line_t);
    m->codes.size = sizeof (linecode_t);
    m->geoms.size = sizeof (geometry_t);
    m->xfmrs.size = sizeof (xfmr_t);
    m->xcodes.size = sizeof (xfmr_t);
    m->loads.size = sizeof (load_t);
    m->swts.size = sizeof (swt_t);
}

/* Bus index of a bus spec ("650.1.2.3" -> bus "650"), created on first use.
 * *phases gets the number of nonzero node digits after the name. */
static uint32_t s_bus (model_t *m, const char *spec, int *phases)
{
    char key[256];
    size_t i = 0;
    while (spec[i] && spec[i] != '.' && i + 1 < sizeof key) {
        key[i] = (char) tolower ((unsigned char) spec[i]);
        i++;
    }
    key[i] = '\0';
    int ph = 0;
    for (const char *p = spec + i; *p; p++)
        if (*p >= '1' && *p <= '9')
            ph++;
    if (phases)
        *phases = ph;
    if (!key[0])
        return NONE;
    uint32_t idx = hmap_get (&m->bus_map, key);
    if (idx != NONE)
        return idx;
    if (m->n_bus == m->cap_bus) {
        uint32_t cap = m->cap_bus ? m->cap_bus * 2 : 256;
        bus_t *nb = realloc (m->bus, cap * sizeof *nb);
        if (!nb)
            return NONE;
        m->bus = nb;
        m->cap_bus = cap;
    }
    bus_t *b = &m->bus[m->n_bus];
    memset (b, 0, sizeof *b);
    b->name = s_keep (m, key);
    if (!b->name || hmap_put (&m->bus_map, key, m->n_bus) != 0)
        return NONE;
    return m->n_bus++;
}

/* ---- values ------------------------------------------------------------ */

/* OpenDSS's in-line RPN: "(8 1000 /)" is 0.008. */
static int s_rpn (const char *text, double *out)
{
    double st[32];
    int sp = 0;
    char buf[256];
    snprintf (buf, sizeof buf, "%s", text);
    for (char *tok = strtok (buf, " \t,"); tok; tok = strtok (NULL, " \t,")) {
        char *end;
        double v = strtod (tok, &end);
        if (end != tok && *end == '\0') {
            if (sp == 32)
                return -1;
            st[sp++] = v;
            continue;
        }
        if (strlen (tok) == 1 && strchr ("+-*/^", tok[0])) {
            if (sp < 2)
                return -1;
            double b = st[--sp], a = st[--sp];
            switch (tok[0]) {
            case '+': v = a + b; break;
            case '-': v = a - b; break;
            case '*': v = a * b; break;
            case '/': v = a / b; break;
            default: v = pow (a, b); break;
            }
            st[sp++] = v;
        } else if (strcasecmp (tok, "sqrt") == 0 && sp >= 1)
            st[sp - 1] = sqrt (st[sp - 1]);
        else if (strcasecmp (tok, "sqr") == 0 && sp >= 1)
            st[sp - 1] = st[sp - 1] * st[sp - 1];
        else
            return -1;
    }
    if (sp != 1 || !isfinite (st[0]))
        return -1;
    *out = st[sp - 1];
    return 0;
}

static int s_num (const dss_param_t *p, double *out)
{
    if ((p->group == '(' || p->group == '{') && s_rpn (p->value, out) == 0)
        return 0;
    const char *s = p->value;
    while (*s == ' ' || *s == '\t')
        s++;
    char *end;
    double v = strtod (s, &end);
    if (end == s || !isfinite (v))
        return -1;
    while (*end == ' ' || *end == '\t')
        end++;
    /* An array's first element is its value ("[236]", "[0.1 | ...]"). */
    if (*end && !(p->group && (*end == '|' || *end == ',' || isdigit ((unsigned char) *end)
                               || *end == '-' || *end == '.')))
        return -1;
    *out = v;
    return 0;
}

static int s_bool (const char *v)
{
    char c = (char) tolower ((unsigned char) v[0]);
    if (c == 'y' || c == 't' || c == '1')
        return 1;
    if (c == 'n' || c == 'f' || c == '0')
        return 0;
    return -1;
}

/* Metres per OpenDSS length unit; 0 for "none", -1 when unknown. */
static double s_unit_m (const char *u)
{
    static const struct { const char *name; double m; } units[] = {
        {"none", 0.0}, {"mi", 1609.344}, {"mile", 1609.344}, {"miles", 1609.344},
        {"kft", 304.8}, {"km", 1000.0}, {"m", 1.0}, {"meter", 1.0}, {"meters", 1.0},
        {"metre", 1.0}, {"ft", 0.3048}, {"feet", 0.3048}, {"foot", 0.3048}, {"in", 0.0254},
        {"inch", 0.0254}, {"cm", 0.01}, {"mm", 0.001}};
    for (size_t i = 0; i < sizeof units / sizeof units[0]; i++)
        if (strcasecmp (u, units[i].name) == 0)
            return units[i].m;
    return -1.0;
}

/* Overhead/underground from a name such as "OH-3X_477AAC" or "UG-1C1/0ALURD":
 * its alphanumeric words, see docs/import-opendss.md. */
static int s_ug_from_name (const char *name)
{
    char w[64];
    const char *p = name;
    int verdict = -1;
    while (*p) {
        while (*p && !isalnum ((unsigned char) *p))
            p++;
        size_t n = 0;
        while (*p && isalnum ((unsigned char) *p)) {
            if (n + 1 < sizeof w)
                w[n++] = (char) tolower ((unsigned char) *p);
            p++;
        }
        w[n] = '\0';
        if (!n)
            continue;
        if (strncmp (w, "ug", 2) == 0 || strncmp (w, "urd", 3) == 0 || strcmp (w, "cn") == 0
            || strcmp (w, "ts") == 0 || strstr (w, "cable") || strstr (w, "underground"))
            return 1;
        if (strcmp (w, "oh") == 0 || strncmp (w, "ohd", 3) == 0 || strstr (w, "overhead"))
            verdict = 0;
    }
    return verdict;
}

static int s_ug_from_linetype (const char *v)
{
    if (strncasecmp (v, "ug", 2) == 0)
        return 1;
    if (strcasecmp (v, "oh") == 0)
        return 0;
    return -1;
}

/* ---- classes and properties -------------------------------------------- */

static const char *const s_line_props[] = {
    "bus1", "bus2", "linecode", "length", "phases", "r1", "x1", "r0", "x0", "c1", "c0",
    "rmatrix", "xmatrix", "cmatrix", "switch", "rg", "xg", "rho", "geometry", "units",
    "spacing", "wires", "earthmodel", "cncables", "tscables", "b1", "b0", "seasons", "ratings",
    "linetype", "normamps", "emergamps", "faultrate", "pctperm", "repair", "basefreq",
    "enabled", "like", NULL};
static const char *const s_code_props[] = {
    "nphases", "r1", "x1", "r0", "x0", "c1", "c0", "units", "rmatrix", "xmatrix", "cmatrix",
    "basefreq", "normamps", "emergamps", "faultrate", "pctperm", "repair", "kron", "rg", "xg",
    "rho", "neutral", "b1", "b0", "seasons", "ratings", "linetype", "like", NULL};
static const char *const s_geom_props[] = {
    "nconds", "nphases", "cond", "wire", "x", "h", "units", "normamps", "emergamps", "reduce",
    "spacing", "wires", "cncable", "tscable", "cncables", "tscables", "seasons", "ratings",
    "linetype", "like", NULL};
static const char *const s_xfmr_props[] = {
    "phases", "windings", "wdg", "bus", "conn", "kv", "kva", "tap", "%r", "rneut", "xneut",
    "buses", "conns", "kvs", "kvas", "taps", "xhl", "xht", "xlt", "xscarray", "thermal", "n",
    "m", "flrise", "hsrise", "%loadloss", "%noloadloss", "normhkva", "emerghkva", "sub",
    "maxtap", "mintap", "numtaps", "subname", "%imag", "ppm_antifloat", "%rs", "bank",
    "xfmrcode", "xrconst", "x12", "x13", "x23", "leadlag", "wdgcurrents", "core", "rdcohms",
    "seasons", "ratings", "normamps", "emergamps", "faultrate", "pctperm", "repair",
    "basefreq", "enabled", "like", NULL};
static const char *const s_xcode_props[] = {
    "phases", "windings", "wdg", "conn", "kv", "kva", "tap", "%r", "rneut", "xneut", "conns",
    "kvs", "kvas", "taps", "xhl", "xht", "xlt", "xscarray", "thermal", "n", "m", "flrise",
    "hsrise", "%loadloss", "%noloadloss", "normhkva", "emerghkva", "maxtap", "mintap",
    "numtaps", "%imag", "ppm_antifloat", "%rs", "x12", "x13", "x23", "rdcohms", "seasons",
    "ratings", "like", NULL};
static const char *const s_load_props[] = {
    "phases", "bus1", "kv", "kw", "pf", "model", "yearly", "daily", "duty", "growth", "conn",
    "kvar", "rneut", "xneut", "status", "class", "vminpu", "vmaxpu", "vminnorm", "vminemerg",
    "xfkva", "allocationfactor", "kva", "%mean", "%stddev", "cvrwatts", "cvrvars", "kwh",
    "kwhdays", "cfactor", "cvrcurve", "numcust", "zipv", "%seriesrl", "relweight", "vlowpu",
    "puxharm", "xrharm", "spectrum", "basefreq", "enabled", "like", NULL};
static const char *const s_circ_props[] = {
    "bus1", "basekv", "pu", "angle", "frequency", "phases", "mvasc3", "mvasc1", "x1r1",
    "x0r0", "isc3", "isc1", "r1", "x1", "r0", "x0", "scantype", "sequence", "bus2", "z1",
    "z0", "z2", "puz1", "puz0", "puz2", "basemva", "yearly", "daily", "duty", "model", "puzideal",
    "spectrum", "basefreq", "enabled", "like", NULL};
static const char *const s_swt_props[] = {
    "switchedobj", "switchedterm", "action", "lock", "delay", "normal", "state", "reset",
    "basefreq", "enabled", "like", NULL};

/* OpenDSS classes the model has no use for: their definitions are read and
 * skipped. A class in neither list is an error. */
static const char *const s_ignored_classes[] = {
    "capacitor", "capcontrol", "regcontrol", "reactor", "fuse", "recloser", "relay",
    "energymeter", "monitor", "sensor", "loadshape", "growthshape", "tcc_curve", "spectrum",
    "pvsystem", "pvsystem2", "storage", "storage2", "storagecontroller", "storagecontroller2",
    "generator", "gendispatcher", "invcontrol", "invcontrol2", "expcontrol", "gicline",
    "gictransformer", "gicsource", "isource", "fault", "priceshape", "xycurve", "tshape",
    "upfc", "upfccontrol", "espvlcontrol", "indmach012", "vccs", "linespacing", "wiredata",
    "cndata", "tsdata", "fmonitor", "generic5", "dynamicexp", "autotrans", "wiredata",
    "gicsource", "vsconverter", "groupcontrol", NULL};

static int s_in_list (const char *const *list, const char *w)
{
    for (int i = 0; list[i]; i++)
        if (strcmp (list[i], w) == 0)
            return i;
    return -1;
}

static int s_class (const char *cls)
{
    if (strcmp (cls, "line") == 0)
        return C_LINE;
    if (strcmp (cls, "linecode") == 0)
        return C_LINECODE;
    if (strcmp (cls, "linegeometry") == 0)
        return C_GEOMETRY;
    if (strcmp (cls, "transformer") == 0)
        return C_XFMR;
    if (strcmp (cls, "xfmrcode") == 0)
        return C_XFMRCODE;
    if (strcmp (cls, "load") == 0)
        return C_LOAD;
    if (strcmp (cls, "circuit") == 0 || strcmp (cls, "vsource") == 0)
        return C_CIRCUIT;
    if (strcmp (cls, "swtcontrol") == 0)
        return C_SWT;
    if (s_in_list (s_ignored_classes, cls) >= 0)
        return C_IGNORED;
    return C_NONE;
}

static const char *const *s_props_of (int cls)
{
    switch (cls) {
    case C_LINE: return s_line_props;
    case C_LINECODE: return s_code_props;
    case C_GEOMETRY: return s_geom_props;
    case C_XFMR: return s_xfmr_props;
    case C_XFMRCODE: return s_xcode_props;
    case C_LOAD: return s_load_props;
    case C_CIRCUIT: return s_circ_props;
    case C_SWT: return s_swt_props;
    default: return NULL;
    }
}

/* Property index as OpenDSS matches names: exact, else the first property
 * the name abbreviates (at least three letters, or "bus" for "bus1"). */
static int s_prop_index (const char *const *list, const char *name)
{
    int k = s_in_list (list, name);
    if (k >= 0)
        return k;
    size_t n = strlen (name);
    if (n < 3)
        return -1;
    for (int i = 0; list[i]; i++)
        if (strncmp (list[i], name, n) == 0)
            return i;
    return -1;
}

/* Splits "Class.Name" (lower-cases the class into cls). -1 without a dot. */
static int s_split_ref (const char *ref, char *cls, size_t cls_len, const char **name)
{
    const char *dot = strchr (ref, '.');
    if (!dot || dot == ref || !dot[1])
        return -1;
    size_t n = (size_t) (dot - ref);
    if (n >= cls_len)
        n = cls_len - 1;
    for (size_t i = 0; i < n; i++)
        cls[i] = (char) tolower ((unsigned char) ref[i]);
    cls[n] = '\0';
    *name = dot + 1;
    return 0;
}

static table_t *s_table (model_t *m, int cls)
{
    switch (cls) {
    case C_LINE: return &m->lines;
    case C_LINECODE: return &m->codes;
    case C_GEOMETRY: return &m->geoms;
    case C_XFMR: return &m->xfmrs;
    case C_XFMRCODE: return &m->xcodes;
    case C_LOAD: return &m->loads;
    case C_SWT: return &m->swts;
    default: return NULL;
    }
}

/* Fills arr from a list value "[a b c]" / "(a, b)"; returns the count. */
static int s_split_list (const char *v, char out[][128], int max)
{
    int n = 0;
    const char *p = v;
    while (*p && n < max) {
        while (*p && (*p == ' ' || *p == '\t' || *p == ',' || *p == '|'))
            p++;
        if (!*p)
            break;
        size_t k = 0;
        while (*p && *p != ' ' && *p != '\t' && *p != ',' && *p != '|') {
            if (k + 1 < 128)
                out[n][k++] = *p;
            p++;
        }
        out[n][k] = '\0';
        n++;
    }
    return n;
}

/* ---- applying properties ----------------------------------------------- */

#define FAIL(...) \
    do { \
        char msg_[512]; \
        snprintf (msg_, sizeof msg_, __VA_ARGS__); \
        snprintf (err, err_len, "%s:%d: %s: %s", cmd->file, cmd->line, label, msg_); \
        return -1; \
    } while (0)

#define NUM(var) \
    do { \
        if (s_num (p, &(var)) != 0) \
            FAIL ("%s='%s' is not a number", pname, p->value); \
    } while (0)

#define BOOL(var) \
    do { \
        int b_ = s_bool (p->value); \
        if (b_ < 0) \
            FAIL ("%s='%s' is not yes/no", pname, p->value); \
        (var) = b_; \
    } while (0)

static int s_apply_line (model_t *m, uint32_t idx, const char *pname, const dss_param_t *p,
                         const dss_cmd_t *cmd, char *err, size_t err_len)
{
    line_t *l = ITEM (m->lines, line_t, idx);
    const char *label = l->label;
    if (strcmp (pname, "bus1") == 0 || strcmp (pname, "bus2") == 0) {
        int k = pname[3] - '1';
        uint32_t b = s_bus (m, p->value, &l->node_phases[k]);
        if (b == NONE)
            FAIL ("%s='%s' is not a bus name", pname, p->value);
        l = ITEM (m->lines, line_t, idx);
        l->bus[k] = b;
    } else if (strcmp (pname, "linecode") == 0) {
        char key[256];
        s_lower (key, sizeof key, p->value);
        l->linecode = s_keep (m, key);
    } else if (strcmp (pname, "geometry") == 0) {
        char key[256];
        s_lower (key, sizeof key, p->value);
        l->geometry = s_keep (m, key);
    } else if (strcmp (pname, "length") == 0) {
        NUM (l->length);
        if (l->length < 0)
            FAIL ("length=%s is negative", p->value);
        l->has_length = 1;
    } else if (strcmp (pname, "units") == 0) {
        double u = s_unit_m (p->value);
        if (u < 0)
            FAIL ("units='%s' is not a length unit (none, mi, kft, km, m, ft, in, cm, mm)",
                  p->value);
        l->unit_m = u;
        l->has_units = u > 0;
    } else if (strcmp (pname, "phases") == 0) {
        double v;
        NUM (v);
        if (v < 1 || v > 16)
            FAIL ("phases=%s is out of range", p->value);
        l->phases = (int) v;
    } else if (strcmp (pname, "switch") == 0) {
        BOOL (l->is_switch);
    } else if (strcmp (pname, "enabled") == 0) {
        BOOL (l->enabled);
    } else if (strcmp (pname, "linetype") == 0) {
        int u = s_ug_from_linetype (p->value);
        if (u >= 0)
            l->ug = u;
    } else if (strcmp (pname, "wires") == 0) {
        if (l->ug < 0)
            l->ug = 0;
    } else if (strcmp (pname, "cncables") == 0 || strcmp (pname, "tscables") == 0) {
        l->ug = 1;
    } else if (strcmp (pname, "like") == 0) {
        char key[256];
        s_lower (key, sizeof key, p->value);
        uint32_t o = hmap_get (&m->lines.map, key);
        if (o == NONE)
            FAIL ("like='%s': no such line defined before", p->value);
        line_t keep = *l;
        *l = *ITEM (m->lines, line_t, o);
        l->label = keep.label;
        l->at = keep.at;
        l->service_file = keep.service_file;
    }
    return 0;
}

static int s_apply_code (model_t *m, uint32_t idx, const char *pname, const dss_param_t *p,
                         const dss_cmd_t *cmd, char *err, size_t err_len)
{
    linecode_t *c = ITEM (m->codes, linecode_t, idx);
    const char *label = c->label;
    if (strcmp (pname, "units") == 0) {
        double u = s_unit_m (p->value);
        if (u < 0)
            FAIL ("units='%s' is not a length unit (none, mi, kft, km, m, ft, in, cm, mm)",
                  p->value);
        c->unit_m = u;
    } else if (strcmp (pname, "c1") == 0 || strcmp (pname, "cmatrix") == 0) {
        double v;
        NUM (v);
        c->c_per_unit = v;
    } else if (strcmp (pname, "nphases") == 0) {
        double v;
        NUM (v);
        c->nphases = (int) v;
    } else if (strcmp (pname, "linetype") == 0) {
        int u = s_ug_from_linetype (p->value);
        if (u >= 0)
            c->ug = u;
    } else if (strcmp (pname, "like") == 0) {
        char key[256];
        s_lower (key, sizeof key, p->value);
        uint32_t o = hmap_get (&m->codes.map, key);
        if (o == NONE)
            FAIL ("like='%s': no such line code defined before", p->value);
        linecode_t keep = *c;
        *c = *ITEM (m->codes, linecode_t, o);
        c->label = keep.label;
        c->at = keep.at;
    }
    return 0;
}

static int s_apply_geom (model_t *m, uint32_t idx, const char *pname, const dss_param_t *p,
                         const dss_cmd_t *cmd, char *err, size_t err_len)
{
    geometry_t *g = ITEM (m->geoms, geometry_t, idx);
    const char *label = g->label;
    if (strcmp (pname, "wire") == 0 || strcmp (pname, "wires") == 0) {
        if (g->ug < 0)
            g->ug = 0;
    } else if (strncmp (pname, "cncable", 7) == 0 || strncmp (pname, "tscable", 7) == 0) {
        g->ug = 1;
    } else if (strcmp (pname, "linetype") == 0) {
        int u = s_ug_from_linetype (p->value);
        if (u >= 0)
            g->ug = u;
    } else if (strcmp (pname, "like") == 0) {
        char key[256];
        s_lower (key, sizeof key, p->value);
        uint32_t o = hmap_get (&m->geoms.map, key);
        if (o == NONE)
            FAIL ("like='%s': no such line geometry defined before", p->value);
        g->ug = ITEM (m->geoms, geometry_t, o)->ug;
    }
    return 0;
}

static int s_apply_xfmr (model_t *m, table_t *t, uint32_t idx, const char *pname,
                         const dss_param_t *p, const dss_cmd_t *cmd, char *err, size_t err_len)
{
    xfmr_t *x = ITEM (*t, xfmr_t, idx);
    const char *label = x->label;
    if (strcmp (pname, "windings") == 0) {
        double v;
        NUM (v);
        if (v < 1 || v > MAX_WDG)
            FAIL ("windings=%s: 1 to %d windings are supported", p->value, MAX_WDG);
        for (int w = x->nw; w < (int) v; w++)
            x->kv[w] = 12.47;
        x->nw = (int) v;
    } else if (strcmp (pname, "wdg") == 0) {
        double v;
        NUM (v);
        if (v < 1 || v > x->nw)
            FAIL ("wdg=%s: the transformer has %d windings", p->value, x->nw);
        x->active_w = (int) v - 1;
    } else if (strcmp (pname, "bus") == 0 && t == &m->xfmrs) {
        uint32_t b = s_bus (m, p->value, NULL);
        if (b == NONE)
            FAIL ("bus='%s' is not a bus name", p->value);
        x = ITEM (*t, xfmr_t, idx);
        x->bus[x->active_w] = b;
    } else if (strcmp (pname, "kv") == 0) {
        NUM (x->kv[x->active_w]);
    } else if (strcmp (pname, "buses") == 0 && t == &m->xfmrs) {
        char list[MAX_WDG][128];
        int n = s_split_list (p->value, list, MAX_WDG);
        if (n > x->nw)
            FAIL ("buses= lists %d buses for %d windings", n, x->nw);
        for (int w = 0; w < n; w++) {
            uint32_t b = s_bus (m, list[w], NULL);
            if (b == NONE)
                FAIL ("buses=: '%s' is not a bus name", list[w]);
            x = ITEM (*t, xfmr_t, idx);
            x->bus[w] = b;
        }
    } else if (strcmp (pname, "kvs") == 0) {
        char list[MAX_WDG][128];
        int n = s_split_list (p->value, list, MAX_WDG);
        for (int w = 0; w < n && w < x->nw; w++) {
            dss_param_t q = {.name = NULL, .value = list[w], .group = 0};
            if (s_num (&q, &x->kv[w]) != 0)
                FAIL ("kvs=: '%s' is not a number", list[w]);
        }
    } else if (strcmp (pname, "phases") == 0) {
        double v;
        NUM (v);
        x->phases = (int) v;
    } else if (strcmp (pname, "enabled") == 0) {
        BOOL (x->enabled);
    } else if (strcmp (pname, "xfmrcode") == 0 || strcmp (pname, "like") == 0) {
        table_t *src = strcmp (pname, "like") == 0 ? t : &m->xcodes;
        char key[256];
        s_lower (key, sizeof key, p->value);
        uint32_t o = hmap_get (&src->map, key);
        if (o == NONE)
            FAIL ("%s='%s': not defined before", pname, p->value);
        const xfmr_t *y = ITEM (*src, xfmr_t, o);
        x->nw = y->nw;
        x->phases = y->phases;
        memcpy (x->kv, y->kv, sizeof x->kv);
        if (src == t && t == &m->xfmrs)
            memcpy (x->bus, y->bus, sizeof x->bus);
    }
    return 0;
}

static int s_apply_load (model_t *m, uint32_t idx, const char *pname, const dss_param_t *p,
                         const dss_cmd_t *cmd, char *err, size_t err_len)
{
    load_t *l = ITEM (m->loads, load_t, idx);
    const char *label = l->label;
    if (strcmp (pname, "bus1") == 0) {
        uint32_t b = s_bus (m, p->value, NULL);
        if (b == NONE)
            FAIL ("%s='%s' is not a bus name", pname, p->value);
        ITEM (m->loads, load_t, idx)->bus = b;
    } else if (strcmp (pname, "numcust") == 0) {
        double v;
        NUM (v);
        if (v < 0 || v != floor (v) || v > 1e9)
            FAIL ("numcust=%s must be a whole number >= 0", p->value);
        l->numcust = v;
    } else if (strcmp (pname, "enabled") == 0) {
        BOOL (l->enabled);
    } else if (strcmp (pname, "like") == 0) {
        char key[256];
        s_lower (key, sizeof key, p->value);
        uint32_t o = hmap_get (&m->loads.map, key);
        if (o == NONE)
            FAIL ("like='%s': no such load defined before", p->value);
        load_t keep = *l;
        *l = *ITEM (m->loads, load_t, o);
        l->label = keep.label;
        l->at = keep.at;
    }
    return 0;
}

static int s_apply_circ (model_t *m, const char *pname, const dss_param_t *p,
                         const dss_cmd_t *cmd, char *err, size_t err_len)
{
    const char *label = m->circ_label;
    if (strcmp (pname, "bus1") == 0) {
        uint32_t b = s_bus (m, p->value, NULL);
        if (b == NONE)
            FAIL ("bus1='%s' is not a bus name", p->value);
        m->circ_bus = b;
    } else if (strcmp (pname, "basekv") == 0) {
        NUM (m->circ_kv);
    }
    return 0;
}

static int s_apply_swt (model_t *m, uint32_t idx, const char *pname, const dss_param_t *p,
                        const dss_cmd_t *cmd, char *err, size_t err_len)
{
    swt_t *s = ITEM (m->swts, swt_t, idx);
    const char *label = s->label;
    if (strcmp (pname, "switchedobj") == 0) {
        char key[256];
        s_lower (key, sizeof key, p->value);
        s->obj = s_keep (m, key);
    } else if (strcmp (pname, "normal") == 0 || strcmp (pname, "state") == 0
               || strcmp (pname, "action") == 0) {
        char c = (char) tolower ((unsigned char) p->value[0]);
        int v = c == 'o' ? 1 : c == 'c' ? 0 : -1;
        if (v < 0)
            FAIL ("%s='%s' is not open or close", pname, p->value);
        if (pname[0] == 'n')
            s->normal = v;
        else if (pname[0] == 's')
            s->state = v;
        else
            s->action = v;
    } else if (strcmp (pname, "enabled") == 0) {
        BOOL (s->enabled);
    }
    return 0;
}

/* Applies cmd->params[from..] to the active element. */
static int s_apply (model_t *m, const dss_cmd_t *cmd, size_t from, char *err, size_t err_len)
{
    const char *const *props = s_props_of (m->act_cls);
    if (!props)
        return 0;
    for (size_t i = from; i < cmd->n_params; i++) {
        const dss_param_t *p = &cmd->params[i];
        const char *pname;
        if (!p->name) {
            int k = m->act_pos + 1;
            int n = 0;
            while (props[n])
                n++;
            if (k >= n)
                continue;
            m->act_pos = k;
            pname = props[k];
        } else {
            int k = s_prop_index (props, p->name);
            if (k < 0)
                continue;
            m->act_pos = k;
            pname = props[k];
        }
        int rc = 0;
        switch (m->act_cls) {
        case C_LINE: rc = s_apply_line (m, m->act_idx, pname, p, cmd, err, err_len); break;
        case C_LINECODE: rc = s_apply_code (m, m->act_idx, pname, p, cmd, err, err_len); break;
        case C_GEOMETRY: rc = s_apply_geom (m, m->act_idx, pname, p, cmd, err, err_len); break;
        case C_XFMR:
            rc = s_apply_xfmr (m, &m->xfmrs, m->act_idx, pname, p, cmd, err, err_len);
            break;
        case C_XFMRCODE:
            rc = s_apply_xfmr (m, &m->xcodes, m->act_idx, pname, p, cmd, err, err_len);
            break;
        case C_LOAD: rc = s_apply_load (m, m->act_idx, pname, p, cmd, err, err_len); break;
        case C_CIRCUIT: rc = s_apply_circ (m, pname, p, cmd, err, err_len); break;
        case C_SWT: rc = s_apply_swt (m, m->act_idx, pname, p, cmd, err, err_len); break;
        default: break;
        }
        if (rc != 0)
            return -1;
    }
    return 0;
}

/* The basename of a path, for the "defined in Services.dss" rule. */
static int s_is_service_file (const char *path)
{
    const char *b = strrchr (path, '/');
    b = b ? b + 1 : path;
    char low[256];
    s_lower (low, sizeof low, b);
    return strstr (low, "service") != NULL;
}

static int s_new (model_t *m, const dss_cmd_t *cmd, char *err, size_t err_len)
{
    if (cmd->n_params == 0 || (cmd->params[0].name && strcmp (cmd->params[0].name, "object") != 0)) {
        snprintf (err, err_len, "%s:%d: New without an element (expected New Class.Name ...)",
                  cmd->file, cmd->line);
        return -1;
    }
    const char *ref = cmd->params[0].value;
    char cls[64];
    const char *name;
    if (s_split_ref (ref, cls, sizeof cls, &name) != 0) {
        snprintf (err, err_len, "%s:%d: New '%s': expected Class.Name", cmd->file, cmd->line, ref);
        return -1;
    }
    int c = s_class (cls);
    if (c == C_NONE) {
        snprintf (err, err_len, "%s:%d: New %s: unknown class '%.*s'", cmd->file, cmd->line, ref,
                  (int) (strchr (ref, '.') - ref), ref);
        return -1;
    }
    m->act_cls = c;
    m->act_pos = -1;
    if (c == C_IGNORED) {
        m->rep->ignored_elements++;
        return 0;
    }
    char label_buf[320];
    snprintf (label_buf, sizeof label_buf, "New %s", ref);
    char *label = s_keep (m, label_buf);
    char key[256];
    s_lower (key, sizeof key, name);
    if (!label)
        goto oom;
    if (c == C_CIRCUIT) {
        /* The circuit is the Vsource "source"; other sources are not feeder roots. */
        if (strcmp (cls, "vsource") == 0 && (strcmp (key, "source") != 0 || !m->has_circuit)) {
            s_warn (m, "%s:%d: %s: only the circuit's own source is a feeder root; "
                       "this source is ignored", cmd->file, cmd->line, label);
            m->act_cls = C_IGNORED;
            m->rep->ignored_elements++;
            return 0;
        }
        if (strcmp (cls, "circuit") == 0) {
            if (m->has_circuit) {
                snprintf (err, err_len, "%s:%d: %s: a second circuit (one circuit per import; "
                          "the first is at %s:%d)", cmd->file, cmd->line, label,
                          m->circ_at.file, m->circ_at.line);
                return -1;
            }
            m->has_circuit = 1;
            m->circ_label = label;
            m->circ_at.file = cmd->file;
            m->circ_at.line = cmd->line;
            m->circ_kv = 115.0; /* OpenDSS's default basekv */
            m->circ_bus = s_bus (m, "sourcebus", NULL);
            snprintf (m->circ_name, sizeof m->circ_name, "%s", name);
            if (m->circ_bus == NONE)
                goto oom;
        }
        return s_apply (m, cmd, 1, err, err_len);
    }
    table_t *t = s_table (m, c);
    int redefined;
    uint32_t idx = s_tab_new (t, key, &redefined);
    if (idx == NONE)
        goto oom;
    if (redefined)
        s_warn (m, "%s:%d: %s is defined again; the new definition replaces the old one",
                cmd->file, cmd->line, label);
    m->act_idx = idx;
    where_t at = {cmd->file, cmd->line};
    switch (c) {
    case C_LINE: {
        line_t *l = ITEM (*t, line_t, idx);
        l->label = label;
        l->at = at;
        l->bus[0] = l->bus[1] = NONE;
        l->ug = -1;
        l->enabled = 1;
        l->service_file = s_is_service_file (cmd->file);
        break;
    }
    case C_LINECODE: {
        linecode_t *lc = ITEM (*t, linecode_t, idx);
        lc->label = label;
        lc->at = at;
        lc->c_per_unit = -1;
        lc->ug = s_ug_from_name (key);
        break;
    }
    case C_GEOMETRY: {
        geometry_t *g = ITEM (*t, geometry_t, idx);
        g->label = label;
        g->at = at;
        g->ug = -1;
        break;
    }
    case C_XFMR:
    case C_XFMRCODE: {
        xfmr_t *x = ITEM (*t, xfmr_t, idx);
        x->label = label;
        x->at = at;
        x->nw = 2;
        x->phases = 3;
        x->enabled = 1;
        for (int w = 0; w < MAX_WDG; w++) {
            x->bus[w] = NONE;
            x->kv[w] = 12.47;
        }
        break;
    }
    case C_LOAD: {
        load_t *l = ITEM (*t, load_t, idx);
        l->label = label;
        l->at = at;
        l->bus = NONE;
        l->numcust = 1;
        l->enabled = 1;
        break;
    }
    case C_SWT: {
        swt_t *s = ITEM (*t, swt_t, idx);
        s->label = label;
        s->at = at;
        s->normal = s->state = s->action = -1;
        s->enabled = 1;
        break;
    }
    default: break;
    }
    return s_apply (m, cmd, 1, err, err_len);
oom:
    snprintf (err, err_len, "%s:%d: out of memory", cmd->file, cmd->line);
    return -1;
}

/* Makes the element named by "Class.Name" the active one for Edit and the
 * Class.Name.prop=value form. 1 when found, 0 when its class is ignored, -1
 * (error written) when it does not exist. */
static int s_select (model_t *m, const dss_cmd_t *cmd, const char *ref, char *err, size_t err_len)
{
    char cls[64];
    const char *name;
    if (s_split_ref (ref, cls, sizeof cls, &name) != 0) {
        snprintf (err, err_len, "%s:%d: '%s': expected Class.Name", cmd->file, cmd->line, ref);
        return -1;
    }
    int c = s_class (cls);
    if (c == C_NONE) {
        snprintf (err, err_len, "%s:%d: %s: unknown class '%s'", cmd->file, cmd->line, ref, cls);
        return -1;
    }
    m->act_pos = -1;
    if (c == C_IGNORED) {
        m->act_cls = C_IGNORED;
        return 0;
    }
    char key[256];
    s_lower (key, sizeof key, name);
    if (c == C_CIRCUIT) {
        if (!m->has_circuit || (strcmp (cls, "vsource") == 0 && strcmp (key, "source") != 0)) {
            m->act_cls = C_IGNORED;
            return 0;
        }
        m->act_cls = C_CIRCUIT;
        return 1;
    }
    uint32_t idx = hmap_get (&s_table (m, c)->map, key);
    if (idx == NONE) {
        snprintf (err, err_len, "%s:%d: %s: no such element is defined", cmd->file, cmd->line, ref);
        return -1;
    }
    m->act_cls = c;
    m->act_idx = idx;
    return 1;
}

/* Open/Close/Enable/Disable/Remove of a line, transformer or load. */
static int s_switch_cmd (model_t *m, const dss_cmd_t *cmd, int is_open, int value,
                         char *err, size_t err_len)
{
    if (cmd->n_params == 0) {
        snprintf (err, err_len, "%s:%d: %s without an element", cmd->file, cmd->line, cmd->verb);
        return -1;
    }
    const char *ref = cmd->params[0].value;
    char cls[64];
    const char *name;
    if (s_split_ref (ref, cls, sizeof cls, &name) != 0) {
        snprintf (err, err_len, "%s:%d: %s '%s': expected Class.Name", cmd->file, cmd->line,
                  cmd->verb, ref);
        return -1;
    }
    char key[256];
    s_lower (key, sizeof key, name);
    int c = s_class (cls);
    table_t *t = (c == C_LINE || c == C_XFMR || c == C_LOAD) ? s_table (m, c) : NULL;
    uint32_t idx = t ? hmap_get (&t->map, key) : NONE;
    if (!t || idx == NONE) {
        s_warn (m, "%s:%d: %s %s: no such line, transformer or load; ignored", cmd->file,
                cmd->line, cmd->verb, ref);
        return 0;
    }
    if (c == C_LINE) {
        line_t *l = ITEM (*t, line_t, idx);
        if (is_open)
            l->open = value;
        else
            l->enabled = value;
    } else if (c == C_XFMR) {
        xfmr_t *x = ITEM (*t, xfmr_t, idx);
        if (is_open)
            x->open = value;
        else
            x->enabled = value;
    } else if (!is_open)
        ITEM (*t, load_t, idx)->enabled = value;
    return 0;
}

static int s_read_coords (model_t *m, const char *path, char *err, size_t err_len);

/* Reads a Buscoords file: rows "bus, x, y" (commas or white space; more
 * columns are ignored; a first row whose x and y are not numbers is a header). */
static int s_buscoords (model_t *m, dss_reader_t *rd, const dss_cmd_t *cmd, char *err,
                        size_t err_len)
{
    if (cmd->n_params == 0) {
        snprintf (err, err_len, "%s:%d: %s without a file name", cmd->file, cmd->line, cmd->verb);
        return -1;
    }
    char path[4096];
    if (dss_reader_resolve (rd, cmd->params[0].value, path, sizeof path) != 0) {
        snprintf (err, err_len, "%s:%d: %s: file '%s' does not exist (looked for %s)", cmd->file,
                  cmd->line, cmd->verb, cmd->params[0].value, path);
        return -1;
    }
    return s_read_coords (m, path, err, err_len);
}

/* Reads one coordinate file into the bus table. */
static int s_read_coords (model_t *m, const char *path, char *err, size_t err_len)
{
    char *buf = dss_read_file (path, NULL, err, err_len);
    if (!buf)
        return -1;
    m->coords_given = 1;
    int lineno = 0, rows = 0, seen = 0;
    for (char *ln = buf, *next; ln; ln = next) {
        next = strchr (ln, '\n');
        if (next)
            *next++ = '\0';
        lineno++;
        char *bang = strchr (ln, '!');
        if (bang)
            *bang = '\0';
        char *sl = strstr (ln, "//");
        if (sl)
            *sl = '\0';
        /* Comma-separated when the row has a comma (fields may then be
         * empty), else white-space separated. */
        char *f[3];
        int nf = 0;
        if (strchr (ln, ',')) {
            for (char *q = ln; q && nf < 3;) {
                char *comma = strchr (q, ',');
                if (comma)
                    *comma = '\0';
                while (*q == ' ' || *q == '\t')
                    q++;
                char *end = q + strlen (q);
                while (end > q && (end[-1] == ' ' || end[-1] == '\t' || end[-1] == '\r'))
                    *--end = '\0';
                f[nf++] = q;
                q = comma ? comma + 1 : NULL;
            }
        } else {
            char *s2 = NULL;
            for (char *tok = strtok_r (ln, " \t\r;", &s2); tok && nf < 3;
                 tok = strtok_r (NULL, " \t\r;", &s2))
                f[nf++] = tok;
        }
        if (nf == 0 || (nf == 1 && !f[0][0]))
            continue;
        if (!f[0][0]) {
            s_warn (m, "%s:%d: coordinate row without a bus name ignored", path, lineno);
            continue;
        }
        int first = !seen;
        seen = 1;
        char *e1 = NULL, *e2 = NULL;
        double x = nf == 3 ? strtod (f[1], &e1) : NAN, y = nf == 3 ? strtod (f[2], &e2) : NAN;
        if (nf < 3 || *e1 || *e2 || !isfinite (x) || !isfinite (y)) {
            if (first && nf == 3 && e1 == f[1] && e2 == f[2])
                continue; /* a header row such as "Bus,X,Y" */
            snprintf (err, err_len, "%s:%d: expected 'bus, x, y' with numeric x and y", path,
                      lineno);
            free (buf);
            return -1;
        }
        uint32_t b = s_bus (m, f[0], NULL);
        if (b == NONE) {
            snprintf (err, err_len, "%s:%d: '%s' is not a bus name", path, lineno, f[0]);
            free (buf);
            return -1;
        }
        m->bus[b].x = x;
        m->bus[b].y = y;
        m->bus[b].has_xy = 1;
        rows++;
    }
    m->rep->coord_rows += (uint32_t) rows;
    free (buf);
    return 0;
}

/* Commands OpenDSS knows that do not change the network's structure. */
static const char *const s_harmless[] = {
    "set", "get", "solve", "calcv", "calcvoltagebases", "show", "plot", "export", "help",
    "quit", "exit", "sample", "reset", "select", "save", "dump", "makebuslist",
    "latlongcoords", "guids", "cleanup", "var", "interpolate", "alignfile", "totals",
    "capacity", "summary", "setkvbase", "fileedit", "zsc", "zsc10", "zscrefresh", "zsc012",
    "ysc", "puvoltages", "losses", "phaselosses", "cktlosses", "allocateloads", "formedit",
    "currents", "powers", "seqvoltages", "seqcurrents", "seqpowers", "voltages",
    "allbusnames", "alllinenames", "estimate", "reconductor", "relcalc", "rotate", "refine",
    "nodelist", "distribute", "di_plot", "comparecases", "yearlycurves", "visualize",
    "closedi", "doscmd", "lambdas", "vardef", "varvalues", "varnames", "buspowers",
    "text", "clearbusmarkers", "addbusmarker", "uuids", "setloadandgenkv", "cvrtloadshapes",
    "nodediff", "about", "obfuscate", "calcincmatrix", "calcincmatrix_o", "calclaplacian",
    "tear_circuit", "connect", "disconnect", "aggregateprofiles", "comhelp", "giscoords",
    "cd", "?", "_initsnap", "_solvenocontrol", "_samplecontrols", "_docontrolactions",
    "_showcontrolqueue", "_solvedirect", "_solvepflow", "init", "setbusxy", "updatestorage",
    "monitors", "energymeters", "lineconstants", "voltagebases", "loadshapes", "batchedit",
    NULL};

static int s_is_word (const char *w)
{
    if (!(isalpha ((unsigned char) w[0]) || w[0] == '_'))
        return 0;
    for (const char *p = w; *p; p++)
        if (!(isalnum ((unsigned char) *p) || *p == '_'))
            return 0;
    return 1;
}

static int s_command (model_t *m, dss_reader_t *rd, const dss_cmd_t *cmd, char *err,
                      size_t err_len)
{
    const char *v = cmd->verb;
    if (cmd->continuation) {
        if (m->act_cls == C_NONE) {
            snprintf (err, err_len, "%s:%d: a '~' line with no command before it to continue",
                      cmd->file, cmd->line);
            return -1;
        }
        return s_apply (m, cmd, 0, err, err_len);
    }
    if (!v) {
        /* Class.Name.prop=value ... sets properties of an existing element. */
        const dss_param_t *p0 = &cmd->params[0];
        if (!p0->name) {
            snprintf (err, err_len, "%s:%d: '%s' is not an OpenDSS command", cmd->file,
                      cmd->line, p0->value);
            return -1;
        }
        const char *last = strrchr (p0->name, '.');
        if (!last || last == p0->name) {
            snprintf (err, err_len, "%s:%d: '%s=%s' is not a command", cmd->file, cmd->line,
                      p0->name, p0->value);
            return -1;
        }
        char ref[256];
        snprintf (ref, sizeof ref, "%.*s", (int) (last - p0->name), p0->name);
        int rc = s_select (m, cmd, ref, err, err_len);
        if (rc <= 0)
            return rc;
        dss_param_t first = {.name = (char *) last + 1, .value = p0->value, .group = p0->group};
        dss_cmd_t one = *cmd;
        one.params = &first;
        one.n_params = 1;
        if (s_apply (m, &one, 0, err, err_len) != 0)
            return -1;
        return s_apply (m, cmd, 1, err, err_len);
    }
    if (strcmp (v, "new") == 0)
        return s_new (m, cmd, err, err_len);
    if (strcmp (v, "edit") == 0) {
        if (cmd->n_params == 0) {
            snprintf (err, err_len, "%s:%d: Edit without an element", cmd->file, cmd->line);
            return -1;
        }
        int rc = s_select (m, cmd, cmd->params[0].value, err, err_len);
        if (rc <= 0)
            return rc;
        return s_apply (m, cmd, 1, err, err_len);
    }
    if (strcmp (v, "redirect") == 0 || strcmp (v, "compile") == 0) {
        const char *f = cmd->n_params ? cmd->params[0].value : "";
        m->act_cls = C_NONE;
        if (dss_reader_push (rd, f, cmd->line, err, err_len) != 0)
            return -1;
        return 0;
    }
    if (strcmp (v, "buscoords") == 0 || strcmp (v, "buscoordinates") == 0)
        return s_buscoords (m, rd, cmd, err, err_len);
    if (strcmp (v, "clear") == 0 || strcmp (v, "clearall") == 0) {
        /* OpenDSS forgets every circuit on Clear; so does the import. */
        s_model_free (m);
        s_model_init (m, m->opts, m->rep);
        return 0;
    }
    if (strcmp (v, "open") == 0 || strcmp (v, "close") == 0)
        return s_switch_cmd (m, cmd, 1, v[0] == 'o', err, err_len);
    if (strcmp (v, "enable") == 0 || strcmp (v, "disable") == 0 || strcmp (v, "remove") == 0) {
        if (strcmp (v, "remove") == 0 && cmd->n_params && cmd->params[0].name) {
            dss_cmd_t c2 = *cmd;
            dss_param_t p = cmd->params[0];
            p.name = NULL;
            c2.params = &p;
            c2.n_params = 1;
            return s_switch_cmd (m, &c2, 0, 0, err, err_len);
        }
        return s_switch_cmd (m, cmd, 0, v[0] == 'e', err, err_len);
    }
    if (strcmp (v, "batchedit") == 0) {
        s_warn (m, "%s:%d: BatchEdit is not applied by the importer", cmd->file, cmd->line);
        return 0;
    }
    if (s_in_list (s_harmless, v) >= 0)
        return 0;
    if (strchr (v, '.')) {
        /* "Class.Name" alone selects an element: harmless. */
        return 0;
    }
    if (s_is_word (v)) {
        m->rep->ignored_commands++;
        s_warn (m, "%s:%d: unknown command '%s' ignored", cmd->file, cmd->line, v);
        return 0;
    }
    snprintf (err, err_len, "%s:%d: '%s' is not an OpenDSS command", cmd->file, cmd->line, v);
    return -1;
}

/* ---- building the area ------------------------------------------------- */

enum { K_LINE = 0, K_SWITCH = 1, K_XFMR = 2 };

typedef struct {
    uint32_t a, b;       /* buses */
    int type;            /* K_LINE, K_SWITCH, K_XFMR */
    uint32_t elem;       /* index in its table */
    double kv_a, kv_b;   /* transformer winding voltages at a and b */
    int phases;
    int dropped;         /* merged into another or opened */
} comp_t;

static uint32_t s_find (uint32_t *parent, uint32_t x)
{
    while (parent[x] != x) {
        parent[x] = parent[parent[x]];
        x = parent[x];
    }
    return x;
}

static int s_line_phases (const model_t *m, const line_t *l)
{
    if (l->phases > 0)
        return l->phases;
    if (l->linecode) {
        uint32_t c = hmap_get (&m->codes.map, l->linecode);
        if (c != NONE && ITEM (m->codes, linecode_t, c)->nphases > 0)
            return ITEM (m->codes, linecode_t, c)->nphases;
    }
    if (l->node_phases[0] > 0)
        return l->node_phases[0];
    return 3;
}

/* Overhead/underground evidence of a line: -1 when there is none. The order
 * of the rules is documented in docs/import-opendss.md. */
static int s_line_ug (const model_t *m, const line_t *l)
{
    if (l->ug >= 0)
        return l->ug;
    if (l->geometry) {
        uint32_t g = hmap_get (&m->geoms.map, l->geometry);
        if (g != NONE && ITEM (m->geoms, geometry_t, g)->ug >= 0)
            return ITEM (m->geoms, geometry_t, g)->ug;
    }
    const linecode_t *lc = NULL;
    if (l->linecode) {
        uint32_t c = hmap_get (&m->codes.map, l->linecode);
        if (c != NONE)
            lc = ITEM (m->codes, linecode_t, c);
    }
    if (lc && lc->ug >= 0)
        return lc->ug;
    const char *dot = strchr (l->label, '.');
    int by_name = s_ug_from_name (dot ? dot + 1 : l->label);
    if (by_name >= 0)
        return by_name;
    if (lc && lc->c_per_unit > 0) {
        double unit = lc->unit_m > 0 ? lc->unit_m
                      : l->has_units ? l->unit_m : m->opts->default_length_unit_m;
        double nf_per_km = lc->c_per_unit / unit * 1000.0;
        return nf_per_km > 100.0;
    }
    return -1;
}

static double s_line_length_m (const model_t *m, const line_t *l)
{
    if (l->is_switch || !l->has_length || l->length <= 0)
        return NAN;
    double unit = 0;
    if (l->has_units)
        unit = l->unit_m;
    else if (l->linecode) {
        uint32_t c = hmap_get (&m->codes.map, l->linecode);
        if (c != NONE)
            unit = ITEM (m->codes, linecode_t, c)->unit_m;
    }
    if (unit <= 0)
        unit = m->opts->default_length_unit_m;
    return l->length * unit;
}

static const char *s_label (const model_t *m, const comp_t *c)
{
    if (c->type == K_XFMR)
        return ITEM (m->xfmrs, xfmr_t, c->elem)->label;
    return ITEM (m->lines, line_t, c->elem)->label;
}

static where_t s_at (const model_t *m, const comp_t *c)
{
    if (c->type == K_XFMR)
        return ITEM (m->xfmrs, xfmr_t, c->elem)->at;
    return ITEM (m->lines, line_t, c->elem)->at;
}

static char *s_elem_name (const char *label)
{
    /* "New Line.L12" -> "line.l12" */
    const char *p = strncmp (label, "New ", 4) == 0 ? label + 4 : label;
    char *s = strdup (p);
    if (s)
        for (char *q = s; *q; q++)
            *q = (char) tolower ((unsigned char) *q);
    return s;
}

void opendss_names_destroy (opendss_names_t **self_p)
{
    if (!self_p || !*self_p)
        return;
    opendss_names_t *self = *self_p;
    if (self->node_name)
        for (uint32_t i = 0; i < self->n_nodes; i++)
            free (self->node_name[i]);
    if (self->edge_name)
        for (uint32_t i = 0; i < self->n_edges; i++)
            free (self->edge_name[i]);
    if (self->cust_name)
        for (uint32_t i = 0; i < self->n_customers; i++)
            free (self->cust_name[i]);
    free (self->node_name);
    free (self->edge_name);
    free (self->cust_name);
    free (self);
    *self_p = NULL;
}

int64_t opendss_names_find_bus (const opendss_names_t *self, const char *bus)
{
    if (!self || !bus)
        return -1;
    char key[256];
    size_t i = 0;
    for (; bus[i] && bus[i] != '.' && i + 1 < sizeof key; i++)
        key[i] = (char) tolower ((unsigned char) bus[i]);
    key[i] = '\0';
    for (uint32_t n = 0; n < self->n_nodes; n++)
        if (strcmp (self->node_name[n], key) == 0)
            return n;
    return -1;
}

typedef struct {
    comp_t *comps;
    uint32_t n_comps, cap_comps;
    uint32_t *parent, *deg, *adj_off, *adj, *node_of, *bus_of, *via, *load_count;
    double *kv;
} build_t;

static void s_build_free (build_t *b)
{
    free (b->comps);
    free (b->parent);
    free (b->deg);
    free (b->adj_off);
    free (b->adj);
    free (b->node_of);
    free (b->bus_of);
    free (b->via);
    free (b->load_count);
    free (b->kv);
}

static int s_add_comp (build_t *b, comp_t c)
{
    if (b->n_comps == b->cap_comps) {
        uint32_t cap = b->cap_comps ? b->cap_comps * 2 : 256;
        comp_t *nc = realloc (b->comps, cap * sizeof *nc);
        if (!nc)
            return -1;
        b->comps = nc;
        b->cap_comps = cap;
    }
    b->comps[b->n_comps++] = c;
    return 0;
}

static area_t *s_build (model_t *m, const char *master, opendss_names_t **names_p, char *err,
                        size_t err_len)
{
    opendss_report_t *rep = m->rep;
    const opendss_opts_t *o = m->opts;
    build_t b;
    memset (&b, 0, sizeof b);
    area_t *area = NULL;
    opendss_names_t *names = NULL;

    if (!m->has_circuit) {
        snprintf (err, err_len, "%s: no 'New Circuit' command: the source bus (feeder root) "
                                "is unknown", master);
        return NULL;
    }

    /* Open points from SwtControl: the normal state, else the present one. */
    for (uint32_t i = 0; i < m->swts.n; i++) {
        const swt_t *s = ITEM (m->swts, swt_t, i);
        if (!s->enabled || !s->obj)
            continue;
        int open = s->normal >= 0 ? s->normal : s->state >= 0 ? s->state : s->action;
        if (open < 0)
            continue;
        char cls[64];
        const char *name;
        uint32_t li = NONE;
        if (s_split_ref (s->obj, cls, sizeof cls, &name) == 0 && strcmp (cls, "line") == 0)
            li = hmap_get (&m->lines.map, name);
        if (li == NONE) {
            s_warn (m, "%s:%d: %s: switched object '%s' is not a line; ignored", s->at.file,
                    s->at.line, s->label, s->obj);
            continue;
        }
        ITEM (m->lines, line_t, li)->open = open;
    }

    /* Components. */
    for (uint32_t i = 0; i < m->lines.n; i++) {
        line_t *l = ITEM (m->lines, line_t, i);
        if (!l->enabled) {
            rep->disabled++;
            continue;
        }
        if (l->is_switch)
            rep->switches++;
        else
            rep->lines++;
        for (int k = 0; k < 2; k++)
            if (l->bus[k] == NONE) {
                snprintf (err, err_len, "%s:%d: %s: bus%d is not given", l->at.file, l->at.line,
                          l->label, k + 1);
                goto fail;
            }
        m->bus[l->bus[0]].referenced = m->bus[l->bus[1]].referenced = 1;
        if (l->open) {
            rep->open_points++;
            continue;
        }
        if (l->bus[0] == l->bus[1]) {
            rep->self_loops++;
            continue;
        }
        comp_t c = {.a = l->bus[0], .b = l->bus[1], .type = l->is_switch ? K_SWITCH : K_LINE,
                    .elem = i, .phases = s_line_phases (m, l)};
        if (s_add_comp (&b, c) != 0)
            goto oom;
    }
    for (uint32_t i = 0; i < m->xfmrs.n; i++) {
        xfmr_t *x = ITEM (m->xfmrs, xfmr_t, i);
        if (!x->enabled) {
            rep->disabled++;
            continue;
        }
        rep->transformers++;
        for (int w = 0; w < x->nw; w++) {
            if (x->bus[w] == NONE) {
                snprintf (err, err_len, "%s:%d: %s: winding %d has no bus", x->at.file,
                          x->at.line, x->label, w + 1);
                goto fail;
            }
            m->bus[x->bus[w]].referenced = 1;
        }
        if (x->open) {
            rep->open_points++;
            continue;
        }
        /* A transformer joins its first winding's bus to each other one. */
        for (int w = 1; w < x->nw; w++) {
            if (x->bus[w] == x->bus[0]) {
                rep->self_loops++;
                continue;
            }
            comp_t c = {.a = x->bus[0], .b = x->bus[w], .type = K_XFMR, .elem = i,
                        .kv_a = x->kv[0], .kv_b = x->kv[w], .phases = x->phases};
            if (s_add_comp (&b, c) != 0)
                goto oom;
        }
    }
    b.load_count = calloc (m->n_bus ? m->n_bus : 1, sizeof *b.load_count);
    if (!b.load_count)
        goto oom;
    for (uint32_t i = 0; i < m->loads.n; i++) {
        load_t *l = ITEM (m->loads, load_t, i);
        if (!l->enabled) {
            rep->disabled++;
            continue;
        }
        if (l->bus == NONE) {
            snprintf (err, err_len, "%s:%d: %s: bus1 is not given", l->at.file, l->at.line,
                      l->label);
            goto fail;
        }
        rep->loads++;
        rep->customers_defined += (uint64_t) l->numcust;
        m->bus[l->bus].referenced = 1;
        b.load_count[l->bus]++;
    }
    m->bus[m->circ_bus].referenced = 1;
    for (uint32_t i = 0; i < m->n_bus; i++)
        if (m->bus[i].referenced)
            rep->buses++;

    /* Switches and transformers are points in space: a bus only they reach
     * takes the coordinates of their other side. */
    for (int changed = 1; changed;) {
        changed = 0;
        for (uint32_t i = 0; i < b.n_comps; i++) {
            const comp_t *c = &b.comps[i];
            if (c->type == K_LINE)
                continue;
            bus_t *ba = &m->bus[c->a], *bb = &m->bus[c->b];
            if (ba->has_xy != bb->has_xy) {
                bus_t *to = ba->has_xy ? bb : ba, *from = ba->has_xy ? ba : bb;
                to->x = from->x;
                to->y = from->y;
                to->has_xy = to->inherited = 1;
                rep->buses_without_coords++;
                changed = 1;
            }
        }
    }
    for (uint32_t i = 0; i < b.n_comps; i++) {
        const comp_t *c = &b.comps[i];
        for (int k = 0; k < 2; k++) {
            uint32_t bus = k ? c->b : c->a;
            if (!m->bus[bus].has_xy) {
                where_t at = s_at (m, c);
                snprintf (err, err_len, "%s:%d: %s: %s '%s' has no coordinates in Buscoords%s",
                          at.file, at.line, s_label (m, c),
                          c->type == K_XFMR ? "winding bus" : k ? "bus2" : "bus1",
                          m->bus[bus].name,
                          m->coords_given ? "" : " (no Buscoords command was given)");
                goto fail;
            }
        }
    }
    for (uint32_t i = 0; i < m->loads.n; i++) {
        load_t *l = ITEM (m->loads, load_t, i);
        if (l->enabled && !m->bus[l->bus].has_xy) {
            snprintf (err, err_len, "%s:%d: %s: bus1 '%s' has no coordinates in Buscoords%s",
                      l->at.file, l->at.line, l->label, m->bus[l->bus].name,
                      m->coords_given ? "" : " (no Buscoords command was given)");
            goto fail;
        }
    }
    if (!m->bus[m->circ_bus].has_xy) {
        snprintf (err, err_len, "%s:%d: %s: source bus '%s' has no coordinates in Buscoords%s",
                  m->circ_at.file, m->circ_at.line, m->circ_label, m->bus[m->circ_bus].name,
                  m->coords_given ? "" : " (no Buscoords command was given)");
        goto fail;
    }

    /* Parallel elements between the same two buses become one component: a
     * transformer wins over a line, a line over a switch; phases add up. */
    {
        hmap_t pairs = {0};
        for (uint32_t i = 0; i < b.n_comps; i++) {
            comp_t *c = &b.comps[i];
            char key[32];
            uint32_t lo = c->a < c->b ? c->a : c->b, hi = c->a < c->b ? c->b : c->a;
            snprintf (key, sizeof key, "%u:%u", lo, hi);
            uint32_t j = hmap_get (&pairs, key);
            if (j == NONE) {
                if (hmap_put (&pairs, key, i) != 0) {
                    hmap_free (&pairs);
                    goto oom;
                }
                continue;
            }
            comp_t *keep = &b.comps[j];
            static const int rank[3] = {1, 0, 2}; /* line, switch, transformer */
            int ph = keep->phases + c->phases;
            if (rank[c->type] > rank[keep->type]) {
                comp_t t = *keep;
                *keep = *c;
                *c = t;
            }
            keep->phases = ph > 3 ? 3 : ph;
            c->dropped = 1;
            rep->parallel_merged++;
        }
        hmap_free (&pairs);
    }

    /* Loops: a spanning forest that keeps lines and transformers first, so
     * that a loop is opened at one of its switches when it has one. */
    b.parent = malloc ((m->n_bus ? m->n_bus : 1) * sizeof *b.parent);
    if (!b.parent)
        goto oom;
    for (uint32_t i = 0; i < m->n_bus; i++)
        b.parent[i] = i;
    for (int pass = 0; pass < 2; pass++)
        for (uint32_t i = 0; i < b.n_comps; i++) {
            comp_t *c = &b.comps[i];
            if (c->dropped || (pass == 0) != (c->type != K_SWITCH))
                continue;
            uint32_t ra = s_find (b.parent, c->a), rb = s_find (b.parent, c->b);
            if (ra == rb) {
                c->dropped = 2;
                if (rep->opened_loops == 0) {
                    where_t at = s_at (m, c);
                    s_warn (m, "%s:%d: %s closes a loop and is opened to keep the feeder "
                               "radial", at.file, at.line, s_label (m, c));
                }
                rep->opened_loops++;
            } else
                b.parent[ra] = rb;
        }

    /* Breadth-first search from the source bus over the kept components. */
    uint32_t nb = m->n_bus;
    b.deg = calloc (nb + 1, sizeof *b.deg);
    b.adj_off = calloc (nb + 1, sizeof *b.adj_off);
    b.node_of = malloc ((nb ? nb : 1) * sizeof *b.node_of);
    b.bus_of = malloc ((nb ? nb : 1) * sizeof *b.bus_of);
    b.via = malloc ((nb ? nb : 1) * sizeof *b.via);
    b.kv = calloc (nb ? nb : 1, sizeof *b.kv);
    if (!b.deg || !b.adj_off || !b.node_of || !b.bus_of || !b.via || !b.kv)
        goto oom;
    for (uint32_t i = 0; i < b.n_comps; i++)
        if (!b.comps[i].dropped) {
            b.deg[b.comps[i].a]++;
            b.deg[b.comps[i].b]++;
        }
    for (uint32_t i = 0; i < nb; i++)
        b.adj_off[i + 1] = b.adj_off[i] + b.deg[i];
    b.adj = malloc ((b.adj_off[nb] ? b.adj_off[nb] : 1) * sizeof *b.adj);
    if (!b.adj)
        goto oom;
    memset (b.deg, 0, (nb + 1) * sizeof *b.deg);
    for (uint32_t i = 0; i < b.n_comps; i++)
        if (!b.comps[i].dropped) {
            const comp_t *c = &b.comps[i];
            b.adj[b.adj_off[c->a] + b.deg[c->a]++] = i;
            b.adj[b.adj_off[c->b] + b.deg[c->b]++] = i;
        }
    for (uint32_t i = 0; i < nb; i++)
        b.node_of[i] = NONE;
    uint32_t n_nodes = 0;
    b.node_of[m->circ_bus] = n_nodes;
    b.bus_of[n_nodes] = m->circ_bus;
    b.via[n_nodes] = NONE;
    b.kv[m->circ_bus] = m->circ_kv;
    n_nodes++;
    for (uint32_t q = 0; q < n_nodes; q++) {
        uint32_t u = b.bus_of[q];
        for (uint32_t k = b.adj_off[u]; k < b.adj_off[u + 1]; k++) {
            const comp_t *c = &b.comps[b.adj[k]];
            uint32_t v = c->a == u ? c->b : c->a;
            if (b.node_of[v] != NONE)
                continue;
            b.node_of[v] = n_nodes;
            b.bus_of[n_nodes] = v;
            b.via[n_nodes] = b.adj[k];
            b.kv[v] = c->type == K_XFMR ? (c->a == v ? c->kv_a : c->kv_b) : b.kv[u];
            n_nodes++;
        }
    }
    if (n_nodes < 2) {
        snprintf (err, err_len, "%s:%d: %s: the source bus '%s' is connected to no line, "
                  "switch or transformer", m->circ_at.file, m->circ_at.line, m->circ_label,
                  m->bus[m->circ_bus].name);
        goto fail;
    }
    for (uint32_t i = 0; i < nb; i++)
        if (m->bus[i].referenced && b.node_of[i] == NONE) {
            if (rep->unreachable_buses == 0)
                s_warn (m, "bus '%s' is not connected to the source bus '%s'; it is dropped "
                           "with everything on it", m->bus[i].name, m->bus[m->circ_bus].name);
            rep->unreachable_buses++;
        }

    /* Customer points: one per load with customers, on a connected bus. */
    uint32_t n_cust = 0;
    for (uint32_t i = 0; i < m->loads.n; i++) {
        const load_t *l = ITEM (m->loads, load_t, i);
        if (!l->enabled)
            continue;
        if (b.node_of[l->bus] == NONE) {
            rep->dropped_loads++;
            rep->dropped_customers += (uint64_t) l->numcust;
            continue;
        }
        if (l->numcust > 0)
            n_cust++;
    }
    if (rep->dropped_loads)
        s_warn (m, "%u loads (%llu customers) on buses not connected to the source are dropped",
                rep->dropped_loads, (unsigned long long) rep->dropped_customers);

    /* Extent and weather patches. */
    double sx = o->coord_unit_m;
    double x0 = INFINITY, y0 = INFINITY, x1 = -INFINITY, y1 = -INFINITY;
    for (uint32_t n = 0; n < n_nodes; n++) {
        const bus_t *bs = &m->bus[b.bus_of[n]];
        x0 = fmin (x0, bs->x * sx);
        y0 = fmin (y0, bs->y * sx);
        x1 = fmax (x1, bs->x * sx);
        y1 = fmax (y1, bs->y * sx);
    }
    x0 -= o->patch_margin_m;
    y0 -= o->patch_margin_m;
    x1 += o->patch_margin_m;
    y1 += o->patch_margin_m;
    double ps = o->patch_size_m;
    double fx = ceil ((x1 - x0) / ps), fy = ceil ((y1 - y0) / ps);
    if (!(fx >= 1))
        fx = 1;
    if (!(fy >= 1))
        fy = 1;
    if (fx * fy > 4e6) {
        snprintf (err, err_len, "%s: the network spans %.0f x %.0f m, which needs %.0f weather "
                  "patches; check the coordinate unit (coord_unit_m = %g)", master, x1 - x0,
                  y1 - y0, fx * fy, sx);
        goto fail;
    }
    uint32_t nx = (uint32_t) fx, ny = (uint32_t) fy;

    area = area_new (n_nodes, n_nodes - 1, 1, n_cust, nx * ny, 1);
    if (!area)
        goto oom;
    const char *aname = (o->name && *o->name) ? o->name : m->circ_name;
    snprintf (area->name, sizeof area->name, "%s", aname);
    area->srid = o->srid;
    for (uint32_t n = 0; n < n_nodes; n++) {
        const bus_t *bs = &m->bus[b.bus_of[n]];
        area->node_x[n] = bs->x * sx;
        area->node_y[n] = bs->y * sx;
    }
    for (uint32_t iy = 0; iy < ny; iy++)
        for (uint32_t ix = 0; ix < nx; ix++) {
            double *box = area->patch_box + 4 * ((size_t) iy * nx + ix);
            box[0] = x0 + ix * ps;
            box[1] = y0 + iy * ps;
            box[2] = x0 + (ix + 1) * ps;
            box[3] = y0 + (iy + 1) * ps;
        }
    area->feeder_root[0] = 0;
    area->depot_x[0] = area->node_x[0];
    area->depot_y[0] = area->node_y[0];

    /* Children per node, for the "LV line ending at a load" service rule. */
    uint32_t *children = calloc (n_nodes, sizeof *children);
    if (!children)
        goto oom;
    for (uint32_t n = 1; n < n_nodes; n++) {
        const comp_t *c = &b.comps[b.via[n]];
        uint32_t up = c->a == b.bus_of[n] ? c->b : c->a;
        children[b.node_of[up]]++;
    }
    for (uint32_t n = 1; n < n_nodes; n++) {
        uint32_t e = n - 1;
        const comp_t *c = &b.comps[b.via[n]];
        uint32_t down = b.bus_of[n], up = c->a == down ? c->b : c->a;
        area->edge_from[e] = b.node_of[up];
        area->edge_to[e] = n;
        area->edge_feeder[e] = 0;
        int lv = b.kv[down] < o->lv_kv;
        int kind, ug = -1;
        double len = NAN;
        if (c->type == K_XFMR) {
            kind = lv ? KIND_SECONDARY : c->phases >= 3 ? KIND_PRIMARY : KIND_LATERAL;
        } else {
            const line_t *l = ITEM (m->lines, line_t, c->elem);
            const char *dot = strchr (l->label, '.');
            char low[256];
            s_lower (low, sizeof low, dot ? dot + 1 : l->label);
            int named = strstr (low, "service") || strstr (low, "svc");
            if (l->service_file || named)
                kind = KIND_SERVICE;
            else if (lv)
                kind = (b.load_count[down] > 0 && children[n] == 0) ? KIND_SERVICE
                                                                    : KIND_SECONDARY;
            else
                kind = c->phases >= 3 ? KIND_PRIMARY : KIND_LATERAL;
            ug = s_line_ug (m, l);
            len = s_line_length_m (m, l);
        }
        if (ug < 0) {
            /* No evidence: a switch or transformer is built like the component
             * that feeds it (edge from-1 ends at node from, and was filled
             * before this one); anything else takes the user's default. */
            uint32_t from = area->edge_from[e];
            ug = (c->type != K_LINE && from > 0) ? !area->edge_overhead[from - 1]
                                                 : o->underground_default;
        }
        if (!isfinite (len))
            len = hypot (area->node_x[n] - area->node_x[area->edge_from[e]],
                         area->node_y[n] - area->node_y[area->edge_from[e]]);
        area->edge_kind[e] = (uint8_t) kind;
        area->edge_overhead[e] = (uint8_t) !ug;
        area->edge_veg[e] = ug ? 0.0f : (float) o->veg_overhead;
        area->edge_length[e] = len;
        double mx = 0.5 * (area->node_x[n] + area->node_x[area->edge_from[e]]);
        double my = 0.5 * (area->node_y[n] + area->node_y[area->edge_from[e]]);
        long ix = (long) floor ((mx - x0) / ps), iy = (long) floor ((my - y0) / ps);
        ix = ix < 0 ? 0 : ix >= (long) nx ? (long) nx - 1 : ix;
        iy = iy < 0 ? 0 : iy >= (long) ny ? (long) ny - 1 : iy;
        area->edge_patch[e] = (uint32_t) iy * nx + (uint32_t) ix;
        rep->edges_by_kind[kind]++;
        if (ug)
            rep->edges_underground++;
        else
            rep->edges_overhead++;
    }
    free (children);
    uint32_t ci = 0;
    for (uint32_t i = 0; i < m->loads.n; i++) {
        const load_t *l = ITEM (m->loads, load_t, i);
        if (!l->enabled || b.node_of[l->bus] == NONE || l->numcust <= 0)
            continue;
        uint32_t n = b.node_of[l->bus];
        area->cust_node[ci] = n;
        area->cust_x[ci] = area->node_x[n];
        area->cust_y[ci] = area->node_y[n];
        area->cust_count[ci] = (uint32_t) l->numcust;
        ci++;
    }
    rep->nodes = n_nodes;
    rep->customers = n_cust;
    rep->customer_count = area_total_customers (area);

    char verr[256];
    if (area_validate (area, verr, sizeof verr) != 0) {
        snprintf (err, err_len, "%s: the imported area is not valid: %s", master, verr);
        goto fail;
    }

    if (names_p) {
        names = calloc (1, sizeof *names);
        if (!names)
            goto oom;
        snprintf (names->circuit, sizeof names->circuit, "%s", m->circ_name);
        names->node_name = calloc (n_nodes, sizeof (char *));
        names->edge_name = calloc (n_nodes, sizeof (char *));
        names->cust_name = calloc (n_cust ? n_cust : 1, sizeof (char *));
        if (!names->node_name || !names->edge_name || !names->cust_name)
            goto oom;
        names->n_nodes = n_nodes;
        names->n_edges = n_nodes - 1;
        names->n_customers = n_cust;
        for (uint32_t n = 0; n < n_nodes; n++)
            if (!(names->node_name[n] = strdup (m->bus[b.bus_of[n]].name)))
                goto oom;
        for (uint32_t n = 1; n < n_nodes; n++)
            if (!(names->edge_name[n - 1] = s_elem_name (s_label (m, &b.comps[b.via[n]]))))
                goto oom;
        ci = 0;
        for (uint32_t i = 0; i < m->loads.n; i++) {
            const load_t *l = ITEM (m->loads, load_t, i);
            if (!l->enabled || b.node_of[l->bus] == NONE || l->numcust <= 0)
                continue;
            if (!(names->cust_name[ci++] = s_elem_name (l->label)))
                goto oom;
        }
        *names_p = names;
    }
    s_build_free (&b);
    return area;
oom:
    snprintf (err, err_len, "%s: out of memory building the area", master);
fail:
    opendss_names_destroy (&names);
    area_destroy (&area);
    s_build_free (&b);
    return NULL;
}

/* ---- public ------------------------------------------------------------ */

void opendss_opts_default (opendss_opts_t *opts)
{
    memset (opts, 0, sizeof *opts);
    opts->srid = 32617;
    opts->coord_unit_m = 1.0;
    opts->default_length_unit_m = 1.0;
    opts->underground_default = 0;
    opts->veg_overhead = 0.5;
    opts->patch_size_m = 3000.0;
    opts->patch_margin_m = 1000.0;
    opts->lv_kv = 1.0;
    opts->name = NULL;
}

static int s_check_opts (const opendss_opts_t *o, char *err, size_t err_len)
{
    if (!(o->coord_unit_m > 0) || !isfinite (o->coord_unit_m)) {
        snprintf (err, err_len, "opendss: coord_unit_m must be a positive number of metres, got %g",
                  o->coord_unit_m);
        return -1;
    }
    if (!(o->default_length_unit_m > 0) || !isfinite (o->default_length_unit_m)) {
        snprintf (err, err_len, "opendss: default_length_unit_m must be positive, got %g",
                  o->default_length_unit_m);
        return -1;
    }
    if (!(o->veg_overhead >= 0 && o->veg_overhead <= 1)) {
        snprintf (err, err_len, "opendss: veg_overhead must be in [0,1], got %g", o->veg_overhead);
        return -1;
    }
    if (!(o->patch_size_m > 0) || !(o->patch_margin_m >= 0) || !isfinite (o->patch_size_m)
        || !isfinite (o->patch_margin_m)) {
        snprintf (err, err_len, "opendss: patch_size_m must be > 0 and patch_margin_m >= 0");
        return -1;
    }
    if (!(o->lv_kv > 0)) {
        snprintf (err, err_len, "opendss: lv_kv must be positive, got %g", o->lv_kv);
        return -1;
    }
    if (o->srid <= 0) {
        snprintf (err, err_len, "opendss: srid must be positive, got %d", (int) o->srid);
        return -1;
    }
    return 0;
}

area_t *opendss_import_names (const char *master_path, const opendss_opts_t *opts,
                              opendss_report_t *report, opendss_names_t **names_p,
                              char *err, size_t err_len)
{
    opendss_opts_t defaults;
    opendss_report_t scratch;
    if (names_p)
        *names_p = NULL;
    if (!opts) {
        opendss_opts_default (&defaults);
        opts = &defaults;
    }
    if (!report)
        report = &scratch;
    memset (report, 0, sizeof *report);
    if (s_check_opts (opts, err, err_len) != 0)
        return NULL;
    dss_reader_t *rd = dss_reader_new (master_path, err, err_len);
    if (!rd)
        return NULL;
    model_t m;
    s_model_init (&m, opts, report);
    area_t *area = NULL;
    dss_cmd_t cmd;
    int rc;
    while ((rc = dss_reader_next (rd, &cmd, err, err_len)) == 1) {
        report->commands++;
        if (s_command (&m, rd, &cmd, err, err_len) != 0) {
            rc = -1;
            break;
        }
    }
    report->files = dss_reader_files (rd);
    if (rc == 0 && opts->buscoords && s_read_coords (&m, opts->buscoords, err, err_len) != 0)
        rc = -1;
    if (rc == 0)
        area = s_build (&m, master_path, names_p, err, err_len);
    s_model_free (&m);
    dss_reader_destroy (&rd);
    return area;
}

area_t *opendss_import (const char *master_path, const opendss_opts_t *opts,
                        opendss_report_t *report, char *err, size_t err_len)
{
    return opendss_import_names (master_path, opts, report, NULL, err, err_len);
}
