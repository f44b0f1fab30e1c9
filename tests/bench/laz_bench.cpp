// LAZ decoding throughput (not run by ctest; tests/bench/laz_bench.sh runs it and writes
// docs/benchmarks-laz.md): laz_bench FILE... [--repeat N] [--threads N] [--make-format1 IN.laz
// OUT.laz] For each file: median wall time of N full decodes of the point records (LasRecordReader)
// and of N full reads through the PointReader (positions, intensity, colour), one thread, as JSON
// lines. --make-format1 writes IN's records without colour as point format 1 with pw::io's LAZ
// writer (compressor 2) and reports the encoding time; --dump writes IN's decoded records.
// --threads N: chunks decoded on N threads (LazDecoder::SetThreads; default 1). With more than
// one thread the CPU columns are the process's CPU time (all threads), not the main thread's.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <string>
#include <vector>

#include "io/laz.h"
#include "io/reader.h"

namespace {

using Clock = std::chrono::steady_clock;

// CPU time of this thread (the machine's cores are shared: wall time mostly measures the load).
double CpuSeconds() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return t.tv_sec + t.tv_nsec * 1e-9;
}

int g_threads = 1;

double ProcessCpuSeconds() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return t.tv_sec + t.tv_nsec * 1e-9;
}

double Cpu() { return g_threads > 1 ? ProcessCpuSeconds() : CpuSeconds(); }

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

int Fail(const std::string& m) {
  std::fprintf(stderr, "laz_bench: %s\n", m.c_str());
  return 1;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace pw::io;
  int repeat = 5;
  std::vector<std::string> files;
  std::string f1_in, f1_out, dump_in, dump_out;
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    if (a == "--repeat" && i + 1 < argc) {
      repeat = std::max(1, std::atoi(argv[++i]));
    } else if (a == "--threads" && i + 1 < argc) {
      g_threads = std::max(1, std::atoi(argv[++i]));
    } else if (a == "--make-format1" && i + 2 < argc) {
      f1_in = argv[++i];
      f1_out = argv[++i];
    } else if (a == "--dump" && i + 2 < argc) {
      dump_in = argv[++i];
      dump_out = argv[++i];
    } else if (a == "--help" || a == "-h") {
      std::printf(
          "usage: laz_bench FILE... [--repeat N] [--make-format1 IN.laz OUT.laz] "
          "[--dump IN OUT.bin]\n");
      return 0;
    } else {
      files.push_back(a);
    }
  }
  LazDecoder::SetThreads(g_threads);
  if (!f1_in.empty()) {
    auto src = Source::OpenFile(f1_in);
    if (!src.ok()) return Fail(src.error().message);
    auto r = OpenLasRecordReader(std::move(*src));
    if (!r.ok()) return Fail(r.error().message);
    LasRecordInfo in = (*r)->record_info();
    if (in.point_format != 3) return Fail(f1_in + ": --make-format1 needs point format 3");
    std::vector<uint8_t> all(in.points * in.record_length);
    auto n = (*r)->ReadRecords(all.data(), in.points);
    if (!n.ok()) return Fail(n.error().message);
    std::vector<uint8_t> f1(in.points * 28);
    for (uint64_t i = 0; i < in.points; ++i)
      std::memcpy(f1.data() + i * 28, all.data() + i * in.record_length, 28);
    LasRecordInfo out = in;
    out.point_format = 1;
    out.record_length = 28;
    auto t0 = Clock::now();
    auto st = WriteLazFile(f1_out, out, f1.data(), in.points);
    double s = std::chrono::duration<double>(Clock::now() - t0).count();
    if (!st.ok()) return Fail(st.error().message);
    std::printf("{\"encode\": \"%s\", \"points\": %llu, \"seconds\": %.6f}\n", f1_out.c_str(),
                (unsigned long long)in.points, s);
  }
  if (!dump_in.empty()) {  // the decoded records, for comparing with another decoder
    auto src = Source::OpenFile(dump_in);
    if (!src.ok()) return Fail(src.error().message);
    auto r = OpenLasRecordReader(std::move(*src));
    if (!r.ok()) return Fail(r.error().message);
    const auto& info = (*r)->record_info();
    std::vector<uint8_t> all(info.points * info.record_length);
    auto n = (*r)->ReadRecords(all.data(), info.points);
    if (!n.ok()) return Fail(n.error().message);
    std::FILE* f = std::fopen(dump_out.c_str(), "wb");
    if (!f || std::fwrite(all.data(), 1, all.size(), f) != all.size()) return Fail(dump_out);
    std::fclose(f);
  }
  for (const auto& f : files) {
    std::vector<double> rec_s, pts_s, rec_cpu, pts_cpu;
    uint64_t points = 0;
    int fmt = 0;
    bool compressed = false;
    for (int k = 0; k < repeat; ++k) {
      auto src = Source::OpenFile(f);
      if (!src.ok()) return Fail(src.error().message);
      auto t0 = Clock::now();
      double c0 = Cpu();
      auto r = OpenLasRecordReader(std::move(*src));
      if (!r.ok()) return Fail(r.error().message);
      const auto& info = (*r)->record_info();
      points = info.points;
      fmt = info.point_format;
      compressed = info.compressed;
      std::vector<uint8_t> buf(65536 * info.record_length);
      uint64_t got = 0;
      while (true) {
        auto n = (*r)->ReadRecords(buf.data(), 65536);
        if (!n.ok()) return Fail(n.error().message);
        if (*n == 0) break;
        got += *n;
      }
      rec_s.push_back(std::chrono::duration<double>(Clock::now() - t0).count());
      rec_cpu.push_back(Cpu() - c0);
      if (got != points) return Fail(f + ": short read");
      t0 = Clock::now();
      c0 = Cpu();
      auto pr = OpenPointReader(f);
      if (!pr.ok()) return Fail(pr.error().message);
      PointChunk c;
      got = 0;
      while (true) {
        auto n = (*pr)->Read(c, 65536);
        if (!n.ok()) return Fail(n.error().message);
        if (*n == 0) break;
        got += *n;
      }
      pts_s.push_back(std::chrono::duration<double>(Clock::now() - t0).count());
      pts_cpu.push_back(Cpu() - c0);
    }
    double a = Median(rec_s), b = Median(pts_s), ac = Median(rec_cpu), bc = Median(pts_cpu);
    std::printf(
        "{\"file\": \"%s\", \"threads\": %d, \"format\": %d, \"compressed\": %s, \"points\": %llu, "
        "\"repeat\": %d, "
        "\"records_seconds\": %.6f, \"records_cpu\": %.6f, \"points_seconds\": %.6f, "
        "\"points_cpu\": %.6f}\n",
        f.c_str(), g_threads, fmt, compressed ? "true" : "false", (unsigned long long)points,
        repeat, a, ac, b, bc);
  }
  return 0;
}
