// Client <-> simulator over real loopback sockets on ephemeral ports.
#include <gtest/gtest.h>

#include <condition_variable>
#include <fstream>
#include <map>
#include <mutex>
#include <thread>

#include "oculus/asio.h"
#include "oculus/client.h"
#include "oculus/simulator.h"
#include "test_util.h"

namespace serdp::oculus {
namespace {

using namespace std::chrono_literals;

// A UDP port that is free right now (bind to 0, read it back).
uint16_t FreeUdpPort() {
  boost::asio::io_context io;
  boost::asio::ip::udp::socket s(io, boost::asio::ip::udp::endpoint(boost::asio::ip::make_address("127.0.0.1"), 0));
  return s.local_endpoint().port();
}

uint16_t FreeTcpPort() {
  boost::asio::io_context io;
  boost::asio::ip::tcp::acceptor a(io, boost::asio::ip::tcp::endpoint(boost::asio::ip::make_address("127.0.0.1"), 0));
  return a.local_endpoint().port();
}

template <typename Pred>
bool WaitFor(Pred pred, std::chrono::milliseconds timeout = 20s) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < end) {
    if (pred()) return true;
    std::this_thread::sleep_for(5ms);
  }
  return pred();
}

FireConfig FastConfig() {
  FireConfig c;
  c.range_m = 1.0;
  c.ping_rate = PingRate::kHighest;  // 40 Hz
  return c;
}

SimulatorOptions SimOptions(uint16_t status_port, uint16_t data_port = 0) {
  SimulatorOptions o;
  o.data_port = data_port;
  o.status_port = status_port;
  o.status_interval = 50ms;
  return o;
}

ClientOptions ClientOpts(uint16_t data_port, uint16_t status_port, std::string address = "127.0.0.1") {
  ClientOptions o;
  o.address = std::move(address);
  o.data_port = data_port;
  o.status_port = status_port;
  o.status_bind_address = "127.0.0.1";
  o.config = FastConfig();
  o.data_timeout = 500ms;
  o.reconnect_backoff_min = 20ms;
  o.reconnect_backoff_max = 200ms;
  o.keepalive_interval = 100ms;
  return o;
}

// Collects delivered pings.
struct Sink {
  std::mutex mu;
  std::vector<Ping> pings;
  std::vector<std::string> disconnects;
  std::vector<StatusMessage> statuses;
  ClientCallbacks Callbacks() {
    ClientCallbacks cb;
    cb.on_ping = [this](const Ping& p) {
      std::lock_guard l(mu);
      pings.push_back(p);
    };
    cb.on_disconnect = [this](const std::string& why) {
      std::lock_guard l(mu);
      disconnects.push_back(why);
    };
    cb.on_status = [this](const StatusMessage& s) {
      std::lock_guard l(mu);
      statuses.push_back(s);
    };
    return cb;
  }
  size_t count() {
    std::lock_guard l(mu);
    return pings.size();
  }
  std::vector<Ping> copy() {
    std::lock_guard l(mu);
    return pings;
  }
};

TEST(Loopback, PingsArriveIntactAndInOrder) {
  const uint16_t sport = FreeUdpPort();
  SimulatorServer sim(SimOptions(sport));
  std::mutex mu;
  std::map<uint32_t, SharedBytes> sent;
  sim.SetPingSentCallback([&](const SharedBytes& b, Timestamp) {
    std::lock_guard l(mu);
    sent[PingView(b).ping_id()] = b;
  });
  sim.Start();
  Sink sink;
  Client client(ClientOpts(sim.data_port(), sport), sink.Callbacks());
  client.Start();
  ASSERT_TRUE(WaitFor([&] { return sink.count() >= 25; }));
  client.Stop();
  sim.Stop();  // the callback uses locals declared after the server
  const auto pings = sink.copy();
  std::lock_guard l(mu);
  for (size_t i = 0; i < pings.size(); ++i) {
    const PingView v = pings[i].View();
    if (i > 0) {
      EXPECT_EQ(v.ping_id(), pings[i - 1].View().ping_id() + 1) << "ping " << i;
      EXPECT_GE(pings[i].t, pings[i - 1].t);
    }
    ASSERT_TRUE(sent.count(v.ping_id()));
    EXPECT_EQ(*pings[i].data, *sent[v.ping_id()]) << "ping " << v.ping_id() << " altered in transit";
    EXPECT_EQ(v.n_beams(), 256);
    EXPECT_EQ(v.data_size_bits(), 8);
    EXPECT_EQ(v.version(), 2);
    EXPECT_NEAR(v.max_range(), 1.0, 0.003);
    EXPECT_EQ(v.header().src_device_id, 7892);
  }
  const ClientCounters c = client.counters();
  EXPECT_EQ(c.pings, pings.size());
  EXPECT_EQ(c.resyncs, 0u);
  EXPECT_EQ(c.invalid, 0u);
  EXPECT_EQ(c.connects, 1u);
  EXPECT_GE(c.fires_sent, 1u);
  EXPECT_GE(c.bytes, pings.size() * pings[0].data->size());
}

TEST(Loopback, ConfigChangesReachSimulatorAndComeBack) {
  const uint16_t sport = FreeUdpPort();
  SimulatorServer sim(SimOptions(sport));
  sim.Start();
  Sink sink;
  Client client(ClientOpts(sim.data_port(), sport), sink.Callbacks());
  client.Start();
  ASSERT_TRUE(WaitFor([&] { return sink.count() >= 2; }));

  std::vector<FireConfig> configs;
  {
    FireConfig c = FastConfig();
    c.ping_rate = PingRate::kNormal;  // 10 Hz: big pings on a loaded machine
    c.data_bits = 16;
    c.n_beams = 512;
    c.gain_per_row = true;
    c.range_m = 1.2;
    c.gain_percent = 70;
    c.gamma = 200;
    c.freq = FreqMode::kLowFrequency;
    c.version = 1;
    configs.push_back(c);
    c.version = 2;
    c.data_bits = 32;
    c.gain_per_row = false;
    c.n_beams = 256;
    c.freq = FreqMode::kHighFrequency;
    c.speed_of_sound = 1450;
    c.salinity = 35;
    c.gain_assist = true;
    configs.push_back(c);
    c.data_bits = 8;
    c.gain_per_row = true;
    configs.push_back(c);
  }
  for (const FireConfig& want : configs) {
    client.SetConfig(want);
    ASSERT_TRUE(WaitFor([&] {
      const auto p = sink.copy();
      return !p.empty() && p.back().View().fire_config().SameImaging(want);
    })) << ToString(want);
    EXPECT_TRUE(sim.last_config().SameImaging(want));
    const PingView v = sink.copy().back().View();
    EXPECT_EQ(v.version(), want.version);
    EXPECT_EQ(v.data_size_bits(), want.data_bits);
    EXPECT_EQ(v.n_beams(), want.n_beams);
    EXPECT_EQ(v.has_gains(), want.gain_per_row);
    EXPECT_NEAR(v.max_range(), want.range_m, 0.005);
    EXPECT_DOUBLE_EQ(v.fire().gain_percent, want.gain_percent);
    EXPECT_DOUBLE_EQ(v.frequency(), want.freq == FreqMode::kLowFrequency ? 1.2e6 : 2.1e6);
    if (want.speed_of_sound > 0) {
      EXPECT_DOUBLE_EQ(v.speed_of_sound(), want.speed_of_sound);
    }
    // The samples use the data size asked for: wider sizes carry values an 8-bit ping can't.
    uint32_t mx = 0;
    for (int r = 0; r < v.n_ranges(); ++r)
      for (int b = 0; b < v.n_beams(); ++b) mx = std::max(mx, v.sample(r, b));
    EXPECT_GT(mx, want.data_bits == 8 ? 16u : want.data_bits == 16 ? 4096u : 1u << 28) << want.data_bits;
  }
  EXPECT_EQ(client.counters().invalid, 0u);
}

TEST(Loopback, SimulatorRestartedClientReconnectsAndContinues) {
  const uint16_t sport = FreeUdpPort();
  const uint16_t dport = FreeTcpPort();
  auto sim = std::make_unique<SimulatorServer>(SimOptions(sport, dport));
  sim->Start();
  Sink sink;
  Client client(ClientOpts(dport, sport), sink.Callbacks());
  client.Start();
  ASSERT_TRUE(WaitFor([&] { return sink.count() >= 5; }));
  sim->Stop();
  sim.reset();
  ASSERT_TRUE(WaitFor([&] { return !client.connected(); }));
  const size_t before = sink.count();
  std::this_thread::sleep_for(300ms);  // several failed reconnect attempts while down
  EXPECT_EQ(sink.count(), before);
  sim = std::make_unique<SimulatorServer>(SimOptions(sport, dport));
  sim->Start();
  ASSERT_TRUE(WaitFor([&] { return sink.count() >= before + 5; }));
  const ClientCounters c = client.counters();
  EXPECT_GE(c.reconnects, 1u);
  EXPECT_GE(c.disconnects, 1u);
  EXPECT_EQ(c.connects, c.reconnects + 1);
  {
    std::lock_guard l(sink.mu);
    EXPECT_FALSE(sink.disconnects.empty());
  }
  // The new server numbers pings from 1 again; they are in order after the restart.
  const auto p = sink.copy();
  for (size_t i = before + 1; i < p.size(); ++i) EXPECT_EQ(p[i].View().ping_id(), p[i - 1].View().ping_id() + 1);
}

TEST(Loopback, GarbageAndOversizedHeadersAreSkippedAndCounted) {
  const uint16_t sport = FreeUdpPort();
  SimulatorServer sim(SimOptions(sport));
  sim.Start();
  Sink sink;
  Client client(ClientOpts(sim.data_port(), sport), sink.Callbacks());
  client.Start();
  ASSERT_TRUE(WaitFor([&] { return sink.count() >= 3; }));
  sim.Inject(Fault::kGarbage, 0ms, 5000);
  ASSERT_TRUE(WaitFor([&] { return client.counters().resyncs >= 1; }));
  size_t n = sink.count();
  ASSERT_TRUE(WaitFor([&] { return sink.count() >= n + 3; }));
  ClientCounters c = client.counters();
  EXPECT_EQ(c.resyncs, 1u);
  EXPECT_EQ(c.skipped_bytes, 5000u);
  EXPECT_EQ(c.connects, 1u);  // no reconnect needed

  sim.Inject(Fault::kOversizedMessage);
  ASSERT_TRUE(WaitFor([&] { return client.counters().resyncs >= 2; }));
  n = sink.count();
  ASSERT_TRUE(WaitFor([&] { return sink.count() >= n + 3; }));
  c = client.counters();
  EXPECT_EQ(c.resyncs, 2u);
  EXPECT_EQ(c.skipped_bytes, 5000u + 16 + 64);
  EXPECT_EQ(c.invalid, 0u);
  // Every delivered ping is valid and in order.
  const auto p = sink.copy();
  for (size_t i = 1; i < p.size(); ++i) EXPECT_EQ(p[i].View().ping_id(), p[i - 1].View().ping_id() + 1);
}

TEST(Loopback, TruncatedMessageStallAndDropRecover) {
  const uint16_t sport = FreeUdpPort();
  SimulatorServer sim(SimOptions(sport));
  sim.Start();
  Sink sink;
  Client client(ClientOpts(sim.data_port(), sport), sink.Callbacks());
  client.Start();
  ASSERT_TRUE(WaitFor([&] { return sink.count() >= 3; }));

  sim.Inject(Fault::kTruncatedMessage);
  ASSERT_TRUE(WaitFor([&] { return client.counters().reconnects >= 1; }));
  size_t n = sink.count();
  ASSERT_TRUE(WaitFor([&] { return sink.count() >= n + 3; }));

  sim.Inject(Fault::kStall, 1500ms);  // longer than the 500 ms data timeout
  ASSERT_TRUE(WaitFor([&] { return client.counters().timeouts >= 1; }));
  n = sink.count();
  ASSERT_TRUE(WaitFor([&] { return sink.count() >= n + 3; }));

  sim.Inject(Fault::kDropConnections);
  ASSERT_TRUE(WaitFor([&] { return client.counters().reconnects >= 3; }));
  n = sink.count();
  ASSERT_TRUE(WaitFor([&] { return sink.count() >= n + 3; }));
  const ClientCounters c = client.counters();
  EXPECT_EQ(c.invalid, 0u);  // the half ping was dropped with the connection, not delivered
  for (const Ping& p : sink.copy()) EXPECT_EQ(ValidatePing(*p.data), "");
}

TEST(Loopback, WrongSizeDatagramsDoNotStopStatusListener) {
  const uint16_t sport = FreeUdpPort();
  SimulatorOptions so = SimOptions(sport);
  SimulatorServer sim(so);
  sim.Start();
  Sink sink;
  Client client(ClientOpts(sim.data_port(), sport), sink.Callbacks());
  client.Start();
  ASSERT_TRUE(WaitFor([&] { return client.counters().status_received >= 2; }));
  sim.Inject(Fault::kStopBroadcast);
  std::this_thread::sleep_for(100ms);
  Bytes bad_magic = EncodeStatus(StatusMessage{});
  bad_magic[0] = 0;
  const std::vector<Bytes> junk = {Bytes{}, Bytes(1, 0x53), Bytes(141, 0), Bytes(143, 0), Bytes(1400, 0x53), bad_magic};
  for (const Bytes& d : junk) sim.SendStatusDatagram(d);
  ASSERT_TRUE(WaitFor([&] { return client.counters().status_invalid >= junk.size(); }));
  const uint64_t valid_before = client.counters().status_received;
  sim.Inject(Fault::kResumeBroadcast);
  ASSERT_TRUE(WaitFor([&] { return client.counters().status_received >= valid_before + 3; }));
  EXPECT_EQ(client.counters().status_invalid, junk.size());
  std::lock_guard l(sink.mu);
  const StatusMessage& s = sink.statuses.back();
  EXPECT_EQ(s.part_number, kPartNumberM1200d);
  EXPECT_EQ(IpToString(s.ip_addr), "127.0.0.1");
  EXPECT_EQ(s.header.src_device_id, 7892);
  EXPECT_TRUE(s.healthy());
  EXPECT_TRUE(s.status & status_bits::kMainConnected);
}

TEST(Loopback, AutoDiscoveryKeepAliveAndStandby) {
  const uint16_t sport = FreeUdpPort();
  SimulatorServer sim(SimOptions(sport));
  sim.Start();
  Sink sink;
  ManualClock clock(Timestamp::FromSeconds(1234.5));
  ClientOptions co = ClientOpts(sim.data_port(), sport, "auto");
  co.clock = &clock;
  Client client(co, sink.Callbacks());
  client.Start();
  ASSERT_TRUE(WaitFor([&] { return sink.count() >= 3; }));
  EXPECT_EQ(client.sonar_address(), "127.0.0.1");
  for (const Ping& p : sink.copy()) EXPECT_EQ(p.t, Timestamp::FromSeconds(1234.5));  // stamped by the given clock
  // Keep-alive: the fire message keeps coming without any config change.
  const uint64_t fires = sim.stats().fire_messages;
  ASSERT_TRUE(WaitFor([&] { return sim.stats().fire_messages >= fires + 3; }));

  FireConfig standby = FastConfig();
  standby.ping_rate = PingRate::kStandby;
  client.SetConfig(standby);
  ASSERT_TRUE(WaitFor([&] { return client.counters().dummies >= 3; }));
  const size_t n = sink.count();
  const uint64_t d = client.counters().dummies;
  ASSERT_TRUE(WaitFor([&] { return client.counters().dummies >= d + 3; }));
  EXPECT_EQ(sink.count(), n);       // no ping while in standby
  EXPECT_TRUE(client.connected());  // dummies keep the data timeout from firing
  client.SetConfig(FastConfig());
  ASSERT_TRUE(WaitFor([&] { return sink.count() >= n + 3; }));
  EXPECT_EQ(client.counters().timeouts, 0u);
}

TEST(Loopback, ReplaySourceSendsRecordedPingsVerbatim) {
  // A replay of synthetic pings written to a raw file by the simulator itself.
  const auto src = MakeSyntheticSource();
  FireConfig cfg = FastConfig();
  std::vector<Bytes> recorded;
  for (int i = 0; i < 3; ++i) {
    PingContent c = ToPingContent(src->Render(cfg, 256, Timestamp(0)), cfg);
    c.ping_id = 100 + static_cast<uint32_t>(i);
    recorded.push_back(BuildPing(cfg, c));
  }
  const auto dir = test::TempDir("replay");
  const auto path = dir / "three.raw";
  {
    std::ofstream out(path, std::ios::binary);
    for (const Bytes& b : recorded)
      out.write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(b.size()));
  }
  const uint16_t sport = FreeUdpPort();
  SimulatorOptions so = SimOptions(sport);
  so.source = MakeReplaySource(path.string());
  SimulatorServer sim(so);
  sim.Start();
  Sink sink;
  Client client(ClientOpts(sim.data_port(), sport), sink.Callbacks());
  client.Start();
  ASSERT_TRUE(WaitFor([&] { return sink.count() >= 7; }));
  client.Stop();
  const auto p = sink.copy();
  const uint32_t first = p[0].View().ping_id();
  for (size_t i = 0; i < p.size(); ++i) {
    const uint32_t id = p[i].View().ping_id();
    EXPECT_EQ(id, 100 + (first - 100 + i) % 3);
    EXPECT_EQ(*p[i].data, recorded[id - 100]);
  }
}

}  // namespace
}  // namespace serdp::oculus

namespace serdp::oculus {
namespace {

// A third-party client in the style of Blueprint's viewer: a zeroed v1 fire struct whose
// header says msgVersion 0 and payloadSize 0, then the 37 fire bytes anyway.
TEST(Loopback, BlueprintStyleZeroPayloadFireIsAccepted) {
  const uint16_t sport = FreeUdpPort();
  SimulatorServer sim(SimOptions(sport));
  sim.Start();
  FireConfig want = FastConfig();
  want.range_m = 1.25;
  want.version = 1;
  FireMessage m = want.ToMessage();
  m.header.msg_version = 0;
  m.header.payload_size = 0;
  const Bytes fire = EncodeFireMessage(m, 1, /*fix_header=*/false);
  ASSERT_EQ(fire.size(), 53u);
  boost::asio::io_context io;
  boost::asio::ip::tcp::socket sock(io);
  sock.connect({boost::asio::ip::make_address("127.0.0.1"), sim.data_port()});
  // Split the write so the body arrives separately from the header.
  boost::asio::write(sock, boost::asio::buffer(fire.data(), 20));
  std::this_thread::sleep_for(20ms);
  boost::asio::write(sock, boost::asio::buffer(fire.data() + 20, fire.size() - 20));
  Bytes head(16);
  boost::asio::read(sock, boost::asio::buffer(head));
  const MessageHeader h = DecodeHeader(head);
  ASSERT_EQ(h.msg_id, 0x23);
  Bytes msg = head;
  msg.resize(16 + h.payload_size);
  boost::asio::read(sock, boost::asio::buffer(msg.data() + 16, h.payload_size));
  const PingView v(MakeShared(msg));
  EXPECT_EQ(v.version(), 1);
  EXPECT_NEAR(v.max_range(), 1.25, 0.003);
  EXPECT_EQ(sim.stats().invalid_messages, 0u);
  EXPECT_TRUE(sim.last_config().SameImaging(want));
  sock.close();
  sim.Stop();
}

}  // namespace
}  // namespace serdp::oculus
