// --help and the settings tables (sim/setting_spec.h): every option of plan,
// train, eval and bound spelled like a key of its command's table shows that
// key's help text, admissible values and default; no option spells a key
// another way; the spellings the commands had before are refused naming the
// new one (exit 2).
#include <gtest/gtest.h>

#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "sim/settings.h"
#include "sps/api.h"
#include "tests/workers/e2e_util.h"
#include "workers/cli/cli.h"
#include "workers/cli/cli_settings.h"

namespace {

using tom::SettingSpec;
using tom::SettingType;

// A command and the table its settings options come from.
struct Command {
  const char* name;
  const std::vector<SettingSpec>& table;
};

std::vector<Command> commands() {
  return {{"plan", tom::sim::settings_table()},
          {"train", tom::sps::settings_table()},
          {"eval", tom::sps::settings_table()},
          {"bound", tom::sps::settings_table()}};
}

CLI::App& app() {
  static CLI::App* a = [] {
    auto* x = new CLI::App("tomsweep");
    tom::workers::add_sim_commands(*x);
    tom::workers::add_sps_commands(*x);
    return x;
  }();
  return *a;
}

std::string key_of(const std::string& long_name) {
  std::string k = long_name;
  for (char& c : k)
    if (c == '-') c = '_';
  return k;
}

std::vector<std::string> words(const std::string& key) {
  std::vector<std::string> out;
  std::stringstream s(key);
  for (std::string w; std::getline(s, w, '_');) out.push_back(w);
  return out;
}

bool starts_with(const std::string& s, const std::string& prefix) {
  return s.compare(0, prefix.size(), prefix) == 0;
}

bool ends_with(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() &&
         s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

// True if `a` abbreviates `b`: the same first letter, the rest in order.
bool abbreviates(const std::string& a, const std::string& b) {
  if (a.empty() || b.empty() || a[0] != b[0]) return false;
  size_t at = 0;
  for (char c : a) {
    at = b.find(c, at);
    if (at == std::string::npos) return false;
    ++at;
  }
  return true;
}

// The key of `table` that option name `n` (underscores) spells another way,
// or "": a former spelling (val_maps), an abbreviation word by word (sims,
// val_fraction), the key qualified by a prefix (view_radius), or a negation
// not of the key's own name (no_final for include_final).
std::string other_spelling_of(const std::string& n, const std::vector<SettingSpec>& table) {
  for (const SettingSpec& s : table) {
    const std::string k = s.name;
    if (n == k || (s.type == SettingType::kBool && n == "no_" + k)) return "";
  }
  for (const SettingSpec& s : table) {
    const std::string k = s.name;
    for (const std::string& old : s.old_names)
      if (n == old) return k;
    const std::vector<std::string> a = words(n), b = words(k);
    bool short_form = a.size() == b.size();
    for (size_t i = 0; short_form && i < a.size(); ++i) short_form = abbreviates(a[i], b[i]);
    if (short_form || ends_with(n, "_" + k)) return k;
    if (s.type == SettingType::kBool && starts_with(n, "no_")) {
      const std::string rest = n.substr(3);
      if (ends_with(k, "_" + rest) || starts_with(k, rest + "_")) return k;
    }
  }
  return "";
}

// The entry of `help` that describes the option named `name`: its line and
// the description CLI11 puts on the next line after a long name.
std::string help_line(const std::string& help, const std::string& name) {
  std::stringstream s(help);
  std::string found;
  for (std::string line; std::getline(s, line);) {
    const size_t at = line.find_first_not_of(' ');
    if (!found.empty()) {
      if (at == std::string::npos || line[at] == '-') break;
      found += " " + line.substr(at);
      continue;
    }
    if (at == std::string::npos || line.compare(at, name.size(), name) != 0) continue;
    const size_t end = at + name.size();
    if (end == line.size() || line[end] == ' ' || line[end] == ',' || line[end] == '=')
      found = line;
  }
  return found;
}

TEST(CliHelp, TheRuleForOtherSpellingsCatchesTheOldOptionNamesAndSparesTheOthers) {
  const auto& sim = tom::sim::settings_table();
  const auto& sps = tom::sps::settings_table();
  EXPECT_EQ(other_spelling_of("sims", sim), "simulations");
  EXPECT_EQ(other_spelling_of("view_radius", sim), "radius");
  EXPECT_EQ(other_spelling_of("val_maps", sps), "validation_maps");
  EXPECT_EQ(other_spelling_of("val_fraction", sps), "validation_fraction");
  EXPECT_EQ(other_spelling_of("no_final", sps), "include_final");
  EXPECT_EQ(other_spelling_of("reg_reduction", sps), "reduction");
  for (const char* fine : {"maps", "seed", "threads", "split", "other", "output"})
    EXPECT_EQ(other_spelling_of(fine, sim), "") << fine;
  for (const char* fine : {"data", "checkpoint", "model", "conditions", "phases", "simulations",
                           "no_include_final", "no_symmetry", "include_final", "max_epochs"})
    EXPECT_EQ(other_spelling_of(fine, sps), "") << fine;
}

TEST(CliHelp, EveryOptionNamedAfterATableKeyShowsTheTablesHelpValuesAndDefault) {
  for (const Command& c : commands()) {
    const CLI::App* cmd = app().get_subcommand(c.name);
    const std::string help = cmd->help();
    for (const CLI::Option* o : cmd->get_options()) {
      if (o->get_group().empty()) continue;  // a retired spelling, hidden
      for (const std::string& lname : o->get_lnames()) {
        const SettingSpec* s = tom::find_setting(c.table, key_of(lname));
        if (!s) continue;
        const std::string line = help_line(help, "--" + lname);
        ASSERT_FALSE(line.empty()) << c.name << " --help has no line for --" << lname << "\n"
                                   << help;
        EXPECT_NE(line.find(s->help), std::string::npos) << c.name << ": " << line;
        EXPECT_NE(line.find(tom::setting_domain_text(*s, false)), std::string::npos)
            << c.name << ": " << line;
        if (s->fallback.is_null()) continue;
        const std::string def = tom::workers::option_value_text(s->fallback);
        const std::string shown = s->type == SettingType::kBool ? "default: " + def : "=" + def;
        EXPECT_NE(line.find(shown), std::string::npos) << c.name << ": " << line;
      }
    }
  }
}

TEST(CliHelp, NoOptionSpellsATableKeyAnotherWay) {
  for (const Command& c : commands()) {
    for (const CLI::Option* o : app().get_subcommand(c.name)->get_options()) {
      if (o->get_group().empty()) continue;
      for (const std::string& lname : o->get_lnames())
        EXPECT_EQ(other_spelling_of(key_of(lname), c.table), "")
            << c.name << " --" << lname << " spells a key of its settings table another way";
    }
  }
}

// The keys each command takes from its table, so that dropping one fails.
TEST(CliHelp, EachCommandOffersTheKeysOfItsTableItUses) {
  auto offered = [](const char* name, const std::vector<SettingSpec>& table) {
    std::set<std::string> keys;
    for (const CLI::Option* o : app().get_subcommand(name)->get_options())
      for (const std::string& lname : o->get_lnames())
        if (!o->get_group().empty() && tom::find_setting(table, key_of(lname)))
          keys.insert(key_of(lname));
    return keys;
  };
  std::set<std::string> sim_fields, sps_all;
  for (const SettingSpec& s : tom::sim::settings_table())
    if (std::string(s.name) != "test_maps") sim_fields.insert(s.name);  // a campaign's, not a field
  for (const SettingSpec& s : tom::sps::settings_table()) sps_all.insert(s.name);
  EXPECT_EQ(offered("plan", tom::sim::settings_table()), sim_fields);
  EXPECT_EQ(offered("train", tom::sps::settings_table()), sps_all);
  // eval: the placement seed, threads and the test-side readings.
  EXPECT_EQ(offered("eval", tom::sps::settings_table()),
            (std::set<std::string>{"seed", "threads", "visible", "rest"}));
  std::set<std::string> bound = {"window", "include_final", "min_history", "distractors", "seed"};
  for (const std::string& k : tom::sps::reading_keys()) bound.insert(k);
  EXPECT_EQ(offered("bound", tom::sps::settings_table()), bound);
}

TEST(CliHelp, DefaultsReadAsACommandLineWouldGiveThem) {
  const std::string plan = app().get_subcommand("plan")->help();
  EXPECT_NE(help_line(plan, "--step-cap").find("=60"), std::string::npos) << plan;
  EXPECT_NE(help_line(plan, "--rollout").find("=toward-sample"), std::string::npos) << plan;
  EXPECT_NE(help_line(plan, "--simulations").find("=250"), std::string::npos) << plan;
  const std::string train = app().get_subcommand("train")->help();
  EXPECT_NE(help_line(train, "--milestones").find("=30,60,80,160"), std::string::npos) << train;
  EXPECT_NE(help_line(train, "--symmetry").find("default: true"), std::string::npos) << train;
  EXPECT_NE(help_line(train, "--window").find("integer in [1, 100]"), std::string::npos) << train;
}

TEST(CliHelp, FormerOptionSpellingsExitTwoNamingTheNewOne) {
  struct Case {
    std::string args, says;
  } cases[] = {
      {"plan --maps 1 --seed 1 --sims 25 -o x.tsds", "--sims is now --simulations"},
      {"plan --maps 1 --seed 1 --size 7 -o x.tsds", "--size is now --width and --height"},
      {"plan --maps 1 --seed 1 --view-radius 1 -o x.tsds", "--view-radius is now --radius"},
      {"train --data x.tsds --val-maps 1 -o r.json", "--val-maps is now --validation-maps"},
      {"train --data x.tsds --val-fraction 0.2 -o r.json",
       "--val-fraction is now --validation-fraction"},
      {"train --data x.tsds --no-final -o r.json", "--no-final is now --no-include-final"},
      {"bound --data x.tsds --no-final -o b.json", "--no-final is now --no-include-final"},
  };
  for (const Case& c : cases) {
    std::string out;
    EXPECT_EQ(tom::e2e::sh("cd " + testing::TempDir() + " && " + tom::e2e::kTomsweep + " " + c.args,
                           &out),
              2)
        << c.args << "\n"
        << out;
    EXPECT_NE(out.find(c.says), std::string::npos) << c.args << "\n" << out;
  }
}

TEST(CliHelp, ASettingsOptionOfTheWrongTypeExitsTwoNamingTheOption) {
  std::string out;
  EXPECT_EQ(tom::e2e::sh(tom::e2e::kTomsweep + " train --data x.tsds --batch many -o r.json", &out),
            2)
      << out;
  EXPECT_NE(out.find("--batch: expected an integer in decimal digits, got 'many'"),
            std::string::npos)
      << out;
  EXPECT_EQ(
      tom::e2e::sh(tom::e2e::kTomsweep + " plan --maps 1 --seed 1 --detection high -o x", &out), 2)
      << out;
  EXPECT_NE(out.find("--detection: expected a number, got 'high'"), std::string::npos) << out;
}

}  // namespace
