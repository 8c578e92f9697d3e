// The oc_client and oculus_sim command lines, end to end.
#include <gtest/gtest.h>

#include <csignal>
#include <fstream>
#include <sstream>
#include <thread>

#include "oculus/asio.h"
#include "oculus/files.h"
#include "oculus/simulator.h"
#include "test_util.h"

namespace serdp::oculus {
namespace {

std::string Tool(const char* name) { return (test::ToolDir() / name).string(); }

// RunCommand merges stderr into the output; keep only stdout (the tools' results).
std::string StdoutOnly(const std::string& cmd) { return "{ " + cmd + " 2>/dev/null; }"; }

uint16_t FreePort(bool udp) {
  boost::asio::io_context io;
  const auto addr = boost::asio::ip::make_address("127.0.0.1");
  if (udp) return boost::asio::ip::udp::socket(io, {addr, 0}).local_endpoint().port();
  return boost::asio::ip::tcp::acceptor(io, {addr, 0}).local_endpoint().port();
}

TEST(OcClient, JsonFromRealRawFile) {
  SERDP_REQUIRE_SHARED("oculus/one_ping_8bit.raw");
  std::string out;
  const std::string file = (test::SharedDataDir() / "oculus/one_ping_8bit.raw").string();
  ASSERT_EQ(test::RunCommand(StdoutOnly(Tool("oc_client") + " --input " + file + " --json"), &out), 0);
  EXPECT_NE(out.find("\"ping_id\": 415323"), std::string::npos) << out;
  EXPECT_NE(out.find("\"version\": 1"), std::string::npos);
  EXPECT_NE(out.find("\"n_beams\": 256"), std::string::npos);
  EXPECT_NE(out.find("\"n_ranges\": 703"), std::string::npos);
  EXPECT_NE(out.find("\"data_size_bits\": 8"), std::string::npos);
  EXPECT_NE(out.find("\"range_resolution\": 0.0028421889710794315"), std::string::npos);
  EXPECT_NE(out.find("\"frequency\": 2098880.5970149254"), std::string::npos);
  EXPECT_NE(out.find("\"speed_of_sound\": 1490.658551265436"), std::string::npos);
  EXPECT_NE(out.find("\"image_sum\": 10052524"), std::string::npos);
  EXPECT_NE(out.find("\"bearing_min_deg\": -30.00"), std::string::npos);
  EXPECT_NE(out.find("\"bearing_max_deg\": 30.00"), std::string::npos);
  EXPECT_EQ(std::count(out.begin(), out.end(), '\n'), 1);

  // Converting to .oculus (compressed or not) and reading back gives the same ping.
  const auto dir = test::TempDir("occ");
  const std::string conv = (dir / "one.oculus").string();
  ASSERT_EQ(test::RunCommand(StdoutOnly(Tool("oc_client") + " --input " + file + " -o " + conv + " --fan-png " +
                                        (dir / "fan").string()),
                             &out),
            0);
  EXPECT_NE(out.find("ping 415323 v1 256x703 8-bit"), std::string::npos) << out;
  EXPECT_TRUE(std::filesystem::exists(dir / "fan" / "ping_000000_415323.png"));
  std::string out2;
  ASSERT_EQ(test::RunCommand(StdoutOnly(Tool("oc_client") + " --input " + conv + " --json"), &out2), 0);
  EXPECT_NE(out2.find("\"image_sum\": 10052524"), std::string::npos) << out2;
}

TEST(OcClient, UnreadableAndBadFilesExitNonZero) {
  const auto dir = test::TempDir("occ_bad");
  std::string out;
  EXPECT_EQ(test::RunCommand(Tool("oc_client") + " --input " + (dir / "nope.raw").string() + " 2>&1", &out), 66);
  EXPECT_NE(out.find("cannot read"), std::string::npos) << out;
  {
    std::ofstream f(dir / "junk.raw");
    f << "not sonar data";
  }
  EXPECT_EQ(test::RunCommand(Tool("oc_client") + " --input " + (dir / "junk.raw").string() + " 2>&1", &out), 65);
  EXPECT_NE(out.find("not a sonar file"), std::string::npos) << out;
  EXPECT_EQ(test::RunCommand(Tool("oc_client") + " --bits 12 2>&1", &out), 2);
}

TEST(OculusSim, ServesOcClientUntilSignalled) {
  const uint16_t dport = FreePort(false), sport = FreePort(true);
  const auto dir = test::TempDir("sim_cli");
  const std::string log = (dir / "sim.log").string();
  const std::string pidfile = (dir / "sim.pid").string();
  ASSERT_EQ(test::RunCommand(Tool("oculus_sim") + " --port " + std::to_string(dport) + " --status-port " +
                             std::to_string(sport) + " --status-address 127.0.0.1 --bind 127.0.0.1 -v > " + log +
                             " 2>&1 & echo $! > " + pidfile),
            0);
  std::string out;
  // Auto-discovery through the simulator's status broadcast, 16-bit, 512 beams, 3 pings.
  const int rc = test::RunCommand(
      StdoutOnly("timeout 20 " + Tool("oc_client") + " auto --port " + std::to_string(dport) + " --status-port " +
                 std::to_string(sport) +
                 " --timeout 10 -n 3 --json --bits 16 --beams 512 --range 1.5 --ping-rate highest -o " +
                 (dir / "rec.raw").string()),
      &out);
  std::string pid;
  {
    std::ifstream f(pidfile);
    f >> pid;
  }
  ASSERT_FALSE(pid.empty());
  EXPECT_EQ(test::RunCommand("kill -TERM " + pid), 0);
  EXPECT_EQ(rc, 0) << out;
  EXPECT_EQ(std::count(out.begin(), out.end(), '\n'), 3) << out;
  EXPECT_NE(out.find("\"n_beams\": 512"), std::string::npos);
  EXPECT_NE(out.find("\"data_size_bits\": 16"), std::string::npos);
  EXPECT_NE(out.find("\"version\": 2"), std::string::npos);
  SonarFileReader r(dir / "rec.raw");
  int n = 0;
  while (r.Next()) ++n;
  EXPECT_EQ(n, 3);
  // The simulator exits cleanly on SIGTERM and logged the client's configuration.
  for (int i = 0; i < 100 && test::RunCommand("kill -0 " + pid + " 2>/dev/null") == 0; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  EXPECT_NE(test::RunCommand("kill -0 " + pid + " 2>/dev/null"), 0) << "oculus_sim did not stop";
  std::string simlog;
  test::RunCommand("cat " + log, &simlog);
  EXPECT_NE(simlog.find("16-bit, 512 beams"), std::string::npos) << simlog;
  EXPECT_NE(simlog.find("connected"), std::string::npos);
}

// The command: nothing listens on 59999. Before: retried forever, silent without -v.
TEST(OcClient, UnreachableSonarWarnsAndExits66) {
  std::string out;
  const int rc = test::RunCommand("timeout 30 " + Tool("oc_client") + " 127.0.0.1 --port 59999 -n 1 --timeout 1", &out);
  EXPECT_EQ(rc, 66) << out;
  // Each doubling of the retry interval is a warning (100, 200, 400 ms fit in 1 s), then one
  // error line naming the address and why.
  EXPECT_NE(out.find("retrying in 0.1 s"), std::string::npos) << out;
  EXPECT_NE(out.find("retrying in 0.2 s"), std::string::npos) << out;
  EXPECT_NE(out.find("127.0.0.1:59999: no ping within --timeout 1 s"), std::string::npos) << out;
  EXPECT_NE(out.find("Connection refused"), std::string::npos) << out;
  EXPECT_NE(out.find("unreachable"), std::string::npos) << out;  // the client's summary warning
  // -q keeps the warnings and the error, drops the info lines.
  std::string quiet;
  EXPECT_EQ(test::RunCommand("timeout 30 " + Tool("oc_client") + " 127.0.0.1 --port 59999 -n 1 --timeout 1 -q", &quiet),
            66);
  EXPECT_EQ(quiet.find("[info]"), std::string::npos) << quiet;
  EXPECT_NE(out.find("[info]"), std::string::npos) << out;
  EXPECT_NE(quiet.find("no ping within"), std::string::npos) << quiet;
}

// Raw pings after garbage (a capture that began mid-stream) are read, the garbage counted.
TEST(OcClient, RawFileWithLeadingGarbageIsRead) {
  const auto dir = test::TempDir();
  auto src = MakeSyntheticSource();
  Bytes bytes(999, 0x11);
  for (uint32_t i = 0; i < 3; ++i) {
    const FireConfig cfg;
    PingContent c = ToPingContent(src->Render(cfg, 256, Timestamp(0)), cfg);
    c.ping_id = 7 + i;
    const Bytes p = BuildPing(cfg, c);
    bytes.insert(bytes.end(), p.begin(), p.end());
  }
  {
    std::ofstream f(dir / "mid.raw", std::ios::binary);
    f.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  }
  std::string out;
  ASSERT_EQ(test::RunCommand(Tool("oc_client") + " --input " + (dir / "mid.raw").string() + " --json", &out), 0) << out;
  EXPECT_EQ(std::count(out.begin(), out.end(), '{'), 3) << out;
  EXPECT_NE(out.find("999 bytes before the first sonar message skipped"), std::string::npos) << out;
  EXPECT_NE(out.find("1 resyncs (999 bytes skipped)"), std::string::npos) << out;
}

TEST(OculusSim, QuietFlagIsAccepted) {
  std::string out;
  // -q parses (before: "The following argument was not expected: -q", exit 2); --help then exits 0.
  EXPECT_EQ(test::RunCommand(Tool("oculus_sim") + " -q --help", &out), 0) << out;
  EXPECT_EQ(test::RunCommand(Tool("oculus_sim") + " -q --port 0 --bogus", &out), 2) << out;
}

}  // namespace
}  // namespace serdp::oculus
