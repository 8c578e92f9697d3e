#include "core/yaml.h"

#include <cassert>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>

#include "core/error.h"
#include "core/error_kinds.h"
#include "core/json.h"

namespace serdp {

namespace {
std::string Number(double v) {
  if (std::isnan(v)) return ".nan";
  if (std::isinf(v)) return v > 0 ? ".inf" : "-.inf";
  return JsonNumber(v, 9);
}
}  // namespace

YamlWriter& YamlWriter::Line(std::string_view key, const std::string& value) {
  out_ += std::string(2 * depth_, ' ');
  out_ += key;
  out_ += ":";
  if (!value.empty()) out_ += " " + value;
  out_ += "\n";
  return *this;
}

YamlWriter& YamlWriter::Field(std::string_view key, double v) { return Line(key, Number(v)); }
YamlWriter& YamlWriter::Field(std::string_view key, float v) {
  if (!std::isfinite(v)) return Field(key, static_cast<double>(v));
  char b[32];
  for (int p = 6; p <= 9; ++p) {  // 0.4f as 0.4, not 0.400000006
    std::snprintf(b, sizeof b, "%.*g", p, static_cast<double>(v));
    if (std::strtof(b, nullptr) == v) break;
  }
  return Line(key, b);
}

YamlWriter& YamlWriter::Field(std::string_view key, int64_t v) { return Line(key, std::to_string(v)); }
YamlWriter& YamlWriter::Field(std::string_view key, uint64_t v) { return Line(key, std::to_string(v)); }
YamlWriter& YamlWriter::Field(std::string_view key, bool v) { return Line(key, v ? "true" : "false"); }
// JSON strings are valid YAML double-quoted scalars.
YamlWriter& YamlWriter::Field(std::string_view key, std::string_view v) { return Line(key, JsonString(v)); }

YamlWriter& YamlWriter::Field(std::string_view key, const std::vector<double>& v) {
  std::string s = "[";
  for (size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + Number(v[i]);
  return Line(key, s + "]");
}

YamlWriter& YamlWriter::Field(std::string_view key, const std::vector<int>& v) {
  std::string s = "[";
  for (size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + std::to_string(v[i]);
  return Line(key, s + "]");
}

YamlWriter& YamlWriter::Null(std::string_view key) { return Line(key, "null"); }

YamlWriter& YamlWriter::Comment(std::string_view text) {
  out_ += std::string(2 * depth_, ' ') + "# " + std::string(text) + "\n";
  return *this;
}

YamlWriter& YamlWriter::Begin(std::string_view key) {
  Line(key, "");
  ++depth_;
  return *this;
}

YamlWriter& YamlWriter::End() {
  assert(depth_ > 0);
  --depth_;
  return *this;
}

void YamlWriter::Save(const std::filesystem::path& path) const {
  std::ofstream f(path, std::ios::binary);
  if (!f) throw CantCreateError("cannot create " + path.string());
  f << out_;
  f.close();
  if (!f) throw WriteError("write failed: " + path.string());
}

std::filesystem::path OptionsPathBeside(const std::filesystem::path& output) {
  std::filesystem::path p = output;
  p.replace_extension(".options.yaml");
  return p;
}

}  // namespace serdp
