#pragma once
// The EuRoC MAV folder layout (also what serdp_sim writes, docs/sim.md), parsed in one place:
// camK/data.csv image lists, the mav0 folder itself, and the simulator's sonar ping index
// (sonar/pings.csv beside mav0). Every reader of that layout goes through these.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace serdp::euroc {

// One row of camK/data.csv: "timestamp_ns,filename" ('#' lines are comments).
struct ImageRow {
  int64_t t_ns = 0;
  std::string file;  // relative to camK/data
};

// Throws IoError when the file cannot be opened, FormatError (file:line) on a row without a
// comma or with a timestamp that is not an integer. Spaces around the file name and a
// trailing '\r' are dropped; columns after the second are ignored.
std::vector<ImageRow> ReadImageCsv(const std::filesystem::path& csv);

// DIR when it holds cam0/, else DIR/mav0 when that holds cam0/, else DIR unchanged (the
// caller reports what is missing).
std::filesystem::path Mav0Folder(const std::filesystem::path& dir);

// One row of sonar/pings.csv: "ping_id,timestamp_ns,offset,size" into sonar/pings.raw.
struct PingRow {
  int64_t id = 0;
  int64_t t_ns = 0;
  uint64_t offset = 0, size = 0;
};

// Throws IoError (cannot open), FormatError (file:line) unless a row has four integers and
// size > 0. Rows in file order.
std::vector<PingRow> ReadPingIndex(const std::filesystem::path& csv);

}  // namespace serdp::euroc
