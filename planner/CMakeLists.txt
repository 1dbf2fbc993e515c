# kaboum_planner: the knowledge-level (PKS-style) contingent planner. General purpose:
# it must not include geometry headers (checked by .ci/check_deps.sh).
kaboum_add_library(kaboum_planner ALIAS kaboum::planner
  DEPS_PUBLIC kaboum::common
  DEPS_PRIVATE nlohmann_json::nlohmann_json Threads::Threads)

# kaboum_tamp: the TAMP binding (generic robotics externs, symbolic-geometric state map,
# motion generation). The only place where planner meets geometry.
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/tamp/CMakeLists.txt)
  add_subdirectory(tamp)
endif()
