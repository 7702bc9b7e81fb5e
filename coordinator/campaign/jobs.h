// Job expansion (docs/campaigns.md, "Jobs"): a campaign becomes planner jobs
// (one per map set and agent, each writing one dataset) and trainer jobs (one
// per grid point), with dependencies. A job is identified by the hash of its
// descriptor, so the same campaign always yields the same ids, and two
// campaigns that need the same dataset name it the same way.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "coordinator/campaign/campaign.h"
#include "coordinator/campaign/job.h"
#include "sim/dataset.h"

namespace tom::coord {

// kDefaultMaxJobs (the default bound of expand_jobs) is in campaign.h: the
// parser applies it too.

// One unit of work. Plain value.
struct Job {
  std::string id;  // job_id(descriptor)
  JobKind kind = JobKind::kPlan;
  nlohmann::json descriptor;      // everything the worker needs; see expand_jobs
  std::vector<std::string> deps;  // ids of the jobs that must be done first
};

// Returns hex64 of the 64-bit FNV-1a hash of the descriptor's canonical dump
// (sorted keys, compact): 16 lowercase hex digits. Pure; thread-safe.
std::string job_id(const nlohmann::json& descriptor);

// Seeds of the train and the test map sets: derived from the root seed and the
// split only, so the 5-map set is the first 5 maps of the 15-map set.
uint64_t map_set_seed(uint64_t root_seed, sim::Split split);

// Seed of test map set `index` of a campaign (0: the campaign's own test set,
// map_set_seed(root, test); others derived from it). Pure.
uint64_t test_map_set_seed(uint64_t root_seed, int index);

// Expands a campaign. Order (deterministic): test-set planner jobs, then
// train-set planner jobs by map count, then bound jobs (campaigns with a
// [bound] table: per world point of world_points(), map set, then placement
// seeds in one job), then trainer jobs in grid order (maps, extra axes by
// name, arch, lr, seed; values ascending). Planner jobs shared by several grid
// points appear once.
//
// Descriptors: to_json of PlanJob, BoundJob and TrainJob (coordinator/campaign/job.h;
// the planner object holds discount, depth, exploration, step_reward,
// goal_reward, rollout, toward_probability, step_cap, detection, "map" and
// "view"). A bound job's deps are its test_datasets; a trainer job's are
// train_dataset followed by test_datasets. Pure; thread-safe.
// Throws InputError "campaign 'NAME' expands to N jobs, more than --max-jobs
// M" before allocating anything when the grid is larger than `max_jobs`
// (0 = no limit).
std::vector<Job> expand_jobs(const Campaign& campaign, uint64_t max_jobs = kDefaultMaxJobs);

// The jobs of expand_jobs, in its order, handed to `sink` in chunks of at most
// `chunk` (>= 1) jobs, so a caller that stores them as it goes never holds
// every descriptor at once (20k trainer jobs held whole: ~40 MB). `sink` may
// move the jobs out of its argument. Throws what expand_jobs throws, before
// the first call to `sink`, and whatever `sink` throws. Thread-safe as far as
// `sink` is.
void expand_jobs_in_chunks(const Campaign& campaign, uint64_t max_jobs, size_t chunk,
                           const std::function<void(std::vector<Job>&)>& sink);

// Upper bound of the number of jobs `campaign` expands to (planner jobs
// counted once per grid point, before deduplication), saturating at
// UINT64_MAX. O(number of axes). Pure; thread-safe.
uint64_t job_count_bound(const Campaign& campaign);
// Throws the InputError of expand_jobs if job_count_bound > max_jobs (0 = no limit).
void check_job_count(const Campaign& campaign, uint64_t max_jobs);

// Dataset settings of a planner job, ready for sim::generate_dataset (own =
// true: the actor's beliefs are stored). Throws InputError if the planner
// settings are malformed; the json overload also if `descriptor` is not a
// well-formed planner descriptor (plan_job).
sim::DatasetSettings dataset_settings(const PlanJob& job);
sim::DatasetSettings dataset_settings(const nlohmann::json& descriptor);

// The JSON to hand to the SPS trainer (tom::sps::from_json) for a trainer
// descriptor: its "training" object plus arch, lr, seed and every extra axis
// that is a [training] setting (campaigns spell every key as the trainer does:
// both read sps::settings_table()). Planner axes (e.g. rollout) are left out: they shaped the
// datasets, not the training. The json overload throws InputError if `descriptor` is not a trainer
// descriptor (train_job).
nlohmann::json training_config(const TrainJob& job);
nlohmann::json training_config(const nlohmann::json& descriptor);

// One-line human summary, e.g. "plan train maps=5 sims=250" or
// "train maps=5 arch=bel lr=0.0005 seed=1 min_history=2". Thread-safe.
std::string job_summary(const nlohmann::json& descriptor);

}  // namespace tom::coord
