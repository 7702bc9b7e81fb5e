// Campaign files (docs/campaigns.md): a TOML description of one experiment
// sweep — its name, root seed, grid axes and the planner, map, view, training
// and analysis settings — parsed, validated and turned into a canonical JSON
// spec. The spec is what the ledger stores and compares, and what job
// expansion (coordinator/campaign/jobs.h) reads.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "sim/episode.h"
#include "sim/map.h"
#include "sim/planner.h"
#include "sim/setting_spec.h"
#include "sim/view.h"

namespace tom::coord {

// Version of the campaign format; part of the canonical spec.
constexpr int kCampaignFormat = 1;

// One parsed, validated campaign. Plain value; copyable; not tied to the file.
struct Campaign {
  std::string source;  // the file it came from (or the name given to parse_campaign)
  std::string name;
  std::string description;
  uint64_t root_seed = 1;

  // Core grid axes, each sorted ascending and free of duplicates.
  std::vector<int> maps;           // train map counts
  std::vector<double> lr;          // learning rates, all > 0
  std::vector<uint64_t> seeds;     // trainer seeds ("initial network weights")
  std::vector<std::string> archs;  // "bel" / "nobel"
  std::vector<int> test_agents;    // simulation counts of the test actors

  // Extra axes: setting name -> its values (JSON scalars, sorted). A setting
  // that is an axis is absent from its section below.
  std::map<std::string, std::vector<nlohmann::json>> axes;

  // Settings per section. planner/map/view hold every key with its default
  // filled in; training holds only the keys the file sets (the SPS trainer
  // applies its own defaults to the rest).
  nlohmann::json planner = nlohmann::json::object();
  nlohmann::json map = nlohmann::json::object();
  nlohmann::json view = nlohmann::json::object();
  nlohmann::json training = nlohmann::json::object();

  // [bound] (docs/campaigns.md "World sweeps"): ideal-observer bound jobs on every
  // test dataset. Each list is swept; `vary` says how the grid's planner/map/view axes
  // and these lists combine: every combination, or one at a time from the defaults.
  struct Bound {
    bool present = false;  // the file has a [bound] table
    std::vector<int> window = {5};
    std::vector<bool> include_final = {true};
    std::vector<std::string> distractors = {"any-free"};
    std::vector<int> min_history = {0};
    std::vector<uint64_t> placement_seeds = {1};  // one bound per seed, averaged in tables
    int map_sets = 1;                     // test map sets per world point (1: the campaign's own)
    std::vector<std::string> conditions;  // empty: every condition
    bool one_at_a_time = false;           // vary = "one-at-a-time" (else "all-combinations")
    // Readings (sps::reading_keys()) given in [bound]: key -> values (more than
    // one: an axis). Absent keys take SPEC's reading.
    std::map<std::string, std::vector<nlohmann::json>> readings;
    // bound.combinations: further world points, each a set of settings
    // (planner, map, view, or the [bound] keys above) changed together.
    std::vector<std::map<std::string, nlohmann::json>> combinations;
  };
  Bound bound;

  // True if the grid asks for training (maps, lr, seed, arch); false for a world sweep,
  // which has only planner and bound jobs.
  bool trains() const { return !maps.empty(); }

  // [adaptive] (docs/campaigns.md "Adaptive campaigns"): fewer runs for the
  // same conclusions. Absent: every grid point runs (the spec has no key).
  struct Adaptive {
    bool present = false;    // the file has an [adaptive] table
    bool halving = false;    // lr = "halving": rates halved on validation accuracy
    bool sequential = false; // seeds = "sequential": BEL - NoBEL cells tested at looks
    int rung_seeds = 3;      // seeds of every rate at the first rung (doubling per rung)
    std::vector<int> looks;  // seeds per arm at each look; the last is the grid's count
    std::string spending = "obrien-fleming";  // alpha-spending function, or "pocock"
    double futility = 0.1;   // a cell stops when its conditional power falls below this
    std::vector<std::string> tables;  // table ids whose cells are tested (empty: all)
  };
  Adaptive adaptive;

  bool paired = true;   // analysis: paired t-test by seed (else Welch's)
  double alpha = 0.05;  // analysis: significance level

  // Canonical spec: every setting with defaults filled, grid values sorted.
  // Equal campaigns give equal JSON (and equal dumps: keys are sorted).
  nlohmann::json canonical() const;
  // hex64 of the 64-bit FNV-1a hash of canonical_dump(canonical()).
  std::string hash() const;
};

// Which section a setting lives in: "planner", "map", "view" or "training".
// Returns an empty string for names that are not settings. Thread-safe.
std::string setting_section(const std::string& name);

// Why `v`, although within the table range of trainer setting `s`, cannot be
// given: the trainer computes in single precision, so every float setting of
// [training] (sps::settings_table(): l1, l2, lr, gamma, dropout, ...) must fit
// a float, |v| <= FLT_MAX (l1 = 1e308 failed every attempt with "value cannot
// be converted to type float without overflow", issue 28). nullopt if it
// fits, or if `s` is not a float setting of [training]. Campaign files and the
// CLI's settings options (workers/cli/cli_settings.h) both apply it. Pure.
std::optional<std::string> trainer_float_problem(const SettingSpec& s, double v);

// Every setting name of `section` ("planner", "map", "view", "training"), in
// documentation order. Thread-safe.
std::vector<std::string> setting_names(const std::string& section);

// The Markdown table of the settings of `section` ("planner", "map", "view",
// "training"): key, type and range, default, meaning, from the settings tables
// of sim/ and sps/. docs/campaigns.md holds these tables (a test keeps them
// equal). Pure; thread-safe.
std::string settings_markdown(const std::string& section);

// Default bound of the jobs a campaign may expand to (--max-jobs): far above
// any real campaign, far below what exhausts memory (a job descriptor is about
// 1 KB in memory and the ledger).
constexpr uint64_t kDefaultMaxJobs = 100000;

// Reads and validates a campaign file. Throws tom::InputError with one
// line "FILE:LINE: key 'SECTION.KEY': what is wrong" on an unknown key, a
// wrong type, an empty or duplicated grid axis, an out-of-range value
// (e.g. a learning rate <= 0), a campaign that asks for neither training nor
// bounds, or malformed TOML; "FILE: ..." if the file cannot be read.
// A grid of more than `max_jobs` jobs (0 = no limit) is refused with the
// message of check_job_count (coordinator/campaign/jobs.h) from the axis sizes
// alone, before any grid point is built; the checks that relate settings then
// enumerate only the axes that interact, so no more than max_jobs points.
// Thread-safe.
Campaign load_campaign(const std::string& path, uint64_t max_jobs = kDefaultMaxJobs);

// Why `path` cannot be looked up: nullopt if it exists or simply does not
// (ENOENT), else the reason in lower case, e.g. "too many levels of symbolic
// links" for a symlink loop, which std::filesystem::exists reports as absent,
// or "permission denied", "not a directory". For the messages of every file a
// campaign, a ledger or their commands name. Thread-safe.
std::optional<std::string> path_lookup_problem(const std::string& path);

// Same as load_campaign on text already in memory; `source` names it in
// messages. Thread-safe.
Campaign parse_campaign(const std::string& text, const std::string& source,
                        uint64_t max_jobs = kDefaultMaxJobs);

// Bounds of a campaign file: its size (a real one is a few KB; the bound keeps
// parsing within a second) and its name (a folder name).
constexpr size_t kMaxCampaignFileBytes = 1 << 20;
constexpr size_t kMaxNameLength = 64;
// Longest key or value a message echoes whole (issue 28: a 500 KB key was).
constexpr size_t kMaxEchoedChars = 80;
// `text` if at most `limit` bytes, else its first limit - 3 (whole UTF-8
// characters) followed by "... (N characters)", N its length in bytes: how
// campaign errors echo a key or value. Pure.
std::string echo_text(const std::string& text, size_t limit = kMaxEchoedChars);

// Nesting bounds of a campaign file, checked before the TOML parser (which
// recurses per level) sees it: parts of one dotted key or table header, and
// depth of arrays and inline tables. A real campaign needs 3 at most.
constexpr size_t kMaxKeyParts = 16;
constexpr size_t kMaxValueNesting = 16;

// Rebuilds a campaign from its canonical spec (e.g. the one a ledger holds).
// Throws InputError if `spec` is not a canonical spec of this format.
Campaign campaign_from_spec(const nlohmann::json& spec);

// The points of the world axes: the grid's planner, map and view axes and the
// [bound] lists of more than one value (window, include_final, distractors,
// min_history). Each point maps the settings it sets to their values. Every
// combination (axes by name, the first varying fastest), or with
// bound.one_at_a_time first the defaults (an empty point) and then each axis
// value alone, axes by name. Pure; thread-safe.
std::vector<std::map<std::string, nlohmann::json>> world_points(const Campaign& c);

// The default of a planner, map or view setting (from the sim structs); null
// for other names. Pure; thread-safe.
nlohmann::json setting_default(const std::string& name);

// Typed sim settings from the JSON sections of a spec or a planner job
// descriptor (keys as in docs/campaigns.md; a missing key keeps the sim
// default). planner_settings and episode_settings both read the planner
// object. Throw InputError on an ill-typed value or unknown rollout name.
sim::MapSettings map_settings(const nlohmann::json& map);
sim::ViewSettings view_settings(const nlohmann::json& view);
sim::PlannerSettings planner_settings(const nlohmann::json& planner);
sim::EpisodeSettings episode_settings(const nlohmann::json& planner);

// Compact JSON with sorted keys: the form every hash and comparison uses.
std::string canonical_dump(const nlohmann::json& j);
// sim::hex64(sim::fnv1a64(data, size)): 16 lowercase hex digits, the content
// hash of datasets and the basis of every id. Pure; thread-safe.
std::string fnv1a64_hex(const void* data, size_t size);
// fnv1a64_hex of canonical_dump(j): a stable content id.
std::string json_hash(const nlohmann::json& j);

// Differences between two specs as "path: old -> new" strings, one per
// changed, added ("(absent) -> new") or removed ("old -> (absent)") leaf, in
// path order. Arrays are compared as whole values. Thread-safe.
std::vector<std::string> diff_specs(const nlohmann::json& before, const nlohmann::json& after);

}  // namespace tom::coord
