// docs/deploy.md's step-by-step guide, run as written on four hosts made of
// Linux namespaces, so the guide cannot drift from what works.
//
// The commands come from the guide itself: every fenced block whose info
// string is `sh guide-test hosts=H1,H2|all [background] [await]` runs, in the
// guide's order, on each named host ("background": started and left running;
// "await": first wait until every background command of those hosts has
// exited, each with code 0). Blocks without `guide-test` are the ones a test
// cannot run here: installing packages and building (done by CI already),
// `systemctl`, and `sysctl` (the hosts share this machine's kernel).
//
// A host is a network namespace (veth to a bridge, the guide's address on
// eth0) plus its own mount and UTS namespaces (its host name; /etc and
// /usr/local are copy-on-write overlays, so `sudo tee /etc/hosts`, the
// nftables rules and `sudo install` stay inside it) and its own HOME, where
// ~/tomsweep is this checkout (symlinks; the build folder is this build's).
// Stand-ins: `scp` and `ssh` between the hosts (copy into / run in the other
// host), `sudo` if it is not installed (the test is root), and the campaign
// file the guide names is the tiny test campaign so that the run takes
// seconds, not minutes. Needs root, iproute2, nsenter/unshare, nftables and
// openssl; skips and says which is missing otherwise. The DDS domain is the
// guide's (61, kDeployGuide), inside the namespaces only.
#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "coordinator/ledger/ledger.h"
#include "tests/workers/domains.h"
#include "tests/workers/e2e_util.h"

namespace tom {
namespace {

// This file's DDS domain ids (tests/workers/domains.h).
constexpr tom::test_domains::Range kDomains = tom::test_domains::kDeployGuide;

namespace fs = std::filesystem;
using e2e::eventually;

const std::string kGuide = std::string(TOM_SOURCE_DIR) + "/docs/deploy.md";

// The guide's hosts, in the order of its table.
const std::vector<std::pair<std::string, std::string>> kHosts = {
    {"hostA", "10.0.0.1"}, {"hostB", "10.0.0.2"}, {"hostC", "10.0.0.3"}, {"hostD", "10.0.0.4"}};

struct Block {
  int line = 0;  // of the opening fence, 1-based
  std::vector<std::string> hosts;
  bool background = false, await = false;
  std::string text;
  std::string error;  // a malformed info string
};

// Every `guide-test` block of the Markdown text `md`, in order.
std::vector<Block> guide_blocks(const std::string& md) {
  std::vector<Block> out;
  std::istringstream in(md);
  std::string line;
  int n = 0;
  Block* open = nullptr;
  bool in_other = false;
  while (std::getline(in, line)) {
    ++n;
    const size_t indent = line.find_first_not_of(' ');
    const bool fence = indent != std::string::npos && line.compare(indent, 3, "```") == 0;
    if (open) {
      if (fence) {
        open = nullptr;
        continue;
      }
      open->text += line + "\n";
      continue;
    }
    if (in_other) {
      if (fence) in_other = false;
      continue;
    }
    if (!fence) continue;
    std::istringstream info(line.substr(indent + 3));
    std::string lang, word;
    info >> lang >> word;
    if (word != "guide-test") {
      in_other = true;
      continue;
    }
    out.emplace_back();
    Block& b = out.back();
    b.line = n;
    if (lang != "sh") b.error = "language '" + lang + "', not sh";
    while (info >> word) {
      if (word.rfind("hosts=", 0) == 0) {
        std::stringstream list(word.substr(6));
        std::string h;
        while (std::getline(list, h, ',')) {
          if (h == "all") {
            for (const auto& [name, ip] : kHosts) b.hosts.push_back(name);
          } else {
            bool known = false;
            for (const auto& [name, ip] : kHosts) known = known || name == h;
            if (!known) b.error = "unknown host '" + h + "'";
            b.hosts.push_back(h);
          }
        }
      } else if (word == "background") {
        b.background = true;
      } else if (word == "await") {
        b.await = true;
      } else {
        b.error = "unknown word '" + word + "'";
      }
    }
    if (b.hosts.empty() && b.error.empty()) b.error = "no hosts=";
    open = &b;
  }
  if (open) out.back().error = "block not closed";
  return out;
}

TEST(DeployGuide, MarksItsStepsForTheGuideTestWithKnownHostsAndWords) {
  const std::string md = e2e::slurp(kGuide);
  ASSERT_FALSE(md.empty()) << kGuide;
  const auto blocks = guide_blocks(md);
  std::set<std::string> hosts_used;
  int background = 0, awaits = 0;
  for (const auto& b : blocks) {
    EXPECT_EQ(b.error, "") << "deploy.md:" << b.line;
    EXPECT_NE(b.text.find_first_not_of(" \n"), std::string::npos) << "deploy.md:" << b.line;
    for (const auto& h : b.hosts) hosts_used.insert(h);
    background += b.background;
    awaits += b.await;
  }
  EXPECT_EQ(hosts_used.size(), kHosts.size()) << "every host of the guide has a tested step";
  EXPECT_GE(background, 3) << "coordinator and two workers";
  EXPECT_GE(awaits, 1) << "a step that waits for the campaign to end";
  for (const auto& [name, ip] : kHosts)
    EXPECT_NE(md.find("| `" + name + "` | " + ip + " |"), std::string::npos)
        << "the guide's host table lists " << name << " " << ip;
}

TEST(DeployGuide, ReadsInfoStringsAndIgnoresOtherBlocks) {
  const auto b = guide_blocks(
      "text\n```sh\necho untested\n```\n"
      "```sh guide-test hosts=hostA,hostC background\nrun a\n  more\n```\n"
      "  ```sh guide-test hosts=all await\n  indented\n  ```\n"
      "```sh guide-test hosts=hostZ\nx\n```\n```sh guide-test\ny\n```\n");
  ASSERT_EQ(b.size(), 4u);
  EXPECT_EQ(b[0].line, 5);
  EXPECT_EQ(b[0].hosts, (std::vector<std::string>{"hostA", "hostC"}));
  EXPECT_TRUE(b[0].background);
  EXPECT_FALSE(b[0].await);
  EXPECT_EQ(b[0].text, "run a\n  more\n");
  EXPECT_EQ(b[1].hosts.size(), 4u);
  EXPECT_TRUE(b[1].await);
  EXPECT_EQ(b[1].text, "  indented\n");
  EXPECT_EQ(b[2].error, "unknown host 'hostZ'");
  EXPECT_EQ(b[3].error, "no hosts=");
}

// ---------------------------------------------------------------------------

std::string why_unavailable() {
  if (geteuid() != 0) return "network namespaces need root (CI runs as root)";
  for (const char* tool : {"ip", "nsenter", "unshare", "nft", "openssl", "getent"})
    if (e2e::sh(std::string("command -v ") + tool) != 0)
      return std::string("`") + tool + "` is not installed (deploy/setup.sh installs it)";
  std::string out;
  const std::string probe = "tsw" + std::to_string(getpid()) + "_gprobe";
  if (e2e::sh("ip netns add " + probe, &out) != 0)
    return "`ip netns add` failed (no CAP_SYS_ADMIN or no netns support): " + out;
  const int nft = e2e::sh("ip netns exec " + probe + " nft add table inet probe", &out);
  e2e::sh("ip netns del " + probe);
  if (nft != 0) return "nftables does not work in a network namespace here: " + out;
  return {};
}

void run_or_throw(const std::string& cmd) {
  std::string out;
  if (e2e::sh(cmd, &out) != 0) throw std::runtime_error("`" + cmd + "` failed: " + out);
}

// The four hosts: namespaces, a bridge, one holder process per host that
// keeps its mount and UTS namespaces alive (commands join them with nsenter).
class GuideHosts {
 public:
  explicit GuideHosts(const std::string& root)
      : root_(root), prefix_("tsw" + std::to_string(getpid()) + "_g") {
    try {
      add_ns(sw());
      run_or_throw("ip -n " + sw() + " link add br0 type bridge");
      run_or_throw("ip -n " + sw() + " link set br0 up");
      for (size_t i = 0; i < kHosts.size(); ++i) {
        const std::string ns = prefix_ + std::to_string(i), port = "p" + std::to_string(i);
        add_ns(ns);
        run_or_throw("ip -n " + sw() + " link add " + port + " type veth peer name eth0 netns " +
                     ns);
        run_or_throw("ip -n " + sw() + " link set " + port + " master br0 up");
        run_or_throw("ip -n " + ns + " addr add " + kHosts[i].second + "/24 dev eth0");
        run_or_throw("ip -n " + ns + " link set eth0 up");
        run_or_throw("ip -n " + ns + " link set lo up");
        start_holder(kHosts[i].first, ns);
      }
    } catch (...) {
      cleanup();
      throw;
    }
  }
  ~GuideHosts() { cleanup(); }
  GuideHosts(const GuideHosts&) = delete;
  GuideHosts& operator=(const GuideHosts&) = delete;

  std::string home(const std::string& host) const { return root_ + "/" + host + "/home"; }
  pid_t holder(const std::string& host) const { return holders_.at(host); }

 private:
  std::string sw() const { return prefix_ + "sw"; }
  void add_ns(const std::string& name) {
    run_or_throw("ip netns add " + name);
    made_.push_back(name);
  }
  void start_holder(const std::string& host, const std::string& ns) {
    const std::string dir = root_ + "/" + host, ov = dir + "/ov";
    fs::create_directories(ov);
    fs::create_directories(dir + "/home");
    const std::string script =
        "set -e; hostname " + host + "; mount -t tmpfs tsw " + ov + "; mkdir -p " + ov + "/etc " +
        ov + "/etc.w " + ov + "/usr " + ov + "/usr.w; " +
        "mount -t overlay tsw -o lowerdir=/etc,upperdir=" + ov + "/etc,workdir=" + ov +
        "/etc.w /etc; " + "mount -t overlay tsw -o lowerdir=/usr/local,upperdir=" + ov +
        "/usr,workdir=" + ov + "/usr.w /usr/local; touch " + dir + "/ready; exec sleep 100000";
    const pid_t pid = fork();
    if (pid == 0) {
      prctl(PR_SET_PDEATHSIG, SIGKILL);
      const std::string log = dir + "/holder.log";
      std::FILE* f = std::freopen(log.c_str(), "a", stdout);
      if (f) dup2(fileno(stdout), STDERR_FILENO);
      execlp("ip", "ip", "netns", "exec", ns.c_str(), "unshare", "--mount", "--uts",
             "--propagation", "private", "sh", "-c", script.c_str(), nullptr);
      _exit(127);
    }
    holders_[host] = pid;
    if (!eventually(20, [&] { return fs::exists(dir + "/ready"); }))
      throw std::runtime_error("host " + host +
                               " did not come up: " + e2e::slurp(dir + "/holder.log"));
  }
  void cleanup() {
    for (auto& [h, pid] : holders_) {
      ::kill(pid, SIGKILL);
      waitpid(pid, nullptr, 0);
    }
    holders_.clear();
    for (auto it = made_.rbegin(); it != made_.rend(); ++it) e2e::sh("ip netns del " + *it);
    made_.clear();
  }

  std::string root_, prefix_;
  std::vector<std::string> made_;
  std::map<std::string, pid_t> holders_;
};

// Writes `text` to `path` and makes it executable.
void write_script(const std::string& path, const std::string& text) {
  std::ofstream(path) << text;
  fs::permissions(path, fs::perms::owner_all | fs::perms::group_read | fs::perms::others_read);
}

// A command of a block running on a host: its own process group, output in `log`.
struct Running {
  std::string host, log;
  int line = 0;
  pid_t pid = -1;
  bool reaped = false;
  int code = -1;  // exit code once reaped; -2 killed by a signal
  bool poll() {
    int st = 0;
    if (!reaped && waitpid(pid, &st, WNOHANG) == pid) {
      reaped = true;
      code = WIFEXITED(st) ? WEXITSTATUS(st) : -2;
    }
    return reaped;
  }
};

TEST(SlowDeployGuide, ItsCommandsRunAsWrittenOnFourHosts) {
  const std::string why = why_unavailable();
  if (!why.empty()) GTEST_SKIP() << "no namespace hosts for the deploy guide: " << why;
  const auto blocks = guide_blocks(e2e::slurp(kGuide));
  ASSERT_FALSE(blocks.empty());
  for (const auto& b : blocks) ASSERT_EQ(b.error, "") << "deploy.md:" << b.line;

  const std::string root = e2e::fresh_dir("guide");
  GuideHosts hosts(root);
  // Shared stand-ins; `scp`/`ssh` know the hosts from hosts/NAME files.
  const std::string bin = root + "/bin";
  fs::create_directories(bin);
  fs::create_directories(root + "/hosts");
  const std::string path = bin + ":/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin";
  for (const auto& [name, ip] : kHosts)
    std::ofstream(root + "/hosts/" + name) << hosts.holder(name) << " " << hosts.home(name) << "\n";
  write_script(bin + "/scp",
               "#!/bin/sh\n# scp stand-in: scp [-r] SRC HOST:DEST, DEST relative to HOST's home\n"
               "set -e\nwhile [ \"${1#-}\" != \"$1\" ]; do shift; done\n"
               "src=$1; dst=$2; host=${dst%%:*}; rel=${dst#*:}\n"
               "read pid home < " +
                   root +
                   "/hosts/$host\n"
                   "cp -r \"$src\" \"$home/$rel\"\n");
  write_script(bin + "/ssh",
               "#!/bin/sh\n# ssh stand-in: ssh HOST COMMAND..., run in HOST's home\n"
               "set -e\nhost=$1; shift\nread pid home < " +
                   root +
                   "/hosts/$host\n"
                   "exec nsenter -t \"$pid\" -n -m -u -- env HOME=\"$home\" PATH=\"" +
                   path + "\" sh -c \"cd ~ && $*\"\n");
  if (e2e::sh("command -v sudo") != 0)
    write_script(bin + "/sudo", "#!/bin/sh\n# sudo stand-in: the test runs as root\nexec \"$@\"\n");
  // ~/tomsweep on every host: this checkout and this build, and the tiny
  // campaign as the file the guide names.
  const std::string campaigns = root + "/campaigns";
  fs::create_directories(campaigns);
  fs::copy_file(e2e::kTiny, campaigns + "/quick.toml");
  for (const auto& [name, ip] : kHosts) {
    const std::string co = hosts.home(name) + "/tomsweep";
    fs::create_directories(co);
    for (const auto& e : fs::directory_iterator(TOM_SOURCE_DIR)) {
      const std::string leaf = e.path().filename().string();
      if (leaf == "build" || leaf == "campaigns" || leaf == ".git") continue;
      fs::create_symlink(e.path(), co + "/" + leaf);
    }
    fs::create_symlink(TOM_BINARY_DIR, co + "/build");
    fs::create_symlink(campaigns, co + "/campaigns");
  }

  std::vector<Running> background;
  std::map<int, std::string> outputs;  // block line -> output of its last host
  auto command = [&](const std::string& host, const std::string& script) {
    // The hosts' own settings only: no CYCLONEDDS_URI from the test's environment.
    return std::vector<std::string>{"nsenter",
                                    "-t",
                                    std::to_string(hosts.holder(host)),
                                    "-n",
                                    "-m",
                                    "-u",
                                    "--",
                                    "env",
                                    "-u",
                                    "CYCLONEDDS_URI",
                                    "HOME=" + hosts.home(host),
                                    "PATH=" + path,
                                    "sh",
                                    "-eu",
                                    script};
  };
  auto start = [&](const std::string& host, const Block& b, const std::string& log) {
    const std::string script = root + "/" + host + "/block-" + std::to_string(b.line) + ".sh";
    std::ofstream(script) << "cd ~\n" << b.text;
    const auto args = command(host, script);
    const pid_t pid = fork();
    if (pid == 0) {
      setpgid(0, 0);
      prctl(PR_SET_PDEATHSIG, SIGKILL);
      std::FILE* f = std::freopen(log.c_str(), "a", stdout);
      if (f) dup2(fileno(stdout), STDERR_FILENO);
      std::vector<char*> argv;
      for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
      argv.push_back(nullptr);
      execvp(argv[0], argv.data());
      _exit(127);
    }
    Running r;
    r.host = host;
    r.log = log;
    r.line = b.line;
    r.pid = pid;
    return r;
  };
  struct Reaper {
    std::vector<Running>& list;
    ~Reaper() {
      for (auto& r : list)
        if (!r.poll()) {
          ::kill(-r.pid, SIGKILL);
          waitpid(r.pid, nullptr, 0);
        }
    }
  } reaper{background};
  auto everything = [&] {
    std::string s;
    for (const auto& r : background)
      s += "--- deploy.md:" + std::to_string(r.line) + " on " + r.host + ":\n" + e2e::slurp(r.log);
    return s;
  };

  for (const Block& b : blocks) {
    if (b.await) {
      for (auto& r : background) {
        bool ours = false;
        for (const auto& h : b.hosts) ours = ours || h == r.host;
        if (!ours) continue;
        ASSERT_TRUE(eventually(420, [&] { return r.poll(); }))
            << "deploy.md:" << r.line << " on " << r.host << " still running\n"
            << everything();
        ASSERT_EQ(r.code, 0) << "deploy.md:" << r.line << " on " << r.host << "\n"
                             << e2e::slurp(r.log);
      }
    }
    for (const auto& host : b.hosts) {
      const std::string log = root + "/" + host + "/block-" + std::to_string(b.line) + ".log";
      Running r = start(host, b, log);
      if (b.background) {
        background.push_back(r);
        continue;
      }
      ASSERT_TRUE(eventually(120, [&] { return r.poll(); }))
          << "deploy.md:" << b.line << " on " << host << " did not finish\n"
          << e2e::slurp(log);
      if (!r.reaped) ::kill(-r.pid, SIGKILL);
      outputs[b.line] = e2e::slurp(log);
      ASSERT_EQ(r.code, 0) << "deploy.md:" << b.line << " on " << host << ":\n"
                           << b.text << "--- output:\n"
                           << outputs[b.line] << everything();
    }
  }

  // What the guide promises: the campaign completed with one result per job,
  // the watcher saw it and its workers, the status over ssh read the ledger.
  auto ledger = coord::Ledger::open_existing(hosts.home("hostA") + "/quick.sqlite");
  std::map<std::string, int> results;
  for (const auto& r : ledger->results()) ++results[r.job];
  for (const auto& j : ledger->jobs()) {
    EXPECT_EQ(j.state, coord::JobState::kDone) << j.id;
    EXPECT_EQ(results[j.id], 1) << j.id;
  }
  std::string monitor, status;
  for (const auto& [line, out] : outputs) {
    if (out.find("tomsweep monitor, DDS domain " + kDomains.arg(0)) != std::string::npos)
      monitor = out;
    if (out.find("ledger quick.sqlite") != std::string::npos) status = out;
  }
  EXPECT_NE(monitor.find("campaign tiny"), std::string::npos) << monitor;
  EXPECT_NE(monitor.find("alive"), std::string::npos) << monitor;
  EXPECT_NE(status.find("campaign tiny"), std::string::npos) << "ssh hostA tomsweep status";
  EXPECT_TRUE(fs::exists(hosts.home("hostA") + "/quick-report/index.html"));
  EXPECT_FALSE(fs::exists(hosts.home("hostB") + "/tomsweep-ca")) << "the CA stays on hostA";
  EXPECT_TRUE(fs::exists(hosts.home("hostA") + "/tomsweep-ca/ca.key"));
  for (const auto& [h, address] : kHosts)
    for (const auto& e : fs::recursive_directory_iterator(hosts.home(h) + "/tomsweep-pki"))
      EXPECT_NE(e.path().filename().string(), "ca.key") << e.path();
  EXPECT_TRUE(fs::exists(hosts.home("hostA") + "/tomsweep-pki/peers/hostB.pem"));
  EXPECT_FALSE(fs::exists(hosts.home("hostB") + "/tomsweep-pki/peers"));

  // The workers are still running; SIGTERM ends each within a second (the
  // shell of the block passes on tomsweep's exit code).
  for (auto& r : background) {
    if (r.poll()) continue;
    std::string kids = e2e::slurp("/proc/" + std::to_string(r.pid) + "/task/" +
                                  std::to_string(r.pid) + "/children");
    std::istringstream k(kids);
    pid_t child = 0;
    bool any = false;
    while (k >> child) any = ::kill(child, SIGTERM) == 0 || any;
    if (!any) ::kill(r.pid, SIGTERM);  // the shell exec'd tomsweep itself
    const auto t0 = std::chrono::steady_clock::now();
    ASSERT_TRUE(eventually(10, [&] { return r.poll(); })) << e2e::slurp(r.log);
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    EXPECT_EQ(r.code, 0) << e2e::slurp(r.log);
    EXPECT_LT(s, 3.0) << "deploy.md:" << r.line << " on " << r.host;
  }
}

}  // namespace
}  // namespace tom
