/*
 * synth_cmd.h - `resil synth outages ...`: the synthetic study's bundled
 * events as hourly outage-polygon snapshots (synth_outages.h), so that the
 * synthetic `city` reaches its observed events through `resil import
 * outages` like real records; `resil synth survey ...`: its households'
 * outage-experience survey after those events (synth_survey.h) as the CSV
 * `resil import survey` reads (docs/import.md, docs/synthetic.md).
 *
 * Exit codes: 0 written, 1 bad input or usage, 2 database unreachable
 * (only with --store-area), 3 a file could not be written.
 */
#ifndef RESIL_CLI_SYNTH_CMD_H
#define RESIL_CLI_SYNTH_CMD_H

/* Runs `resil synth ...`; argv[0] is "synth". Returns the exit code. */
int cmd_synth (int argc, char **argv);

#endif
