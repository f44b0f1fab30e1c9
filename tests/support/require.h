// A test that cannot run on this machine (no GL context, no display, a missing tool) skips with
// the reason. Where the test command demands that it runs (PW_REQUIRE_<WHAT>=1, set by
// deploy/test.sh), the same condition fails the test instead, so a missing GL context or tool can
// never pass the test command silently.
#pragma once

#include <gtest/gtest.h>

#include <cstdlib>
#include <string>

namespace pw::test {

inline bool Required(const char* what) {
  const char* v = std::getenv((std::string("PW_REQUIRE_") + what).c_str());
  return v != nullptr && *v != '\0' && std::string(v) != "0";
}

}  // namespace pw::test

// Use as a statement: `if (!ctx) PW_SKIP_UNLESS_REQUIRED("GL", "no GL context: " << why);`
#define PW_SKIP_UNLESS_REQUIRED(what, reason)                  \
  do {                                                         \
    if (::pw::test::Required(what)) {                          \
      GTEST_FAIL() << "PW_REQUIRE_" what "=1, but " << reason; \
    }                                                          \
    GTEST_SKIP() << reason;                                    \
  } while (0)
