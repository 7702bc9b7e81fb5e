// The coordinator process: owns the campaign's ledger, publishes the campaign
// and its jobs on DDS, assigns ready jobs to workers with free slots, renews
// leases from progress, re-assigns on lease expiry or lost liveliness, commits
// results (first finished attempt wins), stores and re-serves dataset chunks,
// and resumes from the ledger after being killed. Each pass of its loop is one
// ledger batch (group commit, coordinator/ledger/ledger.h); the job states it wrote
// are published only after the batch is committed.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <string>

#include "coordinator/ledger/ledger.h"

namespace tom::workers {

struct CoordinatorOptions {
  std::string campaign_path;  // the campaign TOML
  std::string db;             // the ledger file
  uint32_t domain = 0;
  std::string dds_config;  // XML or file URI; empty = CYCLONEDDS_URI
  // The --secure host folder (its peers/ and crl.pem name and refuse
  // senders, workers/protocol/senders.h); empty: an open domain.
  std::string security_dir;
  double lease_s = 30.0;  // no progress for this long: the job is re-assigned
  int max_attempts = 3;   // failed attempts (job faults) before a job is failed for good
  // Times a job may be lost (lease expired, worker lost or restarted) before
  // it is failed as "lost N times"; these cost no attempt. 0 = no limit.
  int max_lost = 10;
  uint64_t max_jobs = coord::kDefaultMaxJobs;  // a bigger grid is refused (0 = no limit)
  // Stopped: put the jobs still assigned or running back in the queue at
  // once, at no attempt (`run`, whose workers stop with the coordinator).
  bool release_on_stop = false;
  // Called about once a second from the coordinator's thread.
  std::function<void(const coord::LedgerCounts&)> on_tick;
  // Called once from the coordinator's thread when the campaign has ended
  // (done or failed), before the closing publications and the DDS
  // teardown: the command arms its exit bound there (kCampaignEndGrace).
  std::function<void(bool done)> on_end;
};

// How long a coordinator may take from the campaign's end to its exit: the
// closing acknowledgement waits (2 s each for the Job and Campaign writers)
// and deleting its DDS entities, which a frozen peer (a SIGSTOPped worker
// that never acknowledges) can stall. Past it `coordinator` and `run` end
// anyway (workers/cli/signals.h exit_at); nothing is lost: the ledger
// committed every result.
inline constexpr std::chrono::seconds kCampaignEndGrace{6};

// What the campaign ended as.
enum class CampaignOutcome { kDone, kFailed, kStopped };

// Runs until every job is done or failed for good, or until `stop`. Throws
// InputError for a bad campaign file or a ledger holding another spec.
CampaignOutcome run_coordinator(const CoordinatorOptions& options, const std::atomic<bool>& stop);

// The campaign id used on DDS: the ledger's spec hash.
std::string campaign_id_of(const coord::Ledger& ledger);

}  // namespace tom::workers
