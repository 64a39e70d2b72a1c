// Fault injection on the command line: a table of bad inputs (manifests, frames, Photron
// headers, calibration images, DLT files, fits and kinematics files, morphology, the options of
// every command, outputs that exist or cannot be files), each of which must end with a non-zero
// exit, an error line naming the file, field, frame or option, and every file that existed
// before exactly as it was (no temporary left either). Then every writer on a full disk (a
// file size limit, RLIMIT_FSIZE with SIGXFSZ ignored, and a small tmpfs where a private mount
// namespace is available), a read-only output folder, and `fit` killed with SIGKILL at ten
// random instants and resumed: the results equal an uninterrupted run's.

#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "core/kinematic_series.h"
#include "core/output_files.h"
#include "tests/test_support.h"

namespace wingbeat {
namespace {

namespace fs = std::filesystem;

// The shared workspace: a copy of sample_frames (S), its truth's analysis (K), a short fit (F),
// bad inputs (B) and outputs that exist already (E).
class FaultInjection : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new test::ScratchDir("fault_injection");
    const fs::path r = dir_->path();
    // The sample's first 20 frames of each camera (the snapshots hash every file each case).
    const fs::path sample = test::SourceDir() / "sample_frames";
    fs::create_directories(r / "S");
    for (auto it = fs::recursive_directory_iterator(sample); it != fs::recursive_directory_iterator(); ++it) {
      const fs::path rel = fs::relative(it->path(), sample);
      const std::string name = rel.filename().string();
      const bool late_frame = rel.parent_path().string().rfind("cam", 0) == 0 &&
                              name.rfind("frame_", 0) == 0 && std::stoi(name.substr(6, 6)) >= 20;
      if (it->is_directory()) fs::create_directories(r / "S" / rel);
      else if (!late_frame) fs::copy_file(it->path(), r / "S" / rel);
    }
    fs::create_directories(r / "B");
    fs::create_directories(r / "E" / "plots");
    const std::string s = (r / "S").string();
    setup_ok_ = Run("analyse " + s + "/truth/truth.json --morphology " + s +
                    "/morphology.json --wingbeats 3 -o " + (r / "K").string()) &&
                Run("fit " + s + "/recording.json --calibration " + s +
                    "/truth/cameras_true.json --guess-from-truth -q --end 8 --one-way "
                    "--temporal 0 -o " + (r / "F" / "fits.json").string()) &&
                Run("export " + (r / "K" / "kinematics.json").string() +
                    " --format dltdv --calibration " + s + "/truth/cameras_true.json -o " +
                    (r / "D").string());
    WriteBadInputs(r);
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }

  static bool Run(const std::string& args) {
    const test::CommandResult res = test::RunCli(args);
    if (res.exit_code != 0) std::fprintf(stderr, "setup failed: %s\n%s\n", args.c_str(), res.output.c_str());
    return res.exit_code == 0;
  }
  static void Write(const fs::path& p, const std::string& text) {
    fs::create_directories(p.parent_path());
    std::ofstream(p, std::ios::binary) << text;
  }
  static nlohmann::json Json(const fs::path& p) {
    std::ifstream in(p);
    return nlohmann::json::parse(in);
  }
  static void WriteJson(const fs::path& p, const nlohmann::json& j) { Write(p, j.dump(1)); }

  static void WriteBadInputs(const fs::path& r) {
    const fs::path S = r / "S", B = r / "B";
    const nlohmann::json m = Json(S / "recording.json");
    // Manifests sit in S, so that their relative paths find the frames.
    auto manifest = [&](const std::string& name, const std::function<void(nlohmann::json&)>& f) {
      nlohmann::json x = m;
      f(x);
      WriteJson(S / name, x);
    };
    manifest("m_offset_huge.json", [](auto& x) { x["cameras"][1]["frame_offset"] = 1e20; });
    manifest("m_offset_frac.json", [](auto& x) { x["cameras"][1]["frame_offset"] = 1.5; });
    manifest("m_dup_names.json", [](auto& x) { x["cameras"][2]["name"] = x["cameras"][0]["name"]; });
    manifest("m_shutter.json", [](auto& x) { x["cameras"][1]["shutter_s"] = 1.0; });
    manifest("m_no_cameras.json", [](auto& x) { x.erase("cameras"); });
    manifest("m_source_type.json", [](auto& x) { x["cameras"][0]["source"]["type"] = "tape"; });
    manifest("m_gap.json", [](auto& x) { x["cameras"][0]["source"]["folder"] = "gapcam"; });
    manifest("m_corrupt_frame.json", [](auto& x) { x["cameras"][0]["source"]["folder"] = "badcam"; });
    manifest("m_mraw_missing.json", [](auto& x) {
      x["cameras"][0]["source"] = {{"type", "mraw"}, {"path", "none.mraw"}};
    });
    manifest("m_cihx_junk.json", [](auto& x) {
      x["cameras"][0]["source"] = {{"type", "mraw"}, {"path", "junk1.mraw"}};
    });
    manifest("m_cih_junk.json", [](auto& x) {
      x["cameras"][0]["source"] = {{"type", "mraw"}, {"path", "junk2.mraw"}};
    });
    manifest("m_dlt_junk.json", [&](auto& x) {
      x.erase("calibration");
      x["dlt"] = (B / "dlt_junk.csv").string();
    });
    manifest("m_other.json", [](auto& x) { x["name"] = "another recording"; });
    Write(S / "m_not_json.json", "{\"cameras\": [");
    fs::create_directories(S / "gapcam");
    for (int k : {0, 1, 3}) fs::copy_file(S / "cam1" / ("frame_00000" + std::to_string(k) + ".png"),
                                          S / "gapcam" / ("frame_00000" + std::to_string(k) + ".png"));
    Write(S / "badcam" / "frame_000000.png", "not a png");
    Write(S / "junk1.mraw", std::string(1000, '\0'));
    Write(S / "junk1.cihx", "<xml>junk</xml>");
    Write(S / "junk2.mraw", std::string(1000, '\0'));
    Write(S / "junk2.cih", "junk\n");
    Write(B / "dlt_junk.csv", "1,2,3\nx,y\n");
    // Calibration images.
    const fs::path ci = S / "calibration" / "calibration_images.json";
    nlohmann::json c = Json(ci);
    c["cameras"][1]["folder"] = "no_such_folder";
    WriteJson(S / "calibration" / "c_missing_folder.json", c);
    c = Json(ci);
    c["cameras"][0]["folder"] = "badposes";
    WriteJson(S / "calibration" / "c_corrupt_image.json", c);
    fs::create_directories(S / "calibration" / "badposes");
    for (const auto& e : fs::directory_iterator(S / "calibration" / "cam1"))
      fs::copy_file(e.path(), S / "calibration" / "badposes" / e.path().filename());
    Write(S / "calibration" / "badposes" / "pose_00.png", "not a png");
    Write(S / "calibration" / "c_not_json.json", "[");
    // Fits and kinematics files.
    const nlohmann::json f = Json(r / "F" / "fits.json");
    auto fits = [&](const std::string& name, const std::function<void(nlohmann::json&)>& g) {
      nlohmann::json x = f;
      g(x);
      WriteJson(B / name, x);
    };
    fits("f_phi.json", [](auto& x) { x["frames"][5]["wings"]["right"]["phi_deg"] = 1e308; });
    fits("f_rate.json", [](auto& x) { x["frame_rate_hz"] = 0; });
    fits("f_dup.json", [](auto& x) { x["frames"][4] = x["frames"][3]; });
    fits("f_rev.json", [](auto& x) { std::swap(x["frames"][4], x["frames"][5]); });
    fits("f_format.json", [](auto& x) { x["format"] = "something-else"; });
    Write(B / "not_json.json", "{");
    nlohmann::json k = Json(r / "K" / "kinematics.json");
    k.erase("wings");
    WriteJson(B / "k_no_wings.json", k);
    WriteJson(B / "qs_huge.json", {{"CL", {1e308, 1, 1, 1}}, {"CD", {1, 1, 1, 1}}});
    WriteJson(B / "qs_short.json", {{"CL", {1, 1}}, {"CD", {1, 1, 1, 1}}});
    WriteJson(B / "qs_negative_drag.json", {{"CL", {1, 1, 1, 1}}, {"CD", {-5, 1, 1, 1}}});
    // Morphology.
    Write(B / "huge.csv", "xi_mm,eta_mm\n0,0\n1e300,0\n1e300,1e300\n");
    Write(B / "two.csv", "0,0\n1,0\n");
    Write(B / "ok.csv", "xi_mm,eta_mm\n0,0\n0.6,0\n0.6,0.2\n0,0.2\n");
    Write(B / "morph_bad.json", "{\"format\": \"wingbeat-morphology\"}");
    nlohmann::json morph = Json(S / "morphology.json");
    morph["body"]["head_b"] = {-1e300, 0, 0};
    WriteJson(B / "morph_huge_body.json", morph);
    // File system: a symbolic link loop, outputs that exist.
    fs::create_symlink("loop_b", B / "loop_a");
    fs::create_symlink("loop_a", B / "loop_b");
    for (const char* name : {"existing.json", "existing.csv", "existing.vtk", "ck.bin",
                             "kinematics.json", "fitsx.csv", "plots/aero_forces.png",
                             "benchmark.json", "bm/dev_1000/fits.json"})
      Write(r / "E" / name, std::string("existing ") + name + "\n");
  }

  // Every file under the workspace with its digest.
  static std::map<std::string, std::string> Snapshot() {
    std::map<std::string, std::string> out;
    for (auto it = fs::recursive_directory_iterator(dir_->path());
         it != fs::recursive_directory_iterator(); ++it)
      if (fs::is_regular_file(it->symlink_status()))
        out[it->path().string()] = FileDigest(it->path());
    return out;
  }

  // The workspace's paths for $S, $B, ...; $O is the folder `out` in it.
  static std::string Expand(std::string s, const std::string& out = "O") {
    const std::string r = dir_->path().string();
    const std::map<std::string, std::string> vars = {
        {"$S", r + "/S"}, {"$B", r + "/B"}, {"$E", r + "/E"}, {"$O", r + "/" + out},
        {"$K", r + "/K/kinematics.json"}, {"$F", r + "/F/fits.json"}, {"$D", r + "/D"}};
    for (const auto& [key, value] : vars)
      for (size_t at; (at = s.find(key)) != std::string::npos;) s.replace(at, key.size(), value);
    return s;
  }

  static test::ScratchDir* dir_;
  static bool setup_ok_;
};

test::ScratchDir* FaultInjection::dir_ = nullptr;
bool FaultInjection::setup_ok_ = false;

struct BadInput {
  std::string what, args, expect;  // `expect`: in the error line (names file/field/frame)
};

// The line of `output` holding `expect`, or "" when none does.
std::string LineWith(const std::string& output, const std::string& expect) {
  std::istringstream in(output);
  for (std::string line; std::getline(in, line);)
    if (line.find(expect) != std::string::npos) return line;
  return "";
}

const char* kFit = "fit $S/recording.json --calibration $S/truth/cameras_true.json --guess-from-truth -q ";
const char* kPlate = "cfd plate --grid 3 --far 1 --t-end 0.05 --t-mean 0 ";

std::vector<BadInput> BadInputs() {
  const std::string fit = kFit, plate = kPlate;
  return {
      // Manifests and frames.
      {"frame_offset 1e20", "info $S/m_offset_huge.json", "cameras[1]: field 'frame_offset' must be an integer"},
      {"frame_offset 1.5", "info $S/m_offset_frac.json", "cameras[1]: field 'frame_offset' must be an integer"},
      {"duplicate camera names", "info $S/m_dup_names.json", "m_dup_names.json: cameras[2]: camera name 'cam1' is used twice"},
      {"shutter_s > frame interval", "info $S/m_shutter.json", "cameras[1]: field 'shutter_s' 1 s is longer than the frame interval"},
      {"no cameras", "info $S/m_no_cameras.json", "m_no_cameras.json: missing field 'cameras'"},
      {"unknown source type", "info $S/m_source_type.json", "unknown source type 'tape'"},
      {"manifest not JSON", "info $S/m_not_json.json", "m_not_json.json: not valid JSON"},
      {"manifest missing", "info $S/none.json", "none.json"},
      {"frame missing mid-sequence", "info $S/m_gap.json", "frame_000002.png is missing though frame_000003.png exists"},
      {"corrupt first frame", "info $S/m_corrupt_frame.json", "frame_000000.png"},
      {"mraw missing", "info $S/m_mraw_missing.json", "none.mraw"},
      {"cihx junk", "info $S/m_cihx_junk.json", "junk1.cihx"},
      {"cih junk", "info $S/m_cih_junk.json", "junk2.cih"},
      {"DLT file junk", "fit $S/m_dlt_junk.json --guess-from-truth -q --end 4 -o $O/fits.json", "dlt_junk.csv"},
      // Calibration images.
      {"calibration images not JSON", "calibrate $S/calibration/c_not_json.json -o $O/c.json -q", "c_not_json.json"},
      {"calibration folder missing", "calibrate $S/calibration/c_missing_folder.json -o $O/c.json -q", "camera 'cam2': image size unknown"},
      {"calibration image corrupt", "calibrate $S/calibration/c_corrupt_image.json -o $O/c.json -q", "pose_00.png"},
      {"calibrate --reference-pose -1", "calibrate $S/calibration/calibration_images.json -o $O/c.json --reference-pose -1", "--reference-pose"},
      {"calibrate over an output", "calibrate $S/calibration/calibration_images.json -o $E/existing.json -q", "existing.json: exists; pass --force"},
      {"calibrate onto /dev/full", "calibrate $S/calibration/calibration_images.json -o /dev/full --force -q", "/dev/full: is a character device"},
      // Fits and kinematics files.
      {"fits phi 1e308", "analyse $B/f_phi.json --morphology $S/morphology.json -o $O", "field 'phi_deg' of frame 5 is not a finite angle"},
      {"fits frame_rate_hz 0", "analyse $B/f_rate.json --morphology $S/morphology.json -o $O", "f_rate.json: field 'frame_rate_hz' must be positive"},
      {"fits duplicate frame", "analyse $B/f_dup.json --morphology $S/morphology.json -o $O", "frames[4]: frame 3 repeats frame 3"},
      {"fits reversed frames", "analyse $B/f_rev.json --morphology $S/morphology.json -o $O", "frames[5]: frame 4 comes after frame 5"},
      {"fits wrong format", "analyse $B/f_format.json --morphology $S/morphology.json -o $O", "f_format.json"},
      {"fits not JSON", "analyse $B/not_json.json --morphology $S/morphology.json -o $O", "not_json.json: not valid JSON"},
      {"analyse --harmonics -2", "analyse $F --morphology $S/morphology.json --harmonics -2 -o $O", "--harmonics"},
      {"analyse --wingbeats -1", "analyse $F --morphology $S/morphology.json --wingbeats -1 -o $O", "--wingbeats"},
      {"analyse --nu 0", "analyse $F --morphology $S/morphology.json --nu 0 -o $O", "--nu"},
      {"analyse over outputs", "analyse $S/truth/truth.json --morphology $S/morphology.json --wingbeats 3 -o $E", "kinematics.json: exists; pass --force"},
      {"analyse bad morphology", "analyse $F --morphology $B/morph_bad.json -o $O", "morph_bad.json"},
      {"kinematics without wings", "aero $B/k_no_wings.json -o $O", "k_no_wings.json"},
      {"aero --rho -1.2", "aero $K --rho -1.2 -o $O", "--rho: the air density (kg/m^3) must be a finite number in [0.01, 1500]"},
      {"aero --rho 0", "aero $K --rho 0 -o $O", "--rho: the air density (kg/m^3) must be a finite number in [0.01, 1500]"},
      {"aero --rho nan", "aero $K --rho nan -o $O", "--rho: the air density (kg/m^3) must be a finite number in [0.01, 1500]"},
      {"aero --nu 0", "aero $K --nu 0 -o $O", "--nu: the kinematic viscosity (m^2/s) must be a finite number in [1e-07, 0.01]"},
      {"aero --nu -1.5e-5", "aero $K --nu -1.5e-5 -o $O", "--nu: the kinematic viscosity (m^2/s) must be a finite number in [1e-07, 0.01]"},
      {"aero --rho 1e30", "aero $K --rho 1e30 -o $O", "--rho: the air density (kg/m^3) must be a finite number in [0.01, 1500]"},
      {"aero --nu 1", "aero $K --nu 1 -o $O", "--nu: the kinematic viscosity (m^2/s) must be a finite number in [1e-07, 0.01]"},
      {"analyse --nu 1", "analyse $F --morphology $S/morphology.json --nu 1 -o $O", "--nu: the kinematic viscosity (m^2/s)"},
      {"QS drag coefficient negative", "aero $K --coefficients $B/qs_negative_drag.json -o $O", "qs_negative_drag.json: field 'CD' gives C_D = -5.99985 at alpha = 0 deg"},
      {"aero --stretch nan", "aero $K --stretch nan -o $O", "--stretch: the stretching ratio must be a finite number"},
      {"aero --cfl 5", "aero $K --cfl 5 -o $O", "--cfl"},
      {"aero --cycles -1", "aero $K --cycles -1 -o $O", "--cycles"},
      {"QS coefficients 1e308", "aero $K --coefficients $B/qs_huge.json -o $O", "qs_huge.json: field 'CL[0]'"},
      {"QS coefficients short", "aero $K --coefficients $B/qs_short.json -o $O", "qs_short.json: field 'CL'"},
      {"aero over a plot", "aero $K -o $E", "plots/aero_forces.png: exists; pass --force"},
      {"export --dt -1", "export $K --format cfd --dt -1 -o $O", "--dt"},
      {"export over outputs", "export $K --format json -o $E", "kinematics.json: exists; pass --force"},
      // Morphology.
      {"planform 1e300", "morphology --planform-csv $B/huge.csv --template $S/morphology.json -o $O/m.json", "huge.csv: vertex 1"},
      {"planform two vertices", "morphology --planform-csv $B/two.csv --template $S/morphology.json -o $O/m.json", "two.csv"},
      {"morphology over an output", "morphology --planform-csv $B/huge.csv -o $E/existing.json", "existing.json: exists; pass --force"},
      {"morphology body 1e300", "morphology $B/morph_huge_body.json", "morph_huge_body.json: body: head_b lies beyond 1000 mm"},
      {"morphology --mm-per-px 0", "morphology --wing-image $B/none.png --mm-per-px 0 -o $O/m.json", "--mm-per-px"},
      // fit: options, resume, outputs.
      {"fit --wingbeats -3", fit + "--wingbeats -3 -o $O/fits.json", "--wingbeats"},
      {"fit --beta nan", fit + "--beta nan -o $O/fits.json", "--beta"},
      {"fit --threads 0", fit + "--threads 0 -o $O/fits.json", "--threads"},
      {"fit over its results", fit + "--end 8 --one-way --temporal 0 -o $F", "fits.json: exists; pass --resume"},
      {"fit over a fits.csv", fit + "--end 8 -o $E/fitsx.json", "fitsx.csv: exists; pass --force"},
      {"fit --resume --first 2", fit + "--end 8 --one-way --temporal 0 --first 2 --resume -o $F", "--first was (none), now 2"},
      {"fit --resume another recording", "fit $S/m_other.json --calibration $S/truth/cameras_true.json --guess-from-truth -q --end 8 --one-way --temporal 0 --resume -o $F", "S/m_other.json now"},
      {"fit --resume other options", fit + "--end 9 --one-way --temporal 0 --resume -o $F", "--end was 8, now 9"},
      {"fit onto /dev/full", fit + "--end 4 -o /dev/full --force", "/dev/full: is a character device"},
      {"fit onto a non-empty folder", fit + "--end 4 -o $E --force", "E: is a directory"},
      {"fit onto a symlink loop", fit + "--end 4 -o $B/loop_a --force", "loop_a: Too many levels of symbolic links"},
      {"fit under a regular file", fit + "--end 4 -o $B/two.csv/fits.json", "two.csv is not a folder"},
      // cfd.
      {"cfd plate --cfl 5", "cfd plate --re 10 --alpha 45 --span 2 --grid 4 --far 2 --t-end 6 --t-mean 1 --cfl 5", "--cfl: the CFL number"},
      {"cfd plate --cfl 50", plate + "--cfl 50", "--cfl"},
      {"cfd plate --cfl 100", plate + "--cfl 100", "--cfl"},
      {"cfd plate --cfl -1", plate + "--cfl -1", "--cfl"},
      {"cfd plate --t-end -1", "cfd plate --t-end -1", "--t-end: the end time must be a finite number > 0"},
      {"cfd plate --t-mean >= --t-end", "cfd plate --t-end 1 --t-mean 2", "--t-mean 2 must be below --t-end 1"},
      {"cfd plate --grid 1", "cfd plate --grid 1", "--grid must be at least 2"},
      {"cfd plate --far 0.1", "cfd plate --far 0.1", "--far: the far-field margin"},
      {"cfd sphere --far 0.1", "cfd sphere --re 10 --far 0.1", "--far: the far-field distance"},
      {"cfd sphere --cfl 50", "cfd sphere --re 10 --cfl 50", "--cfl"},
      {"cfd bench --n -8", "cfd bench --n -8", "--n: the cells per axis must be an integer"},
      {"cfd taylor-green --grid 3", "cfd taylor-green --grid 3", "unknown option '--grid' (its options: --n, --stretched"},
      {"cfd plate over --csv", plate + "--csv $E/existing.csv", "existing.csv: exists; pass --force"},
      {"cfd plate over --vtk", plate + "--vtk $E/existing.vtk", "existing.vtk: exists; pass --force"},
      {"cfd plate over --checkpoint", plate + "--checkpoint $E/ck.bin --checkpoint-every 2", "ck.bin: exists; pass --force"},
      {"cfd qs-coefficients --grid 1e6", "cfd qs-coefficients --re 10 --aspect 2 --grid 1e6 -o $O/q.json", "--grid: the cells per chord must be a finite number in [2, 200]"},
      {"cfd qs-coefficients --re -1", "cfd qs-coefficients --re -1 --aspect 2 -o $O/q.json", "--re: the Reynolds number"},
      {"cfd qs-coefficients --alphas 120", "cfd qs-coefficients --re 10 --aspect 2 --alphas 0,120 -o $O/q.json", "each angle of attack must be a finite number in [0, 90]"},
      {"cfd qs-coefficients over -o", "cfd qs-coefficients --re 10 --aspect 2 -o $E/existing.json", "existing.json: exists; pass --force"},
      // synth.
      {"synth --fps 0", "synth $O/s --fps 0", "--fps"},
      {"synth shutter > interval", "synth $O/s --shutter-us 500", "--shutter-us 500 is longer than the frame interval"},
      {"synth into a non-empty folder", "synth $E", "folder is not empty"},
      {"benchmark over its results", "benchmark --quick --count 1 -o $E", "E/benchmark.json: exists; pass --force"},
      {"benchmark over a recording's folder", "benchmark --quick --count 1 -o $E/bm", "bm/dev_1000: exists; pass --force to replace it"},
      {"triangulate over an output", "triangulate --calibration $S/truth/cameras_true.json --points $D/xypts.csv -o $E/existing.csv", "existing.csv: exists; pass --force"},
  };
}

// The cases run four at a time (each writes, if at all, under its own O/<n>); the workspace's
// files are compared before and after all of them.
TEST_F(FaultInjection, BadInputsAreNamedAndLeaveEveryFileAsItWas) {
  ASSERT_TRUE(setup_ok_);
  const std::vector<BadInput> cases = BadInputs();
  std::vector<test::CommandResult> results(cases.size());
  const auto before = Snapshot();
  std::atomic<size_t> next{0};
  std::vector<std::thread> workers;
  for (int t = 0; t < 4; ++t)
    workers.emplace_back([&] {
      for (size_t i; (i = next++) < cases.size();) {
        results[i] = test::RunCli(Expand(cases[i].args, "O/" + std::to_string(i)));
      }
    });
  for (auto& w : workers) w.join();
  int named = 0;
  for (size_t i = 0; i < cases.size(); ++i) {
    const BadInput& c = cases[i];
    const test::CommandResult& res = results[i];
    SCOPED_TRACE(c.what);
    EXPECT_NE(res.exit_code, 0) << res.output;
    EXPECT_NE(res.exit_code, 3) << "internal error: " << res.output;
    const std::string line = LineWith(res.output, Expand(c.expect));
    EXPECT_FALSE(line.empty()) << "expected '" << c.expect << "' in:\n" << res.output;
    named += !line.empty() && res.exit_code != 0;
  }
  const auto after = Snapshot();
  for (const auto& [path, digest] : after) {
    const auto it = before.find(path);
    EXPECT_TRUE(it != before.end() && it->second == digest) << path << " was written";
  }
  for (const auto& [path, digest] : before) EXPECT_TRUE(after.count(path)) << path << " was removed";
  fs::remove_all(dir_->path() / "O");
  std::printf("fault injection: %d of %zu bad inputs refused with a named one-line error\n", named,
              cases.size());
}

struct Writer {
  std::string what, args;  // `args` writes under $O only
  bool mpi = false;        // cfd: MPI cannot start under a file size limit
};

// Every command that writes files, each file kind at least once.
std::vector<Writer> Writers() {
  const std::string fit = kFit, plate = "cfd plate --grid 3 --far 1 --t-end 0.3 --t-mean 0 ";
  return {
      {"analyse", "analyse $S/truth/truth.json --morphology $S/morphology.json --wingbeats 3 -o $O/an"},
      {"aero", "aero $K -o $O/aero --no-plots"},
      {"aero plots", "aero $K -o $O/aero"},
      {"export csv", "export $K --format csv -o $O/x"},
      {"export json", "export $K --format json -o $O/x"},
      {"export cfd", "export $K --format cfd -o $O/x"},
      {"export dltdv", "export $K --format dltdv --calibration $S/truth/cameras_true.json -o $O/x"},
      {"morphology", "morphology --planform-csv $B/ok.csv --template $S/morphology.json -o $O/m.json"},
      {"triangulate", "triangulate --calibration $S/truth/cameras_true.json --points $D/xypts.csv -o $O/xyz.csv"},
      {"fit", fit + "--end 4 --one-way --temporal 0 -o $O/fits.json"},
      {"calibrate", "calibrate $S/calibration/calibration_images.json -o $O/c.json -q"},
      {"synth", "synth $O/s --frames 2 --size 128x96 --poses 2 -q"},
      {"benchmark", "benchmark --quick --count 1 -o $O/b"},
      {"cfd plate --csv", plate + "--csv $O/f.csv", true},
      {"cfd plate --vtk", plate + "--vtk $O/f.vtk", true},
      {"cfd plate --checkpoint", plate + "--checkpoint $O/ck.bin --checkpoint-every 2", true},
      {"cfd qs-coefficients",
       "cfd qs-coefficients --re 10 --aspect 2 --grid 2 --far 1 --travel 0.6 --mean-from 0.3 "
       "--alphas 0,30,60,90 -o $O/qs.json",
       true},
  };
}

// Whether `unshare` may make a private mount namespace here (tests run as root, where a
// chmod'ed folder stays writable: a tmpfs mounted read-only or filled stands in).
bool HaveMountNamespace() { return test::RunCommand("unshare -rm true").exit_code == 0; }

// `command` in a private mount namespace with a tmpfs at `mnt` (mounted with `options`, then
// `prepare` run); the output ends with the number of temporaries left on the tmpfs.
test::CommandResult InTmpfs(const fs::path& mnt, const std::string& options,
                            const std::string& prepare, const std::string& command) {
  const std::string m = mnt.string();
  return test::RunCommand("unshare -rm sh -c 'mount -t tmpfs -o " + options + " tmpfs " + m +
                          " && " + prepare + std::string(WINGBEAT_CLI) + " " + command +
                          "; rc=$?; echo temporaries:$(find " + m +
                          " -name \"*.tmp\" | wc -l); exit $rc'");
}

// Each writer with no room: a full tmpfs where a private mount namespace is available, else a
// file size limit (RLIMIT_FSIZE with SIGXFSZ ignored; not for cfd, whose MPI cannot start so).
// An error naming the path and the cause, no temporary, and no file outside changed.
TEST_F(FaultInjection, EveryWriterOnAFullDiskNamesThePathAndLeavesNoTemporary) {
  ASSERT_TRUE(setup_ok_);
  const bool tmpfs = HaveMountNamespace();
  const fs::path mnt = dir_->path() / "mnt";
  fs::create_directories(mnt);
  const std::string out = tmpfs ? "mnt/O" : "O";
  const std::vector<Writer> writers = Writers();
  int ok = 0, run = 0;
  for (const Writer& w : writers) {
    if (w.mpi && !tmpfs) continue;
    SCOPED_TRACE(w.what);
    ++run;
    const auto before = Snapshot();
    const test::CommandResult res =
        tmpfs ? InTmpfs(mnt, "size=64k", "(dd if=/dev/zero of=" + mnt.string() +
                                             "/filler bs=4k 2>/dev/null; true) && ",
                        Expand(w.args, out))
              : test::RunCommand("bash -c \"trap '' XFSZ; ulimit -f 1; exec " +
                                 std::string(WINGBEAT_CLI) + " " + Expand(w.args, out) + "\"");
    EXPECT_NE(res.exit_code, 0) << res.output;
    const bool named =
        !LineWith(res.output, tmpfs ? "No space left on device" : "File too large").empty() &&
        res.output.find(Expand("$O", out)) != std::string::npos;
    EXPECT_TRUE(named) << res.output;
    bool temporaries = tmpfs && res.output.find("temporaries:0") == std::string::npos;
    for (auto it = fs::recursive_directory_iterator(dir_->path());
         it != fs::recursive_directory_iterator(); ++it)
      temporaries |= it->path().extension() == ".tmp";
    EXPECT_FALSE(temporaries) << res.output;
    auto after = Snapshot();
    for (auto it = after.begin(); it != after.end();)
      it = it->first.rfind(Expand("$O"), 0) == 0 ? after.erase(it) : std::next(it);
    EXPECT_EQ(after, before);
    ok += named && res.exit_code != 0 && !temporaries;
    fs::remove_all(dir_->path() / "O");
  }
  std::printf("fault injection: %d of %d writers failed cleanly on a full disk (%s)\n", ok, run,
              tmpfs ? "a full tmpfs" : "RLIMIT_FSIZE");
}

// Each writer into a read-only folder (a tmpfs mounted read-only): refused, naming the path
// and the cause.
TEST_F(FaultInjection, EveryWriterIntoAReadOnlyFolderNamesThePath) {
  ASSERT_TRUE(setup_ok_);
  if (!HaveMountNamespace()) GTEST_SKIP() << "no private mount namespace here";
  const fs::path mnt = dir_->path() / "mnt";
  fs::create_directories(mnt);
  const std::vector<Writer> writers = Writers();
  int ok = 0;
  for (const Writer& w : writers) {
    SCOPED_TRACE(w.what);
    const test::CommandResult res = InTmpfs(mnt, "ro,size=64k", "", Expand(w.args, "mnt"));
    EXPECT_NE(res.exit_code, 0) << res.output;
    const std::string line = LineWith(res.output, "Read-only file system");
    EXPECT_NE(line.find(mnt.string()), std::string::npos) << res.output;
    ok += res.exit_code != 0 && line.find(mnt.string()) != std::string::npos;
  }
  std::printf("fault injection: %d of %zu writers refused a read-only folder by name\n", ok,
              writers.size());
}

// `fit` killed with SIGKILL at ten instants drawn by a fixed-seed generator (fractions of an
// uninterrupted run's time), each resumed: fits.json equals the uninterrupted run's to 1e-9
// and fits.csv byte for byte (the checkpoint holds the state the next frame's fit starts
// from). A failure names the instants.
TEST_F(FaultInjection, FitKilledAtTenRandomInstantsAndResumedEqualsAnUninterruptedRun) {
  ASSERT_TRUE(setup_ok_);
  const std::string args =
      Expand(std::string(kFit) + "--end 12 --one-way --temporal 0 --checkpoint-every 1 -o ");
  const fs::path ref = dir_->path() / "R" / "fits.json";
  const auto t0 = std::chrono::steady_clock::now();
  ASSERT_EQ(test::RunCli(args + ref.string()).exit_code, 0);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const KinematicSeries expected = KinematicSeries::Load(ref);
  fs::path ref_csv = ref;
  ref_csv.replace_extension(".csv");
  std::mt19937 rng(31);
  std::uniform_real_distribution<double> fraction(0.02, 0.98);
  std::vector<double> instants(10);
  std::string listed = "kills at fractions of the uninterrupted " + std::to_string(seconds) + " s:";
  for (double& at : instants) {
    at = fraction(rng);
    listed += ' ';
    listed += std::to_string(at);
  }
  SCOPED_TRACE(listed);
  int mid_run = 0;
  for (size_t i = 0; i < instants.size(); ++i) {
    SCOPED_TRACE("kill " + std::to_string(i) + " at " + std::to_string(instants[i]));
    const fs::path out = dir_->path() / ("kill" + std::to_string(i)) / "fits.json";
    const bool killed = test::RunAndKillAfter(
        std::string(WINGBEAT_CLI) + " " + args + out.string(), instants[i] * seconds);
    mid_run += killed && fs::exists(out) && !Json(out).at("resume").at("complete").get<bool>();
    const test::CommandResult res = test::RunCli(args + out.string() + " --resume");
    ASSERT_EQ(res.exit_code, 0) << res.output;
    EXPECT_LT(test::MaxKinematicsDifference(KinematicSeries::Load(out), expected), 1e-9);
    fs::path csv = out;
    csv.replace_extension(".csv");
    EXPECT_EQ(FileDigest(csv), FileDigest(ref_csv));
  }
  std::printf("fault injection: %d of %zu kills left a checkpoint mid-run; all resumed to 1e-9\n",
              mid_run, instants.size());
}

}  // namespace
}  // namespace wingbeat
