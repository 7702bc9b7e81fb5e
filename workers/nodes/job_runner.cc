#include "workers/nodes/job_runner.h"

#include <chrono>
#include <cmath>
#include <filesystem>
#include <optional>

#include <nlohmann/json.hpp>

#include "coordinator/analysis/bounds.h"
#include "coordinator/campaign/job.h"
#include "coordinator/campaign/jobs.h"
#include "sim/base/error.h"
#include "sim/dataset.h"
#include "sim/episode_stats.h"
#include "sps/api.h"
#include "workers/nodes/dataset_cache.h"
#include "workers/nodes/version.h"

namespace tom::workers {

namespace fs = std::filesystem;
using nlohmann::json;
using Clock = std::chrono::steady_clock;

namespace {

// Path of the first NaN or infinity in `j` (nullopt if none), e.g.
// "metrics.belief_kl"; "." for `j` itself.
std::optional<std::string> non_finite_at(const json& j, const std::string& path = "") {
  if (j.is_number_float() && !std::isfinite(j.get<double>())) return path.empty() ? "." : path;
  if (j.is_object()) {
    for (auto it = j.begin(); it != j.end(); ++it)
      if (auto at = non_finite_at(it.value(), path.empty() ? it.key() : path + "." + it.key()))
        return at;
  } else if (j.is_array()) {
    for (size_t i = 0; i < j.size(); ++i)
      if (auto at = non_finite_at(j[i], path + "[" + std::to_string(i) + "]")) return at;
  }
  return std::nullopt;
}

// Batches of `batch` samples needed for `samples` samples.
uint64_t batches(int64_t samples, int batch) {
  if (samples <= 0 || batch <= 0) return 0;
  return static_cast<uint64_t>((samples + batch - 1) / batch);
}

// One job's run: its identity, options and context.
struct Run {
  const protocol::Job& job;
  const RunnerOptions& o;
  JobContext& ctx;

  bool cancelled() const { return ctx.cancel().load(); }

  // The content hash the coordinator committed for input dataset `id`, as
  // the Job sample carries it (never the descriptor: its hash is the job id).
  std::string committed_hash(const std::string& id) const {
    const json inputs = json::parse(job.inputs_json.empty() ? "{}" : job.inputs_json, nullptr,
                                    /*allow_exceptions=*/false);
    const auto it = inputs.is_object() ? inputs.find(id) : inputs.end();
    if (!inputs.is_object() || it == inputs.end() || !it->is_string() ||
        it->get<std::string>().empty())
      throw std::runtime_error("job " + job.job_id +
                               " carries no committed content hash for its input dataset " + id);
    return it->get<std::string>();
  }

  // Waits for the committed copy of dataset `id` (it arrives over DDS or is
  // in the cache) and decodes it.
  sim::Dataset fetch_dataset(const std::string& id) {
    const std::string hash = committed_hash(id);
    ctx.report([&](protocol::Progress& p) { p.message = "waiting for dataset " + id; });
    const auto bytes = ctx.await_dataset(id, hash, o.dataset_wait_s);
    if (!bytes) {
      if (cancelled()) throw JobCancelled(job.job_id);
      throw std::runtime_error("dataset " + id + " did not arrive within " +
                               std::to_string(static_cast<int>(o.dataset_wait_s)) + " s");
    }
    return sim::decode_dataset(bytes->data(), bytes->size(), "dataset " + id + "-" + hash);
  }

  json planner(const json& desc, JobOutput& out);
  json bound(const json& desc);
  json trainer(const json& desc);
  sps::TrainHooks train_hooks(const sps::TrainSettings& ts, Clock::time_point t0);
  json train_or_restart(const sps::TrainSettings& ts, const sim::Dataset& train,
                        const std::string& model, const std::string& ckpt);
};

json Run::planner(const json& desc, JobOutput& out) {
  const sim::DatasetSettings settings = coord::dataset_settings(desc);
  const sim::Dataset d = sim::generate_dataset(settings, 1, [&](int done, int total) {
    if (done % 10 != 0 && done != total) return;
    ctx.report([&](protocol::Progress& p) {
      p.step = static_cast<uint64_t>(done);
      p.total_steps = static_cast<uint64_t>(total);
      p.message = "episodes";
    });
  });
  const std::vector<uint8_t> bytes = sim::encode_dataset(d);
  const std::string hash = content_hash(bytes);
  ctx.publish_dataset(job.job_id, bytes, hash);
  const sim::EpisodeStats st = sim::episode_stats(d).front();
  out.dataset_id = job.job_id;
  return coord::to_json(coord::PlanResult{job.job_id, hash, bytes.size(), st.trajectories,
                                          st.samples, st.mean_steps, st.reach_rate});
}

// The ideal-observer bound (torch-free): one observer_bound per placement seed.
json Run::bound(const json& desc) {
  const coord::BoundJob b = coord::bound_job(desc);
  std::vector<sim::Dataset> tests;
  for (const auto& id : b.test_datasets) tests.push_back(fetch_dataset(id));
  std::vector<const sim::Dataset*> ptrs;
  for (const auto& t : tests) ptrs.push_back(&t);
  sps::TrainSettings ts;
  ts.window = b.window;
  ts.include_final = b.include_final;
  ts.min_history = b.min_history;
  ts.distractors = sps::parse_distractor_rule(b.distractors);
  if (!b.readings.empty()) {
    json readings = ts;  // the bound's settings with the job's readings on top
    readings.update(b.readings);
    ts = readings.get<sps::TrainSettings>();
  }
  std::vector<json> per_seed;
  for (size_t i = 0; i < b.seeds.size(); ++i) {
    if (cancelled()) throw JobCancelled(job.job_id);
    ctx.report([&](protocol::Progress& p) {
      p.step = i;
      p.total_steps = b.seeds.size();
      p.message = "bound";
    });
    per_seed.push_back(
        sps::observer_bound(ptrs, b.conditions, {"all"}, ts, b.seeds[i], b.train_simulations));
  }
  return coord::bound_payload(per_seed);
}

// Progress of a training run: an epoch report after each epoch, and steps
// (batches, docs/topics.md) as a heartbeat within one.
sps::TrainHooks Run::train_hooks(const sps::TrainSettings& ts, Clock::time_point t0) {
  sps::TrainHooks hooks;
  hooks.on_epoch = [this, &ts, t0](const sps::EpochReport& e) {
    const double el = std::chrono::duration<double>(Clock::now() - t0).count();
    const uint64_t per_epoch = batches(e.train_samples, ts.batch);
    ctx.report([&](protocol::Progress& p) {
      p.epoch = static_cast<uint32_t>(e.epoch);
      p.total_epochs = static_cast<uint32_t>(e.max_epochs);
      p.step = per_epoch * static_cast<uint64_t>(e.epoch);
      p.total_steps = per_epoch * static_cast<uint64_t>(e.max_epochs);
      p.loss = e.loss.total();
      p.accuracy = e.val_target_accuracy;
      p.eta_seconds = e.epoch > 0 ? el / e.epoch * (e.max_epochs - e.epoch) : -1.0;
      p.message = "training";
    });
  };
  hooks.cancel = &ctx.cancel();
  hooks.on_progress = [this, &ts](const sps::BatchProgress& b) {
    // Those of finished epochs plus those of this one so far.
    const uint64_t per_epoch = batches(b.samples_total, ts.batch);
    ctx.report([&](protocol::Progress& p) {
      p.total_epochs = static_cast<uint32_t>(ts.max_epochs);
      p.step = per_epoch * static_cast<uint64_t>(b.epoch - 1) + batches(b.samples_done, ts.batch);
      p.total_steps = per_epoch * static_cast<uint64_t>(ts.max_epochs);
      p.message = "training";
    });
  };
  return hooks;
}

json Run::train_or_restart(const sps::TrainSettings& ts, const sim::Dataset& train,
                           const std::string& model, const std::string& ckpt) {
  const auto t0 = Clock::now();
  try {
    return sps::train(ts, {&train}, model, ckpt, train_hooks(ts, t0));
  } catch (const InputError& e) {
    // A checkpoint that cannot be used (another build's format, a damaged
    // file) must not fail the job on every attempt: drop it, start over.
    if (!fs::exists(ckpt)) throw;
    ctx.warn("job " + job.job_id + ": discarding checkpoint (" + e.what() +
             "); training from scratch");
    fs::remove_all(ckpt);
    return sps::train(ts, {&train}, model, ckpt, train_hooks(ts, t0));
  }
}

json Run::trainer(const json& desc) {
  const coord::TrainJob tj = coord::train_job(desc);
  const sim::Dataset train = fetch_dataset(tj.train_dataset);
  std::vector<sim::Dataset> tests;
  for (const auto& id : tj.test_datasets) tests.push_back(fetch_dataset(id));
  sps::TrainSettings ts;
  sps::from_json(coord::training_config(tj), ts);
  ts.threads = 1;  // one intra-op thread per trainer, one trainer per slot
  sps::validate(ts);
  const std::string run_dir = o.cache_dir + "/runs/" + job.job_id;
  fs::create_directories(run_dir);
  // Checkpoints by job id: a re-assigned attempt on this host resumes.
  const std::string ckpt = o.cache_dir + "/checkpoints/" + job.job_id;
  json run = train_or_restart(ts, train, run_dir + "/model.pt", ckpt);
  // run["settings"] stays in the result: a descriptor holds only the keys its
  // campaign writes, so it is the one record of the defaults the run used.
  run["build"] = version();
  if (cancelled() || run.value("cancelled", false)) throw JobCancelled(job.job_id);
  if (run.contains("diverged")) {
    // A result, not an error: the same settings would diverge again.
    ctx.warn("job " + job.job_id + " diverged (" + run["diverged"].dump() + ")");
    return coord::to_json(coord::TrainResult{run, {{"conditions", json::object()}}});
  }
  std::vector<const sim::Dataset*> test_ptrs;
  for (const auto& t : tests) test_ptrs.push_back(&t);
  ctx.report([&](protocol::Progress& p) { p.message = "evaluating"; });
  json metrics = sps::evaluate(run_dir + "/model.pt", test_ptrs, {"all"}, ts.seed, 1, {},
                               json::object(), false, &ctx.cancel());
  if (cancelled()) throw JobCancelled(job.job_id);
  return coord::to_json(coord::TrainResult{run, metrics});
}

// The descriptor as a JSON object; the job contract checks the rest.
json parse_descriptor(const protocol::Job& job) {
  json desc;
  try {
    desc = json::parse(job.descriptor_json);
  } catch (const json::parse_error& e) {
    throw InputError("job " + job.job_id + ": descriptor is not JSON: " + e.what());
  }
  if (!desc.is_object()) throw InputError("job " + job.job_id + ": descriptor is not an object");
  return desc;
}

}  // namespace

JobOutput run_job(const protocol::Job& job, const RunnerOptions& options, JobContext& ctx) {
  Run run{job, options, ctx};
  const json desc = parse_descriptor(job);
  JobOutput out;
  const json payload = job.kind == protocol::JobKind::kTrain ? run.trainer(desc)
                       : desc.value("kind", "") == "bound"   ? run.bound(desc)
                                                             : run.planner(desc, out);
  if (run.cancelled()) throw JobCancelled(job.job_id);
  // JSON has no NaN: dump() would write null, and a null metric would pass
  // for "undefined". Refuse it here, as a fault of this job.
  if (const auto at = non_finite_at(payload))
    throw std::runtime_error("result holds a non-finite number at " + *at);
  out.payload_json = payload.dump();
  return out;
}

}  // namespace tom::workers
