// Client: everything below runs on the io thread except the public methods, which post.
// Handlers capture a connection generation so that completions of an old socket never
// touch a newer connection.
#include "oculus/client.h"

#include <spdlog/spdlog.h>

#include <future>
#include <mutex>
#include <thread>
#include <utility>

#include "core/error.h"
#include "core/yaml.h"
#include "oculus/asio.h"
#include "oculus/framer.h"

namespace serdp::oculus {

namespace asio = boost::asio;
using asio::ip::tcp;
using asio::ip::udp;
using SteadyTime = std::chrono::steady_clock::time_point;

void ClientOptions::Validate() const {
  if (address != "auto") {
    boost::system::error_code ec;
    asio::ip::make_address_v4(address, ec);
    SERDP_CHECK_ARG(!ec, "ClientOptions.address must be an IPv4 address or 'auto', got '", address, "'");
  }
  SERDP_CHECK_ARG(data_port != 0, "ClientOptions.data_port must be > 0");
  SERDP_CHECK_ARG(!(address == "auto" && status_port == 0), "ClientOptions: 'auto' needs a status_port");
  boost::system::error_code ec;
  asio::ip::make_address(status_bind_address, ec);
  SERDP_CHECK_ARG(!ec, "ClientOptions.status_bind_address '", status_bind_address, "' is not an IP address");
  SERDP_CHECK_ARG(data_timeout.count() > 0, "ClientOptions.data_timeout must be > 0");
  SERDP_CHECK_ARG(connect_timeout.count() > 0, "ClientOptions.connect_timeout must be > 0");
  SERDP_CHECK_ARG(reconnect_backoff_min.count() > 0 && reconnect_backoff_max >= reconnect_backoff_min,
                  "ClientOptions: need 0 < reconnect_backoff_min <= reconnect_backoff_max");
  SERDP_CHECK_ARG(keepalive_interval.count() >= 0, "ClientOptions.keepalive_interval must be >= 0");
  config.Validate();
}

void ClientOptions::Describe(YamlWriter& y) const {
  y.Field("address", address);
  y.Field("data_port", static_cast<int>(data_port));
  y.Field("status_port", static_cast<int>(status_port));
  y.Field("status_bind_address", status_bind_address);
  y.Begin("config");  // FireConfig
  y.Field("range_m", config.range_m);
  y.Field("gain_percent", config.gain_percent);
  y.Field("gamma", static_cast<int>(config.gamma));
  y.Field("ping_rate", PingRateName(config.ping_rate));
  y.Field("master_mode", static_cast<int>(config.freq));  // 1 = 1.2 MHz, 2 = 2.1 MHz
  y.Field("data_bits", config.data_bits);
  y.Field("n_beams", config.n_beams);
  y.Field("gain_per_row", config.gain_per_row);
  y.Field("gain_assist", config.gain_assist);
  y.Field("version", config.version);
  y.Field("speed_of_sound", config.speed_of_sound);
  y.Field("salinity", config.salinity);
  y.Field("network_speed", static_cast<int>(config.network_speed));
  y.End();
  y.Field("data_timeout_ms", static_cast<int64_t>(data_timeout.count()));
  y.Field("connect_timeout_ms", static_cast<int64_t>(connect_timeout.count()));
  y.Field("reconnect_backoff_min_ms", static_cast<int64_t>(reconnect_backoff_min.count()));
  y.Field("reconnect_backoff_max_ms", static_cast<int64_t>(reconnect_backoff_max.count()));
  y.Field("keepalive_interval_ms", static_cast<int64_t>(keepalive_interval.count()));
  // clock: not an option of the run
}

struct Client::Impl : std::enable_shared_from_this<Impl> {
  enum class State { kIdle, kConnecting, kConnected, kWaiting };

  Impl(ClientOptions o, ClientCallbacks c) : opt(std::move(o)), cb(std::move(c)) {
    opt.Validate();
    clock = opt.clock ? opt.clock : &SteadyClock::Instance();
    cfg = opt.config;
    if (opt.address != "auto") target = opt.address;
  }

  ClientOptions opt;
  ClientCallbacks cb;
  Clock* clock;

  mutable std::mutex mu;  // guards counters, cfg, target, state_pub, running
  ClientCounters counters;
  FireConfig cfg;
  std::string target;
  bool is_connected = false;
  bool running = false;

  std::unique_ptr<asio::io_context> io;
  std::thread thread;
  std::unique_ptr<udp::socket> status_sock;
  std::array<uint8_t, 2048> status_buf{};
  udp::endpoint status_from;
  std::unique_ptr<tcp::socket> sock;
  std::unique_ptr<asio::steady_timer> watchdog;
  std::unique_ptr<asio::steady_timer> retry_timer;
  std::array<uint8_t, 1 << 16> rx{};
  StreamFramer framer;
  uint64_t gen = 0;
  State state = State::kIdle;
  SteadyTime last_rx{}, connect_started{}, last_fire{};
  std::chrono::milliseconds backoff{0};
  std::chrono::milliseconds warned_wait{0};  // largest retry wait warned about since the last ping
  SteadyTime started{};
  std::chrono::milliseconds discovery_warn{1000};  // next "no status yet" warning, doubling
  bool writing = false, fire_pending = false;
  bool ever_connected = false;

  template <typename F>
  void Count(F&& f) {
    std::lock_guard lock(mu);
    f(counters);
  }

  void Error(const std::string& what) {
    spdlog::debug("oculus client: {}", what);
    if (cb.on_error) cb.on_error(what);
  }

  // ---- lifecycle ---------------------------------------------------------------------
  void Start() {
    std::lock_guard lock(mu);
    if (running) return;
    io = std::make_unique<asio::io_context>(1);
    if (opt.status_port != 0) {
      status_sock = std::make_unique<udp::socket>(*io);
      const udp::endpoint ep(asio::ip::make_address(opt.status_bind_address), opt.status_port);
      boost::system::error_code ec;
      status_sock->open(ep.protocol(), ec);
      if (!ec) status_sock->set_option(asio::socket_base::reuse_address(true), ec);
      if (!ec) status_sock->set_option(asio::socket_base::broadcast(true), ec);
      if (!ec) status_sock->bind(ep, ec);
      SERDP_CHECK_THROW(!ec, IoError, "oculus client: cannot listen for status on ", opt.status_bind_address, ":",
                        opt.status_port, ": ", ec.message());
    }
    watchdog = std::make_unique<asio::steady_timer>(*io);
    retry_timer = std::make_unique<asio::steady_timer>(*io);
    backoff = opt.reconnect_backoff_min;
    warned_wait = std::chrono::milliseconds(0);
    started = std::chrono::steady_clock::now();
    discovery_warn = std::chrono::milliseconds(1000);
    state = State::kIdle;
    running = true;
    auto self = shared_from_this();
    asio::post(*io, [self] {
      if (self->status_sock) self->ReceiveStatus();
      if (!self->CurrentTarget().empty()) self->Connect();
      self->Watchdog();
    });
    thread = std::thread([self] {
      try {
        self->io->run();
      } catch (const std::exception& e) {
        spdlog::error("oculus client: io thread stopped: {}", e.what());
      }
    });
  }

  void Stop() {
    {
      std::lock_guard lock(mu);
      if (!running) return;
      running = false;
    }
    auto done = std::make_shared<std::promise<void>>();
    auto fut = done->get_future();
    auto self = shared_from_this();
    asio::post(*io, [self, done] {
      boost::system::error_code ec;
      if (self->status_sock) self->status_sock->close(ec);
      self->watchdog->cancel();
      self->retry_timer->cancel();
      if (self->sock) self->CloseSocket("client stopping", false);
      done->set_value();
    });
    fut.wait_for(std::chrono::seconds(2));
    io->stop();
    if (thread.joinable()) thread.join();
    Summarize();
    sock.reset();
    status_sock.reset();
    watchdog.reset();
    retry_timer.reset();
    io.reset();
    std::lock_guard lock(mu);
    is_connected = false;
  }

  // One line when the sonar never delivered: what was tried, for how long, and why it failed.
  void Summarize() {
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
    ClientCounters c;
    std::string t;
    {
      std::lock_guard lock(mu);
      c = counters;
      t = target;
    }
    if (c.pings > 0) return;
    if (t.empty()) {
      spdlog::warn("oculus client: no sonar found: no status broadcast on UDP port {} in {:.1f} s", opt.status_port, s);
    } else if (c.connects == 0) {
      spdlog::warn("oculus client: sonar {}:{} unreachable: {} connection attempts failed in {:.1f} s (last: {})", t,
                   opt.data_port, c.connect_failures, s, c.last_error.empty() ? "none finished" : c.last_error);
    } else {
      spdlog::warn("oculus client: no ping from {}:{} in {:.1f} s ({} connections, {} bytes{}{})", t, opt.data_port, s,
                   c.connects, c.bytes, c.last_error.empty() ? "" : "; last error: ", c.last_error);
    }
  }

  std::string CurrentTarget() {
    std::lock_guard lock(mu);
    return target;
  }

  // ---- status ------------------------------------------------------------------------
  void ReceiveStatus() {
    auto self = shared_from_this();
    status_sock->async_receive_from(asio::buffer(status_buf), status_from,
                                    [self](const boost::system::error_code& ec, size_t n) {
                                      if (ec == asio::error::operation_aborted || !self->status_sock->is_open()) return;
                                      if (!ec) self->HandleStatus(n);
                                      // Whatever happened, keep listening.
                                      self->ReceiveStatus();
                                    });
  }

  void HandleStatus(size_t n) {
    StatusMessage s;
    try {
      s = DecodeStatus(std::span<const uint8_t>(status_buf.data(), n));
    } catch (const FormatError& e) {
      Count([](ClientCounters& c) { ++c.status_invalid; });
      Error(std::string("status datagram ignored: ") + e.what());
      return;
    }
    Count([](ClientCounters& c) { ++c.status_received; });
    if (cb.on_status) cb.on_status(s);
    if (opt.address == "auto" && state == State::kIdle) {
      std::string ip = s.ip_addr ? IpToString(s.ip_addr) : status_from.address().to_string();
      {
        std::lock_guard lock(mu);
        target = ip;
      }
      spdlog::info("oculus client: discovered sonar {} (part {}) at {}", s.header.src_device_id, s.part_number, ip);
      Connect();
    } else if (state == State::kConnected) {
      KeepAlive();
    }
  }

  // ---- TCP ---------------------------------------------------------------------------
  void Connect() {
    const std::string ip = CurrentTarget();
    if (ip.empty()) {
      state = State::kIdle;
      return;
    }
    ++gen;
    const uint64_t g = gen;
    state = State::kConnecting;
    connect_started = std::chrono::steady_clock::now();
    sock = std::make_unique<tcp::socket>(*io);
    framer.Reset();
    writing = false;
    fire_pending = false;
    const tcp::endpoint ep(asio::ip::make_address_v4(ip), opt.data_port);
    auto self = shared_from_this();
    sock->async_connect(ep, [self, g, ep](const boost::system::error_code& ec) {
      if (g != self->gen) return;
      if (ec) {
        if (ec != asio::error::operation_aborted)
          self->Lost("connect to " + Endpoint(ep) + " failed: " + ec.message(), false);
        return;
      }
      self->OnConnected(ep);
    });
  }

  static std::string Endpoint(const tcp::endpoint& ep) {
    return ep.address().to_string() + ":" + std::to_string(ep.port());
  }

  void OnConnected(const tcp::endpoint& ep) {
    boost::system::error_code ec;
    sock->set_option(tcp::no_delay(true), ec);
    sock->set_option(asio::socket_base::keep_alive(true), ec);
    sock->set_option(asio::socket_base::receive_buffer_size(1 << 20), ec);
    state = State::kConnected;
    last_rx = std::chrono::steady_clock::now();
    {
      std::lock_guard lock(mu);
      is_connected = true;
      ++counters.connects;
      if (ever_connected) ++counters.reconnects;
    }
    ever_connected = true;
    spdlog::info("oculus client: connected to {}", Endpoint(ep));
    if (cb.on_connect) cb.on_connect(Endpoint(ep));
    Fire();
    Read(gen);
  }

  void Read(uint64_t g) {
    auto self = shared_from_this();
    sock->async_read_some(asio::buffer(rx), [self, g](const boost::system::error_code& ec, size_t n) {
      if (g != self->gen) return;
      if (ec) {
        if (ec != asio::error::operation_aborted)
          self->Lost(ec == asio::error::eof ? "connection closed by sonar" : "read failed: " + ec.message(), true);
        return;
      }
      self->HandleData(n);
      if (g == self->gen && self->state == State::kConnected) self->Read(g);
    });
  }

  void HandleData(size_t n) {
    const Timestamp t = clock->Now();  // receive time of everything completed by this read
    last_rx = std::chrono::steady_clock::now();
    const FramerStats before = framer.stats();
    framer.Push(std::span<const uint8_t>(rx.data(), n));
    bool got_ping = false;
    while (auto msg = framer.Pop()) {
      const MessageHeader h = DecodeHeader(**msg);
      Ping p{*msg, t};
      if (cb.on_message) cb.on_message(p);
      if (h.msg_id == static_cast<uint16_t>(MessageId::kSimplePingResult)) {
        const std::string err = ValidatePing(**msg);
        if (!err.empty()) {
          Count([](ClientCounters& c) { ++c.invalid; });
          Error(err);
          continue;
        }
        Count([](ClientCounters& c) { ++c.pings; });
        got_ping = true;
        backoff = opt.reconnect_backoff_min;
        warned_wait = std::chrono::milliseconds(0);
        if (cb.on_ping) cb.on_ping(p);
      } else if (h.msg_id == static_cast<uint16_t>(MessageId::kDummy)) {
        Count([](ClientCounters& c) { ++c.dummies; });
      } else if (h.msg_id == static_cast<uint16_t>(MessageId::kLogs)) {
        Count([](ClientCounters& c) { ++c.other_messages; });
        spdlog::info("oculus client: sonar log: {}",
                     std::string((*msg)->begin() + static_cast<std::ptrdiff_t>(kHeaderSize), (*msg)->end()));
      } else {
        Count([](ClientCounters& c) { ++c.other_messages; });
      }
      if (state != State::kConnected) break;  // the connection went away meanwhile
    }
    const FramerStats& after = framer.stats();
    Count([&](ClientCounters& c) {
      c.bytes += n;
      c.resyncs += after.resyncs - before.resyncs;
      c.skipped_bytes += after.skipped_bytes - before.skipped_bytes;
    });
    if (after.resyncs != before.resyncs) Error("garbage in the data stream, resynchronized");
    if (got_ping) KeepAlive();
  }

  void KeepAlive() {
    if (std::chrono::steady_clock::now() - last_fire >= opt.keepalive_interval) Fire();
  }

  void Fire() {
    if (state != State::kConnected) return;
    if (writing) {
      fire_pending = true;
      return;
    }
    FireConfig c;
    {
      std::lock_guard lock(mu);
      c = cfg;
    }
    auto bytes = MakeShared(c.Encode());
    writing = true;
    last_fire = std::chrono::steady_clock::now();
    const uint64_t g = gen;
    auto self = shared_from_this();
    asio::async_write(*sock, asio::buffer(*bytes), [self, g, bytes](const boost::system::error_code& ec, size_t) {
      if (g != self->gen) return;
      self->writing = false;
      if (ec) {
        if (ec != asio::error::operation_aborted) self->Lost("fire message send failed: " + ec.message(), true);
        return;
      }
      self->Count([](ClientCounters& k) { ++k.fires_sent; });
      if (self->fire_pending) {
        self->fire_pending = false;
        self->Fire();
      }
    });
  }

  void CloseSocket(const std::string& why, bool notify) {
    ++gen;  // invalidate outstanding handlers
    boost::system::error_code ec;
    if (sock) {
      sock->shutdown(tcp::socket::shutdown_both, ec);
      sock->close(ec);
    }
    const bool was_connected = state == State::kConnected;
    framer.Reset();
    writing = false;
    state = State::kIdle;
    {
      std::lock_guard lock(mu);
      is_connected = false;
      if (was_connected) ++counters.disconnects;
    }
    if (was_connected) {
      // Our own Stop() is no news; a connection the sonar or the network lost is.
      if (notify)
        spdlog::warn("oculus client: disconnected: {}", why);
      else
        spdlog::debug("oculus client: disconnected: {}", why);
      if (notify && cb.on_disconnect) cb.on_disconnect(why);
    }
  }

  // Connection lost or attempt failed: close and retry after the backoff.
  void Lost(const std::string& why, bool was_up) {
    if (!was_up) spdlog::debug("oculus client: {}", why);
    CloseSocket(why, true);
    if (!was_up) Error(why);
    state = State::kWaiting;
    const auto wait = backoff;
    backoff = std::min(backoff * 2, opt.reconnect_backoff_max);
    uint64_t failures = 0;
    {
      std::lock_guard lock(mu);
      if (!was_up) failures = ++counters.connect_failures;
      counters.last_error = why;
    }
    // Loud but bounded: one warning per doubling of the retry interval (reset by a ping).
    if (!was_up && wait > warned_wait) {
      warned_wait = wait;
      spdlog::warn("oculus client: {} (attempt {}); retrying in {:.1f} s", why, failures,
                   std::chrono::duration<double>(wait).count());
    }
    retry_timer->expires_after(wait);
    auto self = shared_from_this();
    retry_timer->async_wait([self](const boost::system::error_code& ec) {
      if (ec || self->state != State::kWaiting) return;
      self->state = State::kIdle;
      // With discovery, wait for the next status unless an address is known.
      if (!self->CurrentTarget().empty()) self->Connect();
    });
  }

  void Watchdog() {
    const auto now = std::chrono::steady_clock::now();
    if (status_sock && !ever_connected && CurrentTarget().empty() && now - started >= discovery_warn) {
      spdlog::warn("oculus client: no sonar status broadcast on UDP port {} for {:.0f} s; still listening",
                   opt.status_port, std::chrono::duration<double>(discovery_warn).count());
      discovery_warn *= 2;
    }
    if (state == State::kConnected && now - last_rx > opt.data_timeout) {
      Count([](ClientCounters& c) { ++c.timeouts; });
      Lost("no data for " + std::to_string(opt.data_timeout.count()) + " ms", true);
    } else if (state == State::kConnecting && now - connect_started > opt.connect_timeout) {
      Lost("connect timed out", false);
    }
    const auto period = std::clamp(std::min(opt.data_timeout, opt.connect_timeout) / 4, std::chrono::milliseconds(10),
                                   std::chrono::milliseconds(250));
    watchdog->expires_after(period);
    auto self = shared_from_this();
    watchdog->async_wait([self](const boost::system::error_code& ec) {
      if (!ec) self->Watchdog();
    });
  }
};

Client::Client(ClientOptions options, ClientCallbacks callbacks)
    : impl_(std::make_shared<Impl>(std::move(options), std::move(callbacks))) {}

Client::~Client() { Stop(); }
void Client::Start() { impl_->Start(); }
void Client::Stop() { impl_->Stop(); }

bool Client::running() const {
  std::lock_guard lock(impl_->mu);
  return impl_->running;
}

void Client::SetConfig(const FireConfig& config) {
  config.Validate();
  std::lock_guard lock(impl_->mu);
  impl_->cfg = config;
  if (!impl_->running) return;
  auto impl = impl_;
  asio::post(*impl->io, [impl] { impl->Fire(); });
}

FireConfig Client::config() const {
  std::lock_guard lock(impl_->mu);
  return impl_->cfg;
}

bool Client::connected() const {
  std::lock_guard lock(impl_->mu);
  return impl_->is_connected;
}

std::string Client::sonar_address() const {
  std::lock_guard lock(impl_->mu);
  return impl_->target;
}

ClientCounters Client::counters() const {
  std::lock_guard lock(impl_->mu);
  return impl_->counters;
}

}  // namespace serdp::oculus
