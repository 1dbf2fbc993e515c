# kaboum_protocol: IDL types (idlc), topic names, QoS profiles, typed DDS wrappers, JSON
# payload schemas. Shared by server, client and drivers.
kaboum_add_library(kaboum_protocol ALIAS kaboum::protocol
  DEPS_PUBLIC kaboum::common CycloneDDS::ddsc nlohmann_json::nlohmann_json
  DEPS_PRIVATE Threads::Threads)
