/*
 * findings.h - docs/findings.md: the paper's findings, one by one, with a
 * finalized study's numbers and 95 % intervals and a plain verdict
 * (reproduced, not reproduced, not testable here, and why), read from the
 * resil.* tables (`resil findings STUDY`; studies/paper.json is the study
 * they are written for). Deterministic text, like report.h.
 */
#ifndef RESIL_FINDINGS_H
#define RESIL_FINDINGS_H

#include <libpq-fe.h>
#include <stddef.h>
#include <stdio.h>

/* Writes the findings of the stored, finalized study as Markdown to out.
 * Configurations are found by the names studies/paper.json gives them
 * (reference, overhead-services, crews6-u2-4, random, criticality, hybrid,
 * the fragility sweep, coupled); a finding whose configurations the study
 * lacks is "not testable here". Returns 0, or -1 with the reason in err. */
int findings_markdown (PGconn *conn, const char *study_id, FILE *out, char *err, size_t err_len);

#endif
