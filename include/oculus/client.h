#pragma once
// Robust Oculus client: UDP status listener + TCP data connection on one io thread owned
// by the client object (Boost.Asio, hidden behind pimpl).
//
// Behaviour (docs/oculus.md):
//  * The status listener re-arms after every datagram, whatever its size or content;
//    142-byte datagrams with the magic are decoded and reported, others are counted.
//  * address "auto": connect to the IP in the first status message (or its sender).
//  * On connect: send the fire message. Keep-alive: re-send it on every status datagram
//    and after pings, at most once per keepalive_interval. SetConfig re-fires at once.
//  * The TCP stream is split by StreamFramer (resync on the "SO" magic, counted).
//  * No bytes for data_timeout -> disconnect, reconnect with exponential backoff.
//  * An unreachable sonar is not silent: a warning each time the retry interval doubles
//    (and each time the wait for a status broadcast doubles, with "auto"), and Stop() logs a
//    summary warning when no ping came at all.
//  * Every ping is stamped with the receive time from `clock` (shared with the recorder).
// Callbacks run on the io thread: keep them short (copy/queue the Ping, it is cheap).
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "core/time.h"
#include "oculus/messages.h"
#include "oculus/ping.h"

namespace serdp {
class YamlWriter;
}

namespace serdp::oculus {

struct ClientOptions {
  std::string address = "auto";  // sonar IPv4, or "auto" (discover from status)
  uint16_t data_port = kDefaultDataPort;
  uint16_t status_port = kDefaultStatusPort;  // 0 = no status listener (needs an address)
  std::string status_bind_address = "0.0.0.0";
  FireConfig config;                             // fired on connect and on keep-alive
  std::chrono::milliseconds data_timeout{2000};  // no bytes -> reconnect
  std::chrono::milliseconds connect_timeout{2000};
  std::chrono::milliseconds reconnect_backoff_min{100};
  std::chrono::milliseconds reconnect_backoff_max{5000};
  std::chrono::milliseconds keepalive_interval{1000};  // rate limit of keep-alive re-fires
  Clock* clock = nullptr;                              // nullptr = SteadyClock::Instance()
  void Validate() const;
  void Describe(YamlWriter& y) const;  // every field, for options.yaml
};

struct ClientCounters {
  uint64_t pings = 0;    // valid simple ping results delivered
  uint64_t bytes = 0;    // TCP bytes received
  uint64_t resyncs = 0;  // garbage runs skipped in the TCP stream
  uint64_t skipped_bytes = 0;
  uint64_t invalid = 0;         // framed messages that failed validation
  uint64_t dummies = 0;         // standby messages
  uint64_t other_messages = 0;  // user config, logs, full returns, unknown ids
  uint64_t connects = 0;        // successful TCP connections
  uint64_t reconnects = 0;      // successful connections after a loss (connects - 1)
  uint64_t disconnects = 0;
  uint64_t timeouts = 0;          // data timeouts
  uint64_t connect_failures = 0;  // connection attempts that failed (refused, unreachable, timed out)
  std::string last_error;         // why the last attempt or connection failed ("" if none did)
  uint64_t fires_sent = 0;
  uint64_t status_received = 0;  // valid status datagrams
  uint64_t status_invalid = 0;   // wrong size / magic
};

struct ClientCallbacks {
  std::function<void(const Ping&)> on_ping;  // valid simple ping results
  std::function<void(const StatusMessage&)> on_status;
  std::function<void(const std::string& endpoint)> on_connect;
  std::function<void(const std::string& reason)> on_disconnect;
  std::function<void(const std::string& what)> on_error;  // invalid message etc.
  std::function<void(const Ping&)> on_message;            // every framed message (raw)
};

class Client {
 public:
  // Validates options (InvalidArgument).
  explicit Client(ClientOptions options, ClientCallbacks callbacks = {});
  ~Client();  // stops
  Client(const Client&) = delete;
  Client& operator=(const Client&) = delete;

  // Binds the status port (IoError if impossible) and starts the io thread. Idempotent.
  void Start();
  // Closes sockets and joins the io thread. Idempotent, callable from any thread except
  // from inside a callback.
  void Stop();
  bool running() const;

  // Changes the fire configuration (InvalidArgument if invalid); re-fires when connected.
  void SetConfig(const FireConfig& config);
  FireConfig config() const;

  bool connected() const;
  std::string sonar_address() const;  // current target ("" until discovered)
  ClientCounters counters() const;

 private:
  struct Impl;
  std::shared_ptr<Impl> impl_;
};

}  // namespace serdp::oculus
