// The one error -> exit code map (core/exit_codes.h) and RunTool's single stderr line.
#include <gtest/gtest.h>

#include <CLI/CLI.hpp>

#include <stdexcept>

#include "bmsdi/error.h"
#include "bmsdi/text.h"
#include "common/run_tool.h"
#include "core/error_kinds.h"
#include "core/exit_codes.h"

namespace serdp {
namespace {

TEST(ExitCodeFor, EveryKind) {
  EXPECT_EQ(ExitCodeFor(InvalidArgument("x")), 2);
  EXPECT_EQ(ExitCodeFor(InvalidData("x")), 65);
  EXPECT_EQ(ExitCodeFor(FormatError("x")), 65);
  EXPECT_EQ(ExitCodeFor(IoError("x")), 66);  // a bare IoError is about an input
  EXPECT_EQ(ExitCodeFor(NoInputError("x")), 66);
  EXPECT_EQ(ExitCodeFor(CantCreateError("x")), 73);
  EXPECT_EQ(ExitCodeFor(WriteError("x")), 74);
  EXPECT_EQ(ExitCodeFor(Error("x")), 1);
  EXPECT_EQ(ExitCodeFor(std::runtime_error("x")), 1);
  EXPECT_EQ(KindOf(IoError("x")), IoErrorKind::kRead);
  EXPECT_EQ(KindOf(CantCreateError("x")), IoErrorKind::kCreate);
  EXPECT_EQ(KindOf(WriteError("x")), IoErrorKind::kWrite);
}

TEST(ExitCodeFor, NeverFromTheMessage) {
  // The words a tool once matched on do not change the code.
  EXPECT_EQ(ExitCodeFor(IoError("cannot create plot folder x: cannot write")), 66);
  EXPECT_EQ(ExitCodeFor(WriteError("input not found")), 74);
}

TEST(ExitCodeFor, BmsdiErrorsAreSerdpErrors) {
  // Seen by catch (serdp::Error&) and by catch (bmsdi::Error&), with the documented codes.
  try {
    throw bmsdi::FormatError("bad byte", 7);
  } catch (const Error& e) {
    EXPECT_EQ(ExitCodeFor(e), 65);
    EXPECT_STREQ(e.what(), "bad byte");
  }
  try {
    throw bmsdi::FormatError("bad byte", 7);
  } catch (const bmsdi::Error& e) {
    EXPECT_STREQ(e.what(), "bad byte");
    EXPECT_EQ(dynamic_cast<const bmsdi::FormatError&>(e).offset(), 7u);
  }
  EXPECT_EQ(ExitCodeFor(bmsdi::InvalidArgument("focus = 1.5 outside [0, 1]")), 65);
  EXPECT_EQ(ExitCodeFor(bmsdi::CapacityError("too big")), 65);
  EXPECT_EQ(ExitCodeFor(bmsdi::SyntaxError("unknown parameter")), 2);
  EXPECT_THROW(bmsdi::ParseCommand("nope=1", 1), Error);
  EXPECT_THROW(bmsdi::ParseCommand("nope=1", 1), bmsdi::Error);
  EXPECT_THROW(bmsdi::ParseCommand("focus=2", 1, {bmsdi::RangePolicy::kReject}), bmsdi::InvalidArgument);
}

int Throwing(const std::exception& e) {
  auto run = [&e](int, char**) -> int {
    if (auto* p = dynamic_cast<const CantCreateError*>(&e)) throw *p;
    if (auto* p = dynamic_cast<const FormatError*>(&e)) throw *p;
    if (auto* p = dynamic_cast<const InvalidArgument*>(&e)) throw *p;
    throw std::runtime_error(e.what());
  };
  return tools::RunTool("demo_tool", 0, nullptr, run);
}

TEST(RunTool, OneLineAndTheMappedCode) {
  testing::internal::CaptureStderr();
  EXPECT_EQ(Throwing(CantCreateError("cannot create /x/y")), 73);
  EXPECT_EQ(testing::internal::GetCapturedStderr(), "demo_tool: error: cannot create /x/y\n");
  testing::internal::CaptureStderr();
  EXPECT_EQ(Throwing(FormatError("line 1\nline 2\n")), 65);
  EXPECT_EQ(testing::internal::GetCapturedStderr(), "demo_tool: error: line 1 line 2\n");
  testing::internal::CaptureStderr();
  EXPECT_EQ(Throwing(std::runtime_error("boom")), 1);
  EXPECT_EQ(testing::internal::GetCapturedStderr(), "demo_tool: error: boom\n");
  testing::internal::CaptureStderr();
  EXPECT_EQ(tools::RunTool("demo_tool", 0, nullptr, [](int, char**) -> int { throw 42; }), 70);
  EXPECT_EQ(testing::internal::GetCapturedStderr(), "demo_tool: error: internal error: unknown exception\n");
  // A tool's own result passes through (e.g. 130 after a clean stop on SIGINT).
  EXPECT_EQ(tools::RunTool("demo_tool", 0, nullptr, [](int, char**) { return exit_code::kInterrupted; }), 130);
}

TEST(RunTool, CommandLineErrorsAndHelp) {
  auto run = [](int argc, char** argv) {
    CLI::App app{"demo"};
    int n = 0;
    app.add_option("-n", n)->check(CLI::Range(1, 5));
    tools::Parse(app, argc, argv);
    return n == 3 ? 0 : 9;
  };
  auto call = [&](std::vector<std::string> words) {
    std::vector<char*> argv;
    for (auto& w : words) argv.push_back(w.data());
    return tools::RunTool("demo_tool", static_cast<int>(argv.size()), argv.data(), run);
  };
  EXPECT_EQ(call({"demo", "-n", "3"}), 0);
  testing::internal::CaptureStdout();
  testing::internal::CaptureStderr();
  EXPECT_EQ(call({"demo", "--help"}), 0);
  EXPECT_NE(testing::internal::GetCapturedStdout().find("-n"), std::string::npos);
  EXPECT_EQ(testing::internal::GetCapturedStderr(), "");
  for (auto bad : {std::vector<std::string>{"demo", "--bogus"}, {"demo", "-n", "9"}, {"demo", "-n"}}) {
    testing::internal::CaptureStderr();
    EXPECT_EQ(call(bad), 2);
    const std::string err = testing::internal::GetCapturedStderr();
    EXPECT_EQ(err.rfind("demo_tool: error: ", 0), 0u) << err;
    EXPECT_EQ(err.find('\n'), err.size() - 1) << err;
  }
}

}  // namespace
}  // namespace serdp
