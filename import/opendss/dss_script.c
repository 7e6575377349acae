/*
 * dss_script.c - interprets the commands dss_parse.c hands out into the
 * circuit model (dss_script.h): New, Edit and Class.Name.prop=value define
 * and change elements (dss_elem.c says what their properties do);
 * Redirect/Compile, Buscoords, Clear, Open/Close, Enable/Disable/Remove
 * act on the script, the coordinates or the elements' states; commands that
 * do not change the network's structure are accepted and skipped.
 */
#include "dss_script.h"
#include "crs.h"
#include "dss_elem.h"
#include "dss_value.h"
#include "errmsg.h"
#include "fileio.h"

#include <ctype.h>
#include <stdint.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int s_new (dss_model_t *m, const dss_cmd_t *cmd, char *err, size_t err_len)
{
    if (cmd->n_params == 0
        || (cmd->params[0].name && strcmp (cmd->params[0].name, "object") != 0)) {
        return err_fail (err, err_len,
                         "%s:%d: New without an element (expected New Class.Name ...)", cmd->file,
                         cmd->line);
    }
    const char *ref = cmd->params[0].value;
    char cls[64];
    const char *name;
    if (dss_split_ref (ref, cls, sizeof cls, &name) != 0)
        return err_fail (err, err_len, "%s:%d: New '%s': expected Class.Name", cmd->file, cmd->line,
                         ref);
    int c = dss_elem_class (cls);
    if (c == DSS_C_NONE)
        return err_fail (err, err_len, "%s:%d: New %s: unknown class '%.*s'", cmd->file, cmd->line,
                         ref, (int) (strchr (ref, '.') - ref), ref);
    m->act_cls = c;
    m->act_pos = -1;
    if (c == DSS_C_IGNORED) {
        m->rep->ignored_elements++;
        return 0;
    }
    char label_buf[320];
    snprintf (label_buf, sizeof label_buf, "New %s", ref);
    char *label = dss_model_keep (m, label_buf);
    char key[320];
    dss_lower (key, sizeof key, name);
    if (!label)
        goto oom;
    if (c == DSS_C_VSOURCE && strcmp (key, "source") == 0) {
        /* Vsource.source is the circuit's own source. */
        if (!m->has_circuit)
            return err_fail (err, err_len, "%s:%d: %s before New Circuit: the circuit's source "
                             "is defined by New Circuit", cmd->file, cmd->line, label);
        m->act_cls = DSS_C_CIRCUIT;
        return dss_elem_apply (m, cmd, 1, err, err_len);
    }
    if (c == DSS_C_CIRCUIT) {
        if (m->has_circuit)
            return err_fail (err, err_len, "%s:%d: %s: a second circuit (one circuit per "
                             "import; the first is at %s:%d)", cmd->file, cmd->line, label,
                             m->circ_at.file, m->circ_at.line);
        m->has_circuit = 1;
        m->circ_label = label;
        m->circ_at.file = cmd->file;
        m->circ_at.line = cmd->line;
        m->circ_kv = 115.0; /* OpenDSS's default basekv */
        m->circ_bus = dss_model_bus (m, "sourcebus", NULL);
        snprintf (m->circ_name, sizeof m->circ_name, "%s", name);
        if (m->circ_bus == DSS_NONE)
            goto oom;
        return dss_elem_apply (m, cmd, 1, err, err_len);
    }
    dss_elem_key (c, cls, name, key, sizeof key);
    dss_table_t *t = dss_elem_table (m, c);
    int redefined;
    uint32_t idx = dss_table_new (t, key, &redefined);
    if (idx == DSS_NONE)
        goto oom;
    m->act_idx = idx;
    if (redefined)
        dss_model_warn (m, "%s:%d: %s is defined again; as in OpenDSS, its properties edit the "
                        "existing element", cmd->file, cmd->line, label);
    else {
        dss_where_t at = {cmd->file, cmd->line};
        dss_elem_defaults (m, c, idx, label, at, key);
    }
    return dss_elem_apply (m, cmd, 1, err, err_len);
oom:
    return err_fail (err, err_len, "%s:%d: out of memory", cmd->file, cmd->line);
}

/* Makes the element named by "Class.Name" the active one for Edit and the
 * Class.Name.prop=value form. 1 when found, 0 when its class is ignored, -1
 * (error written) when it does not exist. */
static int s_select (dss_model_t *m, const dss_cmd_t *cmd, const char *ref, char *err,
                     size_t err_len)
{
    char cls[64];
    const char *name;
    if (dss_split_ref (ref, cls, sizeof cls, &name) != 0)
        return err_fail (err, err_len, "%s:%d: '%s': expected Class.Name", cmd->file, cmd->line,
                         ref);
    int c = dss_elem_class (cls);
    if (c == DSS_C_NONE)
        return err_fail (err, err_len, "%s:%d: %s: unknown class '%s'", cmd->file, cmd->line, ref,
                         cls);
    m->act_pos = -1;
    if (c == DSS_C_IGNORED) {
        m->act_cls = DSS_C_IGNORED;
        return 0;
    }
    char key[320];
    dss_lower (key, sizeof key, name);
    if (c == DSS_C_CIRCUIT || (c == DSS_C_VSOURCE && strcmp (key, "source") == 0)) {
        if (!m->has_circuit)
            return err_fail (err, err_len, "%s:%d: %s: no circuit is defined yet", cmd->file,
                             cmd->line, ref);
        m->act_cls = DSS_C_CIRCUIT;
        return 1;
    }
    dss_elem_key (c, cls, name, key, sizeof key);
    uint32_t idx = strmap_get (&dss_elem_table (m, c)->map, key);
    if (idx == DSS_NONE)
        return err_fail (err, err_len, "%s:%d: %s: no such element is defined", cmd->file,
                         cmd->line, ref);
    m->act_cls = c;
    m->act_idx = idx;
    return 1;
}

/* Makes element name (its first len characters) of the active class the
 * active element: OpenDSS's "Name.prop=value" form. 1, 0 for an ignored
 * class, -1 (error written) when there is none. */
static int s_select_in_class (dss_model_t *m, const dss_cmd_t *cmd, const char *name, size_t len,
                              char *err, size_t err_len)
{
    dss_table_t *t = dss_elem_table (m, m->act_cls);
    if (m->act_cls == DSS_C_IGNORED)
        return 0;
    if (m->act_cls == DSS_C_CIRCUIT)
        return 1;
    if (!t)
        return err_fail (err, err_len, "%s:%d: '%.*s': no class is active to find it in",
                         cmd->file, cmd->line, (int) len, name);
    char key[320], raw[256], cls[64] = "";
    snprintf (raw, sizeof raw, "%.*s", (int) len, name);
    /* The class name in the keys of the shared tables. */
    if (m->act_cls == DSS_C_AUTOTRANS)
        snprintf (cls, sizeof cls, "autotrans");
    else if (m->act_cls == DSS_C_REACTOR)
        snprintf (cls, sizeof cls, "reactor");
    else if (m->act_cls == DSS_C_CAPACITOR)
        snprintf (cls, sizeof cls, "capacitor");
    else if (m->act_cls == DSS_C_FAULT)
        snprintf (cls, sizeof cls, "fault");
    dss_elem_key (m->act_cls, cls, raw, key, sizeof key);
    uint32_t idx = strmap_get (&t->map, key);
    if (idx == DSS_NONE)
        return err_fail (err, err_len, "%s:%d: %s: no such element of the active class",
                         cmd->file, cmd->line, raw);
    m->act_idx = idx;
    m->act_pos = -1;
    return 1;
}

/* Open/Close (Class.Name [terminal [conductor]]) and Enable/Disable/Remove
 * of a power-delivery element or a load. OpenDSS's Open with a conductor
 * opens that conductor only: the element still joins its buses. */
static int s_switch_cmd (dss_model_t *m, const dss_cmd_t *cmd, int is_open, int value,
                         char *err, size_t err_len)
{
    if (cmd->n_params == 0)
        return err_fail (err, err_len, "%s:%d: %s without an element", cmd->file, cmd->line,
                         cmd->verb);
    const char *ref = cmd->params[0].value;
    char cls[64];
    const char *name;
    if (dss_split_ref (ref, cls, sizeof cls, &name) != 0)
        return err_fail (err, err_len, "%s:%d: %s '%s': expected Class.Name", cmd->file, cmd->line,
                         cmd->verb, ref);
    char low[320];
    dss_lower (low, sizeof low, ref);
    int c = dss_elem_class (cls);
    if (is_open && cmd->n_params >= 3 && !cmd->params[2].name) {
        dss_param_t pc = cmd->params[2];
        double cond;
        if (dss_value_num (&pc, &cond) == 0 && cond > 0) {
            dss_model_warn (m, "%s:%d: %s %s: one conductor only; the element still joins its "
                            "buses", cmd->file, cmd->line, cmd->verb, ref);
            return 0;
        }
    }
    if (c == DSS_C_LOAD) {
        uint32_t idx = strmap_get (&m->loads.map, low + (name - ref));
        if (idx == DSS_NONE) {
            dss_model_warn (m, "%s:%d: %s %s: no such load; ignored", cmd->file, cmd->line,
                            cmd->verb, ref);
            return 0;
        }
        if (!is_open)
            DSS_ITEM (m->loads, dss_load_t, idx)->enabled = value;
        return 0;
    }
    int *open = NULL, *enabled = NULL;
    const char *label = NULL;
    if (dss_model_find_pd (m, low, &open, &enabled, &label) != 0) {
        dss_model_warn (m, "%s:%d: %s %s: no such power-delivery element or load; ignored",
                        cmd->file, cmd->line, cmd->verb, ref);
        return 0;
    }
    if (is_open)
        *open = value;
    else
        *enabled = value;
    return 0;
}

/* Buscoords FILE / LatLongCoords FILE. */
static int s_buscoords (dss_model_t *m, dss_reader_t *rd, const dss_cmd_t *cmd, int latlong,
                        char *err, size_t err_len)
{
    if (cmd->n_params == 0)
        return err_fail (err, err_len, "%s:%d: %s without a file name", cmd->file, cmd->line,
                         cmd->verb);
    char path[4096];
    if (dss_reader_resolve (rd, cmd->params[0].value, path, sizeof path) != 0)
        return err_fail (err, err_len, "%s:%d: %s: file '%s' does not exist (looked for %s)",
                         cmd->file, cmd->line, cmd->verb, cmd->params[0].value, path);
    char why[4400];
    if (dss_reader_confine (rd, path, why, sizeof why) != 0)
        return err_fail (err, err_len, "%s:%d: %s: %s", cmd->file, cmd->line, cmd->verb, why);
    return dss_script_read_coords (m, path, latlong ? 4326 : 0, latlong, err, err_len);
}

/* SetBusXY bus=NAME x=X y=Y. */
static int s_setbusxy (dss_model_t *m, const dss_cmd_t *cmd, char *err, size_t err_len)
{
    static const char *const props[] = {"bus", "x", "y", NULL};
    const char *bus = NULL;
    double xy[2] = {0, 0};
    int pos = -1;
    for (size_t i = 0; i < cmd->n_params; i++) {
        const dss_param_t *p = &cmd->params[i];
        int k = pos + 1;
        if (p->name) {
            k = -1;
            for (int j = 0; props[j] && k < 0; j++)
                if (strncmp (props[j], p->name, strlen (p->name)) == 0)
                    k = j;
        }
        if (k < 0 || k > 2)
            continue;
        pos = k;
        if (k == 0)
            bus = p->value;
        else if (dss_value_num (p, &xy[k - 1]) != 0)
            return err_fail (err, err_len, "%s:%d: SetBusXY: %s='%s' is not a number", cmd->file,
                             cmd->line, props[k], p->value);
    }
    if (!bus)
        return err_fail (err, err_len, "%s:%d: SetBusXY without bus=", cmd->file, cmd->line);
    uint32_t b = dss_model_bus (m, bus, NULL);
    if (b == DSS_NONE)
        return err_fail (err, err_len, "%s:%d: SetBusXY: '%s' is not a bus name", cmd->file,
                         cmd->line, bus);
    m->bus[b].x = xy[0];
    m->bus[b].y = xy[1];
    m->bus[b].has_xy = 1;
    m->bus[b].geo = 0;
    m->coords_given = 1;
    m->rep->coord_rows++;
    return 0;
}

/* Reads one coordinate file into the bus table. */
int dss_script_read_coords (dss_model_t *m, const char *path, int32_t from_srid, int lat_first,
                            char *err, size_t err_len)
{
    char *buf = file_read (path, NULL, err, err_len);
    if (!buf)
        return -1;
    const crs_t *crs = NULL;
    int geo = from_srid > 0;
    if (from_srid > 0 && from_srid != m->opts->srid
        && !(crs = dss_model_crs (m, from_srid, err, err_len))) {
        free (buf);
        return -1;
    }
    m->coords_given = 1;
    int lineno = 0, rows = 0, seen = 0;
    for (char *ln = buf, *next; ln; ln = next) {
        next = strchr (ln, '\n');
        if (next)
            *next++ = '\0';
        lineno++;
        char *f[3];
        int nf = dss_split_fields (ln, f, 3);
        if (nf == 0 || (nf == 1 && !f[0][0]))
            continue;
        if (!f[0][0]) {
            dss_model_warn (m, "%s:%d: coordinate row without a bus name ignored", path, lineno);
            continue;
        }
        int first = !seen;
        seen = 1;
        dss_param_t px = {.value = nf > 1 ? f[1] : (char *) ""},
                    py = {.value = nf > 2 ? f[2] : (char *) ""};
        double x, y;
        if (nf < 3 || dss_value_num (&px, &x) != 0 || dss_value_num (&py, &y) != 0) {
            double t;
            if (first && nf == 3 && dss_value_num (&px, &t) != 0 && dss_value_num (&py, &t) != 0)
                continue; /* a header row such as "Bus,X,Y" */
            err_set (err, err_len, "%s:%d: expected 'bus, %s' with numeric values", path, lineno,
                     lat_first ? "latitude, longitude" : "x, y");
            free (buf);
            return -1;
        }
        if (lat_first) {
            double t = x;
            x = y;
            y = t;
        }
        if (crs && !crs_fwd (crs, x, y, &x, &y)) {
            err_set (err, err_len, "%s:%d: bus '%s' at (%g, %g) has no place in EPSG:%d", path,
                     lineno, f[0], x, y, (int) m->opts->srid);
            free (buf);
            return -1;
        }
        uint32_t b = dss_model_bus (m, f[0], NULL);
        if (b == DSS_NONE) {
            err_set (err, err_len, "%s:%d: '%s' is not a bus name", path, lineno, f[0]);
            free (buf);
            return -1;
        }
        m->bus[b].x = x;
        m->bus[b].y = y;
        m->bus[b].has_xy = 1;
        m->bus[b].geo = geo;
        rows++;
    }
    m->rep->coord_rows += (uint32_t) rows;
    free (buf);
    return 0;
}

static int s_is_word (const char *w)
{
    if (!(isalpha ((unsigned char) w[0]) || w[0] == '_'))
        return 0;
    for (const char *p = w; *p; p++)
        if (!(isalnum ((unsigned char) *p) || *p == '_'))
            return 0;
    return 1;
}

/* OpenDSS's commands in its own order (ExecCommands.pas), which decides
 * abbreviations: a word is the command it equals, else the first one it
 * starts ("redir" is redirect, "b" buildy, "bus" buscoords). */
static const char *const s_commands[] = {
    "new", "edit", "more", "m", "~", "select", "save", "show", "solve", "enable", "disable",
    "plot", "reset", "compile", "set", "dump", "open", "close", "//", "redirect", "help",
    "quit", "?", "next", "panel", "sample", "clear", "about", "calcvoltagebases",
    "setkvbase", "buildy", "get", "init", "export", "fileedit", "voltages", "currents",
    "powers", "seqvoltages", "seqcurrents", "seqpowers", "losses", "phaselosses",
    "cktlosses", "allocateloads", "formedit", "totals", "capacity", "classes",
    "userclasses", "zsc", "zsc10", "zscrefresh", "ysc", "puvoltages", "varvalues",
    "varnames", "buscoords", "makebuslist", "makeposseq", "reduce", "interpolate",
    "alignfile", "top", "rotate", "vdiff", "summary", "distribute", "di_plot",
    "comparecases", "yearlycurves", "cd", "visualize", "closedi", "doscmd", "estimate",
    "reconductor", "_initsnap", "_solvenocontrol", "_samplecontrols", "_docontrolactions",
    "_showcontrolqueue", "_solvedirect", "_solvepflow", "addbusmarker", "uuids",
    "setloadandgenkv", "cvrtloadshapes", "nodediff", "rephase", "setbusxy",
    "updatestorage", "obfuscate", "latlongcoords", "batchedit", "pstcalc", "variable",
    "reprocessbuses", "clearbusmarkers", "relcalc", "var", "cleanup", "finishtimestep",
    "nodelist", "connect", "disconnect", "remove", "calcincmatrix", "calcincmatrix_o",
    "refine_buslevels", "calclaplacian", "exportoverloads", "exportvviolations", "zsc012",
    "allpceatbus", "allpdeatbus", "totalpowers", "giscoords", "clearall", "comhelp",
    "firstobj", "nextobj", "countobj", "activeobj", "classmembers", "newactor", "wait",
    "solveall", "aggregateprofiles", "tear_circuit", "abort", "clone", "pushcompatflags",
    "popcompatflags", "setcompatflag", "unsetcompatflag", "clearcompatflags", NULL};

/* Commands that change what OpenDSS solves but not which buses the
 * network joins or where they are; the import warns that it does not apply
 * them. */
static const char *const s_not_applied[] = {"batchedit", "reduce", "rephase", "rotate",
                                            "connect", "disconnect", "makeposseq", NULL};

/* The command a (lower-case) word stands for, NULL when OpenDSS has none. */
static const char *s_command (const char *w)
{
    int k = dss_in_list (s_commands, w);
    if (k >= 0)
        return s_commands[k];
    size_t n = strlen (w);
    for (int i = 0; s_commands[i]; i++)
        if (strncmp (s_commands[i], w, n) == 0)
            return s_commands[i];
    /* Not an OpenDSS command, but a name other tools write for buscoords. */
    if (strcmp (w, "buscoordinates") == 0)
        return "buscoords";
    return NULL;
}

int dss_script_command (dss_model_t *m, dss_reader_t *rd, const dss_cmd_t *cmd, char *err,
                        size_t err_len)
{
    const char *v = cmd->verb;
    if (cmd->continuation) {
        if (m->act_cls == DSS_C_NONE)
            return err_fail (err, err_len,
                             "%s:%d: a '~' line with no command before it to continue", cmd->file,
                             cmd->line);
        return dss_elem_apply (m, cmd, 0, err, err_len);
    }
    if (!v) {
        /* prop=value ... edits the active element, Name.prop=value an element
         * of the active class, Class.Name.prop=value any element (OpenDSS's
         * ParseObjName: the object is what comes before the second dot). */
        const dss_param_t *p0 = &cmd->params[0];
        if (!p0->name)
            return err_fail (err, err_len, "%s:%d: '%s' is not an OpenDSS command", cmd->file,
                             cmd->line, p0->value);
        const char *d1 = strchr (p0->name, '.'), *d2 = d1 ? strchr (d1 + 1, '.') : NULL;
        const char *prop = d2 ? d2 + 1 : d1 ? d1 + 1 : p0->name;
        int rc;
        if (d2) {
            char ref[256];
            snprintf (ref, sizeof ref, "%.*s", (int) (d2 - p0->name), p0->name);
            rc = s_select (m, cmd, ref, err, err_len);
        } else if (d1) {
            rc = s_select_in_class (m, cmd, p0->name, (size_t) (d1 - p0->name), err, err_len);
        } else if (m->act_cls == DSS_C_NONE) {
            return err_fail (err, err_len, "%s:%d: '%s=%s': no element is active to set it on",
                             cmd->file, cmd->line, p0->name, p0->value);
        } else {
            m->act_pos = -1;
            rc = 1;
        }
        if (rc <= 0)
            return rc;
        dss_param_t first = {.name = (char *) (uintptr_t) prop, .value = p0->value,
                             .group = p0->group};
        dss_cmd_t one = *cmd;
        one.params = &first;
        one.n_params = 1;
        if (dss_elem_apply (m, &one, 0, err, err_len) != 0)
            return -1;
        return dss_elem_apply (m, cmd, 1, err, err_len);
    }
    const char *word = v;
    v = s_command (word);
    if (!v) {
        if (strchr (word, '.'))
            return 0; /* "Class.Name" alone selects an element: harmless */
        if (s_is_word (word)) {
            m->rep->ignored_commands++;
            dss_model_warn (m, "%s:%d: unknown command '%s' ignored", cmd->file, cmd->line, word);
            return 0;
        }
        return err_fail (err, err_len, "%s:%d: '%s' is not an OpenDSS command", cmd->file,
                         cmd->line, word);
    }
    if (strcmp (v, "more") == 0 || strcmp (v, "m") == 0 || strcmp (v, "~") == 0) {
        dss_cmd_t c2 = *cmd;
        c2.continuation = 1;
        return dss_script_command (m, rd, &c2, err, err_len);
    }
    if (strcmp (v, "new") == 0)
        return s_new (m, cmd, err, err_len);
    if (strcmp (v, "edit") == 0) {
        if (cmd->n_params == 0)
            return err_fail (err, err_len, "%s:%d: Edit without an element", cmd->file, cmd->line);
        int rc = s_select (m, cmd, cmd->params[0].value, err, err_len);
        if (rc <= 0)
            return rc;
        return dss_elem_apply (m, cmd, 1, err, err_len);
    }
    if (strcmp (v, "redirect") == 0 || strcmp (v, "compile") == 0) {
        const char *f = cmd->n_params ? cmd->params[0].value : "";
        m->act_cls = DSS_C_NONE;
        if (dss_reader_push (rd, f, cmd->line, v[0] == 'c', err, err_len) != 0)
            return -1;
        return 0;
    }
    if (strcmp (v, "buscoords") == 0 || strcmp (v, "latlongcoords") == 0)
        return s_buscoords (m, rd, cmd, v[0] == 'l', err, err_len);
    if (strcmp (v, "setbusxy") == 0)
        return s_setbusxy (m, cmd, err, err_len);
    if (strcmp (v, "cd") == 0) {
        if (cmd->n_params && dss_reader_chdir (rd, cmd->params[0].value) != 0)
            dss_model_warn (m, "%s:%d: CD '%s': no such folder; ignored", cmd->file, cmd->line,
                            cmd->params[0].value);
        return 0;
    }
    if (strcmp (v, "clear") == 0 || strcmp (v, "clearall") == 0) {
        /* OpenDSS forgets every circuit on Clear; so does the import, but
         * it keeps the coordinates by bus name for a circuit compiled again. */
        if (dss_model_clear (m) != 0)
            return err_fail (err, err_len, "%s:%d: out of memory", cmd->file, cmd->line);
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
    if (dss_in_list (s_not_applied, v) >= 0)
        dss_model_warn (m, "%s:%d: %s is not applied by the importer", cmd->file, cmd->line, v);
    return 0;
}
