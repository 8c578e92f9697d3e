#include "core/euroc.h"

#include <fstream>
#include <sstream>

#include "core/error.h"

namespace serdp::euroc {
namespace fs = std::filesystem;
namespace {

std::string Trim(std::string s) {
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.pop_back();
  size_t i = 0;
  while (i < s.size() && (s[i] == ' ' || s[i] == '\t')) ++i;
  return s.substr(i);
}

// Whole-field integer; false when the field has anything else.
bool ParseInt(const std::string& field, int64_t* v) {
  const std::string s = Trim(field);
  if (s.empty()) return false;
  try {
    size_t used = 0;
    *v = std::stoll(s, &used);
    return used == s.size();
  } catch (const std::logic_error&) {
    return false;
  }
}

// Calls fn(line_no, line) for each non-empty, non-comment line.
template <typename Fn>
void ForEachRow(const fs::path& csv, Fn&& fn) {
  std::ifstream in(csv);
  SERDP_CHECK_THROW(in.good(), IoError, "cannot open ", csv.string());
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    fn(line_no, line);
  }
}

}  // namespace

std::vector<ImageRow> ReadImageCsv(const fs::path& csv) {
  std::vector<ImageRow> rows;
  ForEachRow(csv, [&](int line_no, const std::string& line) {
    const auto comma = line.find(',');
    SERDP_CHECK_THROW(comma != std::string::npos, FormatError, csv.string(), ":", line_no,
                      ": expected 'timestamp_ns,filename', got '", line, "'");
    ImageRow r;
    SERDP_CHECK_THROW(ParseInt(line.substr(0, comma), &r.t_ns), FormatError, csv.string(), ":", line_no,
                      ": bad timestamp '", line.substr(0, comma), "'");
    const auto end = line.find(',', comma + 1);
    r.file = Trim(line.substr(comma + 1, end == std::string::npos ? std::string::npos : end - comma - 1));
    SERDP_CHECK_THROW(!r.file.empty(), FormatError, csv.string(), ":", line_no, ": no file name");
    rows.push_back(std::move(r));
  });
  return rows;
}

fs::path Mav0Folder(const fs::path& dir) {
  if (fs::is_directory(dir / "cam0")) return dir;
  if (fs::is_directory(dir / "mav0" / "cam0")) return dir / "mav0";
  return dir;
}

std::vector<PingRow> ReadPingIndex(const fs::path& csv) {
  std::vector<PingRow> rows;
  ForEachRow(csv, [&](int line_no, const std::string& line) {
    std::vector<std::string> cols;
    std::stringstream ss(line);
    std::string c;
    while (std::getline(ss, c, ',')) cols.push_back(c);
    PingRow r;
    int64_t offset = -1, size = -1;
    const bool ok = cols.size() >= 4 && ParseInt(cols[0], &r.id) && ParseInt(cols[1], &r.t_ns) &&
                    ParseInt(cols[2], &offset) && ParseInt(cols[3], &size) && offset >= 0 && size > 0;
    SERDP_CHECK_THROW(ok, FormatError, csv.string(), ":", line_no, ": expected ping_id,t_ns,offset,size");
    r.offset = static_cast<uint64_t>(offset);
    r.size = static_cast<uint64_t>(size);
    rows.push_back(r);
  });
  return rows;
}

}  // namespace serdp::euroc
