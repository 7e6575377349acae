/*
 * ask.h - one request to a running broker and its answer, for the operator
 * commands (resil status, resil submit --broker): a DEALER socket with the
 * operator's keys (trust.h), the request, the answer within 5 s.
 */
#ifndef RESIL_CLI_ASK_H
#define RESIL_CLI_ASK_H

#include "trust.h"
#include "wire.h"

/* Sends req to the broker at endpoint and returns its answer (caller
 * wire_frees it): the envelope whose body is want, or NULL after printing
 * "resil CMD: reason" (keys, no answer in time, an Error from the broker,
 * another body). */
Resil__Envelope *cli_ask_broker (const char *cmd, const char *endpoint,
                                 const trust_args_t *keys, const Resil__Envelope *req,
                                 int want);

#endif
