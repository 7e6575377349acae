# tests/fuzz/: libFuzzer harnesses (clang), one program per reader of
# outside input, built when RESIL_FUZZ is ON (the whole tree is then
# instrumented for coverage, with ASan and UBSan). scripts/fuzz.sh builds
# them in build-fuzz/ and runs each for a bounded time on its corpus in
# tests/fuzz/corpus/<name>/ (README.md there).
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
set(RESIL_FUZZ_TARGETS fuzz_spec fuzz_wire fuzz_opendss fuzz_swmm fuzz_geojson fuzz_csv)
foreach(name ${RESIL_FUZZ_TARGETS})
  add_executable(${name} ${CMAKE_CURRENT_SOURCE_DIR}/${name}.c)
  target_link_libraries(${name} PRIVATE resil_study resil_db resil_wire resil_import
    resil_synth resil_flood)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
endforeach()
add_custom_target(fuzz_all DEPENDS ${RESIL_FUZZ_TARGETS})
# Writes the seed corpus of fuzz_wire (its comment says how).
add_executable(fuzz_wire_seeds ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_wire_seeds.c)
target_link_libraries(fuzz_wire_seeds PRIVATE resil_study resil_db resil_wire resil_import
  resil_synth resil_flood)
add_dependencies(fuzz_all fuzz_wire_seeds)
