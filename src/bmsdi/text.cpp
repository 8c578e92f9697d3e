#include "bmsdi/text.h"

#include <charconv>
#include <cmath>
#include <sstream>
#include <vector>

#include "bmsdi/video_mode.h"

namespace serdp::bmsdi {
namespace {

std::string_view Trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}

std::vector<std::string_view> Split(std::string_view s) {
  std::vector<std::string_view> out;
  std::size_t start = 0;
  while (true) {
    const auto comma = s.find(',', start);
    out.push_back(Trim(s.substr(start, comma - start)));
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
  return out;
}

bool ParseInt(std::string_view s, std::int64_t* out) {
  bool neg = false;
  if (!s.empty() && (s.front() == '-' || s.front() == '+')) {
    neg = s.front() == '-';
    s.remove_prefix(1);
  }
  int base = 10;
  if (s.size() > 2 && s[0] == '0' && (s[1] == 'x' || s[1] == 'X')) {
    base = 16;
    s.remove_prefix(2);
  }
  if (s.empty()) return false;
  std::uint64_t u = 0;
  auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), u, base);
  if (ec != std::errc() || ptr != s.data() + s.size()) return false;
  if (base == 16 && !neg) {
    *out = static_cast<std::int64_t>(u);  // hex: raw bit pattern (BCD values, bit fields)
    return true;
  }
  if (u > static_cast<std::uint64_t>(INT64_MAX) + (neg ? 1 : 0)) return false;
  *out = neg ? static_cast<std::int64_t>(0 - u) : static_cast<std::int64_t>(u);
  return true;
}

bool ParseReal(std::string_view s, double* out) {
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  if (s.empty()) return false;
  auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), *out);
  return ec == std::errc() && ptr == s.data() + s.size() && std::isfinite(*out);
}

bool ParseBool(std::string_view s, bool* out) {
  if (s == "1" || s == "on" || s == "true" || s == "yes") return *out = true, true;
  if (s == "0" || s == "off" || s == "false" || s == "no") return *out = false, true;
  return false;
}

std::string Exact(double v) {
  char buf[64];
  auto [ptr, ec] = std::to_chars(buf, buf + sizeof buf, v);
  return ec == std::errc() ? std::string(buf, ptr) : std::to_string(v);
}

std::string Num(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

}  // namespace

std::uint8_t ParseCamera(std::string_view text) {
  if (text == "all" || text == "ALL" || text == "broadcast") return kBroadcast;
  std::int64_t v = 0;
  if (!ParseInt(text, &v) || v < 0 || v > 255)
    throw SyntaxError("camera must be 0..255 or 'all', got '" + std::string(text) + "'");
  return static_cast<std::uint8_t>(v);
}

Message ParseCommand(std::string_view word, std::uint8_t destination, const EncodeOptions& options) {
  const auto eq = word.find('=');
  std::string_view name = word.substr(0, eq);
  Operation op = Operation::kAssign;
  bool negate = false;
  if (eq != std::string_view::npos && eq > 0 && (word[eq - 1] == '+' || word[eq - 1] == '-')) {
    op = Operation::kOffset;
    negate = word[eq - 1] == '-';
    name = word.substr(0, eq - 1);
  }
  const ParameterInfo* p = FindParameter(name);
  if (!p) throw SyntaxError("unknown parameter '" + std::string(name) + "' (bm_camctl --list shows all)");
  const std::string id = std::to_string(p->category) + "." + std::to_string(p->parameter) + " " + p->name;
  if (eq == std::string_view::npos) {
    if (p->kind != ValueKind::kVoid)
      throw SyntaxError(id + " needs a value: " + std::string(name) + "=<" + KindName(p->kind) + ">");
    return Trigger(destination, *p);
  }
  const std::string_view rhs = word.substr(eq + 1);
  if (p->kind == ValueKind::kVoid) throw SyntaxError(id + " is a trigger and takes no value");
  if (p->kind == ValueKind::kString) {
    if (op != Operation::kAssign) throw SyntaxError(id + " is a string: only '=' is allowed");
    return AssignText(destination, *p, rhs);
  }
  if (p->category == 1 && p->parameter == 0 && op == Operation::kAssign && FindVideoMode(rhs))
    return VideoMode(destination, rhs);

  const auto items = Split(rhs);
  if (p->kind == ValueKind::kBool) {
    std::vector<double> v;
    for (auto s : items) {
      bool b = false;
      if (!ParseBool(s, &b)) throw SyntaxError(id + ": '" + std::string(s) + "' is not a bool (on/off/true/false/1/0)");
      v.push_back(b ? 1.0 : 0.0);
    }
    return op == Operation::kAssign ? Assign(destination, *p, v, options) : Offset(destination, *p, v);
  }
  if (p->kind == ValueKind::kFixed16 || op == Operation::kOffset) {
    std::vector<double> v;
    for (auto s : items) {
      double d = 0;
      if (!ParseReal(s, &d)) throw SyntaxError(id + ": '" + std::string(s) + "' is not a number");
      v.push_back(negate ? -d : d);
    }
    return op == Operation::kAssign ? Assign(destination, *p, v, options) : Offset(destination, *p, v);
  }
  std::vector<std::int64_t> v;
  for (auto s : items) {
    std::int64_t i = 0;
    if (!ParseInt(s, &i)) throw SyntaxError(id + ": '" + std::string(s) + "' is not an integer");
    v.push_back(i);
  }
  return AssignInts(destination, *p, v, options);
}

std::string FormatValues(const Message& m) {
  const ParameterInfo* p = Describe(m);
  const bool matches = p && WireType(p->kind) == m.type;
  std::string out;
  if (m.type == DataType::kString) return "\"" + m.text + "\"";
  for (std::size_t i = 0; i < m.ints.size(); ++i) {
    if (i) out += ',';
    const std::int64_t v = m.ints[i];
    if (m.type == DataType::kFixed16) {
      out += Exact(FromFixed16(static_cast<std::int16_t>(v)));
    } else if (m.type == DataType::kVoidOrBool) {
      out += v ? "true" : "false";
    } else if (matches && p->bit_field) {
      std::ostringstream os;
      os << "0x" << std::hex << std::uppercase << (static_cast<std::uint64_t>(v) & 0xFFFF);
      out += os.str();
    } else {
      out += std::to_string(v);
    }
  }
  return out;
}

std::string FormatMessage(const Message& m) {
  const ParameterInfo* p = Describe(m);
  std::string out = m.destination == kBroadcast ? "all" : std::to_string(m.destination);
  out += ' ' + std::to_string(m.category) + '.' + std::to_string(m.parameter) + ' ';
  out += p ? p->name : "unknown";
  out += ' ';
  out += OperationName(m.operation);
  const std::string values = FormatValues(m);
  if (!values.empty() || m.type == DataType::kString) out += ' ' + values;
  if (p && m.category == 1 && m.parameter == 0 && m.ints.size() == 5 && m.operation == 0) {
    const VideoModeInfo* mode =
        FindVideoMode(static_cast<std::uint8_t>(m.ints[0]), static_cast<std::uint8_t>(m.ints[1]),
                      static_cast<std::uint8_t>(m.ints[2]), static_cast<std::uint8_t>(m.ints[3]));
    if (mode) out += std::string(" (") + mode->fourcc + ")";
  }
  return out;
}

std::string FormatParameter(const ParameterInfo& p) {
  std::string out =
      std::to_string(p.category) + '.' + std::to_string(p.parameter) + ' ' + p.name + ' ' + KindName(p.kind);
  if (p.kind == ValueKind::kString) {
    out += " <=" + std::to_string(p.count) + " bytes";
  } else if (p.kind == ValueKind::kVoid) {
    out += " trigger";
  } else if (p.kind == ValueKind::kBool) {
    out += " on/off";
  } else {
    if (p.count > 1) out += 'x' + std::to_string(p.count);
    if (p.elements) {
      for (std::size_t i = 0; i < p.count; ++i)
        out += std::string(i ? ", " : " ") + p.elements[i].name + " [" + Num(p.elements[i].min) + ", " +
               Num(p.elements[i].max) + "]";
    } else {
      out += " [" + Num(p.min) + ", " + Num(p.max) + "]";
    }
    if (p.bit_field) out += " bits";
  }
  out += std::string(" -- ") + p.title + ": " + p.meaning;
  return out;
}

}  // namespace serdp::bmsdi
