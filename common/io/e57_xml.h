// A small XML parser, sufficient for the XML section of E57 files: elements, attributes, character
// data, CDATA sections, comments, processing instructions and the predefined/numeric entities.
// DOCTYPE declarations are rejected. Nesting depth and attributes per element are limited.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "core/result.h"

namespace pw::io::e57 {

inline constexpr size_t kMaxXmlDepth = 256;
inline constexpr size_t kMaxXmlAttributes = 64;  // per element
// What the parsed tree may hold: elements (sizeof(XmlElement) each, plus their names), attributes
// (sizeof of a pair plus key and value) and text, counted as they are parsed; a document beyond
// it is refused (a few bytes of "<a/>" would otherwise cost a 120-byte element each).
inline constexpr uint64_t kMaxXmlTreeBytes = uint64_t(512) << 20;

struct XmlElement {
  std::string name;  // qualified name as written ("cartesianX", "nor:normalX")
  std::vector<std::pair<std::string, std::string>> attributes;
  std::string text;  // character data and CDATA directly inside this element, entities decoded
  std::vector<XmlElement> children;
  uint64_t offset = 0;  // byte offset of the start tag in the XML text

  const std::string* attribute(std::string_view key) const;
  const XmlElement* child(std::string_view child_name) const;
  std::string_view local_name() const;  // name without its namespace prefix
};

// Parses a whole document. Errors read "XML byte N: <problem>". max_tree_bytes: see
// kMaxXmlTreeBytes (smaller values for tests).
core::Result<XmlElement> ParseXml(std::string_view text,
                                  uint64_t max_tree_bytes = kMaxXmlTreeBytes);

}  // namespace pw::io::e57
