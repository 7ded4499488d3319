// FolderCamera as fast as possible: frames per second through next(), PNG decode
// and the grey conversion included (the capture thread decodes while the caller
// takes frames). Four uniform PNGs (two grey, two colour) of WxH, played in a loop,
// as tests/camera/folder_camera_test.cpp plays them; uniform images decode faster
// than photographs, so this is the camera's overhead more than PNG decoding.
//   folder_camera_bench [--benchmark_repetitions=5]
#include <benchmark/benchmark.h>
#include <stdlib.h>

#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <string>

#include "gonio/camera/factory.h"

namespace {

namespace fs = std::filesystem;
using namespace gonio::camera;

// A fresh folder of `n` uniform PNGs of w x h under the system's temp directory.
class PngFolder {
 public:
  PngFolder(int w, int h, int n) {
    std::string tmpl = (fs::temp_directory_path() / "gonio-folder-bench-XXXXXX").string();
    if (mkdtemp(tmpl.data()) == nullptr) return;
    path_ = tmpl;
    for (int i = 0; i < n; ++i) {
      const int g = 10 * i + 5;
      const cv::Mat m = i % 2 == 0 ? cv::Mat(h, w, CV_8UC1, cv::Scalar(g))
                                   : cv::Mat(h, w, CV_8UC3, cv::Scalar(g, g, g));
      if (!cv::imwrite(path_ + "/" + std::to_string(i) + ".png", m)) path_.clear();
    }
  }
  ~PngFolder() {
    std::error_code ec;
    if (!path_.empty()) fs::remove_all(path_, ec);
  }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

void BM_FolderCameraAsFastAsPossible(benchmark::State& state) {
  const int w = static_cast<int>(state.range(0)), h = w * 3 / 4;
  const PngFolder folder(w, h, 4);
  if (folder.path().empty()) return state.SkipWithError("cannot write the PNG folder");
  CameraConfig c;
  c.id = "folder0";
  c.backend = "folder";
  c.path = folder.path();
  c.as_fast_as_possible = true;
  auto cam = makeCamera(c);
  if (!cam || !cam->start()) return state.SkipWithError("the folder camera did not start");
  Frame f;
  for (auto _ : state) {
    if (cam->next(&f, std::chrono::milliseconds(1000)) != FrameStatus::kOk)
      return state.SkipWithError(("no frame: " + cam->error()).c_str());
    benchmark::DoNotOptimize(f.image.data);
  }
  state.counters["frames/s"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
  state.counters["dropped"] = static_cast<double>(cam->stats().frames_dropped);
}
BENCHMARK(BM_FolderCameraAsFastAsPossible)
    ->Arg(640)
    ->Arg(1280)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
