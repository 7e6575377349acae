-- 008_feeder_sums.sql - per-feeder customer-hour sums folded per batch.
--
-- The collector now learns which episodes a batch really inserted from the
-- episode insert itself (RETURNING) and adds only their per-feeder values
-- to resil.feeder_hours, summed as fixed-point integers of 2^-20
-- customer-hours (db/db_compare.c). The marker table that recorded folded
-- episodes one row each is replaced by a flag on the episode: whether it
-- carried per-feeder values (every episode of a current worker does; one
-- with customers out and no values counts in no per-feeder mean).

ALTER TABLE resil.episodes
    ADD COLUMN has_feeder_hours boolean NOT NULL DEFAULT false;

UPDATE resil.episodes e SET has_feeder_hours = true
FROM resil.feeder_hours_episodes m
WHERE m.study_id = e.study_id AND m.event_idx = e.event_idx
  AND m.config_idx = e.config_idx AND m.episode = e.episode;

DROP TABLE resil.feeder_hours_episodes;

-- Each database session (a collector's connection) adds into rows of its
-- own, keyed by its backend pid, so that collectors storing the same
-- (event, configuration) at once never wait for each other's row locks;
-- readers sum the shards of a key. Existing sums become shard 0.
ALTER TABLE resil.feeder_hours ADD COLUMN shard integer NOT NULL DEFAULT 0;
ALTER TABLE resil.feeder_hours DROP CONSTRAINT feeder_hours_pkey;
ALTER TABLE resil.feeder_hours
    ADD PRIMARY KEY (study_id, event_idx, config_idx, feeder, shard);
