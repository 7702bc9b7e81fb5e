#include "coordinator/ledger_records.h"

#include "sim/error.h"

namespace tom::coord {

std::vector<RunRecord> run_records(const Ledger& ledger) {
  std::vector<RunRecord> out;
  for (const auto& r : ledger.results(JobKind::kTrain)) {
    if (!r.payload.is_object() || !r.payload.contains("train") || !r.payload.contains("metrics"))
      throw sim::InputError(ledger.path() + ": result of job " + r.job +
                            " lacks 'train' or 'metrics'");
    out.push_back(
        record_from_json(r.job, r.descriptor, r.payload.at("train"), r.payload.at("metrics")));
  }
  return out;
}

std::vector<BoundRecord> bound_records(const Ledger& ledger) {
  std::vector<BoundRecord> out;
  for (const auto& r : ledger.results(JobKind::kBound)) {
    try {
      auto recs = bound_records_from(r.job, r.descriptor, r.payload);
      out.insert(out.end(), recs.begin(), recs.end());
    } catch (const sim::InputError& e) {
      throw sim::InputError(ledger.path() + ": " + e.what());
    }
  }
  return out;
}

}  // namespace tom::coord
