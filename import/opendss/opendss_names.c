/*
 * opendss_names.c - the name table of an imported OpenDSS area
 * (opendss_names.h).
 */
#include "opendss_names.h"

#include <ctype.h>
#include <stdlib.h>
#include <string.h>

void opendss_names_destroy (opendss_names_t **self_p)
{
    if (!self_p || !*self_p)
        return;
    opendss_names_t *self = *self_p;
    if (self->node_name)
        for (uint32_t i = 0; i < self->n_nodes; i++)
            free (self->node_name[i]);
    if (self->edge_name)
        for (uint32_t i = 0; i < self->n_edges; i++)
            free (self->edge_name[i]);
    if (self->cust_name)
        for (uint32_t i = 0; i < self->n_customers; i++)
            free (self->cust_name[i]);
    free (self->node_name);
    free (self->edge_name);
    free (self->cust_name);
    free (self);
    *self_p = NULL;
}

int64_t opendss_names_find_bus (const opendss_names_t *self, const char *bus)
{
    if (!self || !bus)
        return -1;
    char key[256];
    size_t i = 0;
    for (; bus[i] && bus[i] != '.' && i + 1 < sizeof key; i++)
        key[i] = (char) tolower ((unsigned char) bus[i]);
    key[i] = '\0';
    for (uint32_t n = 0; n < self->n_nodes; n++)
        if (strcmp (self->node_name[n], key) == 0)
            return n;
    return -1;
}
