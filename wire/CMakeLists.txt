# wire/: the protocol in C (envelopes, the compiled-study blob) over the proto/ schema,
# the peers' keys (trust), and the programs' HTTP metrics endpoint (prom).
resil_layer(resil_wire ${CMAKE_CURRENT_SOURCE_DIR} DEPS resil_model resil_proto PkgConfig::CZMQ PkgConfig::ZMQ PkgConfig::CRYPTO
  PkgConfig::MHD Threads::Threads)
