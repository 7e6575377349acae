/*
 * dss_value.h - reading the values and names of an OpenDSS script: numbers,
 * booleans, length units, lists, "Class.Name" references and the
 * overhead/underground evidence in names. Pure functions of their text; the
 * rules are those docs/import-opendss.md states for analysts.
 */
#ifndef RESIL_DSS_VALUE_H
#define RESIL_DSS_VALUE_H

#include "dss_parse.h"

#include <stddef.h>

/* Copies src lower-cased into dst (len bytes, always terminated). */
void dss_lower (char *dst, size_t len, const char *src);

/* The number a property value stands for, as OpenDSS's MakeDouble reads it:
 * a plain decimal number, or, when the value was quoted or bracketed with
 * any of " ' ( [ {, an in-line RPN expression ("(8 1000 /)" is 0.008,
 * "[236]" 236). 0, or -1 when the value is not a number. */
int dss_value_num (const dss_param_t *p, double *out);

/* The first element of an array or matrix value ("[0.1 | 0.2 0.3]" is
 * 0.1). 0, or -1 when it is not a number. */
int dss_value_first (const dss_param_t *p, double *out);

/* 1 when the first letter is y or t (yes, true), else 0, as OpenDSS reads it. */
int dss_value_bool (const char *v);

/* Metres per OpenDSS length unit; 0 for "none", -1 when unknown. */
double dss_unit_m (const char *u);

/* Overhead/underground evidence in a name such as "OH-3X_477AAC" or
 * "UG-1C1/0ALURD": 1 underground, 0 overhead, -1 none. */
int dss_ug_from_name (const char *name);

/* The same from a linetype value ("oh", "ug", "ug_ts", ...). */
int dss_ug_from_linetype (const char *v);

/* Index of w in the NULL-terminated list, -1 when absent. */
int dss_in_list (const char *const *list, const char *w);

/* Splits "Class.Name": lower-cases the class into cls (cls_len bytes) and
 * points *name into ref after the dot. 0, or -1 without a dot. */
int dss_split_ref (const char *ref, char *cls, size_t cls_len, const char **name);

/* Fills out from a list value "[a b c]" / "(a, b)" (at most max items, each
 * cut to 127 characters); returns the count. */
int dss_split_list (const char *v, char out[][128], int max);

#endif
