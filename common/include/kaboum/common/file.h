#pragma once
/// @file
/// Reading a whole file, the one way every module does it: the bytes as they are (binary
/// mode, no newline translation), with a size limit, and an IoError that names the path and
/// the reason when the file cannot be read.

#include <cerrno>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <string>
#include <system_error>

#include "kaboum/common/error.h"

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

}  // namespace kaboum
