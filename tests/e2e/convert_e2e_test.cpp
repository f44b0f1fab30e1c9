// End-to-end `pw-prep convert --json` (docs/tools/pw-prep.md): the real build/bin/pw-prep
// converts a two-scan PTX file to PLY and LAS; the JSON summary counts what was written, and the
// written file holds the PTX points (transformed, no-return points skipped).
#include <gtest/gtest.h>

#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include <nlohmann/json.hpp>

#include "io/reader.h"
#include "tools.h"

namespace pw::io {
namespace {

namespace fs = std::filesystem;

using ::pw::test::Slurp;

TEST(ConvertE2E, PtxToPlyAndLasWithJsonSummary) {
  const std::string dir =
      (fs::temp_directory_path() / ("pw-convert-e2e-" + std::to_string(::getpid()))).string();
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string prep = std::string(PW_BINARY_DIR) + "/bin/pw-prep";
  const std::string axes = "0 0 0\n1 0 0\n0 1 0\n0 0 1\n";
  {
    std::ofstream f(dir + "/two.ptx");
    f << "2\n2\n"
      << axes << "1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n"
      << "1 2 3 0.5\n0 0 0 0.5\n4 5 6 0.25\n7 8 9 1\n"
      << "1\n2\n"
      << axes << "0 1 0 0\n-1 0 0 0\n0 0 1 0\n10 20 30 1\n"
      << "1 0 0 0.1\n0 2 0 0.9\n";
  }
  for (const char* ext : {"ply", "las"}) {
    const std::string out = dir + "/two." + ext, js = dir + "/summary.json";
    ASSERT_EQ(std::system((prep + " convert " + dir + "/two.ptx -o " + out + " --json > " + js +
                           " 2> " + dir + "/err.txt")
                              .c_str()),
              0)
        << Slurp(dir + "/err.txt");
    const auto j = nlohmann::json::parse(Slurp(js));
    EXPECT_EQ(j["points"].get<uint64_t>(), 5u);
    EXPECT_EQ(j["skipped"].get<uint64_t>(), 1u);
    EXPECT_EQ(j["input_format"], "ptx");
    EXPECT_EQ(j["attributes"], "intensity,rowcol");
    auto back = ReadAll(out);
    ASSERT_TRUE(back.ok()) << back.error().message;
    ASSERT_EQ(back->size(), 5u);
    EXPECT_NEAR(back->position[3].x, 10, 1e-3);  // (1, 0, 0) turned onto y and moved
    EXPECT_NEAR(back->position[3].y, 21, 1e-3);
    EXPECT_NEAR(back->position[4].x, 8, 1e-3);
    EXPECT_NEAR(back->intensity[2], 1.0, 1e-4);
  }
  // A missing input: exit 1 and one line naming it.
  EXPECT_NE(std::system((prep + " convert " + dir + "/none.ptx -o " + dir +
                         "/x.ply --json > /dev/null 2> " + dir + "/err.txt")
                            .c_str()),
            0);
  const std::string err = Slurp(dir + "/err.txt");
  EXPECT_NE(err.find("none.ptx"), std::string::npos) << err;
  EXPECT_EQ(err.find('\n'), err.size() - 1) << err;
  fs::remove_all(dir);
}

}  // namespace
}  // namespace pw::io
