/*
 * export.h - `resil export opendss --area NAME DIR`: a stored study area
 * (the synthetic city or an imported circuit) written as an OpenDSS model
 * (opendss_export), so that OpenDSS and other tools read the same network.
 *
 * Exit codes: 0 written, 1 bad usage or an unknown area, 2 the database is
 * unreachable, 3 a file could not be written.
 */
#ifndef RESIL_CLI_EXPORT_H
#define RESIL_CLI_EXPORT_H

/* Runs `resil export ...`; argv[0] is "export". Returns the exit code. */
int cmd_export (int argc, char **argv);

#endif
