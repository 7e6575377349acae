/*
 * compile.c - a resolved study's area and events (see compile.h).
 *
 * Cost at city scale: the area takes well under a second; each event's
 * observed trajectory runs one engine episode (building the damage sampler
 * over every exposed component and hour dominates), a fraction of a second
 * each.
 */
#include "compile.h"
#include "catalogue.h"
#include "db_area.h"
#include "errmsg.h"
#include "spec.h"
#include "storms.h"
#include "synth.h"
#include "truth.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* The known event names for an error message: "a, b, c, or all". */
static void s_known_events (char *buf, size_t len)
{
    buf[0] = '\0';
    for (uint32_t i = 0; i < storms_count (); i++) {
        strncat (buf, storms_name (i), len - strlen (buf) - 1);
        strncat (buf, ", ", len - strlen (buf) - 1);
    }
    strncat (buf, "or all", len - strlen (buf) - 1);
}

/* Resolves the names into catalogue indexes; caller frees *idx_out. */
static int s_resolve_events (const study_t *study, uint32_t **idx_out, uint32_t *n_out,
                           char *err, size_t err_len)
{
    char known[512];
    if (study->n_event_names == 0 || !study->event_names) {
        s_known_events (known, sizeof known);
        return err_fail (err, err_len, "events: the study names no events (known: %s)", known);
    }
    bool all = study->n_event_names == 1 && strcmp (study->event_names[0], "all") == 0;
    uint32_t n = all ? storms_count () : study->n_event_names;
    uint32_t *idx = calloc (n, sizeof *idx);
    if (!idx)
        return err_fail (err, err_len, "events: out of memory");
    for (uint32_t i = 0; i < n; i++) {
        if (all) {
            idx[i] = i;
            continue;
        }
        const char *name = study->event_names[i];
        int k = storms_find (name);
        if (k < 0) {
            s_known_events (known, sizeof known);
            err_set (err, err_len, "events[%u]: unknown event \"%s\"%s (known: %s)", i, name,
                     strcmp (name, "all") == 0 ? " (\"all\" must be the only name)" : "",
                     known);
            free (idx);
            return -1;
        }
        for (uint32_t j = 0; j < i; j++)
            if (idx[j] == (uint32_t) k) {
                err_set (err, err_len, "events[%u]: event \"%s\" is listed twice", i, name);
                free (idx);
                return -1;
            }
        idx[i] = (uint32_t) k;
    }
    *idx_out = idx;
    *n_out = n;
    return 0;
}

/* A coupled configuration needs pumps and conduits to flood; without them
 * it would silently run as a power-only one. Every synthetic preset has a
 * sewer layer; imported areas may not. */
static int s_check_flood (const study_t *study, const area_t *area, char *err, size_t err_len)
{
    if (area->sewer_x && area->n_pumps > 0 && area->n_conduits > 0)
        return 0;
    for (uint32_t i = 0; i < study->n_configs; i++)
        if (study->configs[i].flood)
            return err_fail (err, err_len,
                             "configs[%u].flood.enabled: the study area has no sewer network%s", i,
                             strcmp (study->area_source.generator, "database") == 0
                                 ? " (import one with resil import swmm)" : "");
    return 0;
}

static int s_compile_synthetic (const study_t *study, area_t **area_out, event_t **events_out,
                              uint32_t *n_events_out, char *err, size_t err_len)
{
    const area_source_t *src = &study->area_source;
    area_t *area = NULL;
    event_t *events = NULL;
    uint32_t *idx = NULL, n = 0, built = 0;
    char eerr[512];
    if (s_resolve_events (study, &idx, &n, err, err_len) != 0)
        return -1;
    if (spec_check_size (study, n, err, err_len) != 0) {
        free (idx);
        return -1;
    }
    area = synth_area (src->preset, src->seed, eerr, sizeof eerr);
    if (!area) {
        err_set (err, err_len, "area.preset: %s", eerr);
        goto fail;
    }
    if (s_check_flood (study, area, err, err_len) != 0)
        goto fail;
    events = calloc (n, sizeof *events);
    if (!events) {
        err_set (err, err_len, "events: out of memory");
        goto fail;
    }
    for (built = 0; built < n; built++) {
        event_t *ev = &events[built];
        if (storms_event (storms_name (idx[built]), area, ev, eerr, sizeof eerr) != 0 ||
            truth_observe (area, ev, eerr, sizeof eerr) != 0) {
            err_set (err, err_len, "events[%u]: %s", built, eerr);
            built++; /* free this one too */
            goto fail;
        }
    }
    free (idx);
    *area_out = area;
    *events_out = events;
    *n_events_out = n;
    return 0;
fail:
    free (idx);
    study_compiled_free (&area, &events, &built);
    return -1;
}

/* An imported area and its catalogue events. The weather of each event
 * must be on the area's patches as stored now: an area re-imported with
 * another patch grid after its weather was imported is caught here. */
static int s_compile_database (const study_t *study, PGconn *conn, area_t **area_out,
                             event_t **events_out, uint32_t *n_events_out, char *err,
                             size_t err_len)
{
    const area_source_t *src = &study->area_source;
    area_t *area = NULL;
    event_t *events = NULL;
    char (*names)[64] = NULL;
    uint32_t n = 0, built = 0;
    int32_t area_id = 0;
    char eerr[1024];
    if (!conn)
        return err_fail (err, err_len, "area.name: the area \"%s\" is in the database, and no "
                         "database connection was given", src->name);
    if (db_load_area (conn, src->name, &area, &area_id, eerr, sizeof eerr) != 0)
        return err_fail (err, err_len, "area.name: %s", eerr);
    if (s_check_flood (study, area, err, err_len) != 0)
        goto fail;
    if (study->n_event_names == 0 || !study->event_names) {
        err_set (err, err_len, "events: the study names no events");
        goto fail;
    }
    if (study->n_event_names == 1 && strcmp (study->event_names[0], "all") == 0) {
        if (catalogue_list (conn, area_id, true, &names, &n, eerr, sizeof eerr) != 0) {
            err_set (err, err_len, "events: %s", eerr);
            goto fail;
        }
        if (n == 0) {
            err_set (err, err_len, "events: area %s has no event with weather: run resil "
                     "import weather", area->name);
            goto fail;
        }
        if (spec_check_size (study, n, err, err_len) != 0)
            goto fail;
    } else {
        n = study->n_event_names;
        names = calloc (n, sizeof *names);
        if (!names) {
            err_set (err, err_len, "events: out of memory");
            goto fail;
        }
        for (uint32_t i = 0; i < n; i++) {
            for (uint32_t j = 0; j < i; j++)
                if (strcmp (study->event_names[i], study->event_names[j]) == 0) {
                    err_set (err, err_len, "events[%u]: event \"%s\" is listed twice", i,
                             study->event_names[i]);
                    goto fail;
                }
            memcpy (names[i], study->event_names[i], sizeof names[i]);
        }
    }
    events = calloc (n, sizeof *events);
    if (!events) {
        err_set (err, err_len, "events: out of memory");
        goto fail;
    }
    for (built = 0; built < n; built++) {
        event_t *ev = &events[built];
        bool weather = false;
        if (catalogue_load_event (conn, area_id, names[built], ev, &weather, eerr,
                                  sizeof eerr) != 0) {
            err_set (err, err_len, "events[%u]: %s", built, eerr);
            goto fail;
        }
        if (!weather) {
            err_set (err, err_len, "events[%u]: event %s on area %s has no weather: run "
                     "resil import weather", built, ev->name, area->name);
            built++;
            goto fail;
        }
        if (ev->n_patches != area->n_patches) {
            err_set (err, err_len, "events[%u]: event %s has gusts on %u patches, area %s "
                     "has %u: import its weather again", built, ev->name, ev->n_patches,
                     area->name, area->n_patches);
            built++;
            goto fail;
        }
    }
    free (names);
    *area_out = area;
    *events_out = events;
    *n_events_out = n;
    return 0;
fail:
    free (names);
    study_compiled_free (&area, &events, &built);
    return -1;
}

int study_compile (const study_t *study, PGconn *conn, area_t **area_out, event_t **events_out,
                   uint32_t *n_events_out, char *err, size_t err_len)
{
    *area_out = NULL;
    *events_out = NULL;
    *n_events_out = 0;
    if (!study)
        return err_fail (err, err_len, "study_compile: NULL study");
    const char *gen = study->area_source.generator;
    if (strcmp (gen, "synthetic") == 0)
        return s_compile_synthetic (study, area_out, events_out, n_events_out, err, err_len);
    if (strcmp (gen, "database") == 0)
        return s_compile_database (study, conn, area_out, events_out, n_events_out, err,
                                 err_len);
    return err_fail (err, err_len, "area.generator: \"%s\" is not supported (known: synthetic, "
                     "database)", gen);
}
