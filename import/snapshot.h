/*
 * snapshot.h - reading one GeoJSON outage-polygon snapshot file (the format
 * outages.h describes): its time and its polygon geometries, checked for
 * structure but not for geometric validity, which PostGIS judges when
 * outages.c stores them. A parser only: no database.
 *
 * The time is the top-level "timestamp" member, an RFC 3339 string with "Z"
 * or an offset (utc.h's grammar with UTC_ZONE_REQUIRED) or a number of Unix
 * seconds; without one, the first YYYYMMDDTHHMMZ in the file's base name
 * (utc_find_compact), in UTC.
 */
#ifndef RESIL_SNAPSHOT_H
#define RESIL_SNAPSHOT_H

#include <jansson.h>
#include <stddef.h>
#include <stdint.h>

/* One snapshot file as read. */
typedef struct {
    int64_t ts;    /* its time, Unix seconds (not floored to the hour) */
    json_t *geoms; /* array of its Polygon / MultiPolygon geometry objects */
    size_t *index; /* per geometry, the 0-based index of its feature in the file */
    size_t n_null; /* features with a null geometry, skipped */
} snapshot_t;

/* Reads the snapshot file at path. Returns a new snapshot the caller owns
 * (snapshot_destroy), or NULL with a message naming path (and the feature
 * index) in err: unreadable or malformed JSON (with its line), not a
 * FeatureCollection, a "crs" other than WGS 84 (top-level or on a
 * geometry), a bad or missing time, a feature that is not a Feature, a
 * geometry other than Polygon or MultiPolygon. A FeatureCollection without
 * features is a snapshot with no geometries ("nothing out"). */
snapshot_t *snapshot_read (const char *path, char *err, size_t err_len);

/* Frees the snapshot and sets *self_p to NULL; NULL is ignored. */
void snapshot_destroy (snapshot_t **self_p);

/* The Unix time of a snapshot from the text of a "timestamp" member or,
 * when text is NULL, from the first YYYYMMDDTHHMMZ in the base name of
 * name (a file path). 0 / -1. */
int snapshot_parse_time (const char *text, const char *name, int64_t *unix_out);

#endif
