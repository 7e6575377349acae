-- 009_area_partitions.sql - resil.nodes, resil.components and resil.customers
-- become tables partitioned by area_id, one partition per stored area in the
-- schema resil_parts (resil_parts.nodes_<area_id>, ...).
--
-- Why: storing a city area (~0.8 M rows in these three tables) spent most of
-- its time updating their GiST and btree indexes row by row, and an index
-- shared by every area cannot be dropped and rebuilt for one of them.
-- db_store_study now loads a new area into fresh partition tables with no
-- index, then attaches them, which builds each index over the loaded rows in
-- one pass (db/db_area_store.c, docs/benchmarks.md). Queries are unchanged:
-- they name the parent tables, and a condition on area_id reads only that
-- area's partition. Deleting an area's rows is dropping its partitions.
--
-- Rows stored before this migration move into one partition,
-- resil_parts.<table>_before_009, holding the areas they belong to; its
-- indexes are the old tables' own, attached as they are.

CREATE SCHEMA IF NOT EXISTS resil_parts;

ALTER TABLE resil.nodes SET SCHEMA resil_parts;
ALTER TABLE resil_parts.nodes RENAME TO nodes_before_009;
ALTER TABLE resil.components SET SCHEMA resil_parts;
ALTER TABLE resil_parts.components RENAME TO components_before_009;
ALTER TABLE resil.customers SET SCHEMA resil_parts;
ALTER TABLE resil_parts.customers RENAME TO customers_before_009;

CREATE TABLE resil.nodes (
    area_id         integer NOT NULL,   -- resil.areas; see 001_core.sql
    node_id         integer NOT NULL,
    feeder          integer,
    geom            geometry(Point) NOT NULL,
    PRIMARY KEY (area_id, node_id)
) PARTITION BY LIST (area_id);

CREATE TABLE resil.components (
    area_id         integer NOT NULL,   -- resil.areas; see 001_core.sql
    edge_id         integer NOT NULL,
    kind            text NOT NULL CHECK (kind IN ('primary', 'lateral', 'secondary', 'service')),
    feeder          integer NOT NULL,
    overhead        boolean NOT NULL,
    veg             real NOT NULL CHECK (veg >= 0 AND veg <= 1),
    length_m        double precision NOT NULL CHECK (length_m >= 0),
    patch           integer NOT NULL,
    from_node       integer NOT NULL,
    to_node         integer NOT NULL,
    geom            geometry(LineString) NOT NULL,
    PRIMARY KEY (area_id, edge_id)
) PARTITION BY LIST (area_id);

CREATE TABLE resil.customers (
    area_id         integer NOT NULL,   -- resil.areas; see 001_core.sql
    cust_id         integer NOT NULL,
    node_id         integer NOT NULL,
    feeder          integer,
    customers       integer NOT NULL CHECK (customers >= 0),
    geom            geometry(Point) NOT NULL,
    PRIMARY KEY (area_id, cust_id)
) PARTITION BY LIST (area_id);

CREATE INDEX nodes_geom_gist ON resil.nodes USING gist (geom);
CREATE INDEX components_geom_gist ON resil.components USING gist (geom);
CREATE INDEX customers_geom_gist ON resil.customers USING gist (geom);
CREATE INDEX components_feeder ON resil.components (area_id, feeder);
CREATE INDEX customers_feeder ON resil.customers (area_id, feeder);

-- The old rows: attached for the areas they hold, or dropped when empty.
DO $$
DECLARE
    t text;
    ids text;
BEGIN
    FOREACH t IN ARRAY ARRAY['nodes', 'components', 'customers'] LOOP
        EXECUTE format ('SELECT string_agg (DISTINCT area_id::text, '','') FROM resil_parts.%I',
                        t || '_before_009') INTO ids;
        IF ids IS NULL THEN
            EXECUTE format ('DROP TABLE resil_parts.%I', t || '_before_009');
        ELSE
            EXECUTE format ('ALTER TABLE resil.%I ATTACH PARTITION resil_parts.%I '
                            'FOR VALUES IN (%s)', t, t || '_before_009', ids);
        END IF;
    END LOOP;
END
$$;
