// Training, checkpoints, model files and evaluation per condition (SPEC §4–5).
#include <ATen/Parallel.h>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <numeric>
#include <set>
#include <sstream>

#include "sim/base/error.h"
#include "sim/base/files.h"
#include "sim/base/rng.h"
#include "sim/dataset.h"
#include "sps/api.h"
#include "sps/checkpoint.h"
#include "sps/encoding.h"
#include "sps/loss.h"
#include "sps/net.h"
#include "sps/pipeline.h"
#include "sps/placement.h"
#include "sps/samples.h"

namespace tom::sps {

namespace fs = std::filesystem;

namespace {

// Stream indices for derive_seed(settings.seed, ·): each random use has its own.
constexpr uint64_t kShuffleStream = 2;                // 1, 3, 4: sps/pipeline.cc
constexpr int64_t kEvalChunk = 256;                   // samples per forward pass when not training
constexpr std::chrono::seconds kProgressInterval{1};  // on_progress at most this often
constexpr const char* kModelFormat = "tomsweep-sps-model-1";

// Forward passes in eval mode over a whole encoded set.
SpsOutput predict(SpsNet& net, const Batch& all) {
  torch::NoGradGuard no_grad;
  net->eval();
  std::vector<torch::Tensor> t, p, bl, a;
  const int64_t n = all.x.size(0);
  for (int64_t from = 0; from < n; from += kEvalChunk) {
    const SpsOutput o = net->forward(all.x.slice(0, from, std::min(n, from + kEvalChunk)));
    t.push_back(o.target);
    p.push_back(o.position);
    a.push_back(o.action);
    if (o.belief.defined()) bl.push_back(o.belief);
  }
  SpsOutput out;
  if (n == 0) return out;
  out.target = torch::cat(t);
  out.position = torch::cat(p);
  out.action = torch::cat(a);
  if (!bl.empty()) out.belief = torch::cat(bl);
  return out;
}

double accuracy(const torch::Tensor& logits, const torch::Tensor& labels) {
  if (!logits.defined() || logits.size(0) == 0) return 0.0;
  return logits.argmax(1).eq(labels).to(torch::kFloat64).mean().item<double>();
}

uint32_t majority_simulations(const Corpus& c) {
  std::map<uint32_t, size_t> count;
  for (const sim::Dataset* d : c.data) {
    for (const sim::Trajectory& tr : d->trajectories) ++count[tr.simulations];
  }
  uint32_t best = 0;
  size_t n = 0;
  for (const auto& [s, k] : count) {
    if (k > n) {
      best = s;
      n = k;
    }
  }
  return best;
}

// Content fingerprint of the training data, so a checkpoint is only resumed
// on the data it was made from.
std::string fingerprint(const Corpus& c) {
  uint64_t h = 0xcbf29ce484222325ULL;
  auto mix = [&](const void* p, size_t n) {
    h = sim::fnv1a64(static_cast<const uint8_t*>(p), n, h);
  };
  for (const sim::Dataset* d : c.data) {
    const uint8_t own = d->has_beliefs() ? 1 : 0;
    mix(&own, 1);
    for (const sim::Map& m : d->maps) mix(m.walls().data(), m.walls().size());
    for (const sim::Trajectory& tr : d->trajectories) {
      mix(&tr.map, sizeof tr.map);
      mix(&tr.simulations, sizeof tr.simulations);
      mix(&tr.target, sizeof tr.target);
      mix(tr.positions.data(), tr.positions.size() * sizeof(int16_t));
      mix(tr.actions.data(), tr.actions.size());
      mix(tr.seen.data(), tr.seen.size());
      mix(tr.beliefs.data(), tr.beliefs.size() * sizeof(float));
    }
  }
  return sim::hex64(h);
}

// Throws InputError if `path` cannot be created or written: checked before
// training, so a wrong output path is bad input; a write that fails later
// (a full disk) is an IoError.
void check_writable(const std::string& path, const std::string& what) {
  const std::string probe = path + ".probe";
  {
    std::ofstream f(probe, std::ios::binary | std::ios::trunc);
    if (!f) throw InputError(what + " '" + path + "' cannot be written");
  }
  std::error_code ec;
  fs::remove(probe, ec);
}

std::vector<std::pair<std::string, torch::Tensor>> state_tensors(SpsNet& net) {
  std::vector<std::pair<std::string, torch::Tensor>> out;
  for (const auto& p : net->named_parameters()) out.emplace_back(p.key(), p.value());
  for (const auto& b : net->named_buffers()) out.emplace_back(b.key(), b.value());
  return out;
}

std::vector<torch::Tensor> snapshot(SpsNet& net) {
  torch::NoGradGuard no_grad;
  std::vector<torch::Tensor> s;
  for (const auto& [name, t] : state_tensors(net)) s.push_back(t.detach().clone());
  return s;
}

void restore(SpsNet& net, const std::vector<torch::Tensor>& s) {
  torch::NoGradGuard no_grad;
  const auto cur = state_tensors(net);
  for (size_t i = 0; i < cur.size(); ++i) cur[i].second.copy_(s[i]);
}

SpsNet make_net(int height, int width, const TrainSettings& s) {
  return SpsNet(SpsOptions(height, width)
                    .in_planes(planes_for(s.window))
                    .beliefs(s.arch == Arch::kBel)
                    .dropout(s.dropout));
}

void set_lr(torch::optim::Adam& opt, double lr) {
  for (auto& g : opt.param_groups()) static_cast<torch::optim::AdamOptions&>(g.options()).lr(lr);
}

double scheduled_lr(const TrainSettings& s, int epoch) {
  int passed = 0;
  for (int m : s.milestones) passed += (epoch - 1 >= m) ? 1 : 0;
  return s.lr * std::pow(s.gamma, passed);
}

nlohmann::json loss_json(const LossParts& l) {
  return {{"target", l.target}, {"action", l.action}, {"position", l.position},
          {"belief", l.belief}, {"l1", l.l1},         {"l2", l.l2}};
}

// CPU time of the calling thread per part of an epoch (with one intra-op
// thread, all of LibTorch's work runs there). Reported, never used.
struct EpochClock {
  double encode = 0, forward = 0, backward = 0, optimizer = 0, validation = 0, checkpoint = 0,
         other = 0;
  double last = now();
  static double now() {
    timespec ts{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
  }
  // Adds the time since the previous lap to `*part`.
  void lap(double* part) {
    const double t = now();
    *part += t - last;
    last = t;
  }
  nlohmann::json json() const {
    return {{"encode", encode},       {"forward", forward},       {"backward", backward},
            {"optimizer", optimizer}, {"validation", validation}, {"checkpoint", checkpoint},
            {"other", other}};
  }
};

struct LoadedModel {
  SpsNet net{nullptr};
  TrainSettings settings;
  uint32_t train_simulations = 0;
  int pad_to = 0;  // planner.pad_to of the training data (a reading of the world)
  int height = 0, width = 0;
  std::string path;
};

std::string resolve_model_path(const std::string& model_path) {
  const std::string ext = ".json";
  if (model_path.size() <= ext.size() ||
      model_path.compare(model_path.size() - ext.size(), ext.size(), ext) != 0) {
    return model_path;
  }
  std::ifstream f(model_path);
  if (!f) throw InputError("run file '" + model_path + "' cannot be read");
  nlohmann::json run;
  try {
    f >> run;
  } catch (const nlohmann::json::exception& e) {
    throw InputError("run file '" + model_path + "' is not valid JSON: " + e.what());
  }
  if (!run.contains("model") || !run["model"].is_string()) {
    throw InputError("run file '" + model_path + "' names no model (key \"model\")");
  }
  // train writes the model next to its run file; the name recorded there is
  // read in that folder, never in the working folder (where another run's
  // model of the same name may lie) — and it is the file the hash check reads.
  const fs::path m = run["model"].get<std::string>();
  return (fs::path(model_path).parent_path() / m.filename()).string();
}

// The bytes of the model file at `path`, checked against MODEL.sum beside it
// unless `unchecked`; read once, so the bytes checked are the bytes loaded.
std::string checked_model_bytes(const std::string& path, bool unchecked) {
  std::ifstream in(path, std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (!in.eof() && !in.good()) throw InputError("model file '" + path + "' cannot be read");
  if (unchecked) return bytes;
  const std::string sum_path = model_sum_path(path);
  std::ifstream sum_in(sum_path);
  std::string want;
  if (!(sum_in >> want))
    throw InputError("model '" + path + "' has no checksum beside it (" + sum_path +
                     ", written by train); give --unchecked to evaluate it anyway");
  const std::string got = bytes_checksum(bytes);
  if (got != want)
    throw InputError("model '" + path + "' is damaged: its hash is " + got + ", " + sum_path +
                     " records " + want);
  return bytes;
}

LoadedModel load_model(const std::string& model_path, bool unchecked) {
  LoadedModel lm;
  lm.path = resolve_model_path(model_path);
  if (!fs::exists(lm.path)) throw InputError("model file '" + lm.path + "' does not exist");
  if (!fs::is_regular_file(lm.path)) throw InputError("model '" + lm.path + "' is not a file");
  const std::string bytes = checked_model_bytes(lm.path, unchecked);
  try {
    torch::serialize::InputArchive ar;
    ar.load_from(bytes.data(), bytes.size());
    c10::IValue v;
    ar.read("meta", v);
    const nlohmann::json meta = nlohmann::json::parse(v.toStringRef());
    if (meta.value("format", "") != kModelFormat)
      throw InputError("model file '" + lm.path + "': unknown format");
    from_json(meta.at("settings"), lm.settings);
    lm.train_simulations = meta.at("train_simulations").get<uint32_t>();
    lm.pad_to = meta.value("pad_to", 0);
    lm.height = meta.at("height").get<int>();
    lm.width = meta.at("width").get<int>();
    lm.net = make_net(lm.height, lm.width, lm.settings);
    torch::serialize::InputArchive model_ar;
    ar.read("model", model_ar);
    lm.net->load(model_ar);
  } catch (const c10::Error& e) {
    throw InputError("model file '" + lm.path +
                     "' cannot be read: " + std::string(e.what_without_backtrace()));
  } catch (const nlohmann::json::exception& e) {
    throw InputError("model file '" + lm.path + "' has a corrupt header: " + std::string(e.what()));
  }
  return lm;
}

}  // namespace

std::string model_sum_path(const std::string& model) {
  return model + ".sum";
}

void configure_threads(int threads) {
  static std::once_flag once;
  std::call_once(once, [] {
    try {
      at::set_num_interop_threads(1);
    } catch (const c10::Error&) {
      // Already started by earlier LibTorch work in this process: keep it.
    }
  });
  if (at::get_num_threads() != threads) at::set_num_threads(threads);
}

namespace {

// The loss sums of one epoch, over its batches.
LossParts add(const LossParts& sum, const LossTerms& lt) {
  return {sum.target + lt.target.item<double>(),
          sum.action + lt.action.item<double>(),
          sum.position + lt.position.item<double>(),
          sum.belief + lt.belief.item<double>(),
          sum.l1 + lt.l1.item<double>(),
          sum.l2 + lt.l2.item<double>()};
}

// {epoch, loss: the first non-finite term} if a loss sum is NaN or infinite
// (training diverged), else null.
nlohmann::json divergence(const LossParts& sum, int epoch) {
  for (const auto& [name, v] : {std::pair<const char*, double>{"target", sum.target},
                                {"action", sum.action},
                                {"position", sum.position},
                                {"belief", sum.belief},
                                {"l1", sum.l1},
                                {"l2", sum.l2}})
    if (!std::isfinite(v)) return {{"epoch", epoch}, {"loss", name}};
  return nullptr;
}

// One training run: the network, the optimiser, the run state and the
// buffers. The constructor draws the random streams in a fixed order (torch
// seed, the weights, the shuffle RNG), so a run, resumed or not, is
// bit-identical to itself.
class Training {
 public:
  Training(const TrainSettings& s, const Corpus& corpus, const TrainData& td,
           const std::string& checkpoint_dir, const TrainHooks& hooks)
      : s_(s), corpus_(corpus), td_(td), hooks_(hooks) {
    torch::manual_seed(s.seed);
    net_ = make_net(corpus.height, corpus.width, s);
    opt_ =
        std::make_unique<torch::optim::Adam>(net_->parameters(), torch::optim::AdamOptions(s.lr));
    weights_ = penalised_weights(net_, s_.reg_action_head);
    best_ = snapshot(net_);
    settings_json_ = s;
    fp_ = fingerprint(corpus);
    open_checkpoint(checkpoint_dir);
    resumed_from_ = st_.epoch;
    n_train_ = static_cast<int64_t>(td.train_refs.size());
    n_draws_ = n_train_ * s.distractor_draws;
    buf_ = make_batch(s.batch, corpus, s.window);
    scratch_.resize(static_cast<size_t>(planes_for(s.window) * corpus.cells));
  }

  // Trains until early stopping or max_epochs, a cancel or a divergence.
  void run() {
    while (!st_.finished) {
      const int epoch = st_.epoch + 1;
      const double lr = scheduled_lr(s_, epoch);
      set_lr(*opt_, lr);
      shuffle_order(shuffle_rng_, n_draws_, &order_);
      const auto t0 = std::chrono::steady_clock::now();
      EpochClock clock;
      LossParts sum;
      int batches = 0;
      if (!train_epoch(epoch, t0, clock, &sum, &batches)) {
        cancelled_ = true;
        break;  // the unfinished epoch is dropped
      }
      // Diverged: training ends here, writes no model, and the run JSON says
      // "diverged": {"epoch", "loss": the first non-finite term}.
      diverged_ = divergence(sum, epoch);
      if (!diverged_.is_null()) break;
      const double secs =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      clock.lap(&clock.other);
      end_epoch(epoch, lr, sum, batches, secs, clock);
      if (!st_.finished && cancel_asked()) {
        cancelled_ = true;
        break;
      }
    }
  }

  // The run JSON (see train() in sps/api.h); writes the best model to
  // `model_out` unless the run was cancelled or diverged.
  nlohmann::json finish(const std::string& model_out) {
    nlohmann::json run;
    run["settings"] = settings_json_;
    run["model"] = model_out;
    run["epochs_run"] = st_.epoch;
    run["resumed_from_epoch"] = resumed_from_;
    run["best_epoch"] = st_.best_epoch;
    run["best_val_target_accuracy"] = st_.best_acc;
    run["train_samples"] = n_train_;
    run["epoch_draws"] = n_draws_;  // samples × distractor_draws: the rows of one epoch
    run["val_samples"] = td_.val_set.refs.size();
    run["unplaceable_samples"] = td_.unplaceable;
    nlohmann::json vm = nlohmann::json::array();
    for (const auto& [d, m] : td_.val_maps) vm.push_back({{"dataset", d}, {"map", m}});
    run["val_maps"] = vm;
    run["train_simulations"] = majority_simulations(corpus_);
    run["history"] = st_.history;
    run["cancelled"] = cancelled_;
    if (!diverged_.is_null()) run["diverged"] = diverged_;
    if (cancelled_ || !diverged_.is_null()) return run;
    write_model(model_out);
    return run;
  }

 private:
  bool cancel_asked() const { return hooks_.cancel != nullptr && hooks_.cancel->load(); }

  void open_checkpoint(const std::string& dir) {
    if (dir.empty()) return;
    std::error_code ec;
    fs::create_directories(dir, ec);
    if (ec || !fs::is_directory(dir))
      throw InputError("checkpoint directory '" + dir + "' cannot be created");
    // A checkpoint write killed before its rename left a temporary file.
    for (const std::string& t : remove_stale_temporaries(dir))
      std::fprintf(stderr, "removed '%s', left by a killed checkpoint write\n", t.c_str());
    ckpt_ = (fs::path(dir) / "checkpoint.pt").string();
    check_writable(ckpt_, "checkpoint");
    load_checkpoint(ckpt_, settings_json_, fp_, st_, shuffle_rng_, net_, *opt_, best_);
  }

  // One pass over the shuffled training samples; false if cancelled.
  bool train_epoch(int epoch, std::chrono::steady_clock::time_point t0, EpochClock& clock,
                   LossParts* sum, int* batches) {
    const uint64_t aug_seed = augment_seed(s_, epoch);
    net_->train();
    auto last_progress = t0;
    for (int64_t from = 0; from < n_draws_; from += s_.batch) {
      if (cancel_asked()) return false;
      if (hooks_.on_progress) {
        const auto now = std::chrono::steady_clock::now();
        if (from == 0 || now - last_progress >= kProgressInterval) {
          last_progress = now;
          hooks_.on_progress(BatchProgress{epoch, from, n_draws_});
        }
      }
      const int64_t n = std::min<int64_t>(s_.batch, n_draws_ - from);
      fill_train_batch(corpus_, td_, s_, order_, from, n, aug_seed, &buf_, scratch_.data());
      clock.lap(&clock.encode);
      const Batch b = n == s_.batch ? buf_ : slice(buf_, 0, n);
      const SpsOutput out = net_->forward(b.x);
      const LossTerms lt = compute_loss(out, b, weights_, s_.l1, s_.l2, s_.reduction, false);
      clock.lap(&clock.forward);
      opt_->zero_grad();
      lt.total.backward();
      clock.lap(&clock.backward);
      add_penalty_grad(weights_, s_.l1, s_.l2, s_.reduction);
      opt_->step();
      clock.lap(&clock.optimizer);
      *sum = add(*sum, lt);
      ++*batches;
      clock.lap(&clock.other);
    }
    return true;
  }

  // Validation, the best weights, the history entry, the checkpoint and the
  // on_epoch report of a finished epoch.
  void end_epoch(int epoch, double lr, const LossParts& sum, int batches, double secs,
                 EpochClock& clock) {
    const Batch& val = td_.val;
    const SpsOutput vo = predict(net_, val);
    net_->train();
    const double val_acc = accuracy(vo.target, val.target);
    const double val_action = accuracy(vo.action, val.action);
    clock.lap(&clock.validation);
    const double nb = std::max(1, batches);
    const LossParts mean{sum.target / nb, sum.action / nb, sum.position / nb,
                         sum.belief / nb, sum.l1 / nb,     sum.l2 / nb};
    st_.epoch = epoch;
    if (val_acc > st_.best_acc) {
      st_.best_acc = val_acc;
      st_.best_epoch = epoch;
      best_ = snapshot(net_);
    }
    const double sps = secs > 0 ? static_cast<double>(n_draws_) / secs : 0.0;
    st_.history.push_back({{"epoch", epoch},
                           {"lr", lr},
                           {"loss", loss_json(mean)},
                           {"val_target_accuracy", val_acc},
                           {"val_action_accuracy", val_action},
                           {"samples_per_s", sps}});
    st_.finished =
        epoch >= s_.max_epochs || (epoch >= s_.min_epochs && epoch - st_.best_epoch >= s_.patience);
    clock.lap(&clock.other);
    if (!ckpt_.empty()) {
      // The checkpoint's own write is not in its history entry; the next
      // epoch's entry (and the run JSON) carries it.
      st_.history.back()["cpu_seconds"] = clock.json();
      save_checkpoint(ckpt_, settings_json_, fp_, st_, shuffle_rng_, net_, *opt_, best_);
      clock.lap(&clock.checkpoint);
    }
    st_.history.back()["cpu_seconds"] = clock.json();
    if (hooks_.on_epoch) {
      EpochReport rep;
      rep.epoch = epoch;
      rep.max_epochs = s_.max_epochs;
      rep.lr = lr;
      rep.loss = mean;
      rep.val_target_accuracy = val_acc;
      rep.val_action_accuracy = val_action;
      rep.samples_per_s = sps;
      rep.best_epoch = st_.best_epoch;
      rep.best_val_target_accuracy = st_.best_acc;
      rep.train_samples = static_cast<int>(n_train_);
      rep.val_samples = static_cast<int>(td_.val_set.refs.size());
      hooks_.on_epoch(rep);
    }
  }

  // The best-validation weights, atomically, with the metadata eval needs.
  void write_model(const std::string& model_out) {
    restore(net_, best_);
    nlohmann::json meta = {{"format", kModelFormat},
                           {"settings", settings_json_},
                           {"train_simulations", majority_simulations(corpus_)},
                           {"height", corpus_.height},
                           {"width", corpus_.width},
                           {"best_epoch", st_.best_epoch},
                           {"best_val_target_accuracy", st_.best_acc}};
    // Only when set: models of unpadded data keep their bytes.
    if (const int pad = corpus_.data.front()->settings.episode.pad_to; pad != 0)
      meta["pad_to"] = pad;
    torch::serialize::OutputArchive ar, model_ar;
    ar.write("meta", c10::IValue(meta.dump()));
    net_->save(model_ar);
    ar.write("model", model_ar);
    // The model, then its checksum: a crash between the two leaves a model
    // its .sum does not match, which eval refuses rather than trusts.
    const std::string bytes = archive_bytes(ar);
    write_file_atomically(model_out, bytes);
    write_file_atomically(model_sum_path(model_out), bytes_checksum(bytes) + "\n");
  }

  const TrainSettings& s_;
  const Corpus& corpus_;
  const TrainData& td_;
  const TrainHooks& hooks_;
  SpsNet net_{nullptr};
  std::unique_ptr<torch::optim::Adam> opt_;
  std::vector<torch::Tensor> weights_;
  sim::Rng shuffle_rng_{sim::derive_seed(s_.seed, kShuffleStream)};
  RunState st_;
  std::vector<torch::Tensor> best_;
  nlohmann::json settings_json_;
  std::string fp_, ckpt_;
  int resumed_from_ = 0;  // the checkpoint's epoch, 0: a fresh start
  int64_t n_train_ = 0;
  int64_t n_draws_ = 0;  // rows per epoch: n_train_ × distractor_draws
  Batch buf_;
  std::vector<float> scratch_;
  std::vector<int64_t> order_;
  bool cancelled_ = false;
  nlohmann::json diverged_;
};

}  // namespace

nlohmann::json train(const TrainSettings& settings, const std::vector<const sim::Dataset*>& data,
                     const std::string& model_out, const std::string& checkpoint_dir,
                     const TrainHooks& hooks) {
  validate(settings);
  const Corpus corpus = make_corpus(data, "train");
  check_window(corpus, settings.window, "train");
  for (size_t i = 1; i < data.size(); ++i)
    if (data[i]->settings.episode.pad_to != data[0]->settings.episode.pad_to)
      throw InputError("train: planner.pad_to: dataset " + std::to_string(i + 1) +
                       " was made with " + std::to_string(data[i]->settings.episode.pad_to) +
                       ", dataset 1 with " + std::to_string(data[0]->settings.episode.pad_to));
  check_min_history(corpus, settings.min_history, "train");
  if (settings.arch == Arch::kBel && !corpus.any_beliefs) {
    throw InputError(
        "arch bel needs at least one dataset with the actor's beliefs; every given dataset is "
        "observed from another agent (beliefs unknown)");
  }
  if (model_out.empty()) throw InputError("no model output path given");
  check_writable(model_out, "model output");
  configure_threads(settings.threads);
  keep_freed_memory();
  auto cancelled = [&] { return hooks.cancel != nullptr && hooks.cancel->load(); };
  if (cancelled()) return {{"cancelled", true}};
  const TrainData td = prepare_training(settings, corpus);
  if (cancelled()) return {{"cancelled", true}};
  Training t(settings, corpus, td, checkpoint_dir, hooks);
  t.run();
  return t.finish(model_out);
}

namespace {

// The test-side readings eval may choose (visible, rest) on top of the model's
// own, and the check that the test data were made under the model's world
// reading (planner.pad_to). Throws InputError naming the setting.
void apply_eval_readings(const nlohmann::json& readings,
                         const std::vector<const sim::Dataset*>& test, LoadedModel* lm) {
  if (!readings.is_object()) throw InputError("eval: readings: expected an object");
  for (auto it = readings.begin(); it != readings.end(); ++it)
    if (it.key() != "visible" && it.key() != "rest")
      throw InputError("eval: reading '" + it.key() +
                       "' is the model's own (it shaped its input or samples); only visible and "
                       "rest can be chosen at evaluation");
  if (!readings.empty()) {
    nlohmann::json s = lm->settings;
    s.update(readings);
    from_json(s, lm->settings);
  }
  for (size_t i = 0; i < test.size(); ++i) {
    const int pad = test[i]->settings.episode.pad_to;
    if (pad != lm->pad_to)
      throw InputError("eval: planner.pad_to: the model was trained on trajectories made with " +
                       std::to_string(lm->pad_to) + ", test dataset " + std::to_string(i + 1) +
                       " was made with " + std::to_string(pad) +
                       " (the reading 'after the target' must be the same)");
  }
}

}  // namespace

nlohmann::json evaluate(const std::string& model_path, const std::vector<const sim::Dataset*>& test,
                        const std::vector<std::string>& conditions, uint64_t seed, int threads,
                        const std::vector<std::string>& phases, const nlohmann::json& readings,
                        bool unchecked, const std::atomic<bool>* cancel) {
  const Corpus corpus = make_corpus(test, "eval");
  std::vector<Condition> conds = parse_conditions(conditions, test);
  const std::vector<Phase> ph = parse_phases(phases);
  // The action, position and belief numbers come from `global`: evaluate it
  // even when it is not asked for, without reporting it.
  bool report_global = false;
  for (const Condition& c : conds) report_global |= c.kind == Condition::kGlobal;
  if (!report_global) conds.insert(conds.begin(), parse_condition("global"));
  if (threads <= 0) throw InputError("eval: threads must be > 0");
  LoadedModel lm = load_model(model_path, unchecked);
  apply_eval_readings(readings, test, &lm);
  if (lm.height != corpus.height || lm.width != corpus.width) {
    throw InputError("eval: the model was trained on " + std::to_string(lm.height) + "x" +
                     std::to_string(lm.width) + " maps, the test data are " +
                     std::to_string(corpus.height) + "x" + std::to_string(corpus.width));
  }
  const int window = lm.settings.window;
  check_window(corpus, window, "eval");
  configure_threads(threads);
  keep_freed_memory();
  const EvalPools pools = eval_pools(corpus, sample_options(lm.settings), lm.train_simulations);

  nlohmann::json metrics;
  metrics["model"] = lm.path;
  metrics["seed"] = seed;
  metrics["arch"] = arch_name(lm.settings.arch);
  metrics["train_simulations"] = lm.train_simulations;
  metrics["min_history"] = lm.settings.min_history;
  metrics["include_final"] = lm.settings.include_final;
  metrics["window"] = window;
  // The readings the numbers were made under (docs/fidelity.md), where they
  // are not SPEC's: results of SPEC's readings keep their bytes.
  if (nlohmann::json r = reading_values(lm.settings, lm.pad_to); !r.empty())
    metrics["readings"] = std::move(r);
  metrics["conditions"] = nlohmann::json::object();
  metrics["next_action_accuracy"] = nullptr;
  metrics["next_position_accuracy"] = nullptr;
  metrics["belief_kl"] = nullptr;
  for (const Condition& c : conds) {
    if (cancel != nullptr && cancel->load()) {
      metrics["cancelled"] = true;
      break;
    }
    const std::vector<SampleRef>& pool = c.kind == Condition::kAgent ? pools.every : pools.base;
    const PlacedSet s = place_all(corpus, pool, c, lm.settings, condition_seed(seed, c.name), true);
    std::vector<uint8_t> correct(s.refs.size(), 0);
    if (!s.refs.empty()) {
      const Batch b = encode_all(corpus, s, window, lm.settings.input_action);
      const SpsOutput o = predict(lm.net, b);
      const torch::Tensor hit = o.target.argmax(1).eq(b.target).to(torch::kUInt8).contiguous();
      std::copy(hit.data_ptr<uint8_t>(), hit.data_ptr<uint8_t>() + hit.numel(), correct.begin());
      if (c.kind == Condition::kGlobal) {
        metrics["next_action_accuracy"] = accuracy(o.action, b.action);
        metrics["next_position_accuracy"] = accuracy(o.position, b.position);
        if (o.belief.defined() && b.belief_mask.sum().item<double>() > 0) {
          metrics["belief_kl"] =
              ((belief_kl(o.belief, b.belief) * b.belief_mask).sum() / b.belief_mask.sum())
                  .item<double>();
        }
      }
    }
    if (c.kind != Condition::kGlobal || report_global)
      metrics["conditions"][c.name] = condition_entry(s, &correct, ph);
  }
  return metrics;
}

}  // namespace tom::sps
