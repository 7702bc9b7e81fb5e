// The results log: an append-only file of JSON lines beside a ledger
// (LEDGER.results.jsonl) holding every committed result and every completed
// dataset's metadata, each line fsync'd before the call returns. It is the
// second copy that `tomsweep recover` rebuilds a ledger from when the SQLite
// file is damaged, truncated or deleted (docs/orchestration.md "Integrity").
//
// Line format: {"sum":"<16 hex>","rec":{...}} where sum is the FNV-1a 64 hash
// of the exact bytes of the rec object as written, so a flipped byte, a torn
// write or an edited line is detected. Record types ("type" in rec):
//   campaign  {name, spec_hash, spec}            first line, once
//   result    {job, attempt, worker, payload, committed}
//   dataset   {id, content_hash, total_size, chunk_count, chunk_size, file}
//             file = name of the dataset copy in LEDGER.datasets/
//   dropped   {job, why}  recover could not restore the job's result (e.g. its
//             dataset copy is gone): earlier results of the job no longer count
//
// Thread-safety: a ResultsLog is not thread-safe (the Ledger serialises it).
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace tom::coord {

// LEDGER.results.jsonl and LEDGER.datasets/ for a ledger at `ledger_path`.
std::string results_log_path(const std::string& ledger_path);
std::string dataset_copies_dir(const std::string& ledger_path);

// One line for `rec` (with its checksum and the trailing newline).
std::string encode_log_line(const nlohmann::json& rec);
// What decode_log_line read: the record, or why the line is not one.
struct DecodedLine {
  std::optional<nlohmann::json> record;  // empty if the line is not a well-formed record
  std::string why;                       // set when record is empty
};
// The record of one line (without its newline), checked against its checksum.
DecodedLine decode_log_line(const std::string& line);

// What a results log holds, in file order.
struct LogContents {
  bool exists = false;
  std::optional<nlohmann::json> header;  // the campaign record
  std::vector<nlohmann::json> results;   // result records (minus dropped jobs')
  std::vector<nlohmann::json> dropped;   // dropped records
  std::vector<nlohmann::json> datasets;  // dataset records
  std::vector<std::string> damaged;      // "PATH:LINE: why" for every bad line but a torn tail
  bool torn_tail = false;                // the last line has no newline (a write cut short)
};
// Reads the whole log at `path` (missing file: exists = false). Throws
// tom::IoError naming the path if it cannot be read.
LogContents read_results_log(const std::string& path);

// An open results log, appending only.
class ResultsLog {
 public:
  // Opens (creating) the log at `path`. A torn last line (no newline) is cut
  // off first so that the next record starts on a line of its own. Throws
  // tom::IoError "PATH: cannot open results log: REASON".
  explicit ResultsLog(std::string path);
  ~ResultsLog();
  ResultsLog(const ResultsLog&) = delete;
  ResultsLog& operator=(const ResultsLog&) = delete;

  // Appends `rec` as one line and fsyncs. Throws tom::IoError
  // "PATH: cannot append to the results log: REASON" (e.g. disk full).
  void append(const nlohmann::json& rec);
  // Appends every record of `recs` (one write) with a single fsync. Same
  // errors as append.
  void append(const std::vector<nlohmann::json>& recs);
  const std::string& path() const { return path_; }

 private:
  std::string path_;
  int fd_ = -1;
};

}  // namespace tom::coord
