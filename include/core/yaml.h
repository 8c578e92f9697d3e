#pragma once
// Options written with the outputs: every option struct has Describe(YamlWriter&) next to its
// Validate(), and each tool saves the options it ran with (options.yaml in its output folder, or
// <output>.options.yaml beside a single output file; docs/formats.md). Plain YAML 1.2 block
// mappings, one `key: value` per line, nested structs indented by two spaces.
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace serdp {

class YamlWriter {
 public:
  YamlWriter& Field(std::string_view key, double v);  // %.9g; non-finite as .nan / .inf / -.inf
  YamlWriter& Field(std::string_view key, float v);   // the shortest text that reads back as v
  YamlWriter& Field(std::string_view key, int64_t v);
  YamlWriter& Field(std::string_view key, int v) { return Field(key, static_cast<int64_t>(v)); }
  YamlWriter& Field(std::string_view key, unsigned v) { return Field(key, static_cast<int64_t>(v)); }
  YamlWriter& Field(std::string_view key, uint64_t v);
  YamlWriter& Field(std::string_view key, bool v);
  YamlWriter& Field(std::string_view key, std::string_view v);  // double-quoted, JSON escapes
  YamlWriter& Field(std::string_view key, const char* v) { return Field(key, std::string_view(v)); }
  YamlWriter& Field(std::string_view key, const std::string& v) { return Field(key, std::string_view(v)); }
  YamlWriter& Field(std::string_view key, const std::filesystem::path& v) { return Field(key, v.string()); }
  YamlWriter& Field(std::string_view key, const std::vector<double>& v);  // flow sequence [a, b]
  YamlWriter& Field(std::string_view key, const std::vector<int>& v);
  YamlWriter& Null(std::string_view key);
  template <class T>
  YamlWriter& Field(std::string_view key, const std::optional<T>& v) {
    return v ? Field(key, *v) : Null(key);
  }
  YamlWriter& Comment(std::string_view text);
  // A nested mapping: Begin(key) ... End().
  YamlWriter& Begin(std::string_view key);
  YamlWriter& End();
  // Begin(key), options.Describe(*this), End().
  template <class T>
  YamlWriter& Section(std::string_view key, const T& options) {
    Begin(key);
    options.Describe(*this);
    return End();
  }
  const std::string& str() const { return out_; }
  // Writes the document; IoError when the file cannot be written.
  void Save(const std::filesystem::path& path) const;

 private:
  YamlWriter& Line(std::string_view key, const std::string& value);
  std::string out_;
  int depth_ = 0;
};

// Where a tool with one output file saves its options: OUT.options.yaml beside OUT (its
// extension replaced), e.g. calib.yaml -> calib.options.yaml, disp.pfm -> disp.options.yaml.
std::filesystem::path OptionsPathBeside(const std::filesystem::path& output);

}  // namespace serdp
