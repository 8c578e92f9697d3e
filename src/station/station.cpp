// The station's server on its io thread: HTTP requests (the page's files, the API) and the
// WebSocket clients, each with a bounded queue of outgoing messages (full: dropped, counted).
#include <spdlog/spdlog.h>

#include <deque>
#include <fstream>
#include <future>
#include <iterator>
#include <random>

#include "assets.h"
#include "core/error.h"
#include "core/error_kinds.h"
#include "impl.h"

namespace serdp::station {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
using tcp = asio::ip::tcp;
using Request = http::request<http::string_body>;

namespace {

constexpr const char* kThreeJs = "/usr/share/javascript/three/three.min.js";

std::string RandomToken() {
  std::random_device rd;
  static const char* kHex = "0123456789abcdef";
  std::string t;
  for (int i = 0; i < 32; ++i) t += kHex[rd() & 15];
  return t;
}

// Same length and bytes, in time independent of where they differ.
bool SameSecret(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  unsigned char d = 0;
  for (size_t i = 0; i < a.size(); ++i) d |= static_cast<unsigned char>(a[i] ^ b[i]);
  return d == 0;
}

std::string_view Header(const Request& req, http::field f) {
  const auto it = req.find(f);
  return it == req.end() ? std::string_view() : std::string_view(it->value().data(), it->value().size());
}

std::string CookieValue(std::string_view cookies, std::string_view name) {
  while (!cookies.empty()) {
    const auto semi = cookies.find(';');
    std::string_view c = cookies.substr(0, semi);
    while (!c.empty() && c.front() == ' ') c.remove_prefix(1);
    if (c.size() > name.size() && c.substr(0, name.size()) == name && c[name.size()] == '=')
      return std::string(c.substr(name.size() + 1));
    if (semi == std::string_view::npos) break;
    cookies.remove_prefix(semi + 1);
  }
  return "";
}

bool LoopbackHost(std::string_view host) {
  const auto colon = host.rfind(':');
  if (colon != std::string_view::npos && host.find(']') == std::string_view::npos) host = host.substr(0, colon);
  if (host.size() > 2 && host.front() == '[') host = host.substr(1, host.find(']') - 1);
  return host == "localhost" || IsLoopback(std::string(host));
}

// Why a request is refused ("" = allowed): the token (query, cookie or bearer header) when
// one is set; a browser's Origin must be this server; without a token (loopback only) the
// Host must be a loopback name, so a DNS-rebound page cannot reach the API either.
std::string Refusal(const std::string& token, const Request& req, const Query& q) {
  const std::string_view host = Header(req, http::field::host);
  const std::string_view origin = Header(req, http::field::origin);
  if (!origin.empty() && origin != "http://" + std::string(host)) return "cross-origin request";
  if (token.empty()) return LoopbackHost(host) ? "" : "Host is not a loopback name";
  std::string given;
  if (const auto it = q.find("token"); it != q.end()) given = it->second;
  if (given.empty()) given = CookieValue(Header(req, http::field::cookie), "serdp_token");
  const std::string_view auth = Header(req, http::field::authorization);
  if (given.empty() && auth.substr(0, 7) == "Bearer ") given = std::string(auth.substr(7));
  return SameSecret(given, token) ? "" : "missing or wrong token";
}

}  // namespace

class WsSession : public std::enable_shared_from_this<WsSession> {
 public:
  WsSession(tcp::socket socket, Server& st) : ws_(std::move(socket)), st_(st) {}

  void Accept(Request req) {
    beast::get_lowest_layer(ws_).expires_never();
    ws_.set_option(websocket::stream_base::timeout::suggested(beast::role_type::server));
    boost::system::error_code ec;
    beast::get_lowest_layer(ws_).socket().set_option(asio::socket_base::send_buffer_size(st_.opt.send_buffer_bytes),
                                                     ec);
    ws_.async_accept(req, [self = shared_from_this()](beast::error_code e) {
      if (e) return;
      self->st_.sessions.insert(self);
      self->st_.clients.fetch_add(1);
      self->Read();
    });
  }

  void Send(const Outgoing& m) {
    if (closed_) return;
    if (queue_.size() >= st_.opt.client_queue) {
      st_.ws_dropped.fetch_add(1);
      return;
    }
    queue_.push_back(m);
    if (!writing_) Write();
  }

  bool Idle() const { return closed_ || queue_.empty(); }

  void Close() {
    if (closed_) return;
    closed_ = true;
    boost::system::error_code ec;
    beast::get_lowest_layer(ws_).socket().close(ec);
    if (st_.sessions.erase(shared_from_this())) st_.clients.fetch_sub(1);
  }

 private:
  void Read() {  // the page sends nothing we use; reading keeps control frames flowing
    ws_.async_read(buf_, [self = shared_from_this()](beast::error_code e, size_t) {
      if (e) return self->Close();
      self->buf_.consume(self->buf_.size());
      self->Read();
    });
  }

  void Write() {
    writing_ = true;
    ws_.binary(queue_.front().binary);
    ws_.async_write(asio::buffer(*queue_.front().data), [self = shared_from_this()](beast::error_code e, size_t) {
      self->writing_ = false;
      if (e) return self->Close();
      self->st_.ws_sent.fetch_add(1);
      self->queue_.pop_front();
      if (!self->queue_.empty() && !self->closed_) self->Write();
    });
  }

  websocket::stream<beast::tcp_stream> ws_;
  Server& st_;
  beast::flat_buffer buf_;
  std::deque<Outgoing> queue_;
  bool writing_ = false, closed_ = false;
};

class HttpSession : public std::enable_shared_from_this<HttpSession> {
 public:
  HttpSession(tcp::socket socket, Server& st) : stream_(std::move(socket)), st_(st) {}

  void Read() {
    parser_.emplace();
    parser_->header_limit(16 * 1024);
    parser_->body_limit(16 * 1024);
    stream_.expires_after(std::chrono::seconds(30));
    http::async_read(stream_, buf_, *parser_, [self = shared_from_this()](beast::error_code e, size_t) {
      if (e) return self->Shutdown();
      self->Handle(self->parser_->release());
    });
  }

 private:
  void Handle(Request req) {
    st_.http_requests.fetch_add(1);
    const std::string_view target(req.target().data(), req.target().size());
    const auto qmark = target.find('?');
    const std::string_view path = target.substr(0, qmark);
    const Query query = ParseQuery(qmark == std::string_view::npos ? "" : target.substr(qmark + 1));
    const std::string token = st_.opt.token;
    if (const std::string why = Refusal(token, req, query); !why.empty()) {
      st_.refused.fetch_add(1);
      spdlog::warn("station: refused {} {}: {}", std::string(req.method_string()), std::string(path), why);
      return Respond(req, Reply{why == "missing or wrong token" ? 401 : 403, "text/plain", why + "\n"});
    }
    if (websocket::is_upgrade(req)) {
      if (path != "/ws") return Respond(req, Reply{404, "text/plain", "not found\n"});
      stream_.expires_never();
      std::make_shared<WsSession>(stream_.release_socket(), st_)->Accept(std::move(req));
      return;
    }
    const std::string_view method(req.method_string().data(), req.method_string().size());
    if (path.substr(0, 5) == "/api/") return Respond(req, st_.Route(method, path, query));
    if (method != "GET" && method != "HEAD") return Respond(req, Reply{405, "text/plain", "use GET\n"});
    if (path == "/three.min.js") {
      if (st_.three_js.empty()) return Respond(req, Reply{404, "text/plain", "libjs-three is not installed\n"});
      return Respond(req, Reply{200, "text/javascript; charset=utf-8", st_.three_js});
    }
    const WebAsset* a = FindAsset(path == "/" ? std::string_view(st_.index) : path);
    if (!a) return Respond(req, Reply{404, "text/plain", "not found\n"});
    Respond(req, Reply{200, std::string(a->content_type), std::string(a->data)}, path == "/" && !token.empty());
  }

  void Respond(const Request& req, Reply r, bool set_cookie = false) {
    auto res = std::make_shared<http::response<http::string_body>>(static_cast<http::status>(r.status), req.version());
    res->set(http::field::server, "serdp-station");
    res->set(http::field::content_type, r.content_type);
    res->set(http::field::cache_control, "no-store");
    res->set("X-Content-Type-Options", "nosniff");
    res->set("Content-Security-Policy",
             "default-src 'self'; img-src 'self' blob:; connect-src 'self'; frame-ancestors 'none'");
    // The page's own files and API calls carry the token from here on.
    if (set_cookie)
      res->set(http::field::set_cookie, "serdp_token=" + st_.opt.token + "; HttpOnly; SameSite=Strict; Path=/");
    res->keep_alive(req.keep_alive());
    res->body() = std::move(r.body);
    res->prepare_payload();
    if (req.method() == http::verb::head) res->body().clear();
    http::async_write(stream_, *res, [self = shared_from_this(), res](beast::error_code e, size_t) {
      if (e || res->need_eof()) return self->Shutdown();
      self->Read();
    });
  }

  void Shutdown() {
    boost::system::error_code ec;
    stream_.socket().shutdown(tcp::socket::shutdown_send, ec);
  }

  beast::tcp_stream stream_;
  Server& st_;
  beast::flat_buffer buf_;
  std::optional<http::request_parser<http::string_body>> parser_;
};

StationStats Server::Stats() const {
  StationStats s;
  s.http_requests = http_requests.load();
  s.refused = refused.load();
  s.clients = clients.load();
  s.ws_sent = ws_sent.load();
  s.ws_dropped = ws_dropped.load();
  s.previews_encoded = previews.load();
  s.previews_deferred = previews_deferred.load();
  return s;
}

StationStats Station::Impl::Stats() const {
  StationStats s = Server::Stats();
  s.controls_applied = api.applied.load();
  s.controls_refused = api.refused.load();
  if (slam) slam->AddStats(&s);
  return s;
}

void Server::Accept() {
  acceptor->async_accept(asio::make_strand(io), [this](beast::error_code e, tcp::socket socket) {
    if (e == asio::error::operation_aborted || !acceptor->is_open()) return;
    if (!e) std::make_shared<HttpSession>(std::move(socket), *this)->Read();
    Accept();
  });
}

void Server::Broadcast(Outgoing m) {
  asio::post(io, [this, m = std::move(m)] {
    const auto all = sessions;  // Send may close (and erase) a session
    for (const auto& s : all) s->Send(m);
  });
}

void Server::Flush(std::chrono::milliseconds max) {
  const auto end = std::chrono::steady_clock::now() + max;
  while (std::chrono::steady_clock::now() < end) {
    auto idle = std::make_shared<std::promise<bool>>();  // outlives a wait that times out
    auto f = idle->get_future();
    asio::post(io, [this, idle] {
      bool all = true;
      for (const auto& s : sessions) all = all && s->Idle();
      idle->set_value(all);
    });
    if (f.wait_until(end) != std::future_status::ready) return;  // io thread busy past the limit
    if (f.get()) return;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
}

void Server::Listen() {
  if (opt.token.empty() && !IsLoopback(opt.address)) opt.token = RandomToken();
  try {
    const tcp::endpoint ep(asio::ip::make_address(opt.address), opt.port);
    acceptor.emplace(io);
    acceptor->open(ep.protocol());
    acceptor->set_option(asio::socket_base::reuse_address(true));
    acceptor->bind(ep);
    acceptor->listen();
    bound_port = acceptor->local_endpoint().port();
  } catch (const boost::system::system_error& e) {
    throw CantCreateError("station: cannot listen on " + opt.address + ":" + std::to_string(opt.port) + ": " +
                          e.code().message());
  }
  {  // Debian's libjs-three, at its installed path (the only file read, never a requested one)
    std::ifstream f(kThreeJs, std::ios::binary);
    three_js.assign(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
    if (three_js.empty()) spdlog::warn("station: {} not found: no 3D view (apt-get install libjs-three)", kThreeJs);
  }
  started = true;
  Accept();
  io_thread = std::thread([this] { io.run(); });
}

void Server::Wake() {
  {
    std::lock_guard l(wake_mutex);
    stopping = true;
  }
  wake_cv.notify_all();
}

void Server::Close() {
  asio::post(io, [this] {
    boost::system::error_code ec;
    acceptor->close(ec);
    const auto all = sessions;
    for (const auto& s : all) s->Close();
  });
  // Let the closes run, then leave whatever HTTP exchange is still open.
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  io.stop();
  io_thread.join();
  sessions.clear();
}

std::string Server::Url() const {
  std::string host = opt.address;
  const auto a = asio::ip::make_address(host);
  if (a.is_unspecified())
    host = asio::ip::host_name();
  else if (a.is_v6())
    host = "[" + host + "]";
  std::string u = "http://" + host + ":" + std::to_string(bound_port) + "/";
  if (!opt.token.empty()) u += "?token=" + opt.token;
  return u;
}

Station::Station(StationOptions options, recorder::Recorder& recorder) {
  options.Validate();
  impl_ = std::make_shared<Impl>(std::move(options), recorder);
}

Station::~Station() { Stop(); }

void Station::Start() {
  Impl& m = *impl_;
  if (m.started) return;
  if (m.opt.slam) m.slam = std::make_unique<LiveSlam>(m);  // before the io thread reads it (stats)
  m.Listen();
  m.preview_thread = std::thread([&m] { m.PreviewLoop(); });
  spdlog::info("station: {}", url());
}

void Station::Stop() {
  Impl& m = *impl_;
  if (!m.started || m.stopped) return;
  m.stopped = true;
  m.Wake();
  m.preview_thread.join();
  if (m.slam) m.slam->Finish();  // writes the trajectory and cloud beside the file
  m.Close();
}

uint16_t Station::port() const { return impl_->bound_port; }
const std::string& Station::token() const { return impl_->opt.token; }
std::string Station::url() const { return impl_->Url(); }

StationStats Station::stats() const { return impl_->Stats(); }

std::unique_ptr<Station> StartStation(recorder::Recorder& recorder, const std::string& listen, StationOptions o) {
  if (listen.empty()) return nullptr;
  ParseListen(listen, &o);
  auto st = std::make_unique<Station>(o, recorder);
  st->Start();
  return st;
}

}  // namespace serdp::station
