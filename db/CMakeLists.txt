# db/: every SQL statement of the project (PostgreSQL/PostGIS through libpq); internal/ is private to it.
resil_layer(resil_db ${CMAKE_CURRENT_SOURCE_DIR}
  PRIVATE_DIRS ${CMAKE_CURRENT_SOURCE_DIR}/internal
  DEPS resil_import resil_synth resil_model resil_proto PkgConfig::LIBPQ PkgConfig::JANSSON)
