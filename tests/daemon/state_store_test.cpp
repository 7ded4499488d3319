#include "gonio/daemon/state_store.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <vector>

#include "temp_dir.h"

using gonio::daemon::AxisState;
using gonio::daemon::parseAxisState;
using gonio::daemon::StateStore;
using gonio::test::TempDir;
using gonio::test::writeText;
namespace fs = std::filesystem;

TEST(StateStore, SavedStateReadsBackExactly) {
  TempDir dir;
  const StateStore store(dir / "state");  // not there yet: save creates it
  AxisState s;
  s.tare_deg = -12.3456789012;
  s.direction = -1;
  s.enabled = false;
  ASSERT_TRUE(store.save("rudder", s).ok());
  EXPECT_EQ(store.path("rudder"), dir / "state/rudder.state.yaml");
  auto back = store.load("rudder", 1);
  ASSERT_TRUE(back.ok()) << back.error();
  EXPECT_EQ(back.value(), s);
  // The atomic writes leave the state file and goniod's copy, nothing else.
  std::vector<std::string> files;
  for (const auto& e : fs::directory_iterator(dir / "state"))
    files.push_back(e.path().filename().string());
  std::sort(files.begin(), files.end());
  EXPECT_EQ(files, (std::vector<std::string>{"rudder.state.yaml", "rudder.state.yaml.bak"}));
}

TEST(StateStore, SurvivesARestartAndTheLastSaveWins) {
  TempDir dir;
  AxisState first, second;
  first.tare_deg = 1.5;
  second.tare_deg = 179.25;
  second.direction = -1;
  ASSERT_TRUE(StateStore(dir.str()).save("flap", first).ok());
  ASSERT_TRUE(StateStore(dir.str()).save("flap", second).ok());
  const StateStore after_restart(dir.str());
  auto back = after_restart.load("flap", 1);
  ASSERT_TRUE(back.ok()) << back.error();
  EXPECT_EQ(back.value(), second);
  // Each axis has its own file.
  auto other = after_restart.load("rudder", -1);
  ASSERT_TRUE(other.ok());
  EXPECT_EQ(other->tare_deg, 0.0);
  EXPECT_EQ(other->direction, -1);
}

TEST(StateStore, NoFileGivesTheDefaultsWithTheConfiguredDirection) {
  TempDir dir;
  auto s = StateStore(dir.str()).load("rudder", -1);
  ASSERT_TRUE(s.ok()) << s.error();
  EXPECT_EQ(s->tare_deg, 0.0);
  EXPECT_EQ(s->direction, -1);
  EXPECT_TRUE(s->enabled);
}

TEST(StateStore, MissingKeysTakeTheirDefaults) {
  auto s = parseAxisState("tare_deg: 3.25\n", "x.state.yaml", -1);
  ASSERT_TRUE(s.ok()) << s.error();
  EXPECT_EQ(s->tare_deg, 3.25);
  EXPECT_EQ(s->direction, -1);
  EXPECT_TRUE(s->enabled);
}

TEST(StateStore, CorruptFileIsRefusedNamingFileKeyAndValue) {
  TempDir dir;
  const StateStore store(dir.str());
  struct Case {
    const char* text;
    std::vector<std::string> expect;  // in the message besides the path
  };
  const std::vector<Case> cases = {
      {"tare_deg: [1, 2\n", {"not valid YAML", "line"}},
      {"tare_deg: abc\ndirection: 1\n", {"tare_deg", "'abc'"}},
      {"tare_deg: .nan\n", {"tare_deg", "finite"}},
      {"tare_deg: 1\ndirection: 2\n", {"direction", "'2'", "1 or -1"}},
      {"enabled: maybe\n", {"enabled", "'maybe'"}},
      {"just words\n", {"not a mapping"}},
      // as strict as a Modbus write of the tare offset (|value| <= 360)
      {"tare_deg: 1e20\n", {"tare_deg", "'1e20'", "360"}},
      {"tare_deg: -360.5\n", {"tare_deg", "'-360.5'"}},
      // a misspelt key must not silently mean tare 0
      {"tare: 5\n", {"unknown key 'tare'"}},
      {"tare_deg: 5\ntare_deg: 6\n", {"tare_deg", "twice"}},
      {"", {"not a mapping"}},
  };
  for (const Case& c : cases) {
    writeText(store.path("rudder"), c.text);
    auto s = store.load("rudder", 1);
    ASSERT_FALSE(s.ok()) << "accepted: " << c.text;
    EXPECT_NE(s.error().find(store.path("rudder")), std::string::npos) << s.error();
    for (const std::string& e : c.expect)
      EXPECT_NE(s.error().find(e), std::string::npos) << "'" << e << "' not in: " << s.error();
  }
}

TEST(StateStore, UnwritableDirectoryIsAnErrorNamingTheFile) {
  TempDir dir;
  writeText(dir / "blocker", "a file where the state directory should be\n");
  const StateStore store(dir / "blocker");
  const auto st = store.save("rudder", AxisState{});
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.error().find("rudder.state.yaml"), std::string::npos) << st.error();
}

TEST(StateStore, FormattedTextParsesBackForManyValues) {
  for (double tare : {0.0, -0.000001, 123.456789012, -179.999999, 1e-9}) {
    for (int direction : {1, -1}) {
      AxisState s;
      s.tare_deg = tare;
      s.direction = direction;
      s.enabled = direction > 0;
      auto back = parseAxisState(gonio::daemon::formatAxisState(s), "t", 1);
      ASSERT_TRUE(back.ok()) << back.error();
      EXPECT_NEAR(back->tare_deg, tare, 1e-12 * std::max(1.0, std::abs(tare)));
      EXPECT_EQ(back->direction, direction);
      EXPECT_EQ(back->enabled, s.enabled);
    }
  }
}

TEST(StateStore, TheLimitsThemselvesAreAccepted) {
  for (const char* text : {"tare_deg: 360\n", "tare_deg: -360\n", "tare_deg: 0\n"}) {
    auto s = parseAxisState(text, "t", 1);
    EXPECT_TRUE(s.ok()) << text << ": " << s.error();
  }
}

TEST(StateStore, StartUpFallsBackToGoniodsOwnCopyOfARefusedFile) {
  TempDir dir;
  const StateStore store(dir.str());
  AxisState s;
  s.tare_deg = 7.25;
  s.direction = -1;
  ASSERT_TRUE(store.save("rudder", s).ok());
  writeText(store.path("rudder"), "tare_deg: 7.25\ndirection: 5\n");  // edited behind goniod
  const auto start = store.loadAtStart("rudder", 1);
  EXPECT_TRUE(start.trusted);
  EXPECT_EQ(start.state, s);
  EXPECT_NE(start.note.find("direction"), std::string::npos) << start.note;
  EXPECT_NE(start.note.find(store.backupPath("rudder")), std::string::npos) << start.note;
  // On reload only the state file counts: it is refused, not replaced by the copy.
  EXPECT_FALSE(store.load("rudder", 1).ok());
}

TEST(StateStore, StartUpWithNothingToTrustIsMarkedUntrusted) {
  TempDir dir;
  const StateStore store(dir.str());
  for (bool with_bad_backup : {false, true}) {
    writeText(store.path("rudder"), "tare_deg: 1e20\n");
    if (with_bad_backup) writeText(store.backupPath("rudder"), "enabled: maybe\n");
    const auto start = store.loadAtStart("rudder", -1);
    EXPECT_FALSE(start.trusted) << "backup " << with_bad_backup;
    EXPECT_EQ(start.state.tare_deg, 0.0);
    EXPECT_EQ(start.state.direction, -1);
    EXPECT_NE(start.note.find("tare_deg"), std::string::npos) << start.note;
    EXPECT_NE(start.note.find("no angle until"), std::string::npos) << start.note;
    if (with_bad_backup) {
      EXPECT_NE(start.note.find("enabled"), std::string::npos) << start.note;
    }
  }
}

TEST(StateStore, StartUpWithoutAnyFileIsTrustedDefaults) {
  TempDir dir;
  const auto start = StateStore(dir.str()).loadAtStart("rudder", -1);
  EXPECT_TRUE(start.trusted);
  EXPECT_TRUE(start.note.empty()) << start.note;
  EXPECT_EQ(start.state.direction, -1);
}
