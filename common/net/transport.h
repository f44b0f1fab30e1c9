// ZeroMQ transport between pw-client and rank 0 of pw-server (the only place that uses zmq).
// The client binds both sockets: an XPUB for views (it sees the servers' subscriptions, which
// avoids the slow-joiner loss) and a SUB for statistics. Rank 0 connects: a SUB with CONFLATE
// (only the newest view is kept) and a PUB for statistics. Either side can restart; ZeroMQ
// reconnects. Optional CURVE: the client is the CURVE server and admits only the key of the
// render servers (a ZAP handler checks it).
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/result.h"
#include "net/messages.h"

namespace pw::net {

struct CurveKeys {  // Z85 text (40 characters), as made by zmq_curve_keypair / pw-client --curve-keygen
  std::string server_public, server_secret, client_public, client_secret;
  bool enabled() const { return !server_public.empty(); }
};

// A fresh key pair (public, secret) in Z85, or an error when libzmq has no CURVE.
core::Result<std::pair<std::string, std::string>> CurveKeyPair();

struct LinkCounters {
  uint64_t received = 0;   // valid messages
  uint64_t dropped = 0;    // malformed or oversized, never used
  std::string last_drop;   // reason of the last drop (one line)
};

class ClientLink {
 public:
  // Binds both endpoints. An address still in use (a client restarted right after the old one
  // died, its port not yet released) is retried for up to bind_wait_s seconds.
  static core::Result<std::unique_ptr<ClientLink>> Create(const std::string& view_endpoint,
                                                          const std::string& stats_endpoint,
                                                          const CurveKeys& curve = {},
                                                          double bind_wait_s = 0);
  virtual ~ClientLink() = default;
  virtual core::Status Send(const Message& m) = 0;
  // Sends raw bytes as one message (fault-injection tests).
  virtual core::Status SendRaw(const std::vector<uint8_t>& bytes) = 0;
  // Subscribers currently connected to the view socket (updated by the calls below).
  virtual int subscribers() = 0;
  // Waits until at least `n` subscribers are connected; false on timeout.
  virtual bool WaitForSubscribers(int n, int timeout_ms) = 0;
  // Waits up to timeout_ms for statistics; std::nullopt on timeout. Bad messages are dropped.
  virtual core::Result<std::optional<StatsMessage>> ReceiveStats(int timeout_ms) = 0;
  virtual const LinkCounters& counters() const = 0;
  // The endpoints actually bound (resolves tcp://127.0.0.1:* wildcards).
  virtual std::string view_endpoint() const = 0;
  virtual std::string stats_endpoint() const = 0;
};

class ServerLink {
 public:
  static core::Result<std::unique_ptr<ServerLink>> Create(const std::string& view_endpoint,
                                                          const std::string& stats_endpoint,
                                                          const CurveKeys& curve = {});
  virtual ~ServerLink() = default;
  // Waits up to timeout_ms for a message and returns the newest valid one (a quit wins);
  // std::nullopt when none arrived. Malformed ones are dropped and counted.
  virtual std::optional<Message> Receive(int timeout_ms) = 0;
  virtual core::Status SendStats(const StatsMessage& s) = 0;
  virtual const LinkCounters& counters() const = 0;
};

}  // namespace pw::net
