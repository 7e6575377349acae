/*
 * queue_cmd.h - the queue of studies from the command line: resil submit,
 * resil cancel and resil studies (db/queue.h; a broker started without a
 * study file serves the queue, docs/broker.md).
 */
#ifndef RESIL_CLI_QUEUE_CMD_H
#define RESIL_CLI_QUEUE_CMD_H

/* resil submit [--db CONNINFO] [--data DIR] [--priority N] STUDY.json...;
 * argv[0] is "submit". Returns the exit code. */
int cmd_submit (int argc, char **argv);

/* resil cancel [--db CONNINFO] [--data DIR] STUDY_ID... */
int cmd_cancel (int argc, char **argv);

/* resil studies [--db CONNINFO] [--data DIR] [--all] */
int cmd_studies (int argc, char **argv);

#endif
