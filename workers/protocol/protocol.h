// tomsweep's own DDS protocol on top of the generic layer (workers/dds/dds.h): the
// message structs that mirror idl/tomsweep.idl field by field (Campaign, Job,
// Worker, Progress — the running job's heartbeat —, Result, Dataset chunks),
// the topic names, and the QoS preset of every topic. docs/topics.md documents
// each field and preset. protocol.cc converts the messages to and from the
// idlc-generated C structs without calling the DDS API. Namespace
// tom::protocol: the DDS layer (tom::dds) knows no tomsweep message. Everything
// here is thread-safe (no shared mutable state).
#pragma once

#include <chrono>
#include <cstdint>
#include <string>
#include <vector>

#include "workers/dds/dds.h"

namespace tom::protocol {

using dds::Duration;
using dds::Qos;

// ---------------------------------------------------------------------------
// Messages: one struct per IDL type, same field names and order. Field meaning
// is documented in docs/topics.md. Keys are marked. Plain values: copyable,
// no DDS entity behind them, so they can be built and compared without DDS.

enum class JobState : int32_t { kPending, kAssigned, kRunning, kDone, kFailed };
enum class JobKind : int32_t { kPlan, kTrain };  // the roles of coord::JobKind
enum class CampaignState : int32_t { kRunning, kDone, kFailed, kStopped };

// Lowercase names as used in docs/topics.md and logs: "pending", "plan", ...
// Job states and kinds are spelled once, by coordinator/campaign/job.h (state_name,
// kind_name); these forward to it. Static strings; a value no enumerator has
// (a foreign writer may send any number) gives "?" for a job state or kind,
// "invalid" for a campaign state.
const char* to_string(JobState s);
const char* to_string(JobKind k);
const char* to_string(CampaignState s);

struct Campaign {
  std::string campaign_id;  // key
  std::string name;
  std::string spec_hash;
  std::string spec_json;
  uint32_t jobs_total = 0;
  uint32_t jobs_pending = 0;
  uint32_t jobs_assigned = 0;
  uint32_t jobs_running = 0;
  uint32_t jobs_done = 0;
  uint32_t jobs_failed = 0;
  uint32_t results_duplicate = 0;
  uint32_t results_rejected = 0;
  CampaignState state = CampaignState::kRunning;
  std::string coordinator;
  int64_t started_unix_ms = 0;
};

struct Job {
  std::string job_id;  // key
  std::string campaign_id;
  JobKind kind = JobKind::kPlan;
  std::string descriptor_json;
  JobState state = JobState::kPending;
  uint32_t attempt = 0;
  std::string worker_id;
  uint32_t lease_seconds = 0;
  // {"<dataset id>": "<content hash>"} of the input datasets whose planner
  // result the coordinator committed (docs/topics.md); "" : none.
  std::string inputs_json;
  // The participant (GUID, 32 hex digits) the coordinator bound worker_id
  // to; "" while unassigned. A planner job's dataset chunks count from it.
  std::string worker_participant;
};

struct Worker {
  std::string worker_id;  // key
  std::string host;
  int32_t pid = 0;
  std::vector<JobKind> roles;
  uint32_t total_slots = 0;
  uint32_t free_slots = 0;
  std::string campaign_id;
  uint32_t domain_id = 0;
  std::vector<std::string> running_job_ids;
  std::string version;
};

struct Progress {
  std::string job_id;  // key
  uint32_t attempt = 0;
  std::string worker_id;
  std::string campaign_id;
  uint32_t epoch = 0;
  uint32_t total_epochs = 0;
  uint64_t step = 0;
  uint64_t total_steps = 0;
  double loss = 0.0;
  double accuracy = 0.0;
  double eta_seconds = -1.0;
  std::string message;
};

struct Result {
  std::string job_id;    // key
  uint32_t attempt = 0;  // key
  std::string worker_id;
  std::string campaign_id;
  bool ok = false;
  std::string payload_json;
  std::string error;
  std::string dataset_id;
  double run_seconds = 0.0;
};

struct Dataset {
  std::string dataset_id;    // key
  uint32_t chunk_index = 0;  // key
  std::string campaign_id;
  uint32_t total_chunks = 0;
  uint64_t total_bytes = 0;
  std::string content_hash;
  std::vector<uint8_t> chunk;
};

// Chunk `index` of the `total_chunks` of dataset `id` of `campaign`, every
// field but the bytes (a worker sends them from memory, the coordinator from
// its ledger).
Dataset dataset_chunk_header(const std::string& campaign, const std::string& id,
                             const std::string& content_hash, uint64_t total_bytes,
                             uint32_t total_chunks, uint32_t index);

// A coordinator's start-up claim on tomsweep/Campaign: state running with
// every count 0 (a campaign holds at least one job, so no real sample is
// one). A coordinator writes it before it listens for a rival of the same
// campaign (docs/orchestration.md, "One coordinator per campaign"); workers
// follow no coordinator on a claim alone. Pure.
bool is_startup_claim(const Campaign& c);

// Topic names (stable; any DDS tool on the domain can subscribe to them).
inline constexpr const char* kCampaignTopic = "tomsweep/Campaign";
inline constexpr const char* kJobTopic = "tomsweep/Job";
inline constexpr const char* kWorkerTopic = "tomsweep/Worker";
inline constexpr const char* kProgressTopic = "tomsweep/Progress";
inline constexpr const char* kResultTopic = "tomsweep/Result";
inline constexpr const char* kDatasetTopic = "tomsweep/Dataset";

}  // namespace tom::protocol

namespace tom::dds::detail {
// The idlc type of each message (protocol.cc).
template <>
const TypeOps& type_ops<protocol::Campaign>();
template <>
const TypeOps& type_ops<protocol::Job>();
template <>
const TypeOps& type_ops<protocol::Worker>();
template <>
const TypeOps& type_ops<protocol::Progress>();
template <>
const TypeOps& type_ops<protocol::Result>();
template <>
const TypeOps& type_ops<protocol::Dataset>();
}  // namespace tom::dds::detail

namespace tom::protocol {

// ---------------------------------------------------------------------------
// QoS presets

// The QoS of every tomsweep topic, as docs/topics.md lists it; writers and
// readers on both sides use the same function, so they always match.
namespace qos {
// Default lease of worker liveliness (the job lease is a ledger setting).
inline constexpr Duration kWorkerLease = std::chrono::seconds(5);
// Reliable, transient-local, keep-last 1.
Qos campaign();
// Reliable, transient-local, keep-last 1 per job id.
Qos job();
// A worker's tomsweep/Job reader: as job() but keeping the last 16 samples
// of each job id, so that an assignment is not replaced by another writer's
// sample of the same job (a rival coordinator's) before the worker takes it.
Qos job_reader();
// Writer side of tomsweep/Worker: reliable, transient-local keep-last 1 (a
// restarted coordinator sees idle workers at once), liveliness automatic
// with `lease`.
Qos worker(Duration lease = kWorkerLease);
// Reader side of tomsweep/Worker: as worker() but requesting an infinite
// lease, so it matches workers whatever lease they offer.
Qos worker_reader();
// Best-effort, volatile, keep-last 1 per job id.
Qos progress();
// Reliable, volatile, keep-all.
Qos result();
// Reliable, keep-all, transient-local (keep-last 1 per chunk, i.e. every
// chunk of every registered dataset), writes may block for up to 10 s.
Qos dataset();
}  // namespace qos

}  // namespace tom::protocol
