// A full disk anywhere ends the process with one line naming the path, in
// main's documented form ("tomsweep: I/O failure: cannot write 'PATH': ...",
// exit 1), never an abort: a trainer whose checkpoint does not fit, a worker
// of `tomsweep run` (its reason reaches run's own output) and a coordinator
// whose ledger cannot commit. Each full disk is a small tmpfs inside a mount
// namespace of its own (`unshare -m`), so nothing outside the test sees it.
// DDS domains kDiskFull.
#include <gtest/gtest.h>

#include <string>

#include "tests/workers/domains.h"
#include "tests/workers/e2e_util.h"

namespace tom {
namespace {

constexpr tom::test_domains::Range kDomains = tom::test_domains::kDiskFull;

// A trainer checkpoint of the default 11x11 maps is ~13 MB, a dataset of the
// tiny campaign ~40 KB: 6 MiB holds the data, never a checkpoint.
constexpr const char* kSmallDisk = "size=6m";

bool have_mount_namespaces() {
  std::string out;
  return e2e::sh("unshare -m true", &out) == 0;
}

// `cmd` run by sh with a tmpfs of kSmallDisk mounted on `dir`, in a mount
// namespace of its own (killed after 240 s: no test hangs); its exit status,
// its output in *out.
int on_small_disk(const std::string& dir, const std::string& cmd, std::string* out) {
  return e2e::sh("timeout -s KILL 240 unshare -m sh -c \"mount -t tmpfs -o " +
                     std::string(kSmallDisk) + " tmpfs '" + dir + "' && " + cmd + "\"",
                 out);
}

std::string plan_tiny(const std::string& dir) {
  const std::string data = dir + "/train.tsds";
  std::string out;
  EXPECT_EQ(e2e::sh(e2e::kTomsweep + " plan --maps 3 --seed 1 --trajectories 4 --threads 1 -o '" +
                        data + "'",
                    &out),
            0)
      << out;
  return data;
}

TEST(DiskFull, ATrainerWhoseCheckpointDoesNotFitExitsOneNamingItInsteadOfAborting) {
  if (!have_mount_namespaces()) GTEST_SKIP() << "no mount namespaces";
  const std::string dir = e2e::fresh_dir("diskfull_train");
  const std::string data = plan_tiny(dir);
  const std::string small = dir + "/small";
  std::filesystem::create_directories(small);
  std::string out;
  const int rc = on_small_disk(small,
                               "exec " + e2e::kTomsweep + " train --data '" + data +
                                   "' --max-epochs 1 --min-epochs 1 --validation-maps 1 "
                                   "--threads 1 --checkpoint '" +
                                   small + "/ck' -o '" + small + "/run.json'",
                               &out);
  EXPECT_EQ(rc, 1) << out;  // was 134: c10::Error thrown from a destructor
  EXPECT_EQ(out.find("terminate called"), std::string::npos) << out;
  EXPECT_NE(out.find("tomsweep: I/O failure: cannot write '" + small +
                     "/ck/checkpoint.pt': No "
                     "space left on device"),
            std::string::npos)
      << out;
}

TEST(DiskFull, AWorkerOfRunOnAFullCacheStopsAndRunSaysWhy) {
  if (!have_mount_namespaces()) GTEST_SKIP() << "no mount namespaces";
  const std::string dir = e2e::fresh_dir("diskfull_run");
  const std::string out_dir = dir + "/out";
  std::filesystem::create_directories(out_dir);
  std::string out;
  // The ledger outside the small disk: only the worker's cache is full.
  const int rc =
      on_small_disk(out_dir,
                    "exec " + e2e::kTomsweep + " run '" + e2e::kTiny + "' --workers 1 --out '" +
                        out_dir + "' --db '" + dir + "/ledger.sqlite' --domain " + kDomains.arg(0),
                    &out);
  EXPECT_EQ(rc, 1) << out;
  // Was "worker process P exited (status 6)" and nothing else.
  EXPECT_NE(
      out.find("exited (exit code 1): tomsweep: I/O failure: " + out_dir + "/cache: no space left"),
      std::string::npos)
      << out;
  EXPECT_NE(out.find("(log " + out_dir + "/worker-0.log)"), std::string::npos) << out;
}

TEST(DiskFull, ACoordinatorWhoseLedgerCannotCommitNamesTheLedger) {
  if (!have_mount_namespaces()) GTEST_SKIP() << "no mount namespaces";
  const std::string dir = e2e::fresh_dir("diskfull_ledger");
  const std::string small = dir + "/small";
  std::filesystem::create_directories(small);
  const std::string db = small + "/ledger.sqlite";
  // The coordinator opens its ledger, then the disk is filled; the worker's
  // announcement and the jobs it takes are the commits that must fail.
  std::string coord_cmd;
  for (const std::string& a : e2e::coordinator_args(db, kDomains.arg(1)))
    coord_cmd += " '" + a + "'";
  const std::string script = e2e::kTomsweep + coord_cmd + " & c=\\$!; i=0; while [ ! -s '" + db +
                             "-wal' ] && [ \\$i -lt 300 ]; do sleep 0.1; i=\\$((i+1)); done; "
                             "dd if=/dev/zero of='" +
                             small + "/fill' bs=64k 2>/dev/null; wait \\$c";
  e2e::Process worker(e2e::worker_args(kDomains.arg(1), dir + "/cache"), dir + "/worker.log");
  std::string out;
  const int rc = on_small_disk(small, script, &out);
  EXPECT_EQ(rc, 1) << out;
  // SQLite names the file by its full, normalised path.
  const std::string named = std::filesystem::path(db).lexically_normal().string();
  EXPECT_NE(out.find("tomsweep: I/O failure: cannot write ledger '" + named +
                     "': database or disk is full"),
            std::string::npos)
      << out;
}

}  // namespace
}  // namespace tom
