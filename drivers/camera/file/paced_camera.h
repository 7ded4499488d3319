// Common machinery of the file-backed cameras: a capture thread that makes
// frames (decode, read, render) and "captures" them at their frame times into a
// bounded buffer, and next(), which takes the oldest buffered frame.
//
// Pacing: frame k is due at t_start + k / fps on the monotonic clock (no drift);
// the capture thread waits on a condition variable until then (stop() wakes it).
// A frame whose time is less than half a period past is still captured (late);
// if making a frame takes longer than that, the frame times it could not fill
// are skipped (CameraStats::frames_missed). A consumer that falls more
// than buffer_frames behind loses the oldest frames (frames_dropped), as with a
// live camera. With as_fast_as_possible there is no schedule: the thread makes
// the next frame as soon as the buffer has room, and nothing is ever dropped.
//
// Thread safety: one thread calls next(); stop() may be called from any thread
// (a next() waiting at the time returns kEnd). start()/stop() are not reentrant.
// next() before start(), or after a failed start(), is kError; after stop(), kEnd.
// Derived classes call stop() in their destructor (the thread calls make()).
#pragma once

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "gonio/camera/camera.h"
#include "gonio/camera/camera_config.h"

namespace gonio::camera {

class PacedCamera : public Camera {
 public:
  ~PacedCamera() override;
  bool start() final;
  void stop() final;
  FrameStatus next(Frame* frame, std::chrono::milliseconds timeout) final;
  std::string error() const final;
  CameraStats stats() const final;

 protected:
  explicit PacedCamera(const CameraConfig& config);

  // What a backend makes for one frame.
  struct Shot {
    cv::Mat image;  // CV_8UC1, width() x height(); the camera owns it from here
    double truth_angle_deg = std::numeric_limits<double>::quiet_NaN();
    // Set when the content belongs to a given instant (synthetic: the time the
    // angle was computed for): the frame is stamped with it. Otherwise the frame
    // is stamped with the clocks read when it is captured into the buffer.
    std::optional<std::int64_t> capture_mono_ns;
  };
  enum class Made { kFrame, kEnd, kError };

  // On the caller's thread, from start(): open the source, learn the image size.
  // False with *why naming the path and the problem.
  virtual bool open(std::string* why) = 0;
  // On the capture thread. `t_mono_ns` is the frame's due time (paced) or now
  // (as fast as possible): a source whose content depends on time uses it.
  // kError with *why (naming the file); kEnd when a source played once is done.
  virtual Made make(std::int64_t t_mono_ns, Shot* shot, std::string* why) = 0;
  // After the capture thread has stopped.
  virtual void close() {}
  // Undecodable files skipped so far (only read after the thread stopped or
  // under the camera's lock: backends bump it through noteSkippedFile()).
  void noteSkippedFile();

  const CameraConfig config_;
  std::int64_t start_mono_ns_ = 0;  // clocks read together in start()
  std::int64_t start_wall_ns_ = 0;

 private:
  struct Entry {
    FrameStatus status = FrameStatus::kOk;  // kOk: a frame; kEnd / kError: a marker
    Frame frame;
    std::string error;
  };
  struct Schedule;
  void captureLoop();
  // The next paced frame index from k, counting the frame times skipped (too late, or
  // in the stall) as missed. Lock held.
  std::int64_t nextPacedFrame(const Schedule& schedule, std::int64_t k);
  // As fast as possible: waits for buffer room and past any stall; sets *t to the frame's
  // time (now). False on stop. Lock held.
  bool waitForRoom(std::unique_lock<std::mutex>& lock, const Schedule& schedule, std::int64_t* t);
  // The buffer entry for a shot, stamped with its capture times.
  Entry stamped(Shot shot) const;
  // Waits until `t` (monotonic ns) or stop; false on stop. Lock held.
  bool waitUntil(std::unique_lock<std::mutex>& lock, std::int64_t t_mono_ns);
  void push(std::unique_lock<std::mutex>& lock, Entry entry);

  mutable std::mutex mutex_;
  std::condition_variable frame_ready_;   // capture thread -> next()
  std::condition_variable room_or_stop_;  // next()/stop() -> capture thread
  std::deque<Entry> buffer_;              // at most config_.buffer_frames frames + one marker
  bool running_ = false;
  bool started_ = false;  // start() succeeded once: next() after stop() is kEnd
  bool stopping_ = false;
  std::string error_;
  CameraStats stats_;
  std::thread thread_;
};

}  // namespace gonio::camera
