/*
 * catalogue.h - the named events of an imported study area
 * (resil.catalogue_events, schemas/005_catalogue.sql): each holds the
 * weather half (hourly gusts per patch, wind typing) and/or the observed
 * half (hourly customers out and its metrics) of one event, so that a study
 * on {"generator": "database"} resolves its event names here.
 *
 * Curated events (resil.curated_events, written by outages.h) reach the
 * catalogue through a trigger in the same transaction; nothing here needs
 * to be called for them.
 *
 * Windows (docs/import.md, "Weather and observed windows"). The weather
 * window is the study's clock: hour h of an event is start_time + h hours,
 * in the gusts and in the observed series alike. An event holding both
 * halves must satisfy the alignment rule: the observed series starts a
 * whole number of hours after (or at) the weather start, and the weather
 * window reaches through the observed peak hour (the first hour of the
 * maximum), so every hour in which observed outages were still climbing
 * has its wind. The observed series may run past the weather end: the
 * restoration tail happens in calm weather, just as a simulated episode
 * plays its restoration out past the window. catalogue_store_event checks
 * the rule on what it stores, whichever half arrives second, and refuses a
 * violation with both windows named; catalogue_load_event checks it again,
 * because a curated series reaches the catalogue through a trigger that
 * does not (a re-curation can move it under stored weather).
 *
 * Same conventions as db.h: PQexecParams with $n parameters, 0 / -1 with a
 * message in err, connection borrowed. A write runs in a transaction of its
 * own when conn is idle, and inside the caller's when one is open (the
 * caller then commits or rolls back).
 */
#ifndef RESIL_CATALOGUE_H
#define RESIL_CATALOGUE_H

#include "study.h"
#include <libpq-fe.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

/* Upserts the event ev->name of area area_id. When ev->gust is set, its
 * weather half is replaced: start_time = ev->start_unix, n_hours,
 * n_patches, the gusts, wind_typed (storms_wind_typed), weather_source
 * (must be "grib2", "csv" or "synthetic") and detail (may be NULL). When
 * ev->n_observed > 0 its observed half is replaced: the series from
 * ev->start_unix, its stats_observed_metrics and observed_source ("curated",
 * "csv" or "synthetic"). The other half of a stored event is kept as it is.
 * An event with neither half is an error. n_patches must equal the area's
 * patch count (checked against resil.areas). The stored row must then
 * satisfy the alignment rule above, else it is an error and nothing is
 * written (the caller's open transaction is left for it to roll back). */
int catalogue_store_event (PGconn *conn, int32_t area_id, const event_t *ev,
                           const char *weather_source, const char *detail,
                           const char *observed_source, char *err, size_t err_len);

/* Loads event name of area area_id into *out (which must hold no arrays):
 * name, start_unix (of the weather window, else of the observed series),
 * n_hours, n_patches and gust (NULL and n_patches 0 when it has no weather),
 * observed (n_observed 0 when none). *has_weather (may be NULL) says which.
 * With weather, the observed series is placed on the weather window's
 * hours: observed[h] is the count at start_unix + h hours, zero before the
 * observed series begins and after it ends, and n_observed = max (n_hours,
 * offset + stored length), so the observed metrics are those of the
 * stored series. An event whose halves break the alignment rule above
 * (possible when a re-curation moved the observed span under stored
 * weather) is an error naming both windows and the weather import that
 * fixes it. An unknown name is an error listing the area's catalogue
 * names. The caller owns the arrays (event_free). */
int catalogue_load_event (PGconn *conn, int32_t area_id, const char *name, event_t *out,
                          bool *has_weather, char *err, size_t err_len);

/* The names of the area's catalogue events, ascending (C collation); with
 * weather_only, only those with gusts. *names_p is a new array of *n_p
 * names the caller frees (free). 0 / -1. */
int catalogue_list (PGconn *conn, int32_t area_id, bool weather_only, char (**names_p)[64],
                    uint32_t *n_p, char *err, size_t err_len);

#endif
