cmake_minimum_required(VERSION 3.18)
project(resil VERSION 0.1.0 LANGUAGES C)

set(CMAKE_C_STANDARD 11)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()

option(RESIL_ASAN "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(RESIL_TSAN "Build with ThreadSanitizer" OFF)
option(RESIL_WERROR "Treat warnings as errors" OFF)
option(RESIL_FUZZ "Build the libFuzzer harnesses (tests/fuzz; clang only)" OFF)

add_compile_options(-Wall -Wextra -Wshadow -Wstrict-prototypes -Wmissing-prototypes
  -Wformat=2 -Wcast-qual -Wvla -Wno-unused-parameter)
# No path of the source tree is compiled into a program: an installed
# program finds what it needs beside itself (RESIL_DATADIR below).
add_compile_definitions(_POSIX_C_SOURCE=200809L _DEFAULT_SOURCE
  GEOS_USE_ONLY_R_API
  RESIL_VERSION="${PROJECT_VERSION}")
if(RESIL_WERROR)
  add_compile_options(-Werror)
endif()
if(RESIL_ASAN AND RESIL_TSAN)
  message(FATAL_ERROR "RESIL_ASAN and RESIL_TSAN cannot be combined")
endif()
if(RESIL_ASAN)
  # Undefined behaviour is an error, not a message: without
  # -fno-sanitize-recover UBSan prints and carries on, and the test passes.
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined
    -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()
if(RESIL_FUZZ)
  if(NOT CMAKE_C_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "RESIL_FUZZ needs clang (CC=clang): libFuzzer is part of it")
  endif()
  if(RESIL_TSAN OR RESIL_ASAN)
    message(FATAL_ERROR "RESIL_FUZZ brings its own sanitizers; leave RESIL_ASAN/RESIL_TSAN off")
  endif()
  # Warnings are checked in the GCC build (scripts/test.sh); clang's
  # -Wcast-qual also flags protobuf-c's generated initialisers.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined
    -fno-sanitize-recover=undefined -fno-omit-frame-pointer -Wno-cast-qual)
  add_link_options(-fsanitize=address,undefined)
endif()
if(RESIL_TSAN)
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer)
  add_link_options(-fsanitize=thread)
endif()

# The layout of an installation, which the build tree copies: programs in
# bin/, the local-cluster script and the bundled studies in share/resil/.
# A program finds share/resil from its own path (cli/conninfo.c), so the
# one rule works in the build tree and in any installation prefix.
set(RESIL_BINDIR bin)
set(RESIL_DATADIR share/resil)
set(RESIL_DOCDIR share/doc/resil)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/${RESIL_BINDIR})

# ---- dependencies, with the oldest versions the code is written for -----
# Each floor is the newest thing the code needs from that library, or the
# oldest release that has every call we make, where nothing stricter
# applies. cmocka (1.1.4, assert_float_equal) is checked in tests/.
find_package(PkgConfig REQUIRED)
# libzmq 4.3: the 4.x ROUTER/DEALER behaviour CZMQ 4.2 is built on, and
# the 4.3 fixes to it.
pkg_check_modules(ZMQ REQUIRED IMPORTED_TARGET libzmq>=4.3)
# CZMQ 4.2: zactor, zpoller, zsock_send/recv pictures and the zsock_set_*
# options we use (router_mandatory, hwm, sndtimeo).
pkg_check_modules(CZMQ REQUIRED IMPORTED_TARGET libczmq>=4.2)
# protobuf-c 1.4: the runtime the protoc-c of the same release generates for.
pkg_check_modules(PROTOBUFC REQUIRED IMPORTED_TARGET libprotobuf-c>=1.4)
# jansson 2.13: nothing newer than JSON_REAL_PRECISION (2.7) is used, but
# releases before 2.13 are untested.
pkg_check_modules(JANSSON REQUIRED IMPORTED_TARGET jansson>=2.13)
# GEOS 3.11: GEOSGeom_createRectangle_r (3.8: GEOSGeom_createPointFromXY_r,
# GEOSCoordSeq_getXY_r).
pkg_check_modules(GEOS REQUIRED IMPORTED_TARGET geos>=3.11)
# libpq 13: nothing newer than PQconninfoParse (8.4) is used, but older
# releases are untested (the server is PostgreSQL 15 + PostGIS 3).
pkg_check_modules(LIBPQ REQUIRED IMPORTED_TARGET libpq>=13)
# libmicrohttpd 0.9.71: enum MHD_Result as the handler's return type.
pkg_check_modules(MHD REQUIRED IMPORTED_TARGET libmicrohttpd>=0.9.71)
# OpenSSL 1.1: EVP_MD_CTX_new / EVP_MD_CTX_free.
pkg_check_modules(CRYPTO REQUIRED IMPORTED_TARGET libcrypto>=1.1)
# PROJ 8.0: proj_context_errno_string.
pkg_check_modules(PROJ REQUIRED IMPORTED_TARGET proj>=8.0)
# eccodes 2.20: codes_grib_nearest_find, codes_get_double_elements and the
# codes_* handle API. Debian's eccodes.pc points its include dir at a path
# that does not exist (/usr/lib/include), which an imported target refuses;
# find it directly and check the version pkg-config reports.
pkg_check_modules(ECCODES_PC QUIET eccodes>=2.20)
if(NOT ECCODES_PC_FOUND)
  message(FATAL_ERROR "eccodes >= 2.20 is required (libeccodes-dev)")
endif()
find_path(ECCODES_INCLUDE_DIR eccodes.h REQUIRED)
find_library(ECCODES_LIBRARY eccodes REQUIRED)
add_library(resil_eccodes INTERFACE)
target_include_directories(resil_eccodes INTERFACE ${ECCODES_INCLUDE_DIR})
target_link_libraries(resil_eccodes INTERFACE ${ECCODES_LIBRARY})
find_program(PROTOC_C protoc-c REQUIRED)
find_library(MATH_LIB m REQUIRED)
find_package(Threads REQUIRED)

# resil_layer(NAME DIR [PRIVATE_DIRS d...] DEPS t...): one folder, one static
# library. The folder's own headers are its public face; headers in the
# PRIVATE_DIRS are visible to its sources only. DEPS are what the layer may
# use, so CMake's target graph is the layering: util <- model <- flood,
# synth, import, wire <- db <- study <- broker, workers, collector <- cli.
function(resil_layer name dir)
  cmake_parse_arguments(L "" "" "PRIVATE_DIRS;DEPS" ${ARGN})
  file(GLOB srcs CONFIGURE_DEPENDS ${dir}/*.c)
  foreach(p ${L_PRIVATE_DIRS})
    file(GLOB psrcs CONFIGURE_DEPENDS ${p}/*.c)
    list(APPEND srcs ${psrcs})
  endforeach()
  list(FILTER srcs EXCLUDE REGEX ".*/main\\.c$")
  add_library(${name} STATIC ${srcs})
  target_include_directories(${name} PUBLIC ${dir})
  if(L_PRIVATE_DIRS)
    target_include_directories(${name} PRIVATE ${L_PRIVATE_DIRS})
  endif()
  target_link_libraries(${name} PUBLIC ${L_DEPS})
endfunction()

# ---- proto/: the wire's schema ------------------------------------------
set(PROTO_OUT ${CMAKE_BINARY_DIR}/proto)
file(MAKE_DIRECTORY ${PROTO_OUT})
add_custom_command(
  OUTPUT ${PROTO_OUT}/resil.pb-c.c ${PROTO_OUT}/resil.pb-c.h
  COMMAND ${PROTOC_C} --c_out=${PROTO_OUT} -I${PROJECT_SOURCE_DIR}/proto
          ${PROJECT_SOURCE_DIR}/proto/resil.proto
  DEPENDS ${PROJECT_SOURCE_DIR}/proto/resil.proto
  COMMENT "protoc-c resil.proto")
add_library(resil_proto STATIC ${PROTO_OUT}/resil.pb-c.c)
# SYSTEM: protoc-c's generated header casts away const in its init macros.
target_include_directories(resil_proto SYSTEM PUBLIC ${PROTO_OUT})
target_link_libraries(resil_proto PUBLIC PkgConfig::PROTOBUFC)
set_target_properties(resil_proto PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_compile_options(resil_proto PRIVATE -Wno-cast-qual)

# ---- the layers, bottom up ----------------------------------------------
add_subdirectory(util)
add_subdirectory(model)
add_subdirectory(flood)
add_subdirectory(synth)
add_subdirectory(import)
add_subdirectory(wire)
add_subdirectory(db)
add_subdirectory(study)
# The three programs: each a library holding its actor (so that resil run
# and the tests start it in-process) and a main.c that parses arguments.
add_subdirectory(broker)
add_subdirectory(workers)
add_subdirectory(collector)
add_subdirectory(cli)
# Where resil looks for share/resil, relative to the folder it runs from.
file(RELATIVE_PATH RESIL_DATA_FROM_BIN /${RESIL_BINDIR} /${RESIL_DATADIR})
target_compile_definitions(resil PRIVATE RESIL_DATA_FROM_BIN="${RESIL_DATA_FROM_BIN}")

# ---- share/resil: in the build tree now, in the prefix at install --------
# Copied at configure time (configure_file re-runs configuration when a
# source changes, CONFIGURE_DEPENDS when a study is added), so build/ is a
# working installation as soon as it is built.
file(GLOB RESIL_STUDIES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/studies/*.json)
configure_file(scripts/localdb.sh ${CMAKE_BINARY_DIR}/${RESIL_DATADIR}/localdb.sh COPYONLY)
foreach(f ${RESIL_STUDIES})
  get_filename_component(n ${f} NAME)
  configure_file(${f} ${CMAKE_BINARY_DIR}/${RESIL_DATADIR}/studies/${n} COPYONLY)
endforeach()
install(PROGRAMS scripts/localdb.sh DESTINATION ${RESIL_DATADIR})
install(FILES ${RESIL_STUDIES} DESTINATION ${RESIL_DATADIR}/studies)
install(FILES README.md DESTINATION ${RESIL_DOCDIR})
install(DIRECTORY docs/ DESTINATION ${RESIL_DOCDIR})

# ---- systemd units (compose/systemd/*.in) --------------------------------
# Twice: for the installation prefix (installed into lib/systemd/system),
# and in the build tree naming the build's own programs, so that
# tests/test_deploy.sh can check them with systemd-analyze verify.
file(GLOB RESIL_UNITS CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/compose/systemd/*.in)
foreach(f ${RESIL_UNITS})
  get_filename_component(n ${f} NAME)
  string(REGEX REPLACE "\\.in$" "" n ${n})
  set(UNIT_BINDIR ${CMAKE_BINARY_DIR}/${RESIL_BINDIR})
  set(UNIT_DOCDIR ${PROJECT_SOURCE_DIR}/docs)
  configure_file(${f} ${CMAKE_BINARY_DIR}/${RESIL_DATADIR}/systemd/${n} @ONLY)
  set(UNIT_BINDIR ${CMAKE_INSTALL_PREFIX}/${RESIL_BINDIR})
  set(UNIT_DOCDIR ${CMAKE_INSTALL_PREFIX}/${RESIL_DOCDIR})
  configure_file(${f} ${CMAKE_BINARY_DIR}/systemd-install/${n} @ONLY)
  install(FILES ${CMAKE_BINARY_DIR}/systemd-install/${n} DESTINATION lib/systemd/system)
endforeach()
install(FILES compose/systemd/resil.env.example DESTINATION ${RESIL_DATADIR}/systemd)

# ---- benchmarks ---------------------------------------------------------
file(GLOB RESIL_BENCH_SRC CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/bench/bench_*.c)
foreach(src ${RESIL_BENCH_SRC})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE resil_worker_lib resil_study resil_db resil_flood resil_synth
    resil_wire resil_model)
endforeach()

# ---- tests --------------------------------------------------------------
# Off for an image or a package build, which then needs no cmocka.
option(RESIL_TESTS "Build the tests (tests/, needs cmocka)" ON)
if(RESIL_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
