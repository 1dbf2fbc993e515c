# kaboum_common: header-only vocabulary shared by every module (checks, errors, ids, results).
# It depends on nothing but the standard library, so any module may use it.
add_library(kaboum_common INTERFACE)
add_library(kaboum::common ALIAS kaboum_common)
target_include_directories(kaboum_common INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_features(kaboum_common INTERFACE cxx_std_20)
