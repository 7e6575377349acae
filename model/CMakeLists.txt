# model/: the power model of MODEL.md 1-6 and 8 (area, study types, damage, outages, restoration, metrics, statistics).
resil_layer(resil_model ${CMAKE_CURRENT_SOURCE_DIR} DEPS resil_util)
