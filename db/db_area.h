/*
 * db_area.h - reading a stored study area back out of PostGIS: the inverse
 * of db_store_area, so that a study can run on an area that an importer
 * (resil import opendss / swmm) put in the database.
 *
 * The store writes doubles with 17 significant digits and PostgreSQL prints
 * them back shortest-exact, so a loaded area equals the stored one bit for
 * bit. Same conventions as db.h: PQexecParams with $n parameters, 0 / -1
 * with a message in err, the connection borrowed.
 */
#ifndef RESIL_DB_AREA_H
#define RESIL_DB_AREA_H

#include "area.h"
#include <libpq-fe.h>
#include <stddef.h>
#include <stdint.h>

/* Loads the area stored under name (resil.areas, nodes, components,
 * feeders, customers, patches, depots, and the sewer layer when it has one)
 * and validates it (area_validate). On success *out is a new area the
 * caller owns (area_destroy) and *area_id (may be NULL) its resil.areas id.
 * An unknown name is an error listing the stored area names. Reads only; it
 * runs inside the caller's transaction when there is one. On -1 *out is
 * NULL. */
int db_load_area (PGconn *conn, const char *name, area_t **out, int32_t *area_id,
                  char *err, size_t err_len);

/* The resil.areas id of the area stored under name into *area_id, or -1
 * with the same "not stored (stored areas: ...)" message as db_load_area. */
int db_area_id (PGconn *conn, const char *name, int32_t *area_id, char *err,
                size_t err_len);

#endif
