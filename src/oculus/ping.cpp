#include "oculus/ping.h"

#include <numbers>
#include <sstream>

#include "core/error.h"
#include "oculus/byte_io.h"

namespace serdp::oculus {

namespace {

struct Layout {
  int version = 0;
  int bytes = 0;
  bool gains = false;
};

// The core of validation: fills layout or returns what is wrong.
std::string Check(std::span<const uint8_t> msg, Layout* out) {
  std::ostringstream os;
  if (msg.size() < kHeaderSize) {
    os << "ping: " << msg.size() << " bytes, shorter than the 16-byte header";
    return os.str();
  }
  const MessageHeader h = DecodeHeader(msg);
  if (h.oculus_id != kOculusId) {
    os << "ping: magic 0x" << std::hex << h.oculus_id << ", expected 0x4f53";
    return os.str();
  }
  if (h.msg_id != static_cast<uint16_t>(MessageId::kSimplePingResult)) {
    os << "ping: msgId 0x" << std::hex << h.msg_id << ", expected 0x23 (simple ping result)";
    return os.str();
  }
  if (h.PacketSize() != msg.size()) {
    os << "ping: header says 16 + payloadSize " << h.payload_size << " = " << h.PacketSize() << " bytes, buffer has "
       << msg.size();
    return os.str();
  }
  const int version = StructVersion(h);
  const size_t fixed = PingResultSize(version);
  if (msg.size() < fixed) {
    os << "ping v" << version << ": " << msg.size() << " bytes, shorter than the " << fixed << "-byte fixed struct";
    return os.str();
  }
  const PingResultInfo r = DecodePingResultInfo(msg.subspan(FireMessageSize(version)), version);
  if (r.data_size > 3) {
    os << "ping: dataSize code " << static_cast<int>(r.data_size) << ", expected 0..3";
    return os.str();
  }
  const int bytes = BytesPerSample(static_cast<DataSize>(r.data_size));
  if (r.n_beams == 0 || r.n_ranges == 0) {
    os << "ping: nBeams " << r.n_beams << ", nRanges " << r.n_ranges << " (both must be > 0)";
    return os.str();
  }
  const uint64_t bearings_end = fixed + 2ull * r.n_beams;
  if (bearings_end > msg.size()) {
    os << "ping: bearing table of " << r.n_beams << " beams ends at " << bearings_end << ", message has " << msg.size()
       << " bytes";
    return os.str();
  }
  if (r.image_offset < bearings_end) {
    os << "ping: imageOffset " << r.image_offset << " overlaps the fixed struct + bearings (end " << bearings_end
       << ")";
    return os.str();
  }
  const uint64_t image_end = static_cast<uint64_t>(r.image_offset) + r.image_size;
  if (image_end > msg.size()) {
    os << "ping: image [" << r.image_offset << ", " << image_end << ") exceeds the message size " << msg.size();
    return os.str();
  }
  if (r.message_size != 0 && r.message_size != msg.size()) {
    os << "ping: messageSize field " << r.message_size << " disagrees with the message size " << msg.size();
    return os.str();
  }
  const uint64_t plain = static_cast<uint64_t>(bytes) * r.n_beams * r.n_ranges;
  const uint64_t with_gains = plain + 4ull * r.n_ranges;
  bool gains = false;
  if (r.image_size == plain) {
    gains = false;
  } else if (r.image_size == with_gains) {
    gains = true;
  } else {
    os << "ping: imageSize " << r.image_size << " fits neither " << r.n_ranges << "x" << r.n_beams << "x" << bytes
       << " = " << plain << " nor " << with_gains << " (with 4-byte row gains)";
    return os.str();
  }
  if (out) *out = Layout{version, bytes, gains};
  return {};
}

}  // namespace

std::string ValidatePing(std::span<const uint8_t> msg) { return Check(msg, nullptr); }

PingView::PingView(SharedBytes buffer) {
  SERDP_CHECK_THROW(buffer != nullptr, FormatError, "ping: null buffer");
  Layout l;
  const std::string err = Check(*buffer, &l);
  SERDP_CHECK_THROW(err.empty(), FormatError, err);
  const std::span<const uint8_t> msg(*buffer);
  version_ = l.version;
  bytes_per_sample_ = l.bytes;
  has_gains_ = l.gains;
  fire_ = DecodeFireMessage(msg, version_);
  info_ = DecodePingResultInfo(msg.subspan(FireMessageSize(version_)), version_);
  stride_ = static_cast<size_t>(bytes_per_sample_) * info_.n_beams + (has_gains_ ? 4 : 0);
  bearings_ = msg.data() + PingResultSize(version_);
  image_ = msg.data() + info_.image_offset;
  buffer_ = std::move(buffer);
}

std::optional<PingView> PingView::TryParse(SharedBytes buffer, std::string* error) {
  if (!buffer) {
    if (error) *error = "ping: null buffer";
    return std::nullopt;
  }
  const std::string err = Check(*buffer, nullptr);
  if (!err.empty()) {
    if (error) *error = err;
    return std::nullopt;
  }
  return PingView(std::move(buffer));
}

int16_t PingView::bearing_raw(int b) const { return detail::GetLe<int16_t>(bearings_ + 2 * b); }

double PingView::bearing_rad(int b) const { return bearing_raw(b) * 0.01 * std::numbers::pi / 180.0; }

std::vector<int16_t> PingView::bearings_raw() const {
  std::vector<int16_t> out(static_cast<size_t>(n_beams()));
  for (int b = 0; b < n_beams(); ++b) out[static_cast<size_t>(b)] = bearing_raw(b);
  return out;
}

uint32_t PingView::sample(int r, int b) const {
  const uint8_t* p = image_ + static_cast<size_t>(r) * stride_ + (has_gains_ ? 4 : 0) +
                     static_cast<size_t>(b) * static_cast<size_t>(bytes_per_sample_);
  return detail::GetSample(p, bytes_per_sample_);
}

uint32_t PingView::at(int r, int b) const {
  SERDP_CHECK_ARG(valid(), "PingView::at on an empty view");
  SERDP_CHECK_ARG(r >= 0 && r < n_ranges() && b >= 0 && b < n_beams(), "PingView::at(", r, ", ", b, ") outside ",
                  n_ranges(), "x", n_beams());
  return sample(r, b);
}

std::span<const uint8_t> PingView::row(int r) const {
  SERDP_CHECK_ARG(valid() && r >= 0 && r < n_ranges(), "PingView::row(", r, ") outside ", n_ranges(), " rows");
  return {image_ + static_cast<size_t>(r) * stride_ + (has_gains_ ? 4 : 0),
          static_cast<size_t>(bytes_per_sample_) * static_cast<size_t>(n_beams())};
}

uint32_t PingView::gain(int r) const {
  if (!has_gains_ || r < 0 || r >= n_ranges()) return 0;
  return detail::GetLe<uint32_t>(image_ + static_cast<size_t>(r) * stride_);
}

uint32_t PingView::max_sample_value() const {
  return bytes_per_sample_ >= 4 ? 0xffffffffu : ((1u << (8 * bytes_per_sample_)) - 1u);
}

uint64_t PingView::image_sum() const {
  uint64_t sum = 0;
  const size_t nb = static_cast<size_t>(n_beams());
  for (int r = 0; r < n_ranges(); ++r) {
    const uint8_t* p = image_ + static_cast<size_t>(r) * stride_ + (has_gains_ ? 4 : 0);
    // Per-row 32-bit accumulators vectorize; a row cannot overflow them for 8/16-bit.
    if (bytes_per_sample_ == 1) {
      uint32_t row = 0;
      for (size_t b = 0; b < nb; ++b) row += p[b];
      sum += row;
    } else if (bytes_per_sample_ == 2) {
      uint32_t row = 0;
      for (size_t b = 0; b < nb; ++b)
        row += static_cast<uint32_t>(p[2 * b]) | (static_cast<uint32_t>(p[2 * b + 1]) << 8);
      sum += row;
    } else {
      for (size_t b = 0; b < nb; ++b) sum += detail::GetSample(p + b * bytes_per_sample_, bytes_per_sample_);
    }
  }
  return sum;
}

// ---- builder -----------------------------------------------------------------------------
Bytes BuildPing(const FireConfig& config, const PingContent& c) {
  config.Validate();
  SERDP_CHECK_ARG(c.n_beams > 0 && c.n_beams <= 65535 && c.n_ranges > 0 && c.n_ranges <= 65535, "BuildPing: n_beams ",
                  c.n_beams, " and n_ranges ", c.n_ranges, " must be in 1..65535");
  SERDP_CHECK_ARG(c.bearings.size() == static_cast<size_t>(c.n_beams), "BuildPing: ", c.bearings.size(),
                  " bearings for ", c.n_beams, " beams");
  const size_t n = static_cast<size_t>(c.n_beams) * static_cast<size_t>(c.n_ranges);
  SERDP_CHECK_ARG(c.samples.size() == n, "BuildPing: ", c.samples.size(), " samples for ", c.n_ranges, "x", c.n_beams);
  SERDP_CHECK_ARG(c.gains.empty() || c.gains.size() == static_cast<size_t>(c.n_ranges), "BuildPing: ", c.gains.size(),
                  " gains for ", c.n_ranges, " rows");
  SERDP_CHECK_ARG(c.range_resolution > 0, "BuildPing: range_resolution must be > 0");
  const int version = config.version;
  const int bytes = config.data_bits / 8;
  const uint32_t max_value = bytes >= 4 ? 0xffffffffu : ((1u << (8 * bytes)) - 1u);
  const bool gains = config.gain_per_row;
  const size_t fixed = PingResultSize(version);
  const size_t bearings_end = fixed + 2 * static_cast<size_t>(c.n_beams);
  size_t image_offset = c.image_offset ? c.image_offset : ((bearings_end + 7) / 8) * 8;
  SERDP_CHECK_ARG(image_offset >= bearings_end, "BuildPing: image_offset ", image_offset,
                  " overlaps the bearings (end ", bearings_end, ")");
  const size_t stride = static_cast<size_t>(bytes) * static_cast<size_t>(c.n_beams) + (gains ? 4 : 0);
  const size_t image_size = stride * static_cast<size_t>(c.n_ranges);
  const size_t total = image_offset + image_size;
  SERDP_CHECK_ARG(total <= kMaxMessageSize, "BuildPing: message of ", total, " bytes exceeds the limit ",
                  kMaxMessageSize);

  Bytes out(total, 0);
  FireMessage fire = config.ToMessage();
  fire.header.msg_id = static_cast<uint16_t>(MessageId::kSimplePingResult);
  fire.header.src_device_id = c.src_device_id;
  fire.header.msg_version = static_cast<uint16_t>(version);
  fire.header.payload_size = static_cast<uint32_t>(total - kHeaderSize);
  EncodeFireMessageInto(fire, version, out);

  PingResultInfo r;
  r.ping_id = c.ping_id;
  r.status = c.status;
  r.frequency = c.frequency;
  r.temperature = c.temperature;
  r.pressure = c.pressure;
  r.heading = c.heading;
  r.pitch = c.pitch;
  r.roll = c.roll;
  r.speed_of_sound_used = c.speed_of_sound_used;
  r.ping_start_time = c.ping_start_time;
  r.data_size = static_cast<uint8_t>(bytes == 1 ? DataSize::k8Bit : bytes == 2 ? DataSize::k16Bit : DataSize::k32Bit);
  r.range_resolution = c.range_resolution;
  r.n_ranges = static_cast<uint16_t>(c.n_ranges);
  r.n_beams = static_cast<uint16_t>(c.n_beams);
  r.image_offset = static_cast<uint32_t>(image_offset);
  r.image_size = static_cast<uint32_t>(image_size);
  r.message_size = static_cast<uint32_t>(total);
  const size_t fire_size = FireMessageSize(version);
  EncodePingResultInfo(r, version, std::span<uint8_t>(out).subspan(fire_size));

  uint8_t* p = out.data() + fixed;
  for (int b = 0; b < c.n_beams; ++b) detail::PutLe(p + 2 * b, c.bearings[static_cast<size_t>(b)]);
  for (size_t i = bearings_end; i < image_offset; ++i) out[i] = 0xff;

  uint8_t* img = out.data() + image_offset;
  for (int row = 0; row < c.n_ranges; ++row) {
    uint8_t* q = img + static_cast<size_t>(row) * stride;
    if (gains) {
      detail::PutLe<uint32_t>(q, c.gains.empty() ? 1u : c.gains[static_cast<size_t>(row)]);
      q += 4;
    }
    const uint32_t* s = c.samples.data() + static_cast<size_t>(row) * static_cast<size_t>(c.n_beams);
    if (bytes == 1) {
      for (int b = 0; b < c.n_beams; ++b) {
        SERDP_CHECK_ARG(s[b] <= max_value, "BuildPing: sample ", s[b], " at (", row, ", ", b, ") exceeds ", max_value);
        q[b] = static_cast<uint8_t>(s[b]);
      }
    } else {
      for (int b = 0; b < c.n_beams; ++b) {
        SERDP_CHECK_ARG(s[b] <= max_value, "BuildPing: sample ", s[b], " at (", row, ", ", b, ") exceeds ", max_value);
        detail::PutSample(q + static_cast<size_t>(b) * bytes, bytes, s[b]);
      }
    }
  }
  return out;
}

}  // namespace serdp::oculus
