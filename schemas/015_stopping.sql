-- 015_stopping.sql - adaptive stopping (issue 13, spec field "stopping",
-- broker/stopper.c): per (event, configuration) of a study that stops
-- adaptively, the episodes it used and why it stopped, recomputed by
-- finalize from the stored episodes with the broker's own rule.
CREATE TABLE resil.stopping (
    study_id        text NOT NULL,
    event_idx       integer NOT NULL,
    config_idx      integer NOT NULL,
    n               integer NOT NULL,             -- episodes the cell used
    reason          text NOT NULL CHECK (reason IN ('precision', 'max', 'incomplete')),
    rel_half_width  double precision,             -- the largest over the stopping metrics, at n
    target          double precision NOT NULL,    -- the spec's rel_half_width
    PRIMARY KEY (study_id, event_idx, config_idx),
    FOREIGN KEY (study_id, config_idx) REFERENCES resil.configs ON DELETE CASCADE
);

CREATE VIEW resil.v_stopping AS
SELECT s.study_id, s.event_idx, ev.name AS event, s.config_idx, c.name AS config, s.n,
       s.reason, s.rel_half_width, s.target
FROM resil.stopping s
JOIN resil.events ev USING (study_id, event_idx)
JOIN resil.configs c USING (study_id, config_idx);
