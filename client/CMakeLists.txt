# kaboum_client + kaboum: the CLI and client library (online: protocol; offline tools:
# planner, geometry).
kaboum_add_library(kaboum_client ALIAS kaboum::client
  DEPS_PUBLIC kaboum::common kaboum::protocol kaboum::planner kaboum::geometry kaboum::view CLI11::CLI11
  DEPS_PRIVATE nlohmann_json::nlohmann_json spdlog::spdlog Threads::Threads)
if(TARGET kaboum::tamp)
  target_link_libraries(kaboum_client PUBLIC kaboum::tamp)
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/main.cc)
  add_executable(kaboum main.cc)
  target_link_libraries(kaboum PRIVATE kaboum::client kaboum::options)
  install(TARGETS kaboum RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()
