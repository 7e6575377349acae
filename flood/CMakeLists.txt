# flood/: the coupled power-flooding layer of MODEL.md 7.
resil_layer(resil_flood ${CMAKE_CURRENT_SOURCE_DIR} DEPS resil_model PkgConfig::GEOS)
