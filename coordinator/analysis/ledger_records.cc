#include "coordinator/analysis/ledger_records.h"

#include "sim/base/error.h"

namespace tom::coord {

RunRecord run_record(const Ledger& ledger, const ResultRecord& r) {
  const TrainResult res = train_result(r.payload, ledger.path() + ": job " + r.job + ": payload");
  return record_from_json(r.job, r.descriptor, res.run, res.metrics);
}

std::vector<RunRecord> run_records(const Ledger& ledger) {
  std::vector<RunRecord> out;
  for (const auto& r : ledger.results(JobKind::kTrain)) out.push_back(run_record(ledger, r));
  return out;
}

std::vector<BoundRecord> bound_records(const Ledger& ledger) {
  std::vector<BoundRecord> out;
  for (const auto& r : ledger.results(JobKind::kBound)) {
    try {
      auto recs = bound_records_from(r.job, r.descriptor, r.payload);
      out.insert(out.end(), recs.begin(), recs.end());
    } catch (const InputError& e) {
      throw InputError(ledger.path() + ": " + e.what());
    }
  }
  return out;
}

}  // namespace tom::coord
