#include "api.h"

#include <spdlog/spdlog.h>

#include <cmath>
#include <cstdlib>
#include <vector>

#include "blackmagic/camera_control.h"
#include "bmsdi/parameters.h"
#include "bmsdi/protocol.h"
#include "core/error.h"
#include "core/json.h"
#include "oculus/messages.h"
#include "oculus/ping.h"
#include "recorder/recorder.h"

namespace serdp::station {

namespace {

int Hex(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

std::string Decode(std::string_view s) {
  std::string out;
  for (size_t i = 0; i < s.size(); ++i) {
    if (s[i] == '+') {
      out += ' ';
    } else if (s[i] == '%' && i + 2 < s.size() + 0 && Hex(s[i + 1]) >= 0 && Hex(s[i + 2]) >= 0) {
      out += static_cast<char>(Hex(s[i + 1]) * 16 + Hex(s[i + 2]));
      i += 2;
    } else {
      out += s[i];
    }
  }
  return out;
}

Reply Json(int status, const std::string& body) { return Reply{status, "application/json", body}; }

Reply Refuse(const std::string& why) {
  JsonWriter j;
  j.BeginObject().Member("ok", false).Member("error", why).EndObject();
  return Json(400, j.str());
}

const std::string* Get(const Query& q, std::string_view key) {
  const auto it = q.find(key);
  return it == q.end() ? nullptr : &it->second;
}

double Number(const Query& q, std::string_view key) {
  const std::string* s = Get(q, key);
  SERDP_CHECK_ARG(s && !s->empty(), "missing '", key, "'");
  char* end = nullptr;
  const double v = std::strtod(s->c_str(), &end);
  SERDP_CHECK_ARG(end && *end == 0 && std::isfinite(v), "'", key, "' must be a number, got '", *s, "'");
  return v;
}

// The camera controls of the page and the bmsdi parameter each one sets.
struct CameraControl {
  const char* name;
  bmsdi::ParamId id;
};
constexpr CameraControl kCameraControls[] = {
    {"focus", bmsdi::ParamId::kFocus},
    {"autofocus", bmsdi::ParamId::kInstantaneousAutofocus},
    {"iris", bmsdi::ParamId::kApertureNormalised},
    {"gain", bmsdi::ParamId::kGainDb},
    {"white_balance", bmsdi::ParamId::kManualWhiteBalance},
    {"auto_white_balance", bmsdi::ParamId::kSetAutoWhiteBalance},
    {"shutter", bmsdi::ParamId::kShutterSpeed},
};

uint8_t Destination(const Query& q) {
  const std::string* c = Get(q, "camera");
  SERDP_CHECK_ARG(c, "missing 'camera' (1, 2 or both)");
  if (*c == "1") return blackmagic::kCameraLeft;
  if (*c == "2") return blackmagic::kCameraRight;
  if (*c == "both" || *c == "255") return blackmagic::kCameraAll;
  throw InvalidArgument("'camera' must be 1, 2 or both, got '" + *c + "'");
}

// M1200d limits (docs/oculus.md): 1.2 MHz up to 40 m, 2.1 MHz (and flexi) up to 10 m.
constexpr double kMinRange = 0.1;
double MaxRange(oculus::FreqMode f) { return f == oculus::FreqMode::kLowFrequency ? 40.0 : 10.0; }

const char* FreqName(oculus::FreqMode f) {
  return f == oculus::FreqMode::kLowFrequency ? "low" : f == oculus::FreqMode::kHighFrequency ? "high" : "flexi";
}

}  // namespace

Query ParseQuery(std::string_view query) {
  Query q;
  while (!query.empty()) {
    const auto amp = query.find('&');
    const std::string_view part = query.substr(0, amp);
    const auto eq = part.find('=');
    if (!part.empty()) q[Decode(part.substr(0, eq))] = eq == std::string_view::npos ? "" : Decode(part.substr(eq + 1));
    if (amp == std::string_view::npos) break;
    query.remove_prefix(amp + 1);
  }
  return q;
}

Reply Api::Handle(std::string_view method, std::string_view path, const Query& query, const StationStats& stats) {
  if (path == "/api/status" && method == "GET") return Json(200, StatusJson(stats));
  if (path == "/api/controls" && method == "GET") return Controls();
  const bool post = method == "POST";
  if (path == "/api/record" || path == "/api/camera" || path == "/api/sonar") {
    if (!post) return Reply{405, "text/plain", "use POST\n"};
    try {
      Reply r = path == "/api/record" ? Record(query) : path == "/api/camera" ? Camera(query) : Sonar(query);
      ++applied;
      return r;
    } catch (const InvalidArgument& e) {
      ++refused;
      spdlog::warn("station: refused {}: {}", path, e.what());
      return Refuse(e.what());
    } catch (const Error& e) {
      ++refused;
      return Refuse(e.what());
    }
  }
  return Reply{404, "text/plain", "not found\n"};
}

Reply Api::Controls() const {
  JsonWriter j;
  j.BeginObject().Key("camera").BeginArray();
  for (const auto& c : kCameraControls) {
    const auto& p = bmsdi::GetParameter(c.id);
    j.BeginObject().Member("name", c.name).Member("title", p.title).Member("kind", bmsdi::KindName(p.kind));
    j.Key("elements").BeginArray();
    for (size_t i = 0; i < p.count && p.kind != bmsdi::ValueKind::kVoid; ++i)
      j.BeginObject()
          .Member("name", p.ElementName(i))
          .Member("min", p.ElementMin(i))
          .Member("max", p.ElementMax(i))
          .EndObject();
    j.EndArray().EndObject();
  }
  j.EndArray().Key("sonar").BeginObject();
  j.Member("min_range_m", kMinRange).Member("max_range_m_low", MaxRange(oculus::FreqMode::kLowFrequency));
  j.Member("max_range_m_high", MaxRange(oculus::FreqMode::kHighFrequency));
  j.Key("ping_rates").BeginArray();
  for (const char* r : {"lowest", "low", "normal", "high", "highest"}) j.Value(r);
  j.EndArray().Key("data_bits").BeginArray().Value(8).Value(16).Value(32).EndArray();
  j.EndObject().EndObject();
  return Json(200, j.str());
}

Reply Api::Record(const Query& q) {
  const std::string* a = Get(q, "action");
  SERDP_CHECK_ARG(a, "missing 'action' (start, pause or stop)");
  if (*a == "start") {
    rec_.StartRecording();
  } else if (*a == "pause") {
    rec_.PauseRecording();
  } else if (*a == "stop") {
    spdlog::warn("station: stop requested: stopping and finalizing");
    rec_.RequestStop(recorder::StopReason::kOperator);
  } else {
    throw InvalidArgument("'action' must be start, pause or stop, got '" + *a + "'");
  }
  JsonWriter j;
  j.BeginObject().Member("ok", true).Member("action", *a).EndObject();
  return Json(200, j.str());
}

Reply Api::Camera(const Query& q) {
  const uint8_t dest = Destination(q);
  const std::string* name = Get(q, "control");
  SERDP_CHECK_ARG(name, "missing 'control'");
  const CameraControl* control = nullptr;
  for (const auto& c : kCameraControls)
    if (*name == c.name) control = &c;
  SERDP_CHECK_ARG(control, "unknown camera control '", *name, "'");
  const auto& p = bmsdi::GetParameter(control->id);
  bmsdi::Message m;
  if (p.kind == bmsdi::ValueKind::kVoid) {
    m = bmsdi::Trigger(dest, p);
  } else {
    std::vector<double> values{Number(q, "value")};
    if (control->id == bmsdi::ParamId::kManualWhiteBalance) values.push_back(Get(q, "tint") ? Number(q, "tint") : 0.0);
    bmsdi::EncodeOptions eo;
    eo.range_policy = bmsdi::RangePolicy::kReject;  // out of range: refused, nothing sent
    m = bmsdi::Assign(dest, p, values, eo);
  }
  const std::vector<uint8_t> bytes = bmsdi::EncodeMessage(m);
  rec_.SendCameraControl(bytes);
  JsonWriter j;
  j.BeginObject().Member("ok", true).Member("control", *name).Member("camera", static_cast<int>(dest));
  j.Member("sent", blackmagic::HexBytes(bytes)).EndObject();
  return Json(200, j.str());
}

Reply Api::Sonar(const Query& q) {
  SERDP_CHECK_THROW(rec_.has_sonar(), InvalidArgument, "no sonar");
  oculus::FireConfig c = rec_.SonarConfig();
  if (const std::string* f = Get(q, "freq")) {
    if (*f == "low") {
      c.freq = oculus::FreqMode::kLowFrequency;
    } else if (*f == "high") {
      c.freq = oculus::FreqMode::kHighFrequency;
    } else {
      throw InvalidArgument("'freq' must be low (1.2 MHz) or high (2.1 MHz), got '" + *f + "'");
    }
  }
  if (Get(q, "range_m")) c.range_m = Number(q, "range_m");
  if (Get(q, "gain_percent")) c.gain_percent = Number(q, "gain_percent");
  if (const std::string* r = Get(q, "ping_rate")) c.ping_rate = oculus::ParsePingRate(*r);
  if (Get(q, "data_bits")) {
    const double b = Number(q, "data_bits");
    SERDP_CHECK_ARG(b == 8 || b == 16 || b == 32, "'data_bits' must be 8, 16 or 32");
    c.data_bits = static_cast<int>(b);
  }
  SERDP_CHECK_ARG(c.range_m >= kMinRange && c.range_m <= MaxRange(c.freq), "range ", c.range_m,
                  " m is outside the M1200d's ", kMinRange, "..", MaxRange(c.freq), " m at ",
                  c.freq == oculus::FreqMode::kLowFrequency ? "1.2" : "2.1", " MHz");
  SERDP_CHECK_ARG(c.ping_rate != oculus::PingRate::kStandby, "'ping_rate' standby would stop the pings");
  c.Validate();
  rec_.SetSonarConfig(c);
  JsonWriter j;
  j.BeginObject().Member("ok", true).Member("config", oculus::ToString(c)).EndObject();
  return Json(200, j.str());
}

std::string Api::StatusJson(const StationStats& stats) {
  const recorder::LiveStatus s = rec_.Status();
  double rate = 0;
  {
    std::lock_guard l(rate_mutex_);
    const auto now = std::chrono::steady_clock::now();
    const double dt = std::chrono::duration<double>(now - last_t_).count();
    if (last_pings_ < 0 || s.pings_received < last_pings_) {
      last_pings_ = s.pings_received;
      last_t_ = now;
    } else if (dt >= 0.9) {
      pings_per_s_ = static_cast<double>(s.pings_received - last_pings_) / dt;
      last_pings_ = s.pings_received;
      last_t_ = now;
    }
    rate = pings_per_s_;
  }
  JsonWriter j(6);
  j.BeginObject().Member("type", "status").Member("running", s.running).Member("recording", s.recording);
  j.Member("stopping", s.stopping).Member("file", s.file).Member("duration_s", s.duration_s);
  j.Member("camera", s.camera).Member("cameras", s.cameras).Member("width", s.size.width);
  j.Member("height", s.size.height).Member("fps", s.fps).Member("samples_captured", s.samples_captured);
  j.Member("capture_queue", s.capture_queue).Member("capture_queue_capacity", s.capture_queue_capacity);
  j.Key("frames").BeginObject();
  for (size_t i = 0; i < s.frames.size(); ++i) j.Member(s.track_names[i], s.frames[i]);
  j.EndObject().Key("drops").BeginObject();
  for (const auto& [k, v] : s.drops) j.Member(k, v);
  j.EndObject().Member("file_bytes", s.file_bytes).Member("disk_free_bytes", s.disk_free_bytes);
  j.Key("sonar").BeginObject().Member("enabled", s.sonar).Member("connected", s.sonar_connected);
  j.Member("address", s.sonar_address).Member("pings_received", s.pings_received);
  j.Member("pings_written", s.pings_written).Member("pings_per_s", rate).Member("gaps", s.sonar_gaps);
  j.Member("disconnects", s.sonar_disconnects);
  if (s.sonar && s.running) {
    const oculus::FireConfig c = rec_.SonarConfig();
    j.Key("config").BeginObject().Member("range_m", c.range_m).Member("gain_percent", c.gain_percent);
    j.Member("ping_rate", oculus::PingRateName(c.ping_rate)).Member("freq", FreqName(c.freq));
    j.Member("data_bits", c.data_bits).EndObject();
  }
  if (auto v = oculus::PingView::TryParse(rec_.LatestPing())) {  // what the last ping says
    const oculus::FireConfig echoed = v->fire_config();
    j.Key("last_ping").BeginObject().Member("id", static_cast<int64_t>(v->ping_id()));
    j.Member("range_m", v->max_range()).Member("gain_percent", echoed.gain_percent);
    j.Member("beams", v->n_beams()).Member("ranges", v->n_ranges()).Member("bits", v->data_size_bits());
    j.Member("frequency_hz", v->frequency()).EndObject();
  }
  j.EndObject();
  j.Key("station").BeginObject().Member("clients", stats.clients).Member("ws_sent", stats.ws_sent);
  j.Member("ws_dropped", stats.ws_dropped).Member("refused", stats.refused);
  j.Member("previews_encoded", stats.previews_encoded).Member("previews_deferred", stats.previews_deferred);
  j.Member("controls_applied", stats.controls_applied);
  j.Member("controls_refused", stats.controls_refused).EndObject();
  j.EndObject();
  return j.str();
}

}  // namespace serdp::station
