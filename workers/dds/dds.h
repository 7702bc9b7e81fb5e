// tom::dds — the one thin RAII layer over the Cyclone DDS C API (0.10): errors,
// QoS, participant, topic, writer, reader, waitset and guard condition. It
// knows no tomsweep message: those, their topic names and QoS presets are in
// workers/protocol/protocol.h. Nothing else in tomsweep calls dds_* (dds_dynamic.cc and
// dds_config.cc belong to this layer); this header does not even include the
// C API.
//
// Model: Topic<T>, Writer<T> and Reader<T> are templated over plain C++
// message structs; detail::type_ops<T>() (one specialisation per message type,
// workers/protocol/protocol.h) converts between them and the idlc-generated C structs.
// Writes borrow the message's memory for the duration of the call; reads copy
// every sample into a fresh message and free the C sample before returning, so
// no loan or C pointer ever escapes.
//
// Entities are created in dependency order (participant -> topic -> writer or
// reader) and destroyed in reverse, as C++ members and locals naturally are.
// Every wrapper is move-only and deletes its entity in its destructor; a
// moved-from wrapper may only be destroyed or assigned to. Deleting
// a participant also deletes everything created from it; the children's own
// destructors are then harmless no-ops.
//
// Errors: every failing dds_* call throws tom::dds::Error, whose message names
// the call, the topic where there is one, and dds_strretcode() of the code.
//
// Threads: Cyclone entities are thread-safe. Distinct wrapper objects may be
// used from different threads without locking. On one Writer, write/dispose/
// unregister may be called concurrently. On one Reader, take/read may be
// called concurrently (each sample goes to exactly one taker). Status queries
// and the wait_* helpers of one Reader or Writer, and wait() of one WaitSet,
// are meant for one thread at a time: they consume the entity's status-change
// flags. Construction, move and destruction must not race with any other use.
#pragma once

#include <array>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace tom::dds {

// ---------------------------------------------------------------------------
// Basics

using Handle = int32_t;           // a dds_entity_t
using InstanceHandle = uint64_t;  // a dds_instance_handle_t (0: none)
using Duration = std::chrono::nanoseconds;
// A participant's GUID: DCPSParticipant's key, 16 bytes. Under DDS Security
// its first 6 bytes are derived from the certificate subject and checked in
// the authentication handshake (docs/security.md).
using Guid = std::array<uint8_t, 16>;
// 32 lowercase hex digits.
std::string to_hex(const Guid& g);
// A Duration that means "no limit" (DDS_INFINITY). Use only where a timeout
// cannot be meaningful, e.g. a lease; every wait in tomsweep has a timeout.
inline constexpr Duration kInfinite = Duration::max();

// A dds_* call failed. what() = "<call> [<topic>]: <dds_strretcode>".
class Error : public std::runtime_error {
 public:
  Error(const std::string& call, int32_t code);
  // The DDS_RETCODE_* value (negative).
  int32_t code() const noexcept { return code_; }

 private:
  int32_t code_;
};

// ---------------------------------------------------------------------------
// Message types

namespace detail {
// How one C++ message type maps to its idlc-generated C type. Specialised for
// tomsweep's messages by workers/protocol/protocol.h (defined in protocol.cc); a type
// without a specialisation cannot form a Topic (link error).
struct TypeOps {
  const void* descriptor;  // const dds_topic_descriptor_t*
  const char* topic_name;  // the default topic name
  std::size_t c_size;      // sizeof the generated C struct
  // Calls fn with a C sample that borrows msg's memory; returns fn's result.
  int32_t (*with_c)(const void* msg, const std::function<int32_t(const void* c)>& fn);
  // Fills msg (a default-constructed message) from a C sample.
  void (*from_c)(const void* c, void* msg);
};
template <class T>
const TypeOps& type_ops();
}  // namespace detail

// ---------------------------------------------------------------------------
// Configuration

// Settings of local_config(); the defaults are those of
// deploy/cyclonedds-local.xml.
struct LocalConfig {
  // Cyclone's MaxAutoParticipantIndex: how many processes can join one domain
  // on this host (docs/dds.md); at most 119.
  uint32_t max_participant_index = 99;
  // Participant lease: how long a silent process (e.g. kill -9) stays known.
  Duration participant_lease = std::chrono::seconds(10);
};

// Returns the Cyclone XML for one host over loopback: 127.0.0.1 only, no
// multicast, unicast discovery with automatic participant indices, 64 KiB
// datagrams for 1 MiB dataset chunks. With default settings it is, apart from
// comments and whitespace, the content of deploy/cyclonedds-local.xml (a test
// checks that they agree). Valid for every domain id.
std::string local_config(const LocalConfig& settings = {});

// Returns "file://<absolute path>", a config string Cyclone reads the file
// from; the same text works in CYCLONEDDS_URI. Throws if path does not exist.
std::string config_file(const std::string& path);

// ---------------------------------------------------------------------------
// QoS

// A DDS QoS under construction. Copyable (deep copy) and movable; every setter
// returns *this for chaining. Unset policies keep Cyclone's defaults.
class Qos {
 public:
  Qos();
  ~Qos();
  Qos(const Qos& other);
  Qos& operator=(const Qos& other);
  Qos(Qos&& other) noexcept;
  Qos& operator=(Qos&& other) noexcept;

  // Reliable delivery; a write blocks at most max_blocking when the writer's
  // history is full of unacknowledged data, then throws Error (timeout).
  Qos& reliable(Duration max_blocking = std::chrono::seconds(1));
  Qos& best_effort();
  Qos& volatile_durability();
  // The writer keeps the last `depth` samples of every registered instance
  // for readers that join later (depth 0: all samples, never released until
  // the writer is deleted). Unregistering an instance releases its samples.
  Qos& transient_local(int32_t depth = 1);
  Qos& keep_last(int32_t depth);
  Qos& keep_all();
  // Automatic liveliness: a writer is alive while its process runs; a reader
  // sees it lost `lease` after the process stopped (crash, kill -9). Readers
  // should request kInfinite, which accepts every offered lease.
  Qos& liveliness_automatic(Duration lease);
  // Per-reader or per-writer history limits; -1 is unlimited.
  Qos& resource_limits(int32_t max_samples, int32_t max_instances,
                       int32_t max_samples_per_instance);
  // Whether deleting a writer disposes its instances (Cyclone's default: yes).
  // tomsweep presets say no, so "writer gone" always shows as NO_WRITERS and a
  // dispose is always an explicit decision.
  Qos& autodispose(bool on);
  Qos& entity_name(const std::string& name);
  // For a reader: drop samples from writers of the same participant (e.g. the
  // coordinator's own Dataset writer); for a writer: not seen by readers of
  // its own participant. Cyclone's ignorelocal QoS, not sent on the wire.
  Qos& ignore_own_participant();

  // The dds_qos_t*, owned by this object (for dds.cc).
  const void* native() const noexcept { return q_; }

 private:
  void* q_;
};

// ---------------------------------------------------------------------------
// Entities

// Owns one DDS entity handle; the base of every wrapper.
class Entity {
 public:
  Entity(const Entity&) = delete;
  Entity& operator=(const Entity&) = delete;
  Entity(Entity&& other) noexcept;
  Entity& operator=(Entity&& other) noexcept;

  // The dds_entity_t; 0 after a move.
  Handle handle() const noexcept { return h_; }
  // The entity's DDS instance handle (for a writer: the publication handle
  // that readers see in SampleInfo::publication_handle).
  InstanceHandle instance_handle() const;

 protected:
  Entity() = default;
  explicit Entity(Handle h) : h_(h) {}
  ~Entity();
  // Deletes the entity now (idempotent).
  void reset() noexcept;
  // Takes ownership of h (deleting any entity held before).
  void adopt(Handle h) noexcept;

 private:
  Handle h_ = 0;
};

// A domain participant. The domain's configuration is fixed by the first
// participant of a process on that domain id:
// - config empty: Cyclone's default, i.e. CYCLONEDDS_URI if set (how
//   multi-host deployments configure tomsweep);
// - config given (XML text, or config_file(path), or both comma-separated):
//   that configuration; further participants on the same domain id in this
//   process must pass the same string (Error otherwise).
class Participant : public Entity {
 public:
  explicit Participant(uint32_t domain_id, const std::string& config = {});
  ~Participant();
  Participant(Participant&&) noexcept = default;
  Participant& operator=(Participant&&) noexcept;

  uint32_t domain_id() const noexcept { return domain_id_; }
  // This participant's GUID (under DDS Security: the one authentication
  // adjusted to the certificate).
  Guid guid() const;

 private:
  uint32_t domain_id_ = 0;
  std::shared_ptr<void> domain_;  // explicit domain shared by participants
};

class TopicBase : public Entity {
 public:
  const std::string& name() const noexcept { return name_; }
  const detail::TypeOps& ops() const noexcept { return *ops_; }

 protected:
  TopicBase(const Participant& p, const detail::TypeOps& ops, const std::string& name);

 private:
  std::string name_;
  const detail::TypeOps* ops_;
};

// A topic of message type T on a participant, named by type_ops<T>() (the
// kXxxTopic of protocol.h) unless `name` is given (tests may use a private
// name).
template <class T>
class Topic : public TopicBase {
 public:
  explicit Topic(const Participant& p, const std::string& name = {})
      : TopicBase(p, detail::type_ops<T>(), name) {}
};

// Publication-matched or subscription-matched counts.
struct MatchedStatus {
  uint32_t current = 0;  // matched remote endpoints right now
  uint32_t total = 0;    // ever matched
};

// Liveliness of the writers a reader is matched with.
struct LivelinessStatus {
  uint32_t alive = 0;        // writers alive now
  uint32_t not_alive = 0;    // matched writers whose lease expired
  int32_t alive_change = 0;  // change of `alive` since the previous query
  int32_t not_alive_change = 0;
  InstanceHandle last_publication = 0;  // the writer that changed last
};

class WriterBase : public Entity {
 public:
  // Waits until at least n readers are matched; false on timeout. Uses a
  // WaitSet on the publication-matched status, no polling.
  bool wait_for_matched(uint32_t n, Duration timeout) const;
  MatchedStatus matched_status() const;
  // Waits until every matched reliable reader acknowledged everything
  // written; false on timeout.
  bool wait_for_acks(Duration timeout) const;
  const std::string& topic_name() const noexcept { return topic_; }

  // Keeps every sample this writer writes from now on in a buffer of its own
  // size. Cyclone 0.10 serialises a written sample into a buffer rounded up
  // to 4 KiB, and a transient-local writer keeps one per instance: a 1 KiB
  // job record held 4 KiB for the whole campaign. The writer learns the
  // topic's serialised type from a short-lived local reader that sees its
  // next write (Cyclone 0.10 has no call to ask a writer for it), then
  // writes copies of the exact size with dds_writecdr; what readers receive
  // does not change. Returns false and changes nothing if the local reader
  // cannot be made (a secure domain whose permissions do not let this
  // participant read the topic). Call before the first write; not
  // thread-safe with write().
  bool keep_exact_size_history();

 protected:
  WriterBase(const Participant& p, const TopicBase& t, const Qos& q);
  void write_msg(const void* msg) const;
  void dispose_msg(const void* msg) const;
  void unregister_msg(const void* msg) const;

 private:
  struct ExactSize;
  const detail::TypeOps* ops_;
  std::string topic_;
  std::shared_ptr<ExactSize> exact_;  // set by keep_exact_size_history()
};

// Writes T samples. write() copies the sample into DDS before returning.
template <class T>
class Writer : public WriterBase {
 public:
  Writer(const Participant& p, const Topic<T>& t, const Qos& q) : WriterBase(p, t, q) {}
  // Publishes msg (new sample of its instance). Throws Error, e.g. on a
  // reliable write blocked longer than the QoS's max_blocking.
  void write(const T& msg) const { write_msg(&msg); }
  // Marks the instance with msg's key as disposed (readers see kDisposed).
  void dispose(const T& msg) const { dispose_msg(&msg); }
  // Withdraws this writer from the instance with msg's key and releases its
  // transient-local history (readers see kNoWriters if no other writer).
  void unregister(const T& msg) const { unregister_msg(&msg); }
};

enum class InstanceState { kAlive, kDisposed, kNoWriters };
const char* to_string(InstanceState s);

struct SampleInfo {
  // false: no data, only the key fields of the sample are set; the sample
  // reports an instance state change (disposed, or no writers left).
  bool valid = false;
  InstanceState instance_state = InstanceState::kAlive;
  bool first_of_instance = false;  // view state NEW: first sample seen of it
  int64_t source_time_ns = 0;      // writer's clock, ns since the Unix epoch
  InstanceHandle instance = 0;
  InstanceHandle publication = 0;  // the writer (Entity::instance_handle())
};

template <class T>
struct Sample {
  T data;
  SampleInfo info;
};

class ReaderBase : public Entity {
 public:
  // Waits until a sample (or instance state change) not yet read or taken is
  // available; false on timeout. Uses a WaitSet with a read condition.
  bool wait_for_data(Duration timeout) const;
  // Waits until at least n writers are matched; false on timeout.
  bool wait_for_matched(uint32_t n, Duration timeout) const;
  MatchedStatus matched_status() const;
  // Current liveliness counts and their changes since the previous call.
  LivelinessStatus liveliness_status() const;
  // The participant of the matched writer `publication` (a sample's
  // SampleInfo::publication); nullopt if no such writer is matched (any
  // more). Under DDS Security the participant is authenticated.
  std::optional<Guid> writer_participant(InstanceHandle publication) const;
  // The publication handles of every writer matched right now.
  std::vector<InstanceHandle> matched_writers() const;
  // Waits until the alive or not-alive writer count changed since the last
  // liveliness_status() call; true if so (then call liveliness_status()),
  // false on timeout. A newly matched writer counts as a change (alive + 1).
  bool wait_for_liveliness_change(Duration timeout) const;
  const std::string& topic_name() const noexcept { return topic_; }

 protected:
  ReaderBase(const Participant& p, const TopicBase& t, const Qos& q);
  ~ReaderBase();
  ReaderBase(ReaderBase&&) noexcept;
  ReaderBase& operator=(ReaderBase&&) noexcept;
  // Reads or takes up to max samples; calls sink(c_sample, info) for each,
  // then frees the C samples. only_new: samples not read before.
  void fetch(std::size_t max, bool take, bool only_new,
             const std::function<void(const void* c, const SampleInfo& info)>& sink) const;

 private:
  struct Status;
  void refresh_status() const;
  const detail::TypeOps* ops_;
  std::string topic_;
  std::unique_ptr<Status> status_;
};

// Reads T samples. Every call copies the samples out and frees DDS's copies.
template <class T>
class Reader : public ReaderBase {
 public:
  Reader(const Participant& p, const Topic<T>& t, const Qos& q) : ReaderBase(p, t, q) {}

  // Removes and returns up to max samples, oldest first, including invalid
  // samples that only report an instance state change (info.valid false).
  std::vector<Sample<T>> take(std::size_t max = 256) const { return get(max, true, false); }
  // Returns up to max samples without removing them; only_new: only those not
  // returned by an earlier read (they are then marked read).
  std::vector<Sample<T>> read(std::size_t max = 256, bool only_new = true) const {
    return get(max, false, only_new);
  }
  // take() keeping the valid samples' data only; state changes are dropped.
  std::vector<T> take_data(std::size_t max = 256) const {
    std::vector<T> out;
    for (auto& s : take(max))
      if (s.info.valid) out.push_back(std::move(s.data));
    return out;
  }

 private:
  std::vector<Sample<T>> get(std::size_t max, bool take, bool only_new) const {
    std::vector<Sample<T>> out;
    fetch(max, take, only_new, [&out](const void* c, const SampleInfo& info) {
      Sample<T> s;
      detail::type_ops<T>().from_c(c, &s.data);
      s.info = info;
      out.push_back(std::move(s));
    });
    return out;
  }
};

// A guard condition: wakes the WaitSets it is attached to when triggered from
// any thread (e.g. to stop a loop). Not async-signal-safe.
class GuardCondition : public Entity {
 public:
  explicit GuardCondition(const Participant& p);
  void trigger() const;
};

// Waits for several readers, writers and guards at once. Attach entities with
// a token of your choice; wait() returns the tokens of those that triggered.
class WaitSet : public Entity {
 public:
  using Token = int64_t;
  explicit WaitSet(const Participant& p);
  ~WaitSet();
  WaitSet(WaitSet&&) noexcept;
  WaitSet& operator=(WaitSet&&) noexcept;

  // Triggers while `reader` holds samples not yet read or taken (this
  // includes instance state changes such as a worker losing liveliness).
  // The WaitSet owns the read condition it creates for this.
  void attach_data(const ReaderBase& reader, Token token);
  // Triggers when the reader's matched or liveliness status changed since the
  // last status query or wait_* call on it (each consumes the trigger), or the
  // writer's matched status changed since its last matched_status().
  void attach_status(const ReaderBase& reader, Token token);
  void attach_status(const WriterBase& writer, Token token);
  // Triggers when the guard is triggered; wait() resets it.
  void attach_guard(const GuardCondition& guard, Token token);

  // Blocks until something attached triggers or the timeout passes. Returns
  // the tokens of everything that triggered (each once), empty on timeout.
  std::vector<Token> wait(Duration timeout);

 private:
  struct Attached;
  std::unique_ptr<std::vector<Attached>> attached_;
  void attach(Handle h, Token token, bool owned, bool guard);
};

}  // namespace tom::dds
