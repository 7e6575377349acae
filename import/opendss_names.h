/*
 * opendss_names.h - the names of what an imported OpenDSS area's ids stand
 * for (buses, elements, loads), kept apart from the import itself so that
 * the build phase and the importer's callers share one table.
 */
#ifndef RESIL_OPENDSS_NAMES_H
#define RESIL_OPENDSS_NAMES_H

#include <stdint.h>

/* Names of what the area's ids stand for, so that the importer's caller can
 * store them and map other data (pumps, survey points) onto the network by
 * name: node i is bus node_name[i], edge e is element edge_name[e] ("line.l12",
 * "transformer.reg1a"), customer c is load cust_name[c]. All lower case. */
typedef struct {
    char circuit[64];
    uint32_t n_nodes, n_edges, n_customers;
    char **node_name;
    char **edge_name;
    char **cust_name;
} opendss_names_t;

/* Node id of a bus name (case-insensitive, node suffix ignored), -1 when
 * the area has no such bus. */
int64_t opendss_names_find_bus (const opendss_names_t *self, const char *bus);

/* Frees the names and sets *self_p to NULL. Safe on NULL. */
void opendss_names_destroy (opendss_names_t **self_p);

#endif
