// tomsweep: one CLI over the five libraries. Exit 0 on success, 2 on bad input
// (with a message that says what and where), 1 on a runtime failure.
#include <cstdio>
#include <exception>

#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include "sim/base/error.h"
#include "workers/cli/cli.h"
#include "workers/nodes/version.h"

int main(int argc, char** argv) {
  // Logs go to stderr: stdout carries results (tables, summaries) only.
  spdlog::set_default_logger(spdlog::stderr_color_mt("tomsweep"));
  CLI::App app{"tomsweep: distributed Theory-of-Mind experiment sweeps over DDS"};
  app.require_subcommand(1);
  app.set_version_flag("--version", tom::workers::version());
  tom::workers::add_sim_commands(app);
  tom::workers::add_run_commands(app);
  tom::workers::add_monitor_commands(app);
  tom::workers::add_topic_commands(app);
  tom::workers::add_sps_commands(app);
  tom::workers::add_report_commands(app);
  tom::workers::add_status_commands(app);
  tom::workers::add_adaptive_commands(app);
  tom::workers::check_number_options(app);
  try {
    tom::workers::check_list_items(app, argc, argv);
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);  // prints help or the parse error
    return rc == 0 ? 0 : 2;
  } catch (const tom::InputError& e) {
    std::fprintf(stderr, "tomsweep: error: %s\n", e.what());
    return 2;
  } catch (const tom::IoError& e) {
    std::fprintf(stderr, "tomsweep: I/O failure: %s\n", e.what());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "tomsweep: failure: %s\n", e.what());
    return 1;
  }
  return 0;
}
