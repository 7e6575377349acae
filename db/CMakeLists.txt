# db/: every SQL statement of the project (PostgreSQL/PostGIS through libpq); internal/ is private to it.
resil_layer(resil_db ${CMAKE_CURRENT_SOURCE_DIR}
  PRIVATE_DIRS ${CMAKE_CURRENT_SOURCE_DIR}/internal
  DEPS resil_import resil_synth resil_model resil_proto PkgConfig::LIBPQ PkgConfig::JANSSON)

# The migrations are compiled in (db_schemas.h): db_schemas.c is generated
# from schemas/*.sql, again whenever one of them changes or a new one
# appears (CONFIGURE_DEPENDS re-runs the glob on every build).
file(GLOB RESIL_SCHEMA_FILES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/schemas/*.sql)
set(RESIL_SCHEMAS_C ${CMAKE_CURRENT_BINARY_DIR}/db_schemas.c)
add_custom_command(
  OUTPUT ${RESIL_SCHEMAS_C}
  COMMAND ${CMAKE_COMMAND} -DSCHEMA_DIR=${PROJECT_SOURCE_DIR}/schemas -DOUT=${RESIL_SCHEMAS_C}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_schemas.cmake
  DEPENDS ${RESIL_SCHEMA_FILES} ${CMAKE_CURRENT_SOURCE_DIR}/embed_schemas.cmake
  COMMENT "Embedding schemas/*.sql"
  VERBATIM)
target_sources(resil_db PRIVATE ${RESIL_SCHEMAS_C})
