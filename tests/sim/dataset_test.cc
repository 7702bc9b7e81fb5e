#include "sim/dataset.h"

#include <gtest/gtest.h>

#include <limits>
#include <tuple>
#include <vector>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>

#include <nlohmann/json.hpp>

#include "sim/base/error.h"
#include "sim/base/rng.h"
#include "sim/episode_stats.h"
#include "tests/crash_child.h"
#include "tests/support/files.h"

namespace tom::sim {
namespace {

DatasetSettings small() {
  DatasetSettings s;
  s.maps = 3;
  s.trajectories = 4;
  s.seed = 12;
  return s;
}

// A path in this process's own scratch folder.
std::string temp_path(const std::string& name) {
  static const std::string dir = test::fresh_dir("dataset_test");
  return dir + "/" + name;
}

TEST(Dataset, HoldsMapsTimesTrajectoriesInMapOrder) {
  DatasetSettings s = small();
  s.simulations = {250, 25};
  Dataset d = generate_dataset(s, 1);
  ASSERT_EQ(d.maps.size(), 3u);
  ASSERT_EQ(d.trajectories.size(), 24u);
  EXPECT_EQ(d.trajectories[0].map, 0u);
  EXPECT_EQ(d.trajectories[0].simulations, 250u);
  EXPECT_EQ(d.trajectories[4].simulations, 25u);
  EXPECT_EQ(d.trajectories[23].map, 2u);
  // Actors of both simulation counts face the same start and target.
  EXPECT_EQ(d.trajectories[0].target, d.trajectories[4].target);
  EXPECT_EQ(d.trajectories[0].positions.front(), d.trajectories[4].positions.front());
}

TEST(Dataset, SameSeedGivesTheSameBytesForOneAndTwoThreads) {
  DatasetSettings s = small();
  s.maps = 4;
  EXPECT_EQ(encode_dataset(generate_dataset(s, 1)), encode_dataset(generate_dataset(s, 2)));
}

TEST(Dataset, MapSetsNestAndTestMapsDifferFromTrainMaps) {
  DatasetSettings a = small(), b = small();
  b.maps = 5;
  Dataset da = generate_dataset(a, 1), db = generate_dataset(b, 1);
  for (int i = 0; i < a.maps; ++i) EXPECT_EQ(da.maps[i].walls(), db.maps[i].walls());
  DatasetSettings t = small();
  t.split = Split::kTest;
  Dataset dt = generate_dataset(t, 1);
  for (int i = 0; i < t.maps; ++i) EXPECT_NE(map_seed(t, i), map_seed(a, i));
  EXPECT_NE(dt.maps[0].walls(), da.maps[0].walls());
}

TEST(Dataset, RoundTripsThroughAFile) {
  Dataset d = generate_dataset(small(), 2);
  const std::string path = temp_path("roundtrip.tsds");
  write_dataset(d, path);
  Dataset r = read_dataset(path);
  EXPECT_EQ(encode_dataset(r), encode_dataset(d));
  EXPECT_EQ(settings_to_json(r.settings), settings_to_json(d.settings));
  ASSERT_EQ(r.trajectories.size(), d.trajectories.size());
  EXPECT_EQ(r.trajectories[5].beliefs, d.trajectories[5].beliefs);
  std::remove(path.c_str());
}

TEST(Dataset, OtherAgentDatasetsStoreNoBeliefs) {
  DatasetSettings s = small();
  s.own = false;
  Dataset d = generate_dataset(s, 1);
  EXPECT_FALSE(d.has_beliefs());
  for (const auto& t : d.trajectories) EXPECT_TRUE(t.beliefs.empty());
  std::vector<uint8_t> bytes = encode_dataset(d);
  Dataset r = decode_dataset(bytes.data(), bytes.size(), "mem");
  EXPECT_FALSE(r.has_beliefs());
}

TEST(Dataset, EveryTruncationIsRefused) {
  DatasetSettings s = small();
  s.maps = 1;
  s.trajectories = 2;
  std::vector<uint8_t> bytes = encode_dataset(generate_dataset(s, 1));
  for (size_t n = 0; n < bytes.size(); ++n)
    EXPECT_THROW(decode_dataset(bytes.data(), n, "cut"), InputError) << "length " << n;
}

TEST(Dataset, EveryFlippedByteIsRefused) {
  DatasetSettings s = small();
  s.maps = 1;
  s.trajectories = 2;
  std::vector<uint8_t> bytes = encode_dataset(generate_dataset(s, 1));
  Rng rng(1);
  for (size_t i = 0; i < bytes.size(); ++i) {
    std::vector<uint8_t> bad = bytes;
    bad[i] ^= static_cast<uint8_t>(1u + rng.below(255));
    EXPECT_THROW(decode_dataset(bad.data(), bad.size(), "flip"), InputError) << "byte " << i;
  }
}

TEST(Dataset, WrongVersionIsRefusedByName) {
  std::vector<uint8_t> bytes = encode_dataset(generate_dataset(small(), 1));
  bytes[8] = 99;
  try {
    decode_dataset(bytes.data(), bytes.size(), "v99.tsds");
    FAIL() << "accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("version 99"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("v99.tsds"), std::string::npos) << e.what();
  }
}

TEST(Dataset, MissingAndUnwritableFilesGiveInputErrors) {
  EXPECT_THROW(read_dataset("/nonexistent/dir/x.tsds"), InputError);
  EXPECT_THROW(write_dataset(generate_dataset(small(), 1), "/nonexistent/dir/x.tsds"), InputError);
  const std::string junk = temp_path("junk.tsds");
  std::ofstream(junk) << "hello";
  EXPECT_THROW(read_dataset(junk), InputError);
  std::remove(junk.c_str());
}

TEST(Dataset, AWriteThatFailsAfterTheFileIsOpenIsAnIoErrorNotBadInput) {
  // A folder (not empty) where the file should go: the temporary file is
  // written, its rename fails, as after a full disk.
  const std::string path = temp_path("occupied.tsds");
  std::remove((path + "/x").c_str());
  std::remove(path.c_str());
  ASSERT_EQ(std::system(("mkdir -p '" + path + "' && touch '" + path + "/x'").c_str()), 0);
  EXPECT_THROW(write_dataset(generate_dataset(small(), 1), path), IoError);
  std::remove((path + "/x").c_str());
  std::remove(path.c_str());
}

// Run as a child by the test below: writes another dataset over ARG and is
// killed after the temporary file is written and fsynced, before the rename.
TEST(DatasetCrash, ChildOverwritesTheFile) {
  const std::string path = crash_test::child_arg();
  if (path.empty()) GTEST_SKIP() << "run as a child by KilledBetweenWriteAndRename";
  DatasetSettings s = small();
  s.seed = 13;
  crash_test::pause_before_rename_of(path);
  write_dataset(generate_dataset(s, 1), path);
  FAIL() << "the write was not paused before its rename";
}

TEST(DatasetCrash, KilledBetweenWriteAndRenameLeavesTheOldFileIntact) {
  const std::string dir = temp_path("crash");
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const std::string path = dir + "/d.tsds";
  const Dataset old = generate_dataset(small(), 1);
  write_dataset(old, path);
  ASSERT_TRUE(crash_test::run_child_and_kill_before_rename("DatasetCrash.ChildOverwritesTheFile",
                                                           path, dir + ".log"))
      << "see " << dir << ".log";
  EXPECT_EQ(encode_dataset(read_dataset(path)), encode_dataset(old));
  // The child got as far as a whole, synced temporary file: the new dataset.
  DatasetSettings s = small();
  s.seed = 13;
  std::vector<std::string> left;
  for (const auto& e : std::filesystem::directory_iterator(dir))
    if (e.path() != path) left.push_back(e.path().string());
  ASSERT_EQ(left.size(), 1u);
  EXPECT_EQ(encode_dataset(read_dataset(left[0])), encode_dataset(generate_dataset(s, 1)));
  std::filesystem::remove_all(dir);
}

TEST(Dataset, SettingsJsonRejectsUnknownKeysAndWrongTypes) {
  nlohmann::json j = settings_to_json(small());
  EXPECT_EQ(settings_to_json(settings_from_json(j, "x")), j);
  nlohmann::json bad = j;
  bad["planner"]["depht"] = 3;
  EXPECT_THROW(settings_from_json(bad, "x"), InputError);
  bad = j;
  bad["maps"] = "three";
  EXPECT_THROW(settings_from_json(bad, "x"), InputError);
  bad = j;
  bad["planner"]["rollout"] = "greedy";
  EXPECT_THROW(settings_from_json(bad, "x"), InputError);
}

TEST(Dataset, SettingsJsonOutsideTheTablesRangesIsRefusedNamingTheKey) {
  const nlohmann::json j = settings_to_json(small());
  for (const auto& [section, key, value] :
       std::vector<std::tuple<std::string, std::string, nlohmann::json>>{
           {"episode", "step_cap", -5},
           {"view", "radius", 1000000000},
           {"planner", "discount", 2.5},
           {"map", "width", 2}}) {
    nlohmann::json bad = j;
    bad[section][key] = value;
    try {
      settings_from_json(bad, "header");
      ADD_FAILURE() << section << "." << key << " = " << value << " was accepted";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("key '" + key + "' must be"), std::string::npos)
          << e.what();
    }
  }
}

// Bytes that carry a correct checksum but values no writer makes.
TEST(Dataset, ValuesNoWriterMakesAreRefusedEvenUnderACorrectChecksum) {
  DatasetSettings s = small();
  s.maps = 1;
  s.trajectories = 2;
  const Dataset good = generate_dataset(s, 1);
  ASSERT_TRUE(good.has_beliefs());
  auto refused = [](const Dataset& d) {
    const std::vector<uint8_t> bytes = encode_dataset(d);
    try {
      decode_dataset(bytes.data(), bytes.size(), "crafted");
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("(accepted)");
  };
  Dataset d = good;
  d.trajectories[1].seen[0] = 7;
  EXPECT_NE(refused(d).find("trajectory 1 has a seen flag of 7"), std::string::npos) << refused(d);
  d = good;
  d.trajectories[0].beliefs[3] = std::numeric_limits<float>::quiet_NaN();
  EXPECT_NE(refused(d).find("not a probability"), std::string::npos) << refused(d);
  d = good;
  d.trajectories[0].beliefs[3] = -5;
  EXPECT_NE(refused(d).find("not a probability"), std::string::npos) << refused(d);
  d = good;
  d.trajectories[0].simulations = 999;
  EXPECT_NE(refused(d).find("999 simulations, a count the header does not list"), std::string::npos)
      << refused(d);
  d = good;
  d.settings.map.width = good.maps[0].width() + 2;
  EXPECT_NE(refused(d).find("the header says"), std::string::npos) << refused(d);
  d = good;
  d.settings.episode.step_cap = 1;
  EXPECT_NE(refused(d).find("past the header's step cap of 1"), std::string::npos) << refused(d);
}

// `bytes` with its header JSON changed by `edit` and the checksum recomputed,
// as a forger who knows the format would write it.
std::vector<uint8_t> with_header(const std::vector<uint8_t>& bytes,
                                 const std::function<void(nlohmann::json&)>& edit) {
  uint64_t hlen = 0;
  std::memcpy(&hlen, bytes.data() + 12, 8);
  nlohmann::json h = nlohmann::json::parse(bytes.begin() + 20, bytes.begin() + 20 + hlen);
  edit(h);
  const std::string text = h.dump(2);
  std::vector<uint8_t> out(bytes.begin(), bytes.begin() + 12);
  const uint64_t n = text.size();
  out.insert(out.end(), reinterpret_cast<const uint8_t*>(&n),
             reinterpret_cast<const uint8_t*>(&n) + 8);
  out.insert(out.end(), text.begin(), text.end());
  out.insert(out.end(), bytes.begin() + 20 + static_cast<long>(hlen), bytes.end() - 8);
  const uint64_t sum = fnv1a64(out.data(), out.size());
  out.insert(out.end(), reinterpret_cast<const uint8_t*>(&sum),
             reinterpret_cast<const uint8_t*>(&sum) + 8);
  return out;
}

TEST(Dataset, AHeaderThatContradictsItsBodyIsRefusedNamingTheFieldUnderACorrectChecksum) {
  const std::vector<uint8_t> good = encode_dataset(generate_dataset(small(), 1));
  auto refused = [&](const std::function<void(nlohmann::json&)>& edit) {
    const std::vector<uint8_t> bytes = with_header(good, edit);
    try {
      decode_dataset(bytes.data(), bytes.size(), "forged.tsds");
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("(accepted)");
  };
  EXPECT_EQ(refused([](nlohmann::json&) {}), "(accepted)");  // the rewrite itself is sound
  const std::vector<std::pair<std::function<void(nlohmann::json&)>, std::string>> cases = {
      {[](nlohmann::json& h) { h["maps"] = 1000000; },
       "header field 'maps' says 1000000, the body holds 3 maps"},
      {[](nlohmann::json& h) { h["maps"] = 10000000; },
       "header field 'maps' is 10000000, not an integer in [0, 1000000]"},
      {[](nlohmann::json& h) { h["trajectories"] = -5; },
       "header field 'trajectories' is -5, not an integer"},
      {[](nlohmann::json& h) { h["trajectories"] = 13; },
       "header field 'trajectories' says 13, the body holds 12 trajectories"},
      {[](nlohmann::json& h) { h["cells"] = 7; }, "header field 'cells' says 7"},
      {[](nlohmann::json& h) { h["has_beliefs"] = false; }, "header field 'has_beliefs' is false"},
      {[](nlohmann::json& h) { h["format"] = "other"; }, "header field 'format' is \"other\""},
      {[](nlohmann::json& h) { h["version"] = 9; }, "header field 'version' is 9"},
      {[](nlohmann::json& h) { h.erase("cells"); }, "header field 'cells' is missing"},
      {[](nlohmann::json& h) { h["extra"] = 1; }, "header has an unknown field 'extra'"},
      {[](nlohmann::json& h) { h["settings"]["trajectories"] = -5; },
       "trajectories per map must be >= 1 (got -5)"},
      {[](nlohmann::json& h) { h["settings"]["trajectories"] = 5; },
       "header field 'settings.trajectories' says 15, the body holds 12"},
      {[](nlohmann::json& h) {
         h["settings"]["simulations"] = {250, 40};
       },
       "header field 'settings.trajectories' says 24, the body holds 12"},
  };
  for (const auto& [edit, want] : cases) {
    const std::string got = refused(edit);
    EXPECT_NE(got.find("forged.tsds: corrupt dataset: "), std::string::npos) << got;
    EXPECT_NE(got.find(want), std::string::npos) << want << "\n" << got;
  }
}

TEST(Dataset, ADeviceOrPipeIsRefusedInsteadOfReadToItsEnd) {
  EXPECT_THROW(read_dataset("/dev/zero"), InputError);
}

TEST(Dataset, BadSettingsAreRefused) {
  DatasetSettings s = small();
  s.simulations = {250, 250};
  EXPECT_THROW(validate(s), InputError);
  s = small();
  s.simulations = {0};
  EXPECT_THROW(validate(s), InputError);
  s = small();
  s.maps = 0;
  EXPECT_THROW(validate(s), InputError);
  s.maps = 1000001;
  EXPECT_THROW(validate(s), InputError);
}

TEST(DatasetStats, CountFailuresAtTheCapAndSplitBySimulationCount) {
  DatasetSettings s = small();
  s.simulations = {250, 25};
  s.episode.step_cap = 3;
  Dataset d = generate_dataset(s, 1);
  std::vector<EpisodeStats> st = episode_stats(d);
  ASSERT_EQ(st.size(), 3u);
  EXPECT_EQ(st[0].trajectories, 24);
  EXPECT_EQ(st[1].trajectories, 12);
  double sum = 0.0;
  for (const auto& t : d.trajectories) sum += t.reached ? t.steps() : 3;
  EXPECT_DOUBLE_EQ(st[0].mean_steps, sum / 24);
  EXPECT_LE(st[0].mean_steps, 3.0);
}

}  // namespace
}  // namespace tom::sim
