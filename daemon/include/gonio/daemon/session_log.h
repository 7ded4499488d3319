// The session log: one CSV row per published measurement (config key
// session_log), for latency and accuracy benchmarks. Appends across
// restarts; the header is written only into a new file.
#pragma once

#include <cstdint>
#include <cstdio>
#include <memory>
#include <string>

#include "gonio/bus/measurement.h"
#include "gonio/io/result.h"

namespace gonio::daemon {

class SessionLog {
 public:
  static const char* header();  // the column names, with the newline
  // One row (with the newline); t_published_mono_ns is when the buses got it.
  static std::string formatRow(const bus::Measurement& m, std::int64_t t_published_mono_ns);

  // The message names the file and the system's reason.
  static io::Result<std::unique_ptr<SessionLog>> open(const std::string& path);
  ~SessionLog();
  SessionLog(const SessionLog&) = delete;
  SessionLog& operator=(const SessionLog&) = delete;

  // Buffered (stdio): rows reach the file at the latest when the log closes.
  void write(const bus::Measurement& m, std::int64_t t_published_mono_ns);
  void flush();

 private:
  explicit SessionLog(std::FILE* f) : f_(f) {}
  std::FILE* f_;
};

}  // namespace gonio::daemon
