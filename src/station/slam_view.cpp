// lsd_slam_cli --ui: the SLAM's view on the station's server. The tool's thread calls Update
// between frames; what is due is built there (the SLAM is not read from another thread) and
// handed to the io thread, which writes it to every page (bounded queues, as the station's).
#include "station/slam_view.h"

#include <spdlog/spdlog.h>

#include <filesystem>
#include <mutex>

#include "core/error.h"
#include "core/json.h"
#include "impl.h"

namespace serdp::station {

namespace {
using SteadyTime = std::chrono::steady_clock;
constexpr auto kTrajectoryEvery = std::chrono::seconds(1);
constexpr auto kCloudEvery = std::chrono::seconds(4);
}  // namespace

struct SlamView::Impl : Server {
  std::string input;
  SteadyTime::time_point next_push{}, next_cloud{};
  int64_t seen_clients = 0;  // a page that connects gets the cloud at once
  mutable std::mutex last_mutex;
  std::string last;  // the newest message, for GET /api/status

  Impl(StationOptions o, std::string in) : Server(std::move(o)), input(std::move(in)) { index = "/slam.html"; }

  Reply Route(std::string_view method, std::string_view path, const Query&) override {
    if (method != "GET") return Reply{405, "text/plain", "use GET\n"};
    if (path != "/api/status") return Reply{404, "text/plain", "not found\n"};
    std::lock_guard l(last_mutex);
    return Reply{200, "application/json", last.empty() ? std::string("{\"type\": \"slam\", \"poses\": 0}") : last};
  }

  void Push(const lsdslam::stereo::StereoSlam& slam, const SlamProgress& p, bool cloud, bool done) {
    JsonWriter j(9);
    j.BeginObject().Member("type", "slam").Member("input", std::filesystem::path(input).filename().string());
    j.Member("read", p.read).Member("total", p.total).Member("fed", p.processed).Member("skipped", p.dropped);
    j.Member("t", p.t).Member("done", done);
    SlamMembers(j, slam, cloud);
    j.EndObject();
    auto m = std::make_shared<const std::string>(j.str());
    {
      std::lock_guard l(last_mutex);
      last = *m;
    }
    if (clients.load() > 0) Broadcast({std::move(m), false});
  }
};

SlamView::SlamView(StationOptions options, std::string input) {
  options.Validate();
  impl_ = std::make_shared<Impl>(std::move(options), std::move(input));
}

SlamView::~SlamView() { Stop(); }

void SlamView::Start() {
  if (impl_->started) return;
  impl_->Listen();
  spdlog::info("slam view: {}", url());
}

void SlamView::Update(const lsdslam::stereo::StereoSlam& slam, const SlamProgress& progress) {
  Impl& m = *impl_;
  const auto now = SteadyTime::now();
  const int64_t clients = m.clients.load();
  const bool joined = clients > m.seen_clients;
  m.seen_clients = clients;
  if (now < m.next_push && !joined) return;
  const bool cloud = clients > 0 && (now >= m.next_cloud || joined);
  m.Push(slam, progress, cloud, false);
  m.next_push = now + kTrajectoryEvery;
  if (cloud) m.next_cloud = now + kCloudEvery;
}

void SlamView::Finish(const lsdslam::stereo::StereoSlam& slam, const SlamProgress& progress) {
  Impl& m = *impl_;
  if (!m.started || m.stopped) return;
  m.Push(slam, progress, true, true);
  m.Flush(std::chrono::seconds(3));
  Stop();
}

void SlamView::Stop() {
  Impl& m = *impl_;
  if (!m.started || m.stopped) return;
  m.stopped = true;
  m.Wake();
  m.Close();
}

uint16_t SlamView::port() const { return impl_->bound_port; }
std::string SlamView::url() const { return impl_->Url(); }
StationStats SlamView::stats() const { return impl_->Stats(); }

std::unique_ptr<SlamView> StartSlamView(const std::string& listen, const std::string& token, const std::string& input) {
  if (listen.empty()) return nullptr;
  StationOptions o;
  ParseListen(listen, &o);
  o.token = token;
  auto v = std::make_unique<SlamView>(o, input);
  v->Start();
  return v;
}

}  // namespace serdp::station
