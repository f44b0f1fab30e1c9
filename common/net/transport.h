// ZeroMQ transport between pw-client and rank 0 of pw-server (the only place that uses zmq).
// The client binds both sockets: an XPUB for views (it sees the servers' subscriptions, which
// avoids the slow-joiner loss) and a SUB for statistics. Rank 0 connects: a SUB, drained on
// every receive (every message is validated and counted; the newest view is kept, a quit always
// wins), and a PUB for statistics. Either side can restart: rank 0 watches both sockets with a
// monitor and re-creates one whose connection was lost, also after the protocol errors that
// libzmq never reconnects (an oversized message, a failed CURVE handshake). Optional CURVE: the
// client is the CURVE server and admits only the key of the render servers (a ZAP handler).
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "core/result.h"
#include "net/messages.h"

namespace pw::net {

// CURVE keys in Z85 text (40 characters), as made by zmq_curve_keypair / pw-client
// --curve-keygen. Each side holds only its own secret: rank 0 of the wall needs server_public,
// server_secret and client_public; pw-client needs client_secret and server_public (and
// client_public, when given, is checked against its secret).
struct CurveKeys {
  std::string server_public, server_secret, client_public, client_secret;
  bool enabled() const { return !server_public.empty(); }
};

// A fresh key pair (public, secret) in Z85, or an error when libzmq has no CURVE.
core::Result<std::pair<std::string, std::string>> CurveKeyPair();
// The public key of a Z85 secret key.
core::Result<std::string> CurvePublicOf(const std::string& z85_secret);

// Secret key files (docs/formats/curve-secret.md): a version line and one Z85 secret key.
core::Result<std::string> ParseCurveSecret(std::string_view text, const std::string& source);
std::string FormatCurveSecret(const std::string& z85_secret);
core::Result<std::string> ReadCurveSecret(const std::string& path);
// Writes a new file readable only by its owner (mode 0600); an existing file is never replaced.
core::Status WriteCurveSecret(const std::string& path, const std::string& z85_secret);

struct LinkCounters {
  uint64_t received = 0;       // valid messages
  uint64_t dropped = 0;        // malformed, oversized, empty or multi-part: never used
  std::string last_drop;       // reason of the last drop (one line)
  uint64_t reconnects = 0;     // rank 0: sockets re-created after a lost connection
  std::string last_reconnect;  // why the last one was lost (one line)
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
  // Sends raw parts as one multi-part message (fault-injection tests).
  virtual core::Status SendRawParts(const std::vector<std::vector<uint8_t>>& parts) = 0;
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
  // Waits up to timeout_ms for a message, then reads all that arrived and returns the newest
  // valid one (a quit wins); std::nullopt when none arrived. Bad ones are dropped and counted.
  // A lost connection is re-established here.
  virtual std::optional<Message> Receive(int timeout_ms) = 0;
  virtual core::Status SendStats(const StatsMessage& s) = 0;
  virtual const LinkCounters& counters() const = 0;
  // Log lines (drops, lost connections) since the last call, throttled: each of the first 10 of
  // a kind, then one in 100 (the line that starts throttling says so). Counters count them all.
  virtual std::vector<std::string> TakeLog() = 0;
};

}  // namespace pw::net
