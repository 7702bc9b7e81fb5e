// A worker's outbox: the results it finished that the coordinator has not yet
// acknowledged, at most one per (job id, attempt). Each is kept on disk as
// <dir>/<job>-<attempt>.json, so it survives a restart of the worker, and the
// worker re-sends everything held until the coordinator's Job sample says the
// job is done (every entry of it dropped) or failed for good (its failure
// reports dropped; a valid result stays until the job is done). A cancelled
// job never gets here: it has no result. DDS-free; the worker node sends.
//
// Not thread-safe: one thread (the worker's loop) owns an Outbox.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "workers/protocol/protocol.h"

namespace tom::workers {

class Outbox {
 public:
  // Keeps its files in `dir` (created if missing; throws
  // std::filesystem::filesystem_error if it cannot be). Starts empty: load()
  // reads what an earlier process left.
  explicit Outbox(std::string dir);

  // Adds the result files in the folder, only those of `campaign` unless it
  // is empty. Returns one line per file that could not be read ("<path>:
  // <why>"); such files are neither held nor removed.
  std::vector<std::string> load(const std::string& campaign = "");

  // Holds `r` (replacing an entry of the same job and attempt), then writes
  // it to disk atomically. The entry is held even if the write throws
  // (tom::IoError naming the path, from tom::write_file_atomically),
  // so it is still re-sent while the worker lives.
  void add(const protocol::Result& r);

  // Whether a result of this job and attempt is held.
  bool contains(const std::string& job, uint32_t attempt) const;
  bool empty() const { return held_.empty(); }
  std::size_t size() const { return held_.size(); }

  // The coordinator committed `job`: drops every entry of it, files too.
  // Returns the dropped entries (empty if none was held).
  std::vector<protocol::Result> acknowledge_done(const std::string& job);
  // The coordinator failed `job` for good: drops its failure reports only.
  // Returns the dropped entries.
  std::vector<protocol::Result> acknowledge_failed(const std::string& job);

  // Calls fn for every held result, ordered by job id and then by the
  // attempt's decimal spelling (the order the worker re-sends them in).
  void for_each(const std::function<void(const protocol::Result&)>& fn) const;

  // The file of one entry.
  std::string path(const std::string& job, uint32_t attempt) const;

 private:
  // Drops the entries of `job` that `drop` selects; returns them.
  std::vector<protocol::Result> remove_if(const std::string& job,
                                          const std::function<bool(const protocol::Result&)>& drop);

  std::string dir_;
  std::map<std::string, protocol::Result> held_;  // "job#attempt" -> result
};

}  // namespace tom::workers
