// The worker process: announces its slots on tomsweep/Worker, runs the jobs
// the coordinator assigns to it (planner jobs make datasets, trainer jobs fit
// and evaluate an SPS), sends progress as the lease heartbeat, and keeps every
// finished result in an outbox on disk until the coordinator has committed it,
// re-sending it meanwhile (so a result survives a coordinator restart).
#pragma once

#include <atomic>
#include <cstdint>
#include <string>

namespace tom::workers {

struct WorkerOptions {
  bool plan = true;   // role: planner jobs
  bool train = true;  // role: trainer jobs
  int slots = 0;      // concurrent jobs; 0 = one per core
  uint32_t domain = 0;
  std::string dds_config;       // XML or file URI for the participant; empty = CYCLONEDDS_URI
  std::string cache_dir;        // datasets, checkpoints, outbox; empty = ~/.cache/tomsweep
  std::string campaign;         // serve only this campaign id; empty = any
  std::string id;               // worker id; empty = "host:pid"
  double dataset_wait_s = 600;  // give up on a trainer job whose data never arrive
  double heartbeat_s = 2.0;     // progress heartbeat of running jobs
  bool exit_when_campaign_ends = false;  // stop once the Campaign topic says done
};

// Runs until `stop` becomes true (or the campaign ends, if asked). Running
// jobs are cancelled on stop: trainer checkpoints stay on disk so that a
// re-assigned job on this host resumes. Returns the exit code (0). Throws
// InputError on bad options, dds::Error on DDS failures.
int run_worker(const WorkerOptions& options, const std::atomic<bool>& stop);

}  // namespace tom::workers
