-- 003_flood.sql - results of coupled power-flooding runs (MODEL.md 7 and the
-- flood parts of 8): per-episode flood metrics, the peak flood footprint of
-- every flood-positive episode, the power-AUC decile table, the overall
-- flood rates, and the per-customer flood-frequency layer; plus views and a
-- function that QGIS and analysts open directly.
--
-- Per-episode rows are written by db_store_units in the transaction that
-- stores the episodes (exactly once, like them); the summary tables are
-- replaced as a whole by db_finalize. docs/tables.md documents every column,
-- docs/queries.md shows how to query and map them.

-- ---- Per episode ------------------------------------------------------------

-- One row per episode of a coupled configuration (flood = true), whether or
-- not anything flooded; power-only configurations have none. A table beside
-- resil.episodes rather than columns on it, so that power-only studies keep
-- their rows narrow and "coupled" is simply "has a row here".
CREATE TABLE resil.flood_episodes (
    study_id        text NOT NULL,
    event_idx       integer NOT NULL,
    config_idx      integer NOT NULL,
    episode         integer NOT NULL,
    cust_peak       double precision NOT NULL CHECK (cust_peak >= 0),
    persistence_h   double precision NOT NULL CHECK (persistence_h >= 0),
    cust_auc        double precision NOT NULL CHECK (cust_auc >= 0),
    area_peak_m2    double precision NOT NULL CHECK (area_peak_m2 >= 0),
    area_auc_m2h    double precision NOT NULL CHECK (area_auc_m2h >= 0),
    peak_hour       integer,            -- NULL when nothing flooded
    flooded_customers integer[] NOT NULL, -- cust_id flooded at any hour, ascending
    PRIMARY KEY (study_id, event_idx, config_idx, episode),
    FOREIGN KEY (study_id, event_idx, config_idx, episode)
        REFERENCES resil.episodes ON DELETE CASCADE
);

-- The peak flood polygon (the hour of the largest flooded area) of every
-- episode with a non-empty flood polygon. The worker's WKB is read in the
-- study area's SRID; a polygon that is not valid (a worker bug, or GEOS
-- precision on a near-degenerate union) is repaired on the way in with
-- ST_MakeValid, its polygons extracted and made a MultiPolygon, and
-- `repaired` records that it happened. The CHECK makes an invalid geometry
-- in this table impossible whatever writes it.
CREATE TABLE resil.flood_footprints (
    fid             bigint GENERATED ALWAYS AS IDENTITY UNIQUE, -- integer key for QGIS
    study_id        text NOT NULL,
    event_idx       integer NOT NULL,
    config_idx      integer NOT NULL,
    episode         integer NOT NULL,
    peak_hour       integer NOT NULL,
    area_m2         double precision NOT NULL,   -- ST_Area (geom) as stored
    repaired        boolean NOT NULL,
    geom            geometry(MultiPolygon) NOT NULL CHECK (ST_IsValid (geom)),
    PRIMARY KEY (study_id, event_idx, config_idx, episode),
    FOREIGN KEY (study_id, event_idx, config_idx, episode)
        REFERENCES resil.flood_episodes ON DELETE CASCADE
);
CREATE INDEX flood_footprints_geom_gist ON resil.flood_footprints USING gist (geom);

-- ---- Summaries (rewritten as a whole by db_finalize) -------------------------

-- Episodes of a coupled (event, configuration) ranked by power AUC (ties by
-- episode index) and cut into ten equal-count deciles with the rule of
-- PostgreSQL ntile(10): with n = 10 q + r, deciles 1..r hold q + 1 episodes
-- and the others q; fewer than 10 episodes leave the upper deciles absent.
CREATE TABLE resil.flood_deciles (
    study_id        text NOT NULL,
    event_idx       integer NOT NULL,
    config_idx      integer NOT NULL,
    decile          integer NOT NULL CHECK (decile BETWEEN 1 AND 10),
    n               integer NOT NULL CHECK (n > 0),
    power_auc_min   double precision NOT NULL,
    power_auc_max   double precision NOT NULL,
    p_any_cust      double precision NOT NULL,   -- share with cust_peak > 0
    p_any_area      double precision NOT NULL,   -- share with area_peak_m2 > 0
    mean_cust_auc   double precision NOT NULL,
    mean_cust_peak  double precision NOT NULL,
    PRIMARY KEY (study_id, event_idx, config_idx, decile),
    FOREIGN KEY (study_id, event_idx) REFERENCES resil.events ON DELETE CASCADE,
    FOREIGN KEY (study_id, config_idx) REFERENCES resil.configs ON DELETE CASCADE
);

-- Overall flood rates of a coupled group. "Flood-positive" for the pos_*
-- statistics means at least one flooded customer (the paper's 19 of 1000);
-- percentiles use the percentile_cont definition; NULL without positives.
CREATE TABLE resil.flood_overall (
    study_id        text NOT NULL,
    event_idx       integer NOT NULL,
    config_idx      integer NOT NULL,
    n               integer NOT NULL CHECK (n > 0),
    n_any_cust      integer NOT NULL,
    share_any_cust  double precision NOT NULL,
    n_any_area      integer NOT NULL,
    share_any_area  double precision NOT NULL,
    mean_cust_auc   double precision NOT NULL,   -- over all n episodes
    pos_mean_cust_peak   double precision,
    pos_median_cust_peak double precision,
    pos_p95_cust_peak    double precision,
    PRIMARY KEY (study_id, event_idx, config_idx),
    FOREIGN KEY (study_id, event_idx) REFERENCES resil.events ON DELETE CASCADE,
    FOREIGN KEY (study_id, config_idx) REFERENCES resil.configs ON DELETE CASCADE
);

-- Flood-frequency layer: for every customer point flooded in at least one
-- episode of a coupled group, the share of the group's episodes in which
-- it was flooded, at the customer's location (mappable as is).
CREATE TABLE resil.flood_frequency (
    fid             bigint GENERATED ALWAYS AS IDENTITY UNIQUE, -- integer key for QGIS
    study_id        text NOT NULL,
    event_idx       integer NOT NULL,
    config_idx      integer NOT NULL,
    cust_id         integer NOT NULL,
    customers       integer NOT NULL,           -- customer count at the point
    n_flooded       integer NOT NULL CHECK (n_flooded > 0),
    n_episodes      integer NOT NULL CHECK (n_episodes >= n_flooded),
    share           double precision NOT NULL,  -- n_flooded / n_episodes
    geom            geometry(Point) NOT NULL,
    PRIMARY KEY (study_id, event_idx, config_idx, cust_id),
    FOREIGN KEY (study_id, event_idx) REFERENCES resil.events ON DELETE CASCADE,
    FOREIGN KEY (study_id, config_idx) REFERENCES resil.configs ON DELETE CASCADE
);
CREATE INDEX flood_frequency_geom_gist ON resil.flood_frequency USING gist (geom);

-- ---- Views for analysts and QGIS (integer key fid + one geometry column) ----

CREATE VIEW resil.v_flood_episodes AS
SELECT f.study_id, f.event_idx, ev.name AS event, f.config_idx, c.name AS config,
       f.episode, e.auc AS power_auc, e.peak AS power_peak, f.cust_peak, f.persistence_h,
       f.cust_auc, f.area_peak_m2, f.area_auc_m2h, f.peak_hour, f.flooded_customers
FROM resil.flood_episodes f
JOIN resil.episodes e USING (study_id, event_idx, config_idx, episode)
JOIN resil.events ev USING (study_id, event_idx)
JOIN resil.configs c USING (study_id, config_idx);

CREATE VIEW resil.v_flood_footprints AS
SELECT p.fid, p.study_id, p.event_idx, ev.name AS event, p.config_idx, c.name AS config,
       p.episode, p.peak_hour, p.area_m2, f.cust_peak, f.cust_auc, p.repaired, p.geom
FROM resil.flood_footprints p
JOIN resil.flood_episodes f USING (study_id, event_idx, config_idx, episode)
JOIN resil.events ev USING (study_id, event_idx)
JOIN resil.configs c USING (study_id, config_idx);

CREATE VIEW resil.v_customers_flooded_5pct AS
SELECT q.fid, q.study_id, q.event_idx, ev.name AS event, q.config_idx, c.name AS config,
       q.cust_id, q.customers, q.n_flooded, q.n_episodes, q.share, q.geom
FROM resil.flood_frequency q
JOIN resil.events ev USING (study_id, event_idx)
JOIN resil.configs c USING (study_id, config_idx)
WHERE q.share >= 0.05;

CREATE VIEW resil.v_flood_deciles AS
SELECT d.study_id, d.event_idx, ev.name AS event, d.config_idx, c.name AS config,
       d.decile, d.n, d.power_auc_min, d.power_auc_max, d.p_any_cust, d.p_any_area,
       d.mean_cust_auc, d.mean_cust_peak
FROM resil.flood_deciles d
JOIN resil.events ev USING (study_id, event_idx)
JOIN resil.configs c USING (study_id, config_idx);

CREATE VIEW resil.v_flood_overall AS
SELECT o.study_id, o.event_idx, ev.name AS event, o.config_idx, c.name AS config,
       o.n, o.n_any_cust, o.share_any_cust, o.n_any_area, o.share_any_area, o.mean_cust_auc,
       o.pos_mean_cust_peak, o.pos_median_cust_peak, o.pos_p95_cust_peak
FROM resil.flood_overall o
JOIN resil.events ev USING (study_id, event_idx)
JOIN resil.configs c USING (study_id, config_idx);

-- Footprints intersecting a polygon (or any geometry), optionally of one
-- study. A geometry without SRID (0) is taken to be in the footprint's
-- study SRID; one in another SRID is transformed to it. The query runs once
-- per distinct study SRID with a constant geometry, so the GiST index on
-- flood_footprints.geom serves it.
CREATE FUNCTION resil.footprints_intersecting (g geometry, p_study text DEFAULT NULL)
RETURNS SETOF resil.v_flood_footprints
LANGUAGE plpgsql STABLE AS $$
DECLARE
    s integer;
    q geometry;
BEGIN
    FOR s IN SELECT DISTINCT a.srid FROM resil.studies st JOIN resil.areas a USING (area_id)
             WHERE p_study IS NULL OR st.study_id = p_study ORDER BY 1
    LOOP
        q := CASE WHEN ST_SRID (g) = 0 THEN ST_SetSRID (g, s)
                  WHEN ST_SRID (g) = s THEN g
                  ELSE ST_Transform (g, s) END;
        RETURN QUERY
            SELECT v.* FROM resil.v_flood_footprints v
            JOIN resil.studies st USING (study_id)
            JOIN resil.areas a USING (area_id)
            WHERE a.srid = s AND (p_study IS NULL OR v.study_id = p_study)
              AND ST_Intersects (v.geom, q)
            ORDER BY v.study_id, v.event_idx, v.config_idx, v.episode;
    END LOOP;
END
$$;
