/*
 * spec.h - the study spec: JSON in, a fully validated and resolved study_t
 * out (docs/study-spec.md describes the format).
 *
 * Validation is complete before anything is returned: a spec either yields
 * a whole study, with defaults applied and sweeps expanded into named
 * configurations, or an error that names the offending field path and the
 * reason ("configs[2].crews: must be a positive integer, got -3"), and no
 * study at all. Event names are only syntax-checked here; compile.c resolves
 * them against the catalogue.
 *
 * The study id is name + "-" + the first 12 hex digits of the SHA-256 of
 * the study's canonical JSON (spec_canonical_json): the resolved study, not
 * the text the user wrote, so two specs that mean the same study (a default
 * written out or left implicit, a sweep or its expansion, keys in another
 * order) get the same id, and any change to what would be simulated changes it.
 */
#ifndef RESIL_SPEC_H
#define RESIL_SPEC_H

#include "study.h"
#include <stddef.h>

/* Most configurations a spec may expand to, sweeps included. */
#define SPEC_MAX_CONFIGS 10000
/* Most episodes (events x configurations x episodes) and work units a study
 * may hold: beyond them the broker's plan and the database's rows are past
 * what a study can finish, so the study is refused before anything is
 * stored. */
#define SPEC_MAX_STUDY_EPISODES 1000000000ULL
#define SPEC_MAX_STUDY_UNITS 100000000ULL

/* Refuses a study of n_events x s->n_configs x s->episodes beyond the
 * limits above, naming its size. 0 / -1 with a reason in err. The parser
 * checks with the events it names; the compiler again once "all" is
 * resolved. */
int spec_check_size (const study_t *s, uint64_t n_events, char *err, size_t err_len);

/* Parses and validates the spec in json_text and fills *out (its previous
 * contents are overwritten, not freed: clear it first if it holds a study).
 * Returns 0 on success; the caller owns what *out holds and frees it with
 * study_clear. Returns -1 with a message in err (err_len bytes) and *out
 * cleared otherwise. JSON syntax errors give jansson's line and column:
 * "line 3, column 14: unexpected token near '}'". */
int spec_parse_string (const char *json_text, study_t *out, char *err, size_t err_len);

/* Like spec_parse_string on the contents of the file at path. Every error
 * message starts with the path: "studies/x.json: cannot open: No such file
 * or directory", "studies/x.json: episodes: missing". */
int spec_load_file (const char *path, study_t *out, char *err, size_t err_len);

/* The canonical JSON of a resolved study: every field of every (expanded)
 * configuration written out, keys sorted, compact, reals exact. It is itself
 * a valid spec that resolves to the same study and the same id. Returns a
 * string the caller frees with free(), or NULL with a message in err (a
 * value JSON cannot hold, such as a NaN, or out of memory). */
char *spec_canonical_json (const study_t *s, char *err, size_t err_len);

/* Computes the id of s (see above) into id (id_len bytes, at least
 * sizeof s->id is always enough). Returns 0, or -1 with a message in err. */
int spec_study_id (const study_t *s, char *id, size_t id_len, char *err, size_t err_len);

#endif
