-- 005_catalogue.sql - the event catalogue of imported study areas and the
-- survey points of the external comparison (MODEL.md sections 2, 8, 9).
--
-- A study on an imported area ({"generator": "database", "name": ...})
-- takes its events from resil.catalogue_events by name: the weather (an
-- hourly gust series per patch, from `resil import weather`) and the
-- observed trajectory (from curation of outage snapshots, `resil import
-- outages`) of one named event live in one row, and each importer only
-- touches its own half, so importing weather for a curated event keeps its
-- observed series and re-curating keeps its weather. docs/import.md and
-- docs/tables.md describe the columns.

CREATE TABLE resil.catalogue_events (
    area_id         integer NOT NULL REFERENCES resil.areas ON DELETE CASCADE,
    name            text NOT NULL CHECK (name ~ '^[A-Za-z0-9_.-]{1,63}$'),
    -- The weather window: hour 0 of the gust series. Until weather is
    -- imported, the observed window (a curated event's first hour and span).
    start_time      timestamptz NOT NULL,
    n_hours         integer NOT NULL CHECK (n_hours > 0),
    n_patches       integer NOT NULL CHECK (n_patches >= 0),  -- 0: no weather yet
    -- Gusts in m/s, hour-major: gust[h * n_patches + p + 1] is hour h on
    -- patch p (resil.patches.patch_id). NULL until weather is imported.
    gust            real[],
    wind_typed      boolean,            -- MODEL.md section 2; NULL without weather
    weather_source  text CHECK (weather_source IN ('grib2', 'csv', 'synthetic')),
    weather_detail  text,               -- files and field it came from
    weather_at      timestamptz,
    -- Observed hourly customers out from obs_start_time on; NULL when none.
    observed        integer[],
    obs_start_time  timestamptz,
    obs_peak        double precision,   -- stats_observed_metrics of observed
    obs_duration    double precision,
    obs_auc         double precision,
    observed_source text CHECK (observed_source IN ('curated', 'csv', 'synthetic')),
    observed_at     timestamptz,
    PRIMARY KEY (area_id, name),
    CHECK (gust IS NULL OR cardinality (gust) = n_hours * n_patches),
    CHECK ((gust IS NULL) = (weather_source IS NULL)),
    CHECK ((observed IS NULL) = (observed_source IS NULL)),
    CHECK (observed IS NULL OR obs_start_time IS NOT NULL)
);

-- Curated events (schemas/004_outages.sql) land in the catalogue in the
-- transaction that writes them: curation replaces an area's curated rows as
-- a whole, so a deleted row clears the observed half it gave (and removes
-- the entry when it has no weather either), and an inserted or updated row
-- sets it.
CREATE FUNCTION resil.catalogue_from_curated () RETURNS trigger
LANGUAGE plpgsql AS $$
BEGIN
    IF TG_OP IN ('DELETE', 'UPDATE') THEN
        DELETE FROM resil.catalogue_events
         WHERE area_id = OLD.area_id AND name = OLD.name
           AND observed_source = 'curated' AND gust IS NULL;
        UPDATE resil.catalogue_events
           SET observed = NULL, obs_start_time = NULL, obs_peak = NULL,
               obs_duration = NULL, obs_auc = NULL, observed_source = NULL,
               observed_at = NULL
         WHERE area_id = OLD.area_id AND name = OLD.name AND observed_source = 'curated';
    END IF;
    IF TG_OP IN ('INSERT', 'UPDATE') THEN
        INSERT INTO resil.catalogue_events AS c
               (area_id, name, start_time, n_hours, n_patches, observed, obs_start_time,
                obs_peak, obs_duration, obs_auc, observed_source, observed_at)
        VALUES (NEW.area_id, NEW.name, NEW.start_time, NEW.n_hours, 0, NEW.observed,
                NEW.start_time, NEW.obs_peak, NEW.obs_duration, NEW.obs_auc, 'curated', now())
        ON CONFLICT (area_id, name) DO UPDATE
           SET observed = EXCLUDED.observed, obs_start_time = EXCLUDED.obs_start_time,
               obs_peak = EXCLUDED.obs_peak, obs_duration = EXCLUDED.obs_duration,
               obs_auc = EXCLUDED.obs_auc, observed_source = 'curated', observed_at = now();
        RETURN NEW;
    END IF;
    RETURN OLD;
END $$;

CREATE TRIGGER curated_events_to_catalogue
AFTER INSERT OR UPDATE OR DELETE ON resil.curated_events
FOR EACH ROW EXECUTE FUNCTION resil.catalogue_from_curated ();

-- Curated events stored before this migration join the catalogue now.
INSERT INTO resil.catalogue_events
       (area_id, name, start_time, n_hours, n_patches, observed, obs_start_time,
        obs_peak, obs_duration, obs_auc, observed_source, observed_at)
SELECT area_id, name, start_time, n_hours, 0, observed, start_time,
       obs_peak, obs_duration, obs_auc, 'curated', now()
FROM resil.curated_events
ON CONFLICT DO NOTHING;

CREATE VIEW resil.v_catalogue AS
SELECT a.name AS area, c.name AS event, c.start_time, c.n_hours, c.n_patches,
       c.gust IS NOT NULL AS has_weather, c.wind_typed, c.weather_source, c.weather_detail,
       c.observed IS NOT NULL AS has_observed, c.obs_start_time,
       cardinality (c.observed) AS obs_hours, c.obs_peak, c.obs_duration, c.obs_auc,
       c.observed_source
FROM resil.catalogue_events c
JOIN resil.areas a USING (area_id);

-- ---- Survey points (MODEL.md section 8, external comparison) ---------------
-- One row per CSV row of `resil import survey`: its location in the area's
-- SRID, its response, and the feeder of the nearest customer point (NULL
-- when the area has none). An import replaces the area's points.
CREATE TABLE resil.survey_points (
    area_id         integer NOT NULL REFERENCES resil.areas ON DELETE CASCADE,
    point_id        integer NOT NULL CHECK (point_id >= 0),
    response        double precision NOT NULL,
    feeder          integer,
    nearest_cust    integer,            -- resil.customers.cust_id it was joined by
    distance_m      double precision,   -- to that customer point
    source          text NOT NULL,      -- file it came from
    geom            geometry(Point) NOT NULL,
    imported_at     timestamptz NOT NULL DEFAULT now(),
    PRIMARY KEY (area_id, point_id)
);
CREATE INDEX survey_points_geom_gist ON resil.survey_points USING gist (geom);
