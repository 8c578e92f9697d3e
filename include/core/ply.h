#pragma once
// The one PLY reader/writer (docs/formats.md): binary little-endian files written record by
// record, and vertex properties read back from binary little-endian or ASCII files.
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

namespace serdp {

// A property of an element: a scalar (type "float", "uchar", "int", ...) or, with a non-empty
// list_count_type, a list ("property list uchar int vertex_indices").
struct PlyProperty {
  std::string name;
  std::string type;
  std::string list_count_type;
};

struct PlyElement {
  std::string name;
  size_t count = 0;
  std::vector<PlyProperty> properties;
};

struct PlyHeader {
  bool binary = true;  // binary_little_endian 1.0, else ascii 1.0
  std::vector<std::string> comments;
  std::vector<PlyElement> elements;

  // The header text, "ply" to "end_header\n" inclusive.
  std::string Text() const;
};

// Bytes of one scalar of a PLY type name (char..double, int8..float64); 0 when unknown.
size_t PlyTypeSize(const std::string& type);

// Writes a binary little-endian PLY: the header at construction, then the records in the
// order of the header's elements. IoError when the file cannot be created or written;
// Close() checks the last writes (the destructor closes without reporting).
class PlyWriter {
 public:
  PlyWriter(const std::filesystem::path& path, const PlyHeader& header);
  ~PlyWriter();
  PlyWriter(const PlyWriter&) = delete;
  PlyWriter& operator=(const PlyWriter&) = delete;

  void Write(const void* data, size_t bytes);
  template <class T>
  void Put(const T& v) {
    Write(&v, sizeof(T));
  }
  void Close();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// The scalar properties of the "vertex" element, as doubles, one row of `names.size()` values
// per vertex. Binary little-endian or ASCII; elements before the vertices are skipped (binary:
// scalar properties only). IoError when the file cannot be opened, FormatError when it is not a
// PLY, has no vertex element, a list in the vertex element or is truncated.
struct PlyVertices {
  PlyHeader header;
  std::vector<std::string> names;
  std::vector<double> values;  // size() * names.size()

  size_t size() const { return names.empty() ? 0 : values.size() / names.size(); }
  // Column of property `name`, or -1.
  int Column(const std::string& name) const;
  double At(size_t vertex, int column) const { return values[vertex * names.size() + static_cast<size_t>(column)]; }
};
PlyVertices ReadPlyVertexTable(const std::filesystem::path& path);

}  // namespace serdp
