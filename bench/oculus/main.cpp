// serdp_bench_oculus (oc_client --bench runs it): parse throughput (256x703 8-bit, 512x1000
// 16-bit) against a memcpy peer, and loopback latency simulator send -> client callback.
// Prints a table on stdout. Contract: docs/oculus.md.
#include <CLI/CLI.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <map>
#include <mutex>
#include <thread>
#include <vector>

#include "common/run_tool.h"
#include "core/logging.h"
#include "oculus/client.h"
#include "oculus/simulator.h"

namespace {

using namespace serdp;
using namespace serdp::oculus;
using Clock = std::chrono::steady_clock;

Bytes MakePing(int beams, int ranges, int bits) {
  FireConfig cfg;
  cfg.data_bits = bits;
  cfg.n_beams = beams;
  PingContent c;
  c.n_beams = beams;
  c.n_ranges = ranges;
  c.bearings = DefaultBearings(FreqMode::kHighFrequency, beams);
  c.range_resolution = 0.0028421889710794315;
  c.samples.resize(static_cast<size_t>(beams) * ranges);
  const uint32_t mask = bits == 8 ? 0xff : 0xffff;
  for (size_t i = 0; i < c.samples.size(); ++i) c.samples[i] = static_cast<uint32_t>(i * 2654435761u) & mask;
  c.image_offset = 2048;
  return BuildPing(cfg, c);
}

double Seconds(Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double>(b - a).count(); }

void ParseBench(const char* name, int beams, int ranges, int bits) {
  const SharedBytes msg = MakeShared(MakePing(beams, ranges, bits));
  const int n = std::max(200, static_cast<int>(400e6 / static_cast<double>(msg->size())));
  volatile uint64_t sink = 0;
  // Peer: copying the message once (what any receiver must at least do).
  Bytes dst(msg->size());
  auto t0 = Clock::now();
  for (int i = 0; i < n; ++i) {
    std::memcpy(dst.data(), msg->data(), msg->size());
    sink = sink + dst[static_cast<size_t>(i) % dst.size()];
  }
  const double t_copy = Seconds(t0, Clock::now());
  t0 = Clock::now();
  for (int i = 0; i < n; ++i) {
    PingView v(msg);
    sink = sink + v.ping_id() + static_cast<uint64_t>(v.bearing_raw(0));
  }
  const double t_view = Seconds(t0, Clock::now());
  t0 = Clock::now();
  for (int i = 0; i < n; ++i) {
    PingView v(msg);
    sink = sink + v.image_sum();
  }
  const double t_sum = Seconds(t0, Clock::now());
  std::printf(
      "%-22s %9zu B  validate+view %10.0f pings/s  view+sum-all-samples %8.0f pings/s  memcpy peer %8.0f /s"
      "  (sum/memcpy time ratio %.2f)\n",
      name, msg->size(), n / t_view, n / t_sum, n / t_copy, t_sum / t_copy);
}

void LatencyBench() {
  SimulatorOptions so;
  so.data_port = 0;
  so.status_port = 9;  // discard: the client connects by address, no status needed
  SimulatorServer sim(so);
  std::mutex mu;
  std::map<uint32_t, int64_t> sent, recv;
  sim.SetPingSentCallback([&](const SharedBytes& b, Timestamp t) {
    std::lock_guard l(mu);
    sent[PingView(b).ping_id()] = t.ns;
  });
  sim.Start();
  ClientOptions co;
  co.address = "127.0.0.1";
  co.data_port = sim.data_port();
  co.status_port = 0;
  co.config.range_m = 2.0;
  co.config.ping_rate = PingRate::kHighest;
  ClientCallbacks cb;
  cb.on_ping = [&](const Ping& p) {
    std::lock_guard l(mu);
    recv[p.View().ping_id()] = p.t.ns;
  };
  Client client(co, cb);
  client.Start();
  const auto end = Clock::now() + std::chrono::seconds(5);
  while (Clock::now() < end) {
    {
      std::lock_guard l(mu);
      if (recv.size() >= 100) break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  client.Stop();
  sim.Stop();
  std::vector<double> lat;
  for (const auto& [id, t] : recv)
    if (sent.count(id)) lat.push_back((t - sent[id]) * 1e-6);
  if (lat.empty()) {
    std::printf("loopback latency: no pings received\n");
    return;
  }
  std::sort(lat.begin(), lat.end());
  std::printf(
      "loopback latency sim send -> client callback, 256x703 8-bit at 40 Hz, %zu pings: median %.3f ms, "
      "p95 %.3f ms, max %.3f ms\n",
      lat.size(), lat[lat.size() / 2], lat[lat.size() * 95 / 100], lat.back());
}

int Run(int argc, char** argv) {
  CLI::App app{"serdp_bench_oculus: ping parse throughput vs memcpy, loopback latency (docs/oculus.md)"};
  tools::Parse(app, argc, argv);
  InitLogging(LogOptions{});  // logs on stderr, as in oc_client; stdout is the table
  ParseBench("256x703 8-bit (v2)", 256, 703, 8);
  ParseBench("512x1000 16-bit (v2)", 512, 1000, 16);
  LatencyBench();
  return 0;
}

}  // namespace

int main(int argc, char** argv) { return serdp::tools::RunTool("serdp_bench_oculus", argc, argv, Run); }
