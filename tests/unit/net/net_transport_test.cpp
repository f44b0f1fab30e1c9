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
  // A burst: one receive reads it all and returns the newest.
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
  EXPECT_NE(p.server->counters().last_drop.find("payload size field says 104 bytes but 18 follow"),
            std::string::npos)
      << p.server->counters().last_drop;
  // Still alive afterwards.
  EXPECT_EQ(ReceiveUpTo(*p.server, *p.client, 10, 5000), 10u);
}

// Receives until a quit arrives or the deadline passes; returns the views seen, in order.
std::vector<uint64_t> ReceiveUntilQuit(ServerLink& s, int ms, bool& quit) {
  std::vector<uint64_t> seen;
  quit = false;
  auto end = std::chrono::steady_clock::now() + std::chrono::milliseconds(ms);
  while (!quit && std::chrono::steady_clock::now() < end) {
    auto m = s.Receive(20);
    if (!m) continue;
    if (std::holds_alternative<ControlMessage>(*m))
      quit = true;
    else
      seen.push_back(std::get<ViewMessage>(*m).seq);
  }
  return seen;
}

TEST(Transport, BadMessagesBetweenViewsAreAllCountedWithoutPauses) {
  Pair p = Connect();
  ASSERT_TRUE(p.client->WaitForSubscribers(1, 5000));
  EXPECT_EQ(ReceiveUpTo(*p.server, *p.client, 1, 5000), 1u);
  auto truncated = Encode(View(3));
  truncated.resize(20);
  // Back to back, no sleeps: each bad message is followed at once by a good view.
  ASSERT_TRUE(p.client->Send(View(2)).ok());
  ASSERT_TRUE(p.client->SendRaw({}).ok());  // empty
  ASSERT_TRUE(p.client->Send(View(3)).ok());
  ASSERT_TRUE(p.client->SendRawParts({Encode(View(4)), Encode(View(4))}).ok());  // multi-part
  ASSERT_TRUE(p.client->Send(View(5)).ok());
  ASSERT_TRUE(p.client->SendRaw(truncated).ok());
  ASSERT_TRUE(p.client->Send(View(6)).ok());
  ASSERT_TRUE(p.client->SendRaw(std::vector<uint8_t>(300 * 1024, 'P')).ok());  // over 64 KiB
  ASSERT_TRUE(p.client->Send(View(7)).ok());
  ASSERT_TRUE(p.client->Send(ControlMessage{8, Command::kQuit}).ok());
  ASSERT_TRUE(p.client->SendRaw(std::vector<uint8_t>(50, 0x11)).ok());  // after the quit
  ASSERT_TRUE(p.client->Send(View(9)).ok());                            // the quit still wins
  bool quit = false;
  ReceiveUntilQuit(*p.server, 5000, quit);
  EXPECT_TRUE(quit) << "the quit was lost";
  // Drain what may still be in flight, then count: 5 bad messages, none lost, none overwritten.
  for (int k = 0; k < 10; ++k) (void)p.server->Receive(20);
  EXPECT_EQ(p.server->counters().dropped, 5u) << p.server->counters().last_drop;
  auto log = p.server->TakeLog();
  ASSERT_EQ(log.size(), 5u);
  EXPECT_NE(log[0].find("dropped message 1: " + p.client->view_endpoint() +
                        ": offset 0: truncated header: 0 of 12 bytes"),
            std::string::npos)
      << log[0];
  EXPECT_NE(log[1].find("dropped message 2: " + p.client->view_endpoint() +
                        ": multi-part message of 2 parts"),
            std::string::npos)
      << log[1];
  EXPECT_NE(log[2].find("offset 8: payload size field says 104 bytes but 8 follow"),
            std::string::npos)
      << log[2];
  EXPECT_NE(log[3].find("exceeds the limit"), std::string::npos) << log[3];
  EXPECT_NE(log[4].find("offset 0: bad magic"), std::string::npos) << log[4];
}

TEST(Transport, AGoodViewRightBeforeGarbageIsKept) {
  Pair p = Connect();
  ASSERT_TRUE(p.client->WaitForSubscribers(1, 5000));
  EXPECT_EQ(ReceiveUpTo(*p.server, *p.client, 1, 5000), 1u);
  ASSERT_TRUE(p.client->Send(View(42)).ok());
  ASSERT_TRUE(p.client->SendRaw(std::vector<uint8_t>(64, 0x5A)).ok());
  uint64_t got = 0;
  for (int k = 0; k < 100 && (got != 42 || p.server->counters().dropped < 1); ++k) {
    auto m = p.server->Receive(20);
    if (m) got = std::get<ViewMessage>(*m).seq;
  }
  EXPECT_EQ(got, 42u) << "a bad message replaced the view before it";
  EXPECT_EQ(p.server->counters().dropped, 1u);
}

TEST(Transport, TheDropLogSaysWhenItThrottles) {
  Pair p = Connect();
  ASSERT_TRUE(p.client->WaitForSubscribers(1, 5000));
  EXPECT_EQ(ReceiveUpTo(*p.server, *p.client, 1, 5000), 1u);
  for (int k = 0; k < 250; ++k) ASSERT_TRUE(p.client->SendRaw({'P', 'W', uint8_t(k)}).ok());
  std::vector<std::string> log;
  for (int k = 0; k < 250 && p.server->counters().dropped < 250; ++k) {
    (void)p.server->Receive(20);
    for (auto& l : p.server->TakeLog()) log.push_back(l);
  }
  ASSERT_EQ(p.server->counters().dropped, 250u);
  ASSERT_EQ(log.size(), 12u);  // drops 1..10, 100, 200
  EXPECT_NE(log[9].find("dropped message 10: "), std::string::npos) << log[9];
  EXPECT_NE(log[9].find("further drops are logged one in 100; all are counted"), std::string::npos)
      << log[9];
  EXPECT_EQ(log[8].find("further"), std::string::npos) << log[8];
  EXPECT_NE(log[10].find("dropped message 100: "), std::string::npos) << log[10];
  EXPECT_NE(log[11].find("dropped message 200: "), std::string::npos) << log[11];
}

TEST(Transport, AMessageOverTheTransportLimitDoesNotDeafenTheServer) {
  Pair p = Connect();
  ASSERT_TRUE(p.client->WaitForSubscribers(1, 5000));
  EXPECT_EQ(ReceiveUpTo(*p.server, *p.client, 1, 5000), 1u);
  // libzmq ends the connection on a message over ZMQ_MAXMSGSIZE and never reconnects it.
  ASSERT_TRUE(p.client->SendRaw(std::vector<uint8_t>(64u << 20, 'P')).ok());
  auto t0 = std::chrono::steady_clock::now();
  uint64_t got = 0;
  while (got < 2 && std::chrono::steady_clock::now() - t0 < std::chrono::seconds(2)) {
    (void)p.client->Send(View(2));
    auto m = p.server->Receive(20);
    if (m && std::holds_alternative<ViewMessage>(*m)) got = std::get<ViewMessage>(*m).seq;
  }
  EXPECT_EQ(got, 2u) << "no view within 2 s after the oversized message";
  EXPECT_GE(p.server->counters().reconnects, 1u);
  bool logged = false;
  for (auto& l : p.server->TakeLog()) logged |= l.find("connection loss 1: ") != std::string::npos;
  EXPECT_TRUE(logged);
  ASSERT_TRUE(p.client->Send(ControlMessage{3, Command::kQuit}).ok());
  bool quit = false;
  ReceiveUntilQuit(*p.server, 2000, quit);
  EXPECT_TRUE(quit);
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
  // A client without CURVE on the wall's endpoints fails the handshake; libzmq would never try
  // again, so the restarted, authorised client would not be heard.
  {
    auto plain = ClientLink::Create("tcp://127.0.0.1:*", "tcp://127.0.0.1:*");
    ASSERT_TRUE(plain.ok()) << plain.error().message;
    std::string ve = (*plain)->view_endpoint(), se = (*plain)->stats_endpoint();
    auto wall = ServerLink::Create(ve, se, k);
    ASSERT_TRUE(wall.ok()) << wall.error().message;
    for (int n = 0; n < 20; ++n) (void)(*wall)->Receive(20);  // handshakes fail meanwhile
    EXPECT_FALSE((*plain)->WaitForSubscribers(1, 100));
    plain->reset();
    auto good = ClientLink::Create(ve, se, k, 5);
    ASSERT_TRUE(good.ok()) << good.error().message;
    auto t0 = std::chrono::steady_clock::now();
    uint64_t got = 0;
    while (got < 5 && std::chrono::steady_clock::now() - t0 < std::chrono::seconds(2)) {
      (void)(*good)->Send(View(5));
      auto m = (*wall)->Receive(20);
      if (m && std::holds_alternative<ViewMessage>(*m)) got = std::get<ViewMessage>(*m).seq;
    }
    EXPECT_EQ(got, 5u) << "no view within 2 s after a client without CURVE";
    EXPECT_GE((*wall)->counters().reconnects, 1u);
    // Statistics reach the good client too (the statistics socket was re-created as well).
    std::optional<StatsMessage> st;
    for (int n = 0; n < 100 && !st; ++n) {
      StatsMessage sm;
      sm.view_seq = 5;
      ASSERT_TRUE((*wall)->SendStats(sm).ok());
      (void)(*wall)->Receive(0);
      auto r = (*good)->ReceiveStats(20);
      ASSERT_TRUE(r.ok());
      st = *r;
    }
    EXPECT_TRUE(st.has_value()) << "no statistics after a client without CURVE";
    ASSERT_TRUE((*good)->Send(ControlMessage{6, Command::kQuit}).ok());
    bool quit = false;
    ReceiveUntilQuit(**wall, 2000, quit);
    EXPECT_TRUE(quit);
  }
  // Bad key text is an error, not a silent plain-text link.
  CurveKeys broken = k;
  broken.client_secret = std::string(40, '~');
  EXPECT_FALSE(ClientLink::Create("tcp://127.0.0.1:*", "tcp://127.0.0.1:*", broken).ok());
}

}  // namespace
}  // namespace pw::net
