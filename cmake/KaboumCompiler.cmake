# Warnings and sanitizers applied to every KABouM target through kaboum_options.
add_library(kaboum_options INTERFACE)
add_library(kaboum::options ALIAS kaboum_options)
target_compile_options(kaboum_options INTERFACE
  -Wall -Wextra -Wpedantic -Wshadow=local -Wno-missing-field-initializers
  $<$<COMPILE_LANGUAGE:CXX>:-Wnon-virtual-dtor>
  $<$<BOOL:${KABOUM_WERROR}>:-Werror>)
if(KABOUM_SANITIZE)
  target_compile_options(kaboum_options INTERFACE
    -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  target_link_options(kaboum_options INTERFACE -fsanitize=address,undefined)
endif()
# ThreadSanitizer: every KABouM target is instrumented; third-party libraries (Cyclone DDS,
# OMPL, FCL, ...) are not, so races inside them are not seen, and synchronisation they do
# with their own atomics is invisible (tests/tsan.supp names the few reports that causes).
if(KABOUM_TSAN)
  target_compile_options(kaboum_options INTERFACE -fsanitize=thread -fno-omit-frame-pointer)
  target_link_options(kaboum_options INTERFACE -fsanitize=thread)
endif()

# kaboum_add_library(<target> [DEPS_PUBLIC ...] [DEPS_PRIVATE ...])
# Builds <folder>/src/*.cc into <target> with public headers in <folder>/include.
# Sources are globbed so parallel work on one module needs no CMakeLists edits.
function(kaboum_add_library target)
  cmake_parse_arguments(ARG "" "ALIAS" "DEPS_PUBLIC;DEPS_PRIVATE;SOURCES" ${ARGN})
  if(NOT ARG_SOURCES)
    file(GLOB_RECURSE ARG_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cc)
  endif()
  if(NOT ARG_SOURCES)  # a module folder that has no code yet still yields a target
    set(ARG_SOURCES ${CMAKE_CURRENT_BINARY_DIR}/${target}_no_sources.cc)
    file(WRITE ${ARG_SOURCES} "// ${target} has no sources yet\n")
  endif()
  add_library(${target} STATIC ${ARG_SOURCES})
  if(ARG_ALIAS)
    add_library(${ARG_ALIAS} ALIAS ${target})
  endif()
  target_include_directories(${target} PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_link_libraries(${target} PUBLIC ${ARG_DEPS_PUBLIC} PRIVATE ${ARG_DEPS_PRIVATE} kaboum::options)
  set_target_properties(${target} PROPERTIES POSITION_INDEPENDENT_CODE ON)
endfunction()
