#include "coordinator/ledger/results_log.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "coordinator/campaign/campaign.h"
#include "sim/base/error.h"
#include "sim/base/files.h"

namespace tom::coord {

using nlohmann::json;

namespace {

const char kPrefix[] = "{\"sum\":\"";  // then 16 hex digits
const char kMiddle[] = "\",\"rec\":";  // then the record, then "}"
constexpr size_t kPrefixLen = sizeof kPrefix - 1;
constexpr size_t kMiddleLen = sizeof kMiddle - 1;
constexpr size_t kSumLen = 16;

std::string errno_text() {
  return std::strerror(errno);
}

}  // namespace

std::string results_log_path(const std::string& ledger_path) {
  return ledger_path + ".results.jsonl";
}

std::string dataset_copies_dir(const std::string& ledger_path) {
  return ledger_path + ".datasets";
}

std::string encode_log_line(const json& rec) {
  const std::string body = canonical_dump(rec);
  return kPrefix + fnv1a64_hex(body.data(), body.size()) + kMiddle + body + "}\n";
}

DecodedLine decode_log_line(const std::string& line) {
  auto bad = [](const std::string& why) { return DecodedLine{std::nullopt, why}; };
  if (line.size() < kPrefixLen + kSumLen + kMiddleLen + 3 ||
      line.compare(0, kPrefixLen, kPrefix) != 0 ||
      line.compare(kPrefixLen + kSumLen, kMiddleLen, kMiddle) != 0 || line.back() != '}')
    return bad("not a results-log line");
  const std::string sum = line.substr(kPrefixLen, kSumLen);
  const size_t at = kPrefixLen + kSumLen + kMiddleLen;
  const std::string body = line.substr(at, line.size() - at - 1);
  if (fnv1a64_hex(body.data(), body.size()) != sum) return bad("checksum mismatch");
  json rec;
  try {
    rec = json::parse(body);
  } catch (const json::exception& e) {
    return bad(std::string("record is not JSON: ") + e.what());
  }
  if (!rec.is_object() || !rec.contains("type") || !rec["type"].is_string())
    return bad("record has no type");
  return {std::move(rec), ""};
}

LogContents read_results_log(const std::string& path) {
  LogContents c;
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) return c;
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError(path + ": cannot read the results log");
  c.exists = true;
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string all = ss.str();
  size_t pos = 0, lineno = 0;
  while (pos < all.size()) {
    ++lineno;
    const size_t nl = all.find('\n', pos);
    if (nl == std::string::npos) {
      c.torn_tail = true;  // a write cut short by a crash; never acknowledged
      break;
    }
    const std::string line = all.substr(pos, nl - pos);
    pos = nl + 1;
    const DecodedLine decoded = decode_log_line(line);
    if (!decoded.record) {
      c.damaged.push_back(path + ":" + std::to_string(lineno) + ": " + decoded.why);
      continue;
    }
    const auto& rec = decoded.record;
    const std::string type = (*rec)["type"];
    if (type == "campaign") {
      if (!c.header) c.header = *rec;
    } else if (type == "result") {
      c.results.push_back(*rec);
    } else if (type == "dropped") {
      // recover could not restore this job's result: it runs again.
      const std::string job = rec->value("job", "");
      c.results.erase(std::remove_if(c.results.begin(), c.results.end(),
                                     [&](const json& r) { return r.value("job", "") == job; }),
                      c.results.end());
      c.dropped.push_back(*rec);
    } else if (type == "dataset") {
      c.datasets.push_back(*rec);
    } else {
      c.damaged.push_back(path + ":" + std::to_string(lineno) + ": unknown record type '" + type +
                          "'");
    }
  }
  return c;
}

ResultsLog::ResultsLog(std::string path) : path_(std::move(path)) {
  fd_ = ::open(path_.c_str(), O_RDWR | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (fd_ < 0) throw IoError(path_ + ": cannot open results log: " + errno_text());
  // Cut a torn tail so the next line stands alone.
  struct stat st {};
  if (::fstat(fd_, &st) == 0 && st.st_size > 0) {
    std::ifstream in(path_, std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    const std::string all = ss.str();
    const size_t last_nl = all.rfind('\n');
    const size_t keep = last_nl == std::string::npos ? 0 : last_nl + 1;
    if (keep < all.size() && ::ftruncate(fd_, static_cast<off_t>(keep)) != 0) {
      const std::string e = errno_text();
      ::close(fd_);
      fd_ = -1;
      throw IoError(path_ + ": cannot open results log: " + e);
    }
  }
}

ResultsLog::~ResultsLog() {
  if (fd_ >= 0) ::close(fd_);
}

void ResultsLog::append(const json& rec) {
  append(std::vector<json>{rec});
}

void ResultsLog::append(const std::vector<json>& recs) {
  std::string lines;
  for (const json& rec : recs) lines += encode_log_line(rec);
  if (!write_all(fd_, lines.data(), lines.size()) || ::fsync(fd_) != 0)
    throw IoError(path_ + ": cannot append to the results log: " + errno_text());
}

}  // namespace tom::coord
