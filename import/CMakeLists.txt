# import/: real inputs (OpenDSS, SWMM, weather, curation) parsed and built into areas and events; no storage.
resil_layer(resil_import ${CMAKE_CURRENT_SOURCE_DIR}
  PRIVATE_DIRS ${CMAKE_CURRENT_SOURCE_DIR}/opendss
  DEPS resil_model resil_eccodes PkgConfig::PROJ PkgConfig::JANSSON)
