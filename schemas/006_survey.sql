-- 006_survey.sql - the external survey comparison (MODEL.md section 8):
-- per-feeder simulated vulnerability and its comparison with the survey
-- points of resil.survey_points (schemas/005_catalogue.sql).
--
-- Episodes carry per-feeder customer-hours (EpisodeResult.feeder_ids /
-- feeder_cust_hours, up to a few hundred pairs at city scale). Storing them
-- per episode would make this the largest table of a study, so the
-- collector folds them on arrival into per (event, configuration, feeder)
-- sums, exactly once per episode: resil.feeder_hours_episodes records which
-- episodes were folded in (an episode delivered twice is found there and
-- skipped), and the sums are numeric so that the order in which units
-- arrive cannot change a single bit of them. db_finalize turns the sums
-- into resil.feeder_vulnerability and, when the area has survey points,
-- resil.survey_feeders and resil.survey_comparison. docs/tables.md
-- documents every column.

-- Episodes whose feeder customer-hours are in resil.feeder_hours. An
-- episode with customers out but no feeder values (a worker older than
-- those fields) has no row here and counts in no denominator.
CREATE TABLE resil.feeder_hours_episodes (
    study_id        text NOT NULL,
    event_idx       integer NOT NULL,
    config_idx      integer NOT NULL,
    episode         integer NOT NULL,
    PRIMARY KEY (study_id, event_idx, config_idx, episode),
    FOREIGN KEY (study_id, event_idx, config_idx, episode)
        REFERENCES resil.episodes ON DELETE CASCADE
);

-- Sums over the recorded episodes of each feeder's customer-hours out;
-- feeders never out in any of them have no row (their sums are 0).
CREATE TABLE resil.feeder_hours (
    study_id        text NOT NULL,
    event_idx       integer NOT NULL,
    config_idx      integer NOT NULL,
    feeder          integer NOT NULL,
    sum_cust_hours  numeric NOT NULL CHECK (sum_cust_hours >= 0),
    sum_sq_cust_hours numeric NOT NULL CHECK (sum_sq_cust_hours >= 0),
    PRIMARY KEY (study_id, event_idx, config_idx, feeder),
    FOREIGN KEY (study_id, event_idx) REFERENCES resil.events ON DELETE CASCADE,
    FOREIGN KEY (study_id, config_idx) REFERENCES resil.configs ON DELETE CASCADE
);

-- ---- Summaries (rewritten as a whole by db_finalize) -------------------------

-- Every feeder of the study area per (event, configuration) with recorded
-- episodes: mean customer-hours out per episode and per customer, and for
-- coupled configurations the probability that one of its customers is
-- flooded in an episode.
CREATE TABLE resil.feeder_vulnerability (
    study_id        text NOT NULL,
    event_idx       integer NOT NULL,
    config_idx      integer NOT NULL,
    feeder          integer NOT NULL,
    customers       bigint NOT NULL,             -- resil.feeders.n_customers
    n_episodes      integer NOT NULL CHECK (n_episodes > 0),
    mean_cust_hours double precision NOT NULL,   -- per episode
    sd_cust_hours   double precision,            -- NULL when n_episodes = 1
    outage_hours_per_customer double precision,  -- mean_cust_hours / customers; NULL if 0
    flood_episodes  integer,                     -- coupled episodes; NULL when not coupled
    flood_probability double precision,          -- per customer per episode; NULL when not
    PRIMARY KEY (study_id, event_idx, config_idx, feeder),
    FOREIGN KEY (study_id, event_idx) REFERENCES resil.events ON DELETE CASCADE,
    FOREIGN KEY (study_id, config_idx) REFERENCES resil.configs ON DELETE CASCADE
);

-- The per-feeder table of the comparison: survey points joined to each
-- feeder against its simulated vulnerability over all the study's events
-- (episodes pooled). kind 'outage': outage hours per customer; kind
-- 'flood': flood probability per customer (coupled configurations only).
CREATE TABLE resil.survey_feeders (
    study_id        text NOT NULL,
    config_idx      integer NOT NULL,
    kind            text NOT NULL CHECK (kind IN ('outage', 'flood')),
    feeder          integer NOT NULL,
    n_points        integer NOT NULL CHECK (n_points > 0),
    survey_rate     double precision NOT NULL,   -- mean response of its points
    simulated       double precision NOT NULL,
    PRIMARY KEY (study_id, config_idx, kind, feeder),
    FOREIGN KEY (study_id, config_idx) REFERENCES resil.configs ON DELETE CASCADE
);

CREATE TABLE resil.survey_comparison (
    study_id        text NOT NULL,
    config_idx      integer NOT NULL,
    kind            text NOT NULL CHECK (kind IN ('outage', 'flood')),
    n_points        integer NOT NULL,            -- survey points of the area
    n_joined        integer NOT NULL,            -- of them on a compared feeder
    coverage        double precision,            -- n_joined / n_points
    n_feeders       integer NOT NULL,
    weighted_pearson double precision,           -- weights = n_points; NULL if undefined
    pearson         double precision,
    spearman        double precision,            -- average ranks for ties
    PRIMARY KEY (study_id, config_idx, kind),
    FOREIGN KEY (study_id, config_idx) REFERENCES resil.configs ON DELETE CASCADE
);

CREATE VIEW resil.v_survey_comparison AS
SELECT s.study_id, s.config_idx, c.name AS config, s.kind, s.n_points, s.n_joined, s.coverage,
       s.n_feeders, s.weighted_pearson, s.pearson, s.spearman
FROM resil.survey_comparison s
JOIN resil.configs c USING (study_id, config_idx);
