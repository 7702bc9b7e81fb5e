#include "sim/dataset.h"

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <set>

#include <omp.h>
#include <unistd.h>
#include <nlohmann/json.hpp>

#include "sim/base/error.h"
#include "sim/base/files.h"
#include "sim/base/rng.h"
#include "sim/settings.h"

static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__, "dataset files are little-endian");

namespace tom::sim {

using nlohmann::json;

namespace {
constexpr char kMagic[8] = {'T', 'O', 'M', 'S', 'W', 'D', 'S', '\n'};
constexpr uint32_t kVersion = 1;
constexpr uint64_t kSplitTag[2] = {0x747261696eULL, 0x74657374ULL};  // "train", "test"
constexpr uint64_t kTrajectoryTag = 0x7472616aULL;
}  // namespace

const char* split_name(Split s) {
  return s == Split::kTest ? "test" : "train";
}

Split parse_split(const std::string& name) {
  if (name == "train") return Split::kTrain;
  if (name == "test") return Split::kTest;
  throw InputError("unknown split '" + name + "' (valid: train, test)");
}

void validate(const DatasetSettings& s) {
  validate(s.map);
  validate(s.view);
  validate(s.episode);
  PlannerSettings p = s.planner;
  if (s.simulations.empty()) throw InputError("dataset: at least one simulation count is needed");
  std::set<int> seen;
  for (int n : s.simulations) {
    p.simulations = n;
    validate(p);
    if (!seen.insert(n).second)
      throw InputError("dataset: simulation count " + std::to_string(n) + " is listed twice");
  }
  if (s.maps < 1 || s.maps > 1000000)
    throw InputError("dataset: maps must be in [1, 1000000] (got " + std::to_string(s.maps) + ")");
  if (s.trajectories < 1)
    throw InputError("dataset: trajectories per map must be >= 1 (got " +
                     std::to_string(s.trajectories) + ")");
}

json settings_to_json(const DatasetSettings& s) {
  json j = header_sections(s);
  j["maps"] = s.maps;
  j["trajectories"] = s.trajectories;
  j["seed"] = s.seed;
  j["split"] = split_name(s.split);
  j["simulations"] = s.simulations;
  j["own"] = s.own;
  return j;
}

namespace {
// Reads j[key] into out if present, checking its JSON type; rejects unknown keys.
class Fields {
 public:
  Fields(const json& j, std::string where) : j_(j), where_(std::move(where)) {
    if (!j.is_object()) throw InputError(where_ + ": expected an object");
  }
  template <typename T>
  void get(const char* key, T& out) {
    used_.insert(key);
    auto it = j_.find(key);
    if (it == j_.end()) return;
    bool ok;
    if constexpr (std::is_same_v<T, bool>) {
      ok = it->is_boolean();
    } else if constexpr (std::is_integral_v<T>) {
      ok =
          it->is_number_integer() && (std::is_signed_v<T> || !it->is_number_integer() ||
                                      it->is_number_unsigned() || it->template get<int64_t>() >= 0);
    } else if constexpr (std::is_floating_point_v<T>) {
      ok = it->is_number();
    } else if constexpr (std::is_same_v<T, std::string>) {
      ok = it->is_string();
    } else {
      ok = it->is_array();
      if (ok)
        for (const auto& e : *it) ok = ok && e.is_number_integer();
    }
    if (!ok)
      throw InputError(where_ + ": key '" + key + "' has the wrong type (" + it->type_name() + ")");
    out = it->template get<T>();
  }
  const json* sub(const char* key) {
    used_.insert(key);
    auto it = j_.find(key);
    return it == j_.end() ? nullptr : &*it;
  }
  void finish() const {
    for (auto it = j_.begin(); it != j_.end(); ++it)
      if (!used_.count(it.key())) throw InputError(where_ + ": unknown key '" + it.key() + "'");
  }
  const std::string& where() const { return where_; }

 private:
  const json& j_;
  std::string where_;
  std::set<std::string> used_;
};
}  // namespace

DatasetSettings settings_from_json(const json& j, const std::string& where) {
  DatasetSettings s;
  Fields top(j, where);
  for (const char* section : {"map", "view", "planner", "episode"})
    if (const json* sub = top.sub(section))
      read_header_section(s, section, *sub, where + ": " + section);
  top.get("maps", s.maps);
  top.get("trajectories", s.trajectories);
  top.get("seed", s.seed);
  std::string split = split_name(s.split);
  top.get("split", split);
  s.split = parse_split(split);
  top.get("simulations", s.simulations);
  top.get("own", s.own);
  top.finish();
  return s;
}

uint64_t map_seed(const DatasetSettings& s, int index) {
  return derive_seed(derive_seed(s.seed, kSplitTag[static_cast<int>(s.split)]),
                     static_cast<uint64_t>(index));
}

Dataset generate_dataset(const DatasetSettings& s, int threads, const ProgressFn& progress) {
  validate(s);
  if (threads < 0) throw InputError("threads must be >= 0 (got " + std::to_string(threads) + ")");
  Dataset d;
  d.settings = s;
  d.maps.resize(static_cast<size_t>(s.maps));
  std::vector<FieldOfView> views;
  views.reserve(static_cast<size_t>(s.maps));
  for (int i = 0; i < s.maps; ++i) {
    d.maps[static_cast<size_t>(i)] = generate_map(s.map, map_seed(s, i));
    views.emplace_back(d.maps[static_cast<size_t>(i)], s.view);
  }
  const int per_map = static_cast<int>(s.simulations.size()) * s.trajectories;
  const int total = s.maps * per_map;
  d.trajectories.resize(static_cast<size_t>(total));
  std::mutex progress_mutex;
  int done = 0;
  const int nthreads = threads > 0 ? threads : omp_get_max_threads();
#pragma omp parallel for schedule(dynamic, 1) num_threads(nthreads)
  for (int task = 0; task < total; ++task) {
    const int m = task / per_map;
    const int k = (task % per_map) / s.trajectories;
    const int j = task % s.trajectories;
    const Map& map = d.maps[static_cast<size_t>(m)];
    // Start and target depend on (map, j) only, so actors with different
    // simulation counts face the same episodes.
    const uint64_t tseed = derive_seed(map_seed(s, m) ^ kTrajectoryTag, static_cast<uint64_t>(j));
    Rng pick(tseed);
    const auto& free = map.free_cells();
    const uint32_t n = static_cast<uint32_t>(free.size());
    const uint32_t si = pick.below(n);
    uint32_t ti = pick.below(n - 1);
    if (ti >= si) ++ti;
    PlannerSettings planner = s.planner;
    planner.simulations = s.simulations[static_cast<size_t>(k)];
    Trajectory t =
        run_episode(map, views[static_cast<size_t>(m)], planner, s.episode, free[si], free[ti],
                    derive_seed(tseed, static_cast<uint64_t>(planner.simulations)));
    t.map = static_cast<uint32_t>(m);
    if (!s.own) t.beliefs.clear();
    d.trajectories[static_cast<size_t>(task)] = std::move(t);
    if (progress) {
      std::lock_guard<std::mutex> lock(progress_mutex);
      progress(++done, total);
    }
  }
  return d;
}

// ---- file format (docs/formats.md) ----

uint64_t fnv1a64(const uint8_t* data, size_t size, uint64_t h) {
  for (size_t i = 0; i < size; ++i) {
    h ^= data[i];
    h *= 0x100000001b3ULL;
  }
  return h;
}

std::string hex64(uint64_t v) {
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(v));
  return buf;
}

namespace {
class Writer {
 public:
  template <typename T>
  void put(T v) {
    const auto* p = reinterpret_cast<const uint8_t*>(&v);
    out.insert(out.end(), p, p + sizeof(T));
  }
  template <typename T>
  void put_array(const std::vector<T>& v) {
    const auto* p = reinterpret_cast<const uint8_t*>(v.data());
    out.insert(out.end(), p, p + v.size() * sizeof(T));
  }
  std::vector<uint8_t> out;
};

class Reader {
 public:
  Reader(const uint8_t* p, size_t n, const std::string& where) : p_(p), n_(n), where_(where) {}
  size_t left() const { return n_ - pos_; }
  void need(size_t k, const char* what) const {
    if (n_ - pos_ < k)
      throw InputError(where_ + ": truncated while reading " + what + " at byte " +
                       std::to_string(pos_));
  }
  template <typename T>
  T get(const char* what) {
    need(sizeof(T), what);
    T v;
    std::memcpy(&v, p_ + pos_, sizeof(T));
    pos_ += sizeof(T);
    return v;
  }
  template <typename T>
  void get_array(std::vector<T>& v, size_t count, const char* what) {
    if (count > (n_ - pos_) / sizeof(T)) need(count * sizeof(T), what);
    v.resize(count);
    if (count) std::memcpy(v.data(), p_ + pos_, count * sizeof(T));
    pos_ += count * sizeof(T);
  }
  size_t pos() const { return pos_; }
  bool done() const { return pos_ == n_; }
  [[noreturn]] void fail(const std::string& what) const {
    throw InputError(where_ + ": corrupt dataset: " + what);
  }

 private:
  const uint8_t* p_;
  size_t n_;
  size_t pos_ = 0;
  const std::string& where_;
};
}  // namespace

std::vector<uint8_t> encode_dataset(const Dataset& d) {
  const int cells = d.maps.empty() ? 0 : d.maps.front().cells();
  json header = {{"format", "tomsweep-dataset"},
                 {"version", kVersion},
                 {"settings", settings_to_json(d.settings)},
                 {"maps", d.maps.size()},
                 {"trajectories", d.trajectories.size()},
                 {"cells", cells},
                 {"has_beliefs", d.has_beliefs()}};
  const std::string text = header.dump(2);
  Writer w;
  w.out.insert(w.out.end(), kMagic, kMagic + sizeof kMagic);
  w.put<uint32_t>(kVersion);
  w.put<uint64_t>(text.size());
  w.out.insert(w.out.end(), text.begin(), text.end());
  Writer body;
  body.put<uint32_t>(static_cast<uint32_t>(d.maps.size()));
  for (const Map& m : d.maps) {
    body.put<uint16_t>(static_cast<uint16_t>(m.width()));
    body.put<uint16_t>(static_cast<uint16_t>(m.height()));
    body.put_array(m.walls());
  }
  body.put<uint32_t>(static_cast<uint32_t>(d.trajectories.size()));
  for (const Trajectory& t : d.trajectories) {
    body.put<uint32_t>(t.map);
    body.put<uint32_t>(t.simulations);
    body.put<int32_t>(t.target);
    body.put<uint8_t>(t.reached ? 1 : 0);
    body.put<uint16_t>(static_cast<uint16_t>(t.steps()));
    body.put_array(t.positions);
    body.put_array(t.actions);
    body.put_array(t.seen);
    body.put<uint8_t>(t.beliefs.empty() ? 0 : 1);
    body.put_array(t.beliefs);
  }
  w.put<uint64_t>(body.out.size());
  w.out.insert(w.out.end(), body.out.begin(), body.out.end());
  w.put<uint64_t>(fnv1a64(w.out.data(), w.out.size()));
  return std::move(w.out);
}

namespace {

// Trajectory `i` of the body into `t`, checked against the maps.
void read_trajectory(Reader& body, const Dataset& d, uint32_t i, Trajectory& t) {
  t.map = body.get<uint32_t>("a map index");
  if (t.map >= d.maps.size())
    body.fail("trajectory " + std::to_string(i) + " names map " + std::to_string(t.map));
  const int cells = d.maps[t.map].cells();
  const std::string which = "trajectory " + std::to_string(i);
  // A flag byte is 0 or 1: anything else is damage the checksum did not catch.
  auto flag = [&](const char* what) {
    const uint8_t v = body.get<uint8_t>(what);
    if (v > 1) body.fail(which + " has " + what + " of " + std::to_string(v) + " (0 or 1)");
    return v != 0;
  };
  t.simulations = body.get<uint32_t>("a simulation count");
  const auto& sims = d.settings.simulations;
  if (std::find(sims.begin(), sims.end(), static_cast<int>(t.simulations)) == sims.end())
    body.fail(which + " was made with " + std::to_string(t.simulations) +
              " simulations, a count the header does not list");
  t.target = body.get<int32_t>("a target");
  t.reached = flag("a reached flag");
  const uint16_t steps = body.get<uint16_t>("a step count");
  const int longest = std::max(d.settings.episode.step_cap, d.settings.episode.pad_to);
  if (steps > longest)
    body.fail(which + " has " + std::to_string(steps) + " steps, past the header's " +
              (d.settings.episode.pad_to > 0 ? "pad_to of " : "step cap of ") +
              std::to_string(longest));
  body.get_array(t.positions, steps + 1u, "positions");
  body.get_array(t.actions, steps, "actions");
  body.get_array(t.seen, steps + 1u, "seen flags");
  for (uint8_t f : t.seen)
    if (f > 1) body.fail(which + " has a seen flag of " + std::to_string(f) + " (0 or 1)");
  const bool beliefs = flag("a belief flag");
  if (beliefs != d.has_beliefs())
    body.fail("belief flag of trajectory " + std::to_string(i) + " differs from the header");
  if (beliefs) {
    body.get_array(t.beliefs, static_cast<size_t>(steps + 1u) * cells, "beliefs");
    for (float b : t.beliefs)  // probabilities; a NaN here makes training diverge
      if (!(b >= 0.0f && b <= 1.0f + 1e-4f))
        body.fail(which + " has a belief of " + std::to_string(b) + ", not a probability");
  }
  const Map& m = d.maps[t.map];
  if (t.target < 0 || t.target >= cells || m.wall(t.target))
    body.fail("trajectory " + std::to_string(i) + " has an invalid target");
  for (int16_t p : t.positions)
    if (p < 0 || p >= cells || m.wall(p))
      body.fail("trajectory " + std::to_string(i) + " has an invalid position");
  for (uint8_t a : t.actions)
    if (a >= kNumActions) body.fail("trajectory " + std::to_string(i) + " has an invalid action");
}

// The header's own fields besides "settings" (encode_dataset writes each):
// every one present, of its type, and the counts within the settings'
// ranges; they are checked against the body once it is read.
struct HeaderCounts {
  uint64_t maps = 0, trajectories = 0, cells = 0;
  bool has_beliefs = false;
};

HeaderCounts header_counts(const json& header, Reader& body) {
  if (!header.is_object()) body.fail("header is not a JSON object");
  for (auto it = header.begin(); it != header.end(); ++it) {
    static const std::set<std::string> known{"format",       "version", "settings",   "maps",
                                             "trajectories", "cells",   "has_beliefs"};
    if (!known.count(it.key())) body.fail("header has an unknown field '" + it.key() + "'");
  }
  auto field = [&](const char* key) -> const json& {
    if (!header.contains(key)) body.fail(std::string("header field '") + key + "' is missing");
    return header.at(key);
  };
  // A count as an unsigned integer at most `max`, else a failure naming it.
  auto count = [&](const char* key, uint64_t max) {
    const json& v = field(key);
    if (!v.is_number_unsigned() || v.get<uint64_t>() > max)
      body.fail(std::string("header field '") + key + "' is " + v.dump().substr(0, 80) +
                ", not an integer in [0, " + std::to_string(max) + "]");
    return v.get<uint64_t>();
  };
  const json& format = field("format");
  if (format != "tomsweep-dataset")
    body.fail("header field 'format' is " + format.dump().substr(0, 80) +
              ", not \"tomsweep-dataset\"");
  if (field("version") != kVersion)
    body.fail("header field 'version' is " + header.at("version").dump().substr(0, 80) +
              ", the file's is " + std::to_string(kVersion));
  HeaderCounts c;
  c.maps = count("maps", 1000000);  // validate(DatasetSettings)'s bound
  c.trajectories = count("trajectories", UINT32_MAX);
  c.cells = count("cells", 1000 * 1000);  // the largest map: validate(MapSettings)
  const json& beliefs = field("has_beliefs");
  if (!beliefs.is_boolean())
    body.fail("header field 'has_beliefs' is " + beliefs.dump().substr(0, 80) +
              ", not true or false");
  c.has_beliefs = beliefs.get<bool>();
  return c;
}

// Each header count against what the body holds (the settings' counts too:
// maps x trajectories per map x simulation counts is the trajectory count
// generate_dataset makes).
void check_header_against_body(const HeaderCounts& c, const Dataset& d, Reader& body) {
  auto differs = [&](const std::string& field, uint64_t says, uint64_t holds,
                     const std::string& what) {
    if (says != holds)
      body.fail("header field '" + field + "' says " + std::to_string(says) + ", the body holds " +
                std::to_string(holds) + " " + what);
  };
  differs("maps", c.maps, d.maps.size(), "maps");
  differs("trajectories", c.trajectories, d.trajectories.size(), "trajectories");
  const uint64_t expected = static_cast<uint64_t>(d.settings.maps) *
                            static_cast<uint64_t>(d.settings.trajectories) *
                            d.settings.simulations.size();
  differs("settings.trajectories", expected, d.trajectories.size(),
          "trajectories (maps x trajectories x simulation counts)");
  if (!d.maps.empty()) differs("cells", c.cells, d.maps.front().cells(), "cells a map");
  if (c.has_beliefs != d.has_beliefs())
    body.fail(std::string("header field 'has_beliefs' is ") + (c.has_beliefs ? "true" : "false") +
              ", its settings.own is " + (d.has_beliefs() ? "true" : "false"));
}

}  // namespace

Dataset decode_dataset(const uint8_t* data, size_t size, const std::string& where) {
  Reader r(data, size, where);
  r.need(sizeof kMagic, "the magic number");
  if (std::memcmp(data, kMagic, sizeof kMagic) != 0)
    throw InputError(where + ": not a tomsweep dataset (bad magic number)");
  r.get<uint64_t>("magic");
  const uint32_t version = r.get<uint32_t>("the version");
  if (version != kVersion)
    throw InputError(where + ": dataset format version " + std::to_string(version) +
                     " is not supported (this build reads version " + std::to_string(kVersion) +
                     ")");
  if (size < 8 + 4 + 8 + 8 + 8)
    throw InputError(where + ": truncated dataset (" + std::to_string(size) + " bytes)");
  // Verify the checksum before trusting any length inside.
  uint64_t stored;
  std::memcpy(&stored, data + size - 8, 8);
  if (fnv1a64(data, size - 8) != stored)
    throw InputError(where + ": checksum mismatch: the file is truncated or corrupted");
  Reader body(data, size - 8, where);
  body.get<uint64_t>("magic");
  body.get<uint32_t>("version");
  const uint64_t hlen = body.get<uint64_t>("the header length");
  std::vector<char> htext;
  body.get_array(htext, static_cast<size_t>(hlen), "the header");
  json header;
  try {
    header = json::parse(htext.begin(), htext.end());
  } catch (const json::exception& e) {
    body.fail(std::string("header is not JSON: ") + e.what());
  }
  const HeaderCounts counts = header_counts(header, body);
  Dataset d;
  try {
    d.settings = settings_from_json(header.at("settings"), where + ": header settings");
  } catch (const json::exception& e) {
    body.fail(std::string("header: ") + e.what());
  }
  try {
    validate(d.settings);  // its ranges, as plan checks them
  } catch (const InputError& e) {
    body.fail(std::string("header settings: ") + e.what());
  }
  const uint64_t blen = body.get<uint64_t>("the body length");
  if (blen != size - 8 - body.pos()) body.fail("body length does not match the file size");
  const uint32_t nmaps = body.get<uint32_t>("the map count");
  if (nmaps != static_cast<uint32_t>(d.settings.maps))
    body.fail("map count differs from the header");
  // Every map takes at least its 4 size bytes, every trajectory more than 8:
  // a count the file cannot hold is refused before anything is allocated.
  if (nmaps > body.left() / 4)
    body.fail("map count " + std::to_string(nmaps) + " exceeds what the file holds");
  d.maps.reserve(nmaps);
  for (uint32_t i = 0; i < nmaps; ++i) {
    const int w = body.get<uint16_t>("a map width"), h = body.get<uint16_t>("a map height");
    if (w != d.settings.map.width || h != d.settings.map.height)
      body.fail("map " + std::to_string(i) + " is " + std::to_string(w) + "x" + std::to_string(h) +
                ", the header says " + std::to_string(d.settings.map.width) + "x" +
                std::to_string(d.settings.map.height));
    std::vector<uint8_t> walls;
    body.get_array(walls, static_cast<size_t>(w) * h, "a wall mask");
    for (uint8_t c : walls)
      if (c > 1)
        body.fail("map " + std::to_string(i) + " has a wall byte of " + std::to_string(c) +
                  " (0 or 1)");
    try {
      d.maps.emplace_back(w, h, std::move(walls));
    } catch (const InputError& e) {
      body.fail(e.what());
    }
  }
  const uint32_t ntraj = body.get<uint32_t>("the trajectory count");
  if (ntraj > body.left() / 8)
    body.fail("trajectory count " + std::to_string(ntraj) + " exceeds what the file holds");
  d.trajectories.resize(ntraj);
  for (uint32_t i = 0; i < ntraj; ++i) read_trajectory(body, d, i, d.trajectories[i]);
  if (!body.done()) body.fail("trailing bytes after the last trajectory");
  check_header_against_body(counts, d, body);
  return d;
}

void write_dataset(const Dataset& d, const std::string& path) {
  // A folder that is not there or not writable is bad input; a write that
  // fails once the file is open (a full disk) is an IoError.
  const std::string dir = std::filesystem::path(path).parent_path().string();
  if (::access(dir.empty() ? "." : dir.c_str(), W_OK | X_OK) != 0)
    throw InputError("cannot write '" + path + "': " + std::strerror(errno));
  write_file_atomically(path, encode_dataset(d));
}

Dataset read_dataset(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec))
    throw InputError("cannot read dataset '" + path + "': it is a folder, not a dataset file");
  // A device or a pipe would be read to its end, which may never come
  // (/dev/zero: memory without bound).
  const auto st = std::filesystem::status(path, ec);
  if (!ec && std::filesystem::exists(st) && !std::filesystem::is_regular_file(st))
    throw InputError("cannot read dataset '" + path + "': not a regular file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError("cannot read dataset '" + path + "': " + std::strerror(errno));
  std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)),
                             std::istreambuf_iterator<char>());
  return decode_dataset(bytes.data(), bytes.size(), path);
}

}  // namespace tom::sim
