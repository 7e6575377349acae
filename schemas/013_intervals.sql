-- 013_intervals.sql - the uncertainty of a study's summaries (issue 13,
-- model/intervals.h, docs/statistics.md): 95 % intervals beside every
-- point estimate of resil.summaries, the bootstrap share of resamples in
-- which each hit decision holds, and paired differences of every
-- configuration against the study's baseline over common episodes.

ALTER TABLE resil.summaries
    ADD COLUMN mean_lo         double precision,   -- Student t interval of the mean
    ADD COLUMN mean_hi         double precision,
    ADD COLUMN p05_lo          double precision,   -- order-statistic interval of p05; NULL: none at 95 %
    ADD COLUMN p05_hi          double precision,
    ADD COLUMN p95_lo          double precision,
    ADD COLUMN p95_hi          double precision,
    ADD COLUMN ratio_lo        double precision,   -- mean_lo / observed, mean_hi / observed
    ADD COLUMN ratio_hi        double precision,
    ADD COLUMN strict_share    double precision,   -- share of bootstrap resamples with a strict hit
    ADD COLUMN pragmatic_share double precision,   -- ... with a pragmatic hit (NULL: no ratio)
    ADD COLUMN bootstrap_n     integer;            -- resamples behind the shares

-- One row per (event, configuration other than the baseline, metric): the
-- mean of x_i - baseline_i over the episodes i both have (common random
-- numbers), its t interval, and the Welch interval of the same two samples
-- taken as independent, for comparison.
CREATE TABLE resil.paired_differences (
    study_id        text NOT NULL,
    event_idx       integer NOT NULL,
    config_idx      integer NOT NULL,
    baseline_idx    integer NOT NULL,
    metric          text NOT NULL CHECK (metric IN ('peak', 'duration', 'auc')),
    n               integer NOT NULL,
    mean_diff       double precision NOT NULL,
    sd_diff         double precision,
    ci_lo           double precision,
    ci_hi           double precision,
    unpaired_ci_lo  double precision,
    unpaired_ci_hi  double precision,
    excludes_zero   boolean,          -- the paired interval lies on one side of 0
    PRIMARY KEY (study_id, event_idx, config_idx, metric),
    FOREIGN KEY (study_id, config_idx) REFERENCES resil.configs ON DELETE CASCADE
);

CREATE OR REPLACE VIEW resil.v_summaries AS
SELECT s.study_id, s.event_idx, ev.name AS event, s.config_idx, c.name AS config,
       s.metric, s.n, s.mean, s.sd, s.p05, s.p50, s.p95, s.observed, s.ratio,
       s.strict_hit, s.pragmatic_hit,
       s.mean_lo, s.mean_hi, s.p05_lo, s.p05_hi, s.p95_lo, s.p95_hi, s.ratio_lo, s.ratio_hi,
       s.strict_share, s.pragmatic_share, s.bootstrap_n
FROM resil.summaries s
JOIN resil.events ev USING (study_id, event_idx)
JOIN resil.configs c USING (study_id, config_idx);

CREATE VIEW resil.v_paired_differences AS
SELECT d.study_id, d.event_idx, ev.name AS event, d.config_idx, c.name AS config,
       d.baseline_idx, b.name AS baseline, d.metric, d.n, d.mean_diff, d.sd_diff, d.ci_lo,
       d.ci_hi, d.unpaired_ci_lo, d.unpaired_ci_hi, d.excludes_zero
FROM resil.paired_differences d
JOIN resil.events ev USING (study_id, event_idx)
JOIN resil.configs c ON c.study_id = d.study_id AND c.config_idx = d.config_idx
JOIN resil.configs b ON b.study_id = d.study_id AND b.config_idx = d.baseline_idx;
