#include "common/signals.h"

#include <pthread.h>
#include <spdlog/spdlog.h>

#include <cerrno>
#include <csignal>
#include <ctime>

namespace serdp::tools {

SignalStop::SignalStop(std::initializer_list<int> others, std::function<void(int)> on_other)
    : on_other_(std::move(on_other)) {
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGTERM);
  for (int s : others) sigaddset(&set, s);
  pthread_sigmask(SIG_BLOCK, &set, nullptr);
  watcher_ = std::thread([this, set] {
    // A bounded wait so the destructor can end the thread without sending it a signal of its own.
    const timespec tick{0, 100'000'000};
    while (!done_.load()) {
      const int sig = sigtimedwait(&set, nullptr, &tick);
      if (sig < 0) continue;  // EAGAIN (tick) or EINTR
      if (sig != SIGINT && sig != SIGTERM) {
        if (on_other_) on_other_(sig);
        continue;
      }
      int expected = 0;
      if (signal_.compare_exchange_strong(expected, sig)) {
        spdlog::warn("{} received: stopping and finalizing the outputs", sig == SIGINT ? "SIGINT" : "SIGTERM");
        stop_.request_stop();
      }
    }
  });
}

SignalStop::~SignalStop() {
  done_ = true;
  watcher_.join();
}

}  // namespace serdp::tools
