/*
 * synth_outages.h - the hourly outage-polygon snapshots a utility would have
 * published for a bundled event on a synthetic area, so that the synthetic
 * study reaches its observed events through the same curation path as real
 * outage records (outages.h, MODEL.md section 9).
 *
 * The outage behind the polygons is the event's truth episode (truth.h,
 * truth_outage). For every hour mark h of it, each failed-and-unrepaired
 * component with no other such component above it (a "topmost" outage:
 * its whole downstream subtree is dark, and every dark customer is under
 * exactly one of them) becomes one polygon: the convex hull of its
 * downstream customer points, buffered by buffer_m (default 30 m). That is
 * how outage maps are drawn - one shape per interrupting device around the
 * premises it dropped - and it costs one hull per failed component for the
 * whole event (a component's polygon does not change while it stays
 * topmost, so it is built once and reused every hour).
 *
 * The error this introduces is one-sided: the hull and its buffer contain
 * every customer that is out (the buffer keeps points on the hull's edge
 * strictly inside even after the lon/lat round trip), plus in-service
 * neighbours that fall inside the shape - premises across the street from
 * a dark block face, a neighbouring lateral inside the hull of a feeder
 * trunk's subtree, another feeder's customers where feeder territories
 * interleave. Curated counts are therefore >= the real counts every hour;
 * docs/synthetic.md ("Outage polygons and curation") gives the measured
 * over-coverage.
 *
 * Output: one RFC 7946 GeoJSON FeatureCollection per hour mark 0 .. n-1 of
 * the truth trajectory (the last one is empty: full restoration), in
 * EPSG:4326 longitude/latitude transformed by PROJ from the area's SRID,
 * exterior rings counter-clockwise, with a top-level "timestamp" (RFC 3339,
 * "2023-03-03T15:00:00Z") = event start + h hours. Files are named
 * "<event>_YYYYMMDDTHHMMZ.geojson". Each feature is a Polygon with the
 * properties a utility feed carries (component, kind, feeder and the
 * customers the component really dropped); curation ignores them.
 */
#ifndef RESIL_SYNTH_OUTAGES_H
#define RESIL_SYNTH_OUTAGES_H

#include "area.h"
#include "study.h"

#include <stddef.h>
#include <stdint.h>

typedef struct synth_outages_t synth_outages_t;

/* What writing one event's snapshots did, for printing and for tests. */
typedef struct {
    uint32_t n_files;      /* snapshot files written (= truth hour marks) */
    uint32_t n_failed;     /* components failed in the truth episode */
    uint32_t n_polygons;   /* distinct component polygons built */
    uint64_t n_features;   /* features over all snapshots */
    uint64_t peak_out;     /* max real customers out at an hour mark */
    uint32_t peak_hour;    /* first hour mark at that peak */
    uint64_t customer_hours; /* sum of the real hourly counts */
    int64_t first_unix, last_unix; /* timestamps of the first and last file */
} synth_outages_report_t;

/* Prepares polygon building on an area: customers ordered by the power
 * tree's preorder (so each component's downstream customers are one
 * slice), a GEOS context and a PROJ transformation from EPSG:<area->srid>
 * to EPSG:4326. buffer_m (> 0 and finite, metres) is the buffer around
 * each hull. Returns NULL with a message in err for an invalid area, a
 * bad buffer, an SRID PROJ does not know, or out of memory. Borrows the
 * area, which must outlive the result; the caller owns the result. One
 * object serves one thread at a time. */
synth_outages_t *synth_outages_new (const area_t *area, double buffer_m,
                                    char *err, size_t err_len);
void synth_outages_destroy (synth_outages_t **self_p);

/* The default buffer around each hull, metres. */
#define SYNTH_OUTAGES_BUFFER_M 30.0

/* Writes the snapshots of the event ev (gusts on the area's patches, as
 * storms_event gives them) into the existing folder dir, replacing files of
 * the same names. Deterministic: the same area and event give identical
 * bytes. report (may be NULL) is filled on success. Returns 0, or -1 with
 * a message in err naming the event and the file or the reason; files
 * already written for the event are then left in place. Borrows ev. */
int synth_outages_write_event (synth_outages_t *self, const event_t *ev, const char *dir,
                               synth_outages_report_t *report, char *err, size_t err_len);

#endif
