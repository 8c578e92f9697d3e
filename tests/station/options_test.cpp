// StationOptions: the --ui address forms, loopback detection and validation.
#include <gtest/gtest.h>

#include "core/error.h"
#include "station/station.h"

namespace serdp::station {
namespace {

TEST(StationOptions, ParseListenForms) {
  StationOptions o;
  ParseListen("8080", &o);
  EXPECT_EQ(o.address, "127.0.0.1");  // the default stays loopback
  EXPECT_EQ(o.port, 8080);
  ParseListen("0.0.0.0:9000", &o);
  EXPECT_EQ(o.address, "0.0.0.0");
  EXPECT_EQ(o.port, 9000);
  ParseListen("[::1]:0", &o);
  EXPECT_EQ(o.address, "::1");
  EXPECT_EQ(o.port, 0);
  for (const char* bad : {"", "x", "host:80", "1.2.3.4:", "1.2.3.4:70000", "8080x", "[::1]80", "-1"})
    EXPECT_THROW(ParseListen(bad, &o), InvalidArgument) << bad;
}

TEST(StationOptions, LoopbackIsOnlyLoopback) {
  EXPECT_TRUE(IsLoopback("127.0.0.1"));
  EXPECT_TRUE(IsLoopback("127.8.9.10"));
  EXPECT_TRUE(IsLoopback("::1"));
  EXPECT_FALSE(IsLoopback("0.0.0.0"));
  EXPECT_FALSE(IsLoopback("192.168.1.2"));
  EXPECT_FALSE(IsLoopback("::"));
  EXPECT_FALSE(IsLoopback("localhost"));  // names are not resolved: not an address
}

TEST(StationOptions, ValidateNamesTheField) {
  StationOptions o;
  EXPECT_NO_THROW(o.Validate());
  auto expect_bad = [](StationOptions b, const char* field) {
    try {
      b.Validate();
      ADD_FAILURE() << field << " accepted";
    } catch (const InvalidArgument& e) {
      EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
    }
  };
  StationOptions b = o;
  b.preview_fps = 0;
  expect_bad(b, "preview_fps");
  b = o;
  b.client_queue = 0;
  expect_bad(b, "client_queue");
  b = o;
  b.address = "nowhere";
  expect_bad(b, "address");
  b = o;
  b.token = "a b";
  expect_bad(b, "token");
  b = o;
  b.jpeg_quality = 101;
  expect_bad(b, "jpeg_quality");
  b = o;
  b.fuse = true;  // the fusion takes the SLAM's poses
  expect_bad(b, "fuse needs slam");
  b.slam = true;
  EXPECT_NO_THROW(b.Validate());
  b.fuse_voxel_m = 0.001;
  expect_bad(b, "fuse_voxel_m");
}

}  // namespace
}  // namespace serdp::station
