# collector/: stores every episode and finalizes the summaries.
resil_layer(resil_collector_lib ${CMAKE_CURRENT_SOURCE_DIR} DEPS resil_db resil_wire Threads::Threads)
add_executable(resil-collector main.c)
target_link_libraries(resil-collector PRIVATE resil_collector_lib)
install(TARGETS resil-collector DESTINATION bin)
