// Training-run records from a ledger: the bridge between the orchestrator's
// results and the analysis (tables, plots, report).
#pragma once

#include <vector>

#include "coordinator/analysis/bounds.h"
#include "coordinator/analysis/results.h"
#include "coordinator/ledger/ledger.h"

namespace tom::coord {

// One RunRecord per committed trainer result, in job order. A trainer payload
// is {"train": <run JSON>, "metrics": <metrics JSON>}; throws InputError
// naming the job if one is not. Thread-safe as Ledger is.
std::vector<RunRecord> run_records(const Ledger& ledger);
// The RunRecord of one committed trainer result of `ledger` (run_records'
// rule for one). Throws InputError naming the job.
RunRecord run_record(const Ledger& ledger, const ResultRecord& r);

// Every placement seed of every committed bound job, in job order (empty for a
// campaign without bound jobs). Throws InputError naming the job if a payload is
// not a valid bound result. Thread-safe as Ledger is.
std::vector<BoundRecord> bound_records(const Ledger& ledger);

}  // namespace tom::coord
