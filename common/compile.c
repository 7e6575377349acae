/*
 * compile.c - a resolved study's area and events (see compile.h).
 *
 * Cost at city scale: the area takes well under a second; each event's
 * observed trajectory runs one engine episode (building the damage sampler
 * over every exposed component and hour dominates), a fraction of a second
 * each.
 */
#include "compile.h"
#include "storms.h"
#include "synth.h"
#include "truth.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* The known event names for an error message: "a, b, c, or all". */
static void known_events (char *buf, size_t len)
{
    buf[0] = '\0';
    for (uint32_t i = 0; i < storms_count (); i++) {
        strncat (buf, storms_name (i), len - strlen (buf) - 1);
        strncat (buf, ", ", len - strlen (buf) - 1);
    }
    strncat (buf, "or all", len - strlen (buf) - 1);
}

/* Resolves the names into catalogue indexes; caller frees *idx_out. */
static int resolve_events (const study_t *study, uint32_t **idx_out, uint32_t *n_out,
                           char *err, size_t err_len)
{
    char known[512];
    if (study->n_event_names == 0 || !study->event_names) {
        known_events (known, sizeof known);
        snprintf (err, err_len, "events: the study names no events (known: %s)", known);
        return -1;
    }
    bool all = study->n_event_names == 1 && strcmp (study->event_names[0], "all") == 0;
    uint32_t n = all ? storms_count () : study->n_event_names;
    uint32_t *idx = calloc (n, sizeof *idx);
    if (!idx) {
        snprintf (err, err_len, "events: out of memory");
        return -1;
    }
    for (uint32_t i = 0; i < n; i++) {
        if (all) {
            idx[i] = i;
            continue;
        }
        const char *name = study->event_names[i];
        int k = storms_find (name);
        if (k < 0) {
            known_events (known, sizeof known);
            snprintf (err, err_len, "events[%u]: unknown event \"%s\"%s (known: %s)", i, name,
                      strcmp (name, "all") == 0 ? " (\"all\" must be the only name)" : "",
                      known);
            free (idx);
            return -1;
        }
        for (uint32_t j = 0; j < i; j++)
            if (idx[j] == (uint32_t) k) {
                snprintf (err, err_len, "events[%u]: event \"%s\" is listed twice", i, name);
                free (idx);
                return -1;
            }
        idx[i] = (uint32_t) k;
    }
    *idx_out = idx;
    *n_out = n;
    return 0;
}

void study_compiled_free (area_t **area, event_t **events, uint32_t *n_events)
{
    if (area)
        area_destroy (area);
    if (events && *events) {
        for (uint32_t i = 0; n_events && i < *n_events; i++)
            event_free (&(*events)[i]);
        free (*events);
        *events = NULL;
    }
    if (n_events)
        *n_events = 0;
}

int study_compile (const study_t *study, area_t **area_out, event_t **events_out,
                   uint32_t *n_events_out, char *err, size_t err_len)
{
    area_t *area = NULL;
    event_t *events = NULL;
    uint32_t *idx = NULL, n = 0, built = 0;
    char eerr[512];

    *area_out = NULL;
    *events_out = NULL;
    *n_events_out = 0;
    if (!study) {
        snprintf (err, err_len, "study_compile: NULL study");
        return -1;
    }
    const area_source_t *src = &study->area_source;
    if (strcmp (src->generator, "synthetic") != 0) {
        snprintf (err, err_len, "area.generator: \"%s\" is not supported (known: synthetic)",
                  src->generator);
        return -1;
    }
    if (resolve_events (study, &idx, &n, err, err_len) != 0)
        return -1;
    area = synth_area (src->preset, src->seed, eerr, sizeof eerr);
    if (!area) {
        snprintf (err, err_len, "area.preset: %s", eerr);
        goto fail;
    }
    /* A coupled configuration needs pumps and conduits to flood; without
     * them it would silently run as a power-only one. Every synthetic
     * preset has a sewer layer; imported areas may not. */
    if (!area->sewer_x || area->n_pumps == 0 || area->n_conduits == 0)
        for (uint32_t i = 0; i < study->n_configs; i++)
            if (study->configs[i].flood) {
                snprintf (err, err_len,
                          "configs[%u].flood.enabled: the study area has no sewer network", i);
                goto fail;
            }
    events = calloc (n, sizeof *events);
    if (!events) {
        snprintf (err, err_len, "events: out of memory");
        goto fail;
    }
    for (built = 0; built < n; built++) {
        event_t *ev = &events[built];
        if (storms_event (storms_name (idx[built]), area, ev, eerr, sizeof eerr) != 0 ||
            truth_observe (area, ev, eerr, sizeof eerr) != 0) {
            snprintf (err, err_len, "events[%u]: %s", built, eerr);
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
