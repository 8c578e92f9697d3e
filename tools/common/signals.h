#pragma once
// SIGINT / SIGTERM -> a std::stop_token, for every tool that finalizes its outputs when
// stopped (docs/cli.md: exit 130). Construct it first in Run, before any thread starts: it
// blocks the signals in the calling thread (threads started later inherit the mask) and waits
// for them on a watcher thread of its own, so no worker is ever interrupted by a handler.
// Library loops take the token (fusion::PipelineOptions::stop, videoencoder::ExtractOptions::stop)
// and end early, keeping what they produced.
#include <atomic>
#include <functional>
#include <stop_token>
#include <thread>

namespace serdp::tools {

class SignalStop {
 public:
  // on_other(sig) is called on the watcher thread for each of `others` (e.g. SIGUSR1), which
  // are blocked and waited for too.
  explicit SignalStop(std::initializer_list<int> others = {}, std::function<void(int)> on_other = {});
  ~SignalStop();
  SignalStop(const SignalStop&) = delete;
  SignalStop& operator=(const SignalStop&) = delete;

  std::stop_token token() const { return stop_.get_token(); }
  bool interrupted() const { return signal_.load() != 0; }
  int signal() const { return signal_.load(); }  // the first SIGINT / SIGTERM, 0 = none

 private:
  std::stop_source stop_;
  std::atomic<int> signal_{0};
  std::atomic<bool> done_{false};
  std::function<void(int)> on_other_;
  std::thread watcher_;
};

}  // namespace serdp::tools
