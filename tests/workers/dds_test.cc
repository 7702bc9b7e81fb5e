// Tests of the RAII layer over Cyclone DDS (workers/dds/dds.h). Each test joins its
// own DDS domain id of kDds (tests/workers/domains.h) with the loopback configuration,
// so tests cannot hear each other, and every wait has a timeout. Multi-process
// tests re-execute this binary as the other process (see Child).
#include "workers/dds/dds.h"
#include "workers/protocol/protocol.h"

#include <gtest/gtest.h>
#include <malloc.h>
#include <signal.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <cstring>

#include <chrono>
#include <cstdint>
#include <fstream>
#include <functional>
#include <map>
#include <memory>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "tests/support/files.h"
#include "tests/workers/domains.h"

namespace tom::dds {
namespace {

// The generic layer is tested with tomsweep's messages (workers/protocol/).
using protocol::Campaign;
using protocol::CampaignState;
using protocol::Dataset;
using protocol::Job;
using protocol::JobKind;
using protocol::JobState;
using protocol::Progress;
using protocol::Result;
using protocol::Worker;
namespace qos = protocol::qos;

// This file's DDS domain ids (tests/workers/domains.h).
constexpr tom::test_domains::Range kDomains = tom::test_domains::kDds;

using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

const std::string kDeployFile = std::string(TOM_SOURCE_DIR) + "/deploy/cyclonedds-local.xml";

std::string deploy_config() {
  return config_file(kDeployFile);
}

Job sample_job(const std::string& id, JobState state) {
  Job j;
  j.job_id = id;
  j.campaign_id = "c0ffee";
  j.kind = JobKind::kTrain;
  j.descriptor_json = R"({"arch":"sps","lr":0.001,"seed":3})";
  j.state = state;
  j.attempt = 2;
  j.worker_id = "host-a:4242";
  j.lease_seconds = 30;
  j.inputs_json = R"({"0123456789abcdef":"fedcba9876543210"})";
  j.worker_participant = "0110c3aa0000000000000000000001c1";
  return j;
}

void expect_same_job(const Job& a, const Job& b) {
  EXPECT_EQ(a.job_id, b.job_id);
  EXPECT_EQ(a.campaign_id, b.campaign_id);
  EXPECT_EQ(a.kind, b.kind);
  EXPECT_EQ(a.descriptor_json, b.descriptor_json);
  EXPECT_EQ(a.state, b.state);
  EXPECT_EQ(a.attempt, b.attempt);
  EXPECT_EQ(a.worker_id, b.worker_id);
  EXPECT_EQ(a.lease_seconds, b.lease_seconds);
  EXPECT_EQ(a.inputs_json, b.inputs_json);
  EXPECT_EQ(a.worker_participant, b.worker_participant);
}

// 1 MiB of a fixed, non-repeating byte pattern (a 64-bit LCG with a fixed
// seed), so a misplaced fragment cannot go unnoticed.
Dataset mebibyte_chunk() {
  Dataset d;
  d.dataset_id = "d5e7";
  d.chunk_index = 3;
  d.campaign_id = "c0ffee";
  d.total_chunks = 8;
  d.total_bytes = 8u << 20;
  d.content_hash = "9f86d081884c7d659a2feaa0c55ad015";
  d.chunk.resize(1u << 20);
  uint64_t x = 0x2545F4914F6CDD1Dull;
  for (auto& b : d.chunk) {
    x = x * 6364136223846793005ull + 1442695040888963407ull;
    b = static_cast<uint8_t>(x >> 56);
  }
  return d;
}

Worker sample_worker(const std::string& id) {
  Worker w;
  w.worker_id = id;
  w.host = "host-a";
  w.pid = 4242;
  w.roles = {JobKind::kPlan, JobKind::kTrain};
  w.total_slots = 4;
  w.free_slots = 3;
  w.campaign_id = "c0ffee";
  w.domain_id = 7;
  w.running_job_ids = {"j1", "j2"};
  w.version = "tomsweep 0.1.0";
  return w;
}

// Takes samples until `want` arrived or the timeout passed.
template <class T>
std::vector<Sample<T>> take_at_least(const Reader<T>& r, std::size_t want, Duration timeout) {
  std::vector<Sample<T>> got;
  const auto deadline = Clock::now() + timeout;
  while (got.size() < want) {
    const auto left = deadline - Clock::now();
    if (left <= Duration::zero() || !r.wait_for_data(left)) break;
    for (auto& s : r.take()) got.push_back(std::move(s));
  }
  return got;
}

// Roles of the child processes of the multi-process tests, selected by
// TOM_DDS_CHILD="role:domain[:arg]". The return value is the exit code.
int run_child_role(const std::string& spec) {
  std::vector<std::string> part;
  std::stringstream ss(spec);
  for (std::string x; std::getline(ss, x, ':');) part.push_back(x);
  if (part.size() < 2) return 90;
  const auto domain = static_cast<uint32_t>(std::stoul(part[1]));
  const std::string arg = part.size() > 2 ? part[2] : "";
  Participant p(domain, deploy_config());
  if (part[0] == "send-job-and-chunk") {
    Topic<Job> tj(p);
    Topic<Dataset> td(p);
    Writer<Job> wj(p, tj, qos::job());
    Writer<Dataset> wd(p, td, qos::dataset());
    if (!wj.wait_for_matched(1, 10s) || !wd.wait_for_matched(1, 10s)) return 2;
    wj.write(sample_job("f00d", JobState::kRunning));
    wd.write(mebibyte_chunk());
    if (!wj.wait_for_acks(10s) || !wd.wait_for_acks(10s)) return 3;
    return 0;
  }
  if (part[0] == "worker") {  // arg: the worker id; "doomed" offers a 1 s lease
    Topic<Worker> t(p);
    Writer<Worker> w(p, t, qos::worker(arg == "doomed" ? Duration(1s) : qos::kWorkerLease));
    w.write(sample_worker(arg));
    std::this_thread::sleep_for(60s);  // the parent kills us long before
    return 4;
  }
  return 91;
}

// Before main: a child re-executed by Child runs its role and exits, so it
// never reaches GoogleTest.
const int kChildHook = [] {
  const char* role = std::getenv("TOM_DDS_CHILD");
  if (role == nullptr) return 0;
  int code = 100;
  try {
    code = run_child_role(role);
  } catch (...) {
    code = 101;
  }
  std::_Exit(code);
}();

// A child process: fork, then exec this test binary with TOM_DDS_CHILD=role,
// so the child is a fresh process whatever threads the parent runs (LibTorch
// and OpenMP start some in this binary, and fork alone would copy a process
// whose other threads vanished). Killed and reaped on destruction.
class Child {
 public:
  explicit Child(const std::string& role) {
    // Everything exec needs is prepared before fork: only execve and _exit
    // run in the child.
    std::vector<std::string> env_strings{"TOM_DDS_CHILD=" + role};
    for (char** e = environ; *e != nullptr; ++e)
      if (std::strncmp(*e, "TOM_DDS_CHILD=", 14) != 0) env_strings.emplace_back(*e);
    std::vector<char*> envp;
    for (auto& e : env_strings) envp.push_back(e.data());
    envp.push_back(nullptr);
    std::string exe = "/proc/self/exe", filter = "--gtest_filter=-*";
    char* argv[] = {exe.data(), filter.data(), nullptr};
    pid_ = fork();
    if (pid_ == 0) {
      execve(exe.c_str(), argv, envp.data());
      _exit(99);
    }
  }
  ~Child() {
    if (pid_ > 0) {
      kill(pid_, SIGKILL);
      waitpid(pid_, nullptr, 0);
    }
  }
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;

  bool started() const { return pid_ > 0; }
  void kill9() { kill(pid_, SIGKILL); }
  // The exit code, or -1 if it did not exit within timeout (it is killed), or
  // -2 if a signal ended it.
  int wait(Duration timeout) {
    const auto deadline = Clock::now() + timeout;
    while (true) {
      int status = 0;
      const pid_t r = waitpid(pid_, &status, WNOHANG);
      if (r == pid_) {
        pid_ = -1;
        return WIFEXITED(status) ? WEXITSTATUS(status) : -2;
      }
      if (Clock::now() >= deadline) {
        kill9();
        waitpid(pid_, nullptr, 0);
        pid_ = -1;
        return -1;
      }
      std::this_thread::sleep_for(10ms);  // reaping a process, not DDS
    }
  }

 private:
  pid_t pid_ = -1;
};

// Strips the XML declaration, comments and whitespace between tags.
std::string canonical_xml(std::string s) {
  s = std::regex_replace(s, std::regex(R"(<\?xml[^>]*\?>)"), "");
  s = std::regex_replace(s, std::regex(R"(<!--[\s\S]*?-->)"), "");
  s = std::regex_replace(s, std::regex(R"(>\s+<)"), "><");
  s = std::regex_replace(s, std::regex(R"(^\s+|\s+$)"), "");
  return s;
}

// ---------------------------------------------------------------------------

TEST(DdsConfig, LocalConfigStringMatchesTheDeployFile) {
  ASSERT_TRUE(std::ifstream(kDeployFile)) << kDeployFile;
  EXPECT_EQ(canonical_xml(test::slurp(kDeployFile)), canonical_xml(local_config()));
}

TEST(DdsConfig, RejectsAParticipantIndexBeyondThePortMapping) {
  LocalConfig s;
  s.max_participant_index = 120;
  EXPECT_THROW(local_config(s), std::invalid_argument);
  EXPECT_THROW(config_file("/nonexistent/cyclonedds.xml"), std::invalid_argument);
}

TEST(Dds, JobWrittenByOneParticipantIsReadByAnother) {
  Participant pub(kDomains[0], deploy_config());
  Participant sub(kDomains[0], deploy_config());
  Topic<Job> tw(pub), tr(sub);
  Writer<Job> w(pub, tw, qos::job());
  Reader<Job> r(sub, tr, qos::job());
  ASSERT_TRUE(w.wait_for_matched(1, 5s));
  ASSERT_TRUE(r.wait_for_matched(1, 5s));

  const Job sent = sample_job("a1b2", JobState::kAssigned);
  w.write(sent);
  const auto got = take_at_least(r, 1, 5s);
  ASSERT_EQ(got.size(), 1u);
  EXPECT_TRUE(got[0].info.valid);
  EXPECT_EQ(got[0].info.instance_state, InstanceState::kAlive);
  EXPECT_EQ(got[0].info.publication, w.instance_handle());
  expect_same_job(got[0].data, sent);
  EXPECT_TRUE(r.take().empty());
}

TEST(Dds, OneMebibyteDatasetChunkArrivesIntact) {
  // The generated config string, not the file, to show both work.
  Participant pub(kDomains[1], local_config());
  Participant sub(kDomains[1], local_config());
  Topic<Dataset> tw(pub), tr(sub);
  Writer<Dataset> w(pub, tw, qos::dataset());
  Reader<Dataset> r(sub, tr, qos::dataset());
  ASSERT_TRUE(w.wait_for_matched(1, 5s));

  const Dataset sent = mebibyte_chunk();
  w.write(sent);
  EXPECT_TRUE(w.wait_for_acks(5s));
  const auto got = take_at_least(r, 1, 5s);
  ASSERT_EQ(got.size(), 1u);
  const Dataset& d = got[0].data;
  EXPECT_EQ(d.dataset_id, sent.dataset_id);
  EXPECT_EQ(d.chunk_index, sent.chunk_index);
  EXPECT_EQ(d.campaign_id, sent.campaign_id);
  EXPECT_EQ(d.total_chunks, sent.total_chunks);
  EXPECT_EQ(d.total_bytes, sent.total_bytes);
  EXPECT_EQ(d.content_hash, sent.content_hash);
  EXPECT_TRUE(d.chunk == sent.chunk);
}

TEST(Dds, JobAndMebibyteChunkCrossFromAnotherProcess) {
  const Dataset chunk = mebibyte_chunk();
  const Job job = sample_job("f00d", JobState::kRunning);
  Child child("send-job-and-chunk:" + kDomains.arg(2));

  ASSERT_TRUE(child.started());

  Participant p(kDomains[2], deploy_config());
  Topic<Job> tj(p);
  Topic<Dataset> td(p);
  Reader<Job> rj(p, tj, qos::job());
  Reader<Dataset> rd(p, td, qos::dataset());
  // Generous timeouts: the child first loads this binary (LibTorch included).
  const auto jobs = take_at_least(rj, 1, 20s);
  const auto chunks = take_at_least(rd, 1, 20s);
  EXPECT_EQ(child.wait(20s), 0);
  ASSERT_EQ(jobs.size(), 1u);
  expect_same_job(jobs[0].data, job);
  ASSERT_EQ(chunks.size(), 1u);
  EXPECT_TRUE(chunks[0].data.chunk == chunk.chunk);
}

TEST(Dds, LateJoiningReaderGetsTheLastJobOfEachKey) {
  Participant pub(kDomains[3], deploy_config());
  Topic<Job> tw(pub);
  Writer<Job> w(pub, tw, qos::job());
  w.write(sample_job("aaaa", JobState::kPending));
  w.write(sample_job("aaaa", JobState::kRunning));
  w.write(sample_job("bbbb", JobState::kPending));

  Participant sub(kDomains[3], deploy_config());
  Topic<Job> tr(sub);
  Reader<Job> r(sub, tr, qos::job());
  ASSERT_TRUE(r.wait_for_matched(1, 5s));
  auto got = take_at_least(r, 2, 5s);
  // Nothing more is coming: a third sample would be an old state of "aaaa".
  if (r.wait_for_data(200ms))
    for (auto& s : r.take()) got.push_back(std::move(s));
  ASSERT_EQ(got.size(), 2u);
  std::map<std::string, JobState> latest;
  for (const auto& s : got) latest[s.data.job_id] = s.data.state;
  EXPECT_EQ(latest["aaaa"], JobState::kRunning);
  EXPECT_EQ(latest["bbbb"], JobState::kPending);
}

TEST(Dds, WaitForMatchedReturnsFalseWhenNothingMatches) {
  Participant p(kDomains[4], deploy_config());
  Topic<Job> t(p);
  Writer<Job> w(p, t, qos::job());
  auto t0 = Clock::now();
  EXPECT_FALSE(w.wait_for_matched(1, 300ms));
  auto waited = Clock::now() - t0;
  EXPECT_GE(waited, 290ms);
  EXPECT_LT(waited, 2s);

  Topic<Result> tr(p);
  Reader<Result> r(p, tr, qos::result());
  t0 = Clock::now();
  EXPECT_FALSE(r.wait_for_matched(1, 300ms));
  EXPECT_FALSE(r.wait_for_data(100ms));
  EXPECT_LT(Clock::now() - t0, 2s);
}

TEST(Dds, ReliableReaderDoesNotMatchABestEffortWriter) {
  Participant p(kDomains[5], deploy_config());
  Participant q(kDomains[5], deploy_config());
  Topic<Progress> tp(p), tq(q);
  Writer<Progress> w(p, tp, qos::progress());
  Reader<Progress> r(q, tq, Qos(qos::progress()).reliable());
  EXPECT_FALSE(r.wait_for_matched(1, 500ms));
  Reader<Progress> ok(q, tq, qos::progress());
  EXPECT_TRUE(ok.wait_for_matched(1, 5s));
}

TEST(Dds, ReaderSeesNoWritersWhenTheWritersParticipantIsDeleted) {
  Participant coord(kDomains[6], deploy_config());
  Topic<Worker> tc(coord);
  Reader<Worker> r(coord, tc, qos::worker_reader());
  {
    Participant worker(kDomains[6], deploy_config());
    Topic<Worker> tw(worker);
    Writer<Worker> w(worker, tw, qos::worker());
    ASSERT_TRUE(w.wait_for_matched(1, 5s));
    w.write(sample_worker("w1"));
    const auto got = take_at_least(r, 1, 5s);
    ASSERT_EQ(got.size(), 1u);
    EXPECT_EQ(got[0].data.roles, (std::vector<JobKind>{JobKind::kPlan, JobKind::kTrain}));
    EXPECT_EQ(got[0].data.running_job_ids, (std::vector<std::string>{"j1", "j2"}));
    EXPECT_EQ(r.liveliness_status().alive, 1u);
  }  // the worker's participant (and its writer) is deleted here

  ASSERT_TRUE(r.wait_for_data(5s));
  const auto gone = r.take();
  ASSERT_EQ(gone.size(), 1u);
  EXPECT_FALSE(gone[0].info.valid);
  EXPECT_EQ(gone[0].info.instance_state, InstanceState::kNoWriters);
  EXPECT_EQ(gone[0].data.worker_id, "w1");  // the key of an invalid sample is set
  const LivelinessStatus live = r.liveliness_status();
  EXPECT_EQ(live.alive, 0u);
  EXPECT_EQ(live.alive_change, -1);
}

TEST(Dds, KilledWorkerProcessLosesLivelinessWithinItsLease) {
  constexpr auto kLease = 1s;  // what the "worker:...:doomed" role offers
  Child child("worker:" + kDomains.arg(7) + ":doomed");

  ASSERT_TRUE(child.started());

  Participant coord(kDomains[7], deploy_config());
  Topic<Worker> t(coord);
  Reader<Worker> r(coord, t, qos::worker_reader());
  const auto hello = take_at_least(r, 1, 20s);
  ASSERT_EQ(hello.size(), 1u);
  EXPECT_EQ(hello[0].data.worker_id, "doomed");
  EXPECT_EQ(r.liveliness_status().alive, 1u);

  child.kill9();
  const auto t0 = Clock::now();
  ASSERT_TRUE(r.wait_for_liveliness_change(kLease + 3s));
  const auto detected = Clock::now() - t0;
  const LivelinessStatus live = r.liveliness_status();
  EXPECT_EQ(live.alive, 0u);
  EXPECT_EQ(live.not_alive, 1u);
  EXPECT_EQ(live.not_alive_change, 1);
  EXPECT_LT(detected, kLease + 1500ms);

  // The instance goes NOT_ALIVE_NO_WRITERS: the coordinator learns which
  // worker died from the key of the invalid sample.
  const auto gone = take_at_least(r, 1, 2s);
  ASSERT_EQ(gone.size(), 1u);
  EXPECT_FALSE(gone[0].info.valid);
  EXPECT_EQ(gone[0].info.instance_state, InstanceState::kNoWriters);
  EXPECT_EQ(gone[0].data.worker_id, "doomed");
  EXPECT_EQ(child.wait(2s), -2);
}

TEST(Dds, TwelveProcessesJoinOneDomainOnLoopback) {
  // Cyclone's default MaxAutoParticipantIndex (9) fails the 11th process with
  // "Failed to find a free participant index"; the local config allows 99.
  constexpr int kWorkers = 11;
  std::vector<std::unique_ptr<Child>> workers;
  for (int i = 0; i < kWorkers; ++i) {
    workers.push_back(
        std::make_unique<Child>("worker:" + kDomains.arg(13) + ":w" + std::to_string(i)));

    ASSERT_TRUE(workers.back()->started());
  }
  Participant coord(kDomains[13], deploy_config());
  Topic<Worker> t(coord);
  Reader<Worker> r(coord, t, qos::worker_reader());
  std::set<std::string> seen;
  // Eleven children loading this binary at once take a few seconds on a
  // loaded machine; the deadline only bounds a failure.
  const auto deadline = Clock::now() + 30s;
  while (seen.size() < kWorkers && Clock::now() < deadline) {
    if (r.wait_for_data(deadline - Clock::now()))
      for (const auto& w : r.take_data()) seen.insert(w.worker_id);
  }
  EXPECT_EQ(seen.size(), static_cast<std::size_t>(kWorkers));
  EXPECT_EQ(r.matched_status().current, static_cast<uint32_t>(kWorkers));
  // A child that failed to create its participant has exited (code 101).
  for (auto& w : workers) {
    w->kill9();
    EXPECT_EQ(w->wait(2s), -2);
  }
}

TEST(Dds, WaitSetReportsWhichReaderHasDataAndTheGuard) {
  Participant p(kDomains[8], deploy_config());
  Participant q(kDomains[8], deploy_config());
  Topic<Job> tjp(p), tjq(q);
  Topic<Result> trp(p), trq(q);
  Writer<Result> wr(p, trp, qos::result());
  Reader<Job> rj(q, tjq, qos::job());
  Reader<Result> rr(q, trq, qos::result());
  GuardCondition stop(q);
  WaitSet ws(q);
  ws.attach_data(rj, 1);
  ws.attach_data(rr, 2);
  ws.attach_guard(stop, 3);
  ws.attach_status(rr, 4);

  // Matching shows on the status attachment; consuming it quiets it.
  auto fired = ws.wait(5s);
  EXPECT_EQ(fired, std::vector<WaitSet::Token>{4});
  EXPECT_EQ(rr.matched_status().current, 1u);

  const auto t0 = Clock::now();
  EXPECT_TRUE(ws.wait(200ms).empty());
  EXPECT_GE(Clock::now() - t0, 190ms);

  Result res;
  res.job_id = "a1b2";
  res.attempt = 1;
  res.ok = true;
  res.payload_json = R"({"acc":0.9})";
  wr.write(res);
  res.attempt = 2;  // another instance: the key is job id + attempt
  wr.write(res);
  fired = ws.wait(5s);
  EXPECT_EQ(fired, std::vector<WaitSet::Token>{2});
  std::set<uint32_t> attempts;
  const auto got = take_at_least(rr, 2, 5s);
  for (const auto& s : got) attempts.insert(s.data.attempt);
  EXPECT_EQ(attempts, (std::set<uint32_t>{1, 2}));

  std::thread t([&] { stop.trigger(); });
  fired = ws.wait(5s);
  t.join();
  EXPECT_EQ(fired, std::vector<WaitSet::Token>{3});
  EXPECT_TRUE(ws.wait(100ms).empty()) << "the guard is reset by the wait that reports it";
}

TEST(Dds, DisposedJobIsSeenAsDisposedWithItsKey) {
  Participant p(kDomains[9], deploy_config());
  Topic<Job> t(p);
  Writer<Job> w(p, t, qos::job());
  Reader<Job> r(p, t, qos::job());
  const Job j = sample_job("dead", JobState::kFailed);
  w.write(j);
  ASSERT_EQ(take_at_least(r, 1, 5s).size(), 1u);
  w.dispose(j);
  const auto got = take_at_least(r, 1, 5s);
  ASSERT_EQ(got.size(), 1u);
  EXPECT_FALSE(got[0].info.valid);
  EXPECT_EQ(got[0].info.instance_state, InstanceState::kDisposed);
  EXPECT_EQ(got[0].data.job_id, "dead");
}

// What the coordinator must not miss (issue 10, the full-disk worker): a
// dispose or a departed writer that follows a sample not yet taken produces
// no invalid sample of its own; the end of the instance shows only in the
// instance state of that last valid sample.
TEST(Dds, AnInstanceEndingBeforeItsLastSampleIsTakenShowsOnlyOnThatSample) {
  Participant coord(kDomains[15], deploy_config());
  Topic<Worker> tc(coord);
  Reader<Worker> r(coord, tc, qos::worker_reader());
  {
    Participant worker(kDomains[15], deploy_config());
    Topic<Worker> tw(worker);
    Writer<Worker> w(worker, tw, qos::worker());
    ASSERT_TRUE(w.wait_for_matched(1, 5s));
    w.write(sample_worker("w1"));
    ASSERT_EQ(take_at_least(r, 1, 5s).size(), 1u);
    w.write(sample_worker("w1"));  // an announcement, then at once the withdrawal
    w.dispose(sample_worker("w1"));
    ASSERT_TRUE(w.wait_for_acks(5s));
    w.write(sample_worker("w2"));  // a worker that dies right after announcing
    ASSERT_TRUE(w.wait_for_acks(5s));
  }                                    // the participant goes
  std::this_thread::sleep_for(500ms);  // everything has arrived
  std::map<std::string, std::vector<SampleInfo>> by_worker;
  for (const auto& s : r.take()) by_worker[s.data.worker_id].push_back(s.info);
  ASSERT_EQ(by_worker["w1"].size(), 1u);
  EXPECT_TRUE(by_worker["w1"][0].valid);
  EXPECT_EQ(by_worker["w1"][0].instance_state, InstanceState::kDisposed);
  ASSERT_EQ(by_worker["w2"].size(), 1u);
  EXPECT_TRUE(by_worker["w2"][0].valid);
  EXPECT_EQ(by_worker["w2"][0].instance_state, InstanceState::kNoWriters);
  EXPECT_TRUE(r.take().empty()) << "no later sample reports the end";
}

TEST(Dds, ReadKeepsSamplesAndOnlyNewSkipsThoseAlreadyRead) {
  Participant p(kDomains[10], deploy_config());
  Topic<Campaign> t(p);
  Writer<Campaign> w(p, t, qos::campaign());
  Reader<Campaign> r(p, t, qos::campaign());
  Campaign c;
  c.campaign_id = "c0ffee";
  c.name = "tiny";
  c.jobs_total = 12;
  c.jobs_done = 5;
  c.state = CampaignState::kRunning;
  c.started_unix_ms = 1700000000000;
  w.write(c);
  ASSERT_TRUE(r.wait_for_data(5s));
  const auto first = r.read();
  ASSERT_EQ(first.size(), 1u);
  EXPECT_EQ(first[0].data.jobs_done, 5u);
  EXPECT_EQ(first[0].data.started_unix_ms, 1700000000000);
  EXPECT_TRUE(r.read().empty());
  EXPECT_EQ(r.read(16, false).size(), 1u);
  EXPECT_EQ(r.take_data().size(), 1u);
  EXPECT_TRUE(r.take().empty());
}

TEST(Dds, ReaderIgnoringItsOwnParticipantHearsOnlyOthers) {
  Participant coord(kDomains[14], deploy_config());
  Participant planner(kDomains[14], deploy_config());
  Topic<Dataset> tc(coord), tp(planner);
  Writer<Dataset> serve(coord, tc, qos::dataset());
  Reader<Dataset> r(coord, tc, Qos(qos::dataset()).ignore_own_participant());
  Writer<Dataset> w(planner, tp, qos::dataset());
  ASSERT_TRUE(w.wait_for_matched(1, 5s));
  Dataset own;
  own.dataset_id = "served";
  serve.write(own);
  Dataset other;
  other.dataset_id = "planned";
  w.write(other);
  auto got = take_at_least(r, 1, 5s);
  if (r.wait_for_data(200ms))
    for (auto& s : r.take()) got.push_back(std::move(s));
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0].data.dataset_id, "planned");
}

TEST(Dds, MovedWrapperKeepsWorkingAndTheSourceIsEmpty) {
  Participant p0(kDomains[11], deploy_config());
  Participant p = std::move(p0);
  EXPECT_EQ(p0.handle(), 0);
  Topic<Progress> t(p);
  Writer<Progress> w0(p, t, qos::progress());
  Reader<Progress> r0(p, t, qos::progress());
  Writer<Progress> w = std::move(w0);
  Reader<Progress> r(std::move(r0));
  EXPECT_EQ(w0.handle(), 0);
  EXPECT_EQ(r0.handle(), 0);
  Progress pr;
  pr.job_id = "a1b2";
  pr.epoch = 3;
  pr.loss = 0.25;
  w.write(pr);
  const auto got = take_at_least(r, 1, 5s);
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0].data.epoch, 3u);
  EXPECT_DOUBLE_EQ(got[0].data.loss, 0.25);
  EXPECT_LT(r.liveliness_status().not_alive, 1u);
}

TEST(Dds, ErrorsNameTheCallAndTheReturnCode) {
  Participant p(kDomains[12], deploy_config());
  try {
    Topic<Job> bad(p, "1-not a topic name");
    FAIL() << "created a topic with an invalid name";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("dds_create_topic [1-not a topic name]"),
              std::string::npos)
        << e.what();
    EXPECT_LT(e.code(), 0);
  }
  // A second, different configuration for a domain this process already uses.
  EXPECT_THROW(Participant(kDomains[12], local_config()), Error);
}

// A job with a descriptor of n bytes.
Job job_with_descriptor(const std::string& id, size_t n) {
  Job j = sample_job(id, JobState::kPending);
  j.descriptor_json = "\"" + std::string(n > 2 ? n - 2 : 0, 'x') + "\"";
  return j;
}

TEST(Dds, AnExactSizeWriterGivesLiveAndLateReadersTheSameSamples) {
  Participant pub(kDomains[16], deploy_config());
  Topic<Job> tw(pub);
  Writer<Job> w(pub, tw, qos::job());
  ASSERT_TRUE(w.keep_exact_size_history());
  Participant sub(kDomains[16], deploy_config());
  Topic<Job> tl(sub);
  Reader<Job> live(sub, tl, qos::job_reader());
  ASSERT_TRUE(live.wait_for_matched(1, 5s));

  std::vector<Job> sent = {sample_job("aaaa", JobState::kPending),  // learns the type
                           sample_job("aaaa", JobState::kRunning),
                           job_with_descriptor("bbbb", 10000), job_with_descriptor("cccc", 5000)};
  sent[3].campaign_id.clear();
  sent[3].worker_id.clear();
  for (const Job& j : sent) w.write(j);

  const auto got = take_at_least(live, sent.size(), 5s);
  ASSERT_EQ(got.size(), sent.size());
  for (size_t i = 0; i < sent.size(); ++i) expect_same_job(got[i].data, sent[i]);

  Reader<Job> late(sub, tl, qos::job());
  auto history = take_at_least(late, 3, 5s);
  ASSERT_EQ(history.size(), 3u);
  std::map<std::string, Job> last;
  for (const auto& s : history) last[s.data.job_id] = s.data;
  expect_same_job(last["aaaa"], sent[1]);
  expect_same_job(last["bbbb"], sent[2]);
  expect_same_job(last["cccc"], sent[3]);
}

// Heap in use by this process (glibc), in bytes.
size_t heap_in_use() {
  return mallinfo2().uordblks;
}

TEST(Dds, AnExactSizeWriterKeepsAKibibyteJobInAboutItsOwnSize) {
  Participant p(kDomains[17], deploy_config());
  Topic<Job> plain_topic(p, "test/PlainJob");
  Topic<Job> exact_topic(p, "test/ExactJob");
  Writer<Job> plain(p, plain_topic, qos::job());
  Writer<Job> exact(p, exact_topic, qos::job());
  ASSERT_TRUE(exact.keep_exact_size_history());
  exact.write(job_with_descriptor("first", 1000));
  const int n = 2000;
  const auto per_job = [&](const Writer<Job>& w) {
    const size_t before = heap_in_use();
    for (int i = 0; i < n; ++i) w.write(job_with_descriptor("job-" + std::to_string(i), 1000));
    return (static_cast<double>(heap_in_use()) - static_cast<double>(before)) / n;
  };
  const double rounded = per_job(plain);
  const double own_size = per_job(exact);
  std::printf(
      "[ measured ] heap per 1 KiB job in a transient-local history: %.0f B plain, %.0f B exact "
      "size\n",
      rounded, own_size);
  // Cyclone 0.10 rounds the plain sample up to 4 KiB.
  EXPECT_GT(rounded, 4096.0);
  EXPECT_LT(own_size, 2500.0);
}

}  // namespace
}  // namespace tom::dds
