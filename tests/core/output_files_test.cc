// Output files: checked before work starts (an existing file needs --force; a folder, a device,
// a symbolic link loop or a path through a file is refused), and written atomically: a write
// error (a full disk, here a file size limit) names the path and leaves the old file as it was
// and no temporary behind.

#include "core/output_files.h"

#include <signal.h>
#include <sys/resource.h>
#include <sys/stat.h>

#include <fstream>
#include <functional>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include "core/error.h"
#include "core/json_io.h"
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

TEST(OutputFiles, AFullDiskLeavesTheOldFileAndNoTemporary) {
  ScratchDir dir("outputs_full");
  const fs::path file = dir / "big.csv";
  WriteTextFileAtomically(file, "old\n");
  // RLIMIT_FSIZE: writes beyond 4 KiB fail with EFBIG (SIGXFSZ ignored), as on a full disk.
  rlimit old_limit{};
  ASSERT_EQ(getrlimit(RLIMIT_FSIZE, &old_limit), 0);
  const auto old_handler = signal(SIGXFSZ, SIG_IGN);
  rlimit small = old_limit;
  small.rlim_cur = 4096;
  ASSERT_EQ(setrlimit(RLIMIT_FSIZE, &small), 0);
  const std::string message =
      ErrorOf([&] { WriteTextFileAtomically(file, std::string(100000, 'x')); });
  setrlimit(RLIMIT_FSIZE, &old_limit);
  signal(SIGXFSZ, old_handler);
  EXPECT_NE(message.find("big.csv: write failed (File too large)"), std::string::npos) << message;
  EXPECT_EQ(Contents(file), "old\n");
  EXPECT_FALSE(fs::exists(TemporaryBeside(file)));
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
