-- area_rows.sql - a fingerprint of every stored area row: per table its row
-- count and the md5 of its rows in key order, geometries as EWKB (so equal
-- fingerprints mean equal values and bit-identical geometries). Run it on
-- two databases that stored the same area (bench_area_store --keep, once
-- with each version of the code) and compare the outputs:
--
--   psql "$CONNINFO dbname=A" -tAf bench/area_rows.sql > a.txt
--   psql "$CONNINFO dbname=B" -tAf bench/area_rows.sql | cmp - a.txt
SELECT 'areas', md5(string_agg(concat_ws('|', name, srid, n_nodes, n_components, n_feeders, n_customer_points, n_customers, n_patches, n_depots, n_sewer_nodes, n_conduits, n_pumps), E'\n' ORDER BY area_id)) FROM resil.areas;
SELECT 'nodes', count(*), md5(string_agg(concat_ws('|', area_id, node_id, feeder, encode(ST_AsEWKB(geom),'hex')), E'\n' ORDER BY area_id, node_id)) FROM resil.nodes;
SELECT 'components', count(*), md5(string_agg(concat_ws('|', area_id, edge_id, kind, feeder, overhead, veg::float8, length_m, patch, from_node, to_node, encode(ST_AsEWKB(geom),'hex')), E'\n' ORDER BY area_id, edge_id)) FROM resil.components;
SELECT 'customers', count(*), md5(string_agg(concat_ws('|', area_id, cust_id, node_id, feeder, customers, encode(ST_AsEWKB(geom),'hex')), E'\n' ORDER BY area_id, cust_id)) FROM resil.customers;
SELECT 'patches', count(*), md5(string_agg(concat_ws('|', area_id, patch_id, encode(ST_AsEWKB(geom),'hex')), E'\n' ORDER BY area_id, patch_id)) FROM resil.patches;
SELECT 'depots', count(*), md5(string_agg(concat_ws('|', area_id, depot_id, encode(ST_AsEWKB(geom),'hex')), E'\n' ORDER BY area_id, depot_id)) FROM resil.depots;
SELECT 'feeders', count(*), md5(string_agg(concat_ws('|', area_id, feeder_id, root_node, n_components, n_customer_points, n_customers), E'\n' ORDER BY area_id, feeder_id)) FROM resil.feeders;
SELECT 'sewer_nodes', count(*), md5(string_agg(concat_ws('|', area_id, sewer_node_id, kind, encode(ST_AsEWKB(geom),'hex')), E'\n' ORDER BY area_id, sewer_node_id)) FROM resil.sewer_nodes;
SELECT 'conduits', count(*), md5(string_agg(concat_ws('|', area_id, conduit_id, from_node, to_node, length_m, encode(ST_AsEWKB(geom),'hex')), E'\n' ORDER BY area_id, conduit_id)) FROM resil.conduits;
SELECT 'pumps', count(*), md5(string_agg(concat_ws('|', area_id, pump_id, sewer_node_id, power_node, feeder, encode(ST_AsEWKB(geom),'hex')), E'\n' ORDER BY area_id, pump_id)) FROM resil.pumps;
