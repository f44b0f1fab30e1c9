#include "net/transport.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <fstream>
#include <functional>
#include <optional>
#include <thread>
#include <utility>

#include <zmq.hpp>

namespace pw::net {

using core::Fail;

namespace {

constexpr int kLingerMs = 1000;
// Hard limit in libzmq: a peer sending more is disconnected (memory protection). Messages
// between kMaxMessageBytes and this are received and dropped by Decode, and counted.
constexpr int64_t kTransportMaxBytes = 16 * int64_t(kMaxMessageBytes);

core::Result<std::vector<uint8_t>> Z85Key(const std::string& z85, const char* what) {
  if (z85.size() != 40) return Fail("curve: ", what, " must be 40 Z85 characters");
  std::vector<uint8_t> key(32);
  if (!zmq_z85_decode(key.data(), z85.c_str())) return Fail("curve: ", what, " is not valid Z85");
  return key;
}

core::Status CheckCurveSupport() {
  if (!zmq_has("curve")) return Fail("curve: this libzmq was built without CURVE support");
  return core::Ok();
}

// Rank 0: its own key pair (which must belong together) and the client's public key.
core::Status CheckServerCurve(const CurveKeys& k) {
  if (!k.enabled()) return core::Ok();
  PW_TRY(CheckCurveSupport());
  PW_TRY(Z85Key(k.server_public, "server_public"));
  PW_TRY(Z85Key(k.server_secret, "server_secret"));
  PW_TRY(Z85Key(k.client_public, "client_public"));
  PW_TRY_ASSIGN(std::string pub, CurvePublicOf(k.server_secret));
  if (pub != k.server_public)
    return Fail("curve: the server secret key does not belong to server_public");
  return core::Ok();
}

// pw-client: its own secret key and the public key of the servers it admits.
core::Status CheckClientCurve(const CurveKeys& k) {
  if (!k.enabled()) return core::Ok();
  PW_TRY(CheckCurveSupport());
  PW_TRY(Z85Key(k.server_public, "server_public"));
  if (k.client_secret.empty()) return Fail("curve: the client's secret key is missing");
  PW_TRY(Z85Key(k.client_secret, "client_secret"));
  if (!k.client_public.empty()) {
    PW_TRY(Z85Key(k.client_public, "client_public"));
    PW_TRY_ASSIGN(std::string pub, CurvePublicOf(k.client_secret));
    if (pub != k.client_public)
      return Fail("curve: the client secret key does not belong to client_public");
  }
  return core::Ok();
}

constexpr std::string_view kSecretHeader = "pointwall-curve-secret 1";

// ZAP handler: admits CURVE clients whose public key is `allowed` (32 bytes), nobody else.
class ZapHandler {
 public:
  ZapHandler(zmq::context_t& ctx, std::vector<uint8_t> allowed)
      : sock_(ctx, zmq::socket_type::rep), allowed_(std::move(allowed)) {
    sock_.bind("inproc://zeromq.zap.01");
    thread_ = std::thread([this] { Run(); });
  }
  ~ZapHandler() {
    stop_ = true;
    thread_.join();
  }

 private:
  void Run() {
    while (!stop_) {
      zmq::pollitem_t item{sock_.handle(), 0, ZMQ_POLLIN, 0};
      try {
        zmq::poll(&item, 1, std::chrono::milliseconds(100));
        if (!(item.revents & ZMQ_POLLIN)) continue;
        std::vector<zmq::message_t> frames;
        while (true) {
          zmq::message_t m;
          if (!sock_.recv(m)) break;
          bool more = m.more();
          frames.push_back(std::move(m));
          if (!more) break;
        }
        // version, request id, domain, address, identity, mechanism, credentials...
        bool ok = frames.size() >= 7 && frames[5].to_string() == "CURVE" &&
                  frames[6].size() == allowed_.size() &&
                  std::memcmp(frames[6].data(), allowed_.data(), allowed_.size()) == 0;
        std::string id = frames.size() > 1 ? frames[1].to_string() : "";
        sock_.send(zmq::buffer(std::string("1.0")), zmq::send_flags::sndmore);
        sock_.send(zmq::buffer(id), zmq::send_flags::sndmore);
        sock_.send(zmq::buffer(std::string(ok ? "200" : "400")), zmq::send_flags::sndmore);
        sock_.send(zmq::buffer(std::string(ok ? "OK" : "key not admitted")),
                   zmq::send_flags::sndmore);
        sock_.send(zmq::buffer(std::string()), zmq::send_flags::sndmore);
        sock_.send(zmq::buffer(std::string()), zmq::send_flags::none);
      } catch (const zmq::error_t&) {
        if (stop_) break;
      }
    }
    sock_.close();
  }

  zmq::socket_t sock_;
  std::vector<uint8_t> allowed_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

void SetCurveServer(zmq::socket_t& s, const CurveKeys& k) {
  s.set(zmq::sockopt::zap_domain, "pointwall");
  s.set(zmq::sockopt::curve_server, 1);
  s.set(zmq::sockopt::curve_secretkey, k.client_secret);
}

void SetCurveClient(zmq::socket_t& s, const CurveKeys& k) {
  s.set(zmq::sockopt::curve_serverkey, k.client_public);
  s.set(zmq::sockopt::curve_publickey, k.server_public);
  s.set(zmq::sockopt::curve_secretkey, k.server_secret);
}

class ClientLinkImpl final : public ClientLink {
 public:
  ClientLinkImpl(const std::string& ve, const std::string& se, const CurveKeys& curve)
      : views_(ctx_, zmq::socket_type::xpub), stats_(ctx_, zmq::socket_type::sub) {
    if (curve.enabled()) {
      zap_ =
          std::make_unique<ZapHandler>(ctx_, Z85Key(curve.server_public, "server_public").value());
      SetCurveServer(views_, curve);
      SetCurveServer(stats_, curve);
    }
    views_.set(zmq::sockopt::linger, kLingerMs);
    views_.set(zmq::sockopt::xpub_verboser, 1);  // every subscribe and unsubscribe reaches us
    stats_.set(zmq::sockopt::linger, 0);
    stats_.set(zmq::sockopt::maxmsgsize, kTransportMaxBytes);
    stats_.set(zmq::sockopt::subscribe, "");
    views_.bind(ve);
    stats_.bind(se);
    view_ep_ = views_.get(zmq::sockopt::last_endpoint);
    stats_ep_ = stats_.get(zmq::sockopt::last_endpoint);
    peer_ = "stats from " + stats_ep_;
  }
  ~ClientLinkImpl() override {
    views_.close();
    stats_.close();
    zap_.reset();
  }

  core::Status Send(const Message& m) override { return SendRaw(Encode(m)); }

  core::Status SendRaw(const std::vector<uint8_t>& bytes) override {
    try {
      PollSubscriptions(0);
      views_.send(zmq::buffer(bytes), zmq::send_flags::dontwait);
    } catch (const zmq::error_t& e) {
      return Fail(view_ep_, ": send failed: ", e.what());
    }
    return core::Ok();
  }

  core::Status SendRawParts(const std::vector<std::vector<uint8_t>>& parts) override {
    try {
      PollSubscriptions(0);
      for (size_t k = 0; k < parts.size(); ++k)
        views_.send(zmq::buffer(parts[k]),
                    k + 1 < parts.size() ? zmq::send_flags::dontwait | zmq::send_flags::sndmore
                                         : zmq::send_flags::dontwait);
    } catch (const zmq::error_t& e) {
      return Fail(view_ep_, ": send failed: ", e.what());
    }
    return core::Ok();
  }

  int subscribers() override {
    PollSubscriptions(0);
    return subscribers_;
  }

  bool WaitForSubscribers(int n, int timeout_ms) override {
    auto end = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
    while (true) {
      PollSubscriptions(10);
      if (subscribers_ >= n) return true;
      if (std::chrono::steady_clock::now() >= end) return false;
    }
  }

  core::Result<std::optional<StatsMessage>> ReceiveStats(int timeout_ms) override {
    auto end = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
    try {
      while (true) {
        PollSubscriptions(0);
        auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
            end - std::chrono::steady_clock::now());
        zmq::pollitem_t item{stats_.handle(), 0, ZMQ_POLLIN, 0};
        zmq::poll(&item, 1, std::max(left, std::chrono::milliseconds(0)));
        if (item.revents & ZMQ_POLLIN) {
          zmq::message_t m;
          if (stats_.recv(m, zmq::recv_flags::dontwait)) {
            auto d = Decode(m.data(), m.size(), peer_);
            if (d.ok() && std::holds_alternative<StatsMessage>(*d)) {
              ++counters_.received;
              return std::optional<StatsMessage>(std::get<StatsMessage>(std::move(*d)));
            }
            ++counters_.dropped;
            counters_.last_drop = d.ok() ? peer_ + ": not a stats message" : d.error().message;
          }
        }
        if (std::chrono::steady_clock::now() >= end) return std::optional<StatsMessage>{};
      }
    } catch (const zmq::error_t& e) {
      return Fail(stats_ep_, ": receive failed: ", e.what());
    }
  }

  const LinkCounters& counters() const override { return counters_; }
  std::string view_endpoint() const override { return view_ep_; }
  std::string stats_endpoint() const override { return stats_ep_; }

 private:
  void PollSubscriptions(int timeout_ms) {
    zmq::pollitem_t item{views_.handle(), 0, ZMQ_POLLIN, 0};
    zmq::poll(&item, 1, std::chrono::milliseconds(timeout_ms));
    while (item.revents & ZMQ_POLLIN) {
      zmq::message_t m;
      if (!views_.recv(m, zmq::recv_flags::dontwait)) break;
      if (m.size() >= 1) subscribers_ += static_cast<const uint8_t*>(m.data())[0] == 1 ? 1 : -1;
    }
    if (subscribers_ < 0) subscribers_ = 0;
  }

  zmq::context_t ctx_;
  std::unique_ptr<ZapHandler> zap_;
  zmq::socket_t views_, stats_;
  std::string view_ep_, stats_ep_, peer_;
  int subscribers_ = 0;
  LinkCounters counters_;
};

// A socket of rank 0 with a monitor: libzmq ends a connection for good after a protocol error
// (a message over ZMQ_MAXMSGSIZE, a failed CURVE handshake) and never reconnects it, so every
// disconnection or failed handshake re-creates the socket and connects it again.
class MonitoredSocket {
 public:
  using Configure = std::function<void(zmq::socket_t&)>;
  MonitoredSocket(zmq::context_t& ctx, zmq::socket_type type, std::string endpoint,
                  Configure configure)
      : ctx_(ctx), type_(type), endpoint_(std::move(endpoint)), configure_(std::move(configure)) {
    Open();
  }
  ~MonitoredSocket() { Close(); }

  zmq::socket_t& socket() { return *sock_; }
  void* monitor_handle() { return mon_->handle(); }

  // Reads the monitor; a lost connection is reported in `why` (one line) and true returned.
  bool Lost(std::string& why) {
    bool lost = false;
    while (true) {
      zmq::message_t ev, addr;
      if (!mon_->recv(ev, zmq::recv_flags::dontwait)) break;
      if (ev.more()) (void)mon_->recv(addr, zmq::recv_flags::dontwait);
      if (ev.size() < 6) continue;
      uint16_t id = 0;
      uint32_t value = 0;
      std::memcpy(&id, ev.data(), 2);
      std::memcpy(&value, static_cast<const uint8_t*>(ev.data()) + 2, 4);
      std::string what;
      if (id == ZMQ_EVENT_DISCONNECTED)
        what = "disconnected";
      else if (id == ZMQ_EVENT_HANDSHAKE_FAILED_PROTOCOL)
        what = "handshake failed (protocol error " + std::to_string(value) +
               ": a peer without the same security, CURVE or plain?)";
      else if (id == ZMQ_EVENT_HANDSHAKE_FAILED_AUTH)
        what = "handshake refused (authentication status " + std::to_string(value) + ")";
      else if (id == ZMQ_EVENT_HANDSHAKE_FAILED_NO_DETAIL)
        what = std::string("handshake failed (") + zmq_strerror(int(value)) + ")";
      else
        continue;
      // The first reason is the telling one (a failed handshake precedes its disconnection).
      if (!lost) why = endpoint_ + ": " + what;
      lost = true;
    }
    return lost;
  }

  void Reopen() {
    Close();
    Open();
  }

 private:
  void Open() {
    static std::atomic<uint64_t> counter{0};
    sock_.emplace(ctx_, type_);
    configure_(*sock_);
    std::string mon_ep = "inproc://pw-monitor-" + std::to_string(++counter);
    if (zmq_socket_monitor(sock_->handle(), mon_ep.c_str(),
                           ZMQ_EVENT_DISCONNECTED | ZMQ_EVENT_HANDSHAKE_FAILED_PROTOCOL |
                               ZMQ_EVENT_HANDSHAKE_FAILED_AUTH |
                               ZMQ_EVENT_HANDSHAKE_FAILED_NO_DETAIL) != 0)
      throw zmq::error_t();
    mon_.emplace(ctx_, zmq::socket_type::pair);
    mon_->set(zmq::sockopt::linger, 0);
    mon_->connect(mon_ep);
    sock_->connect(endpoint_);
  }
  void Close() {
    if (sock_) {
      zmq_socket_monitor(sock_->handle(), nullptr, 0);
      sock_->close();
      sock_.reset();
    }
    if (mon_) {
      mon_->close();
      mon_.reset();
    }
  }

  zmq::context_t& ctx_;
  zmq::socket_type type_;
  std::string endpoint_;
  Configure configure_;
  std::optional<zmq::socket_t> sock_, mon_;
};

// At most this many messages (parts included) are read per Receive; the rest waits for the next.
constexpr int kMaxReadsPerReceive = 4096;
constexpr int kViewHighWaterMark = 1000;
// Log throttle: every one of the first kLogFirst events, then one in kLogEvery.
constexpr uint64_t kLogFirst = 10, kLogEvery = 100;

class ServerLinkImpl final : public ServerLink {
 public:
  ServerLinkImpl(const std::string& ve, const std::string& se, const CurveKeys& curve) : peer_(ve) {
    views_.emplace(ctx_, zmq::socket_type::sub, ve, [curve](zmq::socket_t& s) {
      if (curve.enabled()) SetCurveClient(s, curve);
      s.set(zmq::sockopt::linger, 0);
      s.set(zmq::sockopt::maxmsgsize, kTransportMaxBytes);
      s.set(zmq::sockopt::rcvhwm, kViewHighWaterMark);
      s.set(zmq::sockopt::reconnect_ivl, 100);
      s.set(zmq::sockopt::reconnect_ivl_max, 500);
      s.set(zmq::sockopt::subscribe, "");  // topic: every message
    });
    stats_.emplace(ctx_, zmq::socket_type::pub, se, [curve](zmq::socket_t& s) {
      if (curve.enabled()) SetCurveClient(s, curve);
      s.set(zmq::sockopt::linger, 200);
      s.set(zmq::sockopt::sndhwm, 64);
      s.set(zmq::sockopt::reconnect_ivl, 100);
      s.set(zmq::sockopt::reconnect_ivl_max, 500);
    });
  }
  ~ServerLinkImpl() override {
    views_.reset();
    stats_.reset();
  }

  std::optional<Message> Receive(int timeout_ms) override {
    std::optional<Message> newest;
    try {
      zmq::pollitem_t items[] = {{views_->socket().handle(), 0, ZMQ_POLLIN, 0},
                                 {views_->monitor_handle(), 0, ZMQ_POLLIN, 0},
                                 {stats_->monitor_handle(), 0, ZMQ_POLLIN, 0}};
      zmq::poll(items, 3, std::chrono::milliseconds(timeout_ms));
      ReadAll(newest);
      CheckLinks(&newest);
    } catch (const zmq::error_t& e) {
      Drop(peer_ + ": receive failed: " + e.what());
    }
    return newest;
  }

  core::Status SendStats(const StatsMessage& s) override {
    try {
      CheckLinks(nullptr);
      stats_->socket().send(zmq::buffer(Encode(s)), zmq::send_flags::dontwait);
    } catch (const zmq::error_t& e) {
      return Fail("stats: send failed: ", e.what());
    }
    return core::Ok();
  }

  const LinkCounters& counters() const override { return counters_; }

  std::vector<std::string> TakeLog() override { return std::exchange(log_, {}); }

 private:
  static bool Loggable(uint64_t n) { return n <= kLogFirst || n % kLogEvery == 0; }

  void Drop(std::string why) {
    ++counters_.dropped;
    counters_.last_drop = why;
    if (Loggable(counters_.dropped))
      log_.push_back("dropped message " + std::to_string(counters_.dropped) + ": " + why +
                     (counters_.dropped == kLogFirst
                          ? " (further drops are logged one in " + std::to_string(kLogEvery) +
                                "; all are counted)"
                          : ""));
  }

  // Reads everything that is there: every bad message is counted, the newest view kept (in
  // order of arrival), a quit never lost.
  void ReadAll(std::optional<Message>& newest) {
    for (int reads = 0; reads < kMaxReadsPerReceive;) {
      zmq::message_t m;
      if (!views_->socket().recv(m, zmq::recv_flags::dontwait)) break;
      ++reads;
      if (m.more()) {
        size_t parts = 1;
        while (m.more()) {  // a multi-part message arrives whole
          zmq::message_t part;
          if (!views_->socket().recv(part, zmq::recv_flags::dontwait)) break;
          ++parts;
          ++reads;
          m = std::move(part);
        }
        Drop(peer_ + ": multi-part message of " + std::to_string(parts) +
             " parts (only single-part messages are valid)");
        continue;
      }
      auto d = Decode(m.data(), m.size(), peer_);
      if (!d.ok()) {
        Drop(d.error().message);
        continue;
      }
      if (std::holds_alternative<StatsMessage>(*d)) {
        Drop(peer_ + ": offset 6: a statistics message on the view socket");
        continue;
      }
      ++counters_.received;
      if (newest && std::holds_alternative<ControlMessage>(*newest)) continue;  // quit wins
      newest = std::move(*d);
    }
  }

  // A lost connection re-creates its socket, so that the wall never goes deaf. `newest` (null
  // for the statistics side only) takes what the old view socket still holds.
  void CheckLinks(std::optional<Message>* newest) {
    for (std::optional<MonitoredSocket>* s : {&views_, &stats_}) {
      if (s == &views_ && !newest) continue;
      std::string why;
      if (!(*s)->Lost(why)) continue;
      if (s == &views_) ReadAll(*newest);
      (*s)->Reopen();
      ++counters_.reconnects;
      counters_.last_reconnect = why;
      if (Loggable(counters_.reconnects))
        log_.push_back("connection loss " + std::to_string(counters_.reconnects) + ": " + why +
                       "; connecting again" +
                       (counters_.reconnects == kLogFirst ? " (further losses are logged one in " +
                                                                std::to_string(kLogEvery) + ")"
                                                          : ""));
    }
  }

  zmq::context_t ctx_;
  std::optional<MonitoredSocket> views_, stats_;
  std::string peer_;
  LinkCounters counters_;
  std::vector<std::string> log_;
};

}  // namespace

core::Result<std::pair<std::string, std::string>> CurveKeyPair() {
  if (!zmq_has("curve")) return Fail("curve: this libzmq was built without CURVE support");
  char pub[41], sec[41];
  if (zmq_curve_keypair(pub, sec) != 0) return Fail("curve: zmq_curve_keypair failed");
  return std::make_pair(std::string(pub), std::string(sec));
}

core::Result<std::string> CurvePublicOf(const std::string& z85_secret) {
  PW_TRY(CheckCurveSupport());
  PW_TRY(Z85Key(z85_secret, "secret key"));
  char pub[41] = {};
  if (zmq_curve_public(pub, z85_secret.c_str()) != 0) return Fail("curve: zmq_curve_public failed");
  return std::string(pub);
}

core::Result<std::string> ParseCurveSecret(std::string_view text, const std::string& source) {
  auto line_end = text.find('\n');
  std::string_view header = text.substr(0, line_end);
  if (!header.empty() && header.back() == '\r') header.remove_suffix(1);
  if (header.rfind("pointwall-curve-secret ", 0) != 0)
    return Fail(source, ": line 1: not a pointwall CURVE secret key file (expected '",
                std::string(kSecretHeader), "')");
  if (header != kSecretHeader)
    return Fail(source, ": line 1: unsupported version '", std::string(header.substr(23)),
                "' (this build reads version 1)");
  if (line_end == std::string_view::npos) return Fail(source, ": line 2: the key is missing");
  std::string_view rest = text.substr(line_end + 1);
  auto key_end = rest.find('\n');
  std::string_view key = rest.substr(0, key_end);
  if (!key.empty() && key.back() == '\r') key.remove_suffix(1);
  if (key_end != std::string_view::npos && key_end + 1 != rest.size())
    return Fail(source, ": line 3: nothing may follow the key");
  if (key.size() != 40)
    return Fail(source, ": line 2: the key has ", std::to_string(key.size()),
                " characters, expected 40 (Z85)");
  std::string k(key);
  uint8_t raw[32];
  if (!zmq_z85_decode(raw, k.c_str())) return Fail(source, ": line 2: the key is not valid Z85");
  return k;
}

std::string FormatCurveSecret(const std::string& z85_secret) {
  return std::string(kSecretHeader) + "\n" + z85_secret + "\n";
}

core::Result<std::string> ReadCurveSecret(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return Fail(path, ": cannot open the CURVE secret key file");
  std::string text(4096, '\0');
  in.read(text.data(), std::streamsize(text.size()));
  text.resize(size_t(in.gcount()));
  if (in.bad()) return Fail(path, ": read error");
  if (!in.eof() || text.size() > 256) return Fail(path, ": too large for a CURVE secret key file");
  return ParseCurveSecret(text, path);
}

core::Status WriteCurveSecret(const std::string& path, const std::string& z85_secret) {
  PW_TRY(Z85Key(z85_secret, "secret key"));
  int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL, 0600);
  if (fd < 0)
    return Fail(path, errno == EEXIST ? ": exists already (a key file is never replaced)"
                                      : ": cannot create: " + std::string(std::strerror(errno)));
  const std::string text = FormatCurveSecret(z85_secret);
  bool ok = ::write(fd, text.data(), text.size()) == ssize_t(text.size());
  ok = ::close(fd) == 0 && ok;
  if (!ok) return Fail(path, ": write error");
  return core::Ok();
}

core::Result<std::unique_ptr<ClientLink>> ClientLink::Create(const std::string& ve,
                                                             const std::string& se,
                                                             const CurveKeys& curve,
                                                             double bind_wait_s) {
  PW_TRY(CheckClientCurve(curve));
  const auto end = std::chrono::steady_clock::now() +
                   std::chrono::milliseconds(int64_t(std::max(0.0, bind_wait_s) * 1000));
  for (;;) {
    try {
      return std::unique_ptr<ClientLink>(new ClientLinkImpl(ve, se, curve));
    } catch (const zmq::error_t& e) {
      if (e.num() != EADDRINUSE || std::chrono::steady_clock::now() >= end) {
        std::string waited = e.num() == EADDRINUSE && bind_wait_s > 0
                                 ? " (still after " + std::to_string(int(bind_wait_s)) + " s)"
                                 : "";
        return Fail(ve, " / ", se, ": cannot bind: ", e.what(), waited);
      }
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
}

core::Result<std::unique_ptr<ServerLink>> ServerLink::Create(const std::string& ve,
                                                             const std::string& se,
                                                             const CurveKeys& curve) {
  PW_TRY(CheckServerCurve(curve));
  try {
    return std::unique_ptr<ServerLink>(new ServerLinkImpl(ve, se, curve));
  } catch (const zmq::error_t& e) {
    return Fail(ve, " / ", se, ": cannot connect: ", e.what());
  }
}

}  // namespace pw::net
