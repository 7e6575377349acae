/*
 * dss_model.h - the in-memory circuit model the OpenDSS importer reads the
 * scripts into (dss_script.c, dss_elem.c) and builds the area from
 * (dss_build.c): per class the model needs (Line, LineCode, LineGeometry,
 * Transformer, XfmrCode, Load, the circuit's Vsource, SwtControl), the few
 * properties that matter for resilience: buses and their coordinates, length
 * and units, phases, overhead/underground evidence, winding voltages,
 * customer counts, enabled and open states.
 *
 * The structures are open because reading and building are two halves of
 * one importer; nothing outside the dss_* files and opendss.c uses them.
 */
#ifndef RESIL_DSS_MODEL_H
#define RESIL_DSS_MODEL_H

#include "crs.h"
#include "strmap.h"
#include "opendss.h"

#include <stddef.h>
#include <stdint.h>

#define DSS_NONE UINT32_MAX
#define DSS_MAX_WDG 32
/* The most phases a line, line code or transformer may have. */
#define DSS_MAX_PHASES 16

/* Item i of a table, as a pointer to type. */
#define DSS_ITEM(t, type, i) (&((type *) (t).items)[i])

typedef struct {
    const char *file;
    int line;
} dss_where_t;

typedef struct {
    char *name; /* lower case, for messages */
    double x, y;
    int has_xy, placed, referenced;
    int geo; /* x, y are in the area's CRS already (not Buscoords units) */
} dss_bus_t;

typedef struct {
    char *label; /* "Line.L12" as written */
    dss_where_t at;
    double unit_m;     /* 0 when none */
    double c_per_unit; /* positive-sequence or self capacitance, nF per unit; < 0 unknown */
    int ug;            /* -1 unknown, 0 overhead, 1 underground */
    int nphases;
} dss_linecode_t;

typedef struct {
    char *label;
    dss_where_t at;
    int ug;
} dss_geometry_t;

typedef struct {
    char *label;
    dss_where_t at;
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
} dss_line_t;

typedef struct {
    char *label;
    dss_where_t at;
    int nw, active_w, phases, enabled, open, autotrans;
    uint32_t bus[DSS_MAX_WDG];
    double kv[DSS_MAX_WDG];
} dss_xfmr_t;

typedef struct {
    char *label;
    dss_where_t at;
    uint32_t bus;
    double numcust;
    int enabled;
} dss_load_t;

/* A two-terminal power-delivery element other than a line: Reactor,
 * Capacitor, Fault. It joins its buses when bus2 names another bus (a series
 * element); a shunt one (bus2 not given, or the same bus) joins nothing. */
typedef struct {
    char *label;
    dss_where_t at;
    uint32_t bus[2];
    int cls;            /* DSS_C_REACTOR, DSS_C_CAPACITOR or DSS_C_FAULT */
    int phases, enabled, open;
} dss_pd_t;

/* A voltage source other than the circuit's own (New Vsource.X): another
 * root of the network. */
typedef struct {
    char *label;
    dss_where_t at;
    uint32_t bus;
    double kv;
    int enabled;
} dss_src_t;

typedef struct {
    char *label;
    dss_where_t at;
    char *obj; /* switched object, lower case "line.x" */
    int normal, state, action; /* -1 unset, 0 closed, 1 open */
    int enabled;
} dss_swt_t;

/* Elements of one class, in definition order, found by lower-case name. */
typedef struct {
    void *items;
    size_t size;
    uint32_t n;
    size_t cap;
    strmap_t map;
} dss_table_t;

/* The classes the importer knows (dss_elem_class). */
enum {
    DSS_C_NONE = 0, DSS_C_IGNORED, DSS_C_LINE, DSS_C_LINECODE, DSS_C_GEOMETRY, DSS_C_XFMR,
    DSS_C_XFMRCODE, DSS_C_LOAD, DSS_C_CIRCUIT, DSS_C_SWT, DSS_C_AUTOTRANS, DSS_C_REACTOR,
    DSS_C_CAPACITOR, DSS_C_FAULT, DSS_C_VSOURCE
};

/* The circuit read so far. Strings (labels, line code names) live in the
 * pool and are freed with the model. */
typedef struct {
    const opendss_opts_t *opts;
    opendss_report_t *rep;
    char **pool;
    size_t n_pool, cap_pool;
    dss_bus_t *bus;
    uint32_t n_bus;
    size_t cap_bus;
    strmap_t bus_map;
    dss_table_t lines, codes, geoms, xfmrs, xcodes, loads, swts, pds, srcs;
    int has_circuit;
    char *circ_label;
    dss_where_t circ_at;
    uint32_t circ_bus;
    double circ_kv;
    char circ_name[64];
    int act_cls;   /* class of the element ~ lines continue */
    uint32_t act_idx;
    int act_pos;   /* index of the last property set, for positional values */
    int coords_given;
    /* Coordinates read before the last Clear, by bus name: a run script
     * that compiles twice (Compile, Buscoords, Compile again) keeps them. */
    strmap_t kept_map;
    double *kept_xy; /* x, y, geo per bus */
    uint32_t n_kept;
    size_t cap_kept;
    crs_t *crs;        /* EPSG:crs_from -> the area's SRID, opened on first use */
    int32_t crs_from;
} dss_model_t;

/* An empty model for the given options; warnings and counts go to rep.
 * Neither is copied: both must outlive the model. */
void dss_model_init (dss_model_t *m, const opendss_opts_t *opts, opendss_report_t *rep);

/* Frees everything the model holds (not opts or rep) and leaves it empty:
 * dss_model_init must be called again before reuse. */
void dss_model_free (dss_model_t *m);

/* Clear: forgets the circuit read so far, as OpenDSS does, but remembers
 * its bus coordinates by name (dss_model_kept_xy). 0, or -1 out of memory. */
int dss_model_clear (dss_model_t *m);

/* Coordinates a Clear forgot for bus name (lower case): 1 and *x, *y,
 * *geo (see dss_bus_t), or 0. */
int dss_model_kept_xy (const dss_model_t *m, const char *name, double *x, double *y, int *geo);

/* The transformation from EPSG:from to the area's SRID, kept by the model;
 * NULL with a message in err when PROJ has none. */
const crs_t *dss_model_crs (dss_model_t *m, int32_t from, char *err, size_t err_len);

/* The flags of a power-delivery element named "class.name" (lower case):
 * Line, Transformer, AutoTrans, Reactor, Capacitor, Fault. Sets *open and
 * *enabled to its fields and *label to its label; 0 when found, -1 when
 * there is no such element. Lines and transformers are keyed by name in
 * their tables, autotransformers (in the transformers' table) and the
 * dss_pd_t classes by "class.name". */
int dss_model_find_pd (dss_model_t *m, const char *ref, int **open, int **enabled,
                       const char **label);

/* Records a warning in the report (the first OPENDSS_MAX_WARNINGS are kept,
 * all are counted). */
void dss_model_warn (dss_model_t *m, const char *fmt, ...) __attribute__ ((format (printf, 2, 3)));

/* A copy of s owned by the model (freed with it); NULL when out of memory. */
char *dss_model_keep (dss_model_t *m, const char *s);

/* Adds an item (zeroed) or, for a name defined before, finds it (as
 * OpenDSS does, a second New edits the existing element); returns its index
 * or DSS_NONE when out of memory. *redefined tells which. */
uint32_t dss_table_new (dss_table_t *t, const char *key, int *redefined);

/* Bus index of a bus spec ("650.1.2.3" -> bus "650"), created on first use;
 * DSS_NONE for an empty name or when out of memory. *phases (when not NULL)
 * gets the number of nonzero node digits after the name. Creating a bus may
 * move m->bus, never the element tables. */
uint32_t dss_model_bus (dss_model_t *m, const char *spec, int *phases);

#endif
