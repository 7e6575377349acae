/*
 * status.h - `resil status`: asks a running broker what it is doing
 * (StatusRequest over its own socket; docs/broker.md "Status").
 */
#ifndef RESIL_CLI_STATUS_H
#define RESIL_CLI_STATUS_H

/* resil status --broker EP [--cert FILE --broker-key FILE] [--json];
 * argv[0] is "status". Returns the exit code. */
int cmd_status (int argc, char **argv);

#endif
