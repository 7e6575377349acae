/*
 * fuzz_opendss.c - libFuzzer harness for the OpenDSS reader and importer
 * (import/opendss.h): the input is a Master script, optionally followed by
 * a line "#--next-file--" and a second file, coords.csv, that the script
 * may name (Buscoords coords.csv, Redirect coords.csv). Both sit in a
 * model folder of their own, so the reader's confinement to the model's
 * tree holds as in a real import.
 */
#include "fuzz_util.h"
#include "opendss.h"

#include <stdint.h>
#include <sys/stat.h>

int LLVMFuzzerTestOneInput (const uint8_t *data, size_t len);

int LLVMFuzzerTestOneInput (const uint8_t *data, size_t len)
{
    static int made;
    if (!made) {
        char model[640];
        snprintf (model, sizeof model, "%s/model", fz_dir ());
        mkdir (model, 0700);
        made = 1;
    }
    const uint8_t *rest;
    size_t rest_len;
    size_t first = fz_split (data, len, &rest, &rest_len);
    const char *master = fz_write ("model/Master.dss", data, first);
    fz_write ("model/coords.csv", rest ? rest : (const uint8_t *) "", rest_len);
    opendss_opts_t o;
    opendss_opts_defaults (&o);
    opendss_report_t report;
    char err[1024];
    area_t *a = opendss_import (master, &o, &report, err, sizeof err);
    area_destroy (&a);
    return 0;
}
