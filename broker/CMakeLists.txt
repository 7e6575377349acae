# broker/: plans a study and leases its units to workers.
resil_layer(resil_broker_lib ${CMAKE_CURRENT_SOURCE_DIR} DEPS resil_study resil_db resil_wire Threads::Threads)
add_executable(resil-broker main.c)
target_link_libraries(resil-broker PRIVATE resil_broker_lib)
install(TARGETS resil-broker DESTINATION bin)
