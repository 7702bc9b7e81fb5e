// TrainSettings validation and JSON.
#include <gtest/gtest.h>

#include "sim/base/error.h"
#include "sps/api.h"

namespace tom::sps {
namespace {

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(TrainSettings, RoundTripsThroughJsonWithEveryField) {
  TrainSettings s;
  s.arch = Arch::kNobel;
  s.lr = 0.00075;
  s.seed = 123456789012345ULL;
  s.milestones = {5, 9};
  s.reduction = RegReduction::kLayerMean;
  s.distractors = DistractorRule::kAnyFree;
  s.validation_maps = 4;
  s.dropout = 0.25;
  const nlohmann::json j = s;
  EXPECT_EQ(j.at("arch"), "nobel");
  EXPECT_EQ(j.at("reduction"), "layer-mean");
  EXPECT_EQ(j.at("distractors"), "any-free");
  TrainSettings back = j.get<TrainSettings>();
  EXPECT_EQ(nlohmann::json(back), j);
  EXPECT_EQ(back.seed, s.seed);
}

TEST(TrainSettings, FromJsonKeepsDefaultsForMissingKeys) {
  const TrainSettings s = nlohmann::json{{"lr", 0.001}}.get<TrainSettings>();
  EXPECT_EQ(s.lr, 0.001);
  EXPECT_EQ(s.batch, 32);
  EXPECT_EQ(s.milestones, (std::vector<int>{30, 60, 80, 160}));
  EXPECT_EQ(s.gamma, 0.5);
}

TEST(TrainSettings, FromJsonNamesTheBadKey) {
  EXPECT_NE(error_of([] {
              nlohmann::json{{"learning_rate", 1}}.get<TrainSettings>();
            }).find("'learning_rate'"),
            std::string::npos);
  EXPECT_NE(error_of([] {
              nlohmann::json{{"batch", "big"}}.get<TrainSettings>();
            }).find("'batch'"),
            std::string::npos);
  EXPECT_NE(error_of([] {
              nlohmann::json{{"arch", "cnn"}}.get<TrainSettings>();
            }).find("'cnn'"),
            std::string::npos);
  EXPECT_NE(error_of([] {
              nlohmann::json{{"reduction", "max"}}.get<TrainSettings>();
            }).find("reduction"),
            std::string::npos);
}

TEST(TrainSettings, ValidateRefusesOutOfRangeValues) {
  auto bad = [](const std::function<void(TrainSettings&)>& edit) {
    TrainSettings s;
    edit(s);
    return error_of([&] { validate(s); });
  };
  EXPECT_EQ(bad([](TrainSettings&) {}), "");
  EXPECT_NE(bad([](TrainSettings& s) { s.lr = 0; }).find("lr"), std::string::npos);
  EXPECT_NE(bad([](TrainSettings& s) { s.lr = -1e-3; }).find("lr"), std::string::npos);
  EXPECT_NE(bad([](TrainSettings& s) { s.batch = 0; }).find("batch"), std::string::npos);
  EXPECT_NE(bad([](TrainSettings& s) {
              s.milestones = {30, 10};
            }).find("milestones"),
            std::string::npos);
  EXPECT_NE(bad([](TrainSettings& s) { s.l1 = -1; }).find("l1"), std::string::npos);
  EXPECT_NE(bad([](TrainSettings& s) { s.validation_fraction = 1.0; }).find("validation_fraction"),
            std::string::npos);
  EXPECT_NE(bad([](TrainSettings& s) { s.patience = 0; }).find("patience"), std::string::npos);
  EXPECT_NE(bad([](TrainSettings& s) { s.dropout = 0.95; }).find("dropout"), std::string::npos);
  EXPECT_NE(bad([](TrainSettings& s) { s.dropout = -0.1; }).find("dropout"), std::string::npos);
  EXPECT_NE(bad([](TrainSettings& s) { s.distractor_draws = 0; }).find("distractor_draws"),
            std::string::npos);
  EXPECT_NE(bad([](TrainSettings& s) { s.distractor_draws = 65; }).find("distractor_draws"),
            std::string::npos);
}

TEST(TrainSettings, SettingsSavedBeforeAKeyExistedNormaliseToTheSameSettingsNow) {
  TrainSettings s;
  s.lr = 0.0005;
  s.window = 7;
  const nlohmann::json now = s;
  // A checkpoint of a build before dropout, reg_action_head and
  // distractor_draws existed.
  nlohmann::json before = now;
  for (const char* k : {"dropout", "reg_action_head", "distractor_draws"}) before.erase(k);
  ASSERT_NE(before, now);
  EXPECT_EQ(normalized_settings(before), now);
  // A key set away from its default still differs.
  TrainSettings three = s;
  three.distractor_draws = 3;
  EXPECT_NE(normalized_settings(before), nlohmann::json(three));
  // A key this build does not know is refused, naming it.
  nlohmann::json later = now;
  later["curriculum"] = true;
  try {
    normalized_settings(later);
    ADD_FAILURE() << "an unknown key was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("curriculum"), std::string::npos) << e.what();
  }
}

TEST(TrainSettings, ThePaperPresetSetsSummedL1AndL2AndExcludesExplicitCoefficients) {
  TrainSettings s;
  from_json(nlohmann::json{{"reg_preset", "paper"}, {"lr", 0.001}}, s);
  EXPECT_DOUBLE_EQ(s.l1, 0.005);
  EXPECT_DOUBLE_EQ(s.l2, 0.001);
  EXPECT_EQ(s.reduction, RegReduction::kSum);
  EXPECT_DOUBLE_EQ(s.lr, 0.001);
  EXPECT_NE(error_of([] {
              TrainSettings t;
              from_json(nlohmann::json{{"reg_preset", "paper"}, {"l1", 0.1}}, t);
            }).find("'reg_preset'"),
            std::string::npos);
  EXPECT_NE(error_of([] {
              TrainSettings t;
              apply_reg_preset("strong", &t);
            }).find("'strong'"),
            std::string::npos);
}

TEST(TrainSettings, TheFidelityDefaultsAreAnyFreeDistractorsTheFinalStepAndAFiveStepWindow) {
  const TrainSettings s;
  EXPECT_TRUE(s.symmetry);
  EXPECT_DOUBLE_EQ(s.l1, 0.005);
  EXPECT_DOUBLE_EQ(s.l2, 0.001);
  TrainSettings light;
  apply_reg_preset("light", &light);
  EXPECT_DOUBLE_EQ(light.l1, 0.0005);
  EXPECT_DOUBLE_EQ(light.l2, 0.0001);
  EXPECT_EQ(s.distractors, DistractorRule::kAnyFree);
  EXPECT_TRUE(s.include_final);
  EXPECT_EQ(s.window, 5);
  TrainSettings w;
  w.window = 0;
  EXPECT_NE(error_of([&] { validate(w); }).find("window"), std::string::npos);
  w.window = 101;
  EXPECT_NE(error_of([&] { validate(w); }).find("window"), std::string::npos);
}

TEST(TrainSettings, ModelPathSitsNextToTheRunFile) {
  EXPECT_EQ(model_path_for("runs/a.json"), "runs/a.pt");
  EXPECT_EQ(model_path_for("runs/a"), "runs/a.pt");
}

}  // namespace
}  // namespace tom::sps
