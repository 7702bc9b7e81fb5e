// Option helpers shared by the orchestrator's commands (declared in cli.h).
#include <cstdlib>
#include <filesystem>

#include "sim/error.h"
#include "workers/cli.h"
#include "workers/dds.h"

namespace tom::workers {

std::string dds_config(const std::string& choice) {
  if (choice == "auto") return std::getenv("CYCLONEDDS_URI") ? std::string() : dds::local_config();
  if (choice.empty()) return {};
  if (choice == "local") return dds::local_config();
  if (!std::filesystem::exists(choice))
    throw InputError("--dds-config: no such file '" + choice + "'");
  return dds::config_file(choice);
}

void check_domain(long domain) {
  if (domain < 0 || domain > 231)
    throw InputError("--domain must be in 0..231 (got " + std::to_string(domain) + ")");
}

}  // namespace tom::workers
