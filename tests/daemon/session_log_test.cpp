#include "gonio/daemon/session_log.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <sstream>
#include <vector>

#include "temp_dir.h"

using gonio::bus::Measurement;
using gonio::daemon::SessionLog;
using gonio::test::readText;
using gonio::test::TempDir;

namespace {

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::stringstream in(s);
  for (std::string part; std::getline(in, part, sep);) out.push_back(part);
  return out;
}

Measurement sample(int axis, std::uint64_t sequence) {
  Measurement m;
  m.axis = axis;
  m.sequence = sequence;
  m.counter = static_cast<std::uint32_t>(sequence + 7);
  m.t_capture_wall_ns = 1'700'000'000'123'456'789;
  m.t_capture_mono_ns = 5'000'000'000;
  m.t_arrival_mono_ns = 5'001'000'000;
  m.t_result_mono_ns = 5'004'000'000;
  m.valid = true;
  m.rate_valid = true;
  m.angle_deg = -12.3456786;
  m.rate_deg_s = 0.5;
  m.rate_sigma_deg_s = 0.125;
  m.sigma_deg = 0.0021;
  m.points = 42;
  m.status = 1;
  m.truth_angle_deg = -12.345;
  return m;
}

}  // namespace

TEST(SessionLog, RowHasOneFieldPerColumnWithTheValues) {
  const auto columns = split(std::string(SessionLog::header()).substr(0, 1000), ',');
  const std::string row = SessionLog::formatRow(sample(1, 99), 5'005'000'000);
  ASSERT_EQ(row.back(), '\n');
  const auto fields = split(row.substr(0, row.size() - 1), ',');
  ASSERT_EQ(fields.size(), columns.size());
  auto field = [&](const std::string& name) {
    for (size_t i = 0; i < columns.size(); ++i)
      if (columns[i] == name || columns[i] == name + "\n") return fields[i];
    ADD_FAILURE() << "no column " << name;
    return std::string();
  };
  EXPECT_EQ(field("axis"), "1");
  EXPECT_EQ(field("sequence"), "99");
  EXPECT_EQ(field("counter"), "106");
  EXPECT_EQ(field("t_capture_wall_ns"), "1700000000123456789");
  EXPECT_EQ(field("t_published_mono_ns"), "5005000000");
  EXPECT_EQ(field("angle_deg"), "-12.345679");  // 6 decimals
  EXPECT_EQ(field("points"), "42");
  EXPECT_EQ(field("valid"), "1");
  EXPECT_EQ(field("rate_valid"), "1");
  EXPECT_EQ(field("rate_sigma_deg_s"), "0.125000");
}

TEST(SessionLog, NewFileGetsTheHeaderAndAReopenAppends) {
  TempDir dir;
  const std::string path = dir / "session.csv";
  {
    auto log = SessionLog::open(path);
    ASSERT_TRUE(log.ok()) << log.error();
    log.value()->write(sample(0, 1), 10);
    log.value()->write(sample(0, 2), 20);
  }
  {
    auto log = SessionLog::open(path);  // a restart: no second header
    ASSERT_TRUE(log.ok()) << log.error();
    log.value()->write(sample(1, 3), 30);
  }
  const auto lines = split(readText(path), '\n');
  ASSERT_EQ(lines.size(), 4u);
  EXPECT_EQ(lines[0] + "\n", SessionLog::header());
  EXPECT_EQ(lines[1] + "\n", SessionLog::formatRow(sample(0, 1), 10));
  EXPECT_EQ(lines[2] + "\n", SessionLog::formatRow(sample(0, 2), 20));
  EXPECT_EQ(lines[3] + "\n", SessionLog::formatRow(sample(1, 3), 30));
}

TEST(SessionLog, HugeValuesAreWrittenWhole) {
  Measurement m = sample(0, 1);
  m.angle_deg = 1e300;  // %f prints 301 digits: longer than the row buffer
  const std::string row = SessionLog::formatRow(m, 1);
  ASSERT_EQ(row.back(), '\n');
  const auto fields = split(row.substr(0, row.size() - 1), ',');
  ASSERT_EQ(fields.size(), split(SessionLog::header(), ',').size());
  EXPECT_EQ(std::strtod(fields[9].c_str(), nullptr), 1e300);  // angle_deg
  EXPECT_EQ(fields[fields.size() - 2], "1");                  // rate_valid, after it
  EXPECT_EQ(fields.back(), "0.125000");                       // rate_sigma_deg_s, last
  // And so does the log (its row buffer is too short for it).
  TempDir dir;
  {
    auto log = SessionLog::open(dir / "s.csv");
    ASSERT_TRUE(log.ok()) << log.error();
    log.value()->write(m, 1);
  }
  EXPECT_EQ(readText(dir / "s.csv"), std::string(SessionLog::header()) + row);
}

TEST(SessionLog, UnopenableFileIsNamedWithTheReason) {
  TempDir dir;
  const std::string path = dir / "no/such/dir/session.csv";
  auto log = SessionLog::open(path);
  ASSERT_FALSE(log.ok());
  EXPECT_NE(log.error().find(path), std::string::npos) << log.error();
  EXPECT_NE(log.error().find("cannot open the session log"), std::string::npos) << log.error();
  EXPECT_NE(log.error().find("No such file"), std::string::npos) << log.error();
}

// A reader (tail -f) sees whole rows only: nothing reaches the file until a
// flush or kFlushBytes, and then only complete lines, however many rows.
TEST(SessionLog, TheFileHoldsWholeRowsOnly) {
  TempDir dir;
  const std::string path = dir / "session.csv";
  auto log = SessionLog::open(path);
  ASSERT_TRUE(log.ok()) << log.error();
  const std::string row = SessionLog::formatRow(sample(0, 1), 10);
  const size_t header = std::string(SessionLog::header()).size();
  size_t flushed_by_size = 0;
  for (int i = 0; i < 2000; ++i) {
    log.value()->write(sample(0, 1), 10);
    const std::string text = readText(path);
    ASSERT_EQ((text.size() - header) % row.size(), 0u) << "half a row after " << i + 1 << " rows";
    if (text.size() > header) flushed_by_size = std::max(flushed_by_size, text.size() - header);
  }
  EXPECT_GE(flushed_by_size, SessionLog::kFlushBytes) << "rows were held back past the limit";
  log.value()->flush();
  EXPECT_EQ(readText(path).size(), header + 2000 * row.size());
}

// An older version's log (other columns) is set aside, not appended to.
TEST(SessionLog, ALogWithOtherColumnsIsSetAsideNotAppendedTo) {
  TempDir dir;
  const std::string path = dir / "session.csv";
  gonio::test::writeText(path, "axis,counter,angle_deg\n0,1,2.5\n");
  std::string note;
  {
    auto log = SessionLog::open(path, &note);
    ASSERT_TRUE(log.ok()) << log.error();
    log.value()->write(sample(0, 1), 10);
  }
  EXPECT_NE(note.find("kept as"), std::string::npos) << note;
  const auto lines = split(readText(path), '\n');
  ASSERT_EQ(lines.size(), 2u);
  EXPECT_EQ(lines[0] + "\n", SessionLog::header());
  int old = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir.str()))
    if (e.path().extension() == ".old") {
      ++old;
      EXPECT_EQ(readText(e.path().string()), "axis,counter,angle_deg\n0,1,2.5\n");
    }
  EXPECT_EQ(old, 1);
  // this version's own log is appended to as before
  note.clear();
  ASSERT_TRUE(SessionLog::open(path, &note).ok());
  EXPECT_TRUE(note.empty()) << note;
}
