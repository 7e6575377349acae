/*
 * import.h - `resil import opendss|swmm|weather|outages|survey ...`: real
 * inputs into the PostGIS study tables (docs/import.md walks through them).
 *
 * Each subcommand reads its files with the pure importer of its kind
 * (opendss.h, swmm.h, weather.h, outages.h), writes in one transaction (a
 * failed import leaves every table as it was), and prints what it imported
 * as "key: value" lines on stdout; errors go to stderr naming the file, the
 * line or message, and the reason.
 *
 * Exit codes: 0 imported, 1 bad input or usage (nothing written), 2 the
 * database is unreachable or its migrations fail.
 */
#ifndef RESIL_CLI_IMPORT_H
#define RESIL_CLI_IMPORT_H

#include <stddef.h>

/* Runs `resil import ...`; argv[0] is "import". Returns the exit code. */
int cmd_import (int argc, char **argv);

#endif
