/*
 * swmm.c - the SWMM 5 `.inp` sewer importer (see swmm.h).
 *
 * The file is read whole into memory and parsed in one pass into plain
 * records (nodes, links, coordinates, vertices) whose names point into the
 * file buffer. Names are resolved only afterwards, because SWMM allows the
 * sections in any order ([COORDINATES] usually comes last). Then the
 * stored arrays are built in temporaries, pumps are mapped to power buses,
 * and only when everything has succeeded is the area's sewer layer
 * allocated and filled - so a failed import cannot leave half a layer.
 *
 * Line numbers in errors are 1-based lines of the .inp file (or of the pump
 * table for its own errors).
 */
#include "swmm.h"
#include "errmsg.h"
#include "fileio.h"
#include "nearest.h"
#include "sbuf.h"
#include "strmap.h"
#include "vec.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define NONE UINT32_MAX
#define MAX_TOKENS 16
#define LINK_PUMP 4 /* internal link kind beside swmm_link_kind_t */

/* A regulator (orifice, weir, outlet) joining two nodes drawn at the same
 * point is a point structure: it gets this nominal length so that the
 * flood front passes it at almost no cost and area_validate's "length > 0"
 * holds. */
#define REGULATOR_POINT_LENGTH_M 1.0

typedef enum {
    SEC_NONE = 0,
    SEC_SKIP,
    SEC_JUNCTIONS,
    SEC_OUTFALLS,
    SEC_STORAGE,
    SEC_DIVIDERS,
    SEC_CONDUITS,
    SEC_ORIFICES,
    SEC_WEIRS,
    SEC_OUTLETS,
    SEC_PUMPS,
    SEC_COORDINATES,
    SEC_VERTICES
} sec_t;

/* Every section SWMM 5.2 defines, engine and GUI alike; the ones the sewer
 * layer reads map to their own parser, the others are skipped. */
static const struct {
    const char *name;
    sec_t sec;
} s_sections[] = {
    {"JUNCTIONS", SEC_JUNCTIONS}, {"OUTFALLS", SEC_OUTFALLS}, {"STORAGE", SEC_STORAGE},
    {"DIVIDERS", SEC_DIVIDERS}, {"CONDUITS", SEC_CONDUITS}, {"ORIFICES", SEC_ORIFICES},
    {"WEIRS", SEC_WEIRS}, {"OUTLETS", SEC_OUTLETS}, {"PUMPS", SEC_PUMPS},
    {"COORDINATES", SEC_COORDINATES}, {"VERTICES", SEC_VERTICES},
    {"TITLE", SEC_SKIP}, {"OPTIONS", SEC_SKIP}, {"FILES", SEC_SKIP}, {"RAINGAGES", SEC_SKIP},
    {"TEMPERATURE", SEC_SKIP}, {"EVAPORATION", SEC_SKIP}, {"ADJUSTMENTS", SEC_SKIP},
    {"SUBCATCHMENTS", SEC_SKIP}, {"SUBAREAS", SEC_SKIP}, {"INFILTRATION", SEC_SKIP},
    {"LID_CONTROLS", SEC_SKIP}, {"LID_USAGE", SEC_SKIP}, {"AQUIFERS", SEC_SKIP},
    {"GROUNDWATER", SEC_SKIP}, {"GWF", SEC_SKIP}, {"SNOWPACKS", SEC_SKIP},
    {"XSECTIONS", SEC_SKIP}, {"TRANSECTS", SEC_SKIP}, {"STREETS", SEC_SKIP},
    {"INLETS", SEC_SKIP}, {"INLET_USAGE", SEC_SKIP}, {"LOSSES", SEC_SKIP},
    {"CONTROLS", SEC_SKIP}, {"POLLUTANTS", SEC_SKIP}, {"LANDUSES", SEC_SKIP},
    {"COVERAGES", SEC_SKIP}, {"LOADINGS", SEC_SKIP}, {"BUILDUP", SEC_SKIP},
    {"WASHOFF", SEC_SKIP}, {"TREATMENT", SEC_SKIP}, {"INFLOWS", SEC_SKIP}, {"DWF", SEC_SKIP},
    {"RDII", SEC_SKIP}, {"HYDROGRAPHS", SEC_SKIP}, {"CURVES", SEC_SKIP},
    {"TIMESERIES", SEC_SKIP}, {"PATTERNS", SEC_SKIP}, {"REPORT", SEC_SKIP},
    {"EVENTS", SEC_SKIP}, {"MAP", SEC_SKIP}, {"POLYGONS", SEC_SKIP}, {"SYMBOLS", SEC_SKIP},
    {"LABELS", SEC_SKIP}, {"BACKDROP", SEC_SKIP}, {"TAGS", SEC_SKIP}, {"PROFILES", SEC_SKIP},
};

static const char *s_node_kinds[] = {"junction", "outfall", "storage", "divider"};
static const char *s_link_kinds[] = {"conduit", "orifice", "weir", "outlet", "pump"};
static const char *s_node_sections[] = {"JUNCTIONS", "OUTFALLS", "STORAGE", "DIVIDERS"};
static const char *s_link_sections[] = {"CONDUITS", "ORIFICES", "WEIRS", "OUTLETS", "PUMPS"};

const char *swmm_node_kind_name (int kind)
{
    return kind >= 0 && kind <= SWMM_NODE_DIVIDER ? s_node_kinds[kind] : NULL;
}

const char *swmm_link_kind_name (int kind)
{
    return kind >= 0 && kind <= SWMM_LINK_OUTLET ? s_link_kinds[kind] : NULL;
}

void swmm_opts_defaults (swmm_opts_t *opts)
{
    memset (opts, 0, sizeof *opts);
    opts->coord_unit_m = 1.0;
    opts->length_unit_m = 1.0;
    opts->length_source = SWMM_LENGTH_POLYLINE;
    opts->max_pump_distance_m = 500.0;
    opts->pump_map_csv = NULL;
    opts->unmapped = SWMM_UNMAPPED_FAIL;
    opts->allow_unknown_sections = false;
}

void swmm_report_free (swmm_report_t *r)
{
    if (!r)
        return;
    free (r->unmapped_names);
    free (r->unmapped_distance_m);
    free (r->node_name);
    free (r->node_kind);
    free (r->link_name);
    free (r->link_kind);
    free (r->pump_name);
    free (r->pump_outlet);
    free (r->pool_);
    memset (r, 0, sizeof *r);
}

/* ---- records and the parse context ------------------------------------ */

typedef struct {
    const char *name;
    uint32_t line;
    uint8_t kind;
    uint8_t has_xy;
    double x, y;      /* metres in the area's SRID */
    uint32_t xy_line;
    uint32_t out;     /* stored sewer node index, NONE when dropped */
} node_rec_t;

typedef struct {
    const char *name, *from_s, *to_s;
    uint32_t line;
    uint8_t kind;     /* swmm_link_kind_t or LINK_PUMP */
    uint32_t from, to;/* node record indexes once resolved */
    double len_col;   /* Length column in file units; NAN when the section has none */
    uint32_t nvert;   /* interior [VERTICES] rows */
} link_rec_t;

typedef struct {
    const char *name;
    double x, y;      /* metres in the area's SRID */
    uint32_t line;
} pt_rec_t;

typedef struct {
    const char *path;
    char *err;
    size_t err_len;
    swmm_opts_t o;
    swmm_report_t *rep;

    char *buf;
    size_t len;
    const char *sec_name; /* the current section, for messages */

    node_rec_t *nodes;
    uint32_t n_nodes;
    size_t cap_nodes;
    link_rec_t *links;
    uint32_t n_links;
    size_t cap_links;
    pt_rec_t *coords;
    uint32_t n_coords;
    size_t cap_coords;
    pt_rec_t *verts;
    uint32_t n_verts;
    size_t cap_verts;
    strmap_t node_h, link_h; /* record index by name, case-insensitive */
} ctx_t;

static int s_fail_in (ctx_t *c, const char *path, uint32_t line, const char *fmt, ...)
    __attribute__ ((format (printf, 4, 5)));
static int s_fail (ctx_t *c, uint32_t line, const char *fmt, ...)
    __attribute__ ((format (printf, 3, 4)));

static void s_vfail (ctx_t *c, const char *path, uint32_t line, const char *fmt, va_list ap)
    __attribute__ ((format (printf, 4, 0)));

static void s_vfail (ctx_t *c, const char *path, uint32_t line, const char *fmt, va_list ap)
{
    char msg[1024];
    vsnprintf (msg, sizeof msg, fmt, ap);
    if (line)
        err_set (c->err, c->err_len, "%s:%u: %s", path, line, msg);
    else
        err_set (c->err, c->err_len, "%s: %s", path, msg);
}

/* Writes "PATH:LINE: message" (or "PATH: message" for line 0) to err and
 * returns -1; s_fail names the .inp file, s_fail_in another file. */
static int s_fail_in (ctx_t *c, const char *path, uint32_t line, const char *fmt, ...)
{
    va_list ap;
    va_start (ap, fmt);
    s_vfail (c, path, line, fmt, ap);
    va_end (ap);
    return -1;
}

static int s_fail (ctx_t *c, uint32_t line, const char *fmt, ...)
{
    va_list ap;
    va_start (ap, fmt);
    s_vfail (c, c->path, line, fmt, ap);
    va_end (ap);
    return -1;
}

static int s_oom (ctx_t *c)
{
    return s_fail (c, 0, "out of memory");
}

/* Makes room for record n of a growing record array (VEC_RESERVE), the
 * count staying a uint32_t index. 0 / -1 when out of memory. */
#define RESERVE_REC(arr, cap, n) \
    ((n) == UINT32_MAX || VEC_RESERVE (arr, cap, (size_t) (n) + 1) != 0 ? -1 : 0)

static int s_lower (int ch)
{
    return ch >= 'A' && ch <= 'Z' ? ch - 'A' + 'a' : ch;
}

static bool s_same_name (const char *a, const char *b)
{
    for (; *a && *b; a++, b++)
        if (s_lower ((unsigned char) *a) != s_lower ((unsigned char) *b))
            return false;
    return *a == *b;
}

/* ---- lines and tokens ------------------------------------------------- */

static bool s_space (char ch)
{
    return ch == ' ' || ch == '\t' || ch == '\r' || ch == '\v' || ch == '\f';
}

/* Splits a line in place into whitespace-separated tokens, a double-quoted
 * token being one token with its spaces. A ';' outside quotes starts a
 * comment. Returns the number of tokens (only the first MAX_TOKENS are
 * kept), or -1 for an unclosed quote. */
static int s_tokens (char *p, char **tok)
{
    int n = 0;
    for (;;) {
        while (s_space (*p))
            p++;
        if (!*p || *p == ';')
            return n;
        char *start;
        if (*p == '"') {
            start = ++p;
            while (*p && *p != '"')
                p++;
            if (!*p)
                return -1;
        } else {
            start = p;
            while (*p && !s_space (*p) && *p != ';')
                p++;
        }
        char stop = *p;
        *p = '\0';
        if (n < MAX_TOKENS)
            tok[n] = start;
        n++;
        if (stop == ';' || stop == '\0')
            return n;
        p++;
    }
}

static bool s_number (const char *s, double *out)
{
    char *end;
    if (!*s)
        return false;
    double v = strtod (s, &end);
    if (*end || !isfinite (v))
        return false;
    *out = v;
    return true;
}

/* Parses a section header line ("[NAME]", already trimmed of comments and
 * leading blanks) into the section. */
static int s_header (ctx_t *c, char *p, uint32_t line, sec_t *sec)
{
    char *end = p + strlen (p);
    while (end > p && s_space (end[-1]))
        *--end = '\0';
    const char *semi = strchr (p, ';');
    size_t n = semi ? (size_t) (semi - p) : strlen (p);
    while (n > 0 && s_space (p[n - 1]))
        n--;
    if (n < 3 || p[n - 1] != ']')
        return s_fail (c, line, "malformed section header '%.40s' (expected [NAME])", p);
    for (size_t i = 1; i + 1 < n; i++)
        if (s_space (p[i]) || p[i] == '[' || p[i] == ']')
            return s_fail (c, line, "malformed section header '%.*s' (expected [NAME])",
                           (int) (n < 40 ? n : 40), p);
    p[n - 1] = '\0';
    const char *name = p + 1;
    for (size_t i = 0; i < sizeof s_sections / sizeof s_sections[0]; i++)
        if (s_same_name (s_sections[i].name, name)) {
            *sec = s_sections[i].sec;
            c->sec_name = s_sections[i].name;
            if (*sec == SEC_SKIP && c->rep)
                c->rep->sections_skipped++;
            return 0;
        }
    if (!c->o.allow_unknown_sections)
        return s_fail (c, line, "unknown section [%s]: SWMM 5 defines no such section "
                                "(allow_unknown_sections skips it)", name);
    *sec = SEC_SKIP;
    c->sec_name = "?";
    if (c->rep)
        c->rep->sections_skipped++;
    return 0;
}

/* Fewest fields SWMM's own reader accepts per row, so that a row cut short
 * (a truncated file) is refused rather than half-read. */
static int s_min_fields (sec_t sec)
{
    switch (sec) {
    case SEC_JUNCTIONS: return 2;
    case SEC_OUTFALLS: return 3;
    case SEC_STORAGE: return 5;
    case SEC_DIVIDERS: return 4;
    case SEC_CONDUITS: return 7;
    case SEC_ORIFICES: case SEC_WEIRS: case SEC_OUTLETS: return 6;
    case SEC_PUMPS: return 4;
    case SEC_COORDINATES: case SEC_VERTICES: return 3;
    default: return 0;
    }
}

static const char *s_field_names[][3] = {
    [SEC_COORDINATES] = {"node", "X-Coord", "Y-Coord"},
    [SEC_VERTICES] = {"link", "X-Coord", "Y-Coord"},
};

static int s_row (ctx_t *c, sec_t sec, char **tok, int ntok, uint32_t line)
{
    if (ntok < s_min_fields (sec))
        return s_fail (c, line, "[%s] %s: %d field%s, need at least %d (truncated line?)",
                       c->sec_name, tok[0], ntok, ntok == 1 ? "" : "s", s_min_fields (sec));
    swmm_report_t *r = c->rep;
    switch (sec) {
    case SEC_JUNCTIONS: case SEC_OUTFALLS: case SEC_STORAGE: case SEC_DIVIDERS: {
        double elev;
        if (!s_number (tok[1], &elev))
            return s_fail (c, line, "[%s] %s: elevation '%s' is not a number",
                           c->sec_name, tok[0], tok[1]);
        if (RESERVE_REC (c->nodes, c->cap_nodes, c->n_nodes))
            return s_oom (c);
        node_rec_t *n = &c->nodes[c->n_nodes++];
        memset (n, 0, sizeof *n);
        n->name = tok[0];
        n->line = line;
        n->kind = sec == SEC_JUNCTIONS ? SWMM_NODE_JUNCTION
                : sec == SEC_OUTFALLS  ? SWMM_NODE_OUTFALL
                : sec == SEC_STORAGE   ? SWMM_NODE_STORAGE
                                       : SWMM_NODE_DIVIDER;
        n->out = NONE;
        if (r) {
            uint32_t *cnt[] = {&r->junctions, &r->outfalls, &r->storage, &r->dividers};
            (*cnt[n->kind])++;
        }
        return 0;
    }
    case SEC_CONDUITS: case SEC_ORIFICES: case SEC_WEIRS: case SEC_OUTLETS: case SEC_PUMPS: {
        double len = NAN;
        if (sec == SEC_CONDUITS) {
            double rough;
            if (!s_number (tok[3], &len))
                return s_fail (c, line, "[CONDUITS] %s: length '%s' is not a number", tok[0], tok[3]);
            if (!s_number (tok[4], &rough))
                return s_fail (c, line, "[CONDUITS] %s: roughness '%s' is not a number",
                               tok[0], tok[4]);
        }
        if (RESERVE_REC (c->links, c->cap_links, c->n_links))
            return s_oom (c);
        link_rec_t *l = &c->links[c->n_links++];
        memset (l, 0, sizeof *l);
        l->name = tok[0];
        l->from_s = tok[1];
        l->to_s = tok[2];
        l->line = line;
        l->len_col = len;
        l->kind = sec == SEC_CONDUITS ? SWMM_LINK_CONDUIT
                : sec == SEC_ORIFICES ? SWMM_LINK_ORIFICE
                : sec == SEC_WEIRS    ? SWMM_LINK_WEIR
                : sec == SEC_OUTLETS  ? SWMM_LINK_OUTLET
                                      : LINK_PUMP;
        l->from = l->to = NONE;
        if (r) {
            uint32_t *cnt[] = {&r->conduits, &r->orifices, &r->weirs, &r->outlets, &r->pumps};
            (*cnt[l->kind])++;
        }
        return 0;
    }
    case SEC_COORDINATES: case SEC_VERTICES: {
        double x, y;
        for (int i = 1; i <= 2; i++)
            if (!s_number (tok[i], i == 1 ? &x : &y))
                return s_fail (c, line, "[%s] %s: %s '%s' is not a number", c->sec_name, tok[0],
                               s_field_names[sec][i], tok[i]);
        bool coords = sec == SEC_COORDINATES;
        pt_rec_t **v = coords ? &c->coords : &c->verts;
        uint32_t *n = coords ? &c->n_coords : &c->n_verts;
        size_t *cap = coords ? &c->cap_coords : &c->cap_verts;
        if (RESERVE_REC (*v, *cap, *n))
            return s_oom (c);
        pt_rec_t *p = &(*v)[(*n)++];
        p->name = tok[0];
        p->x = x * c->o.coord_unit_m + c->o.x_offset;
        p->y = y * c->o.coord_unit_m + c->o.y_offset;
        p->line = line;
        if (r)
            (*(coords ? &r->coordinates : &r->vertices))++;
        return 0;
    }
    default:
        return 0;
    }
}

/* Pass 1: every line, in order. */
static int s_parse (ctx_t *c)
{
    if (memchr (c->buf, '\0', c->len)) {
        uint32_t line = 1;
        for (const char *p = c->buf; *p; p++)
            line += *p == '\n';
        return s_fail (c, line, "NUL byte: this is not a text .inp file");
    }
    sec_t sec = SEC_NONE;
    char *tok[MAX_TOKENS];
    char *p = c->buf, *end = c->buf + c->len;
    for (uint32_t line = 1; p < end; line++) {
        char *nl = memchr (p, '\n', (size_t) (end - p));
        char *next = nl ? nl + 1 : end;
        if (nl)
            *nl = '\0';
        char *s = p;
        p = next;
        while (s_space (*s))
            s++;
        if (!*s || *s == ';')
            continue;
        if (*s == '[') {
            if (s_header (c, s, line, &sec))
                return -1;
            continue;
        }
        if (sec == SEC_SKIP)
            continue;
        if (sec == SEC_NONE)
            return s_fail (c, line, "content outside any section: '%.40s'", s);
        int ntok = s_tokens (s, tok);
        if (ntok < 0)
            return s_fail (c, line, "[%s] unclosed double quote", c->sec_name);
        if (ntok == 0)
            continue;
        if (s_row (c, sec, tok, ntok, line))
            return -1;
    }
    return 0;
}

/* ---- resolution --------------------------------------------------------- */

static int s_resolve (ctx_t *c)
{
    swmm_report_t *r = c->rep;
    for (uint32_t i = 0; i < c->n_nodes; i++) {
        uint32_t prev = strmap_get (&c->node_h, c->nodes[i].name);
        if (prev != NONE)
            return s_fail (c, c->nodes[i].line,
                           "[%s] %s: node already defined at line %u as %s '%s' "
                           "(SWMM names are case-insensitive)",
                           s_node_sections[c->nodes[i].kind], c->nodes[i].name,
                           c->nodes[prev].line, s_node_kinds[c->nodes[prev].kind],
                           c->nodes[prev].name);
        if (strmap_put (&c->node_h, c->nodes[i].name, i) != 0)
            return s_oom (c);
    }
    for (uint32_t i = 0; i < c->n_links; i++) {
        uint32_t prev = strmap_get (&c->link_h, c->links[i].name);
        if (prev != NONE)
            return s_fail (c, c->links[i].line,
                           "[%s] %s: link already defined at line %u as %s '%s' "
                           "(SWMM names are case-insensitive)",
                           s_link_sections[c->links[i].kind], c->links[i].name,
                           c->links[prev].line, s_link_kinds[c->links[prev].kind],
                           c->links[prev].name);
        if (strmap_put (&c->link_h, c->links[i].name, i) != 0)
            return s_oom (c);
    }
    for (uint32_t i = 0; i < c->n_coords; i++) {
        const pt_rec_t *p = &c->coords[i];
        uint32_t n = strmap_get (&c->node_h, p->name);
        if (n == NONE) {
            if (r)
                r->coordinates_unmatched++;
            continue;
        }
        node_rec_t *nd = &c->nodes[n];
        if (nd->has_xy)
            return s_fail (c, p->line, "[COORDINATES] %s: node already has coordinates at line %u",
                           p->name, nd->xy_line);
        nd->has_xy = 1;
        nd->x = p->x;
        nd->y = p->y;
        nd->xy_line = p->line;
    }
    for (uint32_t i = 0; i < c->n_links; i++) {
        link_rec_t *l = &c->links[i];
        const char *sec = s_link_sections[l->kind];
        l->from = strmap_get (&c->node_h, l->from_s);
        if (l->from == NONE)
            return s_fail (c, l->line, "[%s] %s: from-node '%s' is not defined", sec, l->name,
                           l->from_s);
        l->to = strmap_get (&c->node_h, l->to_s);
        if (l->to == NONE)
            return s_fail (c, l->line, "[%s] %s: to-node '%s' is not defined", sec, l->name,
                           l->to_s);
        if (l->from == l->to)
            return s_fail (c, l->line, "[%s] %s: from-node and to-node are the same node '%s'",
                           sec, l->name, l->from_s);
        /* A pump's discharge node is stored only when drawn, so only its
         * wet well needs coordinates (for the power mapping). */
        if (!c->nodes[l->from].has_xy)
            return s_fail (c, l->line, "[%s] %s: from-node '%s' has no entry in [COORDINATES]",
                           sec, l->name, l->from_s);
        if (l->kind != LINK_PUMP && !c->nodes[l->to].has_xy)
            return s_fail (c, l->line, "[%s] %s: to-node '%s' has no entry in [COORDINATES]",
                           sec, l->name, l->to_s);
    }
    for (uint32_t i = 0; i < c->n_verts; i++) {
        uint32_t l = strmap_get (&c->link_h, c->verts[i].name);
        if (l == NONE) {
            if (r)
                r->vertices_unmatched++;
        } else if (c->links[l].kind == LINK_PUMP) {
            if (r)
                r->vertices_on_pumps++;
        } else {
            c->links[l].nvert++;
        }
    }
    return 0;
}

/* ---- nearest bus ------------------------------------------------------- */

/* The power buses in a grid index (nearest.h), every bus present, so that
 * a pump looks at the few cells around it rather than at every bus of a
 * city. Ties go to the lowest bus index (the buses' ids are their
 * indexes), so the mapping does not depend on the grid layout. */
static nearest_t *s_bus_index (const area_t *a)
{
    nearest_t *g = nearest_new ();
    if (g && nearest_reset (g, a->n_nodes, a->node_x, a->node_y, NULL) != 0)
        nearest_destroy (&g);
    if (g)
        nearest_insert_all (g);
    return g;
}

/* The bus nearest (x, y) when it lies within radius (inclusive), else NONE;
 * *dist gets the distance to the nearest bus either way (INFINITY when the
 * area has none), for the report of unmapped pumps. */
static uint32_t s_bus_within (const nearest_t *g, const area_t *a, double x, double y,
                              double radius, double *dist)
{
    uint32_t b = nearest_query (g, x, y);
    if (b == NEAREST_NONE) {
        *dist = INFINITY;
        return NONE;
    }
    double dx = a->node_x[b] - x, dy = a->node_y[b] - y;
    double d2 = dx * dx + dy * dy;
    *dist = sqrt (d2);
    return d2 <= radius * radius ? b : NONE;
}

/* ---- the pump table ----------------------------------------------------- */

/* file_read's message "cannot open PATH: reason" (or "cannot read ...") in
 * this importer's form, the file first: "PATH: cannot open: reason". */
static int s_fail_read (ctx_t *c, const char *path, const char *why)
{
    size_t n = strlen (path);
    if ((strncmp (why, "cannot open ", 12) == 0 || strncmp (why, "cannot read ", 12) == 0)
        && strncmp (why + 12, path, n) == 0 && strncmp (why + 12 + n, ": ", 2) == 0)
        return s_fail_in (c, path, 0, "%.11s: %s", why, why + 14 + n);
    return s_fail_in (c, path, 0, "%s", why);
}

/* Trims blanks and one pair of surrounding double quotes, in place. */
static char *s_trim_field (char *s)
{
    while (s_space (*s) || *s == ' ')
        s++;
    char *e = s + strlen (s);
    while (e > s && s_space (e[-1]))
        *--e = '\0';
    if (e - s >= 2 && s[0] == '"' && e[-1] == '"') {
        e[-1] = '\0';
        s++;
    }
    return s;
}

/* Applies the pump table: bus[p] / how[p] (1 = explicit) for link record p.
 * Errors name the table's file and line. */
static int s_pump_table (ctx_t *c, const area_t *a, const nearest_t *g, uint32_t *bus, uint8_t *how,
                         double *dist)
{
    char why[1024];
    size_t len = 0;
    const char *csv = c->o.pump_map_csv;
    char *buf = file_read (csv, &len, why, sizeof why);
    if (!buf)
        return s_fail_read (c, csv, why);
    int rc = -1;
    bool first = true;
    char *p = buf, *end = buf + len;
    for (uint32_t line = 1; p < end; line++) {
        char *nl = memchr (p, '\n', (size_t) (end - p));
        char *next = nl ? nl + 1 : end;
        if (nl)
            *nl = '\0';
        char *s = s_trim_field (p);
        p = next;
        if (!*s || *s == '#')
            continue;
        char *f[4];
        int nf = 0;
        for (char *q = s; nf < 4;) {
            char *comma = strchr (q, ',');
            if (comma)
                *comma = '\0';
            f[nf++] = s_trim_field (q);
            if (!comma)
                break;
            q = comma + 1;
        }
        double v1 = 0.0, v2 = 0.0;
        bool num1 = nf >= 2 && s_number (f[1], &v1);
        if (first && !num1) {
            first = false; /* a header row such as "pump,bus" */
            continue;
        }
        first = false;
        if ((nf != 2 && nf != 3) || !num1 || (nf == 3 && !s_number (f[2], &v2))) {
            s_fail_in (c, csv, line, "expected 'pump,bus_index' or 'pump,x,y' with numbers, "
                                     "got '%.60s'", s);
            goto done;
        }
        uint32_t l = strmap_get (&c->link_h, f[0]);
        if (l == NONE || c->links[l].kind != LINK_PUMP) {
            if (l == NONE)
                s_fail_in (c, csv, line, "pump '%s' is not defined in %s", f[0], c->path);
            else
                s_fail_in (c, csv, line, "'%s' is a %s of %s, not a pump", f[0],
                           s_link_kinds[c->links[l].kind], c->path);
            goto done;
        }
        if (how[l]) {
            s_fail_in (c, csv, line, "pump '%s' is mapped twice", f[0]);
            goto done;
        }
        const node_rec_t *well = &c->nodes[c->links[l].from];
        if (nf == 2) {
            if (v1 < 0 || v1 != floor (v1) || v1 >= (double) a->n_nodes) {
                s_fail_in (c, csv, line, "pump '%s': bus index %s is not a power node (0..%u)",
                           f[0], f[1], a->n_nodes ? a->n_nodes - 1 : 0);
                goto done;
            }
            bus[l] = (uint32_t) v1;
        } else {
            double d;
            bus[l] = s_bus_within (g, a, v1, v2, c->o.max_pump_distance_m, &d);
            if (bus[l] == NONE) {
                s_fail_in (c, csv, line, "pump '%s': no power bus within %g m of (%s, %s)",
                           f[0], c->o.max_pump_distance_m, f[1], f[2]);
                goto done;
            }
        }
        dist[l] = hypot (a->node_x[bus[l]] - well->x, a->node_y[bus[l]] - well->y);
        how[l] = 1;
    }
    rc = 0;
done:
    free (buf);
    return rc;
}

/* ---- building the layer ------------------------------------------------ */

typedef struct {
    uint32_t ns, nc, nv, np;
    double *sx, *sy;
    uint32_t *cf, *ct, *cv;
    double *cl, *vx, *vy;
    uint32_t *pn, *pp;
    uint32_t *pump_rec;  /* link record of each stored pump */
    uint32_t *link_rec;  /* link record of each stored conduit */
    uint32_t *node_rec;  /* node record of each stored node */
} layer_t;

static void s_layer_free (layer_t *L)
{
    free (L->sx); free (L->sy); free (L->cf); free (L->ct); free (L->cv);
    free (L->cl); free (L->vx); free (L->vy); free (L->pn); free (L->pp);
    free (L->pump_rec); free (L->link_rec); free (L->node_rec);
    memset (L, 0, sizeof *L);
}

#define CALLOC_N(p, n) ((p) = calloc ((n) ? (size_t) (n) : 1, sizeof *(p)))

static int s_build_geometry (ctx_t *c, layer_t *L)
{
    swmm_report_t *r = c->rep;
    for (uint32_t i = 0; i < c->n_nodes; i++) {
        if (c->nodes[i].has_xy)
            c->nodes[i].out = L->ns++;
        else if (r)
            r->nodes_dropped++;
    }
    uint64_t nv = 0;
    for (uint32_t i = 0; i < c->n_links; i++)
        if (c->links[i].kind != LINK_PUMP) {
            L->nc++;
            nv += 2 + (uint64_t) c->links[i].nvert;
        }
    if (nv >= UINT32_MAX)
        return s_fail (c, 0, "too many conduit vertices (%llu)", (unsigned long long) nv);
    L->nv = (uint32_t) nv;
    if (L->nc == 0)
        return s_fail (c, 0, "no conduits, orifices, weirs or outlets: nothing to import "
                             "(is this a SWMM 5 .inp file?)");
    if (!CALLOC_N (L->sx, L->ns) || !CALLOC_N (L->sy, L->ns) || !CALLOC_N (L->node_rec, L->ns)
        || !CALLOC_N (L->cf, L->nc) || !CALLOC_N (L->ct, L->nc) || !CALLOC_N (L->cl, L->nc)
        || !CALLOC_N (L->link_rec, L->nc) || !CALLOC_N (L->cv, (size_t) L->nc + 1)
        || !CALLOC_N (L->vx, L->nv) || !CALLOC_N (L->vy, L->nv))
        return s_oom (c);
    for (uint32_t i = 0; i < c->n_nodes; i++)
        if (c->nodes[i].out != NONE) {
            L->sx[c->nodes[i].out] = c->nodes[i].x;
            L->sy[c->nodes[i].out] = c->nodes[i].y;
            L->node_rec[c->nodes[i].out] = i;
        }
    /* Offsets first; cursor[link record] then walks each polyline's interior
     * in [VERTICES] order, endpoints written from the node coordinates. */
    uint32_t *cursor = calloc (c->n_links ? c->n_links : 1, sizeof *cursor);
    if (!cursor)
        return s_oom (c);
    uint32_t k = 0, off = 0;
    for (uint32_t i = 0; i < c->n_links; i++) {
        const link_rec_t *l = &c->links[i];
        if (l->kind == LINK_PUMP) {
            cursor[i] = NONE;
            continue;
        }
        const node_rec_t *a = &c->nodes[l->from], *b = &c->nodes[l->to];
        L->cf[k] = a->out;
        L->ct[k] = b->out;
        L->link_rec[k] = i;
        L->cv[k] = off;
        L->vx[off] = a->x;
        L->vy[off] = a->y;
        cursor[i] = off + 1;
        off += 2 + l->nvert;
        L->vx[off - 1] = b->x;
        L->vy[off - 1] = b->y;
        k++;
    }
    L->cv[L->nc] = off;
    for (uint32_t i = 0; i < c->n_verts; i++) {
        uint32_t l = strmap_get (&c->link_h, c->verts[i].name);
        if (l == NONE || cursor[l] == NONE)
            continue;
        L->vx[cursor[l]] = c->verts[i].x;
        L->vy[cursor[l]] = c->verts[i].y;
        cursor[l]++;
    }
    free (cursor);
    for (uint32_t j = 0; j < L->nc; j++) {
        const link_rec_t *l = &c->links[L->link_rec[j]];
        double poly = 0.0;
        for (uint32_t v = L->cv[j] + 1; v < L->cv[j + 1]; v++)
            poly += hypot (L->vx[v] - L->vx[v - 1], L->vy[v] - L->vy[v - 1]);
        double col = l->len_col > 0.0 ? l->len_col * c->o.length_unit_m : 0.0;
        double len = c->o.length_source == SWMM_LENGTH_COLUMN && col > 0.0 ? col : poly;
        if (!(len > 0.0)) {
            len = c->o.length_source == SWMM_LENGTH_COLUMN ? poly : col;
            if (len > 0.0 && r)
                r->length_fallbacks++;
        }
        if (!(len > 0.0) && l->kind != SWMM_LINK_CONDUIT)
            len = REGULATOR_POINT_LENGTH_M;
        if (!(len > 0.0) || !isfinite (len))
            return s_fail (c, l->line,
                           "[CONDUITS] %s: zero length: both ends are drawn at the same point "
                           "with no vertices and the Length column is not positive", l->name);
        L->cl[j] = len;
        if (r)
            r->total_length_m += len;
    }
    return 0;
}

/* The error for pumps without a bus: how many, and each one with the
 * distance to its nearest bus, for as much of the list as err holds. */
static void s_fail_unmapped (ctx_t *c, const uint32_t *bus, const double *dist,
                             uint32_t unmapped, uint32_t np)
{
    sbuf_t b = {0};
    sbuf_printf (&b, "%u of %u pump%s %s no power bus within %g m%s:", unmapped, np,
                 np == 1 ? "" : "s", unmapped == 1 ? "has" : "have", c->o.max_pump_distance_m,
                 unmapped == np ? " (none is near the power graph: check coord_unit_m and the "
                                  "offsets)" : "");
    for (uint32_t i = 0; i < c->n_links && b.len < c->err_len; i++)
        if (c->links[i].kind == LINK_PUMP && bus[i] == NONE) {
            if (isfinite (dist[i]))
                sbuf_printf (&b, " %s (nearest bus %.1f m)", c->links[i].name, dist[i]);
            else
                sbuf_printf (&b, " %s (the area has no buses)", c->links[i].name);
        }
    if (b.failed)
        s_oom (c);
    else
        err_set (c->err, c->err_len, "%s: %s", c->path, b.data);
    sbuf_free (&b);
}

static int s_map_pumps (ctx_t *c, const area_t *a, layer_t *L)
{
    swmm_report_t *r = c->rep;
    uint32_t np = 0;
    for (uint32_t i = 0; i < c->n_links; i++)
        np += c->links[i].kind == LINK_PUMP;
    int rc = -1;
    nearest_t *g = s_bus_index (a);
    uint32_t *bus = malloc ((c->n_links ? c->n_links : 1) * sizeof *bus);
    uint8_t *how = calloc (c->n_links ? c->n_links : 1, 1);
    double *dist = calloc (c->n_links ? c->n_links : 1, sizeof *dist);
    uint8_t *well_seen = calloc (c->n_nodes ? c->n_nodes : 1, 1);
    if (!g || !bus || !how || !dist || !well_seen) {
        s_oom (c);
        goto done;
    }
    for (uint32_t i = 0; i < c->n_links; i++)
        bus[i] = NONE;
    if (c->o.pump_map_csv && s_pump_table (c, a, g, bus, how, dist))
        goto done;
    uint32_t unmapped = 0;
    for (uint32_t i = 0; i < c->n_links; i++) {
        const link_rec_t *l = &c->links[i];
        if (l->kind != LINK_PUMP)
            continue;
        if (r && !well_seen[l->from]) {
            well_seen[l->from] = 1;
            r->wet_wells++;
        }
        if (how[i]) {
            if (r)
                r->pumps_mapped_explicit++;
        } else {
            const node_rec_t *w = &c->nodes[l->from];
            bus[i] = s_bus_within (g, a, w->x, w->y, c->o.max_pump_distance_m, &dist[i]);
            if (bus[i] == NONE) {
                unmapped++;
                continue;
            }
            if (r)
                r->pumps_mapped_nearest++;
        }
        if (r && dist[i] > r->max_mapped_distance_m)
            r->max_mapped_distance_m = dist[i];
    }
    if (r && unmapped) {
        r->pumps_unmapped = unmapped;
        r->unmapped_distance_m = calloc (unmapped, sizeof *r->unmapped_distance_m);
        r->unmapped_names = calloc (unmapped, sizeof *r->unmapped_names);
        /* The names borrow the file buffer for now; s_report_names (success)
         * or s_report_own_unmapped (failure) copies them into the report's
         * own pool before the buffer is freed. */
        if (!r->unmapped_distance_m || !r->unmapped_names) {
            s_oom (c);
            goto done;
        }
        uint32_t u = 0;
        for (uint32_t i = 0; i < c->n_links; i++)
            if (c->links[i].kind == LINK_PUMP && bus[i] == NONE) {
                r->unmapped_names[u] = c->links[i].name;
                r->unmapped_distance_m[u++] = dist[i];
            }
    }
    if (unmapped && c->o.unmapped == SWMM_UNMAPPED_FAIL) {
        s_fail_unmapped (c, bus, dist, unmapped, np);
        goto done;
    }
    L->np = np - unmapped;
    if (!CALLOC_N (L->pn, L->np) || !CALLOC_N (L->pp, L->np) || !CALLOC_N (L->pump_rec, L->np)) {
        s_oom (c);
        goto done;
    }
    uint32_t k = 0;
    for (uint32_t i = 0; i < c->n_links; i++)
        if (c->links[i].kind == LINK_PUMP && bus[i] != NONE) {
            L->pn[k] = c->nodes[c->links[i].from].out;
            L->pp[k] = bus[i];
            L->pump_rec[k++] = i;
        }
    rc = 0;
done:
    nearest_destroy (&g);
    free (bus);
    free (how);
    free (dist);
    free (well_seen);
    return rc;
}

/* Copies every name the report keeps into one pool it owns: stored nodes,
 * stored links, stored pumps, then unmapped pumps (which until now
 * borrowed the file buffer). */
static int s_report_names (ctx_t *c, const layer_t *L)
{
    swmm_report_t *r = c->rep;
    size_t total = 0;
    for (uint32_t i = 0; i < L->ns; i++)
        total += strlen (c->nodes[L->node_rec[i]].name) + 1;
    for (uint32_t i = 0; i < L->nc; i++)
        total += strlen (c->links[L->link_rec[i]].name) + 1;
    for (uint32_t i = 0; i < L->np; i++)
        total += strlen (c->links[L->pump_rec[i]].name) + 1;
    for (uint32_t i = 0; i < r->pumps_unmapped; i++)
        total += strlen (r->unmapped_names[i]) + 1;
    r->pool_ = malloc (total ? total : 1);
    if (!CALLOC_N (r->node_name, L->ns) || !CALLOC_N (r->node_kind, L->ns)
        || !CALLOC_N (r->link_name, L->nc) || !CALLOC_N (r->link_kind, L->nc)
        || !CALLOC_N (r->pump_name, L->np) || !CALLOC_N (r->pump_outlet, L->np) || !r->pool_) {
        free (r->pool_); /* so that the unmapped names get their own copy on the way out */
        r->pool_ = NULL;
        return s_oom (c);
    }
    char *p = r->pool_;
#define PUT(dst, src) do { size_t n_ = strlen (src) + 1; memcpy (p, (src), n_); (dst) = p; p += n_; } while (0)
    for (uint32_t i = 0; i < L->ns; i++) {
        PUT (r->node_name[i], c->nodes[L->node_rec[i]].name);
        r->node_kind[i] = c->nodes[L->node_rec[i]].kind;
    }
    for (uint32_t i = 0; i < L->nc; i++) {
        PUT (r->link_name[i], c->links[L->link_rec[i]].name);
        r->link_kind[i] = c->links[L->link_rec[i]].kind;
    }
    for (uint32_t i = 0; i < L->np; i++) {
        const link_rec_t *l = &c->links[L->pump_rec[i]];
        PUT (r->pump_name[i], l->name);
        r->pump_outlet[i] = c->nodes[l->to].out;
    }
    for (uint32_t i = 0; i < r->pumps_unmapped; i++)
        PUT (r->unmapped_names[i], r->unmapped_names[i]);
#undef PUT
    r->n_nodes = L->ns;
    r->n_links = L->nc;
    r->n_pumps = L->np;
    return 0;
}

/* After a failure the unmapped names still borrow the file buffer, which
 * is about to be freed: give them their own pool. */
static void s_report_own_unmapped (swmm_report_t *r)
{
    if (!r || !r->unmapped_names || r->pool_)
        return;
    size_t total = 0;
    for (uint32_t i = 0; i < r->pumps_unmapped; i++)
        total += strlen (r->unmapped_names[i]) + 1;
    r->pool_ = malloc (total ? total : 1);
    if (!r->pool_) {
        free (r->unmapped_names);
        r->unmapped_names = NULL;
        return;
    }
    char *p = r->pool_;
    for (uint32_t i = 0; i < r->pumps_unmapped; i++) {
        size_t n = strlen (r->unmapped_names[i]) + 1;
        memcpy (p, r->unmapped_names[i], n);
        r->unmapped_names[i] = p;
        p += n;
    }
}

static int s_check_opts (ctx_t *c)
{
    const swmm_opts_t *o = &c->o;
    if (!(o->coord_unit_m > 0.0) || !isfinite (o->coord_unit_m))
        return s_fail (c, 0, "coord_unit_m must be a finite value > 0, got %g", o->coord_unit_m);
    if (!(o->length_unit_m > 0.0) || !isfinite (o->length_unit_m))
        return s_fail (c, 0, "length_unit_m must be a finite value > 0, got %g", o->length_unit_m);
    if (!isfinite (o->x_offset) || !isfinite (o->y_offset))
        return s_fail (c, 0, "x_offset and y_offset must be finite");
    if (!(o->max_pump_distance_m > 0.0) || !isfinite (o->max_pump_distance_m))
        return s_fail (c, 0, "max_pump_distance_m must be a finite value > 0, got %g",
                       o->max_pump_distance_m);
    if (o->length_source != SWMM_LENGTH_POLYLINE && o->length_source != SWMM_LENGTH_COLUMN)
        return s_fail (c, 0, "length_source must be SWMM_LENGTH_POLYLINE or SWMM_LENGTH_COLUMN");
    if (o->unmapped != SWMM_UNMAPPED_FAIL && o->unmapped != SWMM_UNMAPPED_DROP)
        return s_fail (c, 0, "unmapped must be SWMM_UNMAPPED_FAIL or SWMM_UNMAPPED_DROP");
    return 0;
}

int swmm_import (const char *inp_path, const swmm_opts_t *opts, area_t *area,
                 swmm_report_t *report, char *err, size_t err_len)
{
    ctx_t c;
    memset (&c, 0, sizeof c);
    c.path = inp_path ? inp_path : "(null)";
    c.err = err;
    c.err_len = err_len;
    c.rep = report;
    c.sec_name = "";
    c.node_h.nocase = c.link_h.nocase = true;
    if (err && err_len)
        err[0] = '\0';
    if (report)
        memset (report, 0, sizeof *report);
    if (opts)
        c.o = *opts;
    else
        swmm_opts_defaults (&c.o);
    if (!inp_path || !area)
        return s_fail (&c, 0, "swmm_import needs a file path and an area");
    if (area->sewer_x || area->n_sewer_nodes || area->n_conduits)
        return s_fail (&c, 0, "the area %s already has a sewer layer", area->name);
    if (s_check_opts (&c))
        return -1;
    /* The nearest-bus index trusts the power coordinates. */
    char why_area[200];
    if (area_validate (area, why_area, sizeof why_area))
        return s_fail (&c, 0, "the power area is not valid: %s", why_area);

    int rc = -1;
    layer_t L;
    memset (&L, 0, sizeof L);
    char why[1024];
    c.buf = file_read (inp_path, &c.len, why, sizeof why);
    if (!c.buf) {
        s_fail_read (&c, inp_path, why);
        goto done;
    }
    if (s_parse (&c) || s_resolve (&c) || s_build_geometry (&c, &L) || s_map_pumps (&c, area, &L))
        goto done;
    if (report && s_report_names (&c, &L))
        goto done;
    if (area_add_sewer (area, L.ns, L.nc, L.nv, L.np)) {
        s_oom (&c);
        goto done;
    }
    memcpy (area->sewer_x, L.sx, (size_t) L.ns * sizeof (double));
    memcpy (area->sewer_y, L.sy, (size_t) L.ns * sizeof (double));
    memcpy (area->conduit_from, L.cf, (size_t) L.nc * sizeof (uint32_t));
    memcpy (area->conduit_to, L.ct, (size_t) L.nc * sizeof (uint32_t));
    memcpy (area->conduit_length, L.cl, (size_t) L.nc * sizeof (double));
    memcpy (area->conduit_vert, L.cv, ((size_t) L.nc + 1) * sizeof (uint32_t));
    memcpy (area->vert_x, L.vx, (size_t) L.nv * sizeof (double));
    memcpy (area->vert_y, L.vy, (size_t) L.nv * sizeof (double));
    memcpy (area->pump_node, L.pn, (size_t) L.np * sizeof (uint32_t));
    memcpy (area->pump_power_node, L.pp, (size_t) L.np * sizeof (uint32_t));
    rc = 0;
done:
    if (rc != 0)
        s_report_own_unmapped (report);
    s_layer_free (&L);
    free (c.buf);
    free (c.nodes);
    free (c.links);
    free (c.coords);
    free (c.verts);
    strmap_free (&c.node_h);
    strmap_free (&c.link_h);
    return rc;
}
