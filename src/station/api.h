#pragma once
// The station's HTTP API (docs/station.md), apart from the transport: each request is a method,
// a path and query parameters; the reply is a status, a content type and a body. Controls are
// validated here (bmsdi parameter table, the sonar's limits) before anything is sent.
#include <atomic>
#include <chrono>
#include <cstdint>
#include <map>
#include <mutex>
#include <string>
#include <string_view>

#include "station/station.h"

namespace serdp::station {

struct Reply {
  int status = 200;
  std::string content_type = "application/json";
  std::string body;
};

using Query = std::map<std::string, std::string, std::less<>>;
// "a=1&b=x%20y" -> {a: 1, b: "x y"} ('+' is a space).
Query ParseQuery(std::string_view query);

class Api {
 public:
  explicit Api(recorder::Recorder& recorder) : rec_(recorder) {}
  // GET /api/status, GET /api/controls, POST /api/record|camera|sonar; 404 otherwise.
  Reply Handle(std::string_view method, std::string_view path, const Query& query, const StationStats& stats);
  // The status document (also pushed to every WebSocket client).
  std::string StatusJson(const StationStats& stats);

  std::atomic<int64_t> applied{0}, refused{0};

 private:
  Reply Controls() const;
  Reply Record(const Query& q);
  Reply Camera(const Query& q);
  Reply Sonar(const Query& q);

  recorder::Recorder& rec_;
  std::mutex rate_mutex_;  // pings/s over the last status interval
  int64_t last_pings_ = -1;
  std::chrono::steady_clock::time_point last_t_;
  double pings_per_s_ = 0;
};

}  // namespace serdp::station
