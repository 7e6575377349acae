# study/: the study spec (parse, validate) and its compilation into areas and events.
resil_layer(resil_study ${CMAKE_CURRENT_SOURCE_DIR} DEPS resil_db resil_synth resil_model PkgConfig::JANSSON PkgConfig::CRYPTO)
