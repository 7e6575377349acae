-- 010_episode_checks.sql - resil.episodes checks that its event and its
-- configuration exist once per stored batch instead of once per row.
--
-- Why: its two foreign keys ran two referential-integrity queries for every
-- inserted episode, about a fifth of the database backend's time while a
-- collector stores a city study (perf, docs/benchmarks.md). db_store_units
-- now refuses a batch holding an episode whose (study, event) is not in
-- resil.events or whose (study, configuration) is not in resil.configs, with
-- one anti-join per batch before its insert; and deleting events or
-- configurations, or the study that owns them, still deletes their episodes
-- (and through those the flood rows), by the statement triggers below. The
-- rows already stored satisfied the foreign keys, so nothing is checked now.

ALTER TABLE resil.episodes DROP CONSTRAINT IF EXISTS episodes_study_id_event_idx_fkey;
ALTER TABLE resil.episodes DROP CONSTRAINT IF EXISTS episodes_study_id_config_idx_fkey;

CREATE FUNCTION resil.delete_episodes_of_events () RETURNS trigger
LANGUAGE plpgsql AS $$
BEGIN
    DELETE FROM resil.episodes e USING gone g
     WHERE e.study_id = g.study_id AND e.event_idx = g.event_idx;
    RETURN NULL;
END $$;

CREATE FUNCTION resil.delete_episodes_of_configs () RETURNS trigger
LANGUAGE plpgsql AS $$
BEGIN
    DELETE FROM resil.episodes e USING gone g
     WHERE e.study_id = g.study_id AND e.config_idx = g.config_idx;
    RETURN NULL;
END $$;

CREATE TRIGGER events_delete_episodes AFTER DELETE ON resil.events
    REFERENCING OLD TABLE AS gone FOR EACH STATEMENT
    EXECUTE FUNCTION resil.delete_episodes_of_events ();
CREATE TRIGGER configs_delete_episodes AFTER DELETE ON resil.configs
    REFERENCING OLD TABLE AS gone FOR EACH STATEMENT
    EXECUTE FUNCTION resil.delete_episodes_of_configs ();
