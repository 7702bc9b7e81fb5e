// The README's command lines and numbers, checked against the program:
// every command line names a real subcommand and only options its --help
// lists, every `tomsweep report` form its heading names parses as written, and
// the domain id range it (and docs/deploy.md, docs/dds.md) states is the one the
// domain option accepts (workers/dds/dds_config.h, one source). No DDS.
#include <gtest/gtest.h>

#include <algorithm>
#include <map>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "sim/base/error.h"
#include "tests/workers/e2e_util.h"
#include "workers/cli/cli.h"
#include "workers/dds/dds_config.h"

namespace tom {
namespace {

std::string doc(const std::string& name) {
  return e2e::slurp(std::string(TOM_SOURCE_DIR) + "/" + name);
}

// Every `...` span of the README heading that starts with "### `tomsweep report".
std::vector<std::string> report_heading_spans() {
  const std::string readme = doc("README.md");
  std::smatch m;
  if (!std::regex_search(readme, m, std::regex("\n### `tomsweep report[^\n]*"))) return {};
  const std::string heading = m.str();
  std::vector<std::string> spans;
  const std::regex span("`([^`]*)`");
  for (auto it = std::sregex_iterator(heading.begin(), heading.end(), span);
       it != std::sregex_iterator(); ++it)
    spans.push_back((*it)[1]);
  return spans;
}

TEST(ReadmeCommands, EveryReportCommandOfItsHeadingParsesAsWrittenAndReachesItsInput) {
  const std::vector<std::string> spans = report_heading_spans();
  ASSERT_GE(spans.size(), 2u) << "the README names the --db and the --csv form";
  const std::string dir = e2e::fresh_dir("readme_report");
  for (std::string cmd : spans) {
    // A whole command line, not a fragment to add to the one before.
    ASSERT_EQ(cmd.rfind("tomsweep report ", 0), 0u) << "'" << cmd << "'";
    cmd = std::regex_replace(cmd, std::regex("LEDGER"), dir + "/missing.sqlite");
    cmd = std::regex_replace(cmd, std::regex("results\\.csv"), dir + "/missing.csv");
    cmd = std::regex_replace(cmd, std::regex("\\bDIR\\b"), dir + "/out");
    cmd = e2e::kTomsweep + cmd.substr(std::string("tomsweep").size());
    std::string out;
    EXPECT_EQ(e2e::sh(cmd, &out), 2) << cmd << "\n" << out;
    // Past the options, refused for the input that does not exist.
    EXPECT_NE(out.find("missing."), std::string::npos) << cmd << "\n" << out;
    EXPECT_EQ(out.find("--help"), std::string::npos) << cmd << "\n" << out;
  }
}

// Every tomsweep command line of the README: the lines of its ```sh blocks
// and its `tomsweep ...` spans, each cut at "&&", "|" and a "# comment".
std::vector<std::string> readme_command_lines() {
  const std::string readme = doc("README.md");
  std::vector<std::string> pieces;
  const std::regex block("```sh\n([\\s\\S]*?)```");
  for (auto it = std::sregex_iterator(readme.begin(), readme.end(), block);
       it != std::sregex_iterator(); ++it) {
    std::istringstream lines((*it)[1].str());
    for (std::string line; std::getline(lines, line);) pieces.push_back(line);
  }
  const std::regex span("`(tomsweep [^`]*)`");
  for (auto it = std::sregex_iterator(readme.begin(), readme.end(), span);
       it != std::sregex_iterator(); ++it)
    pieces.push_back((*it)[1]);
  std::vector<std::string> commands;
  for (std::string p : pieces) {
    if (const size_t hash = p.find(" #"); hash != std::string::npos) p.resize(hash);
    std::string rest = p;
    for (size_t cut; (cut = rest.find_first_of("&|")) != std::string::npos;) {
      commands.push_back(rest.substr(0, cut));
      const size_t next = rest.find_first_not_of("&|", cut);
      rest = next == std::string::npos ? "" : rest.substr(next);
    }
    commands.push_back(rest);
  }
  std::vector<std::string> out;
  const std::regex tomsweep("^\\s*(?:build/workers/)?tomsweep\\s");
  for (const std::string& c : commands)
    if (std::regex_search(c, tomsweep)) out.push_back(c);
  return out;
}

// Each README command names a subcommand of tomsweep and only options that
// subcommand's --help lists (checked word by word: "-o", "--no-include-final").
TEST(ReadmeCommands, EveryCommandLineNamesARealSubcommandAndOnlyItsOptions) {
  const std::vector<std::string> commands = readme_command_lines();
  ASSERT_GE(commands.size(), 30u) << "the README's command lines were not found";
  std::map<std::string, std::string> help;  // subcommand -> its --help text
  for (const std::string& command : commands) {
    SCOPED_TRACE(command);
    std::istringstream words(command);
    std::vector<std::string> w;
    for (std::string x; words >> x;) w.push_back(x);
    ASSERT_GE(w.size(), 2u);
    const std::string sub = w[1];
    if (!help.count(sub)) {
      std::string text;
      ASSERT_EQ(e2e::sh(e2e::kTomsweep + " " + sub + " --help", &text), 0)
          << "'" << sub << "' is no tomsweep subcommand:\n"
          << text;
      help[sub] = text;
    }
    for (size_t i = 2; i < w.size(); ++i) {
      std::string opt = w[i];
      opt.erase(std::remove(opt.begin(), opt.end(), '['), opt.end());
      opt.erase(std::remove(opt.begin(), opt.end(), ']'), opt.end());
      if (opt.size() < 2 || opt[0] != '-') continue;
      opt = opt.substr(0, opt.find('='));
      const std::regex listed("(^|[^A-Za-z0-9-])" + opt + "([^A-Za-z0-9-]|$)");
      EXPECT_TRUE(std::regex_search(help[sub], listed))
          << "tomsweep " << sub << " has no option " << opt;
    }
  }
}

TEST(ReadmeCommands, TheDomainRangeTheDocsStateIsTheOneDomainAccepts) {
  // The bounds follow from the port formula.
  EXPECT_NO_THROW(dds::ports(dds::kMaxDomain, 119));
  EXPECT_THROW(dds::ports(dds::kMaxDomain + 1, 119), InputError);
  EXPECT_LT(dds::ports(dds::kMaxRecommendedDomain, 20).unicast_last, 32768u);
  EXPECT_GE(dds::ports(dds::kMaxRecommendedDomain + 1, 20).unicast_last, 32768u);
  EXPECT_NO_THROW(workers::check_domain(dds::kMaxDomain));
  EXPECT_THROW(workers::check_domain(dds::kMaxDomain + 1), InputError);
  const std::string max = std::to_string(dds::kMaxDomain);
  const std::string use = std::to_string(dds::kMaxRecommendedDomain);
  struct Claim {
    const char* file;
    std::string pattern;  // one group: the number
    std::string expected;
  };
  const std::vector<Claim> claims = {
      {"README.md", "a domain id: tomsweep takes 0 to ([0-9]+)", max},
      {"README.md", "tomsweep takes 0 to [0-9]+, use 0 to ([0-9]+)", use},
      {"docs/deploy.md", "Domain ids tomsweep accepts: 0–([0-9]+)", max},
      {"docs/deploy.md", "\\*\\*Use 0–([0-9]+)\\*\\*", use},
      {"docs/deploy.md", "\\*\\*0 to ([0-9]+)\\*\\*", use},
      {"docs/dds.md", "use domain ids 0–([0-9]+)", max},
  };
  for (const Claim& c : claims) {
    const std::string text = doc(c.file);
    std::smatch m;
    ASSERT_TRUE(std::regex_search(text, m, std::regex(c.pattern))) << c.file << ": " << c.pattern;
    EXPECT_EQ(m[1].str(), c.expected) << c.file << ": " << m.str();
  }
  // No other "0 to N" / "0–N" domain range anywhere in the README.
  const std::string readme = doc("README.md");
  const std::regex any("domain ids?[^.;)]*?0 (?:to|–) ([0-9]+)");
  for (auto it = std::sregex_iterator(readme.begin(), readme.end(), any);
       it != std::sregex_iterator(); ++it)
    EXPECT_TRUE((*it)[1] == max || (*it)[1] == use) << it->str();
}

}  // namespace
}  // namespace tom
