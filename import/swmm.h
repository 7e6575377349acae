/*
 * swmm.h - importer of EPA SWMM 5 `.inp` sewer models onto a study area
 * (MODEL.md sections 1 and 7; issue 3 "SWMM .inp sewers").
 *
 * swmm_import reads the hydraulic network of a SWMM model - nodes from
 * [JUNCTIONS], [OUTFALLS], [STORAGE] and [DIVIDERS], links from [CONDUITS],
 * [ORIFICES], [WEIRS], [OUTLETS] and [PUMPS], geometry from [COORDINATES]
 * and [VERTICES] - and attaches it as the sewer layer of an area_t that
 * already holds its power graph. Every pump is then tied to the power-graph
 * bus that feeds it: from an explicit table when the user gives one, else
 * the nearest bus within a distance.
 *
 * Choices an analyst should know (docs/import-swmm.md has the full list):
 *   - Object names match case-insensitively, as in SWMM's own engine (its
 *     hash table is case-insensitive); the report keeps the file's spelling.
 *   - Pump links are not stored as conduits: a pump's force main is
 *     pressurised, and a backup front coming from a failed downstream pump
 *     does not travel up it. The pump sits at its from-node (the wet well).
 *   - Orifices, weirs and outlets are stored as conduits (they carry gravity
 *     flow between nodes), counted separately in the report.
 *   - Stored conduit lengths are polyline lengths in metres (area.h); the
 *     SWMM Length column is used only when asked for, or when the polyline
 *     has zero length.
 *   - Sections SWMM defines but the sewer layer does not need ([OPTIONS],
 *     [XSECTIONS], [CONTROLS], ...) are skipped and counted. A section name
 *     SWMM does not define is an error unless allow_unknown_sections is set;
 *     content outside any section and a malformed header are always errors.
 *
 * Errors are returned as -1 with "FILE:LINE: [SECTION] NAME: reason" in
 * err. A failed import leaves the area exactly as it was: everything is
 * built in temporaries and copied into the area only at the end.
 */
#ifndef RESIL_SWMM_H
#define RESIL_SWMM_H

#include "area.h"
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

/* US survey foot in metres (1200/3937), the unit of most US state-plane
 * SWMM models. */
#define SWMM_US_SURVEY_FOOT_M 0.3048006096012192
#define SWMM_FOOT_M 0.3048

/* What to do with pumps that neither the table nor the nearest-bus search
 * can tie to a power bus. */
typedef enum {
    SWMM_UNMAPPED_FAIL = 0, /* refuse the import, listing them (default) */
    SWMM_UNMAPPED_DROP = 1  /* import without them; they stay listed in the report */
} swmm_unmapped_t;

/* Where a stored conduit length comes from. */
typedef enum {
    SWMM_LENGTH_POLYLINE = 0, /* length of the stored polyline, metres (default) */
    SWMM_LENGTH_COLUMN = 1    /* the Length column x length_unit_m; polyline when <= 0 */
} swmm_length_t;

typedef struct {
    double coord_unit_m;          /* metres per coordinate unit (> 0) */
    double x_offset, y_offset;    /* added after scaling, placing the model in the area's SRID */
    double length_unit_m;         /* metres per unit of the Length column (> 0) */
    swmm_length_t length_source;
    double max_pump_distance_m;   /* nearest-bus search radius (> 0) */
    const char *pump_map_csv;     /* optional table: pump,bus_index or pump,x,y (area SRID) */
    swmm_unmapped_t unmapped;
    bool allow_unknown_sections;  /* skip (and count) sections SWMM does not define */
} swmm_opts_t;

/* Fills opts with the defaults: coordinates and lengths in metres, no
 * offset, polyline lengths, 500 m pump search radius, no table, fail on
 * unmapped pumps, unknown sections refused. */
void swmm_opts_defaults (swmm_opts_t *opts);

typedef enum {
    SWMM_NODE_JUNCTION = 0,
    SWMM_NODE_OUTFALL = 1,
    SWMM_NODE_STORAGE = 2,
    SWMM_NODE_DIVIDER = 3
} swmm_node_kind_t;

typedef enum {
    SWMM_LINK_CONDUIT = 0,
    SWMM_LINK_ORIFICE = 1,
    SWMM_LINK_WEIR = 2,
    SWMM_LINK_OUTLET = 3
} swmm_link_kind_t;

/* Name of a node / link kind ("junction", "conduit", ...); NULL if out of range. */
const char *swmm_node_kind_name (int kind);
const char *swmm_link_kind_name (int kind);

/* What an import read and stored. Counts of rows are what the file holds;
 * the arrays describe what was stored and are aligned with the area's sewer
 * arrays (node_name[i] is the name of sewer node i, and so on), so that a
 * database writer can keep the SWMM names and kinds beside the geometry.
 * The report is owned by the caller and released with swmm_report_free,
 * after success and after failure alike. */
typedef struct {
    /* rows read, per section */
    uint32_t junctions, outfalls, storage, dividers;
    uint32_t conduits, orifices, weirs, outlets, pumps;
    uint32_t coordinates, vertices;
    /* how the rows were used */
    uint32_t wet_wells;            /* distinct pump from-nodes */
    uint32_t vertices_on_pumps;    /* [VERTICES] rows of pump links (pumps are not conduits) */
    uint32_t vertices_unmatched;   /* [VERTICES] rows naming no link: ignored */
    uint32_t coordinates_unmatched;/* [COORDINATES] rows naming no node: ignored */
    uint32_t nodes_dropped;        /* nodes with no coordinates that no stored link or pump uses */
    uint32_t sections_skipped;     /* section headers of sections not read */
    uint32_t length_fallbacks;     /* conduits whose length came from the other source */
    double total_length_m;         /* sum of stored conduit lengths */
    /* pump -> power mapping */
    uint32_t pumps_mapped_explicit, pumps_mapped_nearest, pumps_unmapped;
    double max_mapped_distance_m;  /* largest pump-to-bus distance among mapped pumps */
    const char **unmapped_names;       /* pumps_unmapped names */
    double *unmapped_distance_m;   /* distance to their nearest bus; INFINITY when the area has none */
    /* stored objects, aligned with the area's sewer arrays */
    uint32_t n_nodes, n_links, n_pumps;
    char **node_name;
    uint8_t *node_kind;            /* swmm_node_kind_t */
    char **link_name;              /* one per stored conduit */
    uint8_t *link_kind;            /* swmm_link_kind_t */
    char **pump_name;              /* one per stored pump */
    uint32_t *pump_outlet;         /* sewer node the pump discharges to; UINT32_MAX when not stored */
    char *pool_;                   /* storage of the names above (private) */
} swmm_report_t;

/* Frees everything a report holds and zeroes it. Safe on a zeroed report. */
void swmm_report_free (swmm_report_t *report);

/* Reads inp_path and attaches its sewer network to area, which must have
 * no sewer layer yet (area_add_sewer). opts may be NULL for the defaults;
 * report may be NULL when the caller wants no details (it is zeroed first
 * otherwise, and filled as far as the import got). Borrows all arguments.
 * Returns 0, or -1 with "FILE:LINE: reason" in err and area unchanged. */
int swmm_import (const char *inp_path, const swmm_opts_t *opts, area_t *area,
                 swmm_report_t *report, char *err, size_t err_len);

#endif
