// CandumpLogWriter: the line format canplayer and cantools read, file errors
// as values, flushing per line, rotation at the size bound.
#include "gonio/bus/can/candump_log.h"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include "gonio/bus/can/encoder.h"

namespace gonio::bus::can {
namespace {

std::string tempDir() {
  char tmpl[] = "/tmp/gonio-can-test.XXXXXX";
  const char* d = mkdtemp(tmpl);
  return d ? d : "/tmp";
}

std::string slurp(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

CanFrame frame(std::uint32_t id, bool ext, std::initializer_list<std::uint8_t> bytes) {
  CanFrame f;
  f.id = id;
  f.extended = ext;
  for (std::uint8_t b : bytes) f.data[f.dlc++] = b;
  return f;
}

TEST(CandumpLog, FormatsStandardAndExtendedIdsLikeCandump) {
  EXPECT_EQ(CandumpLogWriter::formatLine(frame(0x121, false, {0x01, 0x02, 0xAB}),
                                         1'700'000'000'123'456'789, "can0"),
            "(1700000000.123456) can0 121#0102AB\n");
  EXPECT_EQ(CandumpLogWriter::formatLine(frame(0x121, true, {0xFF}), 5'000'001'000, "vcan0"),
            "(0000000005.000001) vcan0 00000121#FF\n");
  EXPECT_EQ(CandumpLogWriter::formatLine(frame(0x7, false, {}), 0, "can0"),
            "(0000000000.000000) can0 007#\n");
}

TEST(CandumpLog, WritesEveryLineImmediately) {
  const std::string dir = tempDir();
  CandumpLogConfig c;
  c.path = dir + "/out.log";
  std::int64_t t = 1'700'000'000'000'000'000;
  std::string err;
  auto w = CandumpLogWriter::open(c, &err, [&] { return t += 1000; });
  ASSERT_TRUE(w) << err;
  const CanEncoder enc(CanEncoderConfig{});
  Measurement m;
  m.valid = true;
  m.rate_valid = true;  // a known standstill: rate 0, all-zero bytes
  m.status = kStatusOk;
  m.angle_deg = 1.5;
  for (const CanFrame& f : enc.encode(m)) EXPECT_EQ(w->write(f), WriteResult::kOk);
  // Read while the writer is still open: nothing may sit in a process buffer.
  const std::string text = slurp(c.path);
  EXPECT_EQ(text,
            "(1700000000.000001) can0 120#983A000001000000\n"
            "(1700000000.000002) can0 121#0000000000000000\n"
            "(1700000000.000003) can0 122#0000000000000000\n"
            "(1700000000.000004) can0 123#FFFF000000000000\n");  // no rate sigma given: unknown
  EXPECT_EQ(w->counters().frames_written, 4u);
  EXPECT_EQ(w->counters().write_errors, 0u);
}

TEST(CandumpLog, ACrashLosesNoWrittenLine) {
  const std::string dir = tempDir();
  CandumpLogConfig c;
  c.path = dir + "/crash.log";
  c.sync_interval_ms = 0;  // the page cache alone must keep the lines
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    std::string err;
    auto w = CandumpLogWriter::open(c, &err);
    if (!w) _exit(2);
    for (int i = 0; i < 100; ++i) w->write(frame(0x120, false, {static_cast<std::uint8_t>(i)}));
    std::abort();  // no destructor, no flush
  }
  int status = 0;
  waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFSIGNALED(status)) << "the child should have crashed";
  std::istringstream in(slurp(c.path));
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    char want[16];
    std::snprintf(want, sizeof want, "#%02X", n);
    EXPECT_NE(line.find(std::string("120") + want), std::string::npos) << line;
    ++n;
  }
  EXPECT_EQ(n, 100);
}

TEST(CandumpLog, AppendsByDefaultAndTruncatesOnRequest) {
  const std::string dir = tempDir();
  CandumpLogConfig c;
  c.path = dir + "/a.log";
  std::string err;
  auto clock = [] { return std::int64_t{0}; };
  for (int run = 0; run < 2; ++run) {
    auto w = CandumpLogWriter::open(c, &err, clock);
    ASSERT_TRUE(w) << err;
    w->write(frame(0x1, false, {0x01}));
  }
  EXPECT_EQ(slurp(c.path),
            "(0000000000.000000) can0 001#01\n"
            "(0000000000.000000) can0 001#01\n");
  c.append = false;
  auto w = CandumpLogWriter::open(c, &err, clock);
  ASSERT_TRUE(w) << err;
  w->write(frame(0x2, false, {}));
  EXPECT_EQ(slurp(c.path), "(0000000000.000000) can0 002#\n");
}

TEST(CandumpLog, UnopenableFileIsAClearError) {
  CandumpLogConfig c;
  c.path = "/nonexistent-dir/gonio/out.log";
  std::string err;
  EXPECT_EQ(CandumpLogWriter::open(c, &err), nullptr);
  EXPECT_NE(err.find("cannot open candump log '/nonexistent-dir/gonio/out.log'"), std::string::npos)
      << err;
  EXPECT_NE(err.find("No such file or directory"), std::string::npos) << err;

  c.path = tempDir();  // a directory
  EXPECT_EQ(CandumpLogWriter::open(c, &err), nullptr);
  EXPECT_NE(err.find("Is a directory"), std::string::npos) << err;
}

TEST(CandumpLog, WriteFailureIsCountedNotFatal) {
  if (access("/dev/full", W_OK) != 0) GTEST_SKIP() << "no /dev/full";
  CandumpLogConfig c;
  c.path = "/dev/full";
  c.max_bytes = 0;
  std::string err;
  auto w = CandumpLogWriter::open(c, &err);
  ASSERT_TRUE(w) << err;
  EXPECT_EQ(w->write(frame(0x1, false, {1})), WriteResult::kError);
  EXPECT_EQ(w->counters().write_errors, 1u);
  EXPECT_NE(w->error().find("No space left on device"), std::string::npos) << w->error();
}

TEST(CandumpLog, RotatesAtTheSizeBound) {
  const std::string dir = tempDir();
  CandumpLogConfig c;
  c.path = dir + "/r.log";
  c.max_bytes = 4096;
  std::string err;
  auto w = CandumpLogWriter::open(c, &err, [] { return std::int64_t{0}; });
  ASSERT_TRUE(w) << err;
  const CanFrame f = frame(0x120, false, {1, 2, 3, 4, 5, 6, 7, 8});
  const std::size_t line = CandumpLogWriter::formatLine(f, 0, "can0").size();  // 46 bytes
  const std::size_t per_file = 4096 / line;
  for (std::size_t i = 0; i < per_file + 3; ++i) ASSERT_EQ(w->write(f), WriteResult::kOk);
  struct stat st {};
  ASSERT_EQ(stat((c.path + ".1").c_str(), &st), 0) << "no rotated file";
  EXPECT_EQ(static_cast<std::size_t>(st.st_size), per_file * line);
  ASSERT_EQ(stat(c.path.c_str(), &st), 0);
  EXPECT_EQ(static_cast<std::size_t>(st.st_size), 3 * line);
  EXPECT_EQ(w->counters().frames_written, per_file + 3);
}

TEST(CandumpLogConfig, ExplainsWhatIsWrong) {
  CandumpLogConfig c;
  EXPECT_NE(c.validate().find("path is empty"), std::string::npos);
  c.path = "x.log";
  EXPECT_EQ(c.validate(), "");
  c.interface = "can 0";
  EXPECT_NE(c.validate().find("interface \"can 0\""), std::string::npos);
  c.interface = "can0";
  c.max_bytes = 10;
  EXPECT_NE(c.validate().find("max_bytes is 10"), std::string::npos);
}

}  // namespace
}  // namespace gonio::bus::can
