#pragma once
// The one JSON writer of the project: tools and libraries write small JSON documents (summaries,
// info, metrics). Escaping and number formatting live here so every file agrees.
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace serdp {

// Escapes quote, backslash and every control character (\n \r \t \b \f, others as \u00XX),
// for inside the quotes.
std::string JsonEscape(std::string_view s);
// JsonEscape inside double quotes.
std::string JsonString(std::string_view s);
// A finite number in at most `precision` significant digits ("%.*g": 1.79769313e+308 for
// DBL_MAX, never 309 digits); NaN and infinities as null (JSON has no token for them).
std::string JsonNumber(double v, int precision = 9);

// Builds one JSON document in order. Separators: ", " between members and ": " after keys (the
// layout the tools always wrote); Nl() adds a line break before the next member, for files
// people read. Misuse (a value without a key inside an object, unbalanced End) is a
// programming error, checked with assertions.
class JsonWriter {
 public:
  explicit JsonWriter(int precision = 9) : precision_(precision) {}
  JsonWriter& BeginObject();
  JsonWriter& EndObject();
  JsonWriter& BeginArray();
  JsonWriter& EndArray();
  JsonWriter& Key(std::string_view key);
  JsonWriter& Value(double v);
  JsonWriter& Value(int v) { return Value(static_cast<int64_t>(v)); }
  JsonWriter& Value(int64_t v);
  JsonWriter& Value(uint64_t v);
  JsonWriter& Value(bool v);
  JsonWriter& Value(std::string_view v);
  JsonWriter& Value(const char* v) { return Value(std::string_view(v)); }
  JsonWriter& Null();
  // Key + value in one call.
  template <class T>
  JsonWriter& Member(std::string_view key, const T& v) {
    Key(key);
    return Value(v);
  }
  // The next member/element starts on a new line, indented by depth.
  JsonWriter& Nl();
  // The text so far (complete once every Begin has its End).
  const std::string& str() const { return out_; }

 private:
  void BeforeValue();
  std::string out_;
  std::vector<bool> first_;  // per open container: no member written yet
  bool after_key_ = false, newline_ = false;
  int precision_;
};

}  // namespace serdp
