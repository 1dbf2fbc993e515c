# kaboum_protocol: IDL types (idlc), topic names, QoS profiles, typed DDS wrappers, JSON
# payload schemas. Shared by server, client and drivers.
# idlc_generate comes with find_package(CycloneDDS) (cmake/KaboumDependencies.cmake).
if(NOT COMMAND idlc_generate)
  message(FATAL_ERROR "CycloneDDS idlc_generate not found (install cyclonedds-tools)")
endif()
idlc_generate(TARGET kaboum_protocol_idl FILES ${CMAKE_CURRENT_SOURCE_DIR}/idl/kaboum_wire.idl
              DEFAULT_EXTENSIBILITY final)
kaboum_add_library(kaboum_protocol ALIAS kaboum::protocol
  DEPS_PUBLIC kaboum::common CycloneDDS::ddsc nlohmann_json::nlohmann_json CLI11::CLI11
  DEPS_PRIVATE kaboum_protocol_idl Threads::Threads)
