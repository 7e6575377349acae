/*
 * keygen.h - `resil keygen`: CURVE certificates for the programs (trust.h).
 */
#ifndef RESIL_CLI_KEYGEN_H
#define RESIL_CLI_KEYGEN_H

/* resil keygen [--dir DIR] ROLE NAME...; argv[0] is "keygen". Returns the
 * exit code. */
int cmd_keygen (int argc, char **argv);

#endif
