# cli/: resil, the front end (run, report, import, synth).
file(GLOB RESIL_CLI_SRC CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.c)
add_executable(resil ${RESIL_CLI_SRC})
target_link_libraries(resil PRIVATE resil_broker_lib resil_worker_lib resil_collector_lib
  resil_study resil_db resil_import resil_synth)
install(TARGETS resil DESTINATION bin)
