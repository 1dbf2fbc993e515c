# Tests: tests/unit/<module>/*_test.cc -> one executable per module (kaboum_<module>_tests),
# tests/integration/*_test.cc -> kaboum_integration_tests (real processes, real DDS),
# tests/bench/*_bench.cc -> one Google Benchmark executable each, smoke-run by ctest,
# tests/fuzz/*_fuzz.cc -> libFuzzer targets (KABOUM_BUILD_FUZZERS, clang only).
set(KABOUM_SHARED_DATA_DIR "${PROJECT_SOURCE_DIR}/../shared/data" CACHE PATH
    "Optional shared real-world data (robots, meshes, benchmarks); tests skip without it")

add_subdirectory(support)

# ThreadSanitizer writes the reports of every process a test starts (kaboumd, kaboum-exec,
# kaboum included) into this folder (log_path in the tsan test preset); .ci/run fails when
# it is not empty after the run.
if(KABOUM_TSAN)
  file(MAKE_DIRECTORY ${PROJECT_BINARY_DIR}/tsan_reports)
endif()

# `cmake --build ... --target kaboum_unit_tests` builds every unit-test executable (the
# sanitizer run in .ci/run uses it).
add_custom_target(kaboum_unit_tests)

# kaboum_add_test_suite(<name> <glob dir> LIBS ...)
function(kaboum_add_test_suite name dir)
  cmake_parse_arguments(ARG "" "LABEL;TIMEOUT" "LIBS" ${ARGN})
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/*_test.cc)
  if(NOT sources)
    return()
  endif()
  add_executable(${name} ${sources})
  if(ARG_LABEL STREQUAL "unit")
    add_dependencies(kaboum_unit_tests ${name})
  endif()
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} kaboum::test_support GTest::gtest
                        GTest::gmock GTest::gtest_main kaboum::options)
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 300)
  endif()
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60
    PROPERTIES LABELS "${ARG_LABEL}" TIMEOUT ${ARG_TIMEOUT})
endfunction()

kaboum_add_test_suite(kaboum_common_tests unit/common LABEL unit LIBS kaboum::common)
kaboum_add_test_suite(kaboum_view_tests unit/view LABEL unit LIBS kaboum::view)
kaboum_add_test_suite(kaboum_geometry_tests unit/geometry LABEL unit LIBS kaboum::geometry)
kaboum_add_test_suite(kaboum_planner_tests unit/planner LABEL unit LIBS kaboum::planner)
if(TARGET kaboum::tamp)
  kaboum_add_test_suite(kaboum_tamp_tests unit/tamp LABEL unit LIBS kaboum::tamp)
endif()
kaboum_add_test_suite(kaboum_protocol_tests unit/protocol LABEL unit LIBS kaboum::protocol)
kaboum_add_test_suite(kaboum_drivers_tests unit/drivers LABEL unit LIBS kaboum::drivers)
kaboum_add_test_suite(kaboum_server_tests unit/server LABEL unit LIBS kaboum::server)
kaboum_add_test_suite(kaboum_client_tests unit/client LABEL unit LIBS kaboum::client)
kaboum_add_test_suite(kaboum_integration_tests integration LABEL integration TIMEOUT 600
  LIBS kaboum::client kaboum::protocol)
# The integration tests start the real daemon and executor processes.
if(TARGET kaboum_integration_tests AND TARGET kaboumd AND TARGET kaboum-exec)
  add_dependencies(kaboum_integration_tests kaboumd kaboum-exec)
  if(TARGET kaboum)  # install_test.cc runs `cmake --install` and the installed kaboum CLI
    add_dependencies(kaboum_integration_tests kaboum)
  endif()
  target_compile_definitions(kaboum_integration_tests PRIVATE
                             KABOUM_CMAKE_COMMAND="${CMAKE_COMMAND}")
endif()
# security_test.cc runs every foreign DDS identity as its own process (one Cyclone
# configuration per process): tests/kaboum_security_probe.
if(TARGET kaboum_integration_tests)
  add_executable(kaboum_security_probe integration/security_probe.cc)
  target_link_libraries(kaboum_security_probe PRIVATE kaboum::protocol kaboum::options)
  add_dependencies(kaboum_integration_tests kaboum_security_probe)
endif()

# The secure profile's permissions grant each role exactly the topics its code uses.
add_test(NAME security_topic_permissions
         COMMAND bash ${PROJECT_SOURCE_DIR}/.ci/check_topic_permissions.sh ${PROJECT_SOURCE_DIR})
set_tests_properties(security_topic_permissions PROPERTIES LABELS "unit;lint" SKIP_RETURN_CODE 77)

# The dependency-direction check is a test too, so the README's test command runs it.
add_test(NAME dependency_direction
         COMMAND bash ${PROJECT_SOURCE_DIR}/.ci/check_deps.sh ${PROJECT_SOURCE_DIR})
set_tests_properties(dependency_direction PROPERTIES LABELS "unit;lint")
add_test(NAME dependency_direction_selftest
         COMMAND bash ${PROJECT_SOURCE_DIR}/.ci/check_deps_selftest.sh)
set_tests_properties(dependency_direction_selftest PROPERTIES LABELS "unit;lint")
# The link graph of the library and executable targets (a configure of their own, tests off,
# so the graph holds only the modules), checked against the same table.
add_test(NAME dependency_link_graph
         COMMAND bash -c "\"${CMAKE_COMMAND}\" -S \"${PROJECT_SOURCE_DIR}\" -B \"${CMAKE_CURRENT_BINARY_DIR}/link_graph\" -G \"${CMAKE_GENERATOR}\" -DKABOUM_BUILD_TESTS=OFF -DKABOUM_BUILD_BENCHMARKS=OFF --graphviz=\"${CMAKE_CURRENT_BINARY_DIR}/link_graph/deps.dot\" > \"${CMAKE_CURRENT_BINARY_DIR}/link_graph.log\" 2>&1 && bash \"${PROJECT_SOURCE_DIR}/.ci/check_deps.sh\" \"${PROJECT_SOURCE_DIR}\" --graph \"${CMAKE_CURRENT_BINARY_DIR}/link_graph/deps.dot\"")
set_tests_properties(dependency_link_graph PROPERTIES LABELS "lint" TIMEOUT 300)

if(KABOUM_BUILD_BENCHMARKS)
  file(GLOB bench_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench/*_bench.cc)
  foreach(src ${bench_sources})
    get_filename_component(stem ${src} NAME_WE)
    add_executable(kaboum_${stem} ${src})
    target_link_libraries(kaboum_${stem} PRIVATE kaboum::test_support benchmark::benchmark
                          kaboum::geometry kaboum::planner kaboum::options)
    if(TARGET kaboum::tamp)
      target_link_libraries(kaboum_${stem} PRIVATE kaboum::tamp)
    endif()
    if(stem STREQUAL "system_latency_bench")  # talks to a real kaboumd over DDS
      target_link_libraries(kaboum_${stem} PRIVATE kaboum::client kaboum::protocol)
      add_dependencies(kaboum_${stem} kaboumd)
    endif()
    # Smoke run: every benchmark once, minimal time (numbers come from deploy/bench.sh).
    add_test(NAME bench_smoke.${stem} COMMAND kaboum_${stem} --benchmark_min_time=0.0001)
    set_tests_properties(bench_smoke.${stem} PROPERTIES LABELS bench
                         ENVIRONMENT "KABOUM_BENCH_SMOKE=1" TIMEOUT 600)
  endforeach()
endif()

if(KABOUM_BUILD_FUZZERS)
  file(GLOB fuzz_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/*_fuzz.cc)
  foreach(src ${fuzz_sources})
    get_filename_component(stem ${src} NAME_WE)
    add_executable(kaboum_${stem} ${src})
    target_compile_options(kaboum_${stem} PRIVATE -fsanitize=fuzzer,address,undefined)
    target_link_options(kaboum_${stem} PRIVATE -fsanitize=fuzzer,address,undefined)
    # Each target links only the module it fuzzes (the fuzz build compiles nothing else).
    if(stem MATCHES "^(scene_json|request_decode|sensing_update)_fuzz$")
      target_link_libraries(kaboum_${stem} PRIVATE kaboum::server)
    elseif(stem STREQUAL "tamp_scene_fuzz")
      target_link_libraries(kaboum_${stem} PRIVATE kaboum::tamp)
      # Relative URDF paths of fuzzed scenes resolve as in a real scenario folder.
      target_compile_definitions(kaboum_${stem} PRIVATE
        KABOUM_FUZZ_SCENE_SOURCE="${PROJECT_SOURCE_DIR}/scenarios/remove_n/scene.json")
    else()
      target_link_libraries(kaboum_${stem} PRIVATE kaboum::planner)
    endif()
  endforeach()
endif()

# The 3D view in a real browser: `kaboum view scenarios/bartender` and headless Chromium
# driven over its DevTools protocol by a node script (web/test/view_test.mjs; skips, exit 77,
# without Chromium, a node with WebSocket or three.js). Screenshots: tests/view_artefacts.
find_program(KABOUM_NODE node)
if(TARGET kaboum AND KABOUM_NODE)
  add_test(NAME view_browser
           COMMAND ${KABOUM_NODE} ${PROJECT_SOURCE_DIR}/web/test/view_test.mjs --kaboum $<TARGET_FILE:kaboum>
                   --scenario ${PROJECT_SOURCE_DIR}/scenarios/bartender --out ${CMAKE_CURRENT_BINARY_DIR}/view_artefacts)
elseif(TARGET kaboum)
  add_test(NAME view_browser COMMAND bash -c "echo 'SKIPPED: node is not installed (deploy/setup.sh installs npm)'; exit 77")
endif()
if(TARGET kaboum)
  set_tests_properties(view_browser PROPERTIES LABELS "integration;view" SKIP_RETURN_CODE 77 TIMEOUT 240)
endif()
# The live view: kaboumd --http + kaboum-exec + Chromium (web/test/live_test.mjs).
if(TARGET kaboum AND TARGET kaboumd AND TARGET kaboum-exec AND KABOUM_NODE)
  add_test(NAME view_live_browser
           COMMAND ${KABOUM_NODE} ${PROJECT_SOURCE_DIR}/web/test/live_test.mjs --kaboum $<TARGET_FILE:kaboum>
                   --kaboumd $<TARGET_FILE:kaboumd> --exec $<TARGET_FILE:kaboum-exec> --root ${PROJECT_SOURCE_DIR} --out ${CMAKE_CURRENT_BINARY_DIR}/view_artefacts)
  set_tests_properties(view_live_browser PROPERTIES LABELS "integration;view" SKIP_RETURN_CODE 77 TIMEOUT 180)
endif()

# systemd units: generated with installed paths, verified against this build's binaries.
add_test(NAME systemd_units_verify
         COMMAND bash ${PROJECT_SOURCE_DIR}/deploy/systemd/verify-units.sh ${PROJECT_BINARY_DIR})
set_tests_properties(systemd_units_verify PROPERTIES LABELS "deploy" SKIP_RETURN_CODE 77)
