#include "workers/nodes/outbox.h"

#include <filesystem>
#include <fstream>
#include <utility>

#include <nlohmann/json.hpp>

#include "sim/base/files.h"

namespace tom::workers {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

std::string key(const std::string& job, uint32_t attempt) {
  return job + "#" + std::to_string(attempt);
}

json to_json(const protocol::Result& r) {
  return {{"job_id", r.job_id},
          {"attempt", r.attempt},
          {"worker_id", r.worker_id},
          {"campaign_id", r.campaign_id},
          {"ok", r.ok},
          {"payload_json", r.payload_json},
          {"error", r.error},
          {"dataset_id", r.dataset_id},
          {"run_seconds", r.run_seconds}};
}

// Throws nlohmann's exceptions for a missing or ill-typed field.
protocol::Result result_from_json(const json& j) {
  protocol::Result r;
  r.job_id = j.at("job_id");
  r.attempt = j.at("attempt");
  r.worker_id = j.at("worker_id");
  r.campaign_id = j.at("campaign_id");
  r.ok = j.at("ok");
  r.payload_json = j.at("payload_json");
  r.error = j.at("error");
  r.dataset_id = j.at("dataset_id");
  r.run_seconds = j.at("run_seconds");
  return r;
}

}  // namespace

Outbox::Outbox(std::string dir) : dir_(std::move(dir)) {
  fs::create_directories(dir_);
}

std::vector<std::string> Outbox::load(const std::string& campaign) {
  std::vector<std::string> problems;
  for (const auto& e : fs::directory_iterator(dir_)) {
    if (e.path().extension() != ".json") continue;
    try {
      std::ifstream in(e.path());
      const protocol::Result r = result_from_json(json::parse(in));
      if (!campaign.empty() && r.campaign_id != campaign) continue;
      held_[key(r.job_id, r.attempt)] = r;
    } catch (const std::exception& ex) {
      problems.push_back(e.path().string() + ": " + ex.what());
    }
  }
  return problems;
}

void Outbox::add(const protocol::Result& r) {
  held_[key(r.job_id, r.attempt)] = r;  // re-sent even if not on disk
  write_file_atomically(path(r.job_id, r.attempt), to_json(r).dump());
}

bool Outbox::contains(const std::string& job, uint32_t attempt) const {
  return held_.count(key(job, attempt)) > 0;
}

std::vector<protocol::Result> Outbox::acknowledge_done(const std::string& job) {
  return remove_if(job, [](const protocol::Result&) { return true; });
}

std::vector<protocol::Result> Outbox::acknowledge_failed(const std::string& job) {
  return remove_if(job, [](const protocol::Result& r) { return !r.ok; });
}

std::vector<protocol::Result> Outbox::remove_if(
    const std::string& job, const std::function<bool(const protocol::Result&)>& drop) {
  std::vector<protocol::Result> dropped;
  for (auto it = held_.begin(); it != held_.end();) {
    if (it->second.job_id == job && drop(it->second)) {
      std::error_code ec;
      fs::remove(path(it->second.job_id, it->second.attempt), ec);
      dropped.push_back(std::move(it->second));
      it = held_.erase(it);
    } else {
      ++it;
    }
  }
  return dropped;
}

void Outbox::for_each(const std::function<void(const protocol::Result&)>& fn) const {
  for (const auto& [k, r] : held_) fn(r);
}

std::string Outbox::path(const std::string& job, uint32_t attempt) const {
  return dir_ + "/" + job + "-" + std::to_string(attempt) + ".json";
}

}  // namespace tom::workers
