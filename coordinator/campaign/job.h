// The job contract between the coordinator and the workers (docs/campaigns.md,
// "Jobs"): the kinds and states of a job and their names, the descriptor of
// each kind of job and the result payloads, each with one to_json / from_json
// pair that validates once. Everything else passes these structs; the ledger
// and the DDS topics carry their JSON. Torch-free and light:
// workers/protocol/protocol.cc includes it for the names of states and kinds.
//
// Versions: every document is version kJobContractVersion. Version 1 writes no
// "version" key, so the ids of jobs in existing ledgers (hashes of the
// descriptor) stay valid; a later version writes "version": N, and a reader
// refuses a version it does not know, naming it.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace tom::coord {

constexpr int kJobContractVersion = 1;

// kPlan: a dataset (sim::generate_dataset); kTrain: a network trained and
// evaluated (sps::train, sps::evaluate); kBound: the ideal-observer bound on
// test datasets (sps::observer_bound), torch-free and cheap; workers with the
// plan role run it. The values of kPlan and kTrain are those of the DDS
// JobKind (static_assert in workers/dds/dds.cc).
enum class JobKind { kPlan, kTrain, kBound };

// "plan" / "train" / "bound".
const char* kind_name(JobKind k);
// Parses "plan" / "train" / "bound"; throws InputError otherwise.
JobKind parse_kind(const std::string& name);

// pending -> assigned -> running -> done; any open state -> pending on lease
// expiry or a failed attempt below the attempt limit; -> failed at the limit.
// Same values as the DDS JobState (static_assert in workers/dds/dds.cc).
enum class JobState { kPending, kAssigned, kRunning, kDone, kFailed };
const char* state_name(JobState s);             // "pending", "assigned", ...
JobState parse_state(const std::string& name);  // throws InputError

// Every from_json below takes `where`, the path of the document in messages
// (e.g. "job 0123...: descriptor"), and throws tom::InputError
// "<where>.<field>: <what>" for the first missing, ill-typed, out-of-range or
// unknown field, or for a version it does not read.

// A planner job: one dataset. JSON: {"kind": "plan", "split", "maps", "seed"
// (map-set seed), "simulations", "trajectories", "planner": {the [planner]
// settings that shape trajectories, "map": {...}, "view": {...}}}.
struct PlanJob {
  std::string split = "train";  // "train" | "test"
  int maps = 1;
  uint64_t seed = 0;
  int simulations = 1;
  int trajectories = 1;
  nlohmann::json planner = nlohmann::json::object();
};
nlohmann::json to_json(const PlanJob& j);
PlanJob plan_job(const nlohmann::json& j, const std::string& where = "descriptor");

// A trainer job: one network at one grid point. JSON: {"kind": "train",
// "arch", "lr", "seed", "maps", "train_dataset" (planner job id),
// "test_datasets" (planner job ids, in test_agents order), "training" (the
// [training] keys the campaign sets), plus one top-level value per extra grid
// axis}.
struct TrainJob {
  std::string arch = "bel";  // "bel" | "nobel"
  double lr = 0.001;
  uint64_t seed = 1;
  int maps = 1;
  std::string train_dataset;
  std::vector<std::string> test_datasets;
  nlohmann::json training = nlohmann::json::object();
  nlohmann::json axes = nlohmann::json::object();  // extra grid axis -> value
};
nlohmann::json to_json(const TrainJob& j);
TrainJob train_job(const nlohmann::json& j, const std::string& where = "descriptor");

// A bound job: the ideal-observer bound of one world point and map set. JSON:
// {"kind": "bound", "test_datasets" (planner job ids), "train_simulations"
// (the actor whose trajectories form the base pool), "window",
// "include_final", "distractors", "min_history", "seeds" (placement seeds),
// "conditions" (names, or ["all"]), "map_set" (index), "point" (the world
// point: setting -> value, {} for the defaults), and only where some reading
// is not SPEC's "readings" ({key: value}, keys of sps::reading_keys())}.
struct BoundJob {
  std::vector<std::string> test_datasets;
  uint32_t train_simulations = 0;
  int window = 5;
  bool include_final = true;
  std::string distractors = "any-free";
  int min_history = 0;
  std::vector<uint64_t> seeds;
  std::vector<std::string> conditions;
  int map_set = 0;
  nlohmann::json point = nlohmann::json::object();
  nlohmann::json readings = nlohmann::json::object();
};
nlohmann::json to_json(const BoundJob& j);
BoundJob bound_job(const nlohmann::json& j, const std::string& where = "descriptor");

// What a planner job returns: {"dataset_id" (its job id), "content_hash" (of
// the encoded dataset), "bytes", "trajectories", "samples", "mean_steps",
// "reach_rate"}.
struct PlanResult {
  std::string dataset_id;
  std::string content_hash;
  uint64_t bytes = 0;
  int trajectories = 0;
  int64_t samples = 0;
  double mean_steps = 0;
  double reach_rate = 0;
};
nlohmann::json to_json(const PlanResult& r);
PlanResult plan_result(const nlohmann::json& j, const std::string& where = "payload");

// What a trainer job returns: {"train": the sps::train run JSON without its
// "settings" (the descriptor holds them), "metrics": the sps::evaluate JSON
// ({"conditions": {}} when training diverged)}. Their contents are read by
// record_from_json (coordinator/analysis/results.h), which names the bad field.
struct TrainResult {
  nlohmann::json run = nlohmann::json::object();
  nlohmann::json metrics = nlohmann::json::object();
};
nlohmann::json to_json(const TrainResult& r);
TrainResult train_result(const nlohmann::json& j, const std::string& where = "payload");

}  // namespace tom::coord
