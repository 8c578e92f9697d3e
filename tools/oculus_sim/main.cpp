// oculus_sim: an Oculus M1200d simulator speaking the real protocol (status on UDP, fire
// messages and pings on TCP). Runs until SIGINT/SIGTERM. Contract: docs/oculus.md.
#include <CLI/CLI.hpp>

#include <csignal>
#include <string>

#include "common/run_tool.h"
#include "core/error.h"
#include "core/exit_codes.h"
#include "core/logging.h"
#include "oculus/simulator.h"
#include "spdlog/spdlog.h"

namespace {

using namespace serdp;
using namespace serdp::oculus;

int Run(int argc, char** argv) {
  SimulatorOptions o;
  std::string source = "synthetic";
  int verbosity = 0;
  bool quiet = false;
  CLI::App app{"oculus_sim: Oculus M1200d protocol simulator (docs/oculus.md)"};
  app.add_option("--port", o.data_port, "TCP data port")->capture_default_str();
  app.add_option("--status-port", o.status_port, "UDP port the status datagrams are sent to")->capture_default_str();
  app.add_option("--status-address", o.status_address, "destination of the status datagrams (x.x.x.255 to broadcast)")
      ->capture_default_str();
  app.add_option("--source", source, "'synthetic' scene, or a raw / .oculus file to replay")->capture_default_str();
  app.add_option("--bind", o.bind_address, "address the TCP port listens on")->capture_default_str();
  app.add_flag("-v,--verbose", verbosity, "more log output on stderr");
  app.add_flag("-q,--quiet", quiet, "warnings and errors only");
  tools::Parse(app, argc, argv);
  InitLogging(LogOptions{quiet ? -1 : verbosity});

  // Block the signals before any thread starts, then wait for them here.
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &set, nullptr);

  if (source != "synthetic") {
    o.source = MakeReplaySource(source);
    spdlog::info("oculus_sim: replaying {}", source);
  }
  o.Validate();
  SimulatorServer sim(o);
  sim.Start();
  int sig = 0;
  sigwait(&set, &sig);
  spdlog::info("oculus_sim: signal {}, stopping", sig);
  sim.Stop();
  const SimulatorStats s = sim.stats();
  spdlog::info("oculus_sim: {} clients, {} fire messages, {} pings ({} dropped), {} dummies, {} status datagrams",
               s.clients_accepted, s.fire_messages, s.pings_sent, s.pings_dropped, s.dummies_sent, s.status_sent);
  return exit_code::kOk;
}

}  // namespace

int main(int argc, char** argv) { return serdp::tools::RunTool("oculus_sim", argc, argv, Run); }
