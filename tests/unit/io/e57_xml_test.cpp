#include <gtest/gtest.h>

#include <string>

#include "io/e57_pages.h"
#include "io/e57_xml.h"

namespace pw::io::e57 {
namespace {

TEST(E57Crc, MatchesTheCastagnoliCheckValue) {
  const std::string s = "123456789";
  EXPECT_EQ(Crc32c(reinterpret_cast<const uint8_t*>(s.data()), s.size()), 0xE3069283u);
  std::string longer(1020, '\0');
  for (size_t i = 0; i < longer.size(); ++i) longer[i] = char(i * 7 + 3);
  // Bitwise reference for the sliced implementation.
  uint32_t c = 0xFFFFFFFFu;
  for (char ch : longer) {
    c ^= uint8_t(ch);
    for (int k = 0; k < 8; ++k) c = (c & 1) ? (c >> 1) ^ 0x82F63B78u : c >> 1;
  }
  EXPECT_EQ(Crc32c(reinterpret_cast<const uint8_t*>(longer.data()), longer.size()), ~c);
}

TEST(E57Pages, LogicalPhysicalTranslation) {
  EXPECT_EQ(LogicalToPhysical(0), 0u);
  EXPECT_EQ(LogicalToPhysical(1019), 1019u);
  EXPECT_EQ(LogicalToPhysical(1020), 1024u);
  EXPECT_EQ(LogicalToPhysical(2041), 2049u);
  uint64_t l = 0;
  EXPECT_TRUE(PhysicalToLogical(1024, &l));
  EXPECT_EQ(l, 1020u);
  EXPECT_FALSE(PhysicalToLogical(1020, &l));  // a checksum byte
  EXPECT_FALSE(PhysicalToLogical(2047, &l));
  for (uint64_t x : {0ull, 5ull, 1019ull, 1020ull, 123456ull}) {
    ASSERT_TRUE(PhysicalToLogical(LogicalToPhysical(x), &l));
    EXPECT_EQ(l, x);
  }
}

TEST(E57Xml, ParsesElementsAttributesTextCdataAndEntities) {
  auto r = ParseXml(
      "<?xml version=\"1.0\"?>\n<!-- c -->\n<root a=\"1\" b='x&amp;y'>\n"
      "  <child type=\"Float\">1.5e+000</child>\n"
      "  <s><![CDATA[<raw> & ]]>&lt;&#65;&#x42;</s>\n"
      "  <nor:n/>\n</root>\n");
  ASSERT_TRUE(r.ok()) << r.error().message;
  const XmlElement& root = *r;
  EXPECT_EQ(root.name, "root");
  ASSERT_NE(root.attribute("b"), nullptr);
  EXPECT_EQ(*root.attribute("b"), "x&y");
  ASSERT_EQ(root.children.size(), 3u);
  EXPECT_EQ(root.child("child")->text, "1.5e+000");
  EXPECT_EQ(root.child("s")->text, "<raw> & <AB");
  EXPECT_EQ(root.children[2].local_name(), "n");
  EXPECT_EQ(root.children[2].name, "nor:n");
}

TEST(E57Xml, RejectsMalformedDocumentsWithTheOffset) {
  struct Case {
    const char* xml;
    const char* what;
  };
  const Case cases[] = {
      {"<a><b></a>", "does not match"},
      {"<a>", "never closed"},
      {"<a/><b/>", "more than one root"},
      {"<a x=1/>", "not quoted"},
      {"<a>&bogus;</a>", "unknown entity"},
      {"<!DOCTYPE a><a/>", "DOCTYPE"},
      {"", "no root"},
      {"text<a/>", "outside the root"},
      {"<a><![CDATA[x</a>", "unterminated CDATA"},
      {"<a x=\"1\" x=\"2\"/>", "duplicate attribute"},
  };
  for (const auto& c : cases) {
    auto r = ParseXml(c.xml);
    ASSERT_FALSE(r.ok()) << c.xml;
    EXPECT_NE(r.error().message.find(c.what), std::string::npos) << r.error().message;
    EXPECT_EQ(r.error().message.rfind("XML byte ", 0), 0u) << r.error().message;
  }
  EXPECT_NE(ParseXml("<a><b></a>").error().message.find("byte 6"), std::string::npos);
}

TEST(E57Xml, LimitsNestingDepth) {
  std::string deep;
  for (size_t i = 0; i < kMaxXmlDepth + 1; ++i) deep += "<a>";
  for (size_t i = 0; i < kMaxXmlDepth + 1; ++i) deep += "</a>";
  auto r = ParseXml(deep);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("nested deeper"), std::string::npos);
  std::string ok;
  for (size_t i = 0; i < kMaxXmlDepth; ++i) ok += "<a>";
  for (size_t i = 0; i < kMaxXmlDepth; ++i) ok += "</a>";
  EXPECT_TRUE(ParseXml(ok).ok());
}

// Four bytes of "<a/>" become a whole element: the tree's memory is bounded and accounted,
// not the text's length. 100000 empty elements (400 KB of text) need about 12 MB of tree.
TEST(E57Xml, BoundsTheMemoryOfTheParsedTree) {
  std::string many = "<e57Root>";
  for (int i = 0; i < 100000; ++i) many += "<a/>";
  many += "</e57Root>";
  auto r = ParseXml(many, 4u << 20);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("this reader's limit"), std::string::npos) << r.error().message;
  EXPECT_NE(r.error().message.find("XML byte"), std::string::npos) << r.error().message;
  EXPECT_EQ(r.error().message.find('\n'), std::string::npos);
  auto fits = ParseXml(many, 64u << 20);
  ASSERT_TRUE(fits.ok()) << fits.error().message;
  EXPECT_EQ(fits->children.size(), 100000u);
  // Attributes and text count as well.
  std::string attrs = "<e57Root>";
  for (int i = 0; i < 2000; ++i)
    attrs += "<a k=\"" + std::string(1000, 'v') + "\">" + std::string(1000, 't') + "</a>";
  attrs += "</e57Root>";
  EXPECT_FALSE(ParseXml(attrs, 2u << 20).ok());
  EXPECT_TRUE(ParseXml(attrs, 8u << 20).ok());
  // The default limit is the documented one.
  EXPECT_EQ(kMaxXmlTreeBytes, uint64_t(512) << 20);
}

}  // namespace
}  // namespace pw::io::e57
