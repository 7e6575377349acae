# workers/: run power and coupled flood episodes for the units they are leased.
resil_layer(resil_worker_lib ${CMAKE_CURRENT_SOURCE_DIR} DEPS resil_flood resil_wire resil_model Threads::Threads)
add_executable(resil-worker main.c)
target_link_libraries(resil-worker PRIVATE resil_worker_lib)
install(TARGETS resil-worker DESTINATION bin)
