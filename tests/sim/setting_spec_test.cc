// tom::check_setting: nullopt for an admissible value, else the one reason
// campaign files, dataset headers and the CLI show after the key's name.
#include "sim/setting_spec.h"

#include <gtest/gtest.h>

#include <cmath>
#include <optional>
#include <string>

namespace tom {
namespace {

using nlohmann::json;

SettingSpec int_in_1_to_100() {
  return setting("planner", "n", SettingType::kInt, "").range(1, 100);
}

TEST(CheckSetting, AnAdmissibleValueOfEachTypeHasNoProblem) {
  EXPECT_EQ(check_setting(int_in_1_to_100(), json(1)), std::nullopt);
  EXPECT_EQ(check_setting(int_in_1_to_100(), json(100)), std::nullopt);
  EXPECT_EQ(check_setting(setting("t", "f", SettingType::kFloat, "").range(0, 1, true), json(0.5)),
            std::nullopt);
  EXPECT_EQ(check_setting(setting("t", "b", SettingType::kBool, ""), json(false)), std::nullopt);
  EXPECT_EQ(check_setting(setting("t", "s", SettingType::kString, ""), json("")), std::nullopt);
  EXPECT_EQ(
      check_setting(setting("t", "c", SettingType::kString, "").one_of({"a", "b"}), json("b")),
      std::nullopt);
  EXPECT_EQ(
      check_setting(setting("t", "l", SettingType::kIntList, "").range(1, 9), json({1, 5, 9})),
      std::nullopt);
}

TEST(CheckSetting, AnIntegerIsAdmittedWhereANumberIsExpected) {
  EXPECT_EQ(check_setting(setting("t", "f", SettingType::kFloat, ""), json(3)), std::nullopt);
}

TEST(CheckSetting, AWrongTypeNamesTheExpectedAndTheGivenType) {
  EXPECT_EQ(check_setting(int_in_1_to_100(), json("7")), "expected an integer, got string");
  EXPECT_EQ(check_setting(int_in_1_to_100(), json(7.5)), "expected an integer, got number");
  EXPECT_EQ(check_setting(setting("t", "b", SettingType::kBool, ""), json(1)),
            "expected true or false, got an integer");
  EXPECT_EQ(check_setting(setting("t", "l", SettingType::kIntList, ""), json({1, 2.5})),
            "expected an array of integers, got array");
}

TEST(CheckSetting, AValueOutsideTheRangeNamesTheBoundAndTheValue) {
  EXPECT_EQ(check_setting(int_in_1_to_100(), json(0)), "must be >= 1, got 0");
  EXPECT_EQ(check_setting(int_in_1_to_100(), json(101)), "must be <= 100, got 101");
  const SettingSpec open = setting("t", "f", SettingType::kFloat, "").range(0, 1, true, true);
  EXPECT_EQ(check_setting(open, json(0)), "must be > 0, got 0");
  EXPECT_EQ(check_setting(open, json(1.0)), "must be < 1, got 1.0");
}

TEST(CheckSetting, ANonFiniteNumberIsRefusedEvenWithoutARange) {
  EXPECT_EQ(check_setting(setting("t", "f", SettingType::kFloat, ""), json(INFINITY)),
            "must be a finite number");
}

TEST(CheckSetting, AnUnknownChoiceListsTheValidOnes) {
  EXPECT_EQ(
      check_setting(setting("t", "c", SettingType::kString, "").one_of({"a", "b"}), json("x")),
      "unknown value \"x\" (valid: a, b)");
}

TEST(CheckSetting, AnIntegerListIsCheckedElementByElementAndMustIncrease) {
  const SettingSpec l = setting("t", "l", SettingType::kIntList, "").range(1, 9);
  EXPECT_EQ(check_setting(l, json({1, 10})), "must be <= 9, got 10");
  EXPECT_EQ(check_setting(l, json({2, 2})), "values must be strictly increasing");
  EXPECT_EQ(check_setting(l, json::array()), std::nullopt);
}

}  // namespace
}  // namespace tom
