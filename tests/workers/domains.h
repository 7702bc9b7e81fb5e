// The DDS domain ids of the tests and benchmarks, allocated here only: each
// file that joins a domain gets one range by name and indexes into it, and a
// compile-time check keeps the ranges apart, so two test files (or a test and
// a benchmark) never share a domain when ctest runs them side by side. Ids
// are 0..231 (Cyclone's port formula, workers/cli/cli.h check_domain), at most
// 230 for a participant with DDS Security (make-pki.sh's governance). A new test
// file adds a range here and to kAll; hand-run processes use ids no range
// holds.
#pragma once

#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>

namespace tom::test_domains {

// Domains first .. first + size - 1 of one file.
struct Range {
  const char* owner;  // the file that uses the range
  uint32_t first;
  uint32_t size;

  // The i-th id of the range: a compile error in a constant expression and
  // std::out_of_range otherwise when i is past the range.
  constexpr uint32_t operator[](uint32_t i) const {
    return i < size ? first + i : throw std::out_of_range("domain index past its range");
  }
  // The i-th id as a command-line argument ("--domain", r.arg(1)).
  std::string arg(uint32_t i = 0) const { return std::to_string((*this)[i]); }
};

inline constexpr Range kWorld{"tests/workers/world_test.cc", 23, 2};
inline constexpr Range kDdsDynamic{"tests/workers/dds_dynamic_test.cc", 40, 6};
inline constexpr Range kCReader{"tests/workers/c_reader_test.cc", 46, 1};
inline constexpr Range kTopics{"tests/workers/topics_test.cc", 47, 3};
inline constexpr Range kDashboard{"tests/workers/dashboard_test.cc", 50, 2};
inline constexpr Range kMonitor{"tests/workers/monitor_test.cc", 52, 3};
// The deployment guide's own domain (docs/deploy.md), inside network
// namespaces of that test only.
inline constexpr Range kDeployGuide{"tests/workers/deploy_guide_test.cc", 61, 1};
inline constexpr Range kReassign{"tests/workers/reassign_test.cc", 68, 2};
inline constexpr Range kSignals{"tests/workers/signals_test.cc", 70, 8};
inline constexpr Range kIntegrity{"tests/workers/integrity_test.cc", 80, 10};
inline constexpr Range kFaults{"tests/workers/faults_test.cc", 90, 5};
inline constexpr Range kHostileInput{"tests/workers/hostile_input_test.cc", 95, 1};
inline constexpr Range kWorkerInstances{"tests/workers/worker_instances_test.cc", 100, 1};
inline constexpr Range kMixedBuilds{"tests/workers/mixed_builds_test.cc", 101, 1};
inline constexpr Range kCliInput{"tests/workers/cli_input_test.cc", 102, 1};
inline constexpr Range kPoisonedDataset{"tests/workers/poisoned_dataset_test.cc", 103, 3};
inline constexpr Range kDiskFull{"tests/workers/disk_full_test.cc", 106, 2};
inline constexpr Range kCampaignEnd{"tests/workers/campaign_end_test.cc", 108, 1};
inline constexpr Range kAdaptive{"tests/workers/adaptive_test.cc", 140, 3};
inline constexpr Range kCoordinatorBench{"bench/workers_coordinator_bench.cc (default)", 120, 1};
inline constexpr Range kDds{"tests/workers/dds_test.cc", 150, 18};
inline constexpr Range kDdsConfig{"tests/workers/dds_config_test.cc", 175, 2};
inline constexpr Range kNetns{"tests/workers/netns_test.cc", 180, 6};
inline constexpr Range kSecurity{"tests/workers/security_test.cc", 186, 2};
inline constexpr Range kOrchestratorBench{"bench/workers_orchestrator_bench.cc", 200, 2};
inline constexpr Range kOrchestrator{"tests/workers/orchestrator_test.cc", 210, 6};
inline constexpr Range kInjection{"tests/workers/injection_test.cc", 216, 1};
inline constexpr Range kLeastPrivilege{"tests/workers/least_privilege_test.cc", 217, 11};
inline constexpr Range kSenders{"tests/workers/senders_test.cc", 228, 4};  // 230, 231 in the clear

inline constexpr Range kAll[] = {
    kWorld,           kDdsDynamic,   kCReader,           kTopics,       kDashboard,
    kMonitor,         kDeployGuide,  kReassign,          kSignals,      kIntegrity,
    kFaults,          kHostileInput, kCoordinatorBench,  kDds,          kDdsConfig,
    kNetns,           kSecurity,     kOrchestratorBench, kOrchestrator, kInjection,
    kLeastPrivilege,  kSenders,      kWorkerInstances,   kMixedBuilds,  kCliInput,
    kPoisonedDataset, kDiskFull,     kCampaignEnd, kAdaptive};

// True if no two of `ranges` share an id and every id is a valid domain.
template <size_t N>
constexpr bool ranges_apart(const Range (&ranges)[N]) {
  for (size_t i = 0; i < N; ++i) {
    if (ranges[i].size == 0 || ranges[i].first + ranges[i].size - 1 > 231) return false;
    for (size_t j = i + 1; j < N; ++j) {
      const bool apart = ranges[i].first + ranges[i].size <= ranges[j].first ||
                         ranges[j].first + ranges[j].size <= ranges[i].first;
      if (!apart) return false;
    }
  }
  return true;
}
static_assert(ranges_apart(kAll), "two test domain ranges overlap, or one is past 231");

}  // namespace tom::test_domains
