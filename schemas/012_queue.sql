-- 012_queue.sql - the queue of studies a long-running broker serves
-- (resil submit / cancel / studies, resil-broker without a study file;
-- docs/broker.md "Serving a queue").
--
-- One row per submitted study, keyed by its study id (the hash of its
-- canonical spec, so submitting the same study twice is one row). The
-- broker takes the next row by priority (higher first), then submission
-- order; a row left 'running' by a broker that stopped is taken again first
-- by the next one, which resumes it from the stored episodes. Only one
-- broker serves a database's queue at a time (an advisory lock).

CREATE TABLE resil.queue (
    study_id        text PRIMARY KEY,
    name            text NOT NULL,
    spec            jsonb NOT NULL,     -- the canonical spec (spec_canonical_json)
    priority        integer NOT NULL DEFAULT 0,
    seq             bigserial NOT NULL, -- submission order
    state           text NOT NULL DEFAULT 'queued'
                    CHECK (state IN ('queued', 'running', 'done', 'failed', 'cancelled')),
    submitted_at    timestamptz NOT NULL DEFAULT now(),
    submitted_by    text NOT NULL DEFAULT session_user,
    started_at      timestamptz,        -- when a broker last took it
    finished_at     timestamptz,
    broker          text,               -- host:pid of the broker that last took it
    episodes_total  bigint,             -- the study's episodes, once planned
    episodes_done   bigint,             -- stored, as that broker last counted
    updated_at      timestamptz,        -- when it last counted
    reason          text                -- why it failed, or who cancelled it
);

CREATE INDEX queue_waiting ON resil.queue (priority DESC, seq)
    WHERE state IN ('queued', 'running');

CREATE VIEW resil.v_queue AS
SELECT study_id, name, state, priority, submitted_at, submitted_by, started_at, finished_at,
       broker, episodes_total, episodes_done,
       CASE WHEN episodes_total > 0 THEN round (100.0 * episodes_done / episodes_total, 1) END
           AS percent_done,
       reason
FROM resil.queue
ORDER BY state NOT IN ('queued', 'running'), priority DESC, seq;
