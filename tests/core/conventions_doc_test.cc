// docs/conventions.md is the repository's copy of the conventions. Its version line must be the
// code's, its §8 test vectors and bending values must be what the code computes, and where the
// upstream document lies beside the checkout it must agree on both.

#include <fstream>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "core/conventions.h"
#include "tests/test_support.h"

namespace wingbeat {
namespace {

std::string ReadText(const std::filesystem::path& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// Every decimal number in the text; the document writes minus as U+2212.
std::vector<double> Numbers(std::string text) {
  const std::string minus = "−";
  for (size_t at = text.find(minus); at != std::string::npos; at = text.find(minus, at))
    text.replace(at, minus.size(), "-");
  std::vector<double> out;
  const std::regex number(R"(-?\d+(\.\d+)?)");
  for (auto it = std::sregex_iterator(text.begin(), text.end(), number);
       it != std::sregex_iterator(); ++it)
    out.push_back(std::stod(it->str()));
  return out;
}

// The rows of the §8 table: 4 angles and 9 vector components each.
std::vector<std::vector<double>> TestVectorRows(const std::string& doc) {
  std::vector<std::vector<double>> rows;
  const size_t start = doc.find("## 8. Test vectors");
  if (start == std::string::npos) return rows;
  std::istringstream lines(doc.substr(start));
  std::string line;
  while (std::getline(lines, line)) {
    if (line.rfind("| ", 0) != 0 || line.find("φ") != std::string::npos) continue;
    const std::vector<double> v = Numbers(line);
    if (v.size() == 13) rows.push_back(v);
  }
  return rows;
}

std::string VersionLine(const std::string& doc) {
  return doc.substr(0, doc.find('\n'));
}

TEST(ConventionsDoc, VersionLineIsTheCodes) {
  const std::string doc = ReadText(test::SourceDir() / "docs" / "conventions.md");
  ASSERT_FALSE(doc.empty()) << "docs/conventions.md is missing";
  EXPECT_NE(VersionLine(doc).find(std::string("`") + kConventionsVersion + "`"),
            std::string::npos)
      << VersionLine(doc);
}

TEST(ConventionsDoc, TestVectorTableIsWhatTheCodeComputes) {
  const std::string doc = ReadText(test::SourceDir() / "docs" / "conventions.md");
  const std::vector<std::vector<double>> rows = TestVectorRows(doc);
  ASSERT_EQ(rows.size(), 4u);
  for (const auto& v : rows) {
    const WingAxes<double> a = WingAxesInInsect(DegToRad(v[0]), DegToRad(v[1]), DegToRad(v[2]),
                                                DegToRad(v[3]), Side::kRight);
    const Eigen::Vector3d vectors[3] = {a.e_r, a.e_c, a.e_w};
    for (int k = 0; k < 3; ++k)
      for (int c = 0; c < 3; ++c)
        EXPECT_NEAR(vectors[k](c), v[4 + 3 * k + c], 6e-5) << "row φ=" << v[0] << " vector " << k;
  }
  // The bending line: R = 1, d_m = 0.1 at ξ = 0, 0.15, 0.3, 0.65, 1.
  const size_t at = doc.find("Bending with R = 1, d_m = 0.1:");
  ASSERT_NE(at, std::string::npos);
  const std::vector<double> b = Numbers(doc.substr(at, doc.find('\n', at) - at));
  ASSERT_EQ(b.size(), 12u);  // R, d_m, then five ξ and five d
  for (int k = 0; k < 5; ++k)
    EXPECT_NEAR(BendingDisplacement(b[2 + k], b[0], b[1]), b[7 + k], 1e-9) << "xi " << b[2 + k];
}

TEST(ConventionsDoc, AgreesWithTheUpstreamDocumentWhereItIsPresent) {
  const std::filesystem::path upstream = test::SourceDir().parent_path() / "shared" / "CONVENTIONS.md";
  if (!std::filesystem::exists(upstream)) GTEST_SKIP() << "no upstream document at " << upstream;
  const std::string doc = ReadText(test::SourceDir() / "docs" / "conventions.md");
  const std::string up = ReadText(upstream);
  EXPECT_EQ(VersionLine(doc), VersionLine(up));
  EXPECT_EQ(TestVectorRows(doc), TestVectorRows(up));
  EXPECT_EQ(doc.substr(doc.find("## 8.")), up.substr(up.find("## 8.")));
}

}  // namespace
}  // namespace wingbeat
