# kaboum_drivers + kaboum-exec: the executor, driver interface, simulated driver,
# trajectory generation.
kaboum_add_library(kaboum_drivers ALIAS kaboum::drivers
  DEPS_PUBLIC kaboum::common kaboum::protocol
  DEPS_PRIVATE spdlog::spdlog Threads::Threads)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/main.cc)
  add_executable(kaboum-exec main.cc)
  target_link_libraries(kaboum-exec PRIVATE kaboum::drivers CLI11::CLI11 spdlog::spdlog
                        PkgConfig::SYSTEMD kaboum::options)
  install(TARGETS kaboum-exec RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()
