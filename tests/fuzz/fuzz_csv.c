/*
 * fuzz_csv.c - libFuzzer harness for the CSV readers: the first byte
 * chooses the reader, the rest is the file.
 *   even: a weather CSV (import/weather.h, weather_csv) for the harness's
 *         small area and a 6-hour window from 2024-06-01T12Z;
 *   odd:  a survey CSV (import/survey.h) with response column "response".
 */
#include "fuzz_util.h"
#include "survey.h"
#include "weather.h"

#include <stdint.h>

int LLVMFuzzerTestOneInput (const uint8_t *data, size_t len);

int LLVMFuzzerTestOneInput (const uint8_t *data, size_t len)
{
    static area_t *area;
    char err[1024];
    if (len == 0)
        return 0;
    const char *path = fz_write ("input.csv", data + 1, len - 1);
    if (data[0] % 2 == 0) {
        if (!area)
            area = fz_small_area ();
        event_t ev;
        memset (&ev, 0, sizeof ev);
        if (weather_csv (path, area, 1717243200, 6, &ev, err, sizeof err) == 0)
            event_free (&ev);
        return 0;
    }
    survey_t s;
    memset (&s, 0, sizeof s);
    (void) survey_read_csv (path, "response", &s, err, sizeof err);
    survey_free (&s);
    return 0;
}
