// oc_client: record from an Oculus sonar (or the simulator), or read a raw/.oculus file,
// and print one line (or JSON object) per ping. Contract: docs/oculus.md.
#include <CLI/CLI.hpp>

#include <csignal>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>

#include "common/run_tool.h"
#include "common/sibling.h"
#include "core/bounded_queue.h"
#include "core/error.h"
#include "core/exit_codes.h"
#include "core/logging.h"
#include "core/yaml.h"
#include "oculus/client.h"
#include "oculus/fan_image.h"
#include "oculus/files.h"
#include "spdlog/spdlog.h"

namespace {

using namespace serdp;
using namespace serdp::oculus;

volatile std::sig_atomic_t g_stop = 0;
void OnSignal(int) { g_stop = 1; }

struct Args {
  std::string address = "auto";
  std::string input;
  uint16_t port = kDefaultDataPort;
  uint16_t status_port = kDefaultStatusPort;
  int64_t n = 0;  // 0 = unlimited
  std::string output;
  double range = 4.0;
  double gain = 50.0;
  int bits = 8;
  std::string ping_rate = "normal";
  std::string freq = "2.1";
  int beams = 256;
  int gamma = 127;
  int version = 2;
  bool gain_per_row = false, json = false;
  std::string fan_dir;
  int fan_width = 800, fan_height = 0;
  bool no_overlay = false, bench = false;
  double timeout = 2.0;
  int verbosity = 0;
  bool quiet = false;
};

// Writes each ping where asked and prints it.
class Sink {
 public:
  explicit Sink(const Args& a) : a_(a) {
    if (!a.output.empty()) {
      if (std::filesystem::path(a.output).extension() == ".oculus") {
        log_ = std::make_unique<OculusLogWriter>(a.output, static_cast<double>(WallClockNowNs()) * 1e-9);
      } else {
        raw_ = std::make_unique<RawStreamWriter>(a.output);
      }
    }
    if (!a.fan_dir.empty()) {
      std::error_code ec;
      std::filesystem::create_directories(a.fan_dir, ec);
      SERDP_CHECK_THROW(std::filesystem::is_directory(a.fan_dir), CantCreateError, a.fan_dir,
                        ": cannot create directory");
      FanImageOptions fo;
      fo.width = a.fan_width;
      fo.height = a.fan_height;
      if (a.no_overlay) fo.range_rings = 0, fo.bearings = false;
      fan_ = std::make_unique<FanImageRenderer>(fo);
      YamlWriter().Section("fan", fo).Save(std::filesystem::path(a.fan_dir) / "options.yaml");
    }
  }

  // Returns false for a message that is not a valid ping (counted, not printed).
  bool Handle(const SharedBytes& msg, std::optional<double> t_seconds, std::optional<double> unix_time) {
    std::string err;
    auto v = PingView::TryParse(msg, &err);
    if (!v) {
      const MessageHeader h = msg->size() >= kHeaderSize ? DecodeHeader(*msg) : MessageHeader{};
      if (h.msg_id != static_cast<uint16_t>(MessageId::kSimplePingResult)) {
        ++other_;
      } else {
        ++invalid_;
        spdlog::warn("oc_client: invalid ping skipped: {}", err);
      }
      return false;
    }
    if (raw_) raw_->Write(*msg);
    if (log_) log_->Write(*msg, unix_time.value_or(static_cast<double>(WallClockNowNs()) * 1e-9));
    if (fan_) {
      char name[64];
      std::snprintf(name, sizeof name, "ping_%06lld_%u.png", static_cast<long long>(count_), v->ping_id());
      fan_->WritePng(*v, std::filesystem::path(a_.fan_dir) / name);
    }
    Print(*v, t_seconds);
    ++count_;
    return true;
  }

  void Close() {
    if (raw_) raw_->Close();
    if (log_) log_->Close();
  }
  int64_t count() const { return count_; }
  int64_t invalid() const { return invalid_; }
  int64_t other() const { return other_; }

 private:
  void Print(const PingView& v, std::optional<double> t) const {
    const double bmin = v.bearing_deg(0), bmax = v.bearing_deg(v.n_beams() - 1);
    if (a_.json) {
      std::printf(
          "{\"ping_id\": %u, \"version\": %d, \"n_beams\": %d, \"n_ranges\": %d, \"data_size_bits\": %d, "
          "\"range_resolution\": %.17g, \"frequency\": %.17g, \"speed_of_sound\": %.17g, \"image_sum\": %llu, "
          "\"bearing_min_deg\": %.2f, \"bearing_max_deg\": %.2f, \"has_gains\": %s, \"max_range\": %.9g, "
          "\"range\": %.9g, \"gain_percent\": %.9g, \"src_device_id\": %u, \"message_size\": %zu",
          v.ping_id(), v.version(), v.n_beams(), v.n_ranges(), v.data_size_bits(), v.range_resolution(), v.frequency(),
          v.speed_of_sound(), static_cast<unsigned long long>(v.image_sum()), bmin, bmax,
          v.has_gains() ? "true" : "false", v.max_range(), v.fire().range, v.fire().gain_percent,
          v.header().src_device_id, v.bytes().size());
      if (t) std::printf(", \"t\": %.9f", *t);
      std::printf("}\n");
    } else {
      std::printf(
          "ping %u v%d %dx%d %d-bit%s %.4g MHz range %.3f m (res %.3f mm) sos %.1f sum %llu bearings %.2f..%.2f\n",
          v.ping_id(), v.version(), v.n_beams(), v.n_ranges(), v.data_size_bits(), v.has_gains() ? " gains" : "",
          v.frequency() * 1e-6, v.max_range(), v.range_resolution() * 1e3, v.speed_of_sound(),
          static_cast<unsigned long long>(v.image_sum()), bmin, bmax);
    }
    std::fflush(stdout);
  }

  const Args& a_;
  std::unique_ptr<RawStreamWriter> raw_;
  std::unique_ptr<OculusLogWriter> log_;
  std::unique_ptr<FanImageRenderer> fan_;
  int64_t count_ = 0, invalid_ = 0, other_ = 0;
};

int RunFile(const Args& a) {
  auto reader = std::make_unique<SonarFileReader>(a.input);
  Sink sink(a);
  while (!g_stop && (a.n == 0 || sink.count() < a.n)) {
    auto rec = reader->Next();
    if (!rec) break;
    sink.Handle(rec->message, std::nullopt, rec->unix_time);
  }
  sink.Close();
  const SonarReaderStats s = reader->stats();
  spdlog::info("oc_client: {} pings, {} invalid, {} other messages, {} resyncs ({} bytes skipped){}", sink.count(),
               sink.invalid(), sink.other(), s.resyncs, s.skipped_bytes, s.truncated ? ", file truncated" : "");
  if (sink.count() == 0)
    throw FormatError(a.input + ": no valid ping found (" + SonarFileTypeName(reader->type()) + " file)");
  return g_stop ? exit_code::kInterrupted : exit_code::kOk;
}

int RunLive(const Args& a) {
  ClientOptions o;
  o.address = a.address;
  o.data_port = a.port;
  o.status_port = a.status_port;
  o.data_timeout = std::chrono::milliseconds(static_cast<int64_t>(a.timeout * 1000));
  FireConfig& c = o.config;
  c.range_m = a.range;
  c.gain_percent = a.gain;
  c.data_bits = a.bits;
  c.ping_rate = ParsePingRate(a.ping_rate);
  c.freq = a.freq == "1.2" ? FreqMode::kLowFrequency : FreqMode::kHighFrequency;
  c.n_beams = a.beams;
  c.gamma = static_cast<uint8_t>(a.gamma);
  c.version = a.bits == 32 ? 2 : a.version;
  c.gain_per_row = a.gain_per_row;
  o.Validate();
  if (!a.output.empty()) YamlWriter().Section("client", o).Save(OptionsPathBeside(a.output));  // beside the pings
  Sink sink(a);
  BoundedQueue<Ping> queue(64);
  ClientCallbacks cb;
  // Blocking push: a slow disk back-pressures the socket instead of dropping pings.
  cb.on_ping = [&queue](const Ping& p) { queue.Push(p); };
  cb.on_status = [](const StatusMessage& s) { spdlog::debug("oc_client: status {}", ToString(s)); };
  Client client(o, cb);
  spdlog::info("oc_client: {} on data port {}, status port {}: {}", a.address, a.port, a.status_port, ToString(c));
  client.Start();
  // No sonar answering within --timeout of the start is an input that cannot be read (66);
  // once pings came, a silence is retried (reconnect) until -n or a signal.
  const auto start = std::chrono::steady_clock::now();
  const auto first_ping_deadline = start + std::chrono::milliseconds(static_cast<int64_t>(a.timeout * 1000));
  bool gave_up = false;
  while (!g_stop && (a.n == 0 || sink.count() < a.n)) {
    auto p = queue.PopFor(std::chrono::milliseconds(100));
    if (!p) {
      if (sink.count() == 0 && client.counters().pings == 0 &&
          std::chrono::steady_clock::now() >= first_ping_deadline) {
        gave_up = true;
        break;
      }
      continue;
    }
    sink.Handle(p->data, p->t.seconds(), std::nullopt);
  }
  queue.Stop();
  client.Stop();
  sink.Close();
  const ClientCounters k = client.counters();
  spdlog::info("oc_client: {} pings, {} bytes, {} resyncs, {} invalid, {} reconnects, {} timeouts", k.pings, k.bytes,
               k.resyncs, k.invalid, k.reconnects, k.timeouts);
  if (gave_up) {
    const std::string where = client.sonar_address().empty() ? "no sonar found (no status broadcast on UDP port " +
                                                                   std::to_string(a.status_port) + ")"
                                                             : client.sonar_address() + ":" + std::to_string(a.port);
    throw NoInputError(fmt::format("{}: no ping within --timeout {:g} s ({} connection attempts failed{}{})", where,
                                   a.timeout, k.connect_failures,
                                   k.last_error.empty() ? "" : ", last: ", k.last_error));
  }
  return g_stop ? exit_code::kInterrupted : exit_code::kOk;
}

int Run(int argc, char** argv) {
  Args a;
  CLI::App app{"oc_client: Oculus sonar client / file reader (docs/oculus.md)"};
  app.add_option("address", a.address, "sonar IPv4 address, or 'auto' to discover it from its status broadcast")
      ->capture_default_str();
  app.add_option("-i,--input", a.input, "read a raw stream or .oculus v1 file instead of the network");
  app.add_option("--port", a.port, "TCP data port")->capture_default_str();
  app.add_option("--status-port", a.status_port, "UDP status port")->capture_default_str();
  app.add_option("-n,--frames", a.n, "stop after N pings (0 = until SIGINT)")->check(CLI::NonNegativeNumber);
  app.add_option("-o,--output", a.output, "write pings to FILE (raw stream; .oculus extension = ViewPoint log)");
  app.add_option("-r,--range", a.range, "range in metres")->check(CLI::Range(0.1, 120.0))->capture_default_str();
  app.add_option("-g,--gain", a.gain, "gain percent")->check(CLI::Range(1.0, 100.0))->capture_default_str();
  app.add_option("-b,--bits", a.bits, "sample size (32 uses the v2 fire message)")
      ->check(CLI::IsMember({8, 16, 32}))
      ->capture_default_str();
  app.add_option("--ping-rate", a.ping_rate, "maximum ping rate")
      ->check(CLI::IsMember({"normal", "high", "highest", "low", "lowest", "standby"}))
      ->capture_default_str();
  app.add_option("--freq", a.freq, "frequency mode in MHz")
      ->check(CLI::IsMember({"1.2", "2.1"}))
      ->capture_default_str();
  app.add_option("--beams", a.beams, "number of beams")->check(CLI::IsMember({256, 512}))->capture_default_str();
  app.add_option("--gamma", a.gamma, "gamma correction byte (127 = 0.5)")
      ->check(CLI::Range(0, 255))
      ->capture_default_str();
  app.add_option("--msg-version", a.version, "fire/ping message version")
      ->check(CLI::IsMember({1, 2}))
      ->capture_default_str();
  app.add_flag("--gain-per-row", a.gain_per_row, "ask for a gain value per range row");
  app.add_option("--timeout", a.timeout,
                 "data timeout before reconnecting [s]; no ping within it of the start: exit 66")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_flag("--json", a.json, "print one JSON object per ping");
  app.add_option("--fan-png", a.fan_dir, "write one fan image (PNG) per ping into DIR (range rings in m, bearings)");
  app.add_flag("--no-overlay", a.no_overlay, "fan images without range rings and labels (the raw fan)");
  app.add_option("--fan-width", a.fan_width, "fan image width [px]")
      ->check(CLI::Range(64, 16384))
      ->capture_default_str();
  app.add_option("--fan-height", a.fan_height, "fan image height [px], 0 = from the aspect ratio")
      ->capture_default_str();
  app.add_flag("--bench", a.bench, "run the parse-throughput and loopback-latency benchmark");
  app.add_flag("-v,--verbose", a.verbosity, "more log output on stderr (-vv for trace)");
  app.add_flag("-q,--quiet", a.quiet, "warnings and errors only");
  tools::Parse(app, argc, argv);
  if (a.bench) tools::ExecSibling("serdp_bench_oculus", {});
  InitLogging(LogOptions{a.quiet ? -1 : a.verbosity});
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  std::signal(SIGHUP, OnSignal);
  return a.input.empty() ? RunLive(a) : RunFile(a);
}

}  // namespace

int main(int argc, char** argv) { return serdp::tools::RunTool("oc_client", argc, argv, Run); }
