-- 007_flood_pooled.sql - flood deciles and overall rates of a coupled
-- configuration with the episodes of all its events pooled (MODEL.md 8,
-- "Flood deciles"; docs/synthetic.md, "Sewer network").
--
-- resil.flood_deciles ranks the episodes of one event. Within a strong
-- event that ranking is nearly flat: pump failures are independent, so one
-- pump losing power barely moves the event's power AUC. Ranking all of a
-- configuration's episodes over every event together shows where floods
-- sit in the study's outage distribution as a whole (the paper's tail
-- concentration), because weak and strong events then share one scale.
-- Analysts need both, so both are kept; these tables are written beside
-- the per-event ones by db_flood_finalize and replaced as a whole on each
-- finalize. docs/tables.md documents every column.

-- Episodes of a coupled configuration over all its events, ranked by power
-- AUC with ties by (event_idx, episode), cut by the rule of PostgreSQL
-- ntile(10): with n = 10 q + r, deciles 1..r hold q + 1 episodes and the
-- others q; fewer than 10 episodes leave the upper deciles absent.
CREATE TABLE resil.flood_deciles_pooled (
    study_id        text NOT NULL,
    config_idx      integer NOT NULL,
    decile          integer NOT NULL CHECK (decile BETWEEN 1 AND 10),
    n               integer NOT NULL CHECK (n > 0),
    p_any_cust      double precision NOT NULL,   -- share with cust_peak > 0
    p_any_area      double precision NOT NULL,   -- share with area_peak_m2 > 0
    mean_cust_auc   double precision NOT NULL,
    mean_cust_peak  double precision NOT NULL,
    PRIMARY KEY (study_id, config_idx, decile),
    FOREIGN KEY (study_id, config_idx) REFERENCES resil.configs ON DELETE CASCADE
);

-- resil.flood_overall of the pooled episodes: the same columns and
-- definitions without event_idx ("flood-positive" = at least one flooded
-- customer; percentile_cont definition; NULL without positives).
CREATE TABLE resil.flood_overall_pooled (
    study_id        text NOT NULL,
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
    PRIMARY KEY (study_id, config_idx),
    FOREIGN KEY (study_id, config_idx) REFERENCES resil.configs ON DELETE CASCADE
);

CREATE VIEW resil.v_flood_deciles_pooled AS
SELECT d.study_id, d.config_idx, c.name AS config, d.decile, d.n, d.p_any_cust,
       d.p_any_area, d.mean_cust_auc, d.mean_cust_peak
FROM resil.flood_deciles_pooled d
JOIN resil.configs c USING (study_id, config_idx);

CREATE VIEW resil.v_flood_overall_pooled AS
SELECT o.study_id, o.config_idx, c.name AS config, o.n, o.n_any_cust, o.share_any_cust,
       o.n_any_area, o.share_any_area, o.mean_cust_auc, o.pos_mean_cust_peak,
       o.pos_median_cust_peak, o.pos_p95_cust_peak
FROM resil.flood_overall_pooled o
JOIN resil.configs c USING (study_id, config_idx);
