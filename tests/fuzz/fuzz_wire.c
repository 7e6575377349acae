/*
 * fuzz_wire.c - libFuzzer harness for every message a program reads off
 * the wire (wire/wire.h): the first byte chooses what the rest is.
 *   even: one frame as wire_unpack sees it (every Envelope body); a
 *         UnitResult that decodes goes on through the collector's checks
 *         (db_units_check), as a received one does before it is stored;
 *   odd:  a study blob as wire_study_unpack sees it (the worker, after the
 *         chunks are joined and their hash checked).
 */
#include "db.h"
#include "study.h"
#include "wire.h"

#include <czmq.h>
#include <stdint.h>

int LLVMFuzzerTestOneInput (const uint8_t *data, size_t len);

int LLVMFuzzerTestOneInput (const uint8_t *data, size_t len)
{
    if (len == 0)
        return 0;
    char err[1024];
    if (data[0] % 2 == 0) {
        zframe_t *frame = zframe_new (data + 1, len - 1);
        if (!frame)
            return 0;
        Resil__Envelope *env = wire_unpack (frame, err, sizeof err);
        if (env) {
            (void) wire_body_name (env);
            if (env->body_case == RESIL__ENVELOPE__BODY_RESULT) {
                const Resil__UnitResult *ur = env->result;
                (void) db_units_check (&ur, 1, err, sizeof err);
            }
            wire_free (env);
        }
        zframe_destroy (&frame);
        return 0;
    }
    study_t s;
    area_t *area = NULL;
    event_t *events = NULL;
    uint32_t n_events = 0;
    if (wire_study_unpack (data + 1, len - 1, &s, &area, &events, &n_events, err, sizeof err)
        == 0) {
        study_compiled_free (&area, &events, &n_events);
        study_clear (&s);
    }
    return 0;
}
