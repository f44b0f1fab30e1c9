// The one number formatter: the shortest text that reads back to the same value, with no
// locale (std::to_chars). Every text format pointwall writes uses it.
#pragma once

#include <charconv>
#include <string>

namespace pw::core {

template <class T>
void AppendNumber(std::string& out, T v) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, r.ptr);
}

template <class T>
std::string FormatNumber(T v) {
  std::string s;
  AppendNumber(s, v);
  return s;
}

}  // namespace pw::core
