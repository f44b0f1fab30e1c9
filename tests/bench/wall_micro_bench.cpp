// Costs that the wall pays per frame besides rendering: decoding the view, resolving a tile's
// frustum, encoding the statistics of a 16-tile wall.
#include <benchmark/benchmark.h>

#include "net/messages.h"
#include "wall/wall_config.h"

namespace {

void BM_DecodeView(benchmark::State& st) {
  auto b = pw::net::Encode(pw::net::ViewMessage{1, 2, pw::core::View{}});
  for (auto _ : st) benchmark::DoNotOptimize(pw::net::Decode(b.data(), b.size(), "bench"));
}
BENCHMARK(BM_DecodeView);

void BM_EncodeDecodeStats16(benchmark::State& st) {
  pw::net::StatsMessage s;
  for (uint32_t r = 0; r < 16; ++r) {
    pw::net::TileStats t;
    t.rank = r;
    t.view_seq = 5;
    t.render_ms = 10.0;
    t.points_drawn = 1000;
    s.tiles.push_back(t);
  }
  for (auto _ : st) {
    auto b = pw::net::Encode(s);
    benchmark::DoNotOptimize(pw::net::Decode(b.data(), b.size(), "bench"));
  }
}
BENCHMARK(BM_EncodeDecodeStats16);

void BM_ResolveTileView16(benchmark::State& st) {
  pw::wall::WallConfig c;
  c.geometry = {4, 4, 1024, 768, 40, 30};
  for (int r = 0; r < 16; ++r) {
    pw::wall::TileConfig t;
    t.rank = r;
    t.column = r % 4;
    t.row = r / 4;
    c.tiles.push_back(t);
  }
  pw::core::View v;
  for (auto _ : st)
    for (int r = 0; r < 16; ++r) benchmark::DoNotOptimize(pw::wall::ResolveTileView(c, v, r));
}
BENCHMARK(BM_ResolveTileView16);

}  // namespace

BENCHMARK_MAIN();
