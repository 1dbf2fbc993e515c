#include "kaboum/common/file.h"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "kaboum/testing/data.h"

namespace kaboum {
namespace {

namespace fs = std::filesystem;

std::set<std::string> FilesIn(const fs::path& dir) {
  std::set<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) names.insert(e.path().filename().string());
  return names;
}

// ReadFile returns the bytes as they are and names the path and the reason when it cannot.
TEST(ReadFile, BytesAsTheyAreOrAnErrorNamingThePath) {
  const testing::TempDir temp("kaboum-file");
  const auto& dir = temp.path();
  const auto file = dir / "bytes.bin";
  const std::string bytes("a\r\nb\0c", 6);
  {
    std::ofstream out(file, std::ios::binary);
    out << bytes;
  }
  EXPECT_EQ(ReadFile(file), bytes);
  EXPECT_EQ(ReadFile(file, 6), bytes);
  try {
    ReadFile(file, 5);
    ADD_FAILURE() << "no LimitExceeded";
  } catch (const LimitExceeded& e) {
    EXPECT_NE(std::string(e.what()).find("6 bytes, more than the limit of 5"), std::string::npos)
        << e.what();
  }
  try {
    ReadFile(dir / "missing.txt");
    ADD_FAILURE() << "no IoError";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("missing.txt': No such file or directory"),
              std::string::npos)
        << e.what();
  }
  EXPECT_THROW(ReadFile(dir), IoError);
}

// WriteFileAtomically creates or replaces the file with the bytes as they are, with or
// without fsync, and leaves no temporary file; the hook runs while the old contents are
// still in place.
TEST(WriteFileAtomically, ReplacesTheContentsAndLeavesNoTemporaryFile) {
  const testing::TempDir temp("kaboum-file");
  const auto path = temp.path() / "data.bin";
  const std::string bytes("x\0y\r\n", 5);
  ASSERT_TRUE(WriteFileAtomically(path, bytes, {Sync::kNone, {}}));
  EXPECT_EQ(ReadFile(path), bytes);
  std::string seen;
  const auto written =
      WriteFileAtomically(path, "second", {Sync::kFileAndFolder, [&] { seen = ReadFile(path); }});
  ASSERT_TRUE(written) << written.error().message;
  EXPECT_EQ(seen, bytes);
  EXPECT_EQ(ReadFile(path), "second");
  ASSERT_TRUE(WriteFileAtomically(path, ""));
  EXPECT_EQ(ReadFile(path), "");
  EXPECT_EQ(FilesIn(temp.path()), std::set<std::string>{"data.bin"});
}

// A file that cannot be written is an expected Failure of kind "io" naming the path and
// the reason, never an exception; the old contents stay and no temporary file is left: the
// folder is missing, is a file, is read-only (checked unless the test runs as root, who may
// write there anyway), or the path is a folder.
TEST(WriteFileAtomically, UnwritableFolderIsAFailureNamingThePath) {
  const testing::TempDir temp("kaboum-file");
  const auto expect_failure = [](const fs::path& path, const std::string& reason) {
    const auto r = WriteFileAtomically(path, "bytes");
    ASSERT_FALSE(r) << path;
    EXPECT_EQ(r.error().kind, "io");
    EXPECT_EQ(r.error().message.rfind("cannot write '" + path.string() + "': ", 0), 0u)
        << r.error().message;
    EXPECT_NE(r.error().message.find(reason), std::string::npos) << r.error().message;
  };
  expect_failure(temp.path() / "missing" / "f.txt", "No such file or directory");
  std::ofstream(temp.path() / "plain") << "a file";
  expect_failure(temp.path() / "plain" / "f.txt", "Not a directory");
  fs::create_directory(temp.path() / "folder");
  expect_failure(temp.path() / "folder", "rename: Is a directory");
  const auto locked = temp.path() / "locked";
  fs::create_directory(locked);
  std::ofstream(locked / "f.txt") << "old";
  fs::permissions(locked, fs::perms::owner_read | fs::perms::owner_exec);
  if (::geteuid() != 0) expect_failure(locked / "f.txt", "Permission denied");
  fs::permissions(locked, fs::perms::owner_all);
  EXPECT_EQ(ReadFile(locked / "f.txt"), "old");
  EXPECT_EQ(FilesIn(temp.path()), (std::set<std::string>{"folder", "locked", "plain"}));
  EXPECT_EQ(FilesIn(locked), std::set<std::string>{"f.txt"});
}

// Concurrent writers of one path (threads of one process here; processes use the same
// exclusive names) never mix their bytes: a reader meanwhile always reads one whole version.
TEST(WriteFileAtomically, ConcurrentWritersAndAReaderSeeWholeVersions) {
  const testing::TempDir temp("kaboum-file");
  const auto path = temp.path() / "shared.txt";
  std::vector<std::string> versions;
  for (char c : std::string("abcd")) versions.emplace_back(64 * 1024, c);
  ASSERT_TRUE(WriteFileAtomically(path, versions[0], {Sync::kNone, {}}));
  std::vector<std::thread> writers;
  for (const auto& v : versions) {
    writers.emplace_back([&path, &v] {
      for (int i = 0; i < 50; ++i) EXPECT_TRUE(WriteFileAtomically(path, v, {Sync::kNone, {}}));
    });
  }
  for (int i = 0; i < 100; ++i) {
    const std::string read = ReadFile(path);
    EXPECT_TRUE(std::find(versions.begin(), versions.end(), read) != versions.end())
        << read.size() << " bytes starting with " << read.substr(0, 1);
  }
  for (auto& w : writers) w.join();
  EXPECT_EQ(FilesIn(temp.path()), std::set<std::string>{"shared.txt"});
}

}  // namespace
}  // namespace kaboum
