/*
 * snapshot.c - one GeoJSON outage-polygon snapshot file read with jansson
 * (see snapshot.h): the FeatureCollection's structure, its CRS, its time
 * and its Polygon / MultiPolygon geometries, kept as jansson values for the
 * database layer to hand to PostGIS.
 */
#include "snapshot.h"

#include "fileio.h"
#include "errmsg.h"
#include "utc.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

int snapshot_parse_time (const char *text, const char *name, int64_t *unix_out)
{
    if (!unix_out)
        return -1;
    if (text)
        return utc_parse (text, UTC_ZONE_REQUIRED, unix_out);
    if (!name)
        return -1;
    const char *base = strrchr (name, '/');
    return utc_find_compact (base ? base + 1 : name, unix_out);
}

void snapshot_destroy (snapshot_t **self_p)
{
    if (!self_p || !*self_p)
        return;
    snapshot_t *s = *self_p;
    json_decref (s->geoms);
    free (s->index);
    free (s);
    *self_p = NULL;
}

/* A "crs" member (obsolete since RFC 7946) is accepted only when it names
 * WGS 84 longitude/latitude; anything else would be misread as lon/lat. */
static int s_check_crs (const json_t *obj, const char *path, const char *where, char *err,
                        size_t err_len)
{
    json_t *crs = json_object_get (obj, "crs");
    if (!crs || json_is_null (crs))
        return 0;
    const char *name = json_string_value (json_object_get (json_object_get (crs, "properties"),
                                                           "name"));
    if (name) {
        size_t n = strlen (name);
        if (strstr (name, "CRS84") || (n >= 4 && strcmp (name + n - 4, "4326") == 0))
            return 0;
    }
    return err_fail (err, err_len,
                     "%s: %scrs %s is not WGS 84: GeoJSON snapshots must be in "
                     "longitude/latitude (RFC 7946)",
                     path, where, name ? name : "(unnamed)");
}

/* The snapshot's time from its "timestamp" member, else from its file
 * name. 0 / -1. */
static int s_read_time (const json_t *root, const char *path, int64_t *ts, char *err,
                        size_t err_len)
{
    json_t *jt = json_object_get (root, "timestamp");
    if (json_is_string (jt)) {
        if (snapshot_parse_time (json_string_value (jt), NULL, ts) != 0)
            return err_fail (err, err_len,
                             "%s: timestamp \"%s\" is not an RFC 3339 time with Z or an offset "
                             "(e.g. 2023-08-24T21:15:00Z)",
                             path, json_string_value (jt));
        return 0;
    }
    if (json_is_number (jt)) {
        double v = json_number_value (jt);
        if (!isfinite (v) || v < -2208988800.0 || v > 253402300799.0)
            return err_fail (err, err_len, "%s: timestamp %g is not a Unix time in seconds",
                             path, v);
        *ts = (int64_t) floor (v);
        return 0;
    }
    if (jt && !json_is_null (jt))
        return err_fail (err, err_len, "%s: timestamp must be an RFC 3339 string or Unix seconds",
                         path);
    if (snapshot_parse_time (NULL, path, ts) != 0)
        return err_fail (err, err_len,
                         "%s: no snapshot time: give a top-level \"timestamp\" or a file name "
                         "with YYYYMMDDTHHMMZ",
                         path);
    return 0;
}

/* The features: each a Feature whose geometry is null (counted) or a
 * Polygon / MultiPolygon in WGS 84 (kept with its feature index). 0 / -1. */
static int s_read_features (const json_t *root, const char *path, snapshot_t *s, char *err,
                            size_t err_len)
{
    json_t *features = json_object_get (root, "features");
    if (!json_is_array (features))
        return err_fail (err, err_len, "%s: \"features\" must be an array", path);
    size_t nf = json_array_size (features);
    s->geoms = json_array ();
    s->index = malloc ((nf ? nf : 1) * sizeof *s->index);
    if (!s->geoms || !s->index)
        return err_fail (err, err_len, "%s: out of memory", path);
    for (size_t i = 0; i < nf; i++) {
        json_t *f = json_array_get (features, i);
        const char *ft = json_string_value (json_object_get (f, "type"));
        if (!json_is_object (f) || !ft || strcmp (ft, "Feature") != 0)
            return err_fail (err, err_len, "%s: feature %zu: not a GeoJSON Feature", path, i);
        json_t *g = json_object_get (f, "geometry");
        if (!g || json_is_null (g)) {
            s->n_null++;
            continue;
        }
        const char *gt = json_string_value (json_object_get (g, "type"));
        if (!json_is_object (g) || !gt ||
            (strcmp (gt, "Polygon") != 0 && strcmp (gt, "MultiPolygon") != 0))
            return err_fail (err, err_len,
                             "%s: feature %zu: geometry type %s, expected Polygon or "
                             "MultiPolygon",
                             path, i, gt ? gt : "missing");
        char where[48];
        snprintf (where, sizeof where, "feature %zu: ", i);
        if (s_check_crs (g, path, where, err, err_len) != 0)
            return -1;
        s->index[json_array_size (s->geoms)] = i;
        if (json_array_append (s->geoms, g) != 0)
            return err_fail (err, err_len, "%s: out of memory", path);
    }
    return 0;
}

snapshot_t *snapshot_read (const char *path, char *err, size_t err_len)
{
    /* Through file_read (regular files, bounded size), and a key given
     * twice in one object - two "timestamp"s, say - is an error, not the
     * last one silently winning. */
    size_t len = 0;
    char *text = file_read (path, &len, err, err_len);
    if (!text)
        return NULL;
    json_error_t je;
    json_t *root = json_loadb (text, len, JSON_REJECT_DUPLICATES, &je);
    free (text);
    if (!root) {
        if (je.line > 0)
            err_set (err, err_len, "%s: line %d column %d: %s", path, je.line, je.column,
                     je.text);
        else
            err_set (err, err_len, "%s: %s", path, je.text);
        return NULL;
    }
    snapshot_t *s = calloc (1, sizeof *s);
    int rc = -1;
    const char *type = json_string_value (json_object_get (root, "type"));
    if (!s)
        err_set (err, err_len, "%s: out of memory", path);
    else if (!json_is_object (root) || !type || strcmp (type, "FeatureCollection") != 0)
        err_set (err, err_len, "%s: not a GeoJSON FeatureCollection (type %s)", path,
                 type ? type : "missing");
    else if (s_check_crs (root, path, "", err, err_len) == 0 &&
             s_read_time (root, path, &s->ts, err, err_len) == 0)
        rc = s_read_features (root, path, s, err, err_len);
    json_decref (root);
    if (rc != 0)
        snapshot_destroy (&s);
    return s;
}
