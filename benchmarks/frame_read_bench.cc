// Frames per second reading one camera in random order at the rig's 896 x 488: 8-bit PNG
// sequences (what most users export), Photron .mraw as 12-bit packed and 16-bit, and FFV1 video
// (written at a 250 fps playback rate: at 10 kHz the container time stamps collide, seeking
// becomes inexact and every read decodes forward; see VideoSource).
// Content is realistic for compression: bright background, ~2 DN noise and a few dark blobs.
// Files are written once to a temporary folder and stay in the page cache, so the figures are
// decode cost, not disk speed.

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <memory>
#include <numeric>
#include <random>

#include <benchmark/benchmark.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "core/image_sequence_source.h"
#include "core/photron.h"
#include "core/video_source.h"

namespace wingbeat {
namespace {

constexpr int kWidth = 896, kHeight = 488, kFrames = 120;

// A high-speed backlit scene in `max_value` units: background near 80 % with sensor noise,
// an insect body and two wings as dark ellipses moving between frames.
cv::Mat SceneFrame(int index, int max_value) {
  cv::Mat scene(kHeight, kWidth, CV_32F, cv::Scalar(0.8 * max_value));
  const double phase = index * 0.35;
  const cv::Point2f body(kWidth * 0.5f + 3.f * static_cast<float>(index % 7), kHeight * 0.5f);
  cv::ellipse(scene, body, cv::Size(90, 28), 15, 0, 360, cv::Scalar(0.15 * max_value), -1,
              cv::LINE_AA);
  for (int side : {-1, 1}) {
    const double angle = 90 + side * (50 + 40 * std::sin(phase));
    cv::ellipse(scene, body + cv::Point2f(0, static_cast<float>(side * 20)), cv::Size(150, 35),
                angle, 0, 360, cv::Scalar(0.45 * max_value), -1, cv::LINE_AA);
  }
  cv::GaussianBlur(scene, scene, cv::Size(0, 0), 1.5);
  cv::Mat noise(kHeight, kWidth, CV_32F);
  cv::randn(noise, 0, 2.0 * max_value / 255.0);  // ~2 DN at 8 bit, scaled for 12 bit
  scene += noise;
  cv::Mat out;
  scene.convertTo(out, max_value > 255 ? CV_16U : CV_8U);
  return out;
}

class Fixtures {
 public:
  Fixtures() : dir_(std::filesystem::temp_directory_path() /
                    ("wingbeat_frame_read_bench_" + std::to_string(std::random_device{}()))) {
    std::filesystem::create_directories(dir_ / "png8");
    cv::setRNGSeed(1);  // the same noise every run
    MrawWriterOptions o;
    o.width = kWidth;
    o.height = kHeight;
    o.frame_rate_hz = 10000;
    o.packing = MrawPacking::k12BitPacked;
    MrawWriter packed(dir_ / "packed12.mraw", o);
    o.packing = MrawPacking::k16Bit;
    o.side = EffectiveBitSide::kHigher;
    MrawWriter sixteen(dir_ / "higher16.mraw", o);
    cv::VideoWriter video((dir_ / "ffv1.mkv").string(), cv::CAP_FFMPEG,
                          cv::VideoWriter::fourcc('F', 'F', 'V', '1'), 250.0,
                          cv::Size(kWidth, kHeight), {cv::VIDEOWRITER_PROP_IS_COLOR, 0});
    for (int i = 0; i < kFrames; ++i) {
      const cv::Mat eight = SceneFrame(i, 255);
      char name[32];
      std::snprintf(name, sizeof(name), "frame_%06d.png", i);
      cv::imwrite((dir_ / "png8" / name).string(), eight);
      video.write(eight);
      const cv::Mat twelve = SceneFrame(i, 4095);
      packed.Append(twelve);
      sixteen.Append(twelve);
    }
    packed.Close();
    sixteen.Close();
    video.release();
    png_bytes_ = 0;
    for (const auto& f : std::filesystem::directory_iterator(dir_ / "png8"))
      png_bytes_ += static_cast<long long>(f.file_size());
  }
  ~Fixtures() {
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }
  const std::filesystem::path& dir() const { return dir_; }
  double MeanPngBytes() const { return static_cast<double>(png_bytes_) / kFrames; }

 private:
  std::filesystem::path dir_;
  long long png_bytes_ = 0;
};

const Fixtures& GetFixtures() {
  static Fixtures fixtures;
  return fixtures;
}

std::vector<int> RandomOrder() {
  std::vector<int> order(kFrames);
  std::iota(order.begin(), order.end(), 0);
  std::shuffle(order.begin(), order.end(), std::mt19937(42));
  return order;
}

void ReadRandomOrder(benchmark::State& state, FrameSource& source) {
  const std::vector<int> order = RandomOrder();
  size_t next = 0;
  for (auto _ : state) {
    cv::Mat frame = source.Read(order[next]);
    benchmark::DoNotOptimize(frame.data);
    next = (next + 1) % order.size();
  }
  state.SetItemsProcessed(state.iterations());  // items/s = frames/s
}

void BM_Png8Random(benchmark::State& state) {
  const Fixtures& f = GetFixtures();
  ImageSequenceOptions options;
  options.folder = f.dir() / "png8";
  ImageSequenceSource source(options);
  ReadRandomOrder(state, source);
  state.counters["png_kB"] = f.MeanPngBytes() / 1000;
}
BENCHMARK(BM_Png8Random)->Unit(benchmark::kMillisecond)->MinTime(2.0);

void BM_Mraw12PackedRandom(benchmark::State& state) {
  MrawSource source(GetFixtures().dir() / "packed12.mraw");
  ReadRandomOrder(state, source);
}
BENCHMARK(BM_Mraw12PackedRandom)->Unit(benchmark::kMillisecond)->MinTime(2.0);

void BM_Mraw16HigherRandom(benchmark::State& state) {
  MrawSource source(GetFixtures().dir() / "higher16.mraw");
  ReadRandomOrder(state, source);
}
BENCHMARK(BM_Mraw16HigherRandom)->Unit(benchmark::kMillisecond)->MinTime(2.0);

void BM_VideoFfv1Random(benchmark::State& state) {
  VideoSource source(GetFixtures().dir() / "ffv1.mkv");
  ReadRandomOrder(state, source);
}
BENCHMARK(BM_VideoFfv1Random)->Unit(benchmark::kMillisecond)->MinTime(2.0);

void BM_VideoFfv1Sequential(benchmark::State& state) {
  VideoSource source(GetFixtures().dir() / "ffv1.mkv");
  int next = 0;
  for (auto _ : state) {
    cv::Mat frame = source.Read(next);
    benchmark::DoNotOptimize(frame.data);
    next = (next + 1) % kFrames;
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_VideoFfv1Sequential)->Unit(benchmark::kMillisecond)->MinTime(2.0);

}  // namespace
}  // namespace wingbeat

BENCHMARK_MAIN();
