// This process posing as a tomsweep worker on a campaign's domain: the
// participant, the Worker writer and the Job reader that a real worker has
// (workers/nodes/worker_node.cc), its announcement, and the wait for the
// coordinator to hand it a job. The tests speak for it (forged results,
// another build's version); the coordinator bench adds the rest of a worker's
// protocol on top. Not thread-safe: one thread uses one FakeWorker.
#pragma once

#include <string>

#include "tests/eventually.h"
#include "workers/dds/dds.h"
#include "workers/protocol/protocol.h"

namespace tom::test {

class FakeWorker {
 public:
  // Joins `domain` with `config` (loopback by default) as worker `id`: host
  // `id`, pid 1, one plan slot. Change `me` before announcing otherwise.
  FakeWorker(uint32_t domain, const std::string& id,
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

  // Disposes `me`'s instance: the worker is gone (as a worker leaving does).
  void withdraw() {
    protocol::Worker gone;
    gone.worker_id = me.worker_id;
    worker_.dispose(gone);
  }

  // Announces `me` again and again until a Job sample assigns it a job, for
  // at most `seconds`; returns that job (an empty job_id if none came).
  protocol::Job wait_for_a_job(double seconds) {
    protocol::Job mine;
    e2e::eventually(seconds, [&] {
      worker_.write(me);
      for (auto& j : jobs_.take_data())
        if (j.worker_id == me.worker_id && j.state == protocol::JobState::kAssigned) mine = j;
      return !mine.job_id.empty();
    });
    return mine;
  }

  // The Job reader, for a caller that takes the samples itself (with their
  // SampleInfo) or waits on it in a WaitSet. Owned by this FakeWorker.
  dds::Reader<protocol::Job>& jobs() { return jobs_; }

  dds::Participant participant;  // for the caller's own topics on the same participant
  protocol::Worker me;           // what it announces

 private:
  dds::Topic<protocol::Worker> topic_worker_;
  dds::Topic<protocol::Job> topic_job_;
  dds::Writer<protocol::Worker> worker_;
  dds::Reader<protocol::Job> jobs_;
};

}  // namespace tom::test
