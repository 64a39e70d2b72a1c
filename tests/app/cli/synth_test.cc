// `wingbeat synth` end to end: writes a loadable recording and refuses to overwrite.

#include <fstream>

#include <gtest/gtest.h>

#include "calib/camera.h"
#include "core/morphology.h"
#include "core/recording_manifest.h"
#include "tests/test_support.h"

namespace wingbeat {
namespace {

TEST(CliSynth, WritesALoadableRecordingAndRefusesToOverwrite) {
  test::ScratchDir dir("cli_synth");
  const std::string out = (dir / "rec").string();
  const std::string args = "synth '" + out + "' --preset hover --frames 3 --size 448x352 --poses 4 -q";
  const test::CommandResult r = test::RunCli(args);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const RecordingManifest m = RecordingManifest::Load(dir / "rec" / "recording.json");
  EXPECT_EQ(m.cameras.size(), 3u);
  EXPECT_EQ(m.cameras[0].source.pattern, "frame_%06d.png");
  EXPECT_NO_THROW(Morphology::Load(m.Resolve(m.morphology)));
  EXPECT_EQ(CameraRig::Load(dir / "rec" / "truth" / "cameras_true.json").cameras.size(), 3u);
  EXPECT_TRUE(std::filesystem::exists(dir / "rec" / "cam2" / "frame_000002.png"));
  EXPECT_TRUE(std::filesystem::exists(dir / "rec" / "calibration" / "calibration_images.json"));

  const test::CommandResult again = test::RunCli(args);
  EXPECT_NE(again.exit_code, 0);
  EXPECT_NE(again.output.find("--force"), std::string::npos) << again.output;

  // --force replaces synth's own output but keeps unrelated files.
  { std::ofstream(dir / "rec" / "notes.txt") << "keep"; }
  const test::CommandResult forced = test::RunCli(args + " --force --frames 2");
  EXPECT_NE(forced.exit_code, 0);  // --frames twice is a usage error
  const test::CommandResult forced2 = test::RunCli(
      "synth '" + out + "' --preset encarsia --frames 2 --size 448x352 --no-calibration -q --force");
  ASSERT_EQ(forced2.exit_code, 0) << forced2.output;
  EXPECT_TRUE(std::filesystem::exists(dir / "rec" / "notes.txt"));
  EXPECT_FALSE(std::filesystem::exists(dir / "rec" / "cam2" / "frame_000002.png"));
  EXPECT_FALSE(std::filesystem::exists(dir / "rec" / "calibration"));
}

TEST(CliSynth, RejectsBadArguments) {
  test::ScratchDir dir("cli_synth_bad");
  EXPECT_NE(test::RunCli("synth '" + (dir / "a").string() + "' --size 448by352 -q").exit_code, 0);
  EXPECT_NE(test::RunCli("synth '" + (dir / "b").string() + "' --preset moth -q").exit_code, 0);
  EXPECT_NE(test::RunCli("synth '" + (dir / "c").string() + "' --bits 10 -q").exit_code, 0);
}

}  // namespace
}  // namespace wingbeat
