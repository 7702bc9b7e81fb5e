// Ledger::recover: a ledger rebuilt from its results log and the dataset
// copies beside it (docs/orchestration.md "Integrity").
#include <sqlite3.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <map>
#include <mutex>
#include <set>
#include <string>

#include "coordinator/ledger/ledger.h"
#include "coordinator/ledger/ledger_internal.h"
#include "sim/base/error.h"

namespace tom::coord {

using nlohmann::json;
using namespace internal;

namespace {

// The results log beside ledger `path`, checked to be of campaign `spec`.
LogContents read_log_to_recover(const std::string& path, const json& spec) {
  const std::string lp = results_log_path(path);
  LogContents log = read_results_log(lp);
  if (!log.exists) throw InputError(lp + ": no results log beside the ledger: nothing to recover");
  if (!log.header) throw InputError(lp + ": the results log has no campaign record");
  const std::string hash = json_hash(spec);
  if (log.header->value("spec_hash", "") != hash)
    throw InputError(lp + ": the results log is of campaign '" + log.header->value("name", "") +
                     "' (" + log.header->value("spec_hash", "") + "), not of the campaign given (" +
                     hash + ")");
  return log;
}

// Moves the damaged ledger and its -wal/-shm to PATH.damaged-N (the first
// free N), naming each in `rep`.
void move_damaged_aside(const std::string& path, RecoverReport& rep) {
  namespace fs = std::filesystem;
  std::error_code ec;
  int n = 1;
  while (fs::exists(path + ".damaged-" + std::to_string(n), ec)) ++n;
  const std::string aside = path + ".damaged-" + std::to_string(n);
  for (const char* suffix : {"", "-wal", "-shm"}) {
    const std::string from = path + suffix;
    if (!fs::exists(from, ec)) continue;
    fs::rename(from, aside + suffix, ec);
    if (ec) throw IoError(from + ": cannot move aside: " + ec.message());
    rep.moved.push_back(aside + suffix);
  }
}

// The bytes of a dataset copy that matches its log record `d`; empty if the
// copy is missing or does not verify.
std::vector<uint8_t> verified_copy(const std::string& fpath, const json& d) {
  const std::string content_hash = d.value("content_hash", "");
  const int64_t total = d.value("total_size", int64_t{-1});
  const int count = d.value("chunk_count", 0);
  const int64_t chunk = d.value("chunk_size", int64_t{0});
  std::ifstream in(fpath, std::ios::binary);
  std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)),
                             std::istreambuf_iterator<char>());
  if (!in.good() && !in.eof()) bytes.clear();
  if (static_cast<int64_t>(bytes.size()) != total ||
      fnv1a64_hex(bytes.data(), bytes.size()) != content_hash || count < 1 || chunk < 1 ||
      (total + chunk - 1) / chunk != count)
    return {};
  return bytes;
}

// Inserts a complete dataset (its row and its chunks) at time `t`.
void insert_dataset(sqlite3* db, const json& d, const std::vector<uint8_t>& bytes, double t) {
  const std::string id = d.value("id", "");
  const int count = d.value("chunk_count", 0);
  const int64_t chunk = d.value("chunk_size", int64_t{0});
  Stmt(db,
       "INSERT INTO datasets(id, content_hash, total_size, chunk_count, complete, created, "
       "completed) VALUES (?, ?, ?, ?, 1, ?, ?)")
      .bind(1, id)
      .bind(2, d.value("content_hash", ""))
      .bind(3, d.value("total_size", int64_t{-1}))
      .bind(4, count)
      .bind(5, t)
      .bind(6, t)
      .run();
  for (int i = 0; i < count; ++i) {
    const size_t at = static_cast<size_t>(i) * static_cast<size_t>(chunk);
    const size_t len = std::min(static_cast<size_t>(chunk), bytes.size() - at);
    Stmt(db, "INSERT INTO dataset_chunks(dataset, idx, data) VALUES (?, ?, ?)")
        .bind(1, id)
        .bind(2, i)
        .bind_blob(3, bytes.data() + at, len)
        .run();
  }
}

// Restores every dataset of the log whose copy verifies and that belongs to
// a planner job (`kinds`: job -> kind); returns their ids.
std::set<std::string> restore_datasets(sqlite3* db, const std::string& path, const LogContents& log,
                                       const std::map<std::string, std::string>& kinds,
                                       const std::function<double()>& now, RecoverReport& rep) {
  std::set<std::string> datasets;
  for (const json& d : log.datasets) {
    const std::string id = d.value("id", "");
    if (datasets.count(id)) continue;
    const auto k = kinds.find(id);
    if (k == kinds.end() || k->second != "plan") {
      rep.skipped.push_back("dataset " + id + ": no planner job with this id in the campaign");
      continue;
    }
    const std::string fpath = dataset_copies_dir(path) + "/" + d.value("file", "");
    const std::vector<uint8_t> bytes = verified_copy(fpath, d);
    if (bytes.empty()) {
      rep.skipped.push_back("dataset " + id + ": copy " + fpath +
                            " missing or does not verify; its planner job runs again");
      continue;
    }
    insert_dataset(db, d, bytes, now());
    datasets.insert(id);
    ++rep.datasets;
  }
  return datasets;
}

// Inserts result record `r` (a results-log line) as the job's winning
// attempt and marks the job done.
void insert_result(sqlite3* db, const json& r) {
  const std::string job = r.value("job", "");
  const int attempt = r.value("attempt", 1);
  const std::string worker = r.value("worker", "");
  const double t = r.value("committed", 0.0);
  Stmt(db,
       "INSERT INTO attempts(job, attempt, worker, assigned, started, ended, outcome) "
       "VALUES (?, ?, ?, ?, ?, ?, 'done')")
      .bind(1, job)
      .bind(2, attempt)
      .bind(3, worker)
      .bind(4, t)
      .bind(5, t)
      .bind(6, t)
      .run();
  Stmt(db, "INSERT INTO results(job, attempt, worker, payload, committed) VALUES (?, ?, ?, ?, ?)")
      .bind(1, job)
      .bind(2, attempt)
      .bind(3, worker)
      .bind(4, canonical_dump(r.at("payload")))
      .bind(5, t)
      .run();
  Stmt(db,
       "UPDATE jobs SET state = 'done', attempt = ?, worker = ?, updated = ?, finished = ? "
       "WHERE id = ?")
      .bind(1, attempt)
      .bind(2, worker)
      .bind(3, t)
      .bind(4, t)
      .bind(5, job)
      .run();
}

// What restore_results did.
struct RestoredResults {
  std::set<std::string> jobs;  // jobs whose result was restored
  std::vector<json> dropped;   // "dropped" log records of results not restored
};

// Restores the first result of each job among `all` (the log's, then those
// only the damaged ledger had): skipped for a job not in the campaign, or a
// planner job whose dataset was not restored.
RestoredResults restore_results(sqlite3* db, const std::vector<const json*>& all,
                                const std::set<std::string>& in_log,
                                const std::map<std::string, std::string>& kinds,
                                const std::set<std::string>& datasets, RecoverReport& rep) {
  RestoredResults out;
  for (const json* rp : all) {
    const json& r = *rp;
    const std::string job = r.value("job", "");
    if (out.jobs.count(job)) continue;
    const auto k = kinds.find(job);
    if (k == kinds.end()) {
      rep.skipped.push_back("result of " + job + ": no such job in the campaign");
      continue;
    }
    if (k->second == "plan" && !datasets.count(job)) {
      rep.skipped.push_back("result of " + job + ": its dataset could not be restored");
      out.dropped.push_back({{"type", "dropped"}, {"job", job}, {"why", "dataset copy missing"}});
      continue;
    }
    insert_result(db, r);
    out.jobs.insert(job);
    ++rep.results;
    if (!in_log.count(job)) ++rep.extra_from_old;
  }
  return out;
}

// Whatever the damaged ledger at `path` can still give, as results-log
// records; nothing if it is gone or unreadable (the log is all there is).
std::vector<json> readable_results(const std::string& path) {
  std::vector<json> out;
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) return out;
  try {
    auto old = Ledger::open_existing(path);
    for (const ResultRecord& r : old->results())
      out.push_back(result_record(r.job, r.attempt, r.worker, r.payload, r.committed));
  } catch (const std::exception&) {
    // unreadable: the log is all there is
  }
  return out;
}

}  // namespace

RecoverReport Ledger::recover(const std::string& path, const json& spec,
                              const std::vector<Job>& jobs) {
  const LogContents log = read_log_to_recover(path, spec);
  RecoverReport rep;
  rep.torn_tail = log.torn_tail;
  for (const std::string& d : log.damaged) rep.skipped.push_back("damaged line " + d);
  const std::vector<json> old_results = readable_results(path);  // results only it may have
  move_damaged_aside(path, rep);
  std::unique_ptr<Ledger> l(new Ledger(path, {}));
  l->open_db(true);
  l->load_or_store_spec(&spec);
  l->insert_jobs(jobs);
  l->restore(log, old_results, rep);
  return rep;
}

void Ledger::restore(const LogContents& log, const std::vector<json>& old_results,
                     RecoverReport& rep) {
  std::lock_guard<std::mutex> g(mu_);
  Tx tx(db_);
  std::map<std::string, std::string> kinds;  // job -> kind
  {
    Stmt s(db_, "SELECT id, kind FROM jobs");
    while (s.step()) kinds[s.text(0)] = s.text(1);
  }
  const std::set<std::string> datasets = restore_datasets(
      db_, path_, log, kinds, [&] { return now(); }, rep);
  std::set<std::string> in_log;
  for (const json& r : log.results) in_log.insert(r.value("job", ""));
  std::vector<const json*> all;
  for (const json& r : log.results) all.push_back(&r);
  for (const json& r : old_results)
    if (!in_log.count(r.value("job", ""))) all.push_back(&r);
  const RestoredResults restored = restore_results(db_, all, in_log, kinds, datasets, rep);
  event_locked(EventKind::kRecovered, "", "",
               std::to_string(rep.results) + " result(s) and " + std::to_string(rep.datasets) +
                   " dataset(s) restored from " + results_log_path(path_));
  tx.commit();
  for (const json* rp : all)
    if (!in_log.count(rp->value("job", "")) && restored.jobs.count(rp->value("job", "")))
      append_log_locked(*rp);
  for (const json& d : restored.dropped)
    if (in_log.count(d.value("job", ""))) append_log_locked(d);
}

}  // namespace tom::coord
