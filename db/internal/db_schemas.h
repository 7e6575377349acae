/*
 * db_schemas.h - the migrations schemas/NNN_*.sql built into the library
 * (db_schemas.c is generated from them by db/embed_schemas.cmake), so that
 * db_migrate needs no source tree on the machine it runs on.
 */
#ifndef RESIL_DB_SCHEMAS_H
#define RESIL_DB_SCHEMAS_H

#include <stddef.h>

/* One migration: its file name ("001_core.sql"; its number is its version
 * in resil.schema_migrations) and its whole text, NUL-terminated. */
typedef struct {
    const char *name;
    const char *sql;
} db_schema_t;

/* The migrations in file-name order; db_schemas[db_n_schemas] is {NULL, NULL}. */
extern const db_schema_t db_schemas[];
extern const size_t db_n_schemas;

#endif
