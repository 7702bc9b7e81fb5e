// The results log beside a ledger, the ledger's integrity checks and
// Ledger::recover: every way of losing the SQLite file gives every committed
// result back.
#include "coordinator/ledger/results_log.h"

#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include "coordinator/ledger/ledger.h"
#include "sim/base/error.h"
#include "sim/dataset.h"
#include "tests/support/files.h"

namespace tom::coord {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

using test::slurp;

void spit(const std::string& p, const std::string& text) {
  std::ofstream(p, std::ios::binary | std::ios::trunc) << text;
}

class ResultsLogTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = test::fresh_dir("rlog_" + test::current_test_name());
    path_ = (dir_ / "ledger.sqlite").string();
    campaign_ = parse_campaign(R"(name = "tiny"
[grid]
maps = [5]
lr = [0.001]
seed = [1, 2, 3]
arch = ["bel"]
)",
                               "tiny.toml");
    jobs_ = expand_jobs(campaign_);  // test set, train set, trainers seed 1, 2, 3
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::unique_ptr<Ledger> open() {
    auto l = Ledger::open(path_, campaign_.canonical());
    l->check_integrity();
    return l;
  }
  const std::string& id(size_t i) const { return jobs_[i].id; }

  // Stores a 1000-byte dataset for planner job `i` in 3 chunks.
  void store_dataset(Ledger& l, size_t i) {
    std::vector<uint8_t> bytes(1000);
    for (size_t k = 0; k < bytes.size(); ++k) bytes[k] = static_cast<uint8_t>(k * 7 + i);
    const std::string hash = sim::hex64(sim::fnv1a64(bytes.data(), bytes.size()));
    for (int c = 0; c < 3; ++c) {
      const size_t lo = static_cast<size_t>(c) * 400, hi = std::min(bytes.size(), lo + 400);
      l.store_dataset_chunk(id(i), hash, 1000, 3, c, bytes.data() + lo, hi - lo);
    }
    datasets_[id(i)] = bytes;
  }
  void finish(Ledger& l, size_t i, const std::string& worker = "w1") {
    auto a = l.assign(id(i), worker, 30);
    ASSERT_TRUE(a);
    ASSERT_EQ(l.record_result(id(i), a->attempt, worker, json{{"job", i}, {"acc", 0.5 + i}}),
              RecordOutcome::kAccepted);
  }
  // Both datasets, their planner results and the first two trainers.
  void run_most(Ledger& l) {
    l.insert_jobs(jobs_);
    for (size_t i : {0, 1}) {
      store_dataset(l, i);
      finish(l, i);
    }
    finish(l, 2);
    finish(l, 3, "w2");
  }
  // Every result recovered is the one committed.
  void expect_results_back(const std::map<std::string, json>& before) {
    auto l = open();
    EXPECT_EQ(l->results().size(), before.size());
    for (const auto& [job, payload] : before) {
      const auto r = l->result(job);
      ASSERT_TRUE(r) << job;
      EXPECT_EQ(r->payload, payload) << job;
      EXPECT_EQ(l->job(job)->state, JobState::kDone);
    }
    for (const auto& [ds, bytes] : datasets_) EXPECT_EQ(*l->load_dataset(ds), bytes) << ds;
    EXPECT_EQ(l->job(id(4))->state, JobState::kPending) << "the unfinished trainer runs again";
  }
  std::map<std::string, json> results_of(Ledger& l) {
    std::map<std::string, json> m;
    for (const auto& r : l.results()) m[r.job] = r.payload;
    return m;
  }

  fs::path dir_;
  std::string path_;
  Campaign campaign_;
  std::vector<Job> jobs_;
  std::map<std::string, std::vector<uint8_t>> datasets_;
};

TEST(ResultsLogLine, EveryLineCarriesAChecksumThatCatchesAFlippedByte) {
  const std::string line = encode_log_line({{"type", "result"}, {"job", "abc"}, {"x", 1.5}});
  ASSERT_EQ(line.back(), '\n');
  const std::string body = line.substr(0, line.size() - 1);
  EXPECT_EQ(json::parse(body).at("rec").at("job"), "abc") << "a line is plain JSON";
  const DecodedLine good = decode_log_line(body);
  ASSERT_TRUE(good.record) << good.why;
  EXPECT_EQ(good.why, "");
  for (size_t i = 0; i < body.size(); ++i) {
    std::string bad = body;
    bad[i] = static_cast<char>(bad[i] ^ 0x04);
    const DecodedLine d = decode_log_line(bad);
    EXPECT_FALSE(d.record) << "byte " << i << " flipped: " << bad;
    EXPECT_NE(d.why, "") << "byte " << i;
  }
  EXPECT_EQ(decode_log_line(body.substr(0, body.size() / 2)).why, "not a results-log line");
}

TEST_F(ResultsLogTest, EveryCommittedResultAndDatasetIsInTheLogBesideTheLedger) {
  auto l = open();
  run_most(*l);
  const LogContents log = read_results_log(results_log_path(path_));
  ASSERT_TRUE(log.header);
  EXPECT_EQ(log.header->at("spec_hash"), campaign_.hash());
  EXPECT_EQ(log.results.size(), 4u);
  EXPECT_EQ(log.datasets.size(), 2u);
  EXPECT_TRUE(log.damaged.empty());
  for (const auto& d : log.datasets)
    EXPECT_TRUE(fs::exists(dataset_copies_dir(path_) + "/" + d.at("file").get<std::string>()));
}

TEST_F(ResultsLogTest, ATornLastLineIsReportedAndCutBeforeTheNextAppend) {
  {
    auto l = open();
    l->insert_jobs(jobs_);
    store_dataset(*l, 0);
    finish(*l, 0);
  }
  const std::string log_path = results_log_path(path_);
  std::ofstream(log_path, std::ios::app) << "{\"sum\":\"0123";  // a write cut short
  EXPECT_TRUE(read_results_log(log_path).torn_tail);
  auto l = open();
  store_dataset(*l, 1);
  finish(*l, 1);
  const LogContents log = read_results_log(log_path);
  EXPECT_FALSE(log.torn_tail);
  EXPECT_TRUE(log.damaged.empty()) << log.damaged[0];
  EXPECT_EQ(log.results.size(), 2u);
}

TEST_F(ResultsLogTest, ADeletedLedgerIsRefusedAsDamageAndRecoveredWithEveryResult) {
  std::map<std::string, json> before;
  {
    auto l = open();
    run_most(*l);
    before = results_of(*l);
  }
  for (const char* s : {"", "-wal", "-shm"}) fs::remove(path_ + s);
  try {
    Ledger::open(path_, campaign_.canonical());
    FAIL() << "a missing ledger with results in its log was opened as a fresh campaign";
  } catch (const LedgerDamaged& e) {
    EXPECT_NE(std::string(e.what()).find("tomsweep recover --db " + path_), std::string::npos)
        << e.what();
  }
  EXPECT_FALSE(fs::exists(path_)) << "nothing is created in place of the lost ledger";
  const RecoverReport r = Ledger::recover(path_, campaign_.canonical(), jobs_);
  EXPECT_EQ(r.results, 4);
  EXPECT_EQ(r.datasets, 2);
  EXPECT_TRUE(r.skipped.empty());
  expect_results_back(before);
}

TEST_F(ResultsLogTest, ATruncatedLedgerIsRefusedAsDamageAndRecoveredWithEveryResult) {
  for (const uintmax_t size : {uintmax_t{0}, uintmax_t{4096}, uintmax_t{8192}}) {
    SCOPED_TRACE(size);
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    datasets_.clear();
    std::map<std::string, json> before;
    {
      auto l = open();
      run_most(*l);
      before = results_of(*l);
    }
    fs::remove(path_ + "-wal");
    fs::resize_file(path_, size);
    EXPECT_THROW(open(), LedgerDamaged);
    const RecoverReport r = Ledger::recover(path_, campaign_.canonical(), jobs_);
    EXPECT_EQ(r.results, 4);
    EXPECT_FALSE(r.moved.empty());
    expect_results_back(before);
  }
}

TEST_F(ResultsLogTest, ALedgerWhoseWalWasDeletedWentBackwardsAndIsRecovered) {
  std::map<std::string, json> before;
  {
    auto l = open();
    l->insert_jobs(jobs_);
    for (const char* s : {"", "-wal"}) fs::copy_file(path_ + s, path_ + ".old" + s);
    run_most(*l);
    before = results_of(*l);
  }
  // The file as it was before the results, without the WAL that held them.
  for (const char* s : {"", "-wal", "-shm"}) fs::remove(path_ + s);
  for (const char* s : {"", "-wal"}) fs::rename(path_ + ".old" + s, path_ + s);
  try {
    open();
    FAIL() << "a ledger that lost results opened";
  } catch (const LedgerDamaged& e) {
    EXPECT_NE(std::string(e.what()).find("went backwards"), std::string::npos) << e.what();
  }
  Ledger::recover(path_, campaign_.canonical(), jobs_);
  expect_results_back(before);
}

TEST_F(ResultsLogTest, ResultsCommittedButNotYetLoggedAreAppendedAtTheNextStart) {
  {
    auto l = open();
    run_most(*l);
  }
  const std::string log_path = results_log_path(path_);
  std::string text = slurp(log_path);
  text.erase(text.rfind('\n', text.size() - 2) + 1);  // the last result never reached the log
  spit(log_path, text);
  EXPECT_EQ(read_results_log(log_path).results.size(), 3u);
  open();
  EXPECT_EQ(read_results_log(log_path).results.size(), 4u);
}

TEST_F(ResultsLogTest, RecoverKeepsResultsOnlyTheDamagedLedgerStillHas) {
  std::map<std::string, json> before;
  {
    auto l = open();
    run_most(*l);
    before = results_of(*l);
  }
  const std::string log_path = results_log_path(path_);
  std::string text = slurp(log_path);
  text.erase(text.rfind('\n', text.size() - 2) + 1);
  spit(log_path, text);
  const RecoverReport r = Ledger::recover(path_, campaign_.canonical(), jobs_);
  EXPECT_EQ(r.results, 4);
  EXPECT_EQ(r.extra_from_old, 1);
  expect_results_back(before);
  EXPECT_EQ(read_results_log(log_path).results.size(), 4u) << "and the log has it again";
}

TEST_F(ResultsLogTest, ADamagedLogLineIsNamedAndSkippedWhileTheRestIsRecovered) {
  {
    auto l = open();
    run_most(*l);
  }
  const std::string log_path = results_log_path(path_);
  std::string text = slurp(log_path);
  const size_t at = text.rfind("\"acc\":");
  text[at + 7] = text[at + 7] == '9' ? '8' : '9';  // a flipped digit in the last result
  spit(log_path, text);
  fs::remove(path_);
  const RecoverReport r = Ledger::recover(path_, campaign_.canonical(), jobs_);
  EXPECT_EQ(r.results, 3);
  ASSERT_EQ(r.skipped.size(), 1u);
  EXPECT_NE(r.skipped[0].find(log_path + ":"), std::string::npos) << r.skipped[0];
  EXPECT_NE(r.skipped[0].find("checksum"), std::string::npos) << r.skipped[0];
}

TEST_F(ResultsLogTest, APlannerResultWhoseDatasetCopyIsLostRunsAgain) {
  {
    auto l = open();
    run_most(*l);
  }
  fs::remove(path_);
  for (const auto& e : fs::directory_iterator(dataset_copies_dir(path_)))
    if (e.path().filename().string().rfind(id(0), 0) == 0) fs::remove(e.path());
  const RecoverReport r = Ledger::recover(path_, campaign_.canonical(), jobs_);
  EXPECT_EQ(r.datasets, 1);
  EXPECT_EQ(r.results, 3);
  auto l = open();
  EXPECT_EQ(l->job(id(0))->state, JobState::kPending);
  EXPECT_EQ(l->job(id(2))->state, JobState::kDone) << "a finished trainer needs no dataset";
}

TEST_F(ResultsLogTest, RecoverRefusesALogOfAnotherCampaign) {
  {
    auto l = open();
    run_most(*l);
  }
  const Campaign other = parse_campaign(
      "name = \"other\"\n[grid]\nmaps = [5]\nlr = [0.001]\n"
      "seed = [1]\narch = [\"bel\"]\n",
      "other.toml");
  EXPECT_THROW(Ledger::recover(path_, other.canonical(), expand_jobs(other)), InputError);
  EXPECT_TRUE(fs::exists(path_)) << "nothing moved";
}

TEST_F(ResultsLogTest, ATickNoticesADeletedTruncatedOrReplacedLedgerFile) {
  {
    auto l = open();
    run_most(*l);
    l->check_alive();
    // Cut to 4096 bytes: a shrink if it was bigger; headerless zeros if the
    // data were all still in the -wal (an empty main file).
    const auto size = fs::file_size(path_);
    fs::resize_file(path_, size > 4096 ? 4096 : (size > 0 ? 0 : 4096));
    EXPECT_THROW(l->check_alive(), LedgerDamaged);
  }
  fs::remove_all(dir_);
  fs::create_directories(dir_);
  {
    auto l = open();
    run_most(*l);
    fs::remove(path_);
    EXPECT_THROW(l->check_alive(), LedgerDamaged);
  }
}

// Run by the test below in a process of its own: opens the ledger, checks
// that the job given has its result, closes.
TEST(LedgerReader, DISABLED_OpensReadsAndCloses) {
  const char* path = std::getenv("TOM_READER_LEDGER");
  const char* job = std::getenv("TOM_READER_JOB");
  if (!path || !job) GTEST_SKIP() << "a helper of the test below";
  auto r = Ledger::open_existing(path);
  ASSERT_TRUE(r->job(job));
  EXPECT_EQ(r->job(job)->state, JobState::kDone) << "the reader sees the latest commit";
}

// Readers in other processes (`status`, a test polling the ledger) come and
// go while the coordinator runs: their close must never find itself the last
// connection and delete the -wal, and the tick must never take them for damage.
TEST_F(ResultsLogTest, TicksWhileOtherProcessesOpenAndCloseTheLedgerSeeNoDamageAndLoseNothing) {
  auto l = open();
  l->insert_jobs(jobs_);
  for (size_t i : {0, 1}) store_dataset(*l, i);
  for (size_t i = 0; i < 5; ++i) {
    finish(*l, i);
    l->check_alive();
    // A fresh process (fork alone would inherit SQLite's lock bookkeeping).
    const std::string job = id(i);
    const pid_t pid = fork();
    if (pid == 0) {
      setenv("TOM_READER_LEDGER", path_.c_str(), 1);
      setenv("TOM_READER_JOB", job.c_str(), 1);
      execl("/proc/self/exe", "reader", "--gtest_filter=LedgerReader.DISABLED_OpensReadsAndCloses",
            "--gtest_also_run_disabled_tests", static_cast<char*>(nullptr));
      _exit(127);
    }
    int status = 0;
    ASSERT_EQ(waitpid(pid, &status, 0), pid);
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "reader after result " << i;
    EXPECT_TRUE(fs::exists(path_ + "-wal")) << "a reader's close deleted the -wal";
    EXPECT_NO_THROW(l->check_alive()) << "after result " << i;
  }
}

TEST_F(ResultsLogTest, ATickNoticesADeletedWalAndSavesItsCommitsFirst) {
  std::map<std::string, json> before;
  {
    auto l = open();
    run_most(*l);
    before = results_of(*l);
    fs::remove(path_ + "-wal");
    try {
      l->check_alive();
      FAIL() << "a deleted -wal went unnoticed";
    } catch (const LedgerDamaged& e) {
      EXPECT_NE(std::string(e.what()).find("copied into the ledger file"), std::string::npos)
          << e.what();
    }
  }
  auto l = open();  // nothing lost: no recover needed
  EXPECT_EQ(results_of(*l), before);
}

}  // namespace
}  // namespace tom::coord
