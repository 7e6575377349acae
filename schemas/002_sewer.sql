-- 002_sewer.sql - the sewer layer of a study area (MODEL.md sections 1 and
-- 7): manholes, wet wells and outfalls as points, conduits as linestrings
-- along their polylines, and lift-station pumps with the power-graph bus
-- that feeds each. Written by db_store_study in the transaction that stores
-- the rest of the area; every geometry carries its area's SRID, like the
-- tables of 001_core.sql, and these tables carry no foreign key to
-- resil.areas for the same reason (bulk COPY speed). docs/tables.md
-- ("Sewer layer") documents the columns.

ALTER TABLE resil.areas
    ADD COLUMN n_sewer_nodes integer NOT NULL DEFAULT 0,
    ADD COLUMN n_conduits    integer NOT NULL DEFAULT 0,
    ADD COLUMN n_pumps       integer NOT NULL DEFAULT 0;

CREATE TABLE resil.sewer_nodes (
    area_id         integer NOT NULL,   -- resil.areas
    sewer_node_id   integer NOT NULL,
    -- wet_well: a pump sits here; outfall: no conduit leaves it; else junction.
    kind            text NOT NULL CHECK (kind IN ('junction', 'wet_well', 'outfall')),
    geom            geometry(Point) NOT NULL,
    PRIMARY KEY (area_id, sewer_node_id)
);

CREATE TABLE resil.conduits (
    area_id         integer NOT NULL,   -- resil.areas
    conduit_id      integer NOT NULL,
    from_node       integer NOT NULL,   -- upstream sewer_node_id
    to_node         integer NOT NULL,   -- downstream sewer_node_id
    length_m        double precision NOT NULL CHECK (length_m > 0),
    geom            geometry(LineString) NOT NULL,
    PRIMARY KEY (area_id, conduit_id)
);

CREATE TABLE resil.pumps (
    area_id         integer NOT NULL,   -- resil.areas
    pump_id         integer NOT NULL,
    sewer_node_id   integer NOT NULL,   -- its wet well
    power_node      integer NOT NULL,   -- resil.nodes.node_id of the bus feeding it
    feeder          integer,            -- that bus's feeder
    geom            geometry(Point) NOT NULL,  -- at the wet well
    PRIMARY KEY (area_id, pump_id)
);

CREATE INDEX sewer_nodes_geom_gist ON resil.sewer_nodes USING gist (geom);
CREATE INDEX conduits_geom_gist ON resil.conduits USING gist (geom);
CREATE INDEX pumps_geom_gist ON resil.pumps USING gist (geom);
