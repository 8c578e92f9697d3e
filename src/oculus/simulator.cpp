// Simulator server: one io thread, one acceptor, one UDP status sender, one session per
// TCP client. All session state lives on the io thread; the public methods post to it.
#include "oculus/simulator.h"

#include <spdlog/spdlog.h>

#include <atomic>
#include <deque>
#include <future>
#include <list>
#include <mutex>
#include <optional>
#include <random>
#include <thread>
#include <utility>

#include "core/error.h"
#include "oculus/asio.h"
#include "oculus/framer.h"

namespace serdp::oculus {

namespace asio = boost::asio;
using asio::ip::tcp;
using asio::ip::udp;
using SteadyTime = std::chrono::steady_clock::time_point;

void SimulatorOptions::Validate() const {
  boost::system::error_code ec;
  asio::ip::make_address(bind_address, ec);
  SERDP_CHECK_ARG(!ec, "SimulatorOptions.bind_address '", bind_address, "' is not an IP address");
  asio::ip::make_address_v4(status_address, ec);
  SERDP_CHECK_ARG(!ec, "SimulatorOptions.status_address '", status_address, "' is not an IPv4 address");
  if (!advertised_ip.empty()) {
    asio::ip::make_address_v4(advertised_ip, ec);
    SERDP_CHECK_ARG(!ec, "SimulatorOptions.advertised_ip '", advertised_ip, "' is not an IPv4 address");
  }
  SERDP_CHECK_ARG(status_port != 0, "SimulatorOptions.status_port must be > 0");
  SERDP_CHECK_ARG(status_interval.count() > 0, "SimulatorOptions.status_interval must be > 0");
  SERDP_CHECK_ARG(dummy_interval.count() > 0, "SimulatorOptions.dummy_interval must be > 0");
  SERDP_CHECK_ARG(max_ping_hz >= 0, "SimulatorOptions.max_ping_hz must be >= 0");
}

struct SimulatorServer::Impl {
  struct Session;
  using SessionPtr = std::shared_ptr<Session>;

  struct Outgoing {
    SharedBytes bytes;
    bool close_after = false;
    bool is_ping = false;
  };

  struct Session : std::enable_shared_from_this<Session> {
    Session(Impl* o, tcp::socket s) : owner(o), socket(std::move(s)), ping_timer(socket.get_executor()) {}
    Impl* owner;
    tcp::socket socket;
    asio::steady_timer ping_timer;
    std::array<uint8_t, 4096> rx{};
    StreamFramer framer{1u << 16};  // clients only send small messages
    std::deque<Outgoing> tx;
    bool writing = false;
    bool fired = false;
    bool closed = false;
    bool timer_armed = false;
    FireConfig cfg;
    std::optional<Bytes> v1_tail_header;  // a zero-payload fire header waiting for its body
    SteadyTime next_ping{};
    std::string peer;
  };

  explicit Impl(SimulatorOptions o) : opt(std::move(o)) {
    opt.Validate();
    if (!opt.source) opt.source = MakeSyntheticSource();
    clock = opt.clock ? opt.clock : &SteadyClock::Instance();
    advertised = opt.advertised_ip;
    if (advertised.empty())
      advertised = (opt.bind_address == "0.0.0.0" || opt.bind_address == "::") ? "127.0.0.1" : opt.bind_address;
  }

  SimulatorOptions opt;
  Clock* clock;
  std::string advertised;
  mutable std::mutex mu;  // guards stats, last_cfg, running flag, callback
  SimulatorStats stats;
  FireConfig last_cfg;
  PingSentCallback ping_cb;
  bool running = false;
  uint16_t bound_port = 0;

  std::unique_ptr<asio::io_context> io;
  std::unique_ptr<tcp::acceptor> acceptor;
  std::unique_ptr<udp::socket> status_socket;
  std::unique_ptr<asio::steady_timer> status_timer;
  udp::endpoint status_dest;
  std::thread thread;
  std::list<SessionPtr> sessions;
  bool broadcasting = true;
  SteadyTime stall_until{};
  size_t pending_garbage = 0;
  uint32_t next_ping_id = 1;
  uint32_t last_client_ip = 0;
  std::mt19937_64 rng{12345};
  SteadyTime started{};

  void Bump(uint64_t SimulatorStats::*field, uint64_t n = 1) {
    std::lock_guard lock(mu);
    stats.*field += n;
  }

  // ---- lifecycle ---------------------------------------------------------------------
  void Start() {
    std::lock_guard lock(mu);
    if (running) return;
    io = std::make_unique<asio::io_context>(1);
    const auto bind = asio::ip::make_address(opt.bind_address);
    acceptor = std::make_unique<tcp::acceptor>(*io);
    boost::system::error_code ec;
    const tcp::endpoint ep(bind, opt.data_port);
    acceptor->open(ep.protocol(), ec);
    if (!ec) acceptor->set_option(asio::socket_base::reuse_address(true), ec);
    if (!ec) acceptor->bind(ep, ec);
    if (!ec) acceptor->listen(asio::socket_base::max_listen_connections, ec);
    SERDP_CHECK_THROW(!ec, Error, "oculus simulator: cannot listen on ", opt.bind_address, ":", opt.data_port, ": ",
                      ec.message());
    bound_port = acceptor->local_endpoint().port();
    status_socket = std::make_unique<udp::socket>(*io);
    status_socket->open(udp::v4(), ec);
    SERDP_CHECK_THROW(!ec, Error, "oculus simulator: cannot open UDP socket: ", ec.message());
    if (opt.broadcast) status_socket->set_option(asio::socket_base::broadcast(true), ec);
    status_dest = udp::endpoint(asio::ip::make_address_v4(opt.status_address), opt.status_port);
    status_timer = std::make_unique<asio::steady_timer>(*io);
    broadcasting = true;
    started = std::chrono::steady_clock::now();
    stats.clients_connected = 0;
    running = true;
    DoAccept();
    asio::post(*io, [this] { StatusTick(); });
    thread = std::thread([this] {
      try {
        io->run();
      } catch (const std::exception& e) {
        spdlog::error("oculus simulator: io thread stopped: {}", e.what());
      }
    });
    spdlog::info("oculus simulator: listening on {}:{}, status to {}:{} every {} ms", opt.bind_address, bound_port,
                 opt.status_address, opt.status_port, opt.status_interval.count());
  }

  void Stop() {
    {
      std::lock_guard lock(mu);
      if (!running) return;
      running = false;
    }
    // Close everything on the io thread (clients see a clean FIN), then stop it.
    auto done = std::make_shared<std::promise<void>>();
    std::future<void> closed = done->get_future();
    asio::post(*io, [this, done] {
      boost::system::error_code ec;
      acceptor->close(ec);
      status_timer->cancel();
      status_socket->close(ec);
      for (auto& s : sessions) CloseSession(s, "server stopping", false);
      sessions.clear();
      done->set_value();
    });
    closed.wait_for(std::chrono::seconds(2));
    io->stop();
    if (thread.joinable()) thread.join();
    sessions.clear();
    status_timer.reset();
    status_socket.reset();
    acceptor.reset();
    io.reset();
    std::lock_guard lock(mu);
    stats.clients_connected = 0;
    spdlog::info("oculus simulator: stopped");
  }

  // ---- status broadcast --------------------------------------------------------------
  Bytes StatusDatagram() {
    StatusMessage s;
    s.header.src_device_id = opt.device_id;
    s.header.msg_id = 0;
    s.device_id = opt.device_id;
    s.device_type = static_cast<uint16_t>(DeviceType::kImagingSonar);
    s.part_number = opt.part_number;
    s.status = static_cast<uint32_t>(MasterStatus::kMainRun) | (sessions.empty() ? 0u : status_bits::kMainConnected);
    s.version = {0x02010005, 20240101, 0x02010005, 20240101, 0x00010002, 20240101};
    s.ip_addr = IpFromString(advertised);
    s.ip_mask = IpFromString("255.255.255.0");
    s.connected_ip_addr = sessions.empty() ? 0 : last_client_ip;
    s.mac = {0x00, 0x1e, 0xd4, 0x00, 0x00, static_cast<uint8_t>(opt.device_id & 0xff)};
    for (size_t i = 0; i < s.temperature.size(); ++i) s.temperature[i] = 24.0 + 0.5 * static_cast<double>(i);
    s.pressure = 1.013;
    return EncodeStatus(s);
  }

  void StatusTick() {
    if (!status_socket || !status_socket->is_open()) return;
    if (broadcasting) SendDatagram(MakeShared(StatusDatagram()), true);
    status_timer->expires_after(opt.status_interval);
    status_timer->async_wait([this](const boost::system::error_code& ec) {
      if (!ec) StatusTick();
    });
  }

  void SendDatagram(SharedBytes d, bool is_status) {
    status_socket->async_send_to(asio::buffer(*d), status_dest,
                                 [this, d, is_status](const boost::system::error_code& ec, size_t) {
                                   if (ec) {
                                     spdlog::debug("oculus simulator: status send failed: {}", ec.message());
                                   } else if (is_status) {
                                     Bump(&SimulatorStats::status_sent);
                                   }
                                 });
  }

  // ---- TCP ---------------------------------------------------------------------------
  void DoAccept() {
    acceptor->async_accept([this](const boost::system::error_code& ec, tcp::socket sock) {
      if (ec) {
        if (ec != asio::error::operation_aborted) {
          spdlog::warn("oculus simulator: accept failed: {}", ec.message());
          if (acceptor->is_open()) DoAccept();
        }
        return;
      }
      boost::system::error_code e2;
      sock.set_option(tcp::no_delay(true), e2);
      auto s = std::make_shared<Session>(this, std::move(sock));
      const auto remote = s->socket.remote_endpoint(e2);
      s->peer = e2 ? "?" : remote.address().to_string() + ":" + std::to_string(remote.port());
      if (!e2 && remote.address().is_v4()) last_client_ip = IpFromString(remote.address().to_v4().to_string());
      sessions.push_back(s);
      {
        std::lock_guard lock(mu);
        ++stats.clients_accepted;
        stats.clients_connected = sessions.size();
      }
      spdlog::info("oculus simulator: client {} connected ({} connected)", s->peer, sessions.size());
      DoRead(s);
      DoAccept();
    });
  }

  void CloseSession(const SessionPtr& s, const std::string& why, bool erase = true) {
    if (s->closed) return;
    s->closed = true;
    boost::system::error_code ec;
    s->ping_timer.cancel();
    s->socket.shutdown(tcp::socket::shutdown_both, ec);
    s->socket.close(ec);
    if (erase) sessions.remove(s);
    {
      std::lock_guard lock(mu);
      stats.clients_connected = sessions.size();
    }
    spdlog::info("oculus simulator: client {} disconnected: {}", s->peer, why);
  }

  void DoRead(const SessionPtr& s) {
    s->socket.async_read_some(asio::buffer(s->rx), [this, s](const boost::system::error_code& ec, size_t n) {
      if (s->closed) return;
      if (ec) {
        CloseSession(s, ec == asio::error::eof ? "closed by client" : ec.message());
        return;
      }
      const uint64_t resyncs_before = s->framer.stats().resyncs;
      s->framer.Push(std::span<const uint8_t>(s->rx.data(), n));
      while (true) {
        if (s->v1_tail_header) {
          // Blueprint's viewer sends a zeroed v1 fire struct: header says 0 payload bytes,
          // but the 37 fire bytes follow anyway.
          auto tail = s->framer.Take(kFireV1Size - kHeaderSize);
          if (!tail) break;
          Bytes whole = *s->v1_tail_header;
          whole.insert(whole.end(), tail->begin(), tail->end());
          s->v1_tail_header.reset();
          HandleMessage(s, whole);
          continue;
        }
        auto msg = s->framer.Pop();
        if (!msg) break;
        const MessageHeader h = DecodeHeader(**msg);
        if (h.msg_id == static_cast<uint16_t>(MessageId::kSimpleFire) && h.payload_size == 0) {
          s->v1_tail_header = **msg;
          continue;
        }
        HandleMessage(s, **msg);
      }
      const uint64_t dr = s->framer.stats().resyncs - resyncs_before;
      if (dr) Bump(&SimulatorStats::invalid_messages, dr);
      DoRead(s);
    });
  }

  void HandleMessage(const SessionPtr& s, const Bytes& m) {
    const MessageHeader h = DecodeHeader(m);
    if (h.msg_id == static_cast<uint16_t>(MessageId::kSimpleFire)) {
      // The struct version follows the size (Blueprint sends v1 with msgVersion 0).
      const int version = m.size() >= kFireV2Size ? 2 : m.size() >= kFireV1Size ? 1 : 0;
      if (version == 0) {
        spdlog::warn("oculus simulator: client {}: fire message of {} bytes ignored", s->peer, m.size());
        Bump(&SimulatorStats::invalid_messages);
        return;
      }
      FireMessage f = DecodeFireMessage(m, version);
      f.header.msg_version = static_cast<uint16_t>(version);
      FireConfig cfg = FireConfig::FromMessage(f);
      // Clamp what a real sonar would refuse instead of dropping the client.
      if (cfg.freq != FreqMode::kLowFrequency && cfg.freq != FreqMode::kHighFrequency)
        cfg.freq = FreqMode::kHighFrequency;
      const double max_range = cfg.freq == FreqMode::kLowFrequency ? 40.0 : 10.0;
      if (!(cfg.range_m > 0)) cfg.range_m = 1.0;
      cfg.range_m = std::min(cfg.range_m, max_range);
      if (!(cfg.gain_percent > 0 && cfg.gain_percent <= 100)) cfg.gain_percent = 50;
      if (cfg.data_bits == 32 && cfg.version == 1) cfg.data_bits = 16;
      if (!(cfg.speed_of_sound == 0 || (cfg.speed_of_sound >= 1300 && cfg.speed_of_sound <= 1700)))
        cfg.speed_of_sound = 0;
      if (!(cfg.salinity >= 0 && cfg.salinity <= 50)) cfg.salinity = 0;
      const bool changed = !s->fired || !(cfg == s->cfg);
      s->cfg = cfg;
      s->fired = true;
      {
        std::lock_guard lock(mu);
        ++stats.fire_messages;
        last_cfg = cfg;
      }
      if (changed) spdlog::info("oculus simulator: client {} config: {}", s->peer, ToString(cfg));
      if (!s->timer_armed) {
        s->next_ping = std::chrono::steady_clock::now();
        ArmPing(s);
      }
    } else if (h.msg_id == static_cast<uint16_t>(MessageId::kUserConfig) && m.size() >= kUserConfigMsgSize) {
      UserConfigMessage req = DecodeUserConfig(m);
      UserConfigMessage rep;
      rep.header.src_device_id = opt.device_id;
      rep.ip_addr = req.ip_addr ? req.ip_addr : IpFromString(advertised);
      rep.ip_mask = req.ip_addr ? req.ip_mask : IpFromString("255.255.255.0");
      rep.dhcp_enable = req.ip_addr ? req.dhcp_enable : 0;
      Queue(s, {MakeShared(EncodeUserConfig(rep)), false, false});
    } else {
      spdlog::debug("oculus simulator: client {}: ignoring message 0x{:x}", s->peer, h.msg_id);
    }
  }

  void ArmPing(const SessionPtr& s) {
    s->timer_armed = true;
    s->ping_timer.expires_at(s->next_ping);
    s->ping_timer.async_wait([this, s](const boost::system::error_code& ec) {
      s->timer_armed = false;
      if (ec || s->closed) return;
      PingTick(s);
    });
  }

  void PingTick(const SessionPtr& s) {
    const auto now = std::chrono::steady_clock::now();
    if (now < stall_until) {
      s->next_ping = stall_until;
      ArmPing(s);
      return;
    }
    if (s->cfg.ping_rate == PingRate::kStandby) {
      Queue(s, {MakeShared(EncodeHeaderOnly(MessageId::kDummy, opt.device_id)), false, false});
      Bump(&SimulatorStats::dummies_sent);
      s->next_ping = now + opt.dummy_interval;
      ArmPing(s);
      return;
    }
    double hz = PingRateMaxHz(s->cfg.ping_rate);
    if (opt.max_ping_hz > 0) hz = std::min(hz, opt.max_ping_hz);
    SendPing(s);
    const auto period = std::chrono::duration_cast<SteadyTime::duration>(std::chrono::duration<double>(1.0 / hz));
    s->next_ping += period;
    if (s->next_ping < now) s->next_ping = now + period;  // fell behind: don't burst
    if (!s->closed) ArmPing(s);
  }

  SharedBytes MakePing(const SessionPtr& s) {
    const Timestamp t = clock->Now();
    if (SharedBytes rec = opt.source->NextRecorded(s->cfg, t)) return rec;
    SonarImage img = opt.source->Render(s->cfg, s->cfg.n_beams, t);
    SERDP_CHECK_THROW(img.n_beams == s->cfg.n_beams, Error, "PingSource rendered ", img.n_beams, " beams, asked for ",
                      s->cfg.n_beams);
    PingContent c = ToPingContent(img, s->cfg);
    c.ping_id = next_ping_id++;
    c.src_device_id = opt.device_id;
    c.ping_start_time = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
    c.temperature = 24.0;
    c.pressure = 1.013;
    return MakeShared(BuildPing(s->cfg, c));
  }

  void SendPing(const SessionPtr& s) {
    SharedBytes ping;
    try {
      ping = MakePing(s);
    } catch (const std::exception& e) {
      spdlog::error("oculus simulator: cannot make ping: {}", e.what());
      return;
    }
    if (pending_garbage > 0) {
      Bytes g(pending_garbage);
      for (auto& b : g) {
        b = static_cast<uint8_t>(rng());
        if (b == 0x53) b = 0x52;  // never a magic: the garbage run is exactly this long
      }
      Queue(s, {MakeShared(std::move(g)), false, false});
      pending_garbage = 0;
    }
    if (s->tx.size() >= 16) {
      uint64_t dropped;
      {
        std::lock_guard lock(mu);
        dropped = ++stats.pings_dropped;
      }
      if (dropped % 100 == 1)
        spdlog::warn("oculus simulator: client {} is slow, {} pings dropped so far", s->peer, dropped);
      return;
    }
    Queue(s, {ping, false, true});
  }

  void Queue(const SessionPtr& s, Outgoing o) {
    if (s->closed) return;
    s->tx.push_back(std::move(o));
    if (!s->writing) DoWrite(s);
  }

  void DoWrite(const SessionPtr& s) {
    if (s->tx.empty() || s->closed) {
      s->writing = false;
      return;
    }
    s->writing = true;
    const Outgoing& o = s->tx.front();
    if (o.is_ping) {
      PingSentCallback cb;
      {
        std::lock_guard lock(mu);
        cb = ping_cb;
      }
      if (cb) cb(o.bytes, clock->Now());
    }
    asio::async_write(s->socket, asio::buffer(*o.bytes), [this, s](const boost::system::error_code& ec, size_t n) {
      if (s->closed) return;
      if (ec) {
        CloseSession(s, "write failed: " + ec.message());
        return;
      }
      const Outgoing done = std::move(s->tx.front());
      s->tx.pop_front();
      {
        std::lock_guard lock(mu);
        stats.bytes_sent += n;
        if (done.is_ping) ++stats.pings_sent;
      }
      if (done.close_after) {
        CloseSession(s, "fault injection: truncated message");
        return;
      }
      DoWrite(s);
    });
  }

  void InjectOnIo(Fault f, std::chrono::milliseconds d, size_t bytes) {
    switch (f) {
      case Fault::kDropConnections: {
        auto copy = sessions;
        for (auto& s : copy) CloseSession(s, "fault injection: drop");
        break;
      }
      case Fault::kStall:
        stall_until = std::chrono::steady_clock::now() + d;
        break;
      case Fault::kGarbage:
        pending_garbage = bytes ? bytes : 1000;
        break;
      case Fault::kTruncatedMessage:
        for (auto& s : std::list<SessionPtr>(sessions)) {
          if (!s->fired) continue;
          SharedBytes p;
          try {
            p = MakePing(s);
          } catch (const std::exception& e) {
            spdlog::error("oculus simulator: cannot make ping: {}", e.what());
            continue;
          }
          Queue(s,
                {MakeShared(Bytes(p->begin(), p->begin() + static_cast<std::ptrdiff_t>(p->size() / 2))), true, false});
        }
        break;
      case Fault::kOversizedMessage:
        for (auto& s : sessions) {
          MessageHeader h;
          h.src_device_id = opt.device_id;
          h.msg_id = static_cast<uint16_t>(MessageId::kSimplePingResult);
          h.msg_version = 2;
          h.payload_size = kMaxMessageSize + 1000;
          Bytes b(kHeaderSize + 64, 0x11);
          EncodeHeader(h, b);
          Queue(s, {MakeShared(std::move(b)), false, false});
        }
        break;
      case Fault::kStopBroadcast:
        broadcasting = false;
        break;
      case Fault::kResumeBroadcast:
        broadcasting = true;
        break;
    }
  }
};

SimulatorServer::SimulatorServer(SimulatorOptions options) : impl_(std::make_unique<Impl>(std::move(options))) {}
SimulatorServer::~SimulatorServer() { Stop(); }
void SimulatorServer::Start() { impl_->Start(); }
void SimulatorServer::Stop() { impl_->Stop(); }

bool SimulatorServer::running() const {
  std::lock_guard lock(impl_->mu);
  return impl_->running;
}

uint16_t SimulatorServer::data_port() const {
  std::lock_guard lock(impl_->mu);
  return impl_->bound_port;
}

SimulatorStats SimulatorServer::stats() const {
  std::lock_guard lock(impl_->mu);
  return impl_->stats;
}

FireConfig SimulatorServer::last_config() const {
  std::lock_guard lock(impl_->mu);
  return impl_->last_cfg;
}

void SimulatorServer::Inject(Fault fault, std::chrono::milliseconds duration, size_t bytes) {
  std::lock_guard lock(impl_->mu);
  if (!impl_->running) return;
  Impl* impl = impl_.get();
  asio::post(*impl->io, [impl, fault, duration, bytes] { impl->InjectOnIo(fault, duration, bytes); });
}

void SimulatorServer::SendStatusDatagram(const Bytes& datagram) {
  std::lock_guard lock(impl_->mu);
  if (!impl_->running) return;
  Impl* impl = impl_.get();
  SharedBytes d = MakeShared(datagram);
  asio::post(*impl->io, [impl, d] {
    if (impl->status_socket && impl->status_socket->is_open()) impl->SendDatagram(d, false);
  });
}

void SimulatorServer::SetPingSentCallback(PingSentCallback cb) {
  std::lock_guard lock(impl_->mu);
  impl_->ping_cb = std::move(cb);
}

}  // namespace serdp::oculus
