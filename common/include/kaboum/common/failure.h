#pragma once
/// @file
/// `Failure`: why an expected outcome did not happen, as the error side of
/// `Expected<T, Failure>` (kaboum/common/expected.h). `kind` is a short machine-readable
/// word (a protocol reason such as "bad_options", or a module's own), `message` the
/// human-readable explanation, naming the bad value and what was expected.

#include <string>
#include <utility>

#include "kaboum/common/expected.h"

namespace kaboum {

struct Failure {
  std::string kind;
  std::string message;
};

/// The failure side of an Expected: `return MakeFailure("bad_options", "...")`.
inline Unexpected<Failure> MakeFailure(std::string kind, std::string message) {
  return Unexpected<Failure>{Failure{std::move(kind), std::move(message)}};
}

}  // namespace kaboum
