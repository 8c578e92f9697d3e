// The one JSON writer, PLY reader/writer and image-writer pool of core.
#include <gtest/gtest.h>

#include <opencv2/core.hpp>

#include <cfloat>
#include <cmath>
#include <fstream>
#include <sstream>

#include "core/error.h"
#include "core/image_writer.h"
#include "core/json.h"
#include "core/ply.h"
#include "core/yaml.h"
#include "test_util.h"

namespace serdp {
namespace {

TEST(Json, EscapesQuotesBackslashesAndEveryControlCharacter) {
  EXPECT_EQ(JsonEscape("a\"b\\c"), "a\\\"b\\\\c");
  EXPECT_EQ(JsonEscape("l1\nl2\r\t"), "l1\\nl2\\r\\t");
  EXPECT_EQ(JsonEscape(std::string("\x01\x1f\b\f", 4)), "\\u0001\\u001f\\b\\f");
  EXPECT_EQ(JsonEscape(std::string("nul\0x", 5)), "nul\\u0000x");
  EXPECT_EQ(JsonString("dir/\x7f"), "\"dir/\\u007f\"");
  EXPECT_EQ(JsonEscape("\xc3\xa9"), "\xc3\xa9");  // UTF-8 passes through
}

TEST(Json, NumbersAreShortAndNonFiniteIsNull) {
  EXPECT_EQ(JsonNumber(0.1), "0.1");
  EXPECT_EQ(JsonNumber(1.0 / 3.0), "0.333333333");
  EXPECT_EQ(JsonNumber(1.0 / 3.0, 6), "0.333333");
  EXPECT_EQ(JsonNumber(42), "42");
  EXPECT_EQ(JsonNumber(DBL_MAX), "1.79769313e+308");
  EXPECT_EQ(JsonNumber(-DBL_MAX), "-1.79769313e+308");
  EXPECT_EQ(JsonNumber(NAN), "null");
  EXPECT_EQ(JsonNumber(INFINITY), "null");
  EXPECT_EQ(JsonNumber(-INFINITY), "null");
}

TEST(Json, WriterBuildsNestedDocuments) {
  JsonWriter w;
  w.BeginObject().Member("name", "a\"b").Member("n", 3).Member("x", 0.5).Member("ok", true);
  w.Key("list").BeginArray().Value(1.5).Null().Value("s").EndArray();
  w.Key("inf").Value(INFINITY);
  w.Key("o").BeginObject().Member("k", int64_t{-7}).EndObject();
  w.EndObject();
  EXPECT_EQ(w.str(), R"({"name": "a\"b", "n": 3, "x": 0.5, "ok": true, "list": [1.5, null, "s"], "inf": null, )"
                     R"("o": {"k": -7}})");
  JsonWriter lines;
  lines.BeginObject().Nl().Member("a", 1).Nl().Member("b", 2).Nl().EndObject();
  EXPECT_EQ(lines.str(), "{\n  \"a\": 1,\n  \"b\": 2\n}");
}

TEST(Yaml, OptionsDocument) {
  YamlWriter y;
  y.Field("a", 1).Field("f", 0.4f).Field("d", 1.0 / 3).Field("s", "x\"y").Field("b", false);
  y.Begin("nested").Field("v", std::vector<double>{1.5, NAN}).Field("o", std::optional<double>{}).End();
  y.Field("inf", -INFINITY);
  EXPECT_EQ(
      y.str(),
      "a: 1\nf: 0.4\nd: 0.333333333\ns: \"x\\\"y\"\nb: false\nnested:\n  v: [1.5, .nan]\n  o: null\ninf: -.inf\n");
  EXPECT_EQ(OptionsPathBeside("out/disp.pfm"), std::filesystem::path("out/disp.options.yaml"));
}

TEST(Ply, BinaryRoundTripWithSkippedElementsAndExactHeader) {
  const auto path = test::TempDir() / "p.ply";
  PlyHeader h;
  h.comments = {"test cloud"};
  h.elements = {{"vertex", 2, {{"x", "float", ""}, {"y", "float", ""}, {"z", "float", ""}, {"c", "uchar", ""}}},
                {"face", 1, {{"vertex_indices", "int", "uchar"}}}};
  {
    PlyWriter w(path, h);
    for (float v : {1.f, 2.f, 3.f}) w.Put(v);
    w.Put(uint8_t{200});
    for (float v : {-1.f, 0.5f, 9.f}) w.Put(v);
    w.Put(uint8_t{7});
    w.Put(uint8_t{3});
    for (int32_t i : {0, 1, 0}) w.Put(i);
    w.Close();
  }
  std::ifstream f(path, std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  const std::string text =
      "ply\nformat binary_little_endian 1.0\ncomment test cloud\nelement vertex 2\nproperty float x\n"
      "property float y\nproperty float z\nproperty uchar c\nelement face 1\n"
      "property list uchar int vertex_indices\nend_header\n";
  ASSERT_EQ(ss.str().substr(0, text.size()), text);
  EXPECT_EQ(ss.str().size(), text.size() + 2 * 13 + 13);
  const PlyVertices v = ReadPlyVertexTable(path);
  ASSERT_EQ(v.size(), 2u);
  ASSERT_EQ(v.names, (std::vector<std::string>{"x", "y", "z", "c"}));
  EXPECT_EQ(v.At(1, v.Column("x")), -1.0);
  EXPECT_EQ(v.At(1, v.Column("y")), 0.5);
  EXPECT_EQ(v.At(0, v.Column("c")), 200.0);
  EXPECT_EQ(v.Column("nope"), -1);
  EXPECT_EQ(v.header.comments, std::vector<std::string>{"test cloud"});
}

TEST(Ply, ReadsAsciiAndRejectsBadFiles) {
  const auto dir = test::TempDir();
  {
    std::ofstream o(dir / "a.ply");
    o << "ply\nformat ascii 1.0\nelement camera 1\nproperty float f\nelement vertex 2\nproperty double x\n"
         "property double y\nproperty double z\nend_header\n7\n1 2 3\n4.5 5 6\n";
  }
  const PlyVertices v = ReadPlyVertexTable(dir / "a.ply");
  ASSERT_EQ(v.size(), 2u);
  EXPECT_EQ(v.At(1, 0), 4.5);
  EXPECT_EQ(v.At(0, 2), 3.0);
  {
    std::ofstream o(dir / "short.ply", std::ios::binary);
    o << "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nend_header\n";
    const float x = 1;
    o.write(reinterpret_cast<const char*>(&x), 4);
  }
  EXPECT_THROW(ReadPlyVertexTable(dir / "short.ply"), FormatError);
  {
    std::ofstream o(dir / "no.ply");
    o << "not a ply\n";
  }
  EXPECT_THROW(ReadPlyVertexTable(dir / "no.ply"), FormatError);
  EXPECT_THROW(ReadPlyVertexTable(dir / "missing.ply"), IoError);
  EXPECT_THROW(PlyWriter(dir / "no_such_dir" / "x.ply", PlyHeader{}), IoError);
}

TEST(ImageWriterPool, WritesImagesAndReportsAFailedWriteAsIoError) {
  const auto dir = test::TempDir();
  {
    ImageWriterPool pool(2, {});
    for (int i = 0; i < 4; ++i) pool.Write(dir / ("i" + std::to_string(i) + ".png"), cv::Mat(8, 8, CV_8UC1, i * 10));
    pool.Finish();
  }
  for (int i = 0; i < 4; ++i) EXPECT_TRUE(std::filesystem::exists(dir / ("i" + std::to_string(i) + ".png")));
  // A folder that does not exist: imwrite fails (or throws); the caller must hear of it.
  ImageWriterPool pool(1, {});
  pool.Write(dir / "missing" / "a.png", cv::Mat(8, 8, CV_8UC1, 1));
  EXPECT_THROW(pool.Finish(), IoError);
  // An extension no encoder knows: OpenCV throws cv::Exception inside the pool.
  ImageWriterPool bad(1, {});
  bad.Write(dir / "a.unknown_ext", cv::Mat(8, 8, CV_8UC1, 1));
  try {
    bad.Finish();
    FAIL() << "expected IoError";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("a.unknown_ext"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace serdp
