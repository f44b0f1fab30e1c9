// Node cache and look-ahead: byte budget, LRU order, no prefetch while a fetch is pending, the
// per-frame prefetch budget, cancellation without leaks, errors, prediction.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <mutex>
#include <numbers>
#include <random>
#include <span>
#include <thread>

#include "cache/look_ahead.h"
#include "cache/node_cache.h"

namespace pw::cache {
namespace {

using namespace std::chrono_literals;

std::atomic<int64_t> g_live{0};

// A node's data with a live-object count, so leaks show.
NodeData MakeData(int32_t node, uint64_t bytes) {
  auto* p = new octree::NodePoints;
  p->origin = {double(node), 0, 0};
  ++g_live;
  NodeData d;
  d.points = std::shared_ptr<const octree::NodePoints>(p, [](const octree::NodePoints* q) {
    --g_live;
    delete q;
  });
  d.bytes = bytes;
  return d;
}

TEST(NodeCache, NeverAboveItsByteBudget) {
  CacheOptions o;
  o.capacity_bytes = 10000;
  o.fetch_threads = 2;
  o.prefetch_threads = 1;
  o.prefetch_bytes_per_frame = 5000;
  auto size_of = [](int32_t n) { return uint64_t(100 + (n * 7919) % 2900); };
  NodeCache c(
      o, [&](int32_t n, LoadKind) -> core::Result<NodeData> { return MakeData(n, size_of(n)); });
  std::mt19937 rng(4);
  std::uniform_int_distribution<int32_t> pick(0, 499);
  for (int frame = 0; frame < 200; ++frame) {
    c.BeginFrame();
    std::vector<int32_t> want, pre;
    for (int i = 0; i < 12; ++i) want.push_back(pick(rng));
    for (int i = 0; i < 6; ++i) pre.push_back(pick(rng));
    c.RequestFrame(want);
    c.SetPrefetch(pre);
    for (int32_t n : want) (void)c.Get(n);
    CacheStats s = c.stats();
    ASSERT_LE(s.resident_bytes, o.capacity_bytes);
    ASSERT_LE(s.peak_resident_bytes, o.capacity_bytes);
  }
  c.Drain();
  CacheStats s = c.stats();
  EXPECT_LE(s.peak_resident_bytes, o.capacity_bytes);
  EXPECT_GT(s.evictions, 0u);
  EXPECT_GT(s.peak_resident_bytes, o.capacity_bytes / 2);  // it did fill up
  // A node larger than the whole cache is handed out but never cached.
  NodeCache c2(o,
               [&](int32_t n, LoadKind) -> core::Result<NodeData> { return MakeData(n, 20000); });
  auto big = c2.Wait(7);
  ASSERT_TRUE(big.ok());
  EXPECT_TRUE(*big);
  EXPECT_FALSE(c2.Resident(7));
  EXPECT_EQ(c2.stats().resident_bytes, 0u);
  EXPECT_EQ(c2.stats().uncacheable, 1u);
}

TEST(NodeCache, EvictsLeastRecentlyUsed) {
  CacheOptions o;
  o.capacity_bytes = 300;
  o.fetch_threads = 1;
  o.prefetch_threads = 0;
  NodeCache c(o, [](int32_t n, LoadKind) -> core::Result<NodeData> { return MakeData(n, 100); });
  for (int32_t n : {1, 2, 3}) ASSERT_TRUE(c.Wait(n).ok());
  EXPECT_EQ(c.LruOrder(), (std::vector<int32_t>{3, 2, 1}));
  ASSERT_TRUE(c.Get(1));
  EXPECT_EQ(c.LruOrder(), (std::vector<int32_t>{1, 3, 2}));
  ASSERT_TRUE(c.Wait(4).ok());  // evicts 2, the least recently used
  EXPECT_EQ(c.LruOrder(), (std::vector<int32_t>{4, 1, 3}));
  EXPECT_FALSE(c.Resident(2));
  ASSERT_TRUE(c.Get(3));
  ASSERT_TRUE(c.Wait(5).ok());  // evicts 1
  EXPECT_EQ(c.LruOrder(), (std::vector<int32_t>{5, 3, 4}));
  EXPECT_EQ(c.stats().evictions, 2u);
  // A miss queues a fetch; the node arrives without blocking the caller.
  EXPECT_FALSE(c.Get(9));
  c.Drain();
  EXPECT_TRUE(c.Get(9));
}

TEST(NodeCache, NoPrefetchWhileAFetchIsPending) {
  CacheOptions o;
  o.capacity_bytes = 1 << 20;
  o.fetch_threads = 1;
  o.prefetch_threads = 2;
  std::mutex m;
  std::condition_variable cv;
  bool release = false, fetch_started = false, fetch_done = false;
  std::atomic<int> prefetch_starts{0}, violations{0};
  NodeCache c(o, [&](int32_t n, LoadKind k) -> core::Result<NodeData> {
    std::unique_lock<std::mutex> lk(m);
    if (k == LoadKind::kFetch) {
      fetch_started = true;
      cv.notify_all();
      cv.wait(lk, [&] { return release; });
      fetch_done = n == 2 ? true : fetch_done;
    } else {
      ++prefetch_starts;
      if (!fetch_done) ++violations;
    }
    return MakeData(n, 10);
  });
  // Two fetches (one loading, one queued) and a prefetch list.
  std::vector<int32_t> fetch{1, 2};
  c.RequestFrame(fetch);
  {
    std::unique_lock<std::mutex> lk(m);
    cv.wait(lk, [&] { return fetch_started; });
  }
  std::vector<int32_t> pre{10, 11, 12, 13};
  c.SetPrefetch(pre);
  c.BeginFrame();
  std::this_thread::sleep_for(150ms);
  EXPECT_EQ(prefetch_starts.load(), 0);
  {
    std::lock_guard<std::mutex> lk(m);
    release = true;
  }
  cv.notify_all();
  c.Drain();
  EXPECT_EQ(prefetch_starts.load(), 4);  // they ran once the fetches were done
  EXPECT_EQ(violations.load(), 0);
  EXPECT_EQ(c.stats().prefetched, 4u);
  EXPECT_TRUE(c.Get(12));
  EXPECT_EQ(c.stats().prefetch_hits, 1u);
  EXPECT_TRUE(c.Get(12));
  EXPECT_EQ(c.stats().prefetch_hits, 1u);  // counted on first use only
}

TEST(NodeCache, PrefetchStaysWithinThePerFrameBudget) {
  CacheOptions o;
  o.capacity_bytes = 1 << 20;
  o.fetch_threads = 1;
  o.prefetch_threads = 1;
  o.prefetch_bytes_per_frame = 300;
  NodeCache c(o, [](int32_t n, LoadKind) -> core::Result<NodeData> { return MakeData(n, 100); });
  std::vector<int32_t> pre;
  for (int i = 0; i < 20; ++i) pre.push_back(100 + i);
  c.BeginFrame();
  c.SetPrefetch(pre);
  c.Drain();
  EXPECT_EQ(c.stats().prefetched, 3u);
  c.BeginFrame();
  c.Drain();
  EXPECT_EQ(c.stats().prefetched, 6u);
  EXPECT_EQ(c.stats().queued_prefetches, 14u);
}

TEST(NodeCache, CancelledRequestsDoNotLeak) {
  g_live = 0;
  {
    CacheOptions o;
    o.capacity_bytes = 1000;  // ten nodes
    o.fetch_threads = 2;
    o.prefetch_threads = 1;
    std::atomic<int> loads{0};
    NodeCache c(o, [&](int32_t n, LoadKind) -> core::Result<NodeData> {
      std::this_thread::sleep_for(1ms);
      ++loads;
      return MakeData(n, 100);
    });
    std::vector<int32_t> a, b, p;
    for (int i = 0; i < 100; ++i) {
      a.push_back(i);
      b.push_back(1000 + i);
      p.push_back(2000 + i);
    }
    c.RequestFrame(a);
    c.SetPrefetch(p);
    std::this_thread::sleep_for(5ms);
    c.RequestFrame(b);  // most of frame a's fetches are cancelled
    c.CancelAll();
    c.Drain();
    CacheStats s = c.stats();
    EXPECT_EQ(s.queued_fetches, 0u);
    EXPECT_EQ(s.queued_prefetches, 0u);
    EXPECT_EQ(s.in_flight, 0u);
    EXPECT_GT(s.cancelled, 100u);
    EXPECT_EQ(s.cancelled + s.fetched + s.prefetched, 300u);
    EXPECT_EQ(uint64_t(loads.load()), s.fetched + s.prefetched);
    EXPECT_LE(int64_t(s.resident_nodes), 10);
    EXPECT_EQ(g_live.load(), int64_t(s.resident_nodes));  // evicted data was freed
    // Destroying with work queued and loading must neither hang nor leak.
    c.RequestFrame(a);
    c.SetPrefetch(p);
  }
  EXPECT_EQ(g_live.load(), 0);
}

TEST(NodeCache, FailedNodesReportTheirErrorOnce) {
  CacheOptions o;
  o.max_load_attempts = 1;  // no retry: the first failure is final
  std::atomic<int> calls{0};
  NodeCache c(o, [&](int32_t n, LoadKind) -> core::Result<NodeData> {
    ++calls;
    if (n == 3) return core::Fail("model/data.bin: node 3: checksum mismatch");
    return MakeData(n, 10);
  });
  auto r = c.Wait(3);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().message, "model/data.bin: node 3: checksum mismatch");
  EXPECT_FALSE(c.Get(3));
  c.Drain();
  EXPECT_FALSE(c.Wait(3).ok());
  EXPECT_EQ(calls.load(), 1);
  EXPECT_EQ(c.stats().errors, 1u);
  EXPECT_EQ(c.error(3), "model/data.bin: node 3: checksum mismatch");
  EXPECT_EQ(c.stats().gave_up, 1u);
}

// A read that fails (an injected I/O error) is retried after its backoff when the node is asked
// for again, counted, and the node loads once the read works; it is not lost for the session.
TEST(NodeCache, FailedLoadIsRetriedWithBackoffAndCounted) {
  CacheOptions o;
  o.retry_backoff = 200ms;  // long enough for the immediate re-requests below on a busy machine
  o.max_load_attempts = 4;
  std::atomic<int> calls{0};
  std::atomic<int> fail_left{2};
  NodeCache c(o, [&](int32_t n, LoadKind) -> core::Result<NodeData> {
    ++calls;
    if (n == 5 && fail_left.fetch_sub(1) > 0)
      return core::Fail("model/data-0.bin: node 5: read failed: Input/output error");
    return MakeData(n, 10);
  });
  EXPECT_FALSE(c.Get(5));
  c.Drain();
  EXPECT_EQ(calls.load(), 1);
  EXPECT_EQ(c.stats().errors, 1u);
  EXPECT_EQ(c.error(5), "");  // not given up: no frame error
  // Within the backoff a request does not touch the disk again.
  EXPECT_FALSE(c.Get(5));
  c.Drain();
  EXPECT_EQ(calls.load(), 1);
  // After it, the request retries (and fails again, with a doubled backoff).
  std::this_thread::sleep_for(250ms);
  EXPECT_FALSE(c.Get(5));
  c.Drain();
  EXPECT_EQ(calls.load(), 2);
  std::this_thread::sleep_for(50ms);  // 50 of the 400 ms
  c.RequestFrame(std::vector<int32_t>{5});
  c.Drain();
  EXPECT_EQ(calls.load(), 2);
  std::this_thread::sleep_for(400ms);
  c.RequestFrame(std::vector<int32_t>{5});
  c.Drain();
  EXPECT_EQ(calls.load(), 3);
  ASSERT_TRUE(c.Get(5));
  auto st = c.stats();
  EXPECT_EQ(st.errors, 2u);
  EXPECT_EQ(st.retries, 2u);
  EXPECT_EQ(st.recovered, 1u);
  EXPECT_EQ(st.gave_up, 0u);
  EXPECT_EQ(c.error(5), "");

  // A node that never loads is tried max_load_attempts times in all, then reported; Wait
  // retries through the backoffs itself (200 + 400 + 800 ms).
  std::atomic<int> bad_calls{0};
  NodeCache d(o, [&](int32_t n, LoadKind) -> core::Result<NodeData> {
    if (n == 7) {
      ++bad_calls;
      return core::Fail("model/data-0.bin: node 7: checksum mismatch");
    }
    return MakeData(n, 10);
  });
  auto t0 = std::chrono::steady_clock::now();
  auto r = d.Wait(7);
  ASSERT_FALSE(r.ok());
  EXPECT_GE(std::chrono::steady_clock::now() - t0, 1400ms);
  EXPECT_EQ(r.error().message, "model/data-0.bin: node 7: checksum mismatch");
  EXPECT_EQ(bad_calls.load(), 4);
  std::this_thread::sleep_for(1700ms);  // past any backoff: given up all the same
  EXPECT_FALSE(d.Get(7));
  EXPECT_FALSE(d.Wait(7).ok());
  d.Drain();
  EXPECT_EQ(bad_calls.load(), 4);
  EXPECT_EQ(d.stats().errors, 4u);
  EXPECT_EQ(d.stats().retries, 3u);
  EXPECT_EQ(d.stats().gave_up, 1u);
  EXPECT_EQ(d.error(7), "model/data-0.bin: node 7: checksum mismatch");
}

core::View ViewAt(core::Vec3d p, double yaw) {
  core::View v;
  v.position = p;
  v.orientation = core::FromAxisAngle({0, 0, 1}, yaw);
  return v;
}

// A node of `n` points whose point k sits at x = k: a prefix loader that appends points
// [have, points) to `have` and records every call.
struct PrefixCall {
  uint64_t from = 0, to = 0;
};
PrefixLoader CountingLoader(uint64_t n, std::vector<PrefixCall>& calls, std::mutex& mu) {
  return [n, &calls, &mu](int32_t, const NodeData* have, uint64_t points,
                          LoadKind) -> core::Result<NodeData> {
    const uint64_t from = have ? have->points->size() : 0;
    const uint64_t to = std::max(from, std::min(points, n));
    auto p = std::make_shared<octree::NodePoints>();
    if (have) *p = *have->points;
    for (uint64_t k = from; k < to; ++k) p->local.push_back({float(k), 0, 0});
    {
      std::lock_guard<std::mutex> lk(mu);
      calls.push_back({from, to});
    }
    NodeData d;
    d.bytes = 16 * to;
    d.disk_bytes = 10 * (to - from);
    d.complete = to == n;
    d.points = std::move(p);
    return d;
  };
}

TEST(NodeCache, PrefixIsReadAndGrownWhenMorePointsAreWanted) {
  CacheOptions o;
  o.capacity_bytes = 1 << 20;
  o.prefetch_threads = 0;
  std::vector<PrefixCall> calls;
  std::mutex mu;
  NodeCache c(o, CountingLoader(1000, calls, mu));
  EXPECT_EQ(c.Get(5, 100), nullptr);
  c.Drain();
  auto p = c.Get(5, 100);
  ASSERT_NE(p, nullptr);
  EXPECT_EQ(p->size(), 100u);
  EXPECT_EQ(c.stats().hits, 1u);
  EXPECT_EQ(c.stats().resident_bytes, 1600u);
  // Fewer points than resident: a hit, nothing loaded.
  EXPECT_EQ(c.Get(5, 50)->size(), 100u);
  // More: the resident prefix now (a partial hit), and a grow is queued.
  auto short_one = c.Get(5, 400);
  ASSERT_NE(short_one, nullptr);
  EXPECT_EQ(short_one->size(), 100u);
  EXPECT_EQ(c.stats().partial_hits, 1u);
  c.Drain();
  auto grown = c.Get(5, 400);
  ASSERT_NE(grown, nullptr);
  ASSERT_EQ(grown->size(), 400u);
  for (size_t k = 0; k < grown->size(); ++k) ASSERT_EQ(grown->local[k].x, float(k));
  EXPECT_EQ(short_one->size(), 100u);  // data handed out before is unchanged
  // The whole node, through Wait.
  auto all = c.Wait(5);
  ASSERT_TRUE(all.ok());
  EXPECT_EQ((*all)->size(), 1000u);
  {
    std::lock_guard<std::mutex> lk(mu);
    ASSERT_EQ(calls.size(), 3u);
    EXPECT_EQ(calls[0].from, 0u);
    EXPECT_EQ(calls[0].to, 100u);
    EXPECT_EQ(calls[1].from, 100u);  // only the records after the prefix
    EXPECT_EQ(calls[1].to, 400u);
    EXPECT_EQ(calls[2].from, 400u);
    EXPECT_EQ(calls[2].to, 1000u);
  }
  CacheStats s = c.stats();
  EXPECT_EQ(s.disk_bytes, 10u * 1000);  // every point read once
  EXPECT_EQ(s.grown, 2u);
  EXPECT_EQ(s.resident_bytes, 16000u);
  EXPECT_EQ(s.resident_nodes, 1u);
  EXPECT_EQ(c.ResidentPoints(5), 1000u);
  // Complete: any request is a hit now, and nothing more is read.
  EXPECT_EQ(c.Get(5, kWholeNode)->size(), 1000u);
  c.Drain();
  std::lock_guard<std::mutex> lk(mu);
  EXPECT_EQ(calls.size(), 3u);
}

TEST(NodeCache, RequestFrameQueuesOnlyNodesShortOfTheirPoints) {
  CacheOptions o;
  o.prefetch_threads = 0;
  std::vector<PrefixCall> calls;
  std::mutex mu;
  NodeCache c(o, CountingLoader(1000, calls, mu));
  std::vector<NodeRequest> frame{{1, 200}, {2, 300}, {1, 250}};  // node 1 twice: the larger
  c.RequestFrame(std::span<const NodeRequest>(frame));
  c.Drain();
  EXPECT_EQ(c.ResidentPoints(1), 250u);
  EXPECT_EQ(c.ResidentPoints(2), 300u);
  std::vector<NodeRequest> again{{1, 250}, {2, 900}};
  c.RequestFrame(std::span<const NodeRequest>(again));
  c.Drain();
  EXPECT_EQ(c.ResidentPoints(2), 900u);
  std::lock_guard<std::mutex> lk(mu);
  EXPECT_EQ(calls.size(), 3u);  // node 1 was not read again
}

TEST(NodeCache, GrowingANodeEvictsOthersButNeverItself) {
  CacheOptions o;
  o.capacity_bytes = 16 * 1000;  // one whole node of 1000 points
  o.prefetch_threads = 0;
  std::vector<PrefixCall> calls;
  std::mutex mu;
  NodeCache c(o, CountingLoader(1000, calls, mu));
  ASSERT_TRUE(c.Wait(1, 300).ok());
  ASSERT_TRUE(c.Wait(2, 300).ok());
  ASSERT_TRUE(c.Wait(2, 1000).ok());  // 16000 bytes: node 1 goes
  EXPECT_FALSE(c.Resident(1));
  EXPECT_EQ(c.ResidentPoints(2), 1000u);
  EXPECT_LE(c.stats().resident_bytes, o.capacity_bytes);
  EXPECT_LE(c.stats().peak_resident_bytes, o.capacity_bytes);
}

// The disk emulation holds each load until a disk of the configured speed, shared by all
// loading threads, would have delivered it: a lower bound on the time, whatever the machine.
TEST(NodeCache, DiskEmulationDeliversNoFasterThanItsBandwidth) {
  CacheOptions o;
  o.fetch_threads = 4;
  o.prefetch_threads = 0;
  o.read_bytes_per_second = 10'000'000;  // 10 MB/s
  NodeCache c(o, [](int32_t n, LoadKind) -> core::Result<NodeData> {
    NodeData d = MakeData(n, 100);
    d.disk_bytes = 100'000;  // 10 ms each at 10 MB/s
    return d;
  });
  std::vector<int32_t> nodes;
  for (int32_t n = 0; n < 20; ++n) nodes.push_back(n);
  const auto t0 = std::chrono::steady_clock::now();
  c.RequestFrame(nodes);
  c.Drain();
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_GE(s, 20 * 100'000 / 10e6 - 1e-3);  // 2 MB through one 10 MB/s disk: >= 0.2 s
  for (int32_t n : nodes) EXPECT_TRUE(c.Resident(n));
  EXPECT_EQ(c.stats().disk_bytes, 2'000'000u);
}

TEST(LookAhead, PredictsFromPositionAndVelocity) {
  LookAheadOptions o;
  o.frames = 4;
  o.frame_dt = 0.1;
  std::vector<ViewSample> h{{ViewAt({0, 0, 0}, 0.0), 1.0}, {ViewAt({1, 2, 0}, 0.1), 1.5}};
  auto v = PredictViews(h, o);
  ASSERT_EQ(v.size(), 4u);
  for (int k = 1; k <= 4; ++k) {
    core::Vec3d want = core::Vec3d{1, 2, 0} + core::Vec3d{2, 4, 0} * (0.1 * k);
    EXPECT_NEAR(v[size_t(k - 1)].position.x, want.x, 1e-12);
    EXPECT_NEAR(v[size_t(k - 1)].position.y, want.y, 1e-12);
    core::Vec3d fwd = core::Rotate(v[size_t(k - 1)].orientation, {1, 0, 0});
    EXPECT_NEAR(std::atan2(fwd.y, fwd.x), 0.1 + 0.2 * 0.1 * k, 1e-9);
  }
  EXPECT_EQ(PredictViews({h[0]}, o).size(), 1u);  // one sample: the view itself
  // Standing still: every prediction is the current view.
  std::vector<ViewSample> still{{ViewAt({3, 3, 3}, 0.5), 0.0}, {ViewAt({3, 3, 3}, 0.5), 1.0}};
  for (const auto& pv : PredictViews(still, o)) EXPECT_NEAR(pv.position.x, 3, 1e-12);
}

TEST(LookAhead, PrefetchesWhereTheViewerIsGoing) {
  CacheOptions o;
  o.fetch_threads = 1;
  o.prefetch_threads = 1;
  NodeCache c(o, [](int32_t n, LoadKind) -> core::Result<NodeData> { return MakeData(n, 10); });
  LookAheadOptions lo;
  lo.frames = 5;
  lo.frame_dt = 1.0;
  lo.max_extrapolation_s = 10;
  // Node i covers x in [i, i + 1).
  LookAhead la(
      c,
      [](const core::View& v) {
        return std::vector<NodeRequest>{{int32_t(std::floor(v.position.x)), kWholeNode}};
      },
      lo);
  c.BeginFrame();
  la.Update(ViewAt({0.5, 0, 0}, 0), 0.0);
  la.Update(ViewAt({1.5, 0, 0}, 0), 1.0);  // moving +1 per second
  la.Sync();
  c.Drain();
  for (int32_t n = 2; n <= 6; ++n) EXPECT_TRUE(c.Resident(n)) << n;
  EXPECT_FALSE(c.Resident(7));  // beyond the five predicted frames
  EXPECT_GE(la.predictions(), 5u);
}

}  // namespace
}  // namespace pw::cache
