/*
 * opendss.h - imports an OpenDSS circuit (Master.dss and the files it
 * redirects to, plus its Buscoords) as a study area: one radial feeder
 * rooted at the circuit's source bus, its lines, switches and transformers
 * as components, its loads as customer points, 3 km weather patches and a
 * depot at the source (MODEL.md section 1).
 *
 * The importer is a pure function of the files and the options: it touches
 * no database and keeps no global state. docs/import-opendss.md describes
 * every rule it applies (units, overhead/underground, component kinds,
 * normally-open points, what is ignored) for analysts.
 */
#ifndef RESIL_OPENDSS_H
#define RESIL_OPENDSS_H

#include "area.h"
#include "opendss_names.h"

#include <stddef.h>
#include <stdint.h>

typedef struct {
    int32_t srid;                 /* SRID of the coordinates (after scaling); default 32617 */
    double coord_unit_m;          /* metres per Buscoords unit (0.3048006096 for US survey
                                     feet); default 1 */
    double default_length_unit_m; /* metres per length unit for lines whose length has no
                                     units (neither the line nor its line code says); default 1 */
    int underground_default;      /* 1: components with no overhead/underground evidence are
                                     underground; default 0 (overhead) */
    double veg_overhead;          /* vegetation exposure given to overhead components (OpenDSS
                                     has none); default 0.5. Underground ones get 0. */
    double patch_size_m;          /* side of the square weather patches; default 3000 */
    double patch_margin_m;        /* margin of the patch grid around the network; default 1000 */
    double lv_kv;                 /* buses below this nominal kV are low voltage; default 1.0 */
    const char *name;             /* area name; NULL or "" uses the circuit's name */
    const char *buscoords;        /* a coordinate file read after the scripts, as if the
                                     Master ended with "Buscoords FILE" (for circuits whose
                                     Buscoords command sits in a separate run script); path
                                     relative to the working directory; NULL for none */
    int32_t coords_srid;          /* the SRID the buscoords file's values are in (for
                                     example 4326 for lon/lat rows), transformed with PROJ
                                     into srid; 0: Buscoords units like the scripts' */
    int allow_outside;            /* 1: Redirect/Compile/Buscoords may read files outside the
                                     Master's folder; default 0 (refused, unread) */
    int require_coords;           /* 1: a connected bus without coordinates is an error;
                                     default 0 (placed from its neighbours) */
    double max_unreachable;       /* largest share of the customers defined that may sit on
                                     buses not connected to a source (dropped, reported);
                                     more is an error; default 0.01 */
    double sub_kv;                /* a transformer from at least this many kV down to below it
                                     is a substation transformer; default 35 */
} opendss_opts_t;

/* Fills opts with the defaults above. */
void opendss_opts_defaults (opendss_opts_t *opts);

#define OPENDSS_MAX_WARNINGS 8

/* What an import found. Counts of definitions are of enabled elements as
 * defined in the files; counts of edges are of the area built. */
typedef struct {
    uint32_t files;             /* script files read (Master included, Buscoords not) */
    uint32_t commands;          /* commands read, continuation lines included */
    uint32_t coord_rows;        /* bus coordinate rows read */
    uint32_t buses;             /* distinct buses referenced by enabled lines, transformers, loads */
    uint32_t buses_placed;      /* connected buses without coordinates, placed from their
                                   neighbours along the network */
    uint32_t lines;             /* enabled lines that are not switches */
    uint32_t switches;          /* enabled lines with switch=yes */
    uint32_t transformers;      /* enabled transformers and autotransformers, regulators
                                   included */
    uint32_t series_devices;    /* enabled series reactors, capacitors and faults (bus2 on
                                   another bus); shunt ones join nothing */
    uint32_t sources;           /* enabled voltage sources: the circuit's and other Vsources */
    uint32_t substations;       /* substation buses feeders were split at */
    uint32_t loads;             /* enabled loads */
    uint64_t customers_defined; /* sum of numcust over enabled loads (1 per load by default) */
    uint32_t disabled;          /* lines, transformers and loads with enabled=false, ignored */
    uint32_t open_points;       /* lines opened by Open / SwtControl normal=open */
    uint32_t opened_loops;      /* components dropped because they would close a loop */
    uint32_t parallel_merged;   /* components merged into another joining the same two buses
                                   (the phases of a regulator bank, bypass switches) */
    uint32_t self_loops;        /* elements whose two ends are the same bus, ignored */
    uint32_t unreachable_buses; /* buses not connected to a source, dropped */
    uint32_t dropped_loads;     /* enabled loads on those buses, dropped */
    uint64_t dropped_customers; /* their customers */
    uint32_t imported_loads;    /* enabled loads on connected buses */
    uint64_t imported_customers; /* their customers */
    uint32_t ignored_elements;  /* elements of classes the model has no use for (Capacitor,
                                   Monitor, LoadShape, ...) */
    uint32_t ignored_commands;  /* unknown command words that look like OpenDSS commands */
    uint32_t nodes;             /* nodes of the area */
    uint32_t edges_by_kind[KIND_COUNT];
    uint32_t edges_overhead, edges_underground;
    uint32_t customers;         /* customer points of the area (one per load) */
    uint64_t customer_count;    /* total customers of the area */
    uint32_t n_warnings;        /* warnings (the first OPENDSS_MAX_WARNINGS kept below) */
    char warning[OPENDSS_MAX_WARNINGS][240];
} opendss_report_t;


/* Imports the circuit whose entry file is master_path. opts may be NULL
 * (defaults); report may be NULL. Returns a valid area (area_validate holds)
 * whose node 0 is the source bus and whose edges are in breadth-first order
 * (edge e ends at node e + 1), or NULL with a message naming the file, the
 * line and the reason in err ("Lines.dss:17: New Line.L12: bus1 'x1' has no
 * coordinates in Buscoords"). Caller owns the result (area_destroy). */
area_t *opendss_import (const char *master_path, const opendss_opts_t *opts,
                        opendss_report_t *report, char *err, size_t err_len);

/* As opendss_import, and when names_p is not NULL also returns the names of
 * the area's nodes, edges and customers in *names_p (caller owns it,
 * opendss_names_destroy). On failure *names_p is NULL. */
area_t *opendss_import_names (const char *master_path, const opendss_opts_t *opts,
                              opendss_report_t *report, opendss_names_t **names_p,
                              char *err, size_t err_len);


/* Writes area a as an OpenDSS model into folder dir (created when
 * missing): Master.dss with one source per feeder root, Lines.dss,
 * Services.dss, Transformers.dss, Loads.dss (numcust) and Buscoords.dss.
 * Importing the Master with opendss_import gives the same tree, customers,
 * kinds, overhead flags, lengths and coordinates (the rules are at the top
 * of dss_export.c and in docs/import-opendss.md); vegetation, patches and
 * depots are the importer's own. 0, or -1 with a message in err. */
int opendss_export (const area_t *a, const char *dir, char *err, size_t err_len);

#endif
