#include <gtest/gtest.h>

#include <chrono>
#include <thread>

#include "net/transport.h"

namespace pw::net {
namespace {

ViewMessage View(uint64_t seq) {
  ViewMessage v;
  v.seq = seq;
  v.view.position = {double(seq), 0, 0};
  return v;
}

// Receives until a view with seq >= want (or timeout); returns the last seq seen.
uint64_t ReceiveUpTo(ServerLink& s, ClientLink& c, uint64_t want, int ms, bool resend = true) {
  auto end = std::chrono::steady_clock::now() + std::chrono::milliseconds(ms);
  uint64_t last = 0;
  while (std::chrono::steady_clock::now() < end) {
    if (resend) {
      EXPECT_TRUE(c.Send(View(want)).ok());
    }
    auto m = s.Receive(20);
    if (m && std::holds_alternative<ViewMessage>(*m)) last = std::get<ViewMessage>(*m).seq;
    if (last >= want) break;
  }
  return last;
}

struct Pair {
  std::unique_ptr<ClientLink> client;
  std::unique_ptr<ServerLink> server;
};

Pair Connect(const CurveKeys& ck = {}, const CurveKeys& sk = {}) {
  Pair p;
  auto c = ClientLink::Create("tcp://127.0.0.1:*", "tcp://127.0.0.1:*", ck);
  EXPECT_TRUE(c.ok()) << c.error().message;
  p.client = std::move(*c);
  auto s = ServerLink::Create(p.client->view_endpoint(), p.client->stats_endpoint(), sk);
  EXPECT_TRUE(s.ok()) << s.error().message;
  p.server = std::move(*s);
  return p;
}

TEST(Transport, ViewsArriveNewestFirstAndStatsComeBack) {
  Pair p = Connect();
  ASSERT_TRUE(p.client->WaitForSubscribers(1, 5000));
  EXPECT_EQ(ReceiveUpTo(*p.server, *p.client, 1, 5000), 1u);
  // A burst: CONFLATE keeps only the newest.
  for (uint64_t k = 2; k <= 200; ++k) ASSERT_TRUE(p.client->Send(View(k)).ok());
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  auto m = p.server->Receive(500);
  ASSERT_TRUE(m.has_value());
  EXPECT_EQ(std::get<ViewMessage>(*m).seq, 200u);
  EXPECT_FALSE(p.server->Receive(50).has_value());
  // Stats back (the PUB side may need a moment to connect: resend).
  StatsMessage st;
  st.view_seq = 200;
  std::optional<StatsMessage> got;
  for (int k = 0; k < 100 && !got; ++k) {
    ASSERT_TRUE(p.server->SendStats(st).ok());
    auto r = p.client->ReceiveStats(50);
    ASSERT_TRUE(r.ok()) << r.error().message;
    got = *r;
  }
  ASSERT_TRUE(got.has_value());
  EXPECT_EQ(got->view_seq, 200u);
}

TEST(Transport, MalformedAndOversizedMessagesAreDroppedAndCounted) {
  Pair p = Connect();
  ASSERT_TRUE(p.client->WaitForSubscribers(1, 5000));
  EXPECT_EQ(ReceiveUpTo(*p.server, *p.client, 1, 5000), 1u);
  const std::vector<std::vector<uint8_t>> bad = {
      {}, {'P', 'W', 'M'}, std::vector<uint8_t>(100, 0x55), std::vector<uint8_t>(100 * 1024, 'P')};
  for (const auto& b : bad) {
    ASSERT_TRUE(p.client->SendRaw(b).ok());
    std::this_thread::sleep_for(std::chrono::milliseconds(30));
    EXPECT_FALSE(p.server->Receive(200).has_value());
  }
  EXPECT_EQ(p.server->counters().dropped, bad.size());
  EXPECT_FALSE(p.server->counters().last_drop.empty());
  auto truncated = Encode(View(9));
  truncated.resize(30);
  ASSERT_TRUE(p.client->SendRaw(truncated).ok());
  std::this_thread::sleep_for(std::chrono::milliseconds(30));
  EXPECT_FALSE(p.server->Receive(200).has_value());
  EXPECT_EQ(p.server->counters().dropped, bad.size() + 1);
  EXPECT_NE(p.server->counters().last_drop.find("payload size field says 104 bytes but 18 follow"), std::string::npos)
      << p.server->counters().last_drop;
  // Still alive afterwards.
  EXPECT_EQ(ReceiveUpTo(*p.server, *p.client, 10, 5000), 10u);
}

TEST(Transport, QuitWinsOverViewsInTheSameRead) {
  Pair p = Connect();
  ASSERT_TRUE(p.client->WaitForSubscribers(1, 5000));
  EXPECT_EQ(ReceiveUpTo(*p.server, *p.client, 1, 5000), 1u);
  ASSERT_TRUE(p.client->Send(ControlMessage{5, Command::kQuit}).ok());
  std::optional<Message> m;
  for (int k = 0; k < 50 && !m; ++k) m = p.server->Receive(20);
  ASSERT_TRUE(m.has_value());
  EXPECT_TRUE(std::holds_alternative<ControlMessage>(*m));
}

TEST(Transport, ARestartedClientIsPickedUp) {
  auto c = ClientLink::Create("tcp://127.0.0.1:*", "tcp://127.0.0.1:*");
  ASSERT_TRUE(c.ok()) << c.error().message;
  std::string ve = (*c)->view_endpoint(), se = (*c)->stats_endpoint();
  auto s = ServerLink::Create(ve, se);
  ASSERT_TRUE(s.ok());
  ASSERT_TRUE((*c)->WaitForSubscribers(1, 5000));
  EXPECT_EQ(ReceiveUpTo(**s, **c, 3, 5000), 3u);
  c->reset();  // the client goes away
  EXPECT_FALSE((*s)->Receive(300).has_value());
  auto c2 = ClientLink::Create(ve, se, {}, 5);  // and comes back on the same endpoints
  ASSERT_TRUE(c2.ok()) << c2.error().message;
  ASSERT_TRUE((*c2)->WaitForSubscribers(1, 5000));
  EXPECT_EQ(ReceiveUpTo(**s, **c2, 7, 5000), 7u);
}

TEST(Transport, ABusyEndpointIsWaitedForThenReported) {
  auto holder = ClientLink::Create("tcp://127.0.0.1:*", "tcp://127.0.0.1:*");
  ASSERT_TRUE(holder.ok()) << holder.error().message;
  std::string ve = (*holder)->view_endpoint(), se = (*holder)->stats_endpoint();
  auto busy = ClientLink::Create(ve, se);  // no wait: refused at once, naming the endpoints
  ASSERT_FALSE(busy.ok());
  EXPECT_NE(busy.error().message.find(ve), std::string::npos) << busy.error().message;
  EXPECT_NE(busy.error().message.find("cannot bind"), std::string::npos);
  std::thread release([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(600));
    holder->reset();
  });
  auto waited = ClientLink::Create(ve, se, {}, 10);  // bound once the holder lets go
  release.join();
  ASSERT_TRUE(waited.ok()) << waited.error().message;
  EXPECT_EQ((*waited)->view_endpoint(), ve);
}

TEST(Transport, CurveAdmitsOnlyTheServersKey) {
  auto server_keys = CurveKeyPair();
  if (!server_keys.ok()) GTEST_SKIP() << server_keys.error().message;
  auto client_keys = CurveKeyPair();
  ASSERT_TRUE(client_keys.ok());
  CurveKeys k{server_keys->first, server_keys->second, client_keys->first, client_keys->second};
  {
    Pair p = Connect(k, k);
    ASSERT_TRUE(p.client->WaitForSubscribers(1, 5000));
    EXPECT_EQ(ReceiveUpTo(*p.server, *p.client, 4, 5000), 4u);
  }
  // A server with another key pair is refused by the ZAP handler: nothing arrives.
  auto other = CurveKeyPair();
  ASSERT_TRUE(other.ok());
  CurveKeys intruder = k;
  intruder.server_public = other->first;
  intruder.server_secret = other->second;
  Pair p = Connect(k, intruder);
  EXPECT_FALSE(p.client->WaitForSubscribers(1, 800));
  EXPECT_EQ(ReceiveUpTo(*p.server, *p.client, 4, 800), 0u);
  // Bad key text is an error, not a silent plain-text link.
  CurveKeys broken = k;
  broken.client_secret = std::string(40, '~');
  EXPECT_FALSE(ClientLink::Create("tcp://127.0.0.1:*", "tcp://127.0.0.1:*", broken).ok());
}

}  // namespace
}  // namespace pw::net
