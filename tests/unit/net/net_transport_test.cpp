#include <gtest/gtest.h>

#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <thread>

#include "net/transport.h"
#include "require.h"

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
  if (!server_keys.ok()) PW_SKIP_UNLESS_REQUIRED("CURVE", server_keys.error().message);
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

// Receives views for up to `ms`; returns the highest sequence number seen (0: none).
uint64_t ViewsFor(ServerLink& s, ClientLink& c, uint64_t seq, int ms) {
  auto end = std::chrono::steady_clock::now() + std::chrono::milliseconds(ms);
  uint64_t got = 0;
  while (got < seq && std::chrono::steady_clock::now() < end) {
    (void)c.Send(View(seq));
    auto m = s.Receive(20);
    if (m && std::holds_alternative<ViewMessage>(*m)) got = std::get<ViewMessage>(*m).seq;
  }
  return got;
}

struct WallKeys {
  std::pair<std::string, std::string> server, client;  // (public, secret)
  CurveKeys RankZero() const { return {server.first, server.second, client.first, ""}; }
  CurveKeys Client() const { return {server.first, "", client.first, client.second}; }
};

std::optional<WallKeys> MakeKeys() {
  auto s = CurveKeyPair();
  auto c = CurveKeyPair();
  if (!s.ok() || !c.ok()) return std::nullopt;
  return WallKeys{*s, *c};
}

TEST(Transport, EachSideNeedsOnlyItsOwnSecret) {
  auto k = MakeKeys();
  if (!k) PW_SKIP_UNLESS_REQUIRED("CURVE", "no CURVE in this libzmq");
  Pair p = Connect(k->Client(), k->RankZero());
  ASSERT_TRUE(p.client->WaitForSubscribers(1, 5000));
  EXPECT_EQ(ReceiveUpTo(*p.server, *p.client, 3, 5000), 3u);
  // A secret that does not belong to the public key next to it is refused on either side.
  CurveKeys bad_client = k->Client();
  bad_client.client_secret = k->server.second;
  auto c = ClientLink::Create("tcp://127.0.0.1:*", "tcp://127.0.0.1:*", bad_client);
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.error().message.find("the client secret key does not belong to client_public"),
            std::string::npos)
      << c.error().message;
  CurveKeys bad_server = k->RankZero();
  bad_server.server_secret = k->client.second;
  auto s = ServerLink::Create("tcp://127.0.0.1:5999", "tcp://127.0.0.1:5998", bad_server);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.error().message.find("the server secret key does not belong to server_public"),
            std::string::npos)
      << s.error().message;
  CurveKeys no_secret = k->Client();
  no_secret.client_secret.clear();
  EXPECT_FALSE(ClientLink::Create("tcp://127.0.0.1:*", "tcp://127.0.0.1:*", no_secret).ok());
}

// A client whose key is not the one the wall knows is never heard; the right one is, at once.
TEST(Transport, AClientWithAWrongKeyIsRejected) {
  auto k = MakeKeys();
  if (!k) PW_SKIP_UNLESS_REQUIRED("CURVE", "no CURVE in this libzmq");
  auto other = CurveKeyPair();
  ASSERT_TRUE(other.ok());
  CurveKeys wrong = k->Client();
  wrong.client_public = other->first;
  wrong.client_secret = other->second;
  auto impostor = ClientLink::Create("tcp://127.0.0.1:*", "tcp://127.0.0.1:*", wrong);
  ASSERT_TRUE(impostor.ok()) << impostor.error().message;
  std::string ve = (*impostor)->view_endpoint(), se = (*impostor)->stats_endpoint();
  auto wall = ServerLink::Create(ve, se, k->RankZero());
  ASSERT_TRUE(wall.ok()) << wall.error().message;
  EXPECT_EQ(ViewsFor(**wall, **impostor, 4, 1000), 0u) << "the wall took views from a wrong key";
  EXPECT_FALSE((*impostor)->WaitForSubscribers(1, 100));
  impostor->reset();
  auto good = ClientLink::Create(ve, se, k->Client(), 5);
  ASSERT_TRUE(good.ok()) << good.error().message;
  EXPECT_EQ(ViewsFor(**wall, **good, 5, 2000), 5u) << "the right client was not heard within 2 s";
}

// Everything a render node holds (the wall's key pair, the client's public key) is not enough
// to act as the client: the wall refuses a client made from it.
TEST(Transport, ARenderNodesKeysCannotImpersonateTheClient) {
  auto k = MakeKeys();
  if (!k) PW_SKIP_UNLESS_REQUIRED("CURVE", "no CURVE in this libzmq");
  const CurveKeys node = k->RankZero();
  EXPECT_TRUE(node.client_secret.empty());
  CurveKeys forged{node.server_public, "", node.server_public, node.server_secret};
  auto impostor = ClientLink::Create("tcp://127.0.0.1:*", "tcp://127.0.0.1:*", forged);
  ASSERT_TRUE(impostor.ok()) << impostor.error().message;
  auto wall = ServerLink::Create((*impostor)->view_endpoint(), (*impostor)->stats_endpoint(), node);
  ASSERT_TRUE(wall.ok()) << wall.error().message;
  EXPECT_EQ(ViewsFor(**wall, **impostor, 4, 1000), 0u);
  // Claiming the client's public key with the node's secret is refused before any connection.
  forged.client_public = node.client_public;
  EXPECT_FALSE(ClientLink::Create("tcp://127.0.0.1:*", "tcp://127.0.0.1:*", forged).ok());
}

TEST(Transport, CurveSecretFilesRoundTripAndBadOnesAreRefused) {
  auto k = MakeKeys();
  if (!k) PW_SKIP_UNLESS_REQUIRED("CURVE", "no CURVE in this libzmq");
  const std::string secret = k->client.second;
  const std::string text = FormatCurveSecret(secret);
  EXPECT_EQ(text, "pointwall-curve-secret 1\n" + secret + "\n");
  auto back = ParseCurveSecret(text, "f");
  ASSERT_TRUE(back.ok()) << back.error().message;
  EXPECT_EQ(*back, secret);
  auto crlf = ParseCurveSecret("pointwall-curve-secret 1\r\n" + secret + "\r\n", "f");
  ASSERT_TRUE(crlf.ok()) << crlf.error().message;
  EXPECT_EQ(*crlf, secret);
  auto no_newline = ParseCurveSecret("pointwall-curve-secret 1\n" + secret, "f");
  ASSERT_TRUE(no_newline.ok());
  auto refused = [](const std::string& t, const std::string& needle) {
    auto r = ParseCurveSecret(t, "key.secret");
    ASSERT_FALSE(r.ok()) << t;
    EXPECT_EQ(r.error().message.rfind("key.secret: line ", 0), 0u) << r.error().message;
    EXPECT_NE(r.error().message.find(needle), std::string::npos) << r.error().message;
  };
  refused("", "not a pointwall CURVE secret key file");
  refused(secret + "\n", "not a pointwall CURVE secret key file");
  refused("pointwall-curve-secret 2\n" + secret + "\n", "unsupported version '2'");
  refused("pointwall-curve-secret 1\n", "has 0 characters, expected 40");
  refused("pointwall-curve-secret 1", "the key is missing");
  refused("pointwall-curve-secret 1\n" + secret.substr(1) + "\n", "has 39 characters");
  refused("pointwall-curve-secret 1\n" + std::string(40, '~') + "\n", "not valid Z85");
  refused("pointwall-curve-secret 1\n" + secret + "\n\n", "line 3: nothing may follow");
  refused("pointwall-curve-secret 1\n" + secret + "\nmore", "line 3: nothing may follow");
  // Files: written for the owner only, never replaced, read back the same.
  const std::string path =
      std::string(PW_BINARY_DIR) + "/tests/net_curve_" + std::to_string(getpid()) + ".secret";
  std::remove(path.c_str());
  ASSERT_TRUE(WriteCurveSecret(path, secret).ok());
  struct stat st {};
  ASSERT_EQ(stat(path.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0600u);
  auto again = WriteCurveSecret(path, k->server.second);
  ASSERT_FALSE(again.ok());
  EXPECT_NE(again.error().message.find("exists already"), std::string::npos);
  auto read = ReadCurveSecret(path);
  ASSERT_TRUE(read.ok()) << read.error().message;
  EXPECT_EQ(*read, secret);
  std::remove(path.c_str());
  auto missing = ReadCurveSecret(path);
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.error().message.find(path + ": cannot open"), std::string::npos);
}

}  // namespace
}  // namespace pw::net
