# kaboum_server + kaboumd: scene store and cache, request queue, workers, cancellation,
# DDS endpoints, journal.
kaboum_add_library(kaboum_server ALIAS kaboum::server
  DEPS_PUBLIC kaboum::common kaboum::protocol kaboum::planner
  DEPS_PRIVATE spdlog::spdlog Threads::Threads PkgConfig::SYSTEMD)
if(TARGET kaboum::tamp)
  target_link_libraries(kaboum_server PUBLIC kaboum::tamp)
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/main.cc)
  add_executable(kaboumd main.cc live_scenes.cc)
  target_link_libraries(kaboumd PRIVATE kaboum::server kaboum::view CLI11::CLI11 kaboum::options)
  install(TARGETS kaboumd RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()
