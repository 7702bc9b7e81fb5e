// tomsweep topics / tomsweep echo: generic DDS topic tools. They work on any
// Cyclone domain, not only tomsweep's: `topics` lists what the built-in
// discovery topics say (participants, topics, every reader and writer with
// its QoS); `echo` subscribes to one topic with a QoS matched to its writers
// and a type built from XTypes type lookup, and prints one sample per line.
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <map>
#include <memory>
#include <set>
#include <sstream>
#include <stdexcept>

#include <nlohmann/json.hpp>

#include "sim/base/error.h"
#include "workers/cli/cli.h"
#include "workers/cli/signals.h"
#include "workers/dds/dds.h"
#include "workers/dds/dds_config.h"
#include "workers/dds/dds_dynamic.h"
#include "workers/nodes/loop.h"
#include "workers/protocol/protocol.h"

namespace tom::workers {

namespace {

using Clock = std::chrono::steady_clock;
using Json = nlohmann::ordered_json;

// The longest a loop waits for discovery or data before it looks at the clock
// and the stop flag again (a signal ends a command within kStopGrace).
constexpr auto kPassTimeout = std::chrono::milliseconds(100);
static_assert(kPassTimeout < kStopGrace, "a stop is seen within the grace");
// `topics --watch` reprints a changed view at most this often.
constexpr auto kReprintEvery = std::chrono::seconds(1);

struct DomainOptions {
  long domain = 0;
  std::string config = "auto";
  dds::HostOptions host;
};

void add_domain_options(CLI::App* cmd, DomainOptions& o) {
  cmd->add_option("--domain", o.domain, "DDS domain id")->capture_default_str();
  cmd->add_option("--dds-config", o.config,
                  "auto (CYCLONEDDS_URI if set, else loopback), local, '' (CYCLONEDDS_URI), or a "
                  "Cyclone XML file")
      ->capture_default_str();
  cmd->add_option("--peers", o.host.peers, "Hosts for unicast discovery: h1,h2,...");
  cmd->add_option("--interface", o.host.interface, "Network interface or address (with --peers)");
  cmd->add_option("--secure", o.host.secure,
                  "DDS Security folder made by deploy/security/make-pki.sh");
}

dds::Participant join(const DomainOptions& o) {
  check_domain(o.domain);
  return dds::Participant(static_cast<uint32_t>(o.domain),
                          dds::host_config(dds_config(o.config), o.config != "auto", o.host));
}

// ---------------------------------------------------------------------------
// topics

struct TopicsOptions {
  DomainOptions d;
  bool watch = false;
  bool json = false;
  double seconds = 2.0;  // how long discovery runs before the first print
};

Json qos_json(const dds::EndpointQos& q) {
  Json j;
  j["reliability"] = dds::reliability_name(q);
  j["durability"] = dds::durability_name(q);
  j["history"] = dds::history_name(q);
  j["liveliness"] = dds::liveliness_name(q);
  j["partitions"] = q.partitions;
  j["ownership"] = q.exclusive_ownership ? "exclusive" : "shared";
  return j;
}

// The view of the domain without this process's own participant.
Json topics_json(const dds::Discovery& disc, long domain) {
  Json j;
  j["domain"] = domain;
  std::map<std::string, dds::ParticipantInfo> parts;
  Json jp = Json::array();
  for (const auto& p : disc.participants()) {
    if (p.local) continue;
    parts[p.guid] = p;
    jp.push_back({{"guid", p.guid},
                  {"host", p.host},
                  {"process", p.process},
                  {"pid", p.pid},
                  {"name", p.name},
                  {"user_data", p.user_data}});
  }
  j["participants"] = jp;
  std::map<std::string, Json> topics;
  for (const auto& e : disc.endpoints()) {
    if (e.local) continue;
    Json& t = topics[e.topic];
    if (t.is_null()) {
      t["name"] = e.topic;
      t["types"] = Json::array();
      t["writers"] = Json::array();
      t["readers"] = Json::array();
    }
    bool seen = false;
    for (const auto& ty : t["types"]) seen |= ty == e.type;
    if (!seen) t["types"].push_back(e.type);
    Json je;
    je["guid"] = e.guid;
    je["participant"] = e.participant_guid;
    auto it = parts.find(e.participant_guid);
    je["host"] = it == parts.end() ? "" : it->second.host;
    je["process"] = it == parts.end() ? "" : it->second.process;
    je["pid"] = it == parts.end() ? "" : it->second.pid;
    je["type"] = e.type;
    je["type_info"] = e.has_type_info;
    je["qos"] = qos_json(e.qos);
    t[e.writer ? "writers" : "readers"].push_back(je);
  }
  Json jt = Json::array();
  for (auto& [name, t] : topics) jt.push_back(t);
  j["topics"] = jt;
  return j;
}

std::string topics_text(const Json& j) {
  std::ostringstream s;
  s << "DDS domain " << j["domain"].get<long>() << ": " << j["participants"].size()
    << " participants, " << j["topics"].size() << " topics\n\nparticipants\n";
  for (const auto& p : j["participants"]) {
    s << "  " << p["guid"].get<std::string>() << "  host " << p["host"].get<std::string>()
      << "  process " << p["process"].get<std::string>() << " pid " << p["pid"].get<std::string>();
    if (!p["name"].get<std::string>().empty()) s << "  name " << p["name"].get<std::string>();
    if (!p["user_data"].get<std::string>().empty())
      s << "  user data \"" << p["user_data"].get<std::string>() << "\"";
    s << "\n";
  }
  s << "\ntopics\n";
  for (const auto& t : j["topics"]) {
    std::string types;
    for (const auto& ty : t["types"]) types += (types.empty() ? "" : ", ") + ty.get<std::string>();
    s << "  " << t["name"].get<std::string>() << "  type " << types << "  (" << t["writers"].size()
      << " writers, " << t["readers"].size() << " readers)\n";
    for (const char* side : {"writers", "readers"}) {
      for (const auto& e : t[side]) {
        const auto& q = e["qos"];
        std::string parts;
        for (const auto& p : q["partitions"])
          parts += (parts.empty() ? "" : ",") + p.get<std::string>();
        s << "    " << (side[0] == 'w' ? "writer" : "reader") << " " << e["host"].get<std::string>()
          << " " << e["process"].get<std::string>() << "[" << e["pid"].get<std::string>()
          << "]: " << q["reliability"].get<std::string>() << ", "
          << q["durability"].get<std::string>() << ", " << q["history"].get<std::string>()
          << ", liveliness " << q["liveliness"].get<std::string>() << ", partition \"" << parts
          << "\"" << (q["ownership"] == "exclusive" ? ", exclusive" : "")
          << (e["type_info"].get<bool>() ? "" : ", no type information") << "\n";
      }
    }
  }
  return s.str();
}

void run_topics(const TopicsOptions& o) {
  if (o.seconds <= 0) throw InputError("--seconds must be > 0");
  install_stop_signals(0);
  dds::Participant p = join(o.d);
  dds::Discovery disc(p);
  const auto start = Clock::now();
  const auto settle = std::chrono::duration<double>(o.seconds);
  bool dirty = true;
  Ticker reprint(kReprintEvery);
  const bool tty = isatty(STDOUT_FILENO) != 0;
  while (!stop_requested()) {
    disc.wait(kPassTimeout);
    dirty |= disc.update();
    const auto now = Clock::now();
    if (now - start < settle) continue;
    if (!o.watch) break;
    if (dirty && reprint.due(now)) {
      const Json j = topics_json(disc, o.d.domain);
      if (o.json) {
        std::puts(j.dump().c_str());
      } else {
        if (tty) std::fputs("\x1b[H\x1b[2J", stdout);
        std::fputs(topics_text(j).c_str(), stdout);
        if (!tty) std::fputs("\n", stdout);
      }
      std::fflush(stdout);
      dirty = false;
    }
  }
  if (o.watch) return;
  const Json j = topics_json(disc, o.d.domain);
  std::fputs(o.json ? (j.dump(2) + "\n").c_str() : topics_text(j).c_str(), stdout);
}

// ---------------------------------------------------------------------------
// echo

struct EchoOptions {
  DomainOptions d;
  std::string topic;
  bool json = false;
  long count = 0;  // 0: no limit
  bool since_start = false;
  double timeout = 0;  // 0: none
  long max_elements = 100;
};

// One sample as "field=value ..." for people; JSON values stay JSON.
std::string text_line(const std::string& json) {
  const Json j = Json::parse(json);
  std::string s;
  for (const auto& [k, v] : j.items()) {
    s += (s.empty() ? "" : " ") + k + "=";
    s += v.is_string() ? v.get<std::string>() : v.dump();
  }
  return s;
}

std::string seconds(double s) {
  char b[32];
  std::snprintf(b, sizeof b, "%gs", s);
  return b;
}

// Topic names with writers, for the "no such topic" hint.
std::string known_topics(const dds::Discovery& disc) {
  std::set<std::string> names;
  for (const auto& e : disc.endpoints())
    if (e.writer && !e.local) names.insert(e.topic);
  std::string s;
  for (const auto& n : names) s += (s.empty() ? "" : ", ") + n;
  return s;
}

// The remote writers of `o.topic` that discovery knows now.
std::vector<dds::EndpointInfo> remote_writers(const dds::Discovery& disc,
                                              const std::string& topic) {
  std::vector<dds::EndpointInfo> writers;
  for (const auto& w : disc.writers_of(topic))
    if (!w.local) writers.push_back(w);
  return writers;
}

// Step 1 of echo: waits for a writer of the topic (discovery of one writer
// comes with its type), saying once that it waits and once which topics do
// have writers. Empty if a signal or `deadline` came first.
std::vector<dds::EndpointInfo> wait_for_writers(const EchoOptions& o, dds::Discovery& disc,
                                                Clock::time_point deadline) {
  const auto start = Clock::now();
  bool said_waiting = false, said_hint = false;
  while (!stop_requested() && Clock::now() < deadline) {
    disc.wait(kPassTimeout);
    disc.update();
    if (auto writers = remote_writers(disc, o.topic); !writers.empty()) return writers;
    const auto waited = Clock::now() - start;
    if (!said_waiting && waited > std::chrono::milliseconds(1000)) {
      std::fprintf(stderr, "tomsweep echo: no writer yet of '%s' on DDS domain %ld; waiting%s\n",
                   o.topic.c_str(), o.d.domain,
                   o.timeout > 0 ? " (--timeout ends it)" : " (Ctrl-C to stop)");
      said_waiting = true;
    }
    if (!said_hint && waited > std::chrono::seconds(3)) {
      const std::string known = known_topics(disc);
      if (!known.empty())
        std::fprintf(stderr, "tomsweep echo: topics with writers on domain %ld: %s\n", o.d.domain,
                     known.c_str());
      said_hint = true;
    }
  }
  return {};
}

// Writers of one process appear together: gives the others a moment so the
// QoS is matched to all of them, and checks that one sent its type.
std::vector<dds::EndpointInfo> settle_writers(const EchoOptions& o, dds::Discovery& disc) {
  for (int i = 0; i < 3; ++i) {
    disc.wait(kPassTimeout);
    disc.update();
  }
  std::vector<dds::EndpointInfo> writers = remote_writers(disc, o.topic);
  bool typed = false;
  for (const auto& w : writers) typed = typed || w.has_type_info;
  if (!typed) {
    throw std::runtime_error("echo: the writers of '" + o.topic +
                             "' sent no XTypes type information, so its type cannot be looked up");
  }
  return writers;
}

// Step 3 of echo: prints samples until --count, --timeout or a signal.
void print_samples(const EchoOptions& o, dds::DynamicReader& reader, Clock::time_point deadline) {
  auto expired = [&] { return Clock::now() >= deadline; };
  long printed = 0;
  while (!stop_requested() && !expired() && (o.count == 0 || printed < o.count)) {
    reader.wait_for_data(kPassTimeout);
    for (const auto& line : reader.take_json()) {
      std::fputs((o.json ? line : text_line(line)).c_str(), stdout);
      std::fputc('\n', stdout);
      if (o.count && ++printed >= o.count) break;
    }
    std::fflush(stdout);
  }
  std::fflush(stdout);
  if (o.count && printed < o.count && expired()) {
    throw std::runtime_error("echo: " + std::to_string(printed) + " of " + std::to_string(o.count) +
                             " samples of '" + o.topic + "' within --timeout " +
                             seconds(o.timeout));
  }
}

// A name in tomsweep's own namespace must be one of its topics: a misspelt
// one would wait for a writer that never comes. Other names may belong to any
// program on the domain, so echo waits for them.
void check_tomsweep_topic(const std::string& topic) {
  const std::vector<std::string> ours = {protocol::kCampaignTopic, protocol::kJobTopic,
                                         protocol::kWorkerTopic,   protocol::kProgressTopic,
                                         protocol::kResultTopic,   protocol::kDatasetTopic};
  if (topic.rfind("tomsweep/", 0) != 0) return;
  std::string list;
  for (const std::string& t : ours) {
    if (t == topic) return;
    list += (list.empty() ? "" : ", ") + t;
  }
  throw InputError("echo: '" + topic + "' is no tomsweep topic (they are " + list + ")");
}

void run_echo(const EchoOptions& o) {
  if (o.topic.empty()) throw InputError("echo: TOPIC must not be empty");
  check_tomsweep_topic(o.topic);
  if (o.count < 0) throw InputError("--count must be >= 0");
  if (o.timeout < 0) throw InputError("--timeout must be >= 0");
  if (o.max_elements < 0) throw InputError("--max-elements must be >= 0");
  install_stop_signals(0);
  dds::Participant p = join(o.d);
  dds::Discovery disc(p);
  const auto deadline = o.timeout > 0 ? Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                                           std::chrono::duration<double>(o.timeout))
                                      : Clock::time_point::max();
  // Whatever DDS is blocked in (type lookup, a participant that will not
  // delete), --timeout ends the command.
  if (o.timeout > 0) exit_at(deadline + kStopGrace, 1, "echo: still busy after --timeout");

  const bool found = !wait_for_writers(o, disc, deadline).empty();
  if (stop_requested()) return;
  if (!found) {
    throw std::runtime_error("echo: no writer of '" + o.topic + "' on DDS domain " +
                             std::to_string(o.d.domain) + " within --timeout " +
                             seconds(o.timeout));
  }
  const std::vector<dds::EndpointInfo> writers = settle_writers(o, disc);

  // 2. Subscribe.
  dds::DynamicReaderOptions ro;
  ro.history = !o.since_start;
  ro.max_elements = static_cast<std::size_t>(o.max_elements);
  dds::DynamicReader reader(p, o.topic, writers, std::chrono::seconds(10), ro);
  std::fprintf(stderr, "tomsweep echo: %s (type %s) from %zu writer(s), reading %s %s\n",
               o.topic.c_str(), reader.type_name().c_str(), writers.size(),
               dds::reliability_name(reader.qos()).c_str(),
               dds::durability_name(reader.qos()).c_str());
  print_samples(o, reader, deadline);
}

}  // namespace

void add_topic_commands(CLI::App& app) {
  auto t = std::make_shared<TopicsOptions>();
  CLI::App* tc = app.add_subcommand(
      "topics", "Participants, topics, readers and writers with their QoS on any DDS domain");
  add_domain_options(tc, t->d);
  tc->add_flag("--watch", t->watch, "Keep listening and print again whenever something changes");
  tc->add_flag("--json", t->json, "Print JSON (with --watch: one object per line)");
  tc->add_option("--seconds", t->seconds, "How long to listen to discovery before printing")
      ->capture_default_str();
  tc->callback([t] { run_topics(*t); });

  auto e = std::make_shared<EchoOptions>();
  CLI::App* ec = app.add_subcommand(
      "echo", "Print the samples of any DDS topic, type from XTypes type lookup");
  ec->add_option("topic", e->topic, "Topic name, e.g. tomsweep/Progress")->required();
  add_domain_options(ec, e->d);
  ec->add_flag("--json", e->json, "One JSON object per line (for jq)");
  ec->add_option("--count", e->count, "Exit after this many samples (0: no limit)")
      ->capture_default_str();
  ec->add_flag("--since-start", e->since_start,
               "Only samples written from now on (default: also the history transient-local "
               "writers keep)");
  ec->add_option("--timeout", e->timeout,
                 "Stop after this many seconds; exit 1 if no writer was found or fewer than "
                 "--count samples came (0: wait for ever)")
      ->capture_default_str();
  ec->add_option("--max-elements", e->max_elements,
                 "Longer sequences print their first elements and a count (0: all)")
      ->capture_default_str();
  ec->callback([e] { run_echo(*e); });
}

}  // namespace tom::workers
