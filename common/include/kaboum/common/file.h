#pragma once
/// @file
/// Reading and writing a whole file, the one way every module does it.
///  - ReadFile: the bytes as they are (binary mode, no newline translation), with a size
///    limit, and an IoError that names the path and the reason when the file cannot be read.
///  - WriteFileAtomically: write-then-rename, so a reader (another process too) sees the old
///    contents or the new, never a part; with or without fsync (Sync), and an Expected
///    Failure that names the path and the reason when the file cannot be written.

#include <fcntl.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <limits>
#include <string>
#include <string_view>
#include <system_error>

#include "kaboum/common/error.h"
#include "kaboum/common/expected.h"
#include "kaboum/common/failure.h"

namespace kaboum {

/// The contents of `path`. Throws IoError ("cannot read 'PATH': REASON") when it does not
/// exist, is not a regular file or cannot be opened, and LimitExceeded when it is larger
/// than `max_bytes` (the message gives both sizes).
inline std::string ReadFile(const std::filesystem::path& path,
                            std::uintmax_t max_bytes = std::numeric_limits<std::uintmax_t>::max()) {
  std::error_code ec;
  const auto status = std::filesystem::status(path, ec);
  if (ec) throw IoError("cannot read '" + path.string() + "': " + ec.message());
  if (std::filesystem::is_directory(status))
    throw IoError("cannot read '" + path.string() + "': it is a directory");
  if (std::filesystem::is_regular_file(status)) {
    const std::uintmax_t size = std::filesystem::file_size(path, ec);
    if (!ec && size > max_bytes) {
      throw LimitExceeded("'" + path.string() + "' is " + std::to_string(size) +
                          " bytes, more than the limit of " + std::to_string(max_bytes));
    }
  }
  errno = 0;
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    const int err = errno;
    throw IoError("cannot read '" + path.string() + "'" +
                  (err != 0 ? ": " + std::generic_category().message(err) : ""));
  }
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) throw IoError("cannot read '" + path.string() + "': read error");
  if (bytes.size() > max_bytes) {
    throw LimitExceeded("'" + path.string() + "' is more than the limit of " +
                        std::to_string(max_bytes) + " bytes");
  }
  return bytes;
}

/// What WriteFileAtomically makes durable.
enum class Sync {
  /// No fsync. A crash of the process leaves the old contents or the new, never a part; a
  /// crash of the machine (power loss) may leave `path` empty or partly written, because
  /// the data may reach the disk after the rename. For files whose readers check what they
  /// read and can rebuild it (caches).
  kNone,
  /// The new file is fsynced before the rename, and its folder after it. Once the call
  /// returns the new contents survive a power loss; before, the old ones do. For records
  /// that cannot be rebuilt (the journal). Costs a disk flush or two per call.
  kFileAndFolder,
};

/// How WriteFileAtomically writes.
struct AtomicWriteOptions {
  Sync sync = Sync::kFileAndFolder;
  /// Called once the new file is complete (and synced) but before it replaces `path`, then
  /// `path` still holds the old contents. For crash tests; empty by default.
  std::function<void()> before_rename;
};

/// Replaces the contents of `path` by `bytes`, atomically: the bytes go to a new file of
/// this call's own in the same folder (`<path>.<pid>-<n>.tmp`, created exclusively, so
/// concurrent writers, threads or processes sharing the folder, never write into one file),
/// which is then renamed over `path`. The last rename wins. The folder must exist. A
/// failure (kind "io": the folder is missing or not writable, the disk is full, `path` is a
/// folder) leaves `path` as it was and removes the new file, except a failure to sync the
/// folder after the rename, which leaves the new contents in place but not yet durable. Its
/// message names `path` and the reason ("cannot write 'PATH': REASON"). Thread safe.
inline Expected<Done, Failure> WriteFileAtomically(const std::filesystem::path& path,
                                                   std::string_view bytes,
                                                   const AtomicWriteOptions& options = {}) {
  const auto fail = [&](const std::string& what, int err) {
    return MakeFailure(
        "io", "cannot write '" + path.string() + "': " + what +
                  (err != 0 ? (what.empty() ? "" : ": ") + std::generic_category().message(err)
                            : std::string()));
  };
  static std::atomic<std::uint64_t> next{0};
  const std::string prefix = path.string() + "." + std::to_string(::getpid()) + "-";
  std::string tmp;
  int fd = -1;
  for (int attempt = 0; fd < 0; ++attempt) {  // a name left by a crashed process is skipped
    tmp = prefix + std::to_string(next++) + ".tmp";
    fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
    if (fd < 0 && (errno != EEXIST || attempt == 100)) return fail("", errno);
  }
  const auto abandon = [&](const std::string& what, int err) {
    ::unlink(tmp.c_str());
    return fail(what, err);
  };
  for (std::size_t done = 0; done < bytes.size();) {
    const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      const int err = errno;
      ::close(fd);
      return abandon("write", err);
    }
    done += static_cast<std::size_t>(n);
  }
  if (options.sync == Sync::kFileAndFolder && ::fsync(fd) != 0) {
    const int err = errno;
    ::close(fd);
    return abandon("fsync", err);
  }
  if (::close(fd) != 0) return abandon("close", errno);  // a late write error (NFS, quota)
  if (options.before_rename) options.before_rename();
  if (::rename(tmp.c_str(), path.c_str()) != 0) return abandon("rename", errno);
  if (options.sync == Sync::kFileAndFolder) {
    // The rename is durable once the folder is synced.
    const std::filesystem::path dir = path.has_parent_path() ? path.parent_path() : ".";
    const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (dfd < 0) return fail("open its folder to fsync it", errno);
    const int synced = ::fsync(dfd);
    const int err = errno;
    ::close(dfd);
    if (synced != 0) return fail("fsync its folder", err);
  }
  return Done{};
}

}  // namespace kaboum
