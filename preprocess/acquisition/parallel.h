// Work sharing for the simulation: an atomic work counter over [0, n) on a few threads, with a
// progress tick from the calling thread.
#pragma once

#include <algorithm>
#include <atomic>
#include <cstdint>
#include <functional>
#include <thread>
#include <vector>

namespace pw::prep::sim {

// 0: hardware concurrency (at most 16); otherwise the request (at most 64).
inline int ThreadCount(int requested) {
  if (requested > 0) return std::min(requested, 64);
  unsigned h = std::thread::hardware_concurrency();
  return int(std::clamp(h ? h : 1u, 1u, 16u));
}

// Runs body(i) for i in [0, n) on `threads` threads (atomic work counter), calling `tick`
// with the number done from the calling thread.
inline void ParallelFor(int n, int threads, const std::function<void(int)>& body,
                        const std::function<void(uint64_t)>& tick) {
  std::atomic<int> next{0};
  std::atomic<uint64_t> done{0};
  auto work = [&](bool report) {
    for (int i; (i = next.fetch_add(1)) < n;) {
      body(i);
      uint64_t d = done.fetch_add(1) + 1;
      if (report && tick) tick(d);
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < std::min(threads, n); ++t) pool.emplace_back(work, false);
  work(true);
  for (auto& t : pool) t.join();
  if (tick) tick(done.load());
}

}  // namespace pw::prep::sim
