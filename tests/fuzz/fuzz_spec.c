/*
 * fuzz_spec.c - libFuzzer harness for the study spec (study/spec.h): any
 * bytes as a study JSON; an accepted spec must also give its canonical
 * form and study id.
 */
#include "spec.h"

#include <stdint.h>
#include <stdlib.h>
#include <string.h>

int LLVMFuzzerTestOneInput (const uint8_t *data, size_t len);

int LLVMFuzzerTestOneInput (const uint8_t *data, size_t len)
{
    char *text = malloc (len + 1);
    if (!text)
        return 0;
    memcpy (text, data, len);
    text[len] = '\0';
    study_t s;
    char err[1024];
    if (spec_parse_string (text, &s, err, sizeof err) == 0) {
        char *canon = spec_canonical_json (&s, err, sizeof err);
        char id[128];
        if (!canon || spec_study_id (&s, id, sizeof id, err, sizeof err) != 0)
            abort (); /* an accepted spec always has both */
        free (canon);
        study_clear (&s);
    }
    free (text);
    return 0;
}
