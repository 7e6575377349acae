/*
 * dbadmin.h - the database owner's commands: `resil migrate` applies the
 * schema's migrations, `resil roles` creates the writer and analyst roles
 * and their logins (db/roles.h, docs/security.md).
 */
#ifndef RESIL_CLI_DBADMIN_H
#define RESIL_CLI_DBADMIN_H

/* resil migrate [--db CONNINFO] [--data DIR]; argv[0] is "migrate". */
int cmd_migrate (int argc, char **argv);

/* resil roles [--db CONNINFO] [--data DIR] [--dir DIR] [--writer NAME]...
 * [--analyst NAME]...; argv[0] is "roles". */
int cmd_roles (int argc, char **argv);

#endif
