#include <cctype>
#include <cstdlib>

#include "core/error.h"
#include "core/yaml.h"
#include "station/asio.h"
#include "station/station.h"

namespace serdp::station {

void StationOptions::Validate() const {
  boost::system::error_code ec;
  boost::asio::ip::make_address(address, ec);
  SERDP_CHECK_ARG(!ec, "StationOptions.address '", address, "' is not an IP address");
  SERDP_CHECK_ARG(preview_fps >= 0.5 && preview_fps <= 30, "StationOptions.preview_fps must be in [0.5, 30]");
  SERDP_CHECK_ARG(preview_width >= 64 && preview_width <= 1920, "StationOptions.preview_width must be in [64, 1920]");
  SERDP_CHECK_ARG(fan_width >= 64 && fan_width <= 1920, "StationOptions.fan_width must be in [64, 1920]");
  SERDP_CHECK_ARG(jpeg_quality >= 10 && jpeg_quality <= 100, "StationOptions.jpeg_quality must be in [10, 100]");
  SERDP_CHECK_ARG(status_hz >= 0.2 && status_hz <= 20, "StationOptions.status_hz must be in [0.2, 20]");
  SERDP_CHECK_ARG(client_queue >= 1 && client_queue <= 1024, "StationOptions.client_queue must be in [1, 1024]");
  SERDP_CHECK_ARG(!fuse || slam, "StationOptions.fuse needs slam (the poses)");
  SERDP_CHECK_ARG(fuse_voxel_m >= 0.005 && fuse_voxel_m <= 0.5, "StationOptions.fuse_voxel_m must be in [0.005, 0.5]");
  SERDP_CHECK_ARG(fuse_final_voxel_m >= 0.005 && fuse_final_voxel_m <= 0.5,
                  "StationOptions.fuse_final_voxel_m must be in [0.005, 0.5]");
  SERDP_CHECK_ARG(send_buffer_bytes >= 4096, "StationOptions.send_buffer_bytes must be >= 4096");
  for (char c : token)
    SERDP_CHECK_ARG(std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_',
                    "the station token may only hold letters, digits, - and _");
}

void StationOptions::Describe(YamlWriter& y) const {
  y.Field("address", address)
      .Field("port", static_cast<int>(port))
      .Field("token_required", !token.empty() || !IsLoopback(address))
      .Field("preview_fps", preview_fps)
      .Field("preview_width", preview_width)
      .Field("fan_width", fan_width)
      .Field("jpeg_quality", jpeg_quality)
      .Field("status_hz", status_hz)
      .Field("client_queue", static_cast<uint64_t>(client_queue))
      .Field("send_buffer_bytes", send_buffer_bytes)
      .Field("slam", slam)
      .Field("fuse", fuse)
      .Field("fuse_voxel_m", fuse_voxel_m)
      .Field("fuse_final_pass", fuse_final_pass)
      .Field("fuse_final_voxel_m", fuse_final_voxel_m);
}

void ParseListen(const std::string& listen, StationOptions* options) {
  std::string addr, port;
  if (!listen.empty() && listen[0] == '[') {  // [IPv6]:PORT
    const auto close = listen.find("]:");
    SERDP_CHECK_ARG(close != std::string::npos, "--ui: expected [ADDR]:PORT, got '", listen, "'");
    addr = listen.substr(1, close - 1);
    port = listen.substr(close + 2);
  } else if (const auto colon = listen.rfind(':'); colon != std::string::npos) {
    addr = listen.substr(0, colon);
    port = listen.substr(colon + 1);
  } else {
    port = listen;
  }
  char* end = nullptr;
  const long p = std::strtol(port.c_str(), &end, 10);
  SERDP_CHECK_ARG(!port.empty() && end && *end == 0 && p >= 0 && p < 65536, "--ui: bad port '", port,
                  "' (expected [ADDR:]PORT)");
  if (!addr.empty()) {
    boost::system::error_code ec;
    boost::asio::ip::make_address(addr, ec);
    SERDP_CHECK_ARG(!ec, "--ui: '", addr, "' is not an IP address");
    options->address = addr;
  }
  options->port = static_cast<uint16_t>(p);
}

bool IsLoopback(const std::string& address) {
  boost::system::error_code ec;
  const auto a = boost::asio::ip::make_address(address, ec);
  return !ec && a.is_loopback();
}

}  // namespace serdp::station
