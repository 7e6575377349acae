# One test program per module: tests/test_<module>.c, built against the
# layer libraries and cmocka. Tests whose name starts with test_db_ or test_e2e_
# need the PostgreSQL/PostGIS that scripts/test.sh starts; they read its
# conninfo from RESIL_TEST_DB and fail (not skip) when it is absent. Tests
# that read real input files find them under RESIL_DATA_DIR (tests/data, see
# its README.md for origins and licences) and fail when it is not set.
#
# Labels (ctest -L), which scripts/test.sh uses to pick what each build runs:
#   unit      needs no database
#   db        needs the database (RESIL_TEST_DB); run one at a time
#   sanitize  run in the ASan+UBSan build: every unit test, and the tiny
#             study end to end (test_e2e_pipeline)
#   threaded  run in the TSan build: the tests that run our threads, the
#             in-process actors of resil run and the collector, and the
#             worker's compute thread (workers/runner.c) beside its socket
#   install   installs the build into a temporary prefix and runs from it
# cmocka 1.1.4: assert_float_equal.
pkg_check_modules(CMOCKA REQUIRED IMPORTED_TARGET cmocka>=1.1.4)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})

set(RESIL_SANITIZE_TESTS test_e2e_pipeline)
set(RESIL_THREADED_TESTS test_e2e_pipeline test_db_collector test_e2e_flood)

file(GLOB RESIL_TEST_SRC CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.c)
foreach(src ${RESIL_TEST_SRC})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE resil_broker_lib resil_worker_lib resil_collector_lib
    resil_study resil_db resil_import resil_synth resil_flood PkgConfig::CMOCKA)
  # test_spec and test_wire fall back to the source tree when run by hand
  # without ctest's environment; the programs themselves never see it.
  target_compile_definitions(${name} PRIVATE RESIL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_test(NAME ${name} COMMAND ${name})
  set_tests_properties(${name} PROPERTIES
    WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}
    ENVIRONMENT "RESIL_SOURCE_DIR=${PROJECT_SOURCE_DIR};RESIL_BIN_DIR=${CMAKE_BINARY_DIR}/bin;RESIL_DATA_DIR=${PROJECT_SOURCE_DIR}/tests/data"
    TIMEOUT 600)
  if(name MATCHES "^test_(db|e2e)_")
    set(labels db)
    set_tests_properties(${name} PROPERTIES RUN_SERIAL TRUE)
  else()
    set(labels unit sanitize)
  endif()
  if(name IN_LIST RESIL_SANITIZE_TESTS)
    list(APPEND labels sanitize)
  endif()
  if(name IN_LIST RESIL_THREADED_TESTS)
    list(APPEND labels threaded)
  endif()
  set_tests_properties(${name} PROPERTIES LABELS "${labels}")
  if("sanitize" IN_LIST labels)
    list(APPEND sanitize_targets ${name})
  endif()
  if("threaded" IN_LIST labels)
    list(APPEND threaded_targets ${name})
  endif()
endforeach()

# What the sanitizer trees build (scripts/test.sh): the programs the tests
# start and the test programs of one label, in one parallel build.
add_custom_target(tests_sanitize)
add_dependencies(tests_sanitize resil resil-broker resil-worker resil-collector ${sanitize_targets})
add_custom_target(tests_threaded)
add_dependencies(tests_threaded resil resil-broker resil-worker resil-collector ${threaded_targets})

# The scenarios of test_e2e_pipeline that run on their own, outside the
# sanitizer trees (which run test_e2e_pipeline): several collectors (three
# times as long as the rest), the attack, the chaos (kills and a
# PostgreSQL crash during one study; it needs $RESIL_TEST_DB_DIR, which
# scripts/test.sh sets) and the broker serving a queue of studies.
foreach(scenario collectors trust chaos queue drain)
  add_test(NAME test_e2e_${scenario} COMMAND test_e2e_pipeline --${scenario})
  set_tests_properties(test_e2e_${scenario} PROPERTIES
    WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}
    ENVIRONMENT "RESIL_SOURCE_DIR=${PROJECT_SOURCE_DIR};RESIL_BIN_DIR=${CMAKE_BINARY_DIR}/bin;RESIL_DATA_DIR=${PROJECT_SOURCE_DIR}/tests/data"
    LABELS db RUN_SERIAL TRUE TIMEOUT 600)
endforeach()
# Many worker exits, in the sanitizer tree too (where a memory error on the
# way out is caught).
add_test(NAME test_e2e_exits COMMAND test_e2e_pipeline --exits)
set_tests_properties(test_e2e_exits PROPERTIES
  WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}
  ENVIRONMENT "RESIL_SOURCE_DIR=${PROJECT_SOURCE_DIR};RESIL_BIN_DIR=${CMAKE_BINARY_DIR}/bin;RESIL_DATA_DIR=${PROJECT_SOURCE_DIR}/tests/data"
  LABELS "db;sanitize" RUN_SERIAL TRUE TIMEOUT 600)

# test_opendss_oracle.sh: the OpenDSS importer against tests/opendss_oracle.py,
# an independent stdlib-only reading of the shared models (issue 9).
add_test(NAME test_opendss_oracle
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_opendss_oracle.sh ${CMAKE_BINARY_DIR} ${PROJECT_SOURCE_DIR})
set_tests_properties(test_opendss_oracle PROPERTIES LABELS "unit" TIMEOUT 300)

# test_deploy.sh: compose/compose.yaml through docker-compose config, the
# build's systemd units through systemd-analyze verify, the Containerfile's
# packages against Debian's (issue 11).
add_test(NAME test_deploy
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_deploy.sh ${CMAKE_BINARY_DIR} ${PROJECT_SOURCE_DIR})
set_tests_properties(test_deploy PROPERTIES LABELS "deploy" TIMEOUT 300)

# test_netns.sh: database, broker, collector and two workers in network
# namespaces of their own, one worker's link down mid-study (issue 11; root).
add_test(NAME test_netns
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_netns.sh ${CMAKE_BINARY_DIR} ${PROJECT_SOURCE_DIR})
set_tests_properties(test_netns PROPERTIES LABELS "db;netns" RUN_SERIAL TRUE TIMEOUT 600)

# test_install.sh: `cmake --install` into a temporary prefix, then the
# installed resil runs the tiny study from an unrelated folder, with the
# source and build trees out of reach, and prints what the build tree's
# resil prints.
add_test(NAME test_install
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_install.sh ${CMAKE_BINARY_DIR} ${PROJECT_SOURCE_DIR})
set_tests_properties(test_install PROPERTIES LABELS "db;install" RUN_SERIAL TRUE TIMEOUT 600)


if(RESIL_FUZZ)
  add_subdirectory(fuzz)
endif()
