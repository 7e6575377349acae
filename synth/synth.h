/*
 * synth.h - the deterministic synthetic study-area generator: substations,
 * radial feeders along a street-like grid, laterals, secondaries, one
 * service drop per premise, customer points, vegetation exposure, 3 km
 * weather patches and crew depots (MODEL.md section 1).
 *
 * The project's default study runs on a generated area so that it needs no
 * external data; docs/synthetic.md describes the construction and its
 * numbers. Everything is a pure function of (preset, seed): the same pair
 * gives identical arrays on any machine.
 */
#ifndef RESIL_SYNTH_H
#define RESIL_SYNTH_H

#include "area.h"
#include <stddef.h>
#include <stdint.h>

/* Builds the area of a preset:
 *   "tiny" - 2 substations, 4 feeders, a few hundred customers, 2 depots,
 *            for unit and end-to-end tests;
 *   "city" - Detroit scale (>= 600 feeders, >= 300,000 customers) on a
 *            25 km x 20 km footprint in EPSG:32617, 7 depots.
 * Both carry a sewer layer: tree-like collection networks on a street
 * lattice draining to one lift station per sewershed, each wet well with a
 * force main to an outfall; "city" has 35 pumps and about 12,000 conduits,
 * "tiny" 2 pumps and 48 conduits. The city's lift stations draw power from
 * feeder roots except three on an overhead trunk (so flooding is rare and
 * comes with severe outages); the tiny ones from their feeder's most exposed
 * bus (so tests flood). docs/synthetic.md, "Sewer network", has the numbers.
 * Returns a valid area (area_validate holds) named "synthetic-<preset>-<seed>",
 * or NULL with a message in err for an unknown preset or out of memory.
 * Caller owns the result (area_destroy). */
area_t *synth_area (const char *preset, uint64_t seed, char *err, size_t err_len);

/* The name synth_area gives the area of (preset, seed),
 * "synthetic-<preset>-<seed>", into buf (len bytes). Returns 0, or -1 when
 * it does not fit (buf then holds a truncated name). */
int synth_area_name (const char *preset, uint64_t seed, char *buf, size_t len);

/* Number of presets and the name of preset i (NULL when out of range), in a
 * fixed order, so that error messages and help texts can list them. */
uint32_t synth_preset_count (void);
const char *synth_preset_name (uint32_t i);

#endif
