# kaboum_test_support: finding optional shared data, temporary folders, seeded RNGs.
add_library(kaboum_test_support INTERFACE)
add_library(kaboum::test_support ALIAS kaboum_test_support)
target_include_directories(kaboum_test_support INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(kaboum_test_support INTERFACE kaboum::common)
target_compile_definitions(kaboum_test_support INTERFACE
  KABOUM_SHARED_DATA_DIR="${KABOUM_SHARED_DATA_DIR}"
  KABOUM_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  KABOUM_BINARY_DIR="${PROJECT_BINARY_DIR}")
