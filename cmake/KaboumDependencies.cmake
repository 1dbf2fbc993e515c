# Every design-card package, as Debian 12 (bookworm) ships it. deploy/setup.sh installs them.
# Note: assimp's and urdfdom's Debian config files reject version requests; ask unversioned.
find_package(Threads REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(ccd REQUIRED)            # libccd 2.1 (its config file says 2.0)
find_package(fcl 0.7 REQUIRED)
find_package(assimp REQUIRED)         # 5.2.5
find_package(urdfdom REQUIRED)        # 3.0
find_package(Qhull REQUIRED)          # convex hulls (libqhull-dev): robust, well kept
find_package(CycloneDDS 0.10 REQUIRED)
find_package(nlohmann_json 3.11 REQUIRED)
find_package(spdlog 1.10 REQUIRED)
find_package(CLI11 REQUIRED)          # CLI parsing for kaboum/kaboumd/kaboum-exec
find_package(ompl 1.5 REQUIRED)       # 1.5.2 (libompl-dev): sampling-based transit motions
find_package(PkgConfig REQUIRED)
pkg_check_modules(SYSTEMD REQUIRED IMPORTED_TARGET libsystemd)   # sd_notify for Type=notify units
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)  # 0.11.4: the view's HTTP server

if(NOT TARGET urdfdom::urdfdom)
  add_library(urdfdom_all INTERFACE)
  target_include_directories(urdfdom_all SYSTEM INTERFACE ${urdfdom_INCLUDE_DIRS})
  target_link_libraries(urdfdom_all INTERFACE ${urdfdom_LIBRARIES})
  add_library(urdfdom::urdfdom ALIAS urdfdom_all)
endif()

# Debian's omplConfig.cmake defines only variables (no target); its pkg-config file forces
# -std=c++14, so wrap the CMake variables in a target with system includes. Link libompl
# alone: OMPL_LIBRARIES also names the Boost .so dev links and ODE, which libompl-dev does
# not pull in (libompl.so carries its own NEEDED entries for their runtime libraries).
if(NOT TARGET ompl::ompl)
  list(GET OMPL_LIBRARIES 0 KABOUM_OMPL_LIBRARY)
  add_library(ompl_all INTERFACE)
  target_include_directories(ompl_all SYSTEM INTERFACE ${OMPL_INCLUDE_DIRS})
  target_link_libraries(ompl_all INTERFACE ${KABOUM_OMPL_LIBRARY})
  add_library(ompl::ompl ALIAS ompl_all)
endif()

if(KABOUM_BUILD_TESTS)
  find_package(GTest 1.12 REQUIRED)
  include(GoogleTest)
endif()
if(KABOUM_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
endif()
