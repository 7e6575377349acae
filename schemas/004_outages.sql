-- 004_outages.sql - observed outages from outage-polygon snapshots and the
-- historical events curated from them (MODEL.md section 9).
--
-- outages_import_geojson (common/outages.c) writes every table here in one
-- transaction: it stores the imported snapshots, then recomputes the area's
-- hourly table, per-feeder counts and curated events from all of the area's
-- stored snapshots, replacing their previous rows. docs/curation.md explains
-- the rules and documents every column.

-- One row per snapshot (one GeoJSON file): the union of its outage polygons
-- in the area's SRID. geom is NULL for a snapshot without polygons, which
-- records that nothing was out at that time.
CREATE TABLE resil.outage_snapshots (
    snapshot_id     bigint GENERATED ALWAYS AS IDENTITY PRIMARY KEY,
    area_id         integer NOT NULL REFERENCES resil.areas ON DELETE CASCADE,
    ts              timestamptz NOT NULL,
    hour            timestamptz NOT NULL,   -- ts floored to the UTC hour
    source          text NOT NULL,          -- file it came from
    n_features      integer NOT NULL CHECK (n_features >= 0),
    geom            geometry(MultiPolygon) CHECK (geom IS NULL OR ST_IsValid (geom)),
    imported_at     timestamptz NOT NULL DEFAULT now(),
    UNIQUE (area_id, ts)
);
CREATE INDEX outage_snapshots_geom_gist ON resil.outage_snapshots USING gist (geom);
CREATE INDEX outage_snapshots_hour ON resil.outage_snapshots (area_id, hour);

-- Every hour from the area's first to its last snapshot hour, with how it
-- was read and how curation classified it.
CREATE TABLE resil.outage_hours (
    area_id         integer NOT NULL REFERENCES resil.areas ON DELETE CASCADE,
    hour            timestamptz NOT NULL,
    snapshot_id     bigint REFERENCES resil.outage_snapshots ON DELETE SET NULL,
    state           text NOT NULL CHECK (state IN ('snapshot', 'held', 'missing')),
    customers_out   bigint NOT NULL CHECK (customers_out >= 0),
    out_share       double precision NOT NULL,
    feeders_over    integer NOT NULL,
    artifact        boolean NOT NULL,
    candidate       boolean NOT NULL,
    PRIMARY KEY (area_id, hour)
);

-- Customers out per feeder and hour (rows only where some are out).
CREATE TABLE resil.outage_counts (
    area_id         integer NOT NULL,
    hour            timestamptz NOT NULL,
    feeder          integer NOT NULL,
    customers_out   bigint NOT NULL CHECK (customers_out > 0),
    PRIMARY KEY (area_id, hour, feeder),
    FOREIGN KEY (area_id, hour) REFERENCES resil.outage_hours ON DELETE CASCADE
);

-- Curated observed events, ready to be attached to a study's events.
CREATE TABLE resil.curated_events (
    area_id         integer NOT NULL REFERENCES resil.areas ON DELETE CASCADE,
    event_no        integer NOT NULL CHECK (event_no >= 0),
    name            text NOT NULL,
    start_time      timestamptz NOT NULL,   -- first candidate hour
    n_hours         integer NOT NULL CHECK (n_hours > 0),
    observed        integer[] NOT NULL,     -- hourly customers out, artifacts interpolated
    obs_peak        double precision NOT NULL,
    obs_duration    double precision NOT NULL,
    obs_auc         double precision NOT NULL,
    peak_time       timestamptz NOT NULL,
    n_candidate_hours integer NOT NULL,
    artifact_hours  integer[] NOT NULL,     -- offsets in the event of interpolated hours
    params          jsonb NOT NULL,         -- the curation parameters used
    curated_at      timestamptz NOT NULL DEFAULT now(),
    PRIMARY KEY (area_id, event_no),
    UNIQUE (area_id, name),
    CHECK (cardinality (observed) = n_hours)
);

CREATE VIEW resil.v_curated_events AS
SELECT a.name AS area, e.event_no, e.name, e.start_time,
       e.start_time + (e.n_hours - 1) * interval '1 hour' AS last_hour,
       e.n_hours, e.obs_peak, e.obs_duration, e.obs_auc, e.peak_time,
       e.n_candidate_hours, cardinality (e.artifact_hours) AS n_artifact_hours,
       e.observed, e.params
FROM resil.curated_events e
JOIN resil.areas a USING (area_id);
