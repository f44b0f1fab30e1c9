#include "io/e57_xml.h"

#include <cstring>

namespace pw::io::e57 {

const std::string* XmlElement::attribute(std::string_view key) const {
  for (const auto& [k, v] : attributes)
    if (k == key) return &v;
  return nullptr;
}

const XmlElement* XmlElement::child(std::string_view child_name) const {
  for (const auto& c : children)
    if (c.name == child_name) return &c;
  return nullptr;
}

std::string_view XmlElement::local_name() const {
  std::string_view n = name;
  auto colon = n.find(':');
  return colon == std::string_view::npos ? n : n.substr(colon + 1);
}

namespace {

bool IsSpace(char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r'; }
bool IsNameChar(char c) {
  return !IsSpace(c) && c != '<' && c != '>' && c != '/' && c != '=' && c != '"' && c != '\'' &&
         c != '&' && c != '\0';
}

void AppendUtf8(std::string& out, uint32_t cp) {
  if (cp < 0x80) {
    out += char(cp);
  } else if (cp < 0x800) {
    out += char(0xC0 | (cp >> 6));
    out += char(0x80 | (cp & 0x3F));
  } else if (cp < 0x10000) {
    out += char(0xE0 | (cp >> 12));
    out += char(0x80 | ((cp >> 6) & 0x3F));
    out += char(0x80 | (cp & 0x3F));
  } else {
    out += char(0xF0 | (cp >> 18));
    out += char(0x80 | ((cp >> 12) & 0x3F));
    out += char(0x80 | ((cp >> 6) & 0x3F));
    out += char(0x80 | (cp & 0x3F));
  }
}

class Parser {
 public:
  Parser(std::string_view s, uint64_t max_tree_bytes) : s_(s), max_tree_(max_tree_bytes) {}

  core::Result<XmlElement> Run() {
    if (s_.substr(0, 3) == "\xEF\xBB\xBF") pos_ = 3;
    std::vector<XmlElement> stack;
    bool have_root = false;
    XmlElement root;
    while (pos_ < s_.size()) {
      if (s_[pos_] != '<') {
        size_t start = pos_;
        std::string text;
        PW_TRY(Text(text));
        if (stack.empty()) {
          for (char c : text)
            if (!IsSpace(c)) return Err(start, "character data outside the root element");
        } else {
          PW_TRY(Account(start, text.size()));
          stack.back().text += text;
        }
        continue;
      }
      size_t start = pos_;
      if (Starts("<?")) {
        PW_TRY(SkipPast("?>", "processing instruction"));
      } else if (Starts("<!--")) {
        PW_TRY(SkipPast("-->", "comment"));
      } else if (Starts("<![CDATA[")) {
        if (stack.empty()) return Err(start, "CDATA section outside the root element");
        size_t body = pos_ + 9;
        size_t end = s_.find("]]>", body);
        if (end == std::string_view::npos) return Err(start, "unterminated CDATA section");
        PW_TRY(Account(start, end - body));
        stack.back().text.append(s_.substr(body, end - body));
        pos_ = end + 3;
      } else if (Starts("<!")) {
        return Err(start, "DOCTYPE and other declarations are not supported");
      } else if (Starts("</")) {
        pos_ += 2;
        std::string name = Name();
        if (name.empty()) return Err(start, "end tag without a name");
        SkipSpace();
        if (pos_ >= s_.size() || s_[pos_] != '>') return Err(pos_, "expected '>' in end tag");
        ++pos_;
        if (stack.empty()) return Err(start, "end tag </" + name + "> without a start tag");
        if (stack.back().name != name)
          return Err(start, "end tag </" + name + "> does not match <" + stack.back().name + ">");
        PW_TRY(Close(stack, root, have_root, start));
      } else {
        ++pos_;
        XmlElement e;
        e.offset = start;
        e.name = Name();
        if (e.name.empty()) return Err(start, "'<' not followed by an element name");
        bool self_closing = false;
        for (;;) {
          bool had_space = SkipSpace();
          if (pos_ >= s_.size()) return Err(start, "unterminated start tag <" + e.name + ">");
          char c = s_[pos_];
          if (c == '>') {
            ++pos_;
            break;
          }
          if (c == '/') {
            if (pos_ + 1 >= s_.size() || s_[pos_ + 1] != '>') return Err(pos_, "expected '/>'");
            pos_ += 2;
            self_closing = true;
            break;
          }
          if (!had_space)
            return Err(pos_, "expected whitespace before attribute in <" + e.name + ">");
          size_t apos = pos_;
          std::string key = Name();
          if (key.empty()) return Err(apos, "bad attribute name in <" + e.name + ">");
          SkipSpace();
          if (pos_ >= s_.size() || s_[pos_] != '=')
            return Err(pos_, "expected '=' after attribute " + key);
          ++pos_;
          SkipSpace();
          if (pos_ >= s_.size() || (s_[pos_] != '"' && s_[pos_] != '\''))
            return Err(pos_, "attribute " + key + " value is not quoted");
          char q = s_[pos_++];
          size_t vend = s_.find(q, pos_);
          if (vend == std::string_view::npos)
            return Err(apos, "unterminated value of attribute " + key);
          std::string value;
          PW_TRY(Decode(s_.substr(pos_, vend - pos_), pos_, value));
          pos_ = vend + 1;
          if (e.attribute(key))
            return Err(apos, "duplicate attribute " + key + " in <" + e.name + ">");
          if (e.attributes.size() >= kMaxXmlAttributes)
            return Err(apos, "more than " + std::to_string(kMaxXmlAttributes) + " attributes in <" +
                                 e.name + ">");
          PW_TRY(Account(apos, sizeof(e.attributes[0]) + key.size() + value.size()));
          e.attributes.emplace_back(std::move(key), std::move(value));
        }
        if (have_root && stack.empty()) return Err(start, "more than one root element");
        if (stack.size() >= kMaxXmlDepth)
          return Err(start, "elements nested deeper than " + std::to_string(kMaxXmlDepth));
        PW_TRY(Account(start, sizeof(XmlElement) + e.name.size()));
        ++elements_;
        stack.push_back(std::move(e));
        if (self_closing) PW_TRY(Close(stack, root, have_root, start));
      }
    }
    if (!stack.empty())
      return Err(stack.back().offset, "element <" + stack.back().name + "> is never closed");
    if (!have_root) return Err(0, "no root element");
    return root;
  }

 private:
  core::Status Account(size_t at, uint64_t bytes) {
    tree_ += bytes;
    if (tree_ > max_tree_)
      return Err(at, "the parsed XML would take more than " + std::to_string(max_tree_) +
                         " bytes of memory (" + std::to_string(elements_) +
                         " elements so far), this reader's limit");
    return core::Ok();
  }
  core::Error Err(size_t at, const std::string& what) {
    return core::Fail("XML byte ", std::to_string(at), ": ", what);
  }
  bool Starts(std::string_view p) const { return s_.substr(pos_, p.size()) == p; }
  bool SkipSpace() {
    size_t p = pos_;
    while (pos_ < s_.size() && IsSpace(s_[pos_])) ++pos_;
    return pos_ != p;
  }
  std::string Name() {
    size_t p = pos_;
    while (pos_ < s_.size() && IsNameChar(s_[pos_])) ++pos_;
    return std::string(s_.substr(p, pos_ - p));
  }
  core::Status SkipPast(std::string_view end, const char* what) {
    size_t e = s_.find(end, pos_ + 2);
    if (e == std::string_view::npos) return Err(pos_, std::string("unterminated ") + what);
    pos_ = e + end.size();
    return core::Ok();
  }
  core::Status Text(std::string& out) {
    size_t end = s_.find('<', pos_);
    if (end == std::string_view::npos) end = s_.size();
    PW_TRY(Decode(s_.substr(pos_, end - pos_), pos_, out));
    pos_ = end;
    return core::Ok();
  }
  core::Status Decode(std::string_view raw, size_t base, std::string& out) {
    for (size_t i = 0; i < raw.size(); ++i) {
      char c = raw[i];
      if (c == '\0') return Err(base + i, "NUL byte in the XML text");
      if (c != '&') {
        out += c;
        continue;
      }
      size_t semi = raw.find(';', i);
      if (semi == std::string_view::npos || semi - i > 12)
        return Err(base + i, "unterminated entity reference");
      std::string_view ent = raw.substr(i + 1, semi - i - 1);
      if (ent == "lt")
        out += '<';
      else if (ent == "gt")
        out += '>';
      else if (ent == "amp")
        out += '&';
      else if (ent == "quot")
        out += '"';
      else if (ent == "apos")
        out += '\'';
      else if (ent.size() >= 2 && ent[0] == '#') {
        uint32_t cp = 0;
        bool hex = ent[1] == 'x' || ent[1] == 'X';
        std::string_view digits = ent.substr(hex ? 2 : 1);
        if (digits.empty()) return Err(base + i, "empty character reference");
        for (char d : digits) {
          uint32_t v;
          if (d >= '0' && d <= '9')
            v = uint32_t(d - '0');
          else if (hex && d >= 'a' && d <= 'f')
            v = uint32_t(d - 'a' + 10);
          else if (hex && d >= 'A' && d <= 'F')
            v = uint32_t(d - 'A' + 10);
          else
            return Err(base + i, "bad character reference &" + std::string(ent) + ";");
          cp = cp * (hex ? 16 : 10) + v;
          if (cp > 0x10FFFF) return Err(base + i, "character reference beyond U+10FFFF");
        }
        if (cp == 0) return Err(base + i, "character reference to U+0000");
        AppendUtf8(out, cp);
      } else {
        return Err(base + i, "unknown entity &" + std::string(ent) + ";");
      }
      i = semi;
    }
    return core::Ok();
  }
  core::Status Close(std::vector<XmlElement>& stack, XmlElement& root, bool& have_root, size_t at) {
    XmlElement e = std::move(stack.back());
    stack.pop_back();
    if (stack.empty()) {
      if (have_root) return Err(at, "more than one root element");
      root = std::move(e);
      have_root = true;
    } else {
      stack.back().children.push_back(std::move(e));
    }
    return core::Ok();
  }

  std::string_view s_;
  size_t pos_ = 0;
  uint64_t max_tree_ = 0, tree_ = 0, elements_ = 0;
};

}  // namespace

core::Result<XmlElement> ParseXml(std::string_view text, uint64_t max_tree_bytes) {
  return Parser(text, max_tree_bytes).Run();
}

}  // namespace pw::io::e57
