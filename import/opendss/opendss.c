/*
 * opendss.c - turns an OpenDSS circuit into a study area (opendss.h).
 *
 * Two phases. Reading runs the commands dss_parse.c hands out through
 * dss_script.c into the circuit model of dss_model.h, keeping per class only
 * what matters for resilience. Building (dss_build.c) turns the model into a
 * radial area rooted at the source bus. This file holds the public entry
 * points: options, the orchestration of the two phases, and the names of
 * what the area's ids stand for.
 */
#include "opendss.h"
#include "dss_build.h"
#include "dss_model.h"
#include "dss_parse.h"
#include "dss_script.h"
#include "errmsg.h"

#include <ctype.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

void opendss_opts_defaults (opendss_opts_t *opts)
{
    memset (opts, 0, sizeof *opts);
    opts->srid = 32617;
    opts->coord_unit_m = 1.0;
    opts->default_length_unit_m = 1.0;
    opts->underground_default = 0;
    opts->veg_overhead = 0.5;
    opts->patch_size_m = 3000.0;
    opts->patch_margin_m = 1000.0;
    opts->lv_kv = 1.0;
    opts->name = NULL;
    opts->max_unreachable = 0.01;
    opts->sub_kv = 35.0;
}

static int s_check_opts (const opendss_opts_t *o, char *err, size_t err_len)
{
    if (!(o->coord_unit_m > 0) || !isfinite (o->coord_unit_m))
        return err_fail (err, err_len,
                         "opendss: coord_unit_m must be a positive number of metres, got %g",
                         o->coord_unit_m);
    if (!(o->default_length_unit_m > 0) || !isfinite (o->default_length_unit_m))
        return err_fail (err, err_len, "opendss: default_length_unit_m must be positive, got %g",
                         o->default_length_unit_m);
    if (!(o->veg_overhead >= 0 && o->veg_overhead <= 1))
        return err_fail (err, err_len, "opendss: veg_overhead must be in [0,1], got %g",
                         o->veg_overhead);
    if (!(o->patch_size_m > 0) || !(o->patch_margin_m >= 0) || !isfinite (o->patch_size_m)
        || !isfinite (o->patch_margin_m)) {
        return err_fail (err, err_len, "opendss: patch_size_m must be > 0 and patch_margin_m >= 0");
    }
    if (!(o->max_unreachable >= 0 && o->max_unreachable <= 1))
        return err_fail (err, err_len, "opendss: max_unreachable must be a share in [0,1], got %g",
                         o->max_unreachable);
    if (!(o->sub_kv > 0) || !isfinite (o->sub_kv))
        return err_fail (err, err_len, "opendss: sub_kv must be a positive voltage, got %g",
                         o->sub_kv);
    if (!(o->lv_kv > 0))
        return err_fail (err, err_len, "opendss: lv_kv must be positive, got %g", o->lv_kv);
    if (o->srid <= 0)
        return err_fail (err, err_len, "opendss: srid must be positive, got %d", (int) o->srid);
    return 0;
}

area_t *opendss_import_names (const char *master_path, const opendss_opts_t *opts,
                              opendss_report_t *report, opendss_names_t **names_p,
                              char *err, size_t err_len)
{
    opendss_opts_t defaults;
    opendss_report_t scratch;
    if (names_p)
        *names_p = NULL;
    if (!opts) {
        opendss_opts_defaults (&defaults);
        opts = &defaults;
    }
    if (!report)
        report = &scratch;
    memset (report, 0, sizeof *report);
    if (s_check_opts (opts, err, err_len) != 0)
        return NULL;
    dss_reader_t *rd = dss_reader_new (master_path, opts->allow_outside, err, err_len);
    if (!rd)
        return NULL;
    dss_model_t m;
    dss_model_init (&m, opts, report);
    area_t *area = NULL;
    dss_cmd_t cmd;
    int rc;
    while ((rc = dss_reader_next (rd, &cmd, err, err_len)) == 1) {
        report->commands++;
        if (dss_script_command (&m, rd, &cmd, err, err_len) != 0) {
            rc = -1;
            break;
        }
    }
    report->files = dss_reader_files (rd);
    if (rc == 0 && opts->buscoords
        && dss_script_read_coords (&m, opts->buscoords, opts->coords_srid, 0, err, err_len) != 0)
        rc = -1;
    if (rc == 0)
        area = dss_build (&m, master_path, names_p, err, err_len);
    dss_model_free (&m);
    dss_reader_destroy (&rd);
    return area;
}

area_t *opendss_import (const char *master_path, const opendss_opts_t *opts,
                        opendss_report_t *report, char *err, size_t err_len)
{
    return opendss_import_names (master_path, opts, report, NULL, err, err_len);
}
