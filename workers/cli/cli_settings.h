// Command-line options that are keys of a settings table (sim/setting_spec.h):
// the table names each key once, so `tomsweep plan --help`, campaign files and
// docs/campaigns.md spell and explain a key the same way. A key's option is
// --<key> with '-' for '_' (a bool key: --<key> and --no-<key>); its help is the
// table's help text, admissible values and default.
#pragma once

#include <deque>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "sim/setting_spec.h"

namespace tom::workers {

// "--step-cap" for the key "step_cap".
std::string option_name(const std::string& key);

// A value as a command line gives it (and --help shows a default): 250, 0.5,
// true, toward-sample, 30,60,80,160.
std::string option_value_text(const nlohmann::json& v);

// The settings options of one command. Holds the parsed text of each option,
// so it must outlive the command's parse; not thread-safe.
class SettingOptions {
 public:
  // Adds the option of entry `name` of `table` to `cmd`. `note` (may be empty)
  // follows the table's help: what this command does with the key. `as_list`:
  // the option takes a comma list of values of the key's type (plan
  // --simulations). Throws std::logic_error if `table` has no such entry.
  CLI::Option* add(CLI::App* cmd, const std::vector<SettingSpec>& table, const std::string& name,
                   const std::string& note = "", bool as_list = false);

  // The options given on the command line, as {key: value} in the key's JSON
  // type (a list for an `as_list` option). Ranges are left to the library's
  // validate(). Throws InputError "--batch: expected an integer, got 'x'".
  nlohmann::json given() const;

  // The given value of `name`, else the table's default.
  nlohmann::json value(const std::string& name) const;

 private:
  struct Entry {
    const SettingSpec* spec = nullptr;
    CLI::Option* option = nullptr;
    std::vector<std::string> text;  // what the command line gave
    bool flag = false;              // a bool key
    bool on = false;                // a bool key's value, if given
    bool list = false;
  };
  std::deque<Entry> entries_;  // a deque: CLI11 holds references into it
};

// Adds a hidden option `old` to `cmd` (a former spelling) that refuses itself
// with InputError "<old> is now <now>", so a script using it exits 2 and says
// what to write instead. `takes_value`: the old option took an argument.
void retire_option(CLI::App* cmd, const std::string& old, const std::string& now, bool takes_value);

}  // namespace tom::workers
