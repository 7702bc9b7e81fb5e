// The tomsweep CLI: one add_*_commands() per cli_*.cc file, each adding its
// subcommands to `app` (main.cc calls them all), and the option checks and
// helpers the commands share (cli_common.cc). The callbacks run the command
// inside App::parse and report bad input by throwing tom::InputError (exit 2
// in main).
#pragma once

#include <CLI/CLI.hpp>

namespace tom::workers {

// plan, inspect, render (sim/).
void add_sim_commands(CLI::App& app);

// run, coordinator, worker (the orchestrator).
void add_run_commands(CLI::App& app);

// monitor: a live view of a campaign from DDS.
void add_monitor_commands(CLI::App& app);

// topics, echo: generic DDS tools for any domain (built-in topics, type lookup).
void add_topic_commands(CLI::App& app);

// The participant configuration named by a --dds-config value: "auto"
// (CYCLONEDDS_URI if set, else the loopback configuration), "local" (loopback),
// "" (CYCLONEDDS_URI / Cyclone's default) or a path to a Cyclone XML file.
// Throws InputError for a missing file.
std::string dds_config(const std::string& choice);

// Adds to every option of `app` and its subcommands, by the type CLI11 parses
// it into: unsigned integers only as plain digits that fit 64 bits (CLI11
// wraps "-1" and saturates overflow), floating-point numbers only finite (a
// NaN passes every range check). Call once every subcommand is added.
void check_number_options(CLI::App& app);

// Throws InputError if a comma-list option of the subcommand named in argv
// gets an empty item ("5,,6", ",5", "5,", ""): CLI11 drops empty items, so
// "--simulations 5,,6" would run two counts without a word. Reads argv only.
void check_list_items(CLI::App& app, int argc, const char* const* argv);

// Fails early, before hours of work, unless `path` names a file this process
// can create or replace: InputError for an empty path, a folder, a place it
// cannot write and, for an output written to a temporary file and renamed
// into place (`by_rename`), anything that is not a regular file: the rename
// would replace a device or a pipe. Written in place, /dev/stdout is fine.
void check_writable(const std::string& path, bool by_rename = true);

// Creates folder `path` and its parents if missing; InputError naming `what`
// (an option, e.g. "--out") if it cannot, e.g. because a file is in the way.
void make_folder(const std::string& path, const std::string& what);

// Throws InputError unless 0 <= domain <= dds::kMaxDomain (Cyclone's port formula).
void check_domain(long domain);

// train, eval (sps/).
void add_sps_commands(CLI::App& app);

// report (coordinator/): tables, plots and index.html from results.csv.
void add_report_commands(CLI::App& app);

// status, jobs (coordinator/): a campaign's ledger summary, a campaign's job list.
void add_status_commands(CLI::App& app);

// tomsweep replay / simulate (cli_adaptive.cc): adaptive rules checked without training.
void add_adaptive_commands(CLI::App& app);

}  // namespace tom::workers
