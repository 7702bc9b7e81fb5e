#include "coordinator/dispatch.h"

#include <algorithm>
#include <utility>

#include <gtest/gtest.h>

namespace tom::coord {
namespace {

using nlohmann::json;

WorkerAnnouncement worker(std::set<Role> roles, uint32_t slots, int64_t pid = 100) {
  WorkerAnnouncement a;
  a.roles = std::move(roles);
  a.slots = slots;
  a.pid = pid;
  a.host = "h";
  return a;
}

const std::set<Role> kBoth{Role::kPlan, Role::kTrain};

// --- WorkerTable ---

TEST(WorkerTable, AWorkerJoinsOnItsFirstAnnouncementOnly) {
  WorkerTable t;
  EXPECT_TRUE(t.announce("w1", worker(kBoth, 2)).joined);
  EXPECT_FALSE(t.announce("w1", worker(kBoth, 2)).joined);
  ASSERT_NE(t.find("w1"), nullptr);
  EXPECT_EQ(t.find("w1")->slots, 2u);
}

TEST(WorkerTable, AKnownWorkerAnnouncingAnotherPidHasRestartedFromTheOldPid) {
  WorkerTable t;
  EXPECT_FALSE(t.announce("w1", worker(kBoth, 1, 100)).restarted_from);
  EXPECT_FALSE(t.announce("w1", worker(kBoth, 1, 100)).restarted_from);
  const AnnounceOutcome out = t.announce("w1", worker(kBoth, 1, 200));
  ASSERT_TRUE(out.restarted_from);
  EXPECT_EQ(*out.restarted_from, 100);
  EXPECT_EQ(t.find("w1")->pid, 200);
}

TEST(WorkerTable, AnAnnouncementReplacesRolesSlotsCampaignAndHost) {
  WorkerTable t;
  t.announce("w1", worker(kBoth, 4));
  WorkerAnnouncement a = worker({Role::kTrain}, 1);
  a.campaign = "c1";
  a.host = "h2";
  t.announce("w1", a);
  const WorkerState* w = t.find("w1");
  ASSERT_NE(w, nullptr);
  EXPECT_EQ(w->roles, std::set<Role>{Role::kTrain});
  EXPECT_EQ(w->slots, 1u);
  EXPECT_EQ(w->campaign, "c1");
  EXPECT_EQ(w->host, "h2");
}

TEST(WorkerTable, SuspendingSucceedsOnceForAKnownWorkerAndNeverForAnUnknownOne) {
  WorkerTable t;
  t.announce("w1", worker(kBoth, 1));
  EXPECT_FALSE(t.suspend("nobody"));
  EXPECT_TRUE(t.suspend("w1"));
  EXPECT_TRUE(t.find("w1")->suspended);
  EXPECT_FALSE(t.suspend("w1"));
}

TEST(WorkerTable, AnAnnouncementEndsASuspension) {
  WorkerTable t;
  t.announce("w1", worker(kBoth, 1));
  t.suspend("w1");
  t.announce("w1", worker(kBoth, 1));
  EXPECT_FALSE(t.find("w1")->suspended);
}

TEST(WorkerTable, RemovingForgetsAWorkerAndSaysWhetherItWasKnown) {
  WorkerTable t;
  t.announce("w2", worker(kBoth, 1));
  t.announce("w1", worker(kBoth, 1));
  EXPECT_EQ(t.ids(), (std::vector<std::string>{"w1", "w2"}));
  EXPECT_TRUE(t.remove("w1"));
  EXPECT_FALSE(t.remove("w1"));
  EXPECT_EQ(t.find("w1"), nullptr);
  EXPECT_EQ(t.ids(), std::vector<std::string>{"w2"});
}

// --- slots and picking a worker ---

TEST(Dispatch, BoundAndPlannerJobsGoToPlannerWorkersAndTrainerJobsToTrainers) {
  EXPECT_EQ(role_for(JobKind::kPlan), Role::kPlan);
  EXPECT_EQ(role_for(JobKind::kBound), Role::kPlan);
  EXPECT_EQ(role_for(JobKind::kTrain), Role::kTrain);
}

TEST(Dispatch, PlannerWorkersAreAskedForPlanAndBoundJobsAndTrainersForTrainJobs) {
  EXPECT_EQ(kinds_for({Role::kPlan}), (std::vector<JobKind>{JobKind::kPlan, JobKind::kBound}));
  EXPECT_EQ(kinds_for({Role::kTrain}), std::vector<JobKind>{JobKind::kTrain});
  EXPECT_EQ(kinds_for(kBoth),
            (std::vector<JobKind>{JobKind::kPlan, JobKind::kTrain, JobKind::kBound}));
}

TEST(Dispatch, FreeSlotsAreSlotsMinusJobsHeldAndNeverNegative) {
  WorkerTable t;
  t.announce("a", worker(kBoth, 2));
  t.announce("b", worker(kBoth, 3));
  EXPECT_EQ(free_slots(t, {}), 5);
  EXPECT_EQ(free_slots(t, {{"a", 3}, {"b", 1}}), 2);  // a over-full counts as 0, not -1
}

TEST(Dispatch, ASuspendedWorkerHasNoFreeSlots) {
  WorkerTable t;
  t.announce("a", worker(kBoth, 2));
  t.announce("b", worker(kBoth, 3));
  t.suspend("b");
  EXPECT_EQ(free_slots(t, {}), 2);
}

// A table of the workers `named`, each announced once, in order.
WorkerTable table_of(const std::vector<std::pair<std::string, WorkerAnnouncement>>& named) {
  WorkerTable t;
  for (const auto& [id, a] : named) t.announce(id, a);
  return t;
}

TEST(Dispatch, AJobGoesToTheWorkerWithTheMostFreeSlots) {
  const WorkerTable t = table_of({{"a", worker(kBoth, 4)}, {"b", worker(kBoth, 2)}});
  EXPECT_EQ(pick_worker(t, {{"a", 3}}, Role::kTrain), "b");
  EXPECT_EQ(pick_worker(t, {{"a", 1}}, Role::kTrain), "a");
}

TEST(Dispatch, ATieOfFreeSlotsGoesToTheLowestWorkerId) {
  const WorkerTable t = table_of({{"b", worker(kBoth, 2)}, {"a", worker(kBoth, 2)}});
  EXPECT_EQ(pick_worker(t, {}, Role::kPlan), "a");
}

TEST(Dispatch, AWorkerWithoutTheRoleGetsNoJob) {
  WorkerTable t = table_of({{"a", worker({Role::kPlan}, 4)}, {"b", worker({Role::kTrain}, 1)}});
  EXPECT_EQ(pick_worker(t, {}, Role::kTrain), "b");
  t.remove("b");
  EXPECT_EQ(pick_worker(t, {}, Role::kTrain), std::nullopt);
}

TEST(Dispatch, ASuspendedWorkerGetsNoJob) {
  WorkerTable t = table_of({{"a", worker(kBoth, 4)}, {"b", worker(kBoth, 1)}});
  t.suspend("a");
  EXPECT_EQ(pick_worker(t, {}, Role::kPlan), "b");
  t.suspend("b");
  EXPECT_EQ(pick_worker(t, {}, Role::kPlan), std::nullopt);
}

TEST(Dispatch, AWorkerWithEverySlotBusyGetsNoJob) {
  const WorkerTable t = table_of({{"a", worker(kBoth, 2)}});
  EXPECT_EQ(pick_worker(t, {{"a", 2}}, Role::kPlan), std::nullopt);
}

// --- assign_ready ---

// A queue of ready jobs in order; handed-out jobs leave it.
class FakeQueue : public JobQueue {
 public:
  std::vector<std::pair<std::string, JobKind>> jobs;
  std::set<std::string> gone;                               // kind() finds nothing
  std::set<std::string> refused;                            // assign() fails
  std::vector<size_t> limits;                               // every ready(limit) asked
  std::vector<std::set<Role>> roles_asked;                  // and its roles
  std::vector<std::pair<std::string, std::string>> handed;  // (job, worker)

  std::vector<std::string> ready(size_t limit, const std::set<Role>& roles) override {
    limits.push_back(limit);
    roles_asked.push_back(roles);
    std::vector<std::string> out;
    for (const auto& [id, k] : jobs)
      if (out.size() < limit && roles.count(role_for(k))) out.push_back(id);
    return out;
  }
  std::optional<JobKind> kind(const std::string& id) override {
    if (gone.count(id)) return std::nullopt;
    for (const auto& [jid, k] : jobs)
      if (jid == id) return k;
    return std::nullopt;
  }
  bool assign(const std::string& id, const std::string& w) override {
    if (refused.count(id)) return false;
    handed.emplace_back(id, w);
    jobs.erase(
        std::find_if(jobs.begin(), jobs.end(), [&](const auto& j) { return j.first == id; }));
    return true;
  }
};

FakeQueue queue_of(int train_jobs) {
  FakeQueue q;
  for (int i = 0; i < train_jobs; ++i)
    q.jobs.emplace_back("t" + std::to_string(i), JobKind::kTrain);
  return q;
}

TEST(AssignReady, NothingIsAskedOfTheQueueWithoutWorkersOrWhenEverySlotIsBusy) {
  WorkerTable t;
  BusyCount busy{{"a", 2}};
  FakeQueue q = queue_of(3);
  EXPECT_EQ(assign_ready(t, busy, q), 0);  // no worker
  t.announce("a", worker(kBoth, 2));
  EXPECT_EQ(assign_ready(t, busy, q), 0);  // a's slots are busy
  EXPECT_TRUE(q.limits.empty());
  EXPECT_TRUE(q.handed.empty());
}

TEST(AssignReady, TheQueueIsReadOnlyAsFarAsSlotsAreFree) {
  WorkerTable t;
  t.announce("a", worker(kBoth, 3));
  BusyCount busy{{"a", 1}};
  FakeQueue q = queue_of(10);
  EXPECT_EQ(assign_ready(t, busy, q), 2);
  EXPECT_EQ(q.limits, std::vector<size_t>{2});
  EXPECT_EQ(q.handed, (std::vector<std::pair<std::string, std::string>>{{"t0", "a"}, {"t1", "a"}}));
  EXPECT_EQ(busy["a"], 3);
}

TEST(AssignReady, JobsSpreadOverWorkersByFreeSlots) {
  WorkerTable t;
  t.announce("a", worker(kBoth, 2));
  t.announce("b", worker(kBoth, 2));
  BusyCount busy;
  FakeQueue q = queue_of(3);
  EXPECT_EQ(assign_ready(t, busy, q), 3);
  EXPECT_EQ(q.handed, (std::vector<std::pair<std::string, std::string>>{
                          {"t0", "a"}, {"t1", "b"}, {"t2", "a"}}));
}

TEST(AssignReady, JobsNoWorkerCanTakeDoNotHoldBackTheJobsBehindThem) {
  // The planner worker is busy, the trainer free: the planner jobs at the
  // head of the queue must not keep the trainer job behind them waiting.
  WorkerTable t;
  t.announce("p", worker({Role::kPlan}, 1));
  t.announce("t", worker({Role::kTrain}, 1));
  BusyCount busy{{"p", 1}};
  FakeQueue q;
  q.jobs = {{"b0", JobKind::kBound}, {"p0", JobKind::kPlan}, {"t0", JobKind::kTrain}};
  EXPECT_EQ(assign_ready(t, busy, q), 1);
  EXPECT_EQ(q.handed, (std::vector<std::pair<std::string, std::string>>{{"t0", "t"}}));
}

TEST(AssignReady, ARoleNoWorkerCanTakeIsLeftOutOfLaterPages) {
  WorkerTable t;
  t.announce("a", worker({Role::kTrain}, 2));
  BusyCount busy;
  FakeQueue q;
  q.jobs = {{"p0", JobKind::kPlan}, {"t0", JobKind::kTrain}, {"t1", JobKind::kTrain}};
  EXPECT_EQ(assign_ready(t, busy, q), 2);
  EXPECT_EQ(q.limits, (std::vector<size_t>{2, 1}));
  EXPECT_EQ(q.roles_asked, (std::vector<std::set<Role>>{kBoth, {Role::kTrain}}));
  EXPECT_EQ(q.handed, (std::vector<std::pair<std::string, std::string>>{{"t0", "a"}, {"t1", "a"}}));
}

TEST(AssignReady, PagingEndsOnceNoRoleIsLeftOpenAndNeverAsksForNoRole) {
  // A free slot on a worker of no role: each page closes a role.
  const WorkerTable t = table_of({{"n", worker({}, 1)}});
  BusyCount busy;
  FakeQueue q;
  q.jobs = {{"p0", JobKind::kPlan}, {"t0", JobKind::kTrain}};
  EXPECT_EQ(assign_ready(t, busy, q), 0);
  EXPECT_EQ(q.roles_asked, (std::vector<std::set<Role>>{kBoth, {Role::kTrain}}));
}

TEST(AssignReady, AJobThatVanishedIsSkippedAndItsSlotStaysFree) {
  const WorkerTable t = table_of({{"a", worker(kBoth, 1)}});
  BusyCount busy;
  FakeQueue q = queue_of(2);
  q.gone = {"t0"};
  EXPECT_EQ(assign_ready(t, busy, q), 0);  // the page held only t0
  EXPECT_TRUE(q.handed.empty());
  EXPECT_EQ(busy["a"], 0);
}

TEST(AssignReady, AJobTheQueueRefusesLeavesTheSlotForTheNextJob) {
  // Two slots: one page of t0, t1.
  const WorkerTable t = table_of({{"a", worker(kBoth, 1)}, {"b", worker(kBoth, 1)}});
  BusyCount busy;
  FakeQueue q = queue_of(2);
  q.refused = {"t0"};
  EXPECT_EQ(assign_ready(t, busy, q), 1);
  EXPECT_EQ(q.handed, (std::vector<std::pair<std::string, std::string>>{{"t1", "a"}}));
}

TEST(AssignReady, StopsWhenTheQueueIsExhausted) {
  const WorkerTable t = table_of({{"a", worker(kBoth, 5)}});
  BusyCount busy;
  FakeQueue q = queue_of(2);
  EXPECT_EQ(assign_ready(t, busy, q), 2);
  EXPECT_EQ(q.limits, std::vector<size_t>{5});
}

TEST(AssignReady, ASuspendedWorkerGetsNothingWhileAnotherTakesTheJobs) {
  WorkerTable t;
  t.announce("a", worker(kBoth, 3));
  t.announce("b", worker(kBoth, 1));
  t.suspend("a");
  BusyCount busy;
  FakeQueue q = queue_of(3);
  EXPECT_EQ(assign_ready(t, busy, q), 1);
  EXPECT_EQ(q.handed, (std::vector<std::pair<std::string, std::string>>{{"t0", "b"}}));
}

// --- ResultJudge ---

JobRecord job(JobKind kind, JobState state, const std::string& id = "j1") {
  JobRecord j;
  j.id = id;
  j.kind = kind;
  j.state = state;
  j.attempt = 1;
  j.worker = "w1";
  return j;
}

ResultMessage result(const std::string& payload, int attempt = 1) {
  ResultMessage r;
  r.job = "j1";
  r.campaign = "c";
  r.worker = "w1";
  r.attempt = attempt;
  r.ok = true;
  r.payload_json = payload;
  return r;
}

ResultMessage failure(const std::string& error, int attempt = 1) {
  ResultMessage r = result("", attempt);
  r.ok = false;
  r.error = error;
  return r;
}

ResultFacts facts(std::optional<JobRecord> j) {
  ResultFacts f;
  f.campaign = "c";
  f.job = std::move(j);
  return f;
}

DatasetInfo dataset(bool complete, const std::string& hash = "abc") {
  DatasetInfo d;
  d.id = "j1";
  d.content_hash = hash;
  d.complete = complete;
  return d;
}

std::string plan_payload(const std::string& hash = "abc") {
  return to_json(PlanResult{"j1", hash, 10, 2, 20, 5.0, 0.5}).dump();
}

const std::string kTrainPayload = R"({"train": {"loss": [1.0]}, "metrics": {"conditions": {}}})";
const std::string kBoundPayload = R"({"bounds": [{"seed": 1, "window": 5, "conditions": {}}]})";

TEST(ResultJudge, AWellFormedTrainerResultIsRecordedWithItsParsedPayload) {
  ResultJudge judge;
  const ResultVerdict v =
      judge.judge(result(kTrainPayload), facts(job(JobKind::kTrain, JobState::kRunning)));
  EXPECT_EQ(v.action, ResultAction::kRecord);
  EXPECT_EQ(v.payload, json::parse(kTrainPayload));
}

TEST(ResultJudge, AResultFromASenderThatMayNotSpeakForTheWorkerIsRejectedFirst) {
  ResultJudge judge;
  ResultFacts f = facts(std::nullopt);  // also an unknown job: the sender check comes first
  f.sender_problem = "sent by participant X, not by worker w1's";
  const ResultVerdict v = judge.judge(result(kTrainPayload), f);
  EXPECT_EQ(v.action, ResultAction::kReject);
  EXPECT_EQ(v.why, "sent by participant X, not by worker w1's");
}

TEST(ResultJudge, AResultForAnotherCampaignIsRejected) {
  ResultJudge judge;
  ResultMessage r = result(kTrainPayload);
  r.campaign = "other";
  const ResultVerdict v = judge.judge(r, facts(job(JobKind::kTrain, JobState::kRunning)));
  EXPECT_EQ(v.action, ResultAction::kReject);
  EXPECT_EQ(v.why, "result for campaign 'other'");
}

TEST(ResultJudge, AResultForAnUnknownJobIsRejected) {
  ResultJudge judge;
  const ResultVerdict v = judge.judge(result(kTrainPayload), facts(std::nullopt));
  EXPECT_EQ(v.action, ResultAction::kReject);
  EXPECT_EQ(v.why, "unknown job");
}

TEST(ResultJudge, ALateResultOfAnotherAttemptOfADoneJobIsCountedOncePerAttempt) {
  ResultJudge judge;
  ResultFacts f = facts(job(JobKind::kTrain, JobState::kDone));
  f.winner_attempt = 1;
  EXPECT_EQ(judge.judge(result(kTrainPayload, 2), f).action, ResultAction::kCountDuplicate);
  EXPECT_EQ(judge.judge(result(kTrainPayload, 2), f).action, ResultAction::kSettled);
  EXPECT_EQ(judge.judge(failure("boom", 3), f).action, ResultAction::kCountDuplicate);
}

TEST(ResultJudge, TheWinningAttemptResentOnlyRepublishesTheDoneJob) {
  ResultJudge judge;
  ResultFacts f = facts(job(JobKind::kTrain, JobState::kDone));
  f.winner_attempt = 1;
  EXPECT_EQ(judge.judge(result(kTrainPayload, 1), f).action, ResultAction::kSettled);
  f.winner_attempt.reset();  // done without a result row: nothing to count against
  EXPECT_EQ(judge.judge(result(kTrainPayload, 2), f).action, ResultAction::kSettled);
}

TEST(ResultJudge, AFailureReportOfAFailedJobOnlyRepublishesIt) {
  ResultJudge judge;
  EXPECT_EQ(judge.judge(failure("boom"), facts(job(JobKind::kTrain, JobState::kFailed))).action,
            ResultAction::kSettled);
}

TEST(ResultJudge, AFailureReportOfAnOpenJobFailsTheAttempt) {
  ResultJudge judge;
  for (JobState s : {JobState::kPending, JobState::kAssigned, JobState::kRunning})
    EXPECT_EQ(judge.judge(failure("boom"), facts(job(JobKind::kTrain, s))).action,
              ResultAction::kFail)
        << state_name(s);
}

TEST(ResultJudge, AValidResultStillCountsForAJobThatFailedOnItsOtherAttempts) {
  ResultJudge judge;
  EXPECT_EQ(
      judge.judge(result(kTrainPayload), facts(job(JobKind::kTrain, JobState::kFailed))).action,
      ResultAction::kRecord);
}

TEST(ResultJudge, APayloadThatIsNotJsonIsRejected) {
  ResultJudge judge;
  const ResultVerdict v = judge.judge(result(R"({"content_hash":"00","mean_steps":NaN})"),
                                      facts(job(JobKind::kTrain, JobState::kRunning)));
  EXPECT_EQ(v.action, ResultAction::kReject);
  EXPECT_EQ(v.why.rfind("payload is not JSON: ", 0), 0u) << v.why;
}

TEST(ResultJudge, ATrainerResultMustBeATrainResult) {
  ResultJudge judge;
  const auto f = facts(job(JobKind::kTrain, JobState::kRunning));
  const ResultVerdict no_train = judge.judge(result(R"({"metrics": {}})"), f);
  EXPECT_EQ(no_train.action, ResultAction::kReject);
  EXPECT_EQ(no_train.why, "payload.train: missing");
  EXPECT_EQ(judge.judge(result(R"([1, 2])"), f).why, "payload: not an object");
  EXPECT_EQ(judge.judge(result(R"({"train": {}, "metrics": {}, "x": 1})"), f).why,
            "payload.x: unknown key");
}

TEST(ResultJudge, APlannerResultWaitsUntilItsDatasetIsComplete) {
  ResultJudge judge;
  ResultFacts f = facts(job(JobKind::kPlan, JobState::kRunning));
  EXPECT_EQ(judge.judge(result(plan_payload()), f).action, ResultAction::kWait);
  f.dataset = dataset(false);
  EXPECT_EQ(judge.judge(result(plan_payload()), f).action, ResultAction::kWait);
  f.dataset = dataset(true);
  EXPECT_EQ(judge.judge(result(plan_payload()), f).action, ResultAction::kRecord);
}

TEST(ResultJudge, APlannerResultWithAnotherContentHashThanTheStoredDatasetIsRejected) {
  ResultJudge judge;
  ResultFacts f = facts(job(JobKind::kPlan, JobState::kRunning));
  f.dataset = dataset(true, "abc");
  const ResultVerdict v = judge.judge(result(plan_payload("abd")), f);
  EXPECT_EQ(v.action, ResultAction::kReject);
  EXPECT_EQ(v.why, "planner result does not match the stored dataset");
}

TEST(ResultJudge, APlannerResultMustBeAPlanResult) {
  ResultJudge judge;
  ResultFacts f = facts(job(JobKind::kPlan, JobState::kRunning));
  f.dataset = dataset(true, "abc");
  const ResultVerdict v = judge.judge(result(R"({"content_hash": "abc"})"), f);
  EXPECT_EQ(v.action, ResultAction::kReject);
  EXPECT_EQ(v.why, "payload.dataset_id: missing");
}

TEST(ResultJudge, ABoundResultMustPassTheBoundPayloadCheck) {
  ResultJudge judge;
  const auto f = facts(job(JobKind::kBound, JobState::kRunning));
  EXPECT_EQ(judge.judge(result(kBoundPayload), f).action, ResultAction::kRecord);
  const ResultVerdict v = judge.judge(result(R"({"bounds": []})"), f);
  EXPECT_EQ(v.action, ResultAction::kReject);
  EXPECT_NE(v.why.find("bounds"), std::string::npos) << v.why;
}

// --- progress, dataset makers, campaign end ---

TEST(Dispatch, ProgressMarksAnAssignedJobRunningRenewsARunningOneAndIgnoresTheRest) {
  EXPECT_EQ(progress_action(JobState::kAssigned), ProgressAction::kMarkRunning);
  EXPECT_EQ(progress_action(JobState::kRunning), ProgressAction::kRenewLease);
  for (JobState s : {JobState::kPending, JobState::kDone, JobState::kFailed})
    EXPECT_EQ(progress_action(s), ProgressAction::kIgnore) << state_name(s);
}

TEST(DatasetMakers, EveryWorkerAJobWasHandedToAndItsCurrentWorkerMaySendItsDataset) {
  DatasetMakers m;
  EXPECT_TRUE(m.of("j1", "").empty());
  m.asked("j1", JobKind::kPlan, "w1");
  m.asked("j1", JobKind::kPlan, "");  // published with no worker: nobody asked
  m.asked("j1", JobKind::kPlan, "w2");
  m.asked("j2", JobKind::kPlan, "w3");
  EXPECT_EQ(m.of("j1", ""), (std::set<std::string>{"w1", "w2"}));
  EXPECT_EQ(m.of("j1", "w4"), (std::set<std::string>{"w1", "w2", "w4"}));
  EXPECT_EQ(m.of("j3", "w4"), std::set<std::string>{"w4"});
}

TEST(DatasetMakers, KeepsNothingForJobsThatHaveNoDatasetToSend) {
  DatasetMakers m;
  for (int i = 0; i < 100; ++i) {
    m.asked("t" + std::to_string(i), JobKind::kTrain, "w1");
    m.asked("b" + std::to_string(i), JobKind::kBound, "w2");
  }
  EXPECT_EQ(m.size(), 0u);
  EXPECT_TRUE(m.of("t1", "").empty());
  m.asked("p", JobKind::kPlan, "w1");
  EXPECT_EQ(m.size(), 1u);
}

LedgerCounts counts(int pending, int assigned, int running, int done, int failed) {
  LedgerCounts c;
  c.by_state = {{JobState::kPending, pending},
                {JobState::kAssigned, assigned},
                {JobState::kRunning, running},
                {JobState::kDone, done},
                {JobState::kFailed, failed}};
  c.total = pending + assigned + running + done + failed;
  return c;
}

TEST(CampaignEnd, ACampaignIsDoneOnceEveryJobIsDone) {
  EXPECT_EQ(campaign_end(counts(0, 0, 0, 5, 0), [] { return false; }), CampaignEnd::kDone);
}

TEST(CampaignEnd, ACampaignWithNoOpenJobAndAFailedOneHasFailed) {
  EXPECT_EQ(campaign_end(counts(0, 0, 0, 4, 1), [] { return false; }), CampaignEnd::kFailed);
}

TEST(CampaignEnd, ACampaignGoesOnWhileAJobIsOpen) {
  EXPECT_EQ(campaign_end(counts(0, 1, 0, 4, 0), [] { return false; }), std::nullopt);
  EXPECT_EQ(campaign_end(counts(0, 0, 1, 4, 1), [] { return false; }), std::nullopt);
  EXPECT_EQ(campaign_end(counts(2, 0, 0, 4, 0), [] { return false; }), std::nullopt);
}

TEST(CampaignEnd, PendingJobsThatCanNeverBecomeReadyAfterAFailureEndTheCampaignAsFailed) {
  EXPECT_EQ(campaign_end(counts(3, 0, 0, 1, 1), [] { return false; }), CampaignEnd::kFailed);
  EXPECT_EQ(campaign_end(counts(3, 0, 0, 1, 1), [] { return true; }), std::nullopt);
}

TEST(CampaignEnd, TheReadyQueueIsAskedOnlyWhenNothingRunsAndSomethingFailed) {
  int asked = 0;
  const auto any_ready = [&] {
    ++asked;
    return true;
  };
  campaign_end(counts(3, 1, 0, 1, 1), any_ready);  // something assigned
  campaign_end(counts(3, 0, 0, 1, 0), any_ready);  // nothing failed
  EXPECT_EQ(asked, 0);
  campaign_end(counts(3, 0, 0, 1, 1), any_ready);
  EXPECT_EQ(asked, 1);
}

}  // namespace
}  // namespace tom::coord
