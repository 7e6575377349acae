/*
 * dss_elem.c - the element classes the OpenDSS importer reads (dss_elem.h):
 * which classes it keeps or skips, their property names in OpenDSS's order
 * (for positional values and abbreviations), the defaults of a new element
 * and what each property the model needs does to it.
 */
#include "dss_elem.h"
#include "dss_value.h"
#include "errmsg.h"

#include <ctype.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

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
static const char *const s_autotrans_props[] = {
    "phases", "windings", "wdg", "bus", "conn", "kv", "kva", "tap", "%r", "rdcohms", "core",
    "buses", "conns", "kvs", "kvas", "taps", "xhx", "xht", "xxt", "xscarray", "thermal", "n",
    "m", "flrise", "hsrise", "%loadloss", "%noloadloss", "normhkva", "emerghkva", "sub",
    "maxtap", "mintap", "numtaps", "subname", "%imag", "ppm_antifloat", "%rs", "bank",
    "xrconst", "leadlag", "wdgcurrents", "normamps", "emergamps", "faultrate", "pctperm",
    "repair", "basefreq", "enabled", "like", NULL};
static const char *const s_reactor_props[] = {
    "bus1", "bus2", "phases", "kvar", "kv", "conn", "rmatrix", "xmatrix", "parallel", "r",
    "x", "rp", "z1", "z2", "z0", "z", "rcurve", "lcurve", "lmh", "normamps", "emergamps",
    "faultrate", "pctperm", "repair", "basefreq", "enabled", "like", NULL};
static const char *const s_capacitor_props[] = {
    "bus1", "bus2", "phases", "kvar", "kv", "conn", "cmatrix", "cuf", "r", "xl", "harm",
    "numsteps", "states", "normamps", "emergamps", "faultrate", "pctperm", "repair",
    "basefreq", "enabled", "like", NULL};
static const char *const s_fault_props[] = {
    "bus1", "bus2", "phases", "r", "%stddev", "gmatrix", "ontime", "temporary", "minamps",
    "normamps", "emergamps", "faultrate", "pctperm", "repair", "basefreq", "enabled", "like",
    NULL};
static const char *const s_swt_props[] = {
    "switchedobj", "switchedterm", "action", "lock", "delay", "normal", "state", "reset",
    "basefreq", "enabled", "like", NULL};

/* OpenDSS classes the model has no use for: their definitions are read and
 * skipped. A class in neither list is an error. */
static const char *const s_ignored_classes[] = {
    "capcontrol", "regcontrol", "fuse", "recloser", "relay",
    "energymeter", "monitor", "sensor", "loadshape", "growthshape", "tcc_curve", "spectrum",
    "pvsystem", "pvsystem2", "storage", "storage2", "storagecontroller", "storagecontroller2",
    "generator", "gendispatcher", "invcontrol", "invcontrol2", "expcontrol", "gicline",
    "gictransformer", "gicsource", "isource", "fault", "priceshape", "xycurve", "tshape",
    "upfc", "upfccontrol", "espvlcontrol", "indmach012", "vccs", "linespacing", "wiredata",
    "cndata", "tsdata", "fmonitor", "generic5", "dynamicexp", "wiredata",
    "gicsource", "vsconverter", "groupcontrol", NULL};

int dss_elem_class (const char *cls)
{
    if (strcmp (cls, "line") == 0)
        return DSS_C_LINE;
    if (strcmp (cls, "linecode") == 0)
        return DSS_C_LINECODE;
    if (strcmp (cls, "linegeometry") == 0)
        return DSS_C_GEOMETRY;
    if (strcmp (cls, "transformer") == 0)
        return DSS_C_XFMR;
    if (strcmp (cls, "xfmrcode") == 0)
        return DSS_C_XFMRCODE;
    if (strcmp (cls, "load") == 0)
        return DSS_C_LOAD;
    if (strcmp (cls, "circuit") == 0)
        return DSS_C_CIRCUIT;
    if (strcmp (cls, "vsource") == 0)
        return DSS_C_VSOURCE;
    if (strcmp (cls, "swtcontrol") == 0)
        return DSS_C_SWT;
    if (strcmp (cls, "autotrans") == 0)
        return DSS_C_AUTOTRANS;
    if (strcmp (cls, "reactor") == 0)
        return DSS_C_REACTOR;
    if (strcmp (cls, "capacitor") == 0)
        return DSS_C_CAPACITOR;
    if (strcmp (cls, "fault") == 0)
        return DSS_C_FAULT;
    if (dss_in_list (s_ignored_classes, cls) >= 0)
        return DSS_C_IGNORED;
    return DSS_C_NONE;
}

static const char *const *s_props_of (int cls)
{
    switch (cls) {
    case DSS_C_LINE: return s_line_props;
    case DSS_C_LINECODE: return s_code_props;
    case DSS_C_GEOMETRY: return s_geom_props;
    case DSS_C_XFMR: return s_xfmr_props;
    case DSS_C_XFMRCODE: return s_xcode_props;
    case DSS_C_LOAD: return s_load_props;
    case DSS_C_CIRCUIT:
    case DSS_C_VSOURCE: return s_circ_props;
    case DSS_C_SWT: return s_swt_props;
    case DSS_C_AUTOTRANS: return s_autotrans_props;
    case DSS_C_REACTOR: return s_reactor_props;
    case DSS_C_CAPACITOR: return s_capacitor_props;
    case DSS_C_FAULT: return s_fault_props;
    default: return NULL;
    }
}

void dss_elem_key (int cls, const char *cls_name, const char *name, char *key, size_t key_len)
{
    /* Autotransformers share the transformers' table and the series
     * devices one table, so their keys carry the class. */
    if (cls == DSS_C_AUTOTRANS || cls == DSS_C_REACTOR || cls == DSS_C_CAPACITOR
        || cls == DSS_C_FAULT) {
        char low[256];
        dss_lower (low, sizeof low, name);
        snprintf (key, key_len, "%s.%s", cls_name, low);
    } else
        dss_lower (key, key_len, name);
}

/* Property index as OpenDSS matches names: exact, else the first property
 * in OpenDSS's order whose name starts with the given text ("en" is
 * enabled, "l" linecode); the lists above are in that order. */
static int s_prop_index (const char *const *list, const char *name)
{
    int k = dss_in_list (list, name);
    if (k >= 0)
        return k;
    size_t n = strlen (name);
    if (n == 0)
        return -1;
    for (int i = 0; list[i]; i++)
        if (strncmp (list[i], name, n) == 0)
            return i;
    return -1;
}

dss_table_t *dss_elem_table (dss_model_t *m, int cls)
{
    switch (cls) {
    case DSS_C_LINE: return &m->lines;
    case DSS_C_LINECODE: return &m->codes;
    case DSS_C_GEOMETRY: return &m->geoms;
    case DSS_C_XFMR:
    case DSS_C_AUTOTRANS: return &m->xfmrs;
    case DSS_C_XFMRCODE: return &m->xcodes;
    case DSS_C_LOAD: return &m->loads;
    case DSS_C_SWT: return &m->swts;
    case DSS_C_REACTOR:
    case DSS_C_CAPACITOR:
    case DSS_C_FAULT: return &m->pds;
    case DSS_C_VSOURCE: return &m->srcs;
    default: return NULL;
    }
}

/* ---- applying properties ----------------------------------------------- */

#define FAIL(...) \
    do { \
        char msg_[512]; \
        snprintf (msg_, sizeof msg_, __VA_ARGS__); \
        return err_fail (err, err_len, "%s:%d: %s: %s", cmd->file, cmd->line, label, msg_); \
    } while (0)

#define NUM(var) \
    do { \
        if (dss_value_num (p, &(var)) != 0) \
            FAIL ("%s='%s' is not a number", pname, p->value); \
    } while (0)

#define BOOL(var) ((var) = dss_value_bool (p->value))

static int s_apply_line (dss_model_t *m, uint32_t idx, const char *pname, const dss_param_t *p,
                         const dss_cmd_t *cmd, char *err, size_t err_len)
{
    dss_line_t *l = DSS_ITEM (m->lines, dss_line_t, idx);
    const char *label = l->label;
    if (strcmp (pname, "bus1") == 0 || strcmp (pname, "bus2") == 0) {
        int k = pname[3] - '1';
        uint32_t b = dss_model_bus (m, p->value, &l->node_phases[k]);
        if (b == DSS_NONE)
            FAIL ("%s='%s' is not a bus name", pname, p->value);
        l = DSS_ITEM (m->lines, dss_line_t, idx);
        l->bus[k] = b;
    } else if (strcmp (pname, "linecode") == 0) {
        char key[256];
        dss_lower (key, sizeof key, p->value);
        l->linecode = dss_model_keep (m, key);
    } else if (strcmp (pname, "geometry") == 0) {
        char key[256];
        dss_lower (key, sizeof key, p->value);
        l->geometry = dss_model_keep (m, key);
    } else if (strcmp (pname, "length") == 0) {
        NUM (l->length);
        if (l->length < 0)
            FAIL ("length=%s is negative", p->value);
        l->has_length = 1;
    } else if (strcmp (pname, "units") == 0) {
        double u = dss_unit_m (p->value);
        if (u < 0) {
            dss_model_warn (m, "%s:%d: %s: units='%s' is no OpenDSS length unit (none, mi, kft, "
                            "km, m, ft, in, cm, mm) and reads as none, as in OpenDSS",
                            cmd->file, cmd->line, label, p->value);
            u = 0;
        }
        l->unit_m = u;
        l->has_units = u > 0;
    } else if (strcmp (pname, "phases") == 0) {
        double v;
        NUM (v);
        if (!(v >= 1 && v <= DSS_MAX_PHASES)) /* NaN too: an RPN (0 0 /) */
            FAIL ("phases=%s is out of range (1 to %d)", p->value, DSS_MAX_PHASES);
        l->phases = (int) v;
    } else if (strcmp (pname, "switch") == 0) {
        BOOL (l->is_switch);
    } else if (strcmp (pname, "enabled") == 0) {
        BOOL (l->enabled);
    } else if (strcmp (pname, "linetype") == 0) {
        int u = dss_ug_from_linetype (p->value);
        if (u >= 0)
            l->ug = u;
    } else if (strcmp (pname, "wires") == 0) {
        if (l->ug < 0)
            l->ug = 0;
    } else if (strcmp (pname, "cncables") == 0 || strcmp (pname, "tscables") == 0) {
        l->ug = 1;
    } else if (strcmp (pname, "like") == 0) {
        char key[256];
        dss_lower (key, sizeof key, p->value);
        uint32_t o = strmap_get (&m->lines.map, key);
        if (o == DSS_NONE)
            FAIL ("like='%s': no such line defined before", p->value);
        /* OpenDSS's MakeLike copies the electrical definition (line code,
         * geometry, impedances, phases, length and its units), not the
         * terminals or the state. */
        const dss_line_t *src = DSS_ITEM (m->lines, dss_line_t, o);
        l->phases = src->phases;
        l->length = src->length;
        l->has_length = src->has_length;
        l->unit_m = src->unit_m;
        l->has_units = src->has_units;
        l->linecode = src->linecode;
        l->geometry = src->geometry;
        l->ug = src->ug;
    }
    return 0;
}

static int s_apply_code (dss_model_t *m, uint32_t idx, const char *pname, const dss_param_t *p,
                         const dss_cmd_t *cmd, char *err, size_t err_len)
{
    dss_linecode_t *c = DSS_ITEM (m->codes, dss_linecode_t, idx);
    const char *label = c->label;
    if (strcmp (pname, "units") == 0) {
        double u = dss_unit_m (p->value);
        if (u < 0) {
            dss_model_warn (m, "%s:%d: %s: units='%s' is no OpenDSS length unit (none, mi, kft, "
                            "km, m, ft, in, cm, mm) and reads as none, as in OpenDSS",
                            cmd->file, cmd->line, label, p->value);
            u = 0;
        }
        c->unit_m = u;
    } else if (strcmp (pname, "c1") == 0) {
        double v;
        NUM (v);
        c->c_per_unit = v;
    } else if (strcmp (pname, "cmatrix") == 0) {
        double v;
        if (dss_value_first (p, &v) != 0)
            FAIL ("cmatrix='%s' does not start with a number", p->value);
        c->c_per_unit = v;
    } else if (strcmp (pname, "nphases") == 0) {
        double v;
        NUM (v);
        if (!(v >= 1 && v <= DSS_MAX_PHASES))
            FAIL ("nphases=%s is out of range (1 to %d)", p->value, DSS_MAX_PHASES);
        c->nphases = (int) v;
    } else if (strcmp (pname, "linetype") == 0) {
        int u = dss_ug_from_linetype (p->value);
        if (u >= 0)
            c->ug = u;
    } else if (strcmp (pname, "like") == 0) {
        char key[256];
        dss_lower (key, sizeof key, p->value);
        uint32_t o = strmap_get (&m->codes.map, key);
        if (o == DSS_NONE)
            FAIL ("like='%s': no such line code defined before", p->value);
        dss_linecode_t keep = *c;
        *c = *DSS_ITEM (m->codes, dss_linecode_t, o);
        c->label = keep.label;
        c->at = keep.at;
    }
    return 0;
}

static int s_apply_geom (dss_model_t *m, uint32_t idx, const char *pname, const dss_param_t *p,
                         const dss_cmd_t *cmd, char *err, size_t err_len)
{
    dss_geometry_t *g = DSS_ITEM (m->geoms, dss_geometry_t, idx);
    const char *label = g->label;
    if (strcmp (pname, "wire") == 0 || strcmp (pname, "wires") == 0) {
        if (g->ug < 0)
            g->ug = 0;
    } else if (strncmp (pname, "cncable", 7) == 0 || strncmp (pname, "tscable", 7) == 0) {
        g->ug = 1;
    } else if (strcmp (pname, "linetype") == 0) {
        int u = dss_ug_from_linetype (p->value);
        if (u >= 0)
            g->ug = u;
    } else if (strcmp (pname, "like") == 0) {
        char key[256];
        dss_lower (key, sizeof key, p->value);
        uint32_t o = strmap_get (&m->geoms.map, key);
        if (o == DSS_NONE)
            FAIL ("like='%s': no such line geometry defined before", p->value);
        g->ug = DSS_ITEM (m->geoms, dss_geometry_t, o)->ug;
    }
    return 0;
}

static int s_apply_xfmr (dss_model_t *m, dss_table_t *t, uint32_t idx, const char *pname,
                         const dss_param_t *p, const dss_cmd_t *cmd, char *err, size_t err_len)
{
    dss_xfmr_t *x = DSS_ITEM (*t, dss_xfmr_t, idx);
    const char *label = x->label;
    if (strcmp (pname, "windings") == 0) {
        double v;
        NUM (v);
        if (!(v >= 1 && v <= DSS_MAX_WDG))
            FAIL ("windings=%s: 1 to %d windings are supported", p->value, DSS_MAX_WDG);
        for (int w = x->nw; w < (int) v; w++)
            x->kv[w] = 12.47;
        x->nw = (int) v;
    } else if (strcmp (pname, "wdg") == 0) {
        double v;
        NUM (v);
        if (!(v >= 1 && v <= x->nw))
            FAIL ("wdg=%s: the transformer has %d windings", p->value, x->nw);
        x->active_w = (int) v - 1;
    } else if (strcmp (pname, "bus") == 0 && t == &m->xfmrs) {
        /* Transformers and autotransformers (both in m->xfmrs). */
        uint32_t b = dss_model_bus (m, p->value, NULL);
        if (b == DSS_NONE)
            FAIL ("bus='%s' is not a bus name", p->value);
        x = DSS_ITEM (*t, dss_xfmr_t, idx);
        x->bus[x->active_w] = b;
    } else if (strcmp (pname, "kv") == 0) {
        NUM (x->kv[x->active_w]);
    } else if (strcmp (pname, "buses") == 0 && t == &m->xfmrs) {
        char list[DSS_MAX_WDG][128];
        int n = dss_split_list (p->value, list, DSS_MAX_WDG);
        if (n > x->nw)
            FAIL ("buses= lists %d buses for %d windings", n, x->nw);
        for (int w = 0; w < n; w++) {
            uint32_t b = dss_model_bus (m, list[w], NULL);
            if (b == DSS_NONE)
                FAIL ("buses=: '%.100s' is not a bus name", list[w]);
            x = DSS_ITEM (*t, dss_xfmr_t, idx);
            x->bus[w] = b;
        }
    } else if (strcmp (pname, "kvs") == 0) {
        char list[DSS_MAX_WDG][128];
        int n = dss_split_list (p->value, list, DSS_MAX_WDG);
        for (int w = 0; w < n && w < x->nw; w++) {
            dss_param_t q = {.name = NULL, .value = list[w], .group = 0};
            if (dss_value_num (&q, &x->kv[w]) != 0)
                FAIL ("kvs=: '%.100s' is not a number", list[w]);
        }
    } else if (strcmp (pname, "phases") == 0) {
        double v;
        NUM (v);
        if (!(v >= 1 && v <= DSS_MAX_PHASES))
            FAIL ("phases=%s is out of range (1 to %d)", p->value, DSS_MAX_PHASES);
        x->phases = (int) v;
    } else if (strcmp (pname, "enabled") == 0) {
        BOOL (x->enabled);
    } else if (strcmp (pname, "xfmrcode") == 0 || strcmp (pname, "like") == 0) {
        dss_table_t *src = strcmp (pname, "like") == 0 ? t : &m->xcodes;
        char key[320];
        if (x->autotrans && src == t)
            dss_elem_key (DSS_C_AUTOTRANS, "autotrans", p->value, key, sizeof key);
        else
            dss_lower (key, sizeof key, p->value);
        uint32_t o = strmap_get (&src->map, key);
        if (o == DSS_NONE)
            FAIL ("%s='%s': not defined before", pname, p->value);
        const dss_xfmr_t *y = DSS_ITEM (*src, dss_xfmr_t, o);
        x->nw = y->nw;
        x->phases = y->phases;
        memcpy (x->kv, y->kv, sizeof x->kv);
        if (src == t && t == &m->xfmrs)
            memcpy (x->bus, y->bus, sizeof x->bus);
    }
    return 0;
}

static int s_apply_load (dss_model_t *m, uint32_t idx, const char *pname, const dss_param_t *p,
                         const dss_cmd_t *cmd, char *err, size_t err_len)
{
    dss_load_t *l = DSS_ITEM (m->loads, dss_load_t, idx);
    const char *label = l->label;
    if (strcmp (pname, "bus1") == 0) {
        uint32_t b = dss_model_bus (m, p->value, NULL);
        if (b == DSS_NONE)
            FAIL ("%s='%s' is not a bus name", pname, p->value);
        DSS_ITEM (m->loads, dss_load_t, idx)->bus = b;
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
        dss_lower (key, sizeof key, p->value);
        uint32_t o = strmap_get (&m->loads.map, key);
        if (o == DSS_NONE)
            FAIL ("like='%s': no such load defined before", p->value);
        dss_load_t keep = *l;
        *l = *DSS_ITEM (m->loads, dss_load_t, o);
        l->label = keep.label;
        l->at = keep.at;
    }
    return 0;
}

static int s_apply_circ (dss_model_t *m, const char *pname, const dss_param_t *p,
                         const dss_cmd_t *cmd, char *err, size_t err_len)
{
    const char *label = m->circ_label;
    if (strcmp (pname, "bus1") == 0) {
        uint32_t b = dss_model_bus (m, p->value, NULL);
        if (b == DSS_NONE)
            FAIL ("bus1='%s' is not a bus name", p->value);
        m->circ_bus = b;
    } else if (strcmp (pname, "basekv") == 0) {
        NUM (m->circ_kv);
    }
    return 0;
}

static int s_apply_pd (dss_model_t *m, uint32_t idx, const char *pname, const dss_param_t *p,
                       const dss_cmd_t *cmd, char *err, size_t err_len)
{
    dss_pd_t *d = DSS_ITEM (m->pds, dss_pd_t, idx);
    const char *label = d->label;
    if (strcmp (pname, "bus1") == 0 || strcmp (pname, "bus2") == 0) {
        int k = pname[3] - '1';
        uint32_t b = dss_model_bus (m, p->value, NULL);
        if (b == DSS_NONE)
            FAIL ("%s='%s' is not a bus name", pname, p->value);
        d = DSS_ITEM (m->pds, dss_pd_t, idx);
        d->bus[k] = b;
    } else if (strcmp (pname, "phases") == 0) {
        double v;
        NUM (v);
        if (!(v >= 1 && v <= DSS_MAX_PHASES))
            FAIL ("phases=%s is out of range (1 to %d)", p->value, DSS_MAX_PHASES);
        d->phases = (int) v;
    } else if (strcmp (pname, "enabled") == 0) {
        BOOL (d->enabled);
    } else if (strcmp (pname, "like") == 0) {
        static const char *const names[] = {[DSS_C_REACTOR] = "reactor",
                                            [DSS_C_CAPACITOR] = "capacitor",
                                            [DSS_C_FAULT] = "fault"};
        char key[320];
        dss_elem_key (d->cls, names[d->cls], p->value, key, sizeof key);
        uint32_t o = strmap_get (&m->pds.map, key);
        if (o == DSS_NONE)
            FAIL ("like='%s': no such element defined before", p->value);
        /* As for lines: the electrical definition, not the terminals or state. */
        d->phases = DSS_ITEM (m->pds, dss_pd_t, o)->phases;
    }
    return 0;
}

static int s_apply_src (dss_model_t *m, uint32_t idx, const char *pname, const dss_param_t *p,
                        const dss_cmd_t *cmd, char *err, size_t err_len)
{
    dss_src_t *v = DSS_ITEM (m->srcs, dss_src_t, idx);
    const char *label = v->label;
    if (strcmp (pname, "bus1") == 0) {
        uint32_t b = dss_model_bus (m, p->value, NULL);
        if (b == DSS_NONE)
            FAIL ("bus1='%s' is not a bus name", p->value);
        DSS_ITEM (m->srcs, dss_src_t, idx)->bus = b;
    } else if (strcmp (pname, "basekv") == 0) {
        NUM (v->kv);
    } else if (strcmp (pname, "enabled") == 0) {
        BOOL (v->enabled);
    }
    return 0;
}

static int s_apply_swt (dss_model_t *m, uint32_t idx, const char *pname, const dss_param_t *p,
                        const dss_cmd_t *cmd, char *err, size_t err_len)
{
    dss_swt_t *s = DSS_ITEM (m->swts, dss_swt_t, idx);
    const char *label = s->label;
    if (strcmp (pname, "switchedobj") == 0) {
        char key[256];
        dss_lower (key, sizeof key, p->value);
        s->obj = dss_model_keep (m, key);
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
int dss_elem_apply (dss_model_t *m, const dss_cmd_t *cmd, size_t from, char *err, size_t err_len)
{
    const char *const *props = s_props_of (m->act_cls);
    if (!props)
        return 0;
    if (from == 0 && cmd->continuation)
        m->act_pos = -1; /* positional values restart on every line, as in OpenDSS */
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
            if (k < 0) {
                m->act_pos = -1; /* OpenDSS: the next positional value is property 1 */
                continue;
            }
            m->act_pos = k;
            pname = props[k];
        }
        int rc = 0;
        switch (m->act_cls) {
        case DSS_C_LINE: rc = s_apply_line (m, m->act_idx, pname, p, cmd, err, err_len); break;
        case DSS_C_LINECODE: rc = s_apply_code (m, m->act_idx, pname, p, cmd, err, err_len); break;
        case DSS_C_GEOMETRY: rc = s_apply_geom (m, m->act_idx, pname, p, cmd, err, err_len); break;
        case DSS_C_XFMR:
        case DSS_C_AUTOTRANS:
            rc = s_apply_xfmr (m, &m->xfmrs, m->act_idx, pname, p, cmd, err, err_len);
            break;
        case DSS_C_REACTOR:
        case DSS_C_CAPACITOR:
        case DSS_C_FAULT: rc = s_apply_pd (m, m->act_idx, pname, p, cmd, err, err_len); break;
        case DSS_C_VSOURCE: rc = s_apply_src (m, m->act_idx, pname, p, cmd, err, err_len); break;
        case DSS_C_XFMRCODE:
            rc = s_apply_xfmr (m, &m->xcodes, m->act_idx, pname, p, cmd, err, err_len);
            break;
        case DSS_C_LOAD: rc = s_apply_load (m, m->act_idx, pname, p, cmd, err, err_len); break;
        case DSS_C_CIRCUIT: rc = s_apply_circ (m, pname, p, cmd, err, err_len); break;
        case DSS_C_SWT: rc = s_apply_swt (m, m->act_idx, pname, p, cmd, err, err_len); break;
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
    dss_lower (low, sizeof low, b);
    return strstr (low, "service") != NULL;
}

void dss_elem_defaults (dss_model_t *m, int c, uint32_t idx, char *label, dss_where_t at,
                        const char *key)
{
    dss_table_t *t = dss_elem_table (m, c);
    switch (c) {
    case DSS_C_LINE: {
        dss_line_t *l = DSS_ITEM (*t, dss_line_t, idx);
        l->label = label;
        l->at = at;
        l->bus[0] = l->bus[1] = DSS_NONE;
        l->ug = -1;
        l->enabled = 1;
        l->service_file = s_is_service_file (at.file);
        break;
    }
    case DSS_C_LINECODE: {
        dss_linecode_t *lc = DSS_ITEM (*t, dss_linecode_t, idx);
        lc->label = label;
        lc->at = at;
        lc->c_per_unit = -1;
        lc->ug = dss_ug_from_name (key);
        break;
    }
    case DSS_C_GEOMETRY: {
        dss_geometry_t *g = DSS_ITEM (*t, dss_geometry_t, idx);
        g->label = label;
        g->at = at;
        g->ug = -1;
        break;
    }
    case DSS_C_XFMR:
    case DSS_C_AUTOTRANS:
    case DSS_C_XFMRCODE: {
        dss_xfmr_t *x = DSS_ITEM (*t, dss_xfmr_t, idx);
        x->label = label;
        x->at = at;
        x->autotrans = c == DSS_C_AUTOTRANS;
        x->nw = 2;
        x->phases = 3;
        x->enabled = 1;
        for (int w = 0; w < DSS_MAX_WDG; w++) {
            x->bus[w] = DSS_NONE;
            x->kv[w] = 12.47;
        }
        break;
    }
    case DSS_C_LOAD: {
        dss_load_t *l = DSS_ITEM (*t, dss_load_t, idx);
        l->label = label;
        l->at = at;
        l->bus = DSS_NONE;
        l->numcust = 1;
        l->enabled = 1;
        break;
    }
    case DSS_C_REACTOR:
    case DSS_C_CAPACITOR:
    case DSS_C_FAULT: {
        dss_pd_t *d = DSS_ITEM (*t, dss_pd_t, idx);
        d->label = label;
        d->at = at;
        d->cls = c;
        d->bus[0] = d->bus[1] = DSS_NONE;
        d->phases = 3;
        d->enabled = 1;
        break;
    }
    case DSS_C_VSOURCE: {
        dss_src_t *v = DSS_ITEM (*t, dss_src_t, idx);
        v->label = label;
        v->at = at;
        v->bus = DSS_NONE;
        v->kv = 115.0;
        v->enabled = 1;
        break;
    }
    case DSS_C_SWT: {
        dss_swt_t *s = DSS_ITEM (*t, dss_swt_t, idx);
        s->label = label;
        s->at = at;
        s->normal = s->state = s->action = -1;
        s->enabled = 1;
        break;
    }
    default: break;
    }
}
