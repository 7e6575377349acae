/*
 * fuzz_geojson.c - libFuzzer harness for the outage snapshot reader
 * (import/snapshot.h): the input is one GeoJSON snapshot file, named with a
 * time so that a snapshot without a "timestamp" member can be read too.
 */
#include "fuzz_util.h"
#include "snapshot.h"

#include <stdint.h>

int LLVMFuzzerTestOneInput (const uint8_t *data, size_t len);

int LLVMFuzzerTestOneInput (const uint8_t *data, size_t len)
{
    const char *path = fz_write ("outages_20240601T1200Z.geojson", data, len);
    char err[1024];
    snapshot_t *s = snapshot_read (path, err, sizeof err);
    snapshot_destroy (&s);
    return 0;
}
