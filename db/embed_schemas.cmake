# embed_schemas.cmake - turns the migrations schemas/*.sql into a C file
# (db_schemas.c: db_schemas[], in file-name order) so that an installed
# program migrates a database without the source tree. Run as
#   cmake -DSCHEMA_DIR=<schemas> -DOUT=<db_schemas.c> -P embed_schemas.cmake
# by db/CMakeLists.txt whenever a .sql file changes. Each file becomes a
# NUL-terminated unsigned char array written as hex bytes, which needs no
# escaping and no limit on string-literal length.
if(NOT SCHEMA_DIR OR NOT OUT)
  message(FATAL_ERROR "embed_schemas.cmake needs -DSCHEMA_DIR=... -DOUT=...")
endif()
file(GLOB files RELATIVE ${SCHEMA_DIR} ${SCHEMA_DIR}/*.sql)
list(SORT files)
string(REPEAT "0x[0-9a-f][0-9a-f]," 20 line)
set(arrays "")
set(table "")
set(i 0)
foreach(name ${files})
  file(READ ${SCHEMA_DIR}/${name} hex HEX)
  string(REGEX REPLACE "([0-9a-f][0-9a-f])" "0x\\1," bytes "${hex}")
  # Twenty bytes a line (CMake's regular expressions have no {n}).
  string(REGEX REPLACE "(${line})" "\\1\n    " bytes "${bytes}")
  string(APPEND arrays "/* ${name} */\nstatic const unsigned char s_sql_${i}[] = {\n    ${bytes}0x00};\n\n")
  string(APPEND table "    {\"${name}\", (const char *) s_sql_${i}},\n")
  math(EXPR i "${i} + 1")
endforeach()
set(text "/* Generated from schemas/NNN_name.sql by db/embed_schemas.cmake: do not edit. */\n")
string(APPEND text "#include \"db_schemas.h\"\n\n${arrays}")
string(APPEND text "const db_schema_t db_schemas[] = {\n${table}    {NULL, NULL}};\n\n")
string(APPEND text "const size_t db_n_schemas = ${i};\n")
file(WRITE ${OUT} "${text}")
