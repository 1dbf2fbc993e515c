#pragma once
/// @file
/// `Expected<T, E>`: a value or an expected failure, for outcomes that are not errors
/// (no plan, timeout, cancelled, unreachable). A small stand-in for C++23 std::expected,
/// which GCC 12 has but clang 14 (used for the fuzzers) cannot compile.

#include <utility>
#include <variant>

#include "kaboum/common/check.h"

namespace kaboum {

/// Wraps the failure value so `Expected<T, E>` can be built from it unambiguously.
template <typename E>
struct Unexpected {
  E error;
};
template <typename E>
Unexpected<E> MakeUnexpected(E e) {
  return Unexpected<E>{std::move(e)};
}

/// The value of an outcome that carries none: `Expected<Done, Failure>`.
struct Done {};

/// Holds either a T (success) or an E (expected failure).
template <typename T, typename E>
class Expected {
 public:
  Expected(T value) : data_(std::in_place_index<0>, std::move(value)) {}            // NOLINT
  Expected(Unexpected<E> e) : data_(std::in_place_index<1>, std::move(e.error)) {}  // NOLINT

  bool has_value() const { return data_.index() == 0; }
  explicit operator bool() const { return has_value(); }

  /// Precondition: has_value() (checked, throws InternalError otherwise).
  T& value() & {
    KABOUM_DEMAND(has_value());
    return std::get<0>(data_);
  }
  const T& value() const& {
    KABOUM_DEMAND(has_value());
    return std::get<0>(data_);
  }
  T&& value() && {
    KABOUM_DEMAND(has_value());
    return std::get<0>(std::move(data_));
  }
  /// Precondition: !has_value() (checked).
  const E& error() const {
    KABOUM_DEMAND(!has_value());
    return std::get<1>(data_);
  }
  T* operator->() { return &value(); }
  const T* operator->() const { return &value(); }
  T& operator*() & { return value(); }
  const T& operator*() const& { return value(); }

 private:
  std::variant<T, E> data_;
};

}  // namespace kaboum
