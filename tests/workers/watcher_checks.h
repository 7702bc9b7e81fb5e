// What a watcher (`monitor --once --json`, the dashboard's /api/state) may
// show while a forger writes under another worker's id (issue 28): for
// monitor_test.cc (open domain) and least_privilege_test.cc (secure).
#pragma once

#include <gtest/gtest.h>

#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace tom::e2e {

// Everything a watcher shows of state `s`: no forged failure, result,
// progress, job state or worker (the forger's host is "evil", its messages
// say FORGED); job `mine` shows the real worker's "REAL progress"; each of
// `forged_topics` ("Result", "Progress", "Worker", "Job") is listed apart as
// unverified. `what` names the view in failure messages.
inline void expect_only_what_the_coordinator_trusts(const nlohmann::json& s,
                                                    const std::string& mine,
                                                    const std::vector<std::string>& forged_topics,
                                                    const std::string& what) {
  ASSERT_TRUE(s.is_object()) << what;
  ASSERT_FALSE(s["campaigns"].empty()) << what << ": " << s.dump();
  EXPECT_TRUE(s["failures"].empty()) << what << ": " << s["failures"].dump();
  EXPECT_EQ(s["results"], 0) << what;
  bool saw_mine = false;
  for (const auto& j : s["jobs"]) {
    EXPECT_EQ(j["message"].get<std::string>().find("FORGED"), std::string::npos)
        << what << ": " << j.dump();
    EXPECT_NE(j["state"], "done") << what << ": " << j.dump();
    if (j["job_id"] == mine) {
      saw_mine = true;
      // The real worker's own progress still shows.
      EXPECT_EQ(j["message"], "REAL progress") << what << ": " << j.dump();
    }
  }
  EXPECT_TRUE(saw_mine) << what;
  for (const auto& w : s["workers"]) EXPECT_NE(w["host"], "evil") << what << ": " << w.dump();
  std::set<std::string> topics;
  for (const auto& u : s["unverified"]) topics.insert(u["topic"].get<std::string>());
  for (const std::string& t : forged_topics)
    EXPECT_TRUE(topics.count(t)) << what << ": no unverified " << t << ": "
                                 << s["unverified"].dump();
}

// The last line of `log` that starts with '{', parsed (null if none; a
// discarded value if it is not JSON).
inline nlohmann::json last_json_line(const std::string& log) {
  nlohmann::json last;
  std::istringstream in(log);
  for (std::string line; std::getline(in, line);)
    if (!line.empty() && line[0] == '{') last = nlohmann::json::parse(line, nullptr, false);
  return last;
}

}  // namespace tom::e2e
