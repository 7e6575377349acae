/*
 * dss_script.c - interprets the commands dss_parse.c hands out into the
 * circuit model (dss_script.h): New, Edit and Class.Name.prop=value define
 * and change elements (dss_elem.c says what their properties do);
 * Redirect/Compile, Buscoords, Clear, Open/Close, Enable/Disable/Remove
 * act on the script, the coordinates or the elements' states; commands that
 * do not change the network's structure are accepted and skipped.
 */
#include "dss_script.h"
#include "dss_elem.h"
#include "dss_value.h"
#include "errmsg.h"
#include "fileio.h"

#include <ctype.h>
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
    char key[256];
    dss_lower (key, sizeof key, name);
    if (!label)
        goto oom;
    if (c == DSS_C_CIRCUIT) {
        /* The circuit is the Vsource "source"; other sources are not feeder roots. */
        if (strcmp (cls, "vsource") == 0 && (strcmp (key, "source") != 0 || !m->has_circuit)) {
            dss_model_warn (m, "%s:%d: %s: only the circuit's own source is a feeder root; "
                               "this source is ignored", cmd->file, cmd->line, label);
            m->act_cls = DSS_C_IGNORED;
            m->rep->ignored_elements++;
            return 0;
        }
        if (strcmp (cls, "circuit") == 0) {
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
        }
        return dss_elem_apply (m, cmd, 1, err, err_len);
    }
    dss_table_t *t = dss_elem_table (m, c);
    int redefined;
    uint32_t idx = dss_table_new (t, key, &redefined);
    if (idx == DSS_NONE)
        goto oom;
    if (redefined)
        dss_model_warn (m, "%s:%d: %s is defined again; the new definition replaces the old one",
                cmd->file, cmd->line, label);
    m->act_idx = idx;
    dss_where_t at = {cmd->file, cmd->line};
    dss_elem_defaults (m, c, idx, label, at, key);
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
    char key[256];
    dss_lower (key, sizeof key, name);
    if (c == DSS_C_CIRCUIT) {
        if (!m->has_circuit || (strcmp (cls, "vsource") == 0 && strcmp (key, "source") != 0)) {
            m->act_cls = DSS_C_IGNORED;
            return 0;
        }
        m->act_cls = DSS_C_CIRCUIT;
        return 1;
    }
    uint32_t idx = strmap_get (&dss_elem_table (m, c)->map, key);
    if (idx == DSS_NONE)
        return err_fail (err, err_len, "%s:%d: %s: no such element is defined", cmd->file,
                         cmd->line, ref);
    m->act_cls = c;
    m->act_idx = idx;
    return 1;
}

/* Open/Close/Enable/Disable/Remove of a line, transformer or load. */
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
    char key[256];
    dss_lower (key, sizeof key, name);
    int c = dss_elem_class (cls);
    dss_table_t *t = (c == DSS_C_LINE || c == DSS_C_XFMR || c == DSS_C_LOAD)
                         ? dss_elem_table (m, c) : NULL;
    uint32_t idx = t ? strmap_get (&t->map, key) : DSS_NONE;
    if (!t || idx == DSS_NONE) {
        dss_model_warn (m, "%s:%d: %s %s: no such line, transformer or load; ignored", cmd->file,
                cmd->line, cmd->verb, ref);
        return 0;
    }
    if (c == DSS_C_LINE) {
        dss_line_t *l = DSS_ITEM (*t, dss_line_t, idx);
        if (is_open)
            l->open = value;
        else
            l->enabled = value;
    } else if (c == DSS_C_XFMR) {
        dss_xfmr_t *x = DSS_ITEM (*t, dss_xfmr_t, idx);
        if (is_open)
            x->open = value;
        else
            x->enabled = value;
    } else if (!is_open)
        DSS_ITEM (*t, dss_load_t, idx)->enabled = value;
    return 0;
}

/* Reads a Buscoords file: rows "bus, x, y" (commas or white space; more
 * columns are ignored; a first row whose x and y are not numbers is a header). */
static int s_buscoords (dss_model_t *m, dss_reader_t *rd, const dss_cmd_t *cmd, char *err,
                        size_t err_len)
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
    return dss_script_read_coords (m, path, err, err_len);
}

/* Reads one coordinate file into the bus table. */
int dss_script_read_coords (dss_model_t *m, const char *path, char *err, size_t err_len)
{
    char *buf = file_read (path, NULL, err, err_len);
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
            dss_model_warn (m, "%s:%d: coordinate row without a bus name ignored", path, lineno);
            continue;
        }
        int first = !seen;
        seen = 1;
        char *e1 = NULL, *e2 = NULL;
        double x = nf == 3 ? strtod (f[1], &e1) : NAN, y = nf == 3 ? strtod (f[2], &e2) : NAN;
        if (nf < 3 || *e1 || *e2 || !isfinite (x) || !isfinite (y)) {
            if (first && nf == 3 && e1 == f[1] && e2 == f[2])
                continue; /* a header row such as "Bus,X,Y" */
            err_set (err, err_len, "%s:%d: expected 'bus, x, y' with numeric x and y", path,
                     lineno);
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
        /* Class.Name.prop=value ... sets properties of an existing element. */
        const dss_param_t *p0 = &cmd->params[0];
        if (!p0->name)
            return err_fail (err, err_len, "%s:%d: '%s' is not an OpenDSS command", cmd->file,
                             cmd->line, p0->value);
        const char *last = strrchr (p0->name, '.');
        if (!last || last == p0->name)
            return err_fail (err, err_len, "%s:%d: '%s=%s' is not a command", cmd->file, cmd->line,
                             p0->name, p0->value);
        char ref[256];
        snprintf (ref, sizeof ref, "%.*s", (int) (last - p0->name), p0->name);
        int rc = s_select (m, cmd, ref, err, err_len);
        if (rc <= 0)
            return rc;
        dss_param_t first = {.name = p0->name + (last - p0->name) + 1, .value = p0->value, .group = p0->group};
        dss_cmd_t one = *cmd;
        one.params = &first;
        one.n_params = 1;
        if (dss_elem_apply (m, &one, 0, err, err_len) != 0)
            return -1;
        return dss_elem_apply (m, cmd, 1, err, err_len);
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
        if (dss_reader_push (rd, f, cmd->line, err, err_len) != 0)
            return -1;
        return 0;
    }
    if (strcmp (v, "buscoords") == 0 || strcmp (v, "buscoordinates") == 0)
        return s_buscoords (m, rd, cmd, err, err_len);
    if (strcmp (v, "clear") == 0 || strcmp (v, "clearall") == 0) {
        /* OpenDSS forgets every circuit on Clear; so does the import. */
        dss_model_free (m);
        dss_model_init (m, m->opts, m->rep);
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
        dss_model_warn (m, "%s:%d: BatchEdit is not applied by the importer", cmd->file, cmd->line);
        return 0;
    }
    if (dss_in_list (s_harmless, v) >= 0)
        return 0;
    if (strchr (v, '.')) {
        /* "Class.Name" alone selects an element: harmless. */
        return 0;
    }
    if (s_is_word (v)) {
        m->rep->ignored_commands++;
        dss_model_warn (m, "%s:%d: unknown command '%s' ignored", cmd->file, cmd->line, v);
        return 0;
    }
    return err_fail (err, err_len, "%s:%d: '%s' is not an OpenDSS command", cmd->file, cmd->line,
                     v);
}
