// Output files: checked before work starts (an existing file needs --force; a folder, a device,
// a symbolic link loop or a path through a file is refused), and written atomically (text,
// images, .mraw): a write error (a full disk, here a file size limit) names the path and leaves
// the old file as it was and no temporary behind.

#include "core/output_files.h"

#include <signal.h>
#include <sys/resource.h>
#include <sys/stat.h>

#include <fstream>
#include <functional>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "core/error.h"
#include "core/image_file.h"
#include "core/json_io.h"
#include "core/photron.h"
#include "tests/test_support.h"

namespace wingbeat {
namespace {

namespace fs = std::filesystem;
using test::ScratchDir;

std::string ErrorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

std::string Contents(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(OutputFiles, ExistingFilesNeedForceAndOtherKindsAreNeverReplaced) {
  ScratchDir dir("outputs_check");
  const fs::path file = dir / "a.json";
  EXPECT_EQ(ErrorOf([&] { CheckOutputFile(file, false); }), "");
  WriteTextFileAtomically(file, "old\n");
  EXPECT_NE(ErrorOf([&] { CheckOutputFile(file, false); }).find("a.json: exists; pass --force"),
            std::string::npos);
  EXPECT_EQ(ErrorOf([&] { CheckOutputFile(file, true); }), "");
  fs::create_directories(dir / "folder" / "x");
  EXPECT_NE(ErrorOf([&] { CheckOutputFile(dir / "folder", true); }).find("folder: is a directory"),
            std::string::npos);
  // A character device: refused, even with force, and left a device.
  const std::string dev = ErrorOf([&] { WriteTextFileAtomically("/dev/null", "x"); });
  EXPECT_NE(dev.find("/dev/null: is a character device"), std::string::npos) << dev;
  struct stat st {};
  ASSERT_EQ(stat("/dev/null", &st), 0);
  EXPECT_TRUE(S_ISCHR(st.st_mode));
  fs::create_symlink("loop_b", dir / "loop_a");
  fs::create_symlink("loop_a", dir / "loop_b");
  const std::string loop = ErrorOf([&] { CheckOutputFile(dir / "loop_a", true); });
  EXPECT_NE(loop.find("loop_a: cannot write (Too many levels of symbolic links)"),
            std::string::npos) << loop;
  const std::string through = ErrorOf([&] { CheckOutputFile(file / "b.json", true); });
  EXPECT_NE(through.find("a.json is not a folder"), std::string::npos) << through;
  EXPECT_EQ(Contents(file), "old\n");
}

// Runs `write` with writes beyond 4 KiB failing with EFBIG (RLIMIT_FSIZE, SIGXFSZ ignored), as
// on a full disk; returns its error message.
std::string ErrorUnderFileSizeLimit(const std::function<void()>& write) {
  rlimit old_limit{};
  if (getrlimit(RLIMIT_FSIZE, &old_limit) != 0) return "getrlimit failed";
  const auto old_handler = signal(SIGXFSZ, SIG_IGN);
  rlimit small = old_limit;
  small.rlim_cur = 4096;
  if (setrlimit(RLIMIT_FSIZE, &small) != 0) return "setrlimit failed";
  const std::string message = ErrorOf(write);
  setrlimit(RLIMIT_FSIZE, &old_limit);
  signal(SIGXFSZ, old_handler);
  return message;
}

// The text, image and .mraw writers each: the error names the file, the old file stays as it
// was, and no temporary is left.
TEST(OutputFiles, AFullDiskLeavesTheOldFileAndNoTemporary) {
  ScratchDir dir("outputs_full");
  cv::Mat noise(200, 200, CV_8UC1);
  cv::randu(noise, 0, 255);  // incompressible: its PNG is far beyond 4 KiB
  MrawWriterOptions mraw;
  mraw.width = 200;
  mraw.height = 200;
  mraw.packing = MrawPacking::k8Bit;
  mraw.effective_bits = 8;
  const std::vector<std::pair<fs::path, std::function<void()>>> writers = {
      {dir / "big.csv",
       [&] { WriteTextFileAtomically(dir / "big.csv", std::string(100000, 'x')); }},
      {dir / "big.png", [&] { WriteImageFile(dir / "big.png", noise); }},
      {dir / "big.mraw", [&] { WriteMraw(dir / "big.mraw", {noise, noise}, mraw); }},
  };
  for (const auto& [file, write] : writers) {
    SCOPED_TRACE(file.filename().string());
    WriteTextFileAtomically(file, "old\n");
    const std::string message = ErrorUnderFileSizeLimit(write);
    EXPECT_NE(message.find(file.string() + ": write failed"), std::string::npos) << message;
    EXPECT_EQ(Contents(file), "old\n");
    EXPECT_FALSE(fs::exists(TemporaryBeside(file)));
  }
  EXPECT_NE(ErrorUnderFileSizeLimit(writers[0].second).find("(File too large)"), std::string::npos);
  // With room, the image reads back as written.
  WriteImageFile(dir / "ok.png", noise);
  EXPECT_EQ(cv::norm(cv::imread((dir / "ok.png").string(), cv::IMREAD_UNCHANGED), noise,
                     cv::NORM_INF),
            0);
}

TEST(OutputFiles, DigestsTellContentsApart) {
  ScratchDir dir("outputs_digest");
  WriteTextFileAtomically(dir / "a", "one");
  WriteTextFileAtomically(dir / "b", "one");
  WriteTextFileAtomically(dir / "c", "two");
  EXPECT_EQ(FileDigest(dir / "a"), FileDigest(dir / "b"));
  EXPECT_NE(FileDigest(dir / "a"), FileDigest(dir / "c"));
  EXPECT_EQ(FileDigest(dir / "a"), TextDigest("one"));
  EXPECT_NE(ErrorOf([&] { FileDigest(dir / "none"); }).find("none: cannot read file"),
            std::string::npos);
}

}  // namespace
}  // namespace wingbeat
