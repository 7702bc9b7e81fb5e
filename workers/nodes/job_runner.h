// The bodies of a worker's jobs, free of DDS: a planner job makes a dataset
// (sim::generate_dataset), a bound job computes the ideal-observer bound on
// test datasets (sps::observer_bound), a trainer job trains and evaluates one
// network (sps::train, sps::evaluate). Everything a body needs from outside
// goes through a JobContext: the worker node implements it over DDS and its
// dataset cache (workers/nodes/worker_node.cc), tests with a fake.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "workers/protocol/protocol.h"

namespace tom::workers {

// The world as one running job sees it. run_job calls every method on its
// own (the job's) thread; one context serves one job.
class JobContext {
 public:
  virtual ~JobContext() = default;
  // Applies `edit` to the job's latest progress report (fields it leaves
  // alone keep their values) and publishes the result.
  virtual void report(const std::function<void(protocol::Progress&)>& edit) = 0;
  // Becomes true when the job is taken back or the worker stops. The flag
  // must outlive run_job (the trainer polls it before every batch).
  virtual const std::atomic<bool>& cancel() const = 0;
  // Keeps the encoded dataset `id` with its content hash in the local cache
  // and publishes it to the coordinator. Throws on failure.
  virtual void publish_dataset(const std::string& id, const std::vector<uint8_t>& bytes,
                               const std::string& hash) = 0;
  // Waits at most `timeout_s` for a copy of dataset `id` whose bytes hash to
  // `hash`, the content hash the coordinator committed for it (it arrives
  // over DDS or is in the local cache; any other copy is discarded); returns
  // those bytes, or nullopt on timeout or as soon as cancel() is set.
  virtual std::optional<std::vector<uint8_t>> await_dataset(const std::string& id,
                                                            const std::string& hash,
                                                            double timeout_s) = 0;
  // A line for the log, e.g. a discarded checkpoint.
  virtual void warn(const std::string& message) = 0;
};

struct RunnerOptions {
  // Trainer files: <cache_dir>/runs/<job id>/model.pt, and the checkpoint
  // <cache_dir>/checkpoints/<job id> that a re-assigned attempt on this host
  // resumes from.
  std::string cache_dir;
  double dataset_wait_s = 600;  // how long to wait for each input dataset
};

// A finished job's output, what its Result carries.
struct JobOutput {
  // coord::PlanResult, coord::TrainResult or the bound payload as JSON;
  // checked to hold no NaN or infinity (JSON would turn it into null).
  std::string payload_json;
  std::string dataset_id;  // a planner job's dataset (its job id); else empty
};

// The job stopped because its context's cancel() was set; it has no result.
class JobCancelled : public std::runtime_error {
 public:
  explicit JobCancelled(const std::string& job) : std::runtime_error("job " + job + " cancelled") {}
};

// Runs `job` on the calling thread: a trainer job if its kind is kTrain, else
// a bound job if its descriptor's "kind" is "bound", else a planner job
// (workers with the plan role run bound jobs too). A planner checks cancel()
// only when it is done (an episode cannot be interrupted), a bound job
// between seeds, a trainer between batches. Throws JobCancelled once
// cancel() is set; InputError if the descriptor is not JSON or breaks the job
// contract (coordinator/campaign/job.h); std::runtime_error if the Job sample
// carries no committed content hash for an input dataset (its inputs_json), an
// input dataset does not arrive in time or the payload is not finite; whatever the body throws
// (e.g. tom::IoError on a full disk).
JobOutput run_job(const protocol::Job& job, const RunnerOptions& options, JobContext& ctx);

}  // namespace tom::workers
