// Subcommand registration for the tomsweep CLI. Each add_*_commands() adds its
// subcommands to `app`; their callbacks run the command inside App::parse and
// report bad input by throwing tom::InputError (exit 2 in main).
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

// Throws InputError unless 0 <= domain <= 231 (Cyclone's port formula).
void check_domain(long domain);

// train, eval (sps/).
void add_sps_commands(CLI::App& app);

// report (coordinator/): tables, plots and index.html from results.csv.
void add_report_commands(CLI::App& app);

// status, jobs (coordinator/): a campaign's ledger summary, a campaign's job list.
void add_status_commands(CLI::App& app);

}  // namespace tom::workers
