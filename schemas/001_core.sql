-- 001_core.sql - the resil schema: study areas as PostGIS geometries, studies
-- with their configurations and events, every stored episode, and the
-- summaries the collector computes from them (MODEL.md section 8).
--
-- Applied once by db_migrate inside a transaction; docs/tables.md documents
-- every table and column for analysts.

CREATE EXTENSION IF NOT EXISTS postgis;
CREATE SCHEMA IF NOT EXISTS resil;

-- ---- Study areas ---------------------------------------------------------
-- Geometry columns have no SRID in their type because one database holds
-- areas in different projected CRSs; every geometry carries its area's SRID
-- (ST_SRID(geom) = areas.srid, written so by db_store_study).
--
-- nodes, components and customers hold hundreds of thousands of rows per
-- area and carry no foreign key to resil.areas: a per-row referential check
-- doubles the time of storing a city area. db_store_study writes them in the
-- same transaction as their areas row, which is what the key would ensure;
-- deleting an area means deleting its rows from these tables too.

CREATE TABLE resil.areas (
    area_id         serial PRIMARY KEY,
    name            text NOT NULL UNIQUE,
    srid            integer NOT NULL,
    n_nodes         integer NOT NULL,
    n_components    integer NOT NULL,
    n_feeders       integer NOT NULL,
    n_customer_points integer NOT NULL,
    n_customers     bigint NOT NULL,
    n_patches       integer NOT NULL,
    n_depots        integer NOT NULL,
    stored_at       timestamptz NOT NULL DEFAULT now()
);

CREATE TABLE resil.feeders (
    area_id         integer NOT NULL REFERENCES resil.areas ON DELETE CASCADE,
    feeder_id       integer NOT NULL,
    root_node       integer NOT NULL,
    n_components    integer NOT NULL,
    n_customer_points integer NOT NULL,
    n_customers     bigint NOT NULL,
    PRIMARY KEY (area_id, feeder_id)
);

CREATE TABLE resil.nodes (
    area_id         integer NOT NULL,   -- resil.areas; see the note above
    node_id         integer NOT NULL,
    feeder          integer,
    geom            geometry(Point) NOT NULL,
    PRIMARY KEY (area_id, node_id)
);

CREATE TABLE resil.components (
    area_id         integer NOT NULL,   -- resil.areas; see the note above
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
);

CREATE TABLE resil.customers (
    area_id         integer NOT NULL,   -- resil.areas; see the note above
    cust_id         integer NOT NULL,
    node_id         integer NOT NULL,
    feeder          integer,
    customers       integer NOT NULL CHECK (customers >= 0),
    geom            geometry(Point) NOT NULL,
    PRIMARY KEY (area_id, cust_id)
);

CREATE TABLE resil.patches (
    area_id         integer NOT NULL REFERENCES resil.areas ON DELETE CASCADE,
    patch_id        integer NOT NULL,
    geom            geometry(Polygon) NOT NULL,
    PRIMARY KEY (area_id, patch_id)
);

CREATE TABLE resil.depots (
    area_id         integer NOT NULL REFERENCES resil.areas ON DELETE CASCADE,
    depot_id        integer NOT NULL,
    geom            geometry(Point) NOT NULL,
    PRIMARY KEY (area_id, depot_id)
);

CREATE INDEX nodes_geom_gist ON resil.nodes USING gist (geom);
CREATE INDEX components_geom_gist ON resil.components USING gist (geom);
CREATE INDEX customers_geom_gist ON resil.customers USING gist (geom);
CREATE INDEX patches_geom_gist ON resil.patches USING gist (geom);
CREATE INDEX depots_geom_gist ON resil.depots USING gist (geom);
CREATE INDEX components_feeder ON resil.components (area_id, feeder);
CREATE INDEX customers_feeder ON resil.customers (area_id, feeder);

-- ---- Studies ---------------------------------------------------------------

CREATE TABLE resil.studies (
    study_id        text PRIMARY KEY,
    name            text NOT NULL,
    seed            numeric(20, 0) NOT NULL,   -- uint64 does not fit bigint
    episodes        integer NOT NULL CHECK (episodes > 0),
    unit_episodes   integer NOT NULL CHECK (unit_episodes > 0),
    area_id         integer NOT NULL REFERENCES resil.areas,
    spec            jsonb NOT NULL,
    created_at      timestamptz NOT NULL DEFAULT now()
);

CREATE TABLE resil.configs (
    study_id        text NOT NULL REFERENCES resil.studies ON DELETE CASCADE,
    config_idx      integer NOT NULL,
    name            text NOT NULL,
    params          jsonb NOT NULL,
    PRIMARY KEY (study_id, config_idx)
);

CREATE TABLE resil.events (
    study_id        text NOT NULL REFERENCES resil.studies ON DELETE CASCADE,
    event_idx       integer NOT NULL,
    name            text NOT NULL,
    start_time      timestamptz NOT NULL,
    n_hours         integer NOT NULL,
    n_patches       integer NOT NULL,
    wind_typed      boolean NOT NULL,
    observed        integer[],
    obs_peak        double precision,
    obs_duration    double precision,
    obs_auc         double precision,
    PRIMARY KEY (study_id, event_idx)
);

CREATE TABLE resil.event_gusts (
    study_id        text NOT NULL,
    event_idx       integer NOT NULL,
    patch_id        integer NOT NULL,
    gust            real[] NOT NULL,
    PRIMARY KEY (study_id, event_idx, patch_id),
    FOREIGN KEY (study_id, event_idx) REFERENCES resil.events ON DELETE CASCADE
);

-- ---- Episodes: stored exactly once per key --------------------------------

CREATE TABLE resil.episodes (
    study_id        text NOT NULL,
    event_idx       integer NOT NULL,
    config_idx      integer NOT NULL,
    episode         integer NOT NULL CHECK (episode >= 0),
    peak            double precision NOT NULL,
    duration        double precision NOT NULL,
    auc             double precision NOT NULL,
    n_failed        integer NOT NULL,
    trajectory      integer[] NOT NULL,
    worker          text,
    stored_at       timestamptz NOT NULL DEFAULT now(),
    PRIMARY KEY (study_id, event_idx, config_idx, episode),
    FOREIGN KEY (study_id, event_idx) REFERENCES resil.events ON DELETE CASCADE,
    FOREIGN KEY (study_id, config_idx) REFERENCES resil.configs ON DELETE CASCADE
);

-- ---- Summaries (rewritten as a whole by db_finalize) -----------------------

CREATE TABLE resil.summaries (
    study_id        text NOT NULL,
    event_idx       integer NOT NULL,
    config_idx      integer NOT NULL,
    metric          text NOT NULL CHECK (metric IN ('peak', 'duration', 'auc')),
    n               integer NOT NULL,
    mean            double precision NOT NULL,
    sd              double precision,
    p05             double precision NOT NULL,
    p50             double precision NOT NULL,
    p95             double precision NOT NULL,
    observed        double precision,
    ratio           double precision,
    strict_hit      boolean,
    pragmatic_hit   boolean,
    PRIMARY KEY (study_id, event_idx, config_idx, metric),
    FOREIGN KEY (study_id, event_idx) REFERENCES resil.events ON DELETE CASCADE,
    FOREIGN KEY (study_id, config_idx) REFERENCES resil.configs ON DELETE CASCADE
);

CREATE TABLE resil.hit_counts (
    study_id        text NOT NULL,
    config_idx      integer NOT NULL,
    metric          text NOT NULL CHECK (metric IN ('peak', 'duration', 'auc')),
    n_events        integer NOT NULL,
    strict_hits     integer NOT NULL,
    pragmatic_hits  integer NOT NULL,
    PRIMARY KEY (study_id, config_idx, metric),
    FOREIGN KEY (study_id, config_idx) REFERENCES resil.configs ON DELETE CASCADE
);

CREATE TABLE resil.ladders (
    study_id        text NOT NULL,
    event_idx       integer NOT NULL,
    config_idx      integer NOT NULL,
    n               integer NOT NULL,
    metric          text NOT NULL CHECK (metric IN ('peak', 'duration', 'auc')),
    mean            double precision NOT NULL,
    sd              double precision,
    p05             double precision NOT NULL,
    p50             double precision NOT NULL,
    p95             double precision NOT NULL,
    PRIMARY KEY (study_id, event_idx, config_idx, n, metric),
    FOREIGN KEY (study_id, event_idx) REFERENCES resil.events ON DELETE CASCADE,
    FOREIGN KEY (study_id, config_idx) REFERENCES resil.configs ON DELETE CASCADE
);

CREATE TABLE resil.stabilisation (
    study_id        text NOT NULL,
    event_idx       integer NOT NULL,
    config_idx      integer NOT NULL,
    tolerance       double precision NOT NULL,
    stable_from_n   integer,
    PRIMARY KEY (study_id, event_idx, config_idx),
    FOREIGN KEY (study_id, event_idx) REFERENCES resil.events ON DELETE CASCADE,
    FOREIGN KEY (study_id, config_idx) REFERENCES resil.configs ON DELETE CASCADE
);

CREATE TABLE resil.sensitivity (
    study_id        text NOT NULL REFERENCES resil.studies ON DELETE CASCADE,
    family          integer NOT NULL,
    fragility_factor double precision NOT NULL,
    config_idx      integer NOT NULL,
    metric          text NOT NULL CHECK (metric IN ('peak', 'duration', 'auc')),
    mean_ratio      double precision,
    n_events        integer NOT NULL,
    PRIMARY KEY (study_id, family, fragility_factor, metric)
);

CREATE TABLE resil.sensitivity_monotone (
    study_id        text NOT NULL REFERENCES resil.studies ON DELETE CASCADE,
    family          integer NOT NULL,
    metric          text NOT NULL CHECK (metric IN ('peak', 'duration', 'auc')),
    monotone        boolean,
    direction       text CHECK (direction IN ('increasing', 'decreasing', 'constant', 'none')),
    PRIMARY KEY (study_id, family, metric)
);

-- ---- Views with readable names for analysts ------------------------------

CREATE VIEW resil.v_episodes AS
SELECT e.study_id, e.event_idx, ev.name AS event, e.config_idx, c.name AS config,
       e.episode, e.peak, e.duration, e.auc, e.n_failed, e.trajectory, e.worker, e.stored_at
FROM resil.episodes e
JOIN resil.events ev USING (study_id, event_idx)
JOIN resil.configs c USING (study_id, config_idx);

CREATE VIEW resil.v_summaries AS
SELECT s.study_id, s.event_idx, ev.name AS event, s.config_idx, c.name AS config,
       s.metric, s.n, s.mean, s.sd, s.p05, s.p50, s.p95, s.observed, s.ratio,
       s.strict_hit, s.pragmatic_hit
FROM resil.summaries s
JOIN resil.events ev USING (study_id, event_idx)
JOIN resil.configs c USING (study_id, config_idx);

CREATE VIEW resil.v_hit_counts AS
SELECT h.study_id, h.config_idx, c.name AS config, h.metric, h.n_events,
       h.strict_hits, h.pragmatic_hits
FROM resil.hit_counts h
JOIN resil.configs c USING (study_id, config_idx);

CREATE VIEW resil.v_ladders AS
SELECT l.study_id, l.event_idx, ev.name AS event, l.config_idx, c.name AS config,
       l.n, l.metric, l.mean, l.sd, l.p05, l.p50, l.p95
FROM resil.ladders l
JOIN resil.events ev USING (study_id, event_idx)
JOIN resil.configs c USING (study_id, config_idx);

CREATE VIEW resil.v_stabilisation AS
SELECT s.study_id, s.event_idx, ev.name AS event, s.config_idx, c.name AS config,
       s.tolerance, s.stable_from_n
FROM resil.stabilisation s
JOIN resil.events ev USING (study_id, event_idx)
JOIN resil.configs c USING (study_id, config_idx);

CREATE VIEW resil.v_sensitivity AS
SELECT s.study_id, s.family, f.name AS family_config, s.fragility_factor,
       s.config_idx, c.name AS config, s.metric, s.mean_ratio, s.n_events,
       m.monotone, m.direction
FROM resil.sensitivity s
JOIN resil.configs c ON c.study_id = s.study_id AND c.config_idx = s.config_idx
JOIN resil.configs f ON f.study_id = s.study_id AND f.config_idx = s.family
LEFT JOIN resil.sensitivity_monotone m
       ON m.study_id = s.study_id AND m.family = s.family AND m.metric = s.metric;
