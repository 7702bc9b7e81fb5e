// Built-in topics and type-lookup readers (dds_dynamic.h). The names of a
// learnt type come from its complete TypeObject (type_shape.h), its values
// from the descriptor's serializer ops (sample_json.h).
#include "workers/dds/dds_dynamic.h"

#include <dds/dds.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <set>
#include <stdexcept>

#include "workers/dds/c_api.h"
#include "workers/dds/sample_json.h"
#include "workers/dds/type_shape.h"

namespace tom::dds {

namespace {

using capi::check;
using capi::to_dds;
using capi::to_hex;

std::string printable(const unsigned char* p, size_t n) {
  std::string s;
  for (size_t i = 0; i < n; ++i) {
    if (p[i] >= 32 && p[i] < 127) {
      s += static_cast<char>(p[i]);
    } else {
      char b[8];
      std::snprintf(b, sizeof b, "\\x%02x", p[i]);
      s += b;
    }
  }
  return s;
}

std::string qos_prop(const dds_qos_t* q, const char* name) {
  char* v = nullptr;
  if (!q || !dds_qget_prop(q, name, &v) || !v) return {};
  std::string s(v);
  dds_free(v);
  return s;
}

EndpointQos endpoint_qos(const dds_qos_t* q) {
  EndpointQos e;
  if (!q) return e;
  dds_reliability_kind_t rk;
  dds_duration_t blocking;
  if (dds_qget_reliability(q, &rk, &blocking)) e.reliable = rk == DDS_RELIABILITY_RELIABLE;
  dds_durability_kind_t dk;
  if (dds_qget_durability(q, &dk)) {
    switch (dk) {
      case DDS_DURABILITY_VOLATILE:
        e.durability = EndpointQos::Durability::kVolatile;
        break;
      case DDS_DURABILITY_TRANSIENT_LOCAL:
        e.durability = EndpointQos::Durability::kTransientLocal;
        break;
      case DDS_DURABILITY_TRANSIENT:
        e.durability = EndpointQos::Durability::kTransient;
        break;
      case DDS_DURABILITY_PERSISTENT:
        e.durability = EndpointQos::Durability::kPersistent;
        break;
    }
  }
  dds_history_kind_t hk;
  int32_t depth = 1;
  if (dds_qget_history(q, &hk, &depth)) {
    e.keep_all = hk == DDS_HISTORY_KEEP_ALL;
    e.depth = depth;
  }
  dds_liveliness_kind_t lk;
  dds_duration_t lease = DDS_INFINITY;
  if (dds_qget_liveliness(q, &lk, &lease)) {
    e.liveliness = lk == DDS_LIVELINESS_AUTOMATIC ? EndpointQos::Liveliness::kAutomatic
                   : lk == DDS_LIVELINESS_MANUAL_BY_PARTICIPANT
                       ? EndpointQos::Liveliness::kManualByParticipant
                       : EndpointQos::Liveliness::kManualByTopic;
    e.lease = lease == DDS_INFINITY ? kInfinite : Duration(lease);
  }
  uint32_t n = 0;
  char** ps = nullptr;
  if (dds_qget_partition(q, &n, &ps)) {
    for (uint32_t i = 0; i < n; ++i) {
      e.partitions.emplace_back(ps[i] ? ps[i] : "");
      dds_free(ps[i]);
    }
    dds_free(ps);
  }
  dds_ownership_kind_t ok;
  if (dds_qget_ownership(q, &ok)) e.exclusive_ownership = ok == DDS_OWNERSHIP_EXCLUSIVE;
  dds_data_representation_id_t* reps = nullptr;
  if (dds_qget_data_representation(q, &n, &reps)) {
    for (uint32_t i = 0; i < n; ++i) e.data_representation.push_back(reps[i]);
    dds_free(reps);
  }
  return e;
}

}  // namespace

// ---------------------------------------------------------------------------
// QoS names

std::string reliability_name(const EndpointQos& q) {
  return q.reliable ? "reliable" : "best-effort";
}

std::string durability_name(const EndpointQos& q) {
  switch (q.durability) {
    case EndpointQos::Durability::kVolatile:
      return "volatile";
    case EndpointQos::Durability::kTransientLocal:
      return "transient-local";
    case EndpointQos::Durability::kTransient:
      return "transient";
    case EndpointQos::Durability::kPersistent:
      return "persistent";
  }
  return "?";
}

std::string history_name(const EndpointQos& q) {
  return q.keep_all ? "keep-all" : "keep-last " + std::to_string(q.depth);
}

std::string liveliness_name(const EndpointQos& q) {
  std::string s = q.liveliness == EndpointQos::Liveliness::kAutomatic ? "automatic"
                  : q.liveliness == EndpointQos::Liveliness::kManualByParticipant
                      ? "manual-by-participant"
                      : "manual-by-topic";
  if (q.lease == kInfinite) return s + " inf";
  char b[32];
  std::snprintf(b, sizeof b, " %gs", std::chrono::duration<double>(q.lease).count());
  return s + b;
}

std::string partition_name(const EndpointQos& q) {
  std::string s;
  for (const auto& p : q.partitions) s += (s.empty() ? "" : ",") + p;
  return s;
}

// ---------------------------------------------------------------------------
// Discovery

struct Discovery::Impl {
  Handle pp = 0;
  dds_guid_t own{};
  Handle rd_participant = 0, rd_publication = 0, rd_subscription = 0;
  Handle waitset = 0;
  std::map<std::string, ParticipantInfo> participants;
  std::map<std::string, EndpointInfo> endpoints;

  ~Impl() {
    for (Handle h : {waitset, rd_subscription, rd_publication, rd_participant})
      if (h > 0) dds_delete(h);
  }

  bool take_participants() {
    bool changed = false;
    void* buf[64] = {nullptr};
    dds_sample_info_t info[64];
    for (;;) {
      const int32_t n =
          check(dds_take(rd_participant, buf, info, 64, 64), "dds_take(DCPSParticipant)");
      for (int32_t i = 0; i < n; ++i) {
        const auto* s = static_cast<const dds_builtintopic_participant_t*>(buf[i]);
        const std::string guid = to_hex(s->key);
        if (info[i].instance_state != DDS_IST_ALIVE) {
          changed |= participants.erase(guid) > 0;
          continue;
        }
        if (!info[i].valid_data) continue;
        ParticipantInfo p;
        p.guid = guid;
        p.local = std::memcmp(s->key.v, own.v, sizeof own.v) == 0;
        char* name = nullptr;
        if (s->qos && dds_qget_entity_name(s->qos, &name) && name) {
          p.name = name;
          dds_free(name);
        }
        p.host = qos_prop(s->qos, "__Hostname");
        p.process = qos_prop(s->qos, "__ProcessName");
        p.pid = qos_prop(s->qos, "__Pid");
        void* ud = nullptr;
        size_t sz = 0;
        if (s->qos && dds_qget_userdata(s->qos, &ud, &sz) && ud) {
          p.user_data = printable(static_cast<const unsigned char*>(ud), sz);
          dds_free(ud);
        }
        changed |= participants.count(guid) == 0;
        participants[guid] = std::move(p);
      }
      if (n > 0) dds_return_loan(rd_participant, buf, n);
      if (n < 64) return changed;
    }
  }

  bool take_endpoints(Handle rd, bool writer) {
    bool changed = false;
    void* buf[64] = {nullptr};
    dds_sample_info_t info[64];
    for (;;) {
      const int32_t n = check(dds_take(rd, buf, info, 64, 64), "dds_take(DCPSPublication)");
      for (int32_t i = 0; i < n; ++i) {
        const auto* s = static_cast<const dds_builtintopic_endpoint_t*>(buf[i]);
        const std::string guid = to_hex(s->key);
        if (info[i].instance_state != DDS_IST_ALIVE) {
          changed |= endpoints.erase(guid) > 0;
          continue;
        }
        if (!info[i].valid_data) continue;
        EndpointInfo e;
        e.guid = guid;
        e.participant_guid = to_hex(s->participant_key);
        e.writer = writer;
        e.topic = s->topic_name ? s->topic_name : "";
        e.type = s->type_name ? s->type_name : "";
        e.qos = endpoint_qos(s->qos);
        const dds_typeinfo_t* ti = nullptr;
        e.has_type_info = dds_builtintopic_get_endpoint_type_info(
                              const_cast<dds_builtintopic_endpoint_t*>(s), &ti) == DDS_RETCODE_OK &&
                          ti;
        e.local = std::memcmp(s->participant_key.v, own.v, sizeof own.v) == 0;
        changed |= endpoints.count(guid) == 0;
        endpoints[guid] = std::move(e);
      }
      if (n > 0) dds_return_loan(rd, buf, n);
      if (n < 64) return changed;
    }
  }
};

Discovery::Discovery(const Participant& p) : impl_(std::make_unique<Impl>()) {
  Impl& d = *impl_;
  d.pp = p.handle();
  check(dds_get_guid(d.pp, &d.own), "dds_get_guid");
  d.rd_participant =
      check(dds_create_reader(d.pp, DDS_BUILTIN_TOPIC_DCPSPARTICIPANT, nullptr, nullptr),
            "dds_create_reader(DCPSParticipant)");
  d.rd_publication =
      check(dds_create_reader(d.pp, DDS_BUILTIN_TOPIC_DCPSPUBLICATION, nullptr, nullptr),
            "dds_create_reader(DCPSPublication)");
  d.rd_subscription =
      check(dds_create_reader(d.pp, DDS_BUILTIN_TOPIC_DCPSSUBSCRIPTION, nullptr, nullptr),
            "dds_create_reader(DCPSSubscription)");
  d.waitset = check(dds_create_waitset(d.pp), "dds_create_waitset");
  for (Handle rd : {d.rd_participant, d.rd_publication, d.rd_subscription}) {
    const Handle rc =
        check(dds_create_readcondition(rd, DDS_ANY_STATE), "dds_create_readcondition");
    check(dds_waitset_attach(d.waitset, rc, 0), "dds_waitset_attach");
  }
}

Discovery::~Discovery() = default;

bool Discovery::update() {
  bool changed = impl_->take_participants();
  changed |= impl_->take_endpoints(impl_->rd_publication, true);
  changed |= impl_->take_endpoints(impl_->rd_subscription, false);
  return changed;
}

bool Discovery::wait(Duration timeout) const {
  dds_attach_t x = 0;
  return check(dds_waitset_wait(impl_->waitset, &x, 1, to_dds(timeout)), "dds_waitset_wait") > 0;
}

std::vector<ParticipantInfo> Discovery::participants() const {
  std::vector<ParticipantInfo> out;
  for (const auto& [g, p] : impl_->participants) out.push_back(p);
  return out;
}

std::vector<EndpointInfo> Discovery::endpoints() const {
  std::vector<EndpointInfo> out;
  for (const auto& [g, e] : impl_->endpoints) out.push_back(e);
  return out;
}

std::vector<EndpointInfo> Discovery::writers_of(const std::string& topic) const {
  std::vector<EndpointInfo> out;
  for (const auto& [g, e] : impl_->endpoints)
    if (e.writer && e.topic == topic) out.push_back(e);
  return out;
}

// ---------------------------------------------------------------------------
// DynamicReader

struct DynamicReader::Impl {
  Handle pp = 0;
  Handle topic = 0, reader = 0, waitset = 0;
  dds_topic_descriptor_t* descriptor = nullptr;
  std::shared_ptr<Shape> shape;
  std::string type_name;
  EndpointQos qos;
  DynamicReaderOptions options;

  ~Impl() {
    for (Handle h : {waitset, reader, topic})
      if (h > 0) dds_delete(h);
    if (descriptor) dds_delete_topic_descriptor(descriptor);
  }
};

namespace {

// The XTypes type information one of `writers` sent with its discovery data,
// read from a private DCPSPublication reader. The loaned sample owns it, so
// the loan is held as long as this object lives. Throws Error if no writer
// sent any.
class WritersTypeInfo {
 public:
  WritersTypeInfo(Handle pp, const std::vector<EndpointInfo>& writers, const std::string& where)
      : rd_(check(dds_create_reader(pp, DDS_BUILTIN_TOPIC_DCPSPUBLICATION, nullptr, nullptr),
                  "dds_create_reader(DCPSPublication)" + where)) {
    std::set<std::string> guids;
    for (const auto& w : writers) guids.insert(w.guid);
    dds_sample_info_t info[kMax];
    n_ = dds_read(rd_, buf_, info, kMax, kMax);
    for (int32_t i = 0; i < n_ && !info_; ++i) {
      if (!info[i].valid_data) continue;
      auto* s = static_cast<dds_builtintopic_endpoint_t*>(buf_[i]);
      if (!guids.count(to_hex(s->key))) continue;
      const dds_typeinfo_t* ti = nullptr;
      if (dds_builtintopic_get_endpoint_type_info(s, &ti) == DDS_RETCODE_OK && ti) {
        info_ = ti;
        type_name_ = s->type_name ? s->type_name : "";
      }
    }
    if (!info_) {
      release();
      throw Error("dds_builtintopic_get_endpoint_type_info" + where +
                      " (no writer sent XTypes type information)",
                  DDS_RETCODE_PRECONDITION_NOT_MET);
    }
  }
  ~WritersTypeInfo() { release(); }
  WritersTypeInfo(const WritersTypeInfo&) = delete;
  WritersTypeInfo& operator=(const WritersTypeInfo&) = delete;

  const dds_typeinfo_t* get() const { return info_; }
  const std::string& type_name() const { return type_name_; }

 private:
  static constexpr int32_t kMax = 64;
  void release() {
    if (n_ > 0) dds_return_loan(rd_, buf_, n_);
    n_ = 0;
    dds_delete(rd_);
  }

  Handle rd_;
  void* buf_[kMax] = {nullptr};
  int32_t n_ = 0;
  const dds_typeinfo_t* info_ = nullptr;
  std::string type_name_;
};

// A reader QoS every one of `writers` matches; transient-local only if they
// all keep history and `history` asks for it.
EndpointQos matching_qos(const std::vector<EndpointInfo>& writers, bool history) {
  EndpointQos q;
  q.reliable = std::all_of(writers.begin(), writers.end(),
                           [](const EndpointInfo& w) { return w.qos.reliable; });
  const bool durable = std::all_of(writers.begin(), writers.end(), [](const EndpointInfo& w) {
    return w.qos.durability != EndpointQos::Durability::kVolatile;
  });
  q.durability = durable && history ? EndpointQos::Durability::kTransientLocal
                                    : EndpointQos::Durability::kVolatile;
  q.keep_all = true;
  q.lease = kInfinite;
  q.exclusive_ownership = writers.front().qos.exclusive_ownership;
  std::set<std::string> parts;
  for (const auto& w : writers) {
    if (w.qos.partitions.empty()) parts.insert("");
    for (const auto& part : w.qos.partitions) parts.insert(part);
  }
  if (!(parts.size() == 1 && parts.count(""))) q.partitions.assign(parts.begin(), parts.end());
  q.data_representation = {DDS_DATA_REPRESENTATION_XCDR1, DDS_DATA_REPRESENTATION_XCDR2};
  return q;
}

// `q` as Cyclone's QoS; the caller deletes it with dds_delete_qos.
dds_qos_t* native_qos(const EndpointQos& q) {
  dds_qos_t* native = dds_create_qos();
  if (q.reliable)
    dds_qset_reliability(native, DDS_RELIABILITY_RELIABLE, DDS_SECS(1));
  else
    dds_qset_reliability(native, DDS_RELIABILITY_BEST_EFFORT, 0);
  dds_qset_durability(native, q.durability == EndpointQos::Durability::kTransientLocal
                                  ? DDS_DURABILITY_TRANSIENT_LOCAL
                                  : DDS_DURABILITY_VOLATILE);
  dds_qset_history(native, DDS_HISTORY_KEEP_ALL, 0);
  dds_qset_liveliness(native, DDS_LIVELINESS_AUTOMATIC, DDS_INFINITY);
  dds_qset_ownership(native,
                     q.exclusive_ownership ? DDS_OWNERSHIP_EXCLUSIVE : DDS_OWNERSHIP_SHARED);
  if (!q.partitions.empty()) {
    std::vector<const char*> ps;
    for (const auto& part : q.partitions) ps.push_back(part.c_str());
    dds_qset_partition(native, static_cast<uint32_t>(ps.size()), ps.data());
  }
  const dds_data_representation_id_t reps[2] = {DDS_DATA_REPRESENTATION_XCDR1,
                                                DDS_DATA_REPRESENTATION_XCDR2};
  dds_qset_data_representation(native, 2, reps);
  return native;
}

}  // namespace

DynamicReader::DynamicReader(const Participant& p, const std::string& topic,
                             const std::vector<EndpointInfo>& writers, Duration timeout,
                             const DynamicReaderOptions& options)
    : impl_(std::make_unique<Impl>()) {
  Impl& d = *impl_;
  d.pp = p.handle();
  d.options = options;
  if (writers.empty()) throw std::invalid_argument("DynamicReader: no writer of " + topic);
  const std::string where = " [" + topic + "]";
  const WritersTypeInfo typeinfo(d.pp, writers, where);
  d.type_name = typeinfo.type_name();
  const dds_return_t rc = dds_create_topic_descriptor(DDS_FIND_SCOPE_GLOBAL, d.pp, typeinfo.get(),
                                                      to_dds(timeout), &d.descriptor);
  if (rc != DDS_RETCODE_OK) throw Error("dds_create_topic_descriptor" + where, rc);
  // Cyclone 0.10.2 marks the looked-up descriptor of a type with a string
  // key as having a fixed-size (<= 16 byte) key; the first sample then makes
  // dds_stream_extract_key_from_data write a string into a 16-byte key
  // buffer and the process aborts in realloc(). The key is not fixed when it
  // holds a string or sequence: clear the flags then.
  if (!options.keep_fixed_key_flag && has_variable_key(d.descriptor->m_ops))
    // The descriptor is Cyclone's heap copy, ours until dds_delete_topic_descriptor.
    const_cast<uint32_t&>(d.descriptor->m_flagset) &=
        ~(DDS_TOPIC_FIXED_KEY | DDS_TOPIC_FIXED_KEY_XCDR2);

  d.shape = complete_shape(d.pp, typeinfo.get(), timeout);

  d.qos = matching_qos(writers, options.history);
  dds_qos_t* native = native_qos(d.qos);
  d.topic = dds_create_topic(d.pp, d.descriptor, topic.c_str(), nullptr, nullptr);
  if (d.topic < 0) {
    dds_delete_qos(native);
    throw Error("dds_create_topic" + where, d.topic);
  }
  d.reader = dds_create_reader(d.pp, d.topic, native, nullptr);
  dds_delete_qos(native);
  check(d.reader, "dds_create_reader" + where);
  d.waitset = check(dds_create_waitset(d.pp), "dds_create_waitset" + where);
  const Handle cond =
      check(dds_create_readcondition(d.reader, DDS_ANY_STATE), "dds_create_readcondition" + where);
  check(dds_waitset_attach(d.waitset, cond, 0), "dds_waitset_attach" + where);
}

DynamicReader::~DynamicReader() = default;

bool DynamicReader::wait_for_data(Duration timeout) const {
  dds_attach_t x = 0;
  return check(dds_waitset_wait(impl_->waitset, &x, 1, to_dds(timeout)), "dds_waitset_wait") > 0;
}

std::vector<std::string> DynamicReader::take_json(std::size_t max) {
  const Impl& d = *impl_;
  std::vector<std::string> out;
  std::vector<void*> buf(max, nullptr);
  std::vector<dds_sample_info_t> info(max);
  const uint32_t m = static_cast<uint32_t>(max);
  const int32_t n = check(dds_take(d.reader, buf.data(), info.data(), max, m), "dds_take");
  try {
    for (int32_t i = 0; i < n; ++i) {
      if (!info[i].valid_data) continue;
      out.push_back(
          sample_json(d.descriptor->m_ops, buf[i], d.shape.get(), d.options.max_elements));
    }
  } catch (...) {
    if (n > 0) dds_return_loan(d.reader, buf.data(), n);
    throw;
  }
  if (n > 0) dds_return_loan(d.reader, buf.data(), n);
  return out;
}

const std::string& DynamicReader::type_name() const {
  return impl_->type_name;
}

const EndpointQos& DynamicReader::qos() const {
  return impl_->qos;
}

uint32_t DynamicReader::matched_writers() const {
  dds_subscription_matched_status_t st{};
  check(dds_get_subscription_matched_status(impl_->reader, &st),
        "dds_get_subscription_matched_status");
  return st.current_count;
}

}  // namespace tom::dds
