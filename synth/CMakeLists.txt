# synth/: synthetic areas, the bundled storms, their observed truth and outage snapshots.
resil_layer(resil_synth ${CMAKE_CURRENT_SOURCE_DIR} DEPS resil_model PkgConfig::GEOS PkgConfig::PROJ)
