#pragma once
/// @file
/// Where tests find data. Real-world data (robots, meshes, benchmarks) lives outside the
/// project in ../shared/data and is optional: tests that need it call
/// KABOUM_REQUIRE_SHARED_DATA("robots/ur5"), which skips with a clear message when absent.

#include <cstdlib>
#include <filesystem>
#include <string>

namespace kaboum::testing {

/// The shared data folder: $KABOUM_SHARED_DATA if set, else the configure-time default.
inline std::filesystem::path SharedDataDir() {
  if (const char* env = std::getenv("KABOUM_SHARED_DATA")) return env;
  return KABOUM_SHARED_DATA_DIR;
}

/// `SharedDataDir() / relative` if it exists, else an empty path.
inline std::filesystem::path SharedData(const std::string& relative) {
  const auto path = SharedDataDir() / relative;
  std::error_code ec;
  return std::filesystem::exists(path, ec) ? path : std::filesystem::path{};
}

/// The project's source folder (for data folders committed in the project).
inline std::filesystem::path SourceDir() { return KABOUM_SOURCE_DIR; }
/// The build folder (for built executables used by integration tests).
inline std::filesystem::path BinaryDir() { return KABOUM_BINARY_DIR; }

/// A fresh, empty temporary folder removed when the object dies.
class TempDir {
 public:
  explicit TempDir(const std::string& prefix = "kaboum-test") {
    std::string pattern =
        (std::filesystem::temp_directory_path() / (prefix + "-XXXXXX")).string();
    path_ = ::mkdtemp(pattern.data());
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};

}  // namespace kaboum::testing

/// Skips the current test (GTEST_SKIP) when ../shared/data/<relative> is absent.
#define KABOUM_REQUIRE_SHARED_DATA(relative)                                        \
  do {                                                                              \
    if (::kaboum::testing::SharedData(relative).empty())                            \
      GTEST_SKIP() << "shared data '" << (relative) << "' not found under "         \
                   << ::kaboum::testing::SharedDataDir()                            \
                   << " (set KABOUM_SHARED_DATA to run this test)";                 \
  } while (false)
