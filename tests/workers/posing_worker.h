// This test process posing as a planner worker on a campaign's domain: the
// participant, the Worker writer and the Job reader that a real worker has,
// and the wait for the coordinator to hand it a job. For tests that then
// speak for that worker (forged results, another build's version).
#pragma once

#include <string>

#include "tests/eventually.h"
#include "workers/dds/dds.h"
#include "workers/protocol/protocol.h"

namespace tom::e2e {

class PosingWorker {
 public:
  // Joins `domain` as worker `id` (host `id`, pid 1, one plan slot) with DDS
  // configuration `config` (loopback by default; a secure one for a
  // certified host).
  PosingWorker(uint32_t domain, const std::string& id,
               const std::string& config = dds::local_config())
      : participant(domain, config),
        topic_worker_(participant),
        topic_job_(participant),
        worker_(participant, topic_worker_, protocol::qos::worker()),
        jobs_(participant, topic_job_, protocol::qos::job()) {
    me.worker_id = id;
    me.host = id;
    me.pid = 1;
    me.roles = {protocol::JobKind::kPlan};
    me.total_slots = me.free_slots = 1;
  }

  // Announces `me` once.
  void announce() { worker_.write(me); }

  // Announces `me` again and again until a Job sample assigns it a job, for
  // at most `seconds`; returns that job (an empty job_id if none came).
  protocol::Job wait_for_a_job(double seconds) {
    protocol::Job mine;
    eventually(seconds, [&] {
      worker_.write(me);
      for (auto& j : jobs_.take_data())
        if (j.worker_id == me.worker_id && j.state == protocol::JobState::kAssigned) mine = j;
      return !mine.job_id.empty();
    });
    return mine;
  }

  dds::Participant participant;  // for the test's own topics on the same participant
  protocol::Worker me;           // what it announces; change before wait_for_a_job

 private:
  dds::Topic<protocol::Worker> topic_worker_;
  dds::Topic<protocol::Job> topic_job_;
  dds::Writer<protocol::Worker> worker_;
  dds::Reader<protocol::Job> jobs_;
};

}  // namespace tom::e2e
