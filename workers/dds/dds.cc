// The generic RAII layer over the Cyclone DDS C API (workers/dds/dds.h). With
// dds_dynamic.cc and dds_config.cc, the only files of tomsweep that call dds_*.
#include "workers/dds/dds.h"

#include <dds/dds.h>
#include <dds/ddsi/ddsi_serdata.h>

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <map>
#include <mutex>
#include <sstream>
#include <type_traits>
#include <utility>

#include "workers/dds/c_api.h"

namespace tom::dds {

static_assert(std::is_same_v<Handle, dds_entity_t>, "Handle must be dds_entity_t");
static_assert(std::is_same_v<InstanceHandle, dds_instance_handle_t>,
              "InstanceHandle must be dds_instance_handle_t");

namespace {

using capi::check;
using capi::to_dds;

// ---------------------------------------------------------------------------
// Small helpers

std::string with_topic(const char* call, const std::string& topic) {
  return std::string(call) + " [" + topic + "]";
}

// A waitset that is deleted however the scope is left.
class ScopedWaitSet {
 public:
  ScopedWaitSet(Handle entity, const char* what) {
    const Handle pp = check(dds_get_participant(entity), "dds_get_participant");
    ws_ = check(dds_create_waitset(pp), std::string("dds_create_waitset for ") + what);
  }
  ~ScopedWaitSet() { dds_delete(ws_); }
  ScopedWaitSet(const ScopedWaitSet&) = delete;
  ScopedWaitSet& operator=(const ScopedWaitSet&) = delete;
  void attach(Handle e) { check(dds_waitset_attach(ws_, e, 0), "dds_waitset_attach"); }
  // Waits until the deadline at most; false if nothing triggered.
  bool wait_until(std::chrono::steady_clock::time_point deadline) {
    const auto left = deadline - std::chrono::steady_clock::now();
    if (left <= Duration::zero()) return false;
    dds_attach_t x = 0;
    return check(dds_waitset_wait(ws_, &x, 1, to_dds(left)), "dds_waitset_wait") > 0;
  }

 private:
  Handle ws_ = 0;
};

std::chrono::steady_clock::time_point deadline_after(Duration timeout) {
  const auto now = std::chrono::steady_clock::now();
  if (timeout >= std::chrono::steady_clock::time_point::max() - now) {
    return std::chrono::steady_clock::time_point::max();
  }
  return now + std::chrono::duration_cast<std::chrono::steady_clock::duration>(timeout);
}

const dds_topic_descriptor_t* descriptor_of(const detail::TypeOps& ops) {
  return static_cast<const dds_topic_descriptor_t*>(ops.descriptor);
}

// ---------------------------------------------------------------------------
// Explicitly configured domains, shared by the participants of this process.

struct DomainRef {
  Handle handle;
  std::string config;
  ~DomainRef();
};

std::mutex& domains_mutex() {
  static std::mutex m;
  return m;
}

std::map<uint32_t, std::weak_ptr<DomainRef>>& domains() {
  static std::map<uint32_t, std::weak_ptr<DomainRef>> d;
  return d;
}

DomainRef::~DomainRef() {
  // Under the lock, so a new domain with this id is only created once this
  // one is gone.
  std::lock_guard<std::mutex> lock(domains_mutex());
  dds_delete(handle);
}

std::shared_ptr<DomainRef> acquire_domain(uint32_t id, const std::string& config) {
  std::lock_guard<std::mutex> lock(domains_mutex());
  auto& map = domains();
  if (auto it = map.find(id); it != map.end()) {
    if (auto live = it->second.lock()) {
      if (live->config != config) {
        throw Error("dds_create_domain(" + std::to_string(id) +
                        "): already configured differently in this process",
                    DDS_RETCODE_PRECONDITION_NOT_MET);
      }
      return live;
    }
  }
  const Handle h = dds_create_domain(id, config.c_str());
  if (h < 0) {
    const std::string hint = h == DDS_RETCODE_PRECONDITION_NOT_MET
                                 ? " (a participant without explicit config already uses it)"
                                 : " (is the configuration valid? Cyclone logs why on stderr)";
    throw Error("dds_create_domain(" + std::to_string(id) + ")" + hint, h);
  }
  auto ref = std::shared_ptr<DomainRef>(new DomainRef{h, config});
  map[id] = ref;
  return ref;
}

}  // namespace

// ---------------------------------------------------------------------------
// Error, names, Guid

std::string to_hex(const Guid& g) {
  static const char* kDigits = "0123456789abcdef";
  std::string s;
  for (uint8_t b : g) {
    s += kDigits[b >> 4];
    s += kDigits[b & 15];
  }
  return s;
}

Error::Error(const std::string& call, int32_t code)
    : std::runtime_error(call + ": " + dds_strretcode(code)), code_(code) {}

const char* to_string(InstanceState s) {
  switch (s) {
    case InstanceState::kAlive:
      return "alive";
    case InstanceState::kDisposed:
      return "disposed";
    case InstanceState::kNoWriters:
      return "no-writers";
  }
  return "invalid";
}

// ---------------------------------------------------------------------------
// Configuration

std::string local_config(const LocalConfig& s) {
  if (s.max_participant_index > 119) {
    throw std::invalid_argument("local_config: max_participant_index " +
                                std::to_string(s.max_participant_index) + " > 119");
  }
  const auto lease_ms = std::chrono::duration_cast<std::chrono::milliseconds>(s.participant_lease);
  if (lease_ms.count() <= 0) {
    throw std::invalid_argument("local_config: participant_lease must be positive");
  }
  const std::string lease = lease_ms.count() % 1000 == 0
                                ? std::to_string(lease_ms.count() / 1000) + "s"
                                : std::to_string(lease_ms.count()) + "ms";
  std::ostringstream x;
  x << "<CycloneDDS xmlns=\"https://cdds.io/config\">"
    << "<Domain Id=\"any\">"
    << "<General>"
    << "<Interfaces><NetworkInterface address=\"127.0.0.1\"/></Interfaces>"
    << "<AllowMulticast>false</AllowMulticast>"
    << "<MaxMessageSize>65000B</MaxMessageSize>"
    << "<MaxRexmitMessageSize>65000B</MaxRexmitMessageSize>"
    << "<FragmentSize>64000B</FragmentSize>"
    << "</General>"
    << "<Discovery>"
    << "<ParticipantIndex>auto</ParticipantIndex>"
    << "<MaxAutoParticipantIndex>" << s.max_participant_index << "</MaxAutoParticipantIndex>"
    << "<Peers><Peer Address=\"127.0.0.1\"/></Peers>"
    << "<LeaseDuration>" << lease << "</LeaseDuration>"
    << "</Discovery>"
    << "<Internal>"
    << "<SocketReceiveBufferSize min=\"default\" max=\"4MiB\"/>"
    << "<SocketSendBufferSize min=\"64KiB\" max=\"4MiB\"/>"
    << "<Watermarks><WhcHigh>4MiB</WhcHigh><WhcHighInit>1MiB</WhcHighInit></Watermarks>"
    << "<MaxQueuedRexmitBytes>8MiB</MaxQueuedRexmitBytes>"
    << "</Internal>"
    << "</Domain>"
    << "</CycloneDDS>";
  return x.str();
}

std::string config_file(const std::string& path) {
  std::error_code ec;
  const auto abs = std::filesystem::absolute(path, ec);
  if (ec || !std::filesystem::is_regular_file(abs, ec)) {
    throw std::invalid_argument("DDS config file " + path + " does not exist");
  }
  return "file://" + abs.string();
}

// ---------------------------------------------------------------------------
// QoS

Qos::Qos() : q_(dds_create_qos()) {}
Qos::~Qos() {
  if (q_) dds_delete_qos(static_cast<dds_qos_t*>(q_));
}
Qos::Qos(const Qos& o) : q_(dds_create_qos()) {
  check(dds_copy_qos(static_cast<dds_qos_t*>(q_), static_cast<const dds_qos_t*>(o.q_)),
        "dds_copy_qos");
}
Qos& Qos::operator=(const Qos& o) {
  if (this != &o) {
    Qos tmp(o);
    std::swap(q_, tmp.q_);
  }
  return *this;
}
Qos::Qos(Qos&& o) noexcept : q_(std::exchange(o.q_, nullptr)) {}
Qos& Qos::operator=(Qos&& o) noexcept {
  std::swap(q_, o.q_);
  return *this;
}

#define TOM_Q static_cast<dds_qos_t*>(q_)

Qos& Qos::reliable(Duration max_blocking) {
  dds_qset_reliability(TOM_Q, DDS_RELIABILITY_RELIABLE, to_dds(max_blocking));
  return *this;
}
Qos& Qos::best_effort() {
  dds_qset_reliability(TOM_Q, DDS_RELIABILITY_BEST_EFFORT, 0);
  return *this;
}
Qos& Qos::volatile_durability() {
  dds_qset_durability(TOM_Q, DDS_DURABILITY_VOLATILE);
  return *this;
}
Qos& Qos::transient_local(int32_t depth) {
  dds_qset_durability(TOM_Q, DDS_DURABILITY_TRANSIENT_LOCAL);
  // Cyclone keeps transient-local data per the durability-service history.
  if (depth <= 0) {
    dds_qset_durability_service(TOM_Q, 0, DDS_HISTORY_KEEP_ALL, 1, DDS_LENGTH_UNLIMITED,
                                DDS_LENGTH_UNLIMITED, DDS_LENGTH_UNLIMITED);
  } else {
    dds_qset_durability_service(TOM_Q, 0, DDS_HISTORY_KEEP_LAST, depth, DDS_LENGTH_UNLIMITED,
                                DDS_LENGTH_UNLIMITED, DDS_LENGTH_UNLIMITED);
  }
  return *this;
}
Qos& Qos::keep_last(int32_t depth) {
  dds_qset_history(TOM_Q, DDS_HISTORY_KEEP_LAST, depth);
  return *this;
}
Qos& Qos::keep_all() {
  dds_qset_history(TOM_Q, DDS_HISTORY_KEEP_ALL, DDS_LENGTH_UNLIMITED);
  return *this;
}
Qos& Qos::liveliness_automatic(Duration lease) {
  dds_qset_liveliness(TOM_Q, DDS_LIVELINESS_AUTOMATIC, to_dds(lease));
  return *this;
}
Qos& Qos::resource_limits(int32_t max_samples, int32_t max_instances,
                          int32_t max_samples_per_instance) {
  dds_qset_resource_limits(TOM_Q, max_samples, max_instances, max_samples_per_instance);
  return *this;
}
Qos& Qos::autodispose(bool on) {
  dds_qset_writer_data_lifecycle(TOM_Q, on);
  return *this;
}
Qos& Qos::entity_name(const std::string& name) {
  dds_qset_entity_name(TOM_Q, name.c_str());
  return *this;
}

Qos& Qos::ignore_own_participant() {
  dds_qset_ignorelocal(TOM_Q, DDS_IGNORELOCAL_PARTICIPANT);
  return *this;
}

#undef TOM_Q

// ---------------------------------------------------------------------------
// Entity

Entity::Entity(Entity&& o) noexcept : h_(std::exchange(o.h_, 0)) {}
Entity& Entity::operator=(Entity&& o) noexcept {
  if (this != &o) {
    reset();
    h_ = std::exchange(o.h_, 0);
  }
  return *this;
}
Entity::~Entity() {
  reset();
}
void Entity::adopt(Handle h) noexcept {
  reset();
  h_ = h;
}
void Entity::reset() noexcept {
  // An already deleted child (its participant went first) reports
  // ALREADY_DELETED / BAD_PARAMETER; nothing to do then.
  if (h_ > 0) dds_delete(h_);
  h_ = 0;
}
InstanceHandle Entity::instance_handle() const {
  dds_instance_handle_t ih = 0;
  check(dds_get_instance_handle(h_, &ih), "dds_get_instance_handle");
  return ih;
}

// ---------------------------------------------------------------------------
// Participant

Participant::Participant(uint32_t domain_id, const std::string& config) : domain_id_(domain_id) {
  if (!config.empty()) domain_ = acquire_domain(domain_id, config);
  adopt(check(dds_create_participant(domain_id, nullptr, nullptr),
              "dds_create_participant(" + std::to_string(domain_id) + ")"));
}

Guid Participant::guid() const {
  dds_guid_t g;
  check(dds_get_guid(handle(), &g), "dds_get_guid");
  return capi::to_guid(g);
}

Participant::~Participant() {
  reset();  // before the domain it lives in
}

Participant& Participant::operator=(Participant&& o) noexcept {
  if (this != &o) {
    reset();
    domain_.reset();
    Entity::operator=(std::move(o));
    domain_id_ = o.domain_id_;
    domain_ = std::move(o.domain_);
  }
  return *this;
}

// ---------------------------------------------------------------------------
// Topic

TopicBase::TopicBase(const Participant& p, const detail::TypeOps& ops, const std::string& name)
    : Entity(), name_(name.empty() ? ops.topic_name : name), ops_(&ops) {
  adopt(check(dds_create_topic(p.handle(), descriptor_of(ops), name_.c_str(), nullptr, nullptr),
              with_topic("dds_create_topic", name_)));
}

// ---------------------------------------------------------------------------
// Writer

WriterBase::WriterBase(const Participant& p, const TopicBase& t, const Qos& q)
    : Entity(), ops_(&t.ops()), topic_(t.name()) {
  adopt(check(
      dds_create_writer(p.handle(), t.handle(), static_cast<const dds_qos_t*>(q.native()), nullptr),
      with_topic("dds_create_writer", topic_)));
  // Only matching may trigger a WaitSet attached to the writer.
  check(dds_set_status_mask(handle(), DDS_PUBLICATION_MATCHED_STATUS),
        with_topic("dds_set_status_mask", topic_));
}

// The local reader that shows the writer's serialised type, then the type.
// The type belongs to the topic, which the writer keeps alive.
struct WriterBase::ExactSize {
  Handle probe = 0;
  const ddsi_sertype* type = nullptr;
  ~ExactSize() {
    if (probe > 0) dds_delete(probe);
  }
};

bool WriterBase::keep_exact_size_history() {
  if (exact_) return true;
  dds_qos_t* q = dds_create_qos();
  dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, DDS_SECS(1));
  dds_qset_history(q, DDS_HISTORY_KEEP_LAST, 1);
  const Handle probe =
      dds_create_reader(dds_get_participant(handle()), dds_get_topic(handle()), q, nullptr);
  dds_delete_qos(q);
  if (probe < 0) return false;
  exact_ = std::make_shared<ExactSize>();
  exact_->probe = probe;
  return true;
}

namespace {

// One exact-size copy of the sample, written with dds_writecdr (which
// takes the copy's reference).
dds_return_t write_exact_size(Handle w, const ddsi_sertype* type, const void* c) {
  ddsi_serdata* rounded = ddsi_serdata_from_sample(type, SDK_DATA, c);
  if (rounded == nullptr) return DDS_RETCODE_BAD_PARAMETER;
  const uint32_t size = ddsi_serdata_size(rounded);
  ddsrt_iovec_t iov{};
  ddsi_serdata* ref = ddsi_serdata_to_ser_ref(rounded, 0, size, &iov);
  ddsi_serdata* exact = ddsi_serdata_from_ser_iov(type, SDK_DATA, 1, &iov, size);
  ddsi_serdata_to_ser_unref(ref, &iov);
  ddsi_serdata_unref(rounded);
  if (exact == nullptr) return DDS_RETCODE_ERROR;
  return dds_writecdr(w, exact);
}

}  // namespace

void WriterBase::write_msg(const void* msg) const {
  const Handle w = handle();
  if (exact_ && exact_->type != nullptr) {
    const ddsi_sertype* type = exact_->type;
    check(ops_->with_c(msg, [w, type](const void* c) { return write_exact_size(w, type, c); }),
          with_topic("dds_writecdr", topic_));
    return;
  }
  check(ops_->with_c(msg, [w](const void* c) { return dds_write(w, c); }),
        with_topic("dds_write", topic_));
  if (exact_ && exact_->probe > 0) {
    // Local delivery is synchronous: the probe holds this sample now.
    ddsi_serdata* sd = nullptr;
    dds_sample_info_t info{};
    if (dds_takecdr(exact_->probe, &sd, 1, &info, 0) == 1 && sd != nullptr) {
      exact_->type = sd->type;
      ddsi_serdata_unref(sd);
    }
    dds_delete(exact_->probe);
    exact_->probe = 0;
  }
}

void WriterBase::dispose_msg(const void* msg) const {
  const Handle w = handle();
  check(ops_->with_c(msg, [w](const void* c) { return dds_dispose(w, c); }),
        with_topic("dds_dispose", topic_));
}

void WriterBase::unregister_msg(const void* msg) const {
  const Handle w = handle();
  check(ops_->with_c(msg, [w](const void* c) { return dds_unregister_instance(w, c); }),
        with_topic("dds_unregister_instance", topic_));
}

MatchedStatus WriterBase::matched_status() const {
  dds_publication_matched_status_t st{};
  check(dds_get_publication_matched_status(handle(), &st),
        with_topic("dds_get_publication_matched_status", topic_));
  return MatchedStatus{st.current_count, st.total_count};
}

bool WriterBase::wait_for_matched(uint32_t n, Duration timeout) const {
  const auto deadline = deadline_after(timeout);
  ScopedWaitSet ws(handle(), topic_.c_str());
  ws.attach(handle());
  while (true) {
    if (matched_status().current >= n) return true;  // also resets the trigger
    if (!ws.wait_until(deadline)) return matched_status().current >= n;
  }
}

bool WriterBase::wait_for_acks(Duration timeout) const {
  const int32_t rc = dds_wait_for_acks(handle(), to_dds(timeout));
  if (rc == DDS_RETCODE_TIMEOUT) return false;
  check(rc, with_topic("dds_wait_for_acks", topic_));
  return true;
}

// ---------------------------------------------------------------------------
// Reader

// Liveliness changes consumed by any status query, kept until
// liveliness_status() hands them out, so no query loses another's news.
struct ReaderBase::Status {
  std::mutex m;
  dds_liveliness_changed_status_t live{};
  int32_t alive_change = 0;
  int32_t not_alive_change = 0;
};

ReaderBase::ReaderBase(const Participant& p, const TopicBase& t, const Qos& q)
    : Entity(), ops_(&t.ops()), topic_(t.name()), status_(std::make_unique<Status>()) {
  adopt(check(
      dds_create_reader(p.handle(), t.handle(), static_cast<const dds_qos_t*>(q.native()), nullptr),
      with_topic("dds_create_reader", topic_)));
  // Data is waited for with read conditions; the reader entity itself only
  // triggers on matching and liveliness.
  check(dds_set_status_mask(handle(),
                            DDS_SUBSCRIPTION_MATCHED_STATUS | DDS_LIVELINESS_CHANGED_STATUS),
        with_topic("dds_set_status_mask", topic_));
}

ReaderBase::~ReaderBase() = default;
ReaderBase::ReaderBase(ReaderBase&&) noexcept = default;
ReaderBase& ReaderBase::operator=(ReaderBase&&) noexcept = default;

void ReaderBase::fetch(
    std::size_t max, bool take, bool only_new,
    const std::function<void(const void* c, const SampleInfo& info)>& sink) const {
  if (max == 0) return;
  const auto* desc = descriptor_of(*ops_);
  const std::size_t stride =
      (ops_->c_size + sizeof(std::max_align_t) - 1) / sizeof(std::max_align_t);
  // Zeroed C samples: Cyclone deserialises into them (allocating strings and
  // sequences); the guard frees those contents however we leave.
  std::vector<std::max_align_t> storage(stride * max);
  std::memset(storage.data(), 0, storage.size() * sizeof(std::max_align_t));
  std::vector<void*> ptrs(max);
  for (std::size_t i = 0; i < max; ++i) ptrs[i] = &storage[i * stride];
  std::vector<dds_sample_info_t> infos(max);
  struct FreeContents {
    std::vector<void*>& ptrs;
    const dds_topic_descriptor_t* desc;
    ~FreeContents() {
      for (void* p : ptrs) dds_sample_free(p, desc, DDS_FREE_CONTENTS);
    }
  } guard{ptrs, desc};

  const uint32_t mask =
      only_new ? (DDS_NOT_READ_SAMPLE_STATE | DDS_ANY_VIEW_STATE | DDS_ANY_INSTANCE_STATE)
               : DDS_ANY_STATE;
  const auto n32 = static_cast<uint32_t>(std::min<std::size_t>(max, INT32_MAX));
  const int32_t n = take ? dds_take_mask(handle(), ptrs.data(), infos.data(), max, n32, mask)
                         : dds_read_mask(handle(), ptrs.data(), infos.data(), max, n32, mask);
  check(n, with_topic(take ? "dds_take" : "dds_read", topic_));
  for (int32_t i = 0; i < n; ++i) {
    const dds_sample_info_t& si = infos[static_cast<std::size_t>(i)];
    SampleInfo info;
    info.valid = si.valid_data;
    info.instance_state = si.instance_state == DDS_IST_ALIVE ? InstanceState::kAlive
                          : si.instance_state == DDS_IST_NOT_ALIVE_DISPOSED
                              ? InstanceState::kDisposed
                              : InstanceState::kNoWriters;
    info.first_of_instance = si.view_state == DDS_VST_NEW;
    info.source_time_ns = si.source_timestamp;
    info.instance = si.instance_handle;
    info.publication = si.publication_handle;
    sink(ptrs[static_cast<std::size_t>(i)], info);
  }
}

void ReaderBase::refresh_status() const {
  dds_subscription_matched_status_t matched{};
  check(dds_get_subscription_matched_status(handle(), &matched),
        with_topic("dds_get_subscription_matched_status", topic_));
  dds_liveliness_changed_status_t live{};
  check(dds_get_liveliness_changed_status(handle(), &live),
        with_topic("dds_get_liveliness_changed_status", topic_));
  std::lock_guard<std::mutex> lock(status_->m);
  status_->live = live;
  status_->alive_change += live.alive_count_change;
  status_->not_alive_change += live.not_alive_count_change;
}

MatchedStatus ReaderBase::matched_status() const {
  refresh_status();
  dds_subscription_matched_status_t st{};
  check(dds_get_subscription_matched_status(handle(), &st),
        with_topic("dds_get_subscription_matched_status", topic_));
  return MatchedStatus{st.current_count, st.total_count};
}

std::optional<Guid> ReaderBase::writer_participant(InstanceHandle publication) const {
  dds_builtintopic_endpoint_t* e = dds_get_matched_publication_data(handle(), publication);
  if (!e) return std::nullopt;
  const Guid out = capi::to_guid(e->participant_key);
  dds_builtintopic_free_endpoint(e);
  return out;
}

std::vector<InstanceHandle> ReaderBase::matched_writers() const {
  std::vector<InstanceHandle> out(64);
  for (;;) {
    const int32_t n = check(dds_get_matched_publications(handle(), out.data(), out.size()),
                            with_topic("dds_get_matched_publications", topic_));
    if (static_cast<size_t>(n) <= out.size()) {
      out.resize(static_cast<size_t>(n));
      return out;
    }
    out.resize(static_cast<size_t>(n));  // more matched than room: ask again
  }
}

LivelinessStatus ReaderBase::liveliness_status() const {
  refresh_status();
  std::lock_guard<std::mutex> lock(status_->m);
  LivelinessStatus out;
  out.alive = status_->live.alive_count;
  out.not_alive = status_->live.not_alive_count;
  out.alive_change = std::exchange(status_->alive_change, 0);
  out.not_alive_change = std::exchange(status_->not_alive_change, 0);
  out.last_publication = status_->live.last_publication_handle;
  return out;
}

bool ReaderBase::wait_for_data(Duration timeout) const {
  const auto deadline = deadline_after(timeout);
  ScopedWaitSet ws(handle(), topic_.c_str());
  const Handle cond =
      check(dds_create_readcondition(
                handle(), DDS_NOT_READ_SAMPLE_STATE | DDS_ANY_VIEW_STATE | DDS_ANY_INSTANCE_STATE),
            with_topic("dds_create_readcondition", topic_));
  struct DeleteCond {
    Handle c;
    ~DeleteCond() { dds_delete(c); }
  } cond_guard{cond};
  ws.attach(cond);
  return ws.wait_until(deadline);
}

bool ReaderBase::wait_for_matched(uint32_t n, Duration timeout) const {
  const auto deadline = deadline_after(timeout);
  ScopedWaitSet ws(handle(), topic_.c_str());
  ws.attach(handle());
  while (true) {
    if (matched_status().current >= n) return true;  // resets both triggers
    if (!ws.wait_until(deadline)) return matched_status().current >= n;
  }
}

bool ReaderBase::wait_for_liveliness_change(Duration timeout) const {
  const auto deadline = deadline_after(timeout);
  ScopedWaitSet ws(handle(), topic_.c_str());
  ws.attach(handle());
  auto changed = [this] {
    refresh_status();
    std::lock_guard<std::mutex> lock(status_->m);
    return status_->alive_change != 0 || status_->not_alive_change != 0;
  };
  while (true) {
    if (changed()) return true;
    if (!ws.wait_until(deadline)) return changed();
  }
}

// ---------------------------------------------------------------------------
// GuardCondition, WaitSet

GuardCondition::GuardCondition(const Participant& p)
    : Entity(check(dds_create_guardcondition(p.handle()), "dds_create_guardcondition")) {}

void GuardCondition::trigger() const {
  check(dds_set_guardcondition(handle(), true), "dds_set_guardcondition");
}

struct WaitSet::Attached {
  Handle h;
  Token token;
  bool owned;  // a read condition we created
  bool guard;  // reset after it fired
};

WaitSet::WaitSet(const Participant& p)
    : Entity(check(dds_create_waitset(p.handle()), "dds_create_waitset")),
      attached_(std::make_unique<std::vector<Attached>>()) {}

WaitSet::~WaitSet() {
  if (attached_) {
    for (const auto& a : *attached_)
      if (a.owned) dds_delete(a.h);
  }
}

WaitSet::WaitSet(WaitSet&&) noexcept = default;
WaitSet& WaitSet::operator=(WaitSet&& o) noexcept {
  if (this != &o) {
    if (attached_) {
      for (const auto& a : *attached_)
        if (a.owned) dds_delete(a.h);
    }
    Entity::operator=(std::move(o));
    attached_ = std::move(o.attached_);
  }
  return *this;
}

void WaitSet::attach(Handle h, Token token, bool owned, bool guard) {
  // The attach argument is the index into attached_, so wait() can map back
  // to the caller's token and know what to reset.
  const auto index = static_cast<dds_attach_t>(attached_->size());
  const int32_t rc = dds_waitset_attach(handle(), h, index);
  if (rc < 0) {
    if (owned) dds_delete(h);
    throw Error("dds_waitset_attach", rc);
  }
  attached_->push_back(Attached{h, token, owned, guard});
}

void WaitSet::attach_data(const ReaderBase& reader, Token token) {
  const Handle cond = check(
      dds_create_readcondition(
          reader.handle(), DDS_NOT_READ_SAMPLE_STATE | DDS_ANY_VIEW_STATE | DDS_ANY_INSTANCE_STATE),
      with_topic("dds_create_readcondition", reader.topic_name()));
  attach(cond, token, true, false);
}

void WaitSet::attach_status(const ReaderBase& reader, Token token) {
  attach(reader.handle(), token, false, false);
}

void WaitSet::attach_status(const WriterBase& writer, Token token) {
  attach(writer.handle(), token, false, false);
}

void WaitSet::attach_guard(const GuardCondition& guard, Token token) {
  attach(guard.handle(), token, false, true);
}

std::vector<WaitSet::Token> WaitSet::wait(Duration timeout) {
  std::vector<dds_attach_t> xs(std::max<std::size_t>(attached_->size(), 1));
  const int32_t n =
      check(dds_waitset_wait(handle(), xs.data(), xs.size(), to_dds(timeout)), "dds_waitset_wait");
  std::vector<Token> out;
  for (int32_t i = 0; i < n && static_cast<std::size_t>(i) < xs.size(); ++i) {
    const auto index = static_cast<std::size_t>(xs[static_cast<std::size_t>(i)]);
    if (index >= attached_->size()) continue;
    const Attached& a = (*attached_)[index];
    if (a.guard) {
      bool was = false;
      dds_take_guardcondition(a.h, &was);
    }
    if (std::find(out.begin(), out.end(), a.token) == out.end()) out.push_back(a.token);
  }
  return out;
}

}  // namespace tom::dds
