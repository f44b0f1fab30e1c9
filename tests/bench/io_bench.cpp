// Reading and writing throughput of the PLY (binary and ASCII) and LAS paths of pw::io, in
// points per second, on generated points (and on ../shared/data/autzen-las when present).
// Usage: io_bench [--points N] [--json]; prints one line per measurement.
#include <unistd.h>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "io/reader.h"
#include "io/writer.h"

namespace {

using Clock = std::chrono::steady_clock;
using pw::io::PointChunk;

struct Row {
  std::string what;
  uint64_t points;
  double seconds;
};

PointChunk Generate(size_t n, size_t first, uint32_t attrs) {
  PointChunk c;
  c.attributes = attrs;
  c.reserve(n);
  for (size_t k = 0; k < n; ++k) {
    size_t i = first + k;
    c.position.push_back({500000.0 + (i % 1000) * 0.01, 5000000.0 + (i / 1000 % 1000) * 0.01,
                          100.0 + (i / 1000000) * 0.01});
    if (attrs & pw::io::kIntensity) c.intensity.push_back(static_cast<float>(i % 256) / 255.f);
    if (attrs & pw::io::kColor)
      c.color.push_back(
          {static_cast<uint16_t>(i), static_cast<uint16_t>(i * 3), static_cast<uint16_t>(i * 7)});
  }
  return c;
}

bool WriteFile(const std::string& path, uint64_t n, uint32_t attrs, bool ascii,
               std::vector<Row>& rows, const std::string& label) {
  pw::io::WriterOptions o;
  o.attributes = attrs;
  o.ascii = ascii;
  auto t0 = Clock::now();
  auto w = pw::io::CreatePointWriter(path, o);
  if (!w.ok()) {
    std::fprintf(stderr, "io_bench: %s\n", w.error().message.c_str());
    return false;
  }
  constexpr size_t kChunk = 1 << 18;
  for (uint64_t done = 0; done < n; done += kChunk) {
    PointChunk c = Generate(static_cast<size_t>(std::min<uint64_t>(kChunk, n - done)), done, attrs);
    auto st = (*w)->Write(c);
    if (!st.ok()) {
      std::fprintf(stderr, "io_bench: %s\n", st.error().message.c_str());
      return false;
    }
  }
  auto st = (*w)->Close();
  if (!st.ok()) {
    std::fprintf(stderr, "io_bench: %s\n", st.error().message.c_str());
    return false;
  }
  rows.push_back({"write " + label, n, std::chrono::duration<double>(Clock::now() - t0).count()});
  return true;
}

bool ReadFile(const std::string& path, std::vector<Row>& rows, const std::string& label) {
  auto t0 = Clock::now();
  auto r = pw::io::OpenPointReader(path);
  if (!r.ok()) {
    std::fprintf(stderr, "io_bench: %s\n", r.error().message.c_str());
    return false;
  }
  PointChunk c;
  uint64_t total = 0;
  double sink = 0;
  while (true) {
    auto n = (*r)->Read(c, 1 << 16);
    if (!n.ok()) {
      std::fprintf(stderr, "io_bench: %s\n", n.error().message.c_str());
      return false;
    }
    if (*n == 0) break;
    total += *n;
    sink += c.position[0].x;
  }
  double secs = std::chrono::duration<double>(Clock::now() - t0).count();
  if (sink == -1) std::puts("");  // keeps the loop from being optimised away
  rows.push_back({"read " + label, total, secs});
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  uint64_t n = 5000000;
  bool json = false;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--points") && i + 1 < argc) {
      n = std::strtoull(argv[++i], nullptr, 10);
    } else if (!std::strcmp(argv[i], "--json")) {
      json = true;
    } else if (!std::strcmp(argv[i], "--help")) {
      std::puts("io_bench [--points N] [--json]: PLY/LAS read and write throughput (points/s)");
      return 0;
    } else {
      std::fprintf(stderr, "io_bench: unknown argument %s\n", argv[i]);
      return 2;
    }
  }
  auto dir = std::filesystem::temp_directory_path() / ("pw_io_bench_" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  std::vector<Row> rows;
  uint32_t attrs = pw::io::kIntensity | pw::io::kColor;
  std::string ply = (dir / "b.ply").string(), las = (dir / "b.las").string(),
              txt = (dir / "a.ply").string();
  bool ok =
      WriteFile(ply, n, attrs, false, rows, "ply binary") && ReadFile(ply, rows, "ply binary") &&
      WriteFile(las, n, attrs, false, rows, "las 1.4 fmt 7") &&
      ReadFile(las, rows, "las 1.4 fmt 7") &&
      WriteFile(txt, n / 5, attrs, true, rows, "ply ascii") && ReadFile(txt, rows, "ply ascii");
  std::string autzen = std::string(PW_SOURCE_DIR) + "/../shared/data/autzen-las/autzen_trim.las";
  if (ok && std::filesystem::exists(autzen))
    ok = ReadFile(autzen, rows, "autzen_trim.las (1.2 fmt 3)");
  std::filesystem::remove_all(dir);
  if (!ok) return 1;
  if (json) std::printf("[");
  for (size_t i = 0; i < rows.size(); ++i) {
    const Row& r = rows[i];
    double rate = r.points / r.seconds;
    if (json) {
      std::printf(
          "%s{\"what\": \"%s\", \"points\": %llu, \"seconds\": %.4f, \"points_per_s\": %.0f}",
          i ? ", " : "", r.what.c_str(), static_cast<unsigned long long>(r.points), r.seconds,
          rate);
    } else {
      std::printf("%-32s %12llu points  %8.3f s  %8.2f M points/s\n", r.what.c_str(),
                  static_cast<unsigned long long>(r.points), r.seconds, rate / 1e6);
    }
  }
  if (json) std::printf("]\n");
  return 0;
}
