/*
 * dss_elem.h - the element classes of an OpenDSS script as the importer
 * sees them: which classes it keeps (Line, LineCode, LineGeometry,
 * Transformer, XfmrCode, Load, Circuit/Vsource, SwtControl), which it reads
 * and skips (Capacitor, Monitor, LoadShape, ...), the defaults of a new
 * element and what the properties the model needs do to it. Properties the
 * model has no use for are accepted and ignored.
 */
#ifndef RESIL_DSS_ELEM_H
#define RESIL_DSS_ELEM_H

#include "dss_model.h"
#include "dss_parse.h"

#include <stddef.h>
#include <stdint.h>

/* The DSS_C_* class of a lower-case class name: DSS_C_IGNORED for classes
 * the model has no use for, DSS_C_NONE for names OpenDSS does not know. */
int dss_elem_class (const char *cls);

/* The key of element name of class cls (cls_name its lower-case name) in
 * its table: the lower-case name, prefixed "class." for the classes that
 * share a table with another (AutoTrans; Reactor, Capacitor, Fault). */
void dss_elem_key (int cls, const char *cls_name, const char *name, char *key, size_t key_len);

/* The model's table of a class, NULL for the circuit and ignored classes. */
dss_table_t *dss_elem_table (dss_model_t *m, int cls);

/* Gives item idx of class c (just made by dss_table_new) OpenDSS's defaults,
 * its label (kept by the model) and where it is defined; key is its
 * lower-case name, which carries overhead/underground evidence for a line
 * code. Lines defined in a file whose name says "service" are services. */
void dss_elem_defaults (dss_model_t *m, int c, uint32_t idx, char *label, dss_where_t at,
                        const char *key);

/* Applies cmd->params[from..] to the active element (m->act_cls,
 * m->act_idx), named or positional after m->act_pos. 0, or -1 with
 * "file:line: label: reason" in err for a value that cannot be read. */
int dss_elem_apply (dss_model_t *m, const dss_cmd_t *cmd, size_t from, char *err,
                    size_t err_len);

#endif
