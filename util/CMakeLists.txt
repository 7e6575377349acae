# util/: errors, logs, text buffer, RNG, time, files, maps, grids - depends on nothing of the project.
resil_layer(resil_util ${CMAKE_CURRENT_SOURCE_DIR} DEPS ${MATH_LIB})
