# One test program per module: tests/test_<module>.c, built against the
# layer libraries and cmocka. Tests whose name starts with test_db_ or test_e2e_
# need the PostgreSQL/PostGIS that scripts/test.sh starts; they read its
# conninfo from RESIL_TEST_DB and fail (not skip) when it is absent. Tests
# that read real input files find them under RESIL_DATA_DIR (tests/data, see
# its README.md for origins and licences) and fail when it is not set.
pkg_check_modules(CMOCKA REQUIRED IMPORTED_TARGET cmocka)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
file(GLOB RESIL_TEST_SRC CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.c)
foreach(src ${RESIL_TEST_SRC})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE resil_broker_lib resil_worker_lib resil_collector_lib
    resil_study resil_db resil_import resil_synth resil_flood PkgConfig::CMOCKA)
  add_test(NAME ${name} COMMAND ${name})
  set_tests_properties(${name} PROPERTIES
    WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}
    ENVIRONMENT "RESIL_SOURCE_DIR=${PROJECT_SOURCE_DIR};RESIL_BIN_DIR=${CMAKE_BINARY_DIR}/bin;RESIL_DATA_DIR=${PROJECT_SOURCE_DIR}/tests/data"
    TIMEOUT 600)
  if(name MATCHES "^test_(db|e2e)_")
    set_tests_properties(${name} PROPERTIES LABELS "db" RUN_SERIAL TRUE)
  else()
    set_tests_properties(${name} PROPERTIES LABELS "unit")
  endif()
endforeach()
