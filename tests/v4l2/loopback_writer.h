// A v4l2loopback writer for the VM test: one file descriptor that sets the
// OUTPUT format (VIDIOC_S_FMT) and then write()s frames, paced: v4l2loopback
// shares its 2 buffers between the writer and every reader with no lock, so a
// writer faster than the reader copies tears frames. It stays open until
// stop(): when the last user closes the node, v4l2loopback drops the format.
#pragma once

#include <errno.h>
#include <fcntl.h>
#include <linux/videodev2.h>
#include <sys/ioctl.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdint>
#include <cstring>
#include <string>
#include <thread>
#include <vector>

namespace gonio::test {

class LoopbackWriter {
 public:
  using Bytes = std::vector<unsigned char>;
  ~LoopbackWriter() { stop(); }

  // Opens `device`, sets fourcc at width x height, and writes `frames` in
  // order at `fps` (again from the first when `loop`; otherwise the last is
  // the end). False with *why if the node refuses.
  bool start(const std::string& device, std::uint32_t fourcc, int width, int height,
             std::vector<Bytes> frames, double fps, bool loop, std::string* why) {
    stop();
    fd_ = ::open(device.c_str(), O_RDWR | O_CLOEXEC);
    if (fd_ < 0) return fail("open " + device, why);
    v4l2_format f{};
    f.type = V4L2_BUF_TYPE_VIDEO_OUTPUT;
    f.fmt.pix.width = static_cast<std::uint32_t>(width);
    f.fmt.pix.height = static_cast<std::uint32_t>(height);
    f.fmt.pix.pixelformat = fourcc;
    f.fmt.pix.field = V4L2_FIELD_NONE;
    if (ioctl(fd_, VIDIOC_S_FMT, &f) != 0) return fail("VIDIOC_S_FMT (output)", why);
    // v4l2loopback 0.12.7 marks a file as its writer only on STREAMON, not on
    // write(); an unmarked writer that closes leaves the node (exclusive_caps)
    // neither output nor capture once a QUERYCAP has run, and every later
    // S_FMT fails with EINVAL. STREAMON without buffers marks it, write() works.
    int type = V4L2_BUF_TYPE_VIDEO_OUTPUT;
    if (ioctl(fd_, VIDIOC_STREAMON, &type) != 0) return fail("VIDIOC_STREAMON (output)", why);
    frames_ = std::move(frames);
    written_ = 0;
    running_ = true;
    // The first frame goes out before start() returns: only then does the
    // node (exclusive_caps=1) turn into a capture device.
    if (!writeOne(0)) return fail("write", why);
    thread_ = std::thread([this, fps, loop] { run(fps, loop); });
    return true;
  }
  void stop() {
    running_ = false;
    if (thread_.joinable()) thread_.join();
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
  }
  int written() const { return written_.load(); }
  bool failed() const { return failed_.load(); }

 private:
  bool fail(const std::string& what, std::string* why) {
    *why = what + ": " + std::strerror(errno);
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
    return false;
  }
  bool writeOne(std::size_t k) {
    const Bytes& b = frames_[k % frames_.size()];
    if (::write(fd_, b.data(), b.size()) != static_cast<ssize_t>(b.size())) return false;
    ++written_;
    return true;
  }
  void run(double fps, bool loop) {
    const auto t0 = std::chrono::steady_clock::now();
    const auto period = std::chrono::duration<double>(1.0 / fps);
    for (std::size_t k = 1; running_ && (loop || k < frames_.size()); ++k) {
      std::this_thread::sleep_until(
          t0 + std::chrono::duration_cast<std::chrono::steady_clock::duration>(period * k));
      if (running_ && !writeOne(k)) failed_ = true;
    }
  }

  int fd_ = -1;
  std::vector<Bytes> frames_;
  std::thread thread_;
  std::atomic<bool> running_{false}, failed_{false};
  std::atomic<int> written_{0};
};

}  // namespace gonio::test
