// tomsweep's messages <-> the idlc-generated C types (idl/tomsweep.idl), the
// topic names and QoS presets. Builds C samples and reads them; every DDS call
// is in dds.cc.
#include "workers/protocol/protocol.h"

#include <functional>
#include <vector>

#include "coordinator/campaign/job.h"
#include "tomsweep.h"

namespace tom::protocol {

using dds::kInfinite;
using dds::detail::TypeOps;

namespace {

// A C string pointing into s, for the duration of one dds_* call that only
// reads it (write, dispose, unregister never keep or modify the sample).
char* borrow(const std::string& s) {
  return const_cast<char*>(s.c_str());
}
std::string copy(const char* s) {
  return s ? std::string(s) : std::string();
}

static_assert(static_cast<int>(JobState::kPending) == tomsweep_JOB_PENDING &&
                  static_cast<int>(JobState::kAssigned) == tomsweep_JOB_ASSIGNED &&
                  static_cast<int>(JobState::kRunning) == tomsweep_JOB_RUNNING &&
                  static_cast<int>(JobState::kDone) == tomsweep_JOB_DONE &&
                  static_cast<int>(JobState::kFailed) == tomsweep_JOB_FAILED,
              "JobState must mirror tomsweep_JobState");
static_assert(static_cast<int>(JobKind::kPlan) == tomsweep_JOB_PLANNER &&
                  static_cast<int>(JobKind::kTrain) == tomsweep_JOB_TRAINER,
              "JobKind must mirror tomsweep_JobKind");
// The names come from coordinator/campaign/job.h, so the enums must agree there too.
static_assert(static_cast<int>(JobState::kPending) == static_cast<int>(coord::JobState::kPending) &&
                  static_cast<int>(JobState::kAssigned) ==
                      static_cast<int>(coord::JobState::kAssigned) &&
                  static_cast<int>(JobState::kRunning) ==
                      static_cast<int>(coord::JobState::kRunning) &&
                  static_cast<int>(JobState::kDone) == static_cast<int>(coord::JobState::kDone) &&
                  static_cast<int>(JobState::kFailed) == static_cast<int>(coord::JobState::kFailed),
              "JobState must mirror coord::JobState");
static_assert(static_cast<int>(JobKind::kPlan) == static_cast<int>(coord::JobKind::kPlan) &&
                  static_cast<int>(JobKind::kTrain) == static_cast<int>(coord::JobKind::kTrain),
              "JobKind must mirror coord::JobKind");
static_assert(static_cast<int>(CampaignState::kRunning) == tomsweep_CAMPAIGN_RUNNING &&
                  static_cast<int>(CampaignState::kDone) == tomsweep_CAMPAIGN_DONE &&
                  static_cast<int>(CampaignState::kFailed) == tomsweep_CAMPAIGN_FAILED &&
                  static_cast<int>(CampaignState::kStopped) == tomsweep_CAMPAIGN_STOPPED,
              "CampaignState must mirror tomsweep_CampaignState");

// Enum values from the wire may be anything a foreign writer sent; keep the
// number, the reader validates it.
template <class E, class C>
E enum_from_c(C v) {
  return static_cast<E>(static_cast<int32_t>(v));
}
template <class C, class E>
C enum_to_c(E v) {
  return static_cast<C>(static_cast<int32_t>(v));
}

using Fn = std::function<int32_t(const void*)>;

int32_t campaign_with_c(const void* m, const Fn& fn) {
  const auto& x = *static_cast<const Campaign*>(m);
  tomsweep_Campaign c{};
  c.campaign_id = borrow(x.campaign_id);
  c.name = borrow(x.name);
  c.spec_hash = borrow(x.spec_hash);
  c.spec_json = borrow(x.spec_json);
  c.jobs_total = x.jobs_total;
  c.jobs_pending = x.jobs_pending;
  c.jobs_assigned = x.jobs_assigned;
  c.jobs_running = x.jobs_running;
  c.jobs_done = x.jobs_done;
  c.jobs_failed = x.jobs_failed;
  c.results_duplicate = x.results_duplicate;
  c.results_rejected = x.results_rejected;
  c.state = enum_to_c<tomsweep_CampaignState>(x.state);
  c.coordinator = borrow(x.coordinator);
  c.started_unix_ms = x.started_unix_ms;
  return fn(&c);
}

void campaign_from_c(const void* p, void* m) {
  const auto& c = *static_cast<const tomsweep_Campaign*>(p);
  auto& x = *static_cast<Campaign*>(m);
  x.campaign_id = copy(c.campaign_id);
  x.name = copy(c.name);
  x.spec_hash = copy(c.spec_hash);
  x.spec_json = copy(c.spec_json);
  x.jobs_total = c.jobs_total;
  x.jobs_pending = c.jobs_pending;
  x.jobs_assigned = c.jobs_assigned;
  x.jobs_running = c.jobs_running;
  x.jobs_done = c.jobs_done;
  x.jobs_failed = c.jobs_failed;
  x.results_duplicate = c.results_duplicate;
  x.results_rejected = c.results_rejected;
  x.state = enum_from_c<CampaignState>(c.state);
  x.coordinator = copy(c.coordinator);
  x.started_unix_ms = c.started_unix_ms;
}

int32_t job_with_c(const void* m, const Fn& fn) {
  const auto& x = *static_cast<const Job*>(m);
  tomsweep_Job c{};
  c.job_id = borrow(x.job_id);
  c.campaign_id = borrow(x.campaign_id);
  c.kind = enum_to_c<tomsweep_JobKind>(x.kind);
  c.descriptor_json = borrow(x.descriptor_json);
  c.state = enum_to_c<tomsweep_JobState>(x.state);
  c.attempt = x.attempt;
  c.worker_id = borrow(x.worker_id);
  c.lease_seconds = x.lease_seconds;
  c.inputs_json = borrow(x.inputs_json);
  c.worker_participant = borrow(x.worker_participant);
  return fn(&c);
}

void job_from_c(const void* p, void* m) {
  const auto& c = *static_cast<const tomsweep_Job*>(p);
  auto& x = *static_cast<Job*>(m);
  x.job_id = copy(c.job_id);
  x.campaign_id = copy(c.campaign_id);
  x.kind = enum_from_c<JobKind>(c.kind);
  x.descriptor_json = copy(c.descriptor_json);
  x.state = enum_from_c<JobState>(c.state);
  x.attempt = c.attempt;
  x.worker_id = copy(c.worker_id);
  x.lease_seconds = c.lease_seconds;
  x.inputs_json = copy(c.inputs_json);
  x.worker_participant = copy(c.worker_participant);
}

int32_t worker_with_c(const void* m, const Fn& fn) {
  const auto& x = *static_cast<const Worker*>(m);
  std::vector<tomsweep_JobKind> roles;
  roles.reserve(x.roles.size());
  for (JobKind k : x.roles) roles.push_back(enum_to_c<tomsweep_JobKind>(k));
  std::vector<char*> running;
  running.reserve(x.running_job_ids.size());
  for (const auto& id : x.running_job_ids) running.push_back(borrow(id));

  tomsweep_Worker c{};
  c.worker_id = borrow(x.worker_id);
  c.host = borrow(x.host);
  c.pid = x.pid;
  c.roles._length = c.roles._maximum = static_cast<uint32_t>(roles.size());
  c.roles._buffer = roles.empty() ? nullptr : roles.data();
  c.roles._release = false;
  c.total_slots = x.total_slots;
  c.free_slots = x.free_slots;
  c.campaign_id = borrow(x.campaign_id);
  c.domain_id = x.domain_id;
  c.running_job_ids._length = c.running_job_ids._maximum = static_cast<uint32_t>(running.size());
  c.running_job_ids._buffer = running.empty() ? nullptr : running.data();
  c.running_job_ids._release = false;
  c.version = borrow(x.version);
  return fn(&c);
}

void worker_from_c(const void* p, void* m) {
  const auto& c = *static_cast<const tomsweep_Worker*>(p);
  auto& x = *static_cast<Worker*>(m);
  x.worker_id = copy(c.worker_id);
  x.host = copy(c.host);
  x.pid = c.pid;
  x.roles.clear();
  for (uint32_t i = 0; i < c.roles._length; ++i)
    x.roles.push_back(enum_from_c<JobKind>(c.roles._buffer[i]));
  x.total_slots = c.total_slots;
  x.free_slots = c.free_slots;
  x.campaign_id = copy(c.campaign_id);
  x.domain_id = c.domain_id;
  x.running_job_ids.clear();
  for (uint32_t i = 0; i < c.running_job_ids._length; ++i)
    x.running_job_ids.push_back(copy(c.running_job_ids._buffer[i]));
  x.version = copy(c.version);
}

int32_t progress_with_c(const void* m, const Fn& fn) {
  const auto& x = *static_cast<const Progress*>(m);
  tomsweep_Progress c{};
  c.job_id = borrow(x.job_id);
  c.attempt = x.attempt;
  c.worker_id = borrow(x.worker_id);
  c.campaign_id = borrow(x.campaign_id);
  c.epoch = x.epoch;
  c.total_epochs = x.total_epochs;
  c.step = x.step;
  c.total_steps = x.total_steps;
  c.loss = x.loss;
  c.accuracy = x.accuracy;
  c.eta_seconds = x.eta_seconds;
  c.message = borrow(x.message);
  return fn(&c);
}

void progress_from_c(const void* p, void* m) {
  const auto& c = *static_cast<const tomsweep_Progress*>(p);
  auto& x = *static_cast<Progress*>(m);
  x.job_id = copy(c.job_id);
  x.attempt = c.attempt;
  x.worker_id = copy(c.worker_id);
  x.campaign_id = copy(c.campaign_id);
  x.epoch = c.epoch;
  x.total_epochs = c.total_epochs;
  x.step = c.step;
  x.total_steps = c.total_steps;
  x.loss = c.loss;
  x.accuracy = c.accuracy;
  x.eta_seconds = c.eta_seconds;
  x.message = copy(c.message);
}

int32_t result_with_c(const void* m, const Fn& fn) {
  const auto& x = *static_cast<const Result*>(m);
  tomsweep_Result c{};
  c.job_id = borrow(x.job_id);
  c.attempt = x.attempt;
  c.worker_id = borrow(x.worker_id);
  c.campaign_id = borrow(x.campaign_id);
  c.ok = x.ok;
  c.payload_json = borrow(x.payload_json);
  c.error = borrow(x.error);
  c.dataset_id = borrow(x.dataset_id);
  c.run_seconds = x.run_seconds;
  return fn(&c);
}

void result_from_c(const void* p, void* m) {
  const auto& c = *static_cast<const tomsweep_Result*>(p);
  auto& x = *static_cast<Result*>(m);
  x.job_id = copy(c.job_id);
  x.attempt = c.attempt;
  x.worker_id = copy(c.worker_id);
  x.campaign_id = copy(c.campaign_id);
  x.ok = c.ok;
  x.payload_json = copy(c.payload_json);
  x.error = copy(c.error);
  x.dataset_id = copy(c.dataset_id);
  x.run_seconds = c.run_seconds;
}

int32_t dataset_with_c(const void* m, const Fn& fn) {
  const auto& x = *static_cast<const Dataset*>(m);
  tomsweep_Dataset c{};
  c.dataset_id = borrow(x.dataset_id);
  c.chunk_index = x.chunk_index;
  c.campaign_id = borrow(x.campaign_id);
  c.total_chunks = x.total_chunks;
  c.total_bytes = x.total_bytes;
  c.content_hash = borrow(x.content_hash);
  c.chunk._length = c.chunk._maximum = static_cast<uint32_t>(x.chunk.size());
  c.chunk._buffer = x.chunk.empty() ? nullptr : const_cast<uint8_t*>(x.chunk.data());
  c.chunk._release = false;
  return fn(&c);
}

void dataset_from_c(const void* p, void* m) {
  const auto& c = *static_cast<const tomsweep_Dataset*>(p);
  auto& x = *static_cast<Dataset*>(m);
  x.dataset_id = copy(c.dataset_id);
  x.chunk_index = c.chunk_index;
  x.campaign_id = copy(c.campaign_id);
  x.total_chunks = c.total_chunks;
  x.total_bytes = c.total_bytes;
  x.content_hash = copy(c.content_hash);
  if (c.chunk._length > 0 && c.chunk._buffer != nullptr) {
    x.chunk.assign(c.chunk._buffer, c.chunk._buffer + c.chunk._length);
  } else {
    x.chunk.clear();
  }
}

}  // namespace

const char* to_string(JobState s) {
  return coord::state_name(static_cast<coord::JobState>(s));
}

const char* to_string(JobKind k) {
  return coord::kind_name(static_cast<coord::JobKind>(k));
}

const char* to_string(CampaignState s) {
  switch (s) {
    case CampaignState::kRunning:
      return "running";
    case CampaignState::kDone:
      return "done";
    case CampaignState::kFailed:
      return "failed";
    case CampaignState::kStopped:
      return "stopped";
  }
  return "invalid";
}

}  // namespace tom::protocol

namespace tom::dds::detail {

using namespace tom::protocol;  // the messages and their converters

template <>
const TypeOps& type_ops<Campaign>() {
  static const TypeOps ops{&tomsweep_Campaign_desc, kCampaignTopic, sizeof(tomsweep_Campaign),
                           campaign_with_c, campaign_from_c};
  return ops;
}
template <>
const TypeOps& type_ops<Job>() {
  static const TypeOps ops{&tomsweep_Job_desc, kJobTopic, sizeof(tomsweep_Job), job_with_c,
                           job_from_c};
  return ops;
}
template <>
const TypeOps& type_ops<Worker>() {
  static const TypeOps ops{&tomsweep_Worker_desc, kWorkerTopic, sizeof(tomsweep_Worker),
                           worker_with_c, worker_from_c};
  return ops;
}
template <>
const TypeOps& type_ops<Progress>() {
  static const TypeOps ops{&tomsweep_Progress_desc, kProgressTopic, sizeof(tomsweep_Progress),
                           progress_with_c, progress_from_c};
  return ops;
}
template <>
const TypeOps& type_ops<Result>() {
  static const TypeOps ops{&tomsweep_Result_desc, kResultTopic, sizeof(tomsweep_Result),
                           result_with_c, result_from_c};
  return ops;
}
template <>
const TypeOps& type_ops<Dataset>() {
  static const TypeOps ops{&tomsweep_Dataset_desc, kDatasetTopic, sizeof(tomsweep_Dataset),
                           dataset_with_c, dataset_from_c};
  return ops;
}
}  // namespace tom::dds::detail

namespace tom::protocol {

namespace qos {
Qos campaign() {
  return Qos().reliable().transient_local(1).keep_last(1).autodispose(false);
}
Qos job() {
  return Qos().reliable().transient_local(1).keep_last(1).autodispose(false);
}
Qos job_reader() {
  Qos q = job();
  q.keep_last(16);
  return q;
}
Qos worker(Duration lease) {
  return Qos().reliable().transient_local(1).keep_last(1).liveliness_automatic(lease).autodispose(
      false);
}
Qos worker_reader() {
  return worker(kInfinite);
}
Qos progress() {
  return Qos().best_effort().volatile_durability().keep_last(1).autodispose(false);
}
Qos result() {
  return Qos().reliable().volatile_durability().keep_all().autodispose(false);
}
Qos dataset() {
  return Qos().reliable(std::chrono::seconds(10)).transient_local(1).keep_all().autodispose(false);
}
}  // namespace qos

bool is_startup_claim(const Campaign& c) {
  return c.state == CampaignState::kRunning && c.jobs_total == 0 && c.jobs_done == 0 &&
         c.jobs_pending == 0 && c.jobs_assigned == 0 && c.jobs_running == 0 && c.jobs_failed == 0;
}

Dataset dataset_chunk_header(const std::string& campaign, const std::string& id,
                             const std::string& content_hash, uint64_t total_bytes,
                             uint32_t total_chunks, uint32_t index) {
  Dataset c;
  c.dataset_id = id;
  c.chunk_index = index;
  c.campaign_id = campaign;
  c.total_chunks = total_chunks;
  c.total_bytes = total_bytes;
  c.content_hash = content_hash;
  return c;
}

}  // namespace tom::protocol
