// Fallible results: a value or an Error with a one-line message that names where it came from.
#pragma once

#include <cassert>
#include <optional>
#include <string>
#include <type_traits>
#include <utility>
#include <variant>

#include "core/format.h"

namespace pw::core {

struct Error {
  std::string message;  // one line: "<file or peer>: <offset/element>: <what was wrong>"
};

template <class T>
class [[nodiscard]] Result {
 public:
  Result(T value) : v_(std::move(value)) {}      // NOLINT: implicit by design
  Result(Error error) : v_(std::move(error)) {}  // NOLINT
  bool ok() const { return v_.index() == 0; }
  explicit operator bool() const { return ok(); }
  T& value() & {
    assert(ok());
    return std::get<0>(v_);
  }
  const T& value() const& {
    assert(ok());
    return std::get<0>(v_);
  }
  T&& value() && {
    assert(ok());
    return std::get<0>(std::move(v_));
  }
  T* operator->() { return &value(); }
  const T* operator->() const { return &value(); }
  T& operator*() & { return value(); }
  const T& operator*() const& { return value(); }
  const Error& error() const {
    assert(!ok());
    return std::get<1>(v_);
  }

 private:
  std::variant<T, Error> v_;
};

template <>
class [[nodiscard]] Result<void> {
 public:
  Result() = default;
  Result(Error error) : e_(std::move(error)) {}  // NOLINT
  bool ok() const { return !e_.has_value(); }
  explicit operator bool() const { return ok(); }
  const Error& error() const {
    assert(!ok());
    return *e_;
  }

 private:
  std::optional<Error> e_;
};

using Status = Result<void>;

inline Status Ok() { return {}; }

namespace detail {
// A piece of an error message: text as it is, a number (other than a char) as its digits.
template <class T>
void AppendPart(std::string& s, T&& part) {
  using D = std::remove_cvref_t<T>;
  if constexpr (std::is_arithmetic_v<D> && !std::is_same_v<D, char>)
    AppendNumber(s, part);
  else
    s += std::forward<T>(part);
}
}  // namespace detail

// Builds an Error from pieces: Fail("model/hierarchy.bin", ": node ", 7, ": bad checksum").
template <class... Parts>
Error Fail(Parts&&... parts) {
  std::string s;
  (detail::AppendPart(s, std::forward<Parts>(parts)), ...);
  return Error{std::move(s)};
}

}  // namespace pw::core

// Propagates an error: PW_TRY(status_expr); PW_TRY_ASSIGN(auto x, result_expr);
#define PW_TRY(expr)                               \
  do {                                             \
    auto pw_try_r_ = (expr);                       \
    if (!pw_try_r_.ok()) return pw_try_r_.error(); \
  } while (0)

#define PW_CONCAT_INNER(a, b) a##b
#define PW_CONCAT(a, b) PW_CONCAT_INNER(a, b)
#define PW_TRY_ASSIGN(decl, expr) PW_TRY_ASSIGN_IMPL(PW_CONCAT(pw_try_v_, __LINE__), decl, expr)
#define PW_TRY_ASSIGN_IMPL(tmp, decl, expr) \
  auto tmp = (expr);                        \
  if (!tmp.ok()) return tmp.error();        \
  decl = std::move(tmp).value()
