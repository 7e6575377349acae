-- 014_episode_params.sql - parameter uncertainty (two-level Monte Carlo): the
-- values each episode drew for its configuration's uncertain fields
-- (docs/study-spec.md "Parameter uncertainty", docs/tables.md).
--
-- One row per (episode, uncertain field). A configuration whose fields are
-- all plain numbers has no rows here (its resil.configs.params has no
-- "distributions" key); one with distributions has a row for each of them in
-- every stored episode: db_store_units refuses a batch whose episodes carry
-- other fields than their configuration's distributions. The rows are
-- written in the transaction that stores their episodes, ON CONFLICT DO
-- NOTHING like them, so each is stored exactly once; a worker draws the same
-- value for the same episode every time, so a reissued unit's copy is equal.
--
-- The foreign key to resil.episodes deletes the rows with their episode (and
-- with its study, event or configuration, through 010's triggers). It costs
-- one index probe per row, only for studies with distributions.

CREATE TABLE resil.episode_params (
    study_id        text NOT NULL,
    event_idx       integer NOT NULL,
    config_idx      integer NOT NULL,
    episode         integer NOT NULL,
    field           text NOT NULL,      -- path as in the spec: fragility_factor, flood.delay_h
    value           double precision NOT NULL
                    CHECK (value >= 0 AND value < 'Infinity'), -- every such field is >= 0
    PRIMARY KEY (study_id, event_idx, config_idx, episode, field),
    FOREIGN KEY (study_id, event_idx, config_idx, episode)
        REFERENCES resil.episodes ON DELETE CASCADE
);

-- The drawn values beside the episode's metrics, with the event's and the
-- configuration's names: one row per (episode, uncertain field). For a
-- scatter of a metric against a parameter, or the metric's distribution in
-- bins of a parameter's value.
CREATE VIEW resil.v_episode_params AS
SELECT p.study_id, e.name AS event, c.name AS config, p.event_idx, p.config_idx, p.episode,
       p.field, p.value, x.peak, x.duration, x.auc, x.n_failed
FROM resil.episode_params p
JOIN resil.episodes x USING (study_id, event_idx, config_idx, episode)
JOIN resil.events e USING (study_id, event_idx)
JOIN resil.configs c USING (study_id, config_idx);

-- Grants: resil.apply_grants () (011_roles.sql), which db_migrate runs after
-- every migration, gives resil_writer SELECT, INSERT, UPDATE, DELETE and
-- resil_analyst SELECT on every table and view of the schema, these two
-- included; nothing here needs more.
