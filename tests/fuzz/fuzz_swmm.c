/*
 * fuzz_swmm.c - libFuzzer harness for the SWMM .inp reader (import/swmm.h):
 * the input is an .inp file attached to the harness's small area (made
 * once; an import that succeeds gets a fresh one next time, as it now has
 * a sewer layer). Pumps too far from the area are dropped, not refused.
 */
#include "fuzz_util.h"
#include "swmm.h"

#include <stdint.h>

int LLVMFuzzerTestOneInput (const uint8_t *data, size_t len);

int LLVMFuzzerTestOneInput (const uint8_t *data, size_t len)
{
    static area_t *area;
    char err[1024];
    if (!area)
        area = fz_small_area ();
    const char *inp = fz_write ("model.inp", data, len);
    swmm_opts_t o;
    swmm_opts_defaults (&o);
    o.unmapped = SWMM_UNMAPPED_DROP;
    swmm_report_t report;
    if (swmm_import (inp, &o, area, &report, err, sizeof err) == 0)
        area_destroy (&area); /* it has a sewer layer now */
    swmm_report_free (&report);
    return 0;
}
