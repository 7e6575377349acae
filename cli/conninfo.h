/*
 * conninfo.h - the database the resil front end talks to: the conninfo a
 * user gave with --db, or the project's local PostgreSQL/PostGIS cluster,
 * started or reused under a data folder by localdb.sh (scripts/localdb.sh,
 * installed as <prefix>/share/resil/localdb.sh and copied to the same place
 * in the build tree; $RESIL_LOCALDB overrides where it is looked for).
 */
#ifndef RESIL_CLI_CONNINFO_H
#define RESIL_CLI_CONNINFO_H

#include <libpq-fe.h>
#include <stddef.h>
#include <stdio.h>

/* The conninfo `resil run` would use: db when given, else the project's
 * local cluster under data (default var/pg; started or reused). 0, or -1
 * with the reason already on stderr. */
int cli_conninfo (const char *db, const char *data, char *buf, size_t len);

/* Connects to db (or the local cluster under data), with the schema
 * migrated when migrate is true (up to date: only read). NULL after saying
 * why on stderr as "resil CMD: reason". Caller PQfinishes. */
PGconn *cli_db_connect (const char *cmd, const char *db, const char *data, int migrate);

/* Parses the options of a command that takes only --db CONNINFO and
 * --data DIR (default $RESIL_DATA) and --help, and n_operands operands
 * after them (-1: one or more; argv[0] is the command). Sets *db and *data. Returns -1 when
 * they are good, else the exit code: 0 after --help, 1 on bad usage (usage
 * printed to stdout or stderr). */
int cli_db_options (int argc, char **argv, int n_operands, void (*usage) (FILE *out),
                    const char **db, const char **data);

#endif
