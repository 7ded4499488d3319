// A camera given on the command line (`gonio capture --camera SPEC`):
//
//   BACKEND[:key=value,key=value,...]
//
// e.g. `aravis:device=192.168.1.20,pixel_format=Mono8,exposure_us=2000`,
// `v4l2:device=/dev/video0`, `folder:path=DIR,loop=false`,
// `synthetic:scene=FILE,trajectory.kind=steps,trajectory.step_angles_deg=[0,10,20]`.
// The keys are those of goniod.yaml's camera block: `device` under backend
// aravis is camera.aravis.device, `fps` is camera.fps (the keys common to every
// backend), `trajectory.kind` under synthetic is camera.synthetic.trajectory.kind.
// A list is written in brackets ([0,10,20]). Unknown keys, keys given twice and
// values of the wrong type are errors naming the key; what a value means is
// checked by CameraConfig::validate() (makeCamera).
#pragma once

#include <string>
#include <vector>

#include "gonio/camera/camera_config.h"

namespace gonio::camera {

struct CameraSpec {
  CameraConfig config;
  // synthetic: the scene file (an axis calibration file: camera, board, axis)
  // the renderer draws; the caller loads it into config.synthetic (the camera
  // library does not read calibration files). Empty: not given.
  std::string scene;
};

// False with *why (may be null) naming what is wrong.
bool parseCameraSpec(const std::string& text, CameraSpec* spec, std::string* why);

// A key a spec takes: as written in the spec, where it is in goniod.yaml
// (under `camera`), and what its value must be ("a number", ...).
struct CameraSpecKey {
  std::string key;        // e.g. device
  std::string yaml_path;  // e.g. aravis.device
  std::string type;
};

// The keys a spec for `backend` accepts (the backend's own keys, then the
// common ones), in table order.
std::vector<CameraSpecKey> cameraSpecKeys(const std::string& backend);

}  // namespace gonio::camera
