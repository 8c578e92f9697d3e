// Wire format: the real M1200d ping (golden values from shared/data/README.md) and
// serialize -> parse round trips for every message type and version.
#include "oculus/messages.h"

#include <gtest/gtest.h>

#include <fstream>
#include <iterator>
#include <random>

#include "core/error.h"
#include "oculus/ping.h"
#include "test_util.h"

namespace serdp::oculus {
namespace {

SharedBytes LoadFile(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return MakeShared(Bytes(std::istreambuf_iterator<char>(in), {}));
}

TEST(RealPing, EveryDecodedValue) {
  SERDP_REQUIRE_SHARED("oculus/one_ping_8bit.raw");
  const SharedBytes buf = LoadFile(test::SharedDataDir() / "oculus/one_ping_8bit.raw");
  ASSERT_EQ(buf->size(), 182016u);
  EXPECT_EQ(ValidatePing(*buf), "");
  const PingView v(buf);
  const MessageHeader& h = v.header();
  EXPECT_EQ(h.oculus_id, 0x4f53);
  EXPECT_EQ(h.src_device_id, 7892);
  EXPECT_EQ(h.dst_device_id, 0);
  EXPECT_EQ(h.msg_id, 0x23);
  EXPECT_EQ(h.msg_version, 0);
  EXPECT_EQ(h.payload_size, 182000u);
  EXPECT_EQ(h.spare2, 0);
  EXPECT_EQ(v.version(), 1);

  const FireMessage& f = v.fire();
  EXPECT_EQ(f.master_mode, 2);
  EXPECT_EQ(f.flags, 0x19);
  EXPECT_EQ(f.range, 2.0);
  EXPECT_EQ(f.gain_percent, 50.0);
  EXPECT_EQ(f.speed_of_sound, 1490.658551265436);
  EXPECT_EQ(f.salinity, 0.0);
  EXPECT_EQ(f.ping_rate, 0xC3);  // firmware quirk, decoded faithfully
  EXPECT_EQ(f.network_speed, 0x19);
  EXPECT_EQ(f.gamma, 0x7F);
  const FireConfig cfg = v.fire_config();
  EXPECT_EQ(cfg.freq, FreqMode::kHighFrequency);
  EXPECT_EQ(cfg.data_bits, 8);
  EXPECT_EQ(cfg.n_beams, 256);
  EXPECT_FALSE(cfg.gain_per_row);
  EXPECT_TRUE(cfg.gain_assist);

  const PingResultInfo& p = v.info();
  EXPECT_EQ(p.ping_id, 415323u);
  EXPECT_EQ(p.status, 0u);
  EXPECT_EQ(p.frequency, 2098880.5970149254);
  EXPECT_EQ(p.speed_of_sound_used, 1490.658551265436);
  EXPECT_EQ(p.ping_start_time, 3103899264.0);
  EXPECT_EQ(p.data_size, 0);
  EXPECT_EQ(p.range_resolution, 0.0028421889710794315);
  EXPECT_EQ(p.n_ranges, 703);
  EXPECT_EQ(p.n_beams, 256);
  EXPECT_EQ(p.image_offset, 2048u);
  EXPECT_EQ(p.image_size, 179968u);
  EXPECT_EQ(p.message_size, 182016u);
  EXPECT_EQ(v.bytes_per_sample(), 1);
  EXPECT_FALSE(v.has_gains());
  EXPECT_NEAR(v.max_range(), 1.998, 5e-4);
  EXPECT_DOUBLE_EQ(v.range_of_bin(350), 350 * 0.0028421889710794315);

  // Bearings: -3000 .. 3000, ascending, steps 22..26, centre pair +-11.
  EXPECT_EQ(v.bearing_raw(0), -3000);
  EXPECT_EQ(v.bearing_raw(255), 3000);
  EXPECT_DOUBLE_EQ(v.bearing_deg(0), -30.0);
  EXPECT_NEAR(v.bearing_rad(255), 30.0 * M_PI / 180.0, 1e-12);
  EXPECT_EQ(v.bearing_raw(127), -11);
  EXPECT_EQ(v.bearing_raw(128), 11);
  for (int b = 1; b < 256; ++b) {
    const int step = v.bearing_raw(b) - v.bearing_raw(b - 1);
    EXPECT_GE(step, 22) << b;
    EXPECT_LE(step, 26) << b;
  }

  // Image statistics.
  EXPECT_EQ(v.image_sum(), 10052524u);
  uint32_t mn = 255, mx = 0;
  for (int r = 0; r < v.n_ranges(); ++r)
    for (int b = 0; b < v.n_beams(); ++b) {
      mn = std::min(mn, v.sample(r, b));
      mx = std::max(mx, v.sample(r, b));
    }
  EXPECT_EQ(mn, 0u);
  EXPECT_EQ(mx, 254u);
  EXPECT_NEAR(static_cast<double>(v.image_sum()) / (703.0 * 256.0), 55.857, 1e-3);
  const uint32_t row0[8] = {42, 45, 47, 48, 48, 49, 48, 46};
  for (int b = 0; b < 8; ++b) EXPECT_EQ(v.sample(0, b), row0[b]) << b;
  EXPECT_EQ(v.sample(350, 128), 237u);
  EXPECT_EQ(v.at(350, 128), 237u);
  const uint32_t row702[8] = {61, 51, 94, 103, 68, 47, 62, 55};
  for (int b = 0; b < 8; ++b) EXPECT_EQ(v.sample(702, 248 + b), row702[b]) << b;
  EXPECT_THROW(v.at(703, 0), InvalidArgument);
  EXPECT_THROW(v.at(0, 256), InvalidArgument);
  // Temperature/pressure: the raw bytes at 69..84 (garbage doubles) are decoded verbatim.
  EXPECT_NEAR(p.temperature, 2.6e-76, 0.1e-76);
  EXPECT_NEAR(p.pressure, -1.37e194, 0.01e194);
}

TEST(RealPing, CorruptionsAreReportedNotRead) {
  SERDP_REQUIRE_SHARED("oculus/one_ping_8bit.raw");
  const SharedBytes buf = LoadFile(test::SharedDataDir() / "oculus/one_ping_8bit.raw");
  auto corrupt = [&](size_t off, std::vector<uint8_t> bytes) {
    Bytes b = *buf;
    for (size_t i = 0; i < bytes.size(); ++i) b[off + i] = bytes[i];
    return b;
  };
  EXPECT_NE(ValidatePing(Bytes(buf->begin(), buf->begin() + 100)).find("payloadSize"), std::string::npos);
  EXPECT_NE(ValidatePing(corrupt(0, {0x00})).find("magic"), std::string::npos);
  EXPECT_NE(ValidatePing(corrupt(6, {0x22})).find("msgId"), std::string::npos);
  // imageOffset (@110 in v1) pointing past the end.
  EXPECT_NE(ValidatePing(corrupt(110, {0x00, 0x00, 0x10, 0x00})).find("exceeds"), std::string::npos);
  // imageOffset overlapping the bearings.
  EXPECT_NE(ValidatePing(corrupt(110, {0x10, 0x00, 0x00, 0x00})).find("overlaps"), std::string::npos);
  // nBeams (@108) too large for the image size.
  EXPECT_NE(ValidatePing(corrupt(108, {0x00, 0x02})).find("imageSize"), std::string::npos);
  // dataSize (@97) invalid.
  EXPECT_NE(ValidatePing(corrupt(97, {9})).find("dataSize"), std::string::npos);
  EXPECT_THROW(PingView(MakeShared(corrupt(97, {9}))), FormatError);
  std::string err;
  EXPECT_FALSE(PingView::TryParse(MakeShared(corrupt(0, {1})), &err).has_value());
  EXPECT_FALSE(err.empty());
}

TEST(Messages, HeaderRoundTrip) {
  MessageHeader h{kOculusId, 7892, 3, 0x23, 2, 123456, 42};
  Bytes b(16);
  EncodeHeader(h, b);
  EXPECT_EQ(b[0], 0x53);
  EXPECT_EQ(b[1], 0x4f);
  EXPECT_EQ(DecodeHeader(b), h);
  EXPECT_THROW(DecodeHeader(std::span<const uint8_t>(b).first(15)), FormatError);
}

TEST(Messages, FireMessageMatchesReferenceBytes) {
  // The liboculus default configuration as v2 (range 5, gain 50, flags 0x5d, gamma 127).
  FireConfig c;
  c.range_m = 5;
  c.gain_percent = 50;
  c.gain_per_row = true;
  c.gain_assist = true;
  c.n_beams = 512;
  const Bytes b = c.Encode();
  ASSERT_EQ(b.size(), 89u);
  const Bytes head = {0x53, 0x4f, 0, 0, 0, 0, 0x15, 0, 0x02, 0, 0x49, 0, 0, 0, 0, 0, 0x02, 0x00, 0xff, 0x7f, 0x5d};
  EXPECT_EQ(Bytes(b.begin(), b.begin() + 21), head);
  const Bytes range5 = {0, 0, 0, 0, 0, 0, 0x14, 0x40};
  EXPECT_EQ(Bytes(b.begin() + 21, b.begin() + 29), range5);
  const Bytes gain50 = {0, 0, 0, 0, 0, 0, 0x49, 0x40};
  EXPECT_EQ(Bytes(b.begin() + 29, b.begin() + 37), gain50);
  for (size_t i = 37; i < 89; ++i) EXPECT_EQ(b[i], 0) << i;

  c.version = 1;
  const Bytes b1 = c.Encode();
  ASSERT_EQ(b1.size(), 53u);
  EXPECT_EQ(b1[8], 1);
  EXPECT_EQ(b1[10], 0x25);
  EXPECT_TRUE(std::equal(b1.begin() + 16, b1.end(), b.begin() + 16));

  // oc_client defaults: range 4, gain 50, no gain assist, 8-bit -> flags 0x4d with gains+512.
  FireConfig d;
  d.gain_per_row = true;
  d.n_beams = 512;
  EXPECT_EQ(d.ToMessage().flags, 0x4d);
  const Bytes range4 = {0, 0, 0, 0, 0, 0, 0x10, 0x40};
  const Bytes bd = d.Encode();
  EXPECT_EQ(Bytes(bd.begin() + 21, bd.begin() + 29), range4);
}

TEST(Messages, FireConfigRoundTripAllVariants) {
  for (int version : {1, 2})
    for (int bits : {8, 16, 32})
      for (int beams : {256, 512})
        for (bool gains : {false, true})
          for (auto freq : {FreqMode::kLowFrequency, FreqMode::kHighFrequency}) {
            if (bits == 32 && version == 1) continue;
            FireConfig c;
            c.version = version;
            c.data_bits = bits;
            c.n_beams = beams;
            c.gain_per_row = gains;
            c.freq = freq;
            c.range_m = 7.25;
            c.gain_percent = 33.5;
            c.gamma = 200;
            c.ping_rate = PingRate::kHighest;
            c.speed_of_sound = 1500.5;
            c.salinity = 35;
            c.Validate();
            const Bytes b = c.Encode();
            const FireMessage m = DecodeFireMessage(b, version);
            EXPECT_EQ(m.header.payload_size, b.size() - 16);
            EXPECT_EQ(FireConfig::FromMessage(m), c) << ToString(c);
            EXPECT_EQ(EncodeFireMessage(m, version, false), b);
          }
  FireConfig bad;
  bad.version = 1;
  bad.data_bits = 32;
  EXPECT_THROW(bad.Validate(), InvalidArgument);
  bad = FireConfig{};
  bad.range_m = -1;
  EXPECT_THROW(bad.Validate(), InvalidArgument);
  bad = FireConfig{};
  bad.n_beams = 100;
  EXPECT_THROW(bad.Validate(), InvalidArgument);
}

TEST(Messages, StatusRoundTrip) {
  StatusMessage s;
  s.header.src_device_id = 7892;
  s.device_id = 7892;
  s.part_number = kPartNumberM1200d;
  s.status = 3 | status_bits::kHighTemperature;
  s.version = {0x01020003, 20200101, 4, 5, 6, 7};
  s.ip_addr = IpFromString("169.254.37.93");
  s.ip_mask = IpFromString("255.255.0.0");
  s.connected_ip_addr = IpFromString("169.254.1.2");
  s.mac = {1, 2, 3, 4, 5, 6};
  for (int i = 0; i < 8; ++i) s.temperature[static_cast<size_t>(i)] = 20.5 + i;
  s.pressure = 1.25;
  const Bytes b = EncodeStatus(s);
  ASSERT_EQ(b.size(), 142u);
  EXPECT_EQ(b[52], 169);  // first octet in the low byte
  const StatusMessage d = DecodeStatus(b);
  EXPECT_EQ(d, s);
  EXPECT_EQ(IpToString(d.ip_addr), "169.254.37.93");
  EXPECT_EQ(d.master_status(), MasterStatus::kMainRun);
  EXPECT_TRUE(d.high_temperature());
  EXPECT_FALSE(d.over_temperature_shutdown());
  EXPECT_TRUE(d.healthy());
  EXPECT_THROW(DecodeStatus(std::span<const uint8_t>(b).first(141)), FormatError);
  Bytes longer = b;
  longer.push_back(0);
  EXPECT_THROW(DecodeStatus(longer), FormatError);
  Bytes bad_magic = b;
  bad_magic[0] = 0;
  EXPECT_THROW(DecodeStatus(bad_magic), FormatError);
  EXPECT_THROW(IpFromString("1.2.3"), InvalidArgument);
}

TEST(Messages, UserConfigAndHeaderOnly) {
  UserConfigMessage u;
  u.header.src_device_id = 5;
  u.ip_addr = IpFromString("10.0.0.7");
  u.ip_mask = IpFromString("255.255.255.0");
  u.dhcp_enable = 1;
  const Bytes b = EncodeUserConfig(u);
  ASSERT_EQ(b.size(), 28u);
  UserConfigMessage d = DecodeUserConfig(b);
  EXPECT_EQ(d.header.msg_id, 0x55);
  EXPECT_EQ(d.header.payload_size, 12u);
  EXPECT_EQ(d.ip_addr, u.ip_addr);
  EXPECT_EQ(d.ip_mask, u.ip_mask);
  EXPECT_EQ(d.dhcp_enable, 1u);
  const Bytes dummy = EncodeHeaderOnly(MessageId::kDummy, 7892);
  const MessageHeader h = DecodeHeader(dummy);
  EXPECT_EQ(h.msg_id, 0xff);
  EXPECT_EQ(h.payload_size, 0u);
  EXPECT_EQ(h.src_device_id, 7892);
}

TEST(Messages, PingRateTable) {
  EXPECT_EQ(PingRateMaxHz(PingRate::kNormal), 10);
  EXPECT_EQ(PingRateMaxHz(PingRate::kHigh), 15);
  EXPECT_EQ(PingRateMaxHz(PingRate::kHighest), 40);
  EXPECT_EQ(PingRateMaxHz(PingRate::kLow), 5);
  EXPECT_EQ(PingRateMaxHz(PingRate::kLowest), 2);
  EXPECT_EQ(PingRateMaxHz(PingRate::kStandby), 0);
  EXPECT_EQ(ParsePingRate("highest"), PingRate::kHighest);
  EXPECT_THROW(ParsePingRate("fast"), InvalidArgument);
}

// Builds pings of every version/size/gain combination with known samples and parses them.
TEST(PingBuilder, RoundTripEveryLayout) {
  std::mt19937 rng(7);
  for (int version : {1, 2})
    for (int bits : {8, 16, 32})
      for (bool gains : {false, true}) {
        if (bits == 32 && version == 1) continue;
        FireConfig cfg;
        cfg.version = version;
        cfg.data_bits = bits;
        cfg.gain_per_row = gains;
        cfg.n_beams = 512;
        PingContent c;
        c.n_beams = 37;  // odd sizes on purpose
        c.n_ranges = 23;
        for (int b = 0; b < c.n_beams; ++b) c.bearings.push_back(static_cast<int16_t>(-6500 + 350 * b));
        const uint64_t maxv = bits == 32 ? 0xffffffffull : (1ull << bits) - 1;
        std::uniform_int_distribution<uint64_t> dist(0, maxv);
        for (int i = 0; i < c.n_beams * c.n_ranges; ++i) c.samples.push_back(static_cast<uint32_t>(dist(rng)));
        c.samples[0] = static_cast<uint32_t>(maxv);
        for (int r = 0; r < c.n_ranges; ++r) c.gains.push_back(static_cast<uint32_t>(1000 + r));
        c.range_resolution = 0.01;
        c.frequency = 1.2e6;
        c.speed_of_sound_used = 1481.5;
        c.ping_id = 99;
        c.ping_start_time = 12.5;
        c.src_device_id = 7892;
        c.heading = 10;
        c.pitch = -2;
        c.roll = 1;
        const SharedBytes msg = MakeShared(BuildPing(cfg, c));
        ASSERT_EQ(ValidatePing(*msg), "") << version << " " << bits << " " << gains;
        const PingView v(msg);
        EXPECT_EQ(v.version(), version);
        EXPECT_EQ(v.data_size_bits(), bits);
        EXPECT_EQ(v.has_gains(), gains);
        EXPECT_EQ(v.n_beams(), 37);
        EXPECT_EQ(v.n_ranges(), 23);
        EXPECT_EQ(v.ping_id(), 99u);
        EXPECT_EQ(v.header().src_device_id, 7892);
        EXPECT_EQ(v.info().image_offset % 8, 0u);
        EXPECT_EQ(v.info().ping_start_time, version == 2 ? 12.5 : 12.0);
        EXPECT_EQ(v.info().heading, version == 2 ? 10.0 : 0.0);
        EXPECT_EQ(v.fire_config(), cfg);
        uint64_t sum = 0;
        for (int r = 0; r < c.n_ranges; ++r) {
          EXPECT_EQ(v.gain(r), gains ? 1000u + r : 0u);
          for (int b = 0; b < c.n_beams; ++b) {
            const uint32_t want = c.samples[static_cast<size_t>(r * c.n_beams + b)];
            ASSERT_EQ(v.sample(r, b), want) << r << "," << b;
            sum += want;
          }
        }
        EXPECT_EQ(v.image_sum(), sum);
        EXPECT_EQ(v.bearing_raw(36), -6500 + 350 * 36);
        // Truncating the message by one byte must be reported, never read.
        Bytes cut(msg->begin(), msg->end() - 1);
        EXPECT_NE(ValidatePing(cut), "");
      }
}

TEST(PingBuilder, RejectsInconsistentContent) {
  FireConfig cfg;
  PingContent c;
  c.n_beams = 4;
  c.n_ranges = 2;
  c.bearings = {-1, 0, 1, 2};
  c.samples = std::vector<uint32_t>(8, 1);
  c.range_resolution = 0.01;
  EXPECT_NO_THROW(BuildPing(cfg, c));
  c.samples[3] = 256;  // does not fit 8 bits
  EXPECT_THROW(BuildPing(cfg, c), InvalidArgument);
  c.samples[3] = 1;
  c.bearings.pop_back();
  EXPECT_THROW(BuildPing(cfg, c), InvalidArgument);
}

}  // namespace
}  // namespace serdp::oculus
