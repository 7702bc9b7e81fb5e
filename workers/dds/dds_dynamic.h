// tom::dds, generic part: what is on a DDS domain (the built-in discovery
// topics) and readers of topics whose type is not known at build time (the
// type comes from XTypes type lookup). Works on any Cyclone domain, not only
// tomsweep's; `tomsweep topics` and `tomsweep echo` are built on it. Like
// dds.h, this header does not include the Cyclone C API.
//
// Threads: one Discovery or DynamicReader object is meant for one thread at a
// time; distinct objects may be used from different threads.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "workers/dds/dds.h"

namespace tom::dds {

// The matching-relevant QoS of a discovered reader or writer.
struct EndpointQos {
  enum class Durability { kVolatile, kTransientLocal, kTransient, kPersistent };
  enum class Liveliness { kAutomatic, kManualByParticipant, kManualByTopic };
  bool reliable = false;
  Durability durability = Durability::kVolatile;
  bool keep_all = false;
  int32_t depth = 1;  // keep-last depth
  Liveliness liveliness = Liveliness::kAutomatic;
  Duration lease = kInfinite;
  std::vector<std::string> partitions;  // empty: the default partition ""
  bool exclusive_ownership = false;
  std::vector<int16_t> data_representation;  // DDS_DATA_REPRESENTATION_* values
};

// "reliable", "transient-local", "keep-last 1" / "keep-all",
// "automatic 5s" / "automatic inf", and the partitions joined by ","
// ("" for the default partition).
std::string reliability_name(const EndpointQos& q);
std::string durability_name(const EndpointQos& q);
std::string history_name(const EndpointQos& q);
std::string liveliness_name(const EndpointQos& q);
std::string partition_name(const EndpointQos& q);

// A participant on the domain, from DCPSParticipant.
struct ParticipantInfo {
  std::string guid;       // 32 hex digits
  std::string name;       // entity name (may be empty)
  std::string host;       // from Cyclone's __Hostname property; empty if not sent
  std::string process;    // __ProcessName property
  std::string pid;        // __Pid property
  std::string user_data;  // printable text (other bytes as \xNN)
  bool local = false;     // this process's own participant
};

// A reader or writer on the domain, from DCPSPublication / DCPSSubscription.
struct EndpointInfo {
  std::string guid;
  std::string participant_guid;
  bool writer = false;
  std::string topic;
  std::string type;
  EndpointQos qos;
  // XTypes type information was sent. Always false for endpoints of this
  // process: Cyclone 0.10 puts none in their built-in samples.
  bool has_type_info = false;
  bool local = false;  // created by this process
};

// What the built-in topics of one participant's domain say, kept up to date
// by update(). Creates three built-in readers on the participant.
class Discovery {
 public:
  explicit Discovery(const Participant& p);
  ~Discovery();
  Discovery(const Discovery&) = delete;
  Discovery& operator=(const Discovery&) = delete;

  // Takes what discovery delivered since the last call; returns true if a
  // participant or endpoint appeared or disappeared.
  bool update();
  // Waits up to timeout for new discovery data (then call update()).
  bool wait(Duration timeout) const;
  // Current participants and endpoints, ordered by GUID.
  std::vector<ParticipantInfo> participants() const;
  std::vector<EndpointInfo> endpoints() const;
  // Writers of `topic` known right now.
  std::vector<EndpointInfo> writers_of(const std::string& topic) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// How a DynamicReader subscribes.
struct DynamicReaderOptions {
  // Ask transient-local writers for the history they keep (the current state
  // of every instance). false: only samples written from now on.
  bool history = true;
  // Sequences and arrays longer than this print their first elements and a
  // string "...(+N more)"; 0: everything.
  std::size_t max_elements = 100;
  // Test hook: leave Cyclone 0.10.2's DDS_TOPIC_FIXED_KEY flag on a
  // looked-up descriptor of a string-keyed type. The first sample then
  // crashes Cyclone (see dds_dynamic.cc); only a death test sets this.
  bool keep_fixed_key_flag = false;
};

// A reader of a topic whose type comes from the XTypes type information of a
// discovered writer (type lookup; no IDL needed), with a QoS that matches
// every writer of the topic known at construction: best-effort unless all
// are reliable, transient-local if all are (and options.history), their
// partitions, ownership and data representations; liveliness infinite, so
// any lease is accepted; keep-all. Samples come out as JSON text.
class DynamicReader {
 public:
  // Throws Error if a writer has no type information or the type cannot be
  // resolved within `timeout`; `writers` must hold at least one writer of
  // `topic` (from Discovery::writers_of).
  DynamicReader(const Participant& p, const std::string& topic,
                const std::vector<EndpointInfo>& writers, Duration timeout,
                const DynamicReaderOptions& options = {});
  ~DynamicReader();
  DynamicReader(const DynamicReader&) = delete;
  DynamicReader& operator=(const DynamicReader&) = delete;

  // Waits up to timeout for data.
  bool wait_for_data(Duration timeout) const;
  // Takes up to max valid samples, each as one line of compact JSON (an
  // object whose members are the type's fields in order; enums by name,
  // NaN and infinities as null). Instance state changes are skipped.
  std::vector<std::string> take_json(std::size_t max = 256);
  // The type name, the QoS the reader requested, matched writers now.
  const std::string& type_name() const;
  const EndpointQos& qos() const;
  uint32_t matched_writers() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace tom::dds
