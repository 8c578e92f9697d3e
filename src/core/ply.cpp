#include "core/ply.h"

#include <bit>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "core/error.h"
#include "core/error_kinds.h"

namespace serdp {

static_assert(std::endian::native == std::endian::little, "PLY binary I/O assumes a little-endian host");

std::string PlyHeader::Text() const {
  std::ostringstream o;
  o << "ply\nformat " << (binary ? "binary_little_endian" : "ascii") << " 1.0\n";
  for (const auto& c : comments) o << "comment " << c << "\n";
  for (const auto& e : elements) {
    o << "element " << e.name << " " << e.count << "\n";
    for (const auto& p : e.properties) {
      if (p.list_count_type.empty())
        o << "property " << p.type << " " << p.name << "\n";
      else
        o << "property list " << p.list_count_type << " " << p.type << " " << p.name << "\n";
    }
  }
  o << "end_header\n";
  return o.str();
}

size_t PlyTypeSize(const std::string& t) {
  if (t == "char" || t == "uchar" || t == "int8" || t == "uint8") return 1;
  if (t == "short" || t == "ushort" || t == "int16" || t == "uint16") return 2;
  if (t == "int" || t == "uint" || t == "float" || t == "int32" || t == "uint32" || t == "float32") return 4;
  if (t == "double" || t == "float64") return 8;
  return 0;
}

struct PlyWriter::Impl {
  std::filesystem::path path;
  FILE* f = nullptr;
};

PlyWriter::PlyWriter(const std::filesystem::path& path, const PlyHeader& header) : impl_(std::make_unique<Impl>()) {
  SERDP_CHECK_ARG(header.binary, "PlyWriter writes binary_little_endian PLY only");
  impl_->path = path;
  impl_->f = std::fopen(path.string().c_str(), "wb");
  if (!impl_->f) throw CantCreateError("cannot create PLY file " + path.string());
  const std::string text = header.Text();
  Write(text.data(), text.size());
}

PlyWriter::~PlyWriter() {
  if (impl_ && impl_->f) std::fclose(impl_->f);
}

void PlyWriter::Write(const void* data, size_t bytes) {
  SERDP_CHECK_ARG(impl_->f, "PlyWriter: write after Close");
  if (bytes && std::fwrite(data, 1, bytes, impl_->f) != bytes) throw WriteError("write failed: " + impl_->path.string());
}

void PlyWriter::Close() {
  if (!impl_->f) return;
  const bool ok = std::ferror(impl_->f) == 0;
  const bool closed = std::fclose(impl_->f) == 0;
  impl_->f = nullptr;
  if (!ok || !closed) throw WriteError("write failed: " + impl_->path.string());
}

int PlyVertices::Column(const std::string& name) const {
  for (size_t i = 0; i < names.size(); ++i)
    if (names[i] == name) return static_cast<int>(i);
  return -1;
}

namespace {

double ReadScalar(const char* p, const std::string& t) {
  auto get = [p](auto v) {
    std::memcpy(&v, p, sizeof v);
    return static_cast<double>(v);
  };
  if (t == "char" || t == "int8") return get(int8_t{});
  if (t == "uchar" || t == "uint8") return get(uint8_t{});
  if (t == "short" || t == "int16") return get(int16_t{});
  if (t == "ushort" || t == "uint16") return get(uint16_t{});
  if (t == "int" || t == "int32") return get(int32_t{});
  if (t == "uint" || t == "uint32") return get(uint32_t{});
  if (t == "float" || t == "float32") return get(float{});
  return get(double{});
}

}  // namespace

PlyVertices ReadPlyVertexTable(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError("cannot open PLY file " + path.string());
  const std::string where = path.string() + ": ";
  PlyVertices out;
  std::string line;
  if (!std::getline(in, line) || line.rfind("ply", 0) != 0) throw FormatError(where + "not a PLY file");
  bool format_seen = false, ended = false;
  while (std::getline(in, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line == "end_header") {
      ended = true;
      break;
    }
    std::istringstream is(line);
    std::string a, b, c, d;
    is >> a >> b >> c >> d;
    if (a == "format") {
      format_seen = true;
      if (b == "ascii")
        out.header.binary = false;
      else if (b == "binary_little_endian")
        out.header.binary = true;
      else
        throw FormatError(where + "unsupported PLY format " + b);
    } else if (a == "comment") {
      out.header.comments.push_back(line.size() > 8 ? line.substr(8) : "");
    } else if (a == "element") {
      PlyElement e;
      e.name = b;
      try {
        e.count = std::stoul(c);
      } catch (const std::exception&) {
        throw FormatError(where + "bad element line '" + line + "'");
      }
      out.header.elements.push_back(e);
    } else if (a == "property") {
      if (out.header.elements.empty()) throw FormatError(where + "property before any element");
      PlyProperty p;
      if (b == "list") {
        p.list_count_type = c, p.type = d;
        is >> p.name;
      } else {
        p.type = b, p.name = c;
      }
      if (PlyTypeSize(p.type) == 0 || (!p.list_count_type.empty() && PlyTypeSize(p.list_count_type) == 0))
        throw FormatError(where + "unknown property type in '" + line + "'");
      out.header.elements.back().properties.push_back(p);
    }
  }
  if (!ended || !format_seen) throw FormatError(where + "PLY header without format or end_header");
  size_t vi = 0;
  while (vi < out.header.elements.size() && out.header.elements[vi].name != "vertex") ++vi;
  if (vi == out.header.elements.size()) throw FormatError(where + "no vertex element");
  const PlyElement& ve = out.header.elements[vi];
  size_t record = 0;
  for (const auto& p : ve.properties) {
    if (!p.list_count_type.empty()) throw FormatError(where + "list property in the vertex element");
    out.names.push_back(p.name);
    record += PlyTypeSize(p.type);
  }
  // Skip what comes before the vertices.
  for (size_t e = 0; e < vi; ++e) {
    const PlyElement& el = out.header.elements[e];
    for (size_t i = 0; i < el.count; ++i) {
      if (out.header.binary) {
        size_t bytes = 0;
        for (const auto& p : el.properties) {
          if (!p.list_count_type.empty()) throw FormatError(where + "list property before the vertices");
          bytes += PlyTypeSize(p.type);
        }
        in.ignore(static_cast<std::streamsize>(bytes));
      } else {
        std::getline(in, line);
      }
      if (!in) throw FormatError(where + "truncated before the vertices");
    }
  }
  const size_t np = ve.properties.size();
  out.values.resize(ve.count * np);
  if (out.header.binary) {
    std::vector<char> buf(record);
    for (size_t i = 0; i < ve.count; ++i) {
      if (!in.read(buf.data(), static_cast<std::streamsize>(record)))
        throw FormatError(where + "truncated, expected " + std::to_string(ve.count) + " vertices, got " +
                          std::to_string(i));
      size_t off = 0;
      for (size_t k = 0; k < np; ++k) {
        out.values[i * np + k] = ReadScalar(buf.data() + off, ve.properties[k].type);
        off += PlyTypeSize(ve.properties[k].type);
      }
    }
  } else {
    for (size_t i = 0; i < ve.count; ++i) {
      if (!std::getline(in, line))
        throw FormatError(where + "truncated, expected " + std::to_string(ve.count) + " vertices, got " +
                          std::to_string(i));
      std::istringstream is(line);
      for (size_t k = 0; k < np; ++k)
        if (!(is >> out.values[i * np + k])) throw FormatError(where + "bad vertex line " + std::to_string(i));
    }
  }
  return out;
}

}  // namespace serdp
