// Configuration of one camera, chosen by `backend` name. Every section has
// defaults and a validate() that says what is wrong in words. Paths are used as
// given: the daemon resolves relative paths against its config file's folder.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "gonio/camera/trajectory.h"
#include "gonio/vision/axis_model.h"
#include "gonio/vision/render.h"

namespace gonio::camera {

// Faults a test can inject into any file-backed camera. Times are seconds since
// start(); frame counts are frames delivered by next() (kOk).
struct FaultInjection {
  // Deliver nothing during [stall_at_s, stall_at_s + stall_for_s): next() waits
  // its whole timeout and returns kTimeout; frames resume afterwards. Frame times
  // that fall in the stall are lost (counted as missed), like a camera whose
  // link went down; frames captured before stall_at_s stay in the buffer.
  std::optional<double> stall_at_s;
  double stall_for_s = 0.0;
  // After this many delivered frames, next() returns kEnd (and keeps doing so).
  std::optional<std::uint64_t> end_after_frames;
  // After this many delivered frames, next() returns kError (and keeps doing so);
  // error() says it was injected.
  std::optional<std::uint64_t> error_after_frames;

  std::string validate() const;
};

// The live synthetic scene: the vision renderer driven by a trajectory.
struct SyntheticConfig {
  // The truth: camera, board and axis (as in an AxisCalibration).
  vision::CameraIntrinsics camera;
  vision::Target target;
  vision::AxisModel axis;
  vision::RenderOptions render;
  Trajectory trajectory;
  // What the angle's time is measured from:
  //   "start"  the camera's start() (angle = trajectory(t_capture - t_start));
  //   "epoch"  the Unix epoch (angle = trajectory(t_capture_wall_ns * 1e-9)), so
  //            another process can compute the truth from a frame's wall time.
  std::string time_origin = "start";
  // How frames are made (rendering 640x480 costs ~25-35 ms):
  //   "exact"  every frame rendered at the trajectory angle of its time
  //            (at most ~30-40 fps; slower frame times are missed);
  //   "grid"   the angle is rounded to a multiple of grid_step_deg and the render
  //            cached (least recently used, at most cache_frames images);
  //            truth_angle_deg is the rounded angle, which was rendered exactly;
  //   "ring"   ring_frames images rendered in start() (on up to 4 threads) at the angles
  //            trajectory(i * period / ring_frames), then served in order,
  //            cycling; the angle follows the frame count, not the time. With
  //            as_fast_as_possible this is the >= 500 fps benchmark source.
  std::string mode = "exact";
  double grid_step_deg = 0.01;
  int cache_frames = 256;
  int ring_frames = 64;

  std::string validate() const;
};

// An Aravis (GigE Vision / USB3 Vision) camera; built only WITH_ARAVIS.
// Zero / negative values leave the camera's own setting.
struct AravisConfig {
  // Device id ("Vendor-Model-Serial"), serial, or IP address / host name. An
  // address is opened directly (no discovery broadcast); an id or serial makes
  // Aravis broadcast a discovery on every interface. Empty: the first camera.
  std::string device;
  // Mono8 | Mono10 | Mono12 | Mono16 (reduced to 8 bit) | BayerRG8 | BayerGR8 |
  // BayerGB8 | BayerBG8 (converted to grey).
  std::string pixel_format = "Mono8";
  int offset_x = 0, offset_y = 0, width = 0, height = 0;  // region; 0 width/height: leave
  double exposure_us = 0;                                 // > 0: set
  double gain = -1;                                       // >= 0: set
  double frame_rate = 0;                                  // > 0: set (free running)
  // What starts a frame: "free" (free running at frame_rate), "software" (the
  // backend fires TriggerSoftware each time next() wants a frame), or an input
  // line the camera names ("Line0", "Line1", ...: a hardware trigger, rising edge).
  std::string trigger = "free";
  // GigE Vision only. packet_size 0: negotiated (arv_camera_gv_auto_packet_size:
  // the largest the path passes, on cameras that fire test packets; else the
  // camera's own); > 0: set, bytes. socket_buffer_bytes: the stream socket's
  // receive buffer, 0: four frames; the kernel caps it at net.core.rmem_max
  // (Debian: 208 KiB; a 640x480 frame is 300 KiB). packet_resend: ask the
  // camera again for lost packets.
  int packet_size = 0;
  int socket_buffer_bytes = 0;
  bool packet_resend = true;
  // Aravis' packet-socket receiver (AF_PACKET ring, with CAP_NET_RAW): less CPU
  // at high data rates, but it hands packets over in blocks, up to 5 ms late.
  // false: an ordinary UDP socket, each packet as it comes (the latency goal).
  bool packet_socket = false;
  // Aravis' stream thread (it receives the packets): "normal", "high" (nice
  // -10) or "realtime" (SCHED_RR 10); both need CAP_SYS_NICE or rtkit, else the
  // thread stays normal.
  std::string stream_priority = "normal";
  int buffers = 8;             // stream buffer pool depth
  int lost_after_ms = 3000;    // no frame this long while streaming: the camera is lost
  int reopen_every_ms = 1000;  // while lost, next() tries to reopen at most this often

  std::string validate() const;
};

// A V4L2 capture device (USB/UVC, CSI); built only WITH_V4L2. Zero / negative
// values leave the device's own setting.
struct V4l2Config {
  std::string device = "/dev/video0";  // the capture node
  // GREY | Y10 | Y12 | Y16 (reduced to 8 bit) | YUYV (its Y plane) | MJPG
  // (decoded to grey); empty: the first of these the device offers, in that order.
  std::string pixel_format;
  int width = 0, height = 0;  // 0: the device's current size
  double frame_rate = 0;      // > 0: set (VIDIOC_S_PARM)
  // > 0: set (V4L2_CID_EXPOSURE_ABSOLUTE, in 100 us steps), auto exposure off
  double exposure_us = 0;
  int gain = -1;               // >= 0: set (V4L2_CID_GAIN, the device's units), auto gain off
  int buffers = 4;             // mmap buffers asked of the driver (it may grant more or fewer)
  int lost_after_ms = 3000;    // no frame this long while streaming: the device is lost
  int reopen_every_ms = 1000;  // while lost, next() tries to reopen at most this often

  std::string validate() const;
};

// A libcamera camera (Raspberry Pi-class CSI sensors, vimc in the tests); built
// only WITH_LIBCAMERA. Zero values leave the camera's own setting.
struct LibcameraConfig {
  std::string device;  // libcamera's camera id (`gonio cameras`); empty: the first
  // The stream's role, which picks libcamera's defaults: viewfinder | video | still.
  std::string role = "viewfinder";
  // One of pixelFormats() (libcamera's names; each is converted to grey), or
  // empty: the first of them, in that order, that the camera offers.
  std::string pixel_format;
  int width = 0, height = 0;   // 0: the role's default size (the camera may adjust it)
  double exposure_us = 0;      // > 0: auto exposure off, this exposure time
  double gain = 0;             // > 0: this analogue gain (1 = none)
  double frame_rate = 0;       // > 0: a fixed frame duration of 1 / frame_rate
  int buffers = 0;             // 0: libcamera's count for the role; else 1 to 64
  int lost_after_ms = 3000;    // no frame this long while streaming: the camera is lost
  int reopen_every_ms = 1000;  // while lost, next() tries to reopen at most this often

  // The pixel formats the backend converts to grey, in the order of preference.
  static const std::vector<std::string>& pixelFormats();
  std::string validate() const;
};

// Bounds on what a config may ask for (memory for cached/ring images).
inline constexpr std::uint64_t kMaxSyntheticImageBytes = 1ull << 30;  // 1 GiB
inline constexpr int kMaxBufferFrames = 64;

struct CameraConfig {
  std::string id = "cam0";  // copied into every Frame::camera_id
  // "folder" | "video" | "synthetic" | "aravis" | "v4l2" | "libcamera"
  std::string backend = "synthetic";
  // folder: a folder of PNG/JPEG images (.png, .jpg, .jpeg, any case), played
  // in byte-wise name order; video: a video file cv::VideoCapture can read.
  std::string path;
  // Pacing: frame k is due at t_start + k / fps (monotonic clock, no drift).
  double fps = 30.0;
  bool as_fast_as_possible = false;  // ignore fps; the source never drops frames
  bool loop = true;                  // false: play once, then kEnd (folder, video)
  // Captured frames waiting for next(); a paced source drops the oldest when a
  // slow consumer lets more than this pile up (like a driver's buffer queue).
  int buffer_frames = 2;
  // folder: an undecodable file is kError naming it (false), or skipped and
  // counted in CameraStats::files_skipped (true).
  bool skip_unreadable_files = false;
  SyntheticConfig synthetic;
  AravisConfig aravis;
  V4l2Config v4l2;
  LibcameraConfig libcamera;
  FaultInjection faults;

  // Empty when valid, otherwise every problem found, in words ("; " separated).
  std::string validate() const;
};

}  // namespace gonio::camera
