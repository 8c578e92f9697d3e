// The one EuRoC / serdp_sim layout parser: camK/data.csv rows, the mav0 folder, the sonar
// ping index; malformed rows name file and line.
#include "core/euroc.h"

#include <gtest/gtest.h>

#include <fstream>

#include "core/error.h"
#include "test_util.h"

namespace serdp::euroc {
namespace {
namespace fs = std::filesystem;

fs::path Write(const std::string& name, const std::string& text) {
  const fs::path p = test::TempDir("euroc") / name;
  fs::create_directories(p.parent_path());
  std::ofstream(p) << text;
  return p;
}

TEST(Euroc, ImageCsvRows) {
  const auto rows = ReadImageCsv(Write("data.csv", "#timestamp [ns],filename\n10, a.png \r\n\n20,b.png,extra\n"));
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[0].t_ns, 10);
  EXPECT_EQ(rows[0].file, "a.png");
  EXPECT_EQ(rows[1].t_ns, 20);
  EXPECT_EQ(rows[1].file, "b.png");
}

TEST(Euroc, MalformedRowsNameTheLine) {
  try {
    ReadImageCsv(Write("bad.csv", "#h\n10,a.png\n12x,b.png\n"));
    FAIL() << "no error";
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find("bad.csv:3"), std::string::npos) << e.what();
  }
  EXPECT_THROW(ReadImageCsv(Write("nocomma.csv", "10 a.png\n")), FormatError);
  EXPECT_THROW(ReadImageCsv(test::TempDir("euroc") / "missing.csv"), IoError);
}

TEST(Euroc, Mav0Folder) {
  const fs::path d = test::TempDir("mav0_folder");
  fs::create_directories(d / "mav0" / "cam0");
  EXPECT_EQ(Mav0Folder(d), d / "mav0");
  EXPECT_EQ(Mav0Folder(d / "mav0"), d / "mav0");
  EXPECT_EQ(Mav0Folder(d / "none"), d / "none");
}

TEST(Euroc, PingIndex) {
  const auto rows =
      ReadPingIndex(Write("pings.csv", "#ping_id,timestamp [ns],offset [bytes],size [bytes]\n0,5,0,10\n1,9,10,7\n"));
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[1].id, 1);
  EXPECT_EQ(rows[1].t_ns, 9);
  EXPECT_EQ(rows[1].offset, 10u);
  EXPECT_EQ(rows[1].size, 7u);
  EXPECT_THROW(ReadPingIndex(Write("p0.csv", "0,5,0,0\n")), FormatError);  // size 0
  EXPECT_THROW(ReadPingIndex(Write("p3.csv", "0,5,0\n")), FormatError);
  EXPECT_THROW(ReadPingIndex(Write("px.csv", "0,5,a,3\n")), FormatError);
}

}  // namespace
}  // namespace serdp::euroc
