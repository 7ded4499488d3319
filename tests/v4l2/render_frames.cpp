// Host side of the V4L2 VM test: renders the known-angle frames once, on the
// host (the VM is about 20x slower), into DIR: frame-K.pgm (8-bit grey) and
// frame-K.jpg (JPEG, quality 95, for the MJPEG path), and angles.txt with one
// "K angle_deg" line each. The scene is the vision tests' in-plane scene at
// full quality, as in the Aravis test.
//   v4l2_render_frames DIR
#include <cstdio>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <string>

#include "gonio/base/units.h"
#include "gonio/vision/render.h"
#include "synthetic.h"

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: v4l2_render_frames DIR\n");
    return 2;
  }
  const std::string dir = argv[1];
  const gonio::test::Scene s = gonio::test::inPlaneScene();
  std::ofstream angles(dir + "/angles.txt");
  const double kAngles[] = {-31.0, 7.25, 52.5};
  for (int k = 0; k < 3; ++k) {
    const cv::Mat image =
        gonio::vision::renderTarget(s.truth.camera, s.truth.target,
                                    s.truth.axis.camFromTarget(kAngles[k] * gonio::base::kDeg), {})
            .image;
    const std::string base = dir + "/frame-" + std::to_string(k);
    if (!cv::imwrite(base + ".pgm", image) ||
        !cv::imwrite(base + ".jpg", image, {cv::IMWRITE_JPEG_QUALITY, 95})) {
      std::fprintf(stderr, "v4l2_render_frames: cannot write %s.pgm/.jpg\n", base.c_str());
      return 1;
    }
    angles << k << " " << kAngles[k] << "\n";
  }
  return angles.good() ? 0 : 1;
}
