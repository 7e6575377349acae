cmake_minimum_required(VERSION 3.18)
project(resil VERSION 0.1.0 LANGUAGES C)

set(CMAKE_C_STANDARD 11)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()

option(RESIL_ASAN "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(RESIL_WERROR "Treat warnings as errors" OFF)

add_compile_options(-Wall -Wextra -Wshadow -Wstrict-prototypes -Wno-unused-parameter)
add_compile_definitions(_POSIX_C_SOURCE=200809L _DEFAULT_SOURCE
  GEOS_USE_ONLY_R_API
  RESIL_VERSION="${PROJECT_VERSION}"
  RESIL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
if(RESIL_WERROR)
  add_compile_options(-Werror)
endif()
if(RESIL_ASAN)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(PkgConfig REQUIRED)
pkg_check_modules(ZMQ REQUIRED IMPORTED_TARGET libzmq)
pkg_check_modules(CZMQ REQUIRED IMPORTED_TARGET libczmq)
pkg_check_modules(PROTOBUFC REQUIRED IMPORTED_TARGET libprotobuf-c)
pkg_check_modules(JANSSON REQUIRED IMPORTED_TARGET jansson)
pkg_check_modules(GEOS REQUIRED IMPORTED_TARGET geos)
pkg_check_modules(LIBPQ REQUIRED IMPORTED_TARGET libpq)
pkg_check_modules(CRYPTO REQUIRED IMPORTED_TARGET libcrypto)
# Debian's eccodes.pc points its include dir at a path that does not exist
# (/usr/lib/include), which an imported target refuses; find it directly.
find_path(ECCODES_INCLUDE_DIR eccodes.h REQUIRED)
find_library(ECCODES_LIBRARY eccodes REQUIRED)
pkg_check_modules(PROJ REQUIRED IMPORTED_TARGET proj)
find_program(PROTOC_C protoc-c REQUIRED)
find_library(MATH_LIB m)

# ---- proto/: the wire ---------------------------------------------------
set(PROTO_OUT ${CMAKE_BINARY_DIR}/proto)
file(MAKE_DIRECTORY ${PROTO_OUT})
add_custom_command(
  OUTPUT ${PROTO_OUT}/resil.pb-c.c ${PROTO_OUT}/resil.pb-c.h
  COMMAND ${PROTOC_C} --c_out=${PROTO_OUT} -I${PROJECT_SOURCE_DIR}/proto
          ${PROJECT_SOURCE_DIR}/proto/resil.proto
  DEPENDS ${PROJECT_SOURCE_DIR}/proto/resil.proto
  COMMENT "protoc-c resil.proto")
add_library(resil_proto STATIC ${PROTO_OUT}/resil.pb-c.c)
target_include_directories(resil_proto PUBLIC ${PROTO_OUT})
target_link_libraries(resil_proto PUBLIC PkgConfig::PROTOBUFC)
set_target_properties(resil_proto PROPERTIES POSITION_INDEPENDENT_CODE ON)

# ---- common/: code the programs share, and the three programs' actors ---
# Every program's main loop is an actor in a library so that resil run and
# the tests can start it in-process; main.c files only parse arguments.
file(GLOB RESIL_CORE_SRC CONFIGURE_DEPENDS
  ${PROJECT_SOURCE_DIR}/common/*.c
  ${PROJECT_SOURCE_DIR}/broker/*.c
  ${PROJECT_SOURCE_DIR}/workers/*.c
  ${PROJECT_SOURCE_DIR}/collector/*.c)
list(FILTER RESIL_CORE_SRC EXCLUDE REGEX ".*/main\\.c$")
add_library(resil_core STATIC ${RESIL_CORE_SRC})
target_include_directories(resil_core PUBLIC ${ECCODES_INCLUDE_DIR}
  ${PROJECT_SOURCE_DIR}/common ${PROJECT_SOURCE_DIR}/broker
  ${PROJECT_SOURCE_DIR}/workers ${PROJECT_SOURCE_DIR}/collector)
target_link_libraries(resil_core PUBLIC resil_proto PkgConfig::CZMQ PkgConfig::ZMQ
  PkgConfig::JANSSON PkgConfig::GEOS PkgConfig::LIBPQ PkgConfig::CRYPTO ${ECCODES_LIBRARY} PkgConfig::PROJ ${MATH_LIB} pthread)

# ---- the programs -------------------------------------------------------
foreach(prog broker:resil-broker workers:resil-worker collector:resil-collector)
  string(REPLACE ":" ";" parts ${prog})
  list(GET parts 0 dir)
  list(GET parts 1 exe)
  add_executable(${exe} ${dir}/main.c)
  target_link_libraries(${exe} PRIVATE resil_core)
  install(TARGETS ${exe} DESTINATION bin)
endforeach()
# resil, the one-machine front end, is every file under cli/.
file(GLOB RESIL_CLI_SRC CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/cli/*.c)
add_executable(resil ${RESIL_CLI_SRC})
target_link_libraries(resil PRIVATE resil_core)
install(TARGETS resil DESTINATION bin)

# ---- benchmarks ---------------------------------------------------------
file(GLOB RESIL_BENCH_SRC CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/bench/bench_*.c)
foreach(src ${RESIL_BENCH_SRC})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE resil_core)
endforeach()

# ---- tests --------------------------------------------------------------
enable_testing()
add_subdirectory(tests)
