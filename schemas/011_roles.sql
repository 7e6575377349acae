-- 011_roles.sql - what the project's database roles may do, in one place.
--
-- Three kinds of login use a resil database (docs/security.md):
--   the owner      owns the schemas and applies the migrations (resil migrate);
--                  the only role with DDL rights;
--   resil_writer   the group of the broker's, collector's and importers' logins:
--                  reads every table and inserts, updates and deletes rows in
--                  the data tables; reads resil.schema_migrations only; no
--                  DDL, no TRUNCATE;
--   resil_analyst  the group of analysts' logins: reads every table and view.
-- The two groups are created by `resil roles` (roles belong to the cluster,
-- not to one database) and may not exist; resil.apply_grants () grants to the
-- ones that do. db_migrate calls it after applying migrations, so a table a
-- later migration adds is covered as soon as it exists, and `resil roles`
-- calls it after creating the groups.
--
-- The two things the programs do that PostgreSQL reserves for a table's owner
-- are done by the owner's functions below (SECURITY DEFINER, with a fixed
-- search_path and every name qualified): storing an area attaches new
-- partitions to resil.nodes, components and customers (009_area_partitions),
-- and finalising a study analyses the episode tables.

-- A new, empty partition table of resil.<parent> for one area, in
-- resil_parts, for the caller to fill (COPY ... FREEZE is allowed: the table
-- is new in the caller's transaction) and then hand to attach_area_partition.
-- The caller's login may insert into it until then.
CREATE FUNCTION resil.new_area_partition (parent text, area integer) RETURNS text
LANGUAGE plpgsql SECURITY DEFINER SET search_path = pg_catalog, pg_temp AS $$
DECLARE
    part text := format ('resil_parts.%I', parent || '_' || area);
BEGIN
    IF parent NOT IN ('nodes', 'components', 'customers') THEN
        RAISE EXCEPTION 'resil.new_area_partition: % is not a table partitioned by area', parent;
    END IF;
    IF area IS NULL OR area <= 0 THEN
        RAISE EXCEPTION 'resil.new_area_partition: area id % is not a stored area', area;
    END IF;
    EXECUTE format ('CREATE TABLE %s (LIKE resil.%I INCLUDING DEFAULTS INCLUDING CONSTRAINTS, '
                    'CHECK (area_id = %s))', part, parent, area);
    IF session_user <> current_user THEN
        EXECUTE format ('GRANT INSERT ON %s TO %I', part, session_user);
    END IF;
    RETURN part;
END $$;

-- Attaches the partition new_area_partition made (which builds the parent's
-- indexes over its rows in one pass) and, with with_stats, analyses it. The
-- filling login's INSERT right goes: rows reach the partition through the
-- parent from now on.
CREATE FUNCTION resil.attach_area_partition (parent text, area integer, with_stats boolean)
RETURNS void
LANGUAGE plpgsql SECURITY DEFINER SET search_path = pg_catalog, pg_temp AS $$
DECLARE
    part text := format ('resil_parts.%I', parent || '_' || area);
BEGIN
    IF parent NOT IN ('nodes', 'components', 'customers') THEN
        RAISE EXCEPTION 'resil.attach_area_partition: % is not a table partitioned by area', parent;
    END IF;
    EXECUTE format ('ALTER TABLE resil.%I ATTACH PARTITION %s FOR VALUES IN (%s)',
                    parent, part, area);
    IF session_user <> current_user THEN
        EXECUTE format ('REVOKE INSERT ON %s FROM %I', part, session_user);
    END IF;
    IF with_stats THEN
        EXECUTE format ('ANALYZE %s', part);
    END IF;
END $$;

-- Fresh statistics on the episode tables before a study's summaries are
-- computed (db/db_finalize.c says why).
CREATE FUNCTION resil.analyze_results () RETURNS void
LANGUAGE plpgsql SECURITY DEFINER SET search_path = pg_catalog, pg_temp AS $$
BEGIN
    ANALYZE resil.episodes, resil.flood_episodes;
END $$;

REVOKE ALL ON FUNCTION resil.new_area_partition (text, integer) FROM PUBLIC;
REVOKE ALL ON FUNCTION resil.attach_area_partition (text, integer, boolean) FROM PUBLIC;
REVOKE ALL ON FUNCTION resil.analyze_results () FROM PUBLIC;

-- Grants the rights above to whichever of the two groups exist, on every
-- table, view, sequence and function of the schemas as they are now. Run by
-- the owner; idempotent.
CREATE FUNCTION resil.apply_grants () RETURNS void
LANGUAGE plpgsql SET search_path = pg_catalog, pg_temp AS $$
BEGIN
    IF EXISTS (SELECT 1 FROM pg_roles WHERE rolname = 'resil_writer') THEN
        GRANT USAGE ON SCHEMA resil, resil_parts TO resil_writer;
        GRANT SELECT, INSERT, UPDATE, DELETE ON ALL TABLES IN SCHEMA resil TO resil_writer;
        REVOKE INSERT, UPDATE, DELETE ON resil.schema_migrations FROM resil_writer;
        GRANT SELECT ON ALL TABLES IN SCHEMA resil_parts TO resil_writer;
        GRANT USAGE, SELECT ON ALL SEQUENCES IN SCHEMA resil TO resil_writer;
        GRANT EXECUTE ON ALL FUNCTIONS IN SCHEMA resil TO resil_writer;
        REVOKE EXECUTE ON FUNCTION resil.apply_grants () FROM resil_writer;
    END IF;
    IF EXISTS (SELECT 1 FROM pg_roles WHERE rolname = 'resil_analyst') THEN
        GRANT USAGE ON SCHEMA resil, resil_parts TO resil_analyst;
        GRANT SELECT ON ALL TABLES IN SCHEMA resil TO resil_analyst;
        GRANT SELECT ON ALL TABLES IN SCHEMA resil_parts TO resil_analyst;
    END IF;
END $$;

REVOKE ALL ON FUNCTION resil.apply_grants () FROM PUBLIC;
