// The session log: one CSV row per published measurement (config key
// session_log), for latency and accuracy benchmarks. Appends across
// restarts; the header is written only into a new file. A file whose header
// is not this version's (other columns) is renamed aside, never appended to.
// Rows reach the file whole: a `tail -f` reader never sees half a line.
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

  // The message names the file and the system's reason. *note (may be
  // null) says what was done with an older file, empty if nothing.
  static io::Result<std::unique_ptr<SessionLog>> open(const std::string& path,
                                                      std::string* note = nullptr);
  ~SessionLog();
  SessionLog(const SessionLog&) = delete;
  SessionLog& operator=(const SessionLog&) = delete;

  // Buffered in whole rows: written when kFlushBytes have gathered, on
  // flush() and when the log closes.
  void write(const bus::Measurement& m, std::int64_t t_published_mono_ns);
  void flush();

  static constexpr std::size_t kFlushBytes = 64 * 1024;

 private:
  explicit SessionLog(int fd) : fd_(fd) { pending_.reserve(2 * kFlushBytes); }
  int fd_;
  std::string pending_;  // whole rows not yet written
};

}  // namespace gonio::daemon
