// Trajectory datasets (SPEC §3) and their file format (docs/formats.md).
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "sim/episode.h"
#include "sim/map.h"
#include "sim/planner.h"
#include "sim/view.h"

namespace tom::sim {

// Which seed range a map set draws from: test maps never coincide with train maps.
enum class Split : uint8_t { kTrain = 0, kTest = 1 };
const char* split_name(Split s);
Split parse_split(const std::string& name);  // throws InputError

// Everything that determines a dataset's bytes. Stored in the file header.
struct DatasetSettings {
  MapSettings map;
  ViewSettings view;
  PlannerSettings planner;  // planner.simulations is ignored: see `simulations`
  EpisodeSettings episode;
  int maps = 10;          // number of maps in the set
  int trajectories = 30;  // per map and per simulation count
  uint64_t seed = 1;      // the map set's seed
  Split split = Split::kTrain;
  std::vector<int> simulations = {250};  // one block of trajectories per count
  bool own = true;  // false: observed from another agent, beliefs unknown (not stored)
};

// Throws InputError naming the first bad field.
void validate(const DatasetSettings& s);

// A map set with its trajectories, ordered by (map, simulation count, trajectory).
struct Dataset {
  DatasetSettings settings;
  std::vector<Map> maps;
  std::vector<Trajectory> trajectories;
  bool has_beliefs() const { return settings.own; }
};

// Settings as JSON (the file header's "settings" object) and back. from_json
// fills defaults for absent keys and throws InputError naming `where` and the
// key for a wrong type, an unknown key or a bad value.
nlohmann::json settings_to_json(const DatasetSettings& s);
DatasetSettings settings_from_json(const nlohmann::json& j, const std::string& where);

// Seed of map `index` of a set (derived from the set's seed and split).
uint64_t map_seed(const DatasetSettings& s, int index);

// Progress callback: (trajectories done, total). Called from one thread at a time.
using ProgressFn = std::function<void(int, int)>;

// Generates the dataset with `threads` OpenMP threads (0 = OpenMP default).
// The result is identical for any thread count. Throws InputError on bad settings.
Dataset generate_dataset(const DatasetSettings& s, int threads, const ProgressFn& progress = {});

// Serialises to the versioned, checksummed file format. Same dataset, same bytes.
std::vector<uint8_t> encode_dataset(const Dataset& d);
// Parses bytes written by encode_dataset. `where` names the source in errors.
// Throws InputError on a bad magic, unknown version, truncation or checksum
// mismatch; never returns a partial dataset.
Dataset decode_dataset(const uint8_t* data, size_t size, const std::string& where);

// Writes atomically and durably (tom::write_file_atomically). Throws
// InputError if `path`'s folder is missing or not writable and IoError if the
// write, the fsync or the rename fails (a full disk).
void write_dataset(const Dataset& d, const std::string& path);
// Reads and verifies a file. Throws InputError (missing, corrupt, truncated,
// wrong version) with the path in the message.
Dataset read_dataset(const std::string& path);

// 64-bit FNV-1a over bytes, as hex; used for checksums and content ids.
uint64_t fnv1a64(const uint8_t* data, size_t size, uint64_t seed = 0xcbf29ce484222325ULL);
std::string hex64(uint64_t v);

}  // namespace tom::sim
