#include "coordinator/analysis/results.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <istream>
#include <iterator>
#include <ostream>
#include <set>
#include <sstream>
#include <stdexcept>
#include <tuple>

#include "coordinator/campaign/job.h"
#include "sim/base/error.h"
#include "sim/base/files.h"

namespace tom::coord {
namespace {

using nlohmann::json;

const char* const kAccPrefix = "accuracy:";
const char* const kSamplesPrefix = "samples:";
const char* const kBoundPrefix = "bound:";
const char* const kHistoryPrefix = "bound_history:";
const char* const kCeilingPrefix = "ceiling:";

bool starts_with(const std::string& s, const std::string& prefix) {
  return s.compare(0, prefix.size(), prefix) == 0;
}

// Parses the whole of `text` as an integer (K or S in a condition name).
bool parse_int_text(const std::string& text, long& out) {
  if (text.empty()) return false;
  const char* end = text.data() + text.size();
  auto [ptr, ec] = std::from_chars(text.data(), end, out);
  return ec == std::errc() && ptr == end;
}

bool parse_double_text(const std::string& text, double& out) {
  if (text.empty()) return false;
  const char* end = text.data() + text.size();
  auto [ptr, ec] = std::from_chars(text.data(), end, out);
  return ec == std::errc() && ptr == end;
}

// (family, k, unseen, -S, name, phase): family 0 global, 1 hidden, 2 hidden-history,
// 3 neglected, 4 viewed, 5 aligned, 6 agent, 7 anything else; phase -1 for a plain
// condition, else its index in phase_names() (4 and the name for an unknown one).
std::tuple<int, long, int, long, std::string, int, std::string> condition_key(
    const std::string& key) {
  const auto at = key.find('@');
  const std::string name = key.substr(0, at);
  int phase = -1;
  std::string phase_text;
  if (at != std::string::npos) {
    phase_text = key.substr(at + 1);
    const auto& ph = phase_names();
    const auto it = std::find(ph.begin(), ph.end(), phase_text);
    phase = static_cast<int>(it - ph.begin());
    if (it != ph.end()) phase_text.clear();
  }
  if (name == "global") return {0, 0, 0, 0, "", phase, phase_text};
  if (name == "hidden") return {1, 0, 0, 0, "", phase, phase_text};
  if (name == "hidden-history") return {2, 0, 0, 0, "", phase, phase_text};
  static const char* const families[3] = {"neglected-", "viewed-", "aligned-"};
  for (int fam = 3; fam <= 5; ++fam) {
    const std::string prefix = families[fam - 3];
    if (!starts_with(name, prefix)) continue;
    const std::string rest = name.substr(prefix.size());
    const auto dash = rest.find('-');
    long k = 0;
    if (dash == std::string::npos || !parse_int_text(rest.substr(0, dash), k)) break;
    const std::string seen = rest.substr(dash + 1);
    if (seen == "seen") return {fam, k, 0, 0, "", phase, phase_text};
    if (seen == "unseen") return {fam, k, 1, 0, "", phase, phase_text};
    break;
  }
  long s = 0;
  if (starts_with(name, "agent-") && parse_int_text(name.substr(6), s))
    return {6, 0, 0, -s, "", phase, phase_text};
  return {7, 0, 0, 0, name, phase, phase_text};
}

std::string where(const std::string& job_id, const std::string& path) {
  return "job " + job_id + ": " + path;
}

double json_number(const json& j, const std::string& job_id, const std::string& path) {
  if (!j.is_number()) throw InputError(where(job_id, path) + ": expected a number");
  return j.get<double>();
}

long json_integer(const json& j, const std::string& job_id, const std::string& path) {
  if (!j.is_number_integer()) throw InputError(where(job_id, path) + ": expected an integer");
  return j.get<long>();
}

double json_share(const json& j, const std::string& job_id, const std::string& path) {
  const double v = json_number(j, job_id, path);
  if (!(v >= 0.0 && v <= 1.0))
    throw InputError(where(job_id, path) + ": accuracy " + format_double(v) +
                     " is not a share in [0, 1]");
  return v;
}

const json& member(const json& obj, const char* key, const std::string& job_id,
                   const std::string& path) {
  auto it = obj.find(key);
  if (it == obj.end()) throw InputError(where(job_id, path + "." + key) + ": missing");
  return *it;
}

std::string scalar_text(const json& v) {
  if (v.is_string()) return v.get<std::string>();
  if (v.is_boolean()) return v.get<bool>() ? "true" : "false";
  if (v.is_number_integer()) return std::to_string(v.get<long long>());
  if (v.is_number_unsigned()) return std::to_string(v.get<unsigned long long>());
  return format_double(v.get<double>());
}

void check_arch(const std::string& arch, const std::string& context) {
  if (arch != "bel" && arch != "nobel")
    throw InputError(context + ": arch is \"" + arch + "\", expected \"bel\" or \"nobel\"");
}

// --- CSV ------------------------------------------------------------------------

void write_csv_field(std::ostream& out, const std::string& s) {
  if (s.find_first_of(",\"\n\r") == std::string::npos) {
    out << s;
    return;
  }
  out << '"';
  for (char c : s) {
    if (c == '"') out << '"';
    out << c;
  }
  out << '"';
}

struct CsvRow {
  int line = 0;  // 1-based line where the row starts
  std::vector<std::string> fields;
};

// Splits RFC 4180 text into rows. Quoted fields may hold commas, quotes and newlines.
std::vector<CsvRow> split_csv(const std::string& text, const std::string& name) {
  std::vector<CsvRow> rows;
  CsvRow row;
  std::string field;
  int line = 1;
  row.line = 1;
  size_t i = 0;
  bool row_has_content = false;
  auto end_field = [&] {
    row.fields.push_back(field);
    field.clear();
  };
  auto end_row = [&] {
    end_field();
    // A blank line (one empty field) is skipped, so a trailing newline is harmless.
    if (row_has_content || row.fields.size() > 1) rows.push_back(row);
    row = CsvRow{};
    row_has_content = false;
  };
  while (i < text.size()) {
    const char c = text[i];
    if (c == '"' && field.empty()) {
      const int start_line = line;
      ++i;
      bool closed = false;
      while (i < text.size()) {
        if (text[i] == '"') {
          if (i + 1 < text.size() && text[i + 1] == '"') {
            field += '"';
            i += 2;
            continue;
          }
          ++i;
          closed = true;
          break;
        }
        if (text[i] == '\n') ++line;
        field += text[i++];
      }
      if (!closed)
        throw InputError(name + ":" + std::to_string(start_line) + ": unterminated quoted field");
      row_has_content = true;
      if (i < text.size() && text[i] != ',' && text[i] != '\n' && text[i] != '\r')
        throw InputError(name + ":" + std::to_string(line) +
                         ": text after a closing quote (write \"\" for a quote inside a field)");
      continue;
    }
    if (c == ',') {
      end_field();
      row_has_content = true;
      ++i;
    } else if (c == '\r' && i + 1 < text.size() && text[i + 1] == '\n') {
      ++i;  // CRLF: the '\n' ends the row
    } else if (c == '\n') {
      end_row();
      ++line;
      row.line = line;
      ++i;
    } else {
      if (c == '"')
        throw InputError(name + ":" + std::to_string(line) +
                         ": quote inside an unquoted field (quote the whole field)");
      field += c;
      row_has_content = true;
      ++i;
    }
  }
  if (row_has_content || !field.empty()) end_row();
  return rows;
}

// Reads {samples, target_accuracy, bound, bound_history} of one condition or phase into
// `r` under `key`. target_accuracy is required for a condition; the bounds are optional
// (older builds wrote none); null is accepted only with zero samples, where a mean is
// undefined.
void read_metric(RunRecord& r, const std::string& key, const json& c, const std::string& job_id,
                 const std::string& path) {
  const long n = json_integer(member(c, "samples", job_id, path), job_id, path + ".samples");
  if (n < 0) throw InputError(where(job_id, path + ".samples") + ": negative");
  r.samples[key] = n;
  auto take = [&](const char* field, std::map<std::string, double>& dst, bool required) {
    auto it = c.find(field);
    if (it == c.end()) {
      if (required) throw InputError(where(job_id, path + "." + field) + ": missing");
      return;
    }
    // No samples: the mean is undefined, whatever the trainer wrote.
    if (n == 0) return;
    if (it->is_null())
      throw InputError(where(job_id, path + "." + field) + ": null although " + std::to_string(n) +
                       " samples were evaluated");
    dst[key] = json_share(*it, job_id, path + "." + field);
  };
  take("target_accuracy", r.accuracy, key.find('@') == std::string::npos);
  take("bound", r.bound, false);
  take("bound_history", r.bound_history, false);
  take("ceiling", r.ceiling, false);
}

}  // namespace

const std::vector<std::string>& extra_metric_names() {
  static const std::vector<std::string> names = {"next_action_accuracy", "next_position_accuracy",
                                                 "belief_kl"};
  return names;
}

bool condition_less(const std::string& a, const std::string& b) {
  return condition_key(a) < condition_key(b);
}

const std::vector<std::string>& phase_names() {
  static const std::vector<std::string> names = {"unseen", "sighting", "later", "final"};
  return names;
}

std::string phase_key(const std::string& condition, const std::string& phase) {
  return condition + "@" + phase;
}

std::pair<std::string, std::string> split_key(const std::string& key) {
  const auto at = key.find('@');
  if (at == std::string::npos) return {key, ""};
  return {key.substr(0, at), key.substr(at + 1)};
}

std::string format_double(double v) {
  // Shortest round-trip text; plain decimals ("0.0005", not "5e-04") unless they are
  // much longer than the exponent form.
  char sci[64], fix[400];
  const auto a = std::to_chars(sci, sci + sizeof sci, v);
  if (a.ec != std::errc()) throw std::runtime_error("format_double: to_chars failed");
  const auto b = std::to_chars(fix, fix + sizeof fix, v, std::chars_format::fixed);
  if (b.ec == std::errc() && (b.ptr - fix) <= (a.ptr - sci) + 4) return std::string(fix, b.ptr);
  return std::string(sci, a.ptr);
}

namespace {

// The train_run part of record_from_json; false if training diverged (no metrics then).
bool read_train_run(RunRecord& r, const json& train_run, const std::string& job_id) {
  if (!train_run.is_object()) throw InputError(where(job_id, "train_run") + ": not an object");
  if (train_run.contains("diverged")) {
    const json& d = train_run["diverged"];
    if (!d.is_object()) throw InputError(where(job_id, "train_run.diverged") + ": not an object");
    const long epoch = json_integer(member(d, "epoch", job_id, "train_run.diverged"), job_id,
                                    "train_run.diverged.epoch");
    const json& loss = member(d, "loss", job_id, "train_run.diverged");
    if (!loss.is_string())
      throw InputError(where(job_id, "train_run.diverged.loss") + ": expected a string");
    r.diverged = "epoch " + std::to_string(epoch) + ", " + loss.get<std::string>() + " loss";
    r.epochs_run = static_cast<int>(epoch);
    return false;
  }
  const long epochs = json_integer(member(train_run, "epochs_run", job_id, "train_run"), job_id,
                                   "train_run.epochs_run");
  if (epochs < 0 || epochs > 1000000)
    throw InputError(where(job_id, "train_run.epochs_run") + ": expected 0..1000000, got " +
                     std::to_string(epochs));
  r.epochs_run = static_cast<int>(epochs);
  r.val_accuracy = json_share(member(train_run, "best_val_target_accuracy", job_id, "train_run"),
                              job_id, "train_run.best_val_target_accuracy");
  const json& history = member(train_run, "history", job_id, "train_run");
  if (!history.is_array()) throw InputError(where(job_id, "train_run.history") + ": not an array");
  std::vector<std::pair<long, double>> curve;
  for (size_t i = 0; i < history.size(); ++i) {
    const std::string path = "train_run.history[" + std::to_string(i) + "]";
    const json& h = history[i];
    if (!h.is_object()) throw InputError(where(job_id, path) + ": not an object");
    const long epoch = h.contains("epoch") ? json_integer(h["epoch"], job_id, path + ".epoch")
                                           : static_cast<long>(i);
    curve.emplace_back(epoch, json_share(member(h, "val_target_accuracy", job_id, path), job_id,
                                         path + ".val_target_accuracy"));
  }
  std::stable_sort(curve.begin(), curve.end(),
                   [](const auto& a, const auto& b) { return a.first < b.first; });
  for (const auto& [epoch, acc] : curve) r.val_curve.push_back(acc);
  return true;
}

// The metrics part of record_from_json.
void read_metrics(RunRecord& r, const json& metrics, const std::string& job_id) {
  if (!metrics.is_object()) throw InputError(where(job_id, "metrics") + ": not an object");
  const json& conds = member(metrics, "conditions", job_id, "metrics");
  if (!conds.is_object()) throw InputError(where(job_id, "metrics.conditions") + ": not an object");
  for (auto it = conds.begin(); it != conds.end(); ++it) {
    const std::string path = "metrics.conditions." + it.key();
    if (it.key().empty()) throw InputError(where(job_id, path) + ": empty condition name");
    const json& c = it.value();
    if (!c.is_object()) throw InputError(where(job_id, path) + ": not an object");
    if (it.key().find('@') != std::string::npos)
      throw InputError(where(job_id, path) + ": '@' in a condition name");
    read_metric(r, it.key(), c, job_id, path);
    auto ph = c.find("phases");
    if (ph == c.end()) continue;  // written by a build without phases
    if (!ph->is_object()) throw InputError(where(job_id, path + ".phases") + ": not an object");
    for (auto p = ph->begin(); p != ph->end(); ++p) {
      const std::string ppath = path + ".phases." + p.key();
      if (p.key().empty() || p.key().find('@') != std::string::npos)
        throw InputError(where(job_id, ppath) + ": bad phase name");
      if (!p.value().is_object()) throw InputError(where(job_id, ppath) + ": not an object");
      read_metric(r, phase_key(it.key(), p.key()), p.value(), job_id, ppath);
    }
  }
  for (const std::string& name : extra_metric_names()) {
    auto it = metrics.find(name);
    if (it == metrics.end() || it->is_null()) continue;
    r.extras[name] = json_number(*it, job_id, "metrics." + name);
  }
}

}  // namespace

RunRecord record_from_json(const std::string& job_id, const json& descriptor, const json& train_run,
                           const json& metrics) {
  RunRecord r;
  r.job_id = job_id;
  if (job_id.empty()) throw InputError("record_from_json: empty job id");
  const TrainJob job = train_job(descriptor, where(job_id, "descriptor"));
  for (auto it = descriptor.begin(); it != descriptor.end(); ++it) {
    const json& v = it.value();
    if (it.key() == "seed" || !(v.is_string() || v.is_number() || v.is_boolean())) continue;
    r.params[it.key()] = scalar_text(v);
  }
  r.arch = job.arch;
  r.lr = job.lr;
  r.maps = job.maps;
  if (job.seed > 2147483647u)
    throw InputError(where(job_id, "descriptor.seed") + ": expected an integer that fits 32 bits");
  r.seed = static_cast<int>(job.seed);

  if (read_train_run(r, train_run, job_id)) read_metrics(r, metrics, job_id);
  if (train_run.is_object() && train_run.contains("settings") &&
      train_run.at("settings").is_object()) {
    json st = train_run.at("settings");
    st.erase("seed");
    st.erase("threads");
    r.settings = st.dump();
  }
  return r;
}

std::vector<std::string> mixed_settings(const std::vector<RunRecord>& records) {
  // Grid point -> the runs' settings objects (records order kept).
  std::map<std::map<std::string, std::string>, std::vector<json>> by_point;
  for (const auto& r : records) {
    if (r.settings.empty()) continue;
    auto params = r.params;
    params.erase("kind");
    params.erase("train_dataset");
    by_point[params].push_back(json::parse(r.settings, nullptr, false));
  }
  std::vector<std::string> out;
  for (const auto& [params, runs] : by_point) {
    std::set<std::string> keys;
    for (const auto& st : runs)
      if (st.is_object())
        for (auto it = st.begin(); it != st.end(); ++it) keys.insert(it.key());
    std::string line;
    for (const auto& k : keys) {
      std::vector<std::pair<std::string, int>> values;  // in order of first appearance
      for (const auto& st : runs) {
        const std::string v = st.is_object() && st.contains(k) ? st.at(k).dump() : "(absent)";
        auto it =
            std::find_if(values.begin(), values.end(), [&](const auto& e) { return e.first == v; });
        if (it == values.end())
          values.push_back({v, 1});
        else
          ++it->second;
      }
      if (values.size() < 2) continue;
      line += line.empty() ? "" : "; ";
      line += k;
      for (size_t i = 0; i < values.size(); ++i)
        line += (i ? ", " : " ") + values[i].first + " (" + std::to_string(values[i].second) +
                (values[i].second == 1 ? " run)" : " runs)");
    }
    if (line.empty()) continue;
    std::string point;
    for (const char* k : {"maps", "arch", "lr"})
      if (auto it = params.find(k); it != params.end())
        point += (point.empty() ? "" : " ") + std::string(k) + "=" + it->second;
    for (const auto& [k, v] : params)
      if (k != "maps" && k != "arch" && k != "lr") point += " " + k + "=" + v;
    out.push_back(point + ": " + line);
  }
  return out;
}

void write_results_csv(const std::vector<RunRecord>& records, std::ostream& out) {
  std::set<std::string> param_set;
  std::set<std::string, bool (*)(const std::string&, const std::string&)> cond_set(&condition_less);
  for (const auto& r : records) {
    for (const auto& [k, v] : r.params)
      if (k != "arch" && k != "lr" && k != "maps") param_set.insert(k);
    for (const auto* m : {&r.accuracy, &r.bound, &r.bound_history, &r.ceiling})
      for (const auto& [k, v] : *m) cond_set.insert(k);
    for (const auto& [k, v] : r.samples) cond_set.insert(k);
  }
  std::set<std::string> reserved = {"job_id", "seed", "epochs_run", "val_accuracy", "val_curve"};
  for (const auto& e : extra_metric_names()) reserved.insert(e);
  for (const auto& p : param_set) {
    if (reserved.count(p) || starts_with(p, kAccPrefix) || starts_with(p, kSamplesPrefix) ||
        starts_with(p, kBoundPrefix) || starts_with(p, kHistoryPrefix) ||
        starts_with(p, kCeilingPrefix))
      throw std::invalid_argument("write_results_csv: param \"" + p +
                                  "\" collides with a fixed column name");
  }
  std::vector<std::string> header = {"job_id", "arch", "maps", "lr"};
  header.insert(header.end(), param_set.begin(), param_set.end());
  header.insert(header.end(), {"seed", "epochs_run", "val_accuracy"});
  for (const auto& c : cond_set) {
    header.push_back(kAccPrefix + c);
    header.push_back(kSamplesPrefix + c);
    header.push_back(kBoundPrefix + c);
    header.push_back(kHistoryPrefix + c);
    header.push_back(kCeilingPrefix + c);
  }
  for (const auto& e : extra_metric_names()) header.push_back(e);
  header.push_back("val_curve");
  write_csv_row(out, header);
  for (const auto& r : records) {
    // arch, maps and lr come from the typed fields, which the analysis uses.
    std::vector<std::string> f = {r.job_id, r.arch, std::to_string(r.maps), format_double(r.lr)};
    for (const auto& p : param_set) {
      auto it = r.params.find(p);
      f.push_back(it == r.params.end() ? "" : it->second);
    }
    f.push_back(std::to_string(r.seed));
    f.push_back(std::to_string(r.epochs_run));
    f.push_back(format_double(r.val_accuracy));
    for (const auto& c : cond_set) {
      auto a = r.accuracy.find(c);
      f.push_back(a == r.accuracy.end() ? "" : format_double(a->second));
      auto n = r.samples.find(c);
      f.push_back(n == r.samples.end() ? "" : std::to_string(n->second));
      for (const auto* m : {&r.bound, &r.bound_history, &r.ceiling}) {
        auto b = m->find(c);
        f.push_back(b == m->end() ? "" : format_double(b->second));
      }
    }
    for (const auto& e : extra_metric_names()) {
      auto it = r.extras.find(e);
      f.push_back(it == r.extras.end() ? "" : format_double(it->second));
    }
    std::string curve;
    for (size_t i = 0; i < r.val_curve.size(); ++i)
      curve += (i ? ";" : "") + format_double(r.val_curve[i]);
    f.push_back(curve);
    write_csv_row(out, f);
  }
}

void write_csv_row(std::ostream& out, const std::vector<std::string>& fields) {
  for (size_t i = 0; i < fields.size(); ++i) {
    if (i) out << ',';
    write_csv_field(out, fields[i]);
  }
  out << '\n';
}

void write_results_csv(const std::vector<RunRecord>& records, const std::string& path) {
  std::ostringstream out;
  write_results_csv(records, out);
  write_file_atomically(path, out.str());
}

namespace {

// The typed cells of one results.csv row; errors name "FILE:LINE: column C".
class RowReader {
 public:
  RowReader(const CsvRow& row, const std::map<std::string, size_t>& col, std::string at)
      : row_(row), col_(col), at_(std::move(at)) {}
  const std::string& at() const { return at_; }
  const std::string& cell(const std::string& c) const { return row_.fields[col_.at(c)]; }
  double number(const std::string& c, const std::string& s) const {
    double v = 0;
    if (!parse_double_text(s, v))
      throw InputError(at_ + ": column " + c + ": \"" + s + "\" is not a number");
    if (!std::isfinite(v))
      throw InputError(at_ + ": column " + c + ": \"" + s + "\" is not a finite number");
    return v;
  }
  long integer(const std::string& c, const std::string& s) const {
    long v = 0;
    if (!parse_int_text(s, v))
      throw InputError(at_ + ": column " + c + ": \"" + s + "\" is not an integer");
    return v;
  }
  double share(const std::string& c, const std::string& s) const {
    const double v = number(c, s);
    if (!(v >= 0.0 && v <= 1.0))
      throw InputError(at_ + ": column " + c + ": " + s + " is not a share in [0, 1]");
    return v;
  }

 private:
  const CsvRow& row_;
  const std::map<std::string, size_t>& col_;
  std::string at_;
};

// Column name -> index, checked: no empty or duplicate name, every required column.
std::map<std::string, size_t> csv_columns(const CsvRow& head, const std::string& name) {
  std::map<std::string, size_t> col;
  const std::string at = name + ":" + std::to_string(head.line);
  for (size_t i = 0; i < head.fields.size(); ++i) {
    const std::string& h = head.fields[i];
    if (h.empty()) throw InputError(at + ": empty column name in column " + std::to_string(i + 1));
    if (!col.emplace(h, i).second) throw InputError(at + ": duplicate column \"" + h + "\"");
  }
  for (const char* req : {"job_id", "arch", "lr", "maps", "seed", "epochs_run", "val_accuracy"})
    if (!col.count(req)) throw InputError(at + ": missing column \"" + req + "\"");
  return col;
}

// One cell of a column other than the fixed ones into `r` (metric, extra or param).
void read_cell(RunRecord& r, const std::string& c, const std::string& v, const RowReader& rr,
               const std::set<std::string>& extras) {
  if (c == "val_curve") {
    if (v.empty()) return;
    size_t start = 0;
    while (true) {
      const size_t semi = v.find(';', start);
      r.val_curve.push_back(rr.share(c, v.substr(start, semi - start)));
      if (semi == std::string::npos) break;
      start = semi + 1;
    }
  } else if (starts_with(c, kAccPrefix)) {
    if (!v.empty()) r.accuracy[c.substr(9)] = rr.share(c, v);
  } else if (starts_with(c, kBoundPrefix)) {
    if (!v.empty()) r.bound[c.substr(6)] = rr.share(c, v);
  } else if (starts_with(c, kHistoryPrefix)) {
    if (!v.empty()) r.bound_history[c.substr(14)] = rr.share(c, v);
  } else if (starts_with(c, kCeilingPrefix)) {
    if (!v.empty()) r.ceiling[c.substr(8)] = rr.share(c, v);
  } else if (starts_with(c, kSamplesPrefix)) {
    if (v.empty()) return;
    const long n = rr.integer(c, v);
    if (n < 0) throw InputError(rr.at() + ": column " + c + ": negative sample count");
    r.samples[c.substr(8)] = n;
  } else if (extras.count(c)) {
    if (!v.empty()) r.extras[c] = rr.number(c, v);
  } else if (!v.empty()) {
    r.params[c] = v;  // a grid axis; empty means "not an axis of this run"
  }
}

RunRecord read_row(const RowReader& rr, const std::map<std::string, size_t>& col,
                   const std::set<std::string>& extras) {
  const std::string& at = rr.at();
  RunRecord r;
  r.job_id = rr.cell("job_id");
  for (const auto& [c, i] : col)
    if (c != "job_id" && c != "seed" && c != "epochs_run" && c != "val_accuracy")
      read_cell(r, c, rr.cell(c), rr, extras);
  r.arch = rr.cell("arch");
  check_arch(r.arch, at);
  r.lr = rr.number("lr", rr.cell("lr"));
  if (!(r.lr > 0)) throw InputError(at + ": column lr: must be > 0");
  const long maps = rr.integer("maps", rr.cell("maps"));
  if (maps <= 0 || maps > 1000000) throw InputError(at + ": column maps: not a map count");
  r.maps = static_cast<int>(maps);
  const long seed = rr.integer("seed", rr.cell("seed"));
  if (seed < 0 || seed > 2147483647)
    throw InputError(at + ": column seed: expected an integer in [0, 2147483647]");
  r.seed = static_cast<int>(seed);
  const long epochs = rr.integer("epochs_run", rr.cell("epochs_run"));
  if (epochs < 0 || epochs > 1000000)  // max_epochs' range: an int holds it
    throw InputError(at + ": column epochs_run: expected 0..1000000, got " +
                     std::to_string(epochs));
  r.epochs_run = static_cast<int>(epochs);
  r.val_accuracy = rr.share("val_accuracy", rr.cell("val_accuracy"));
  return r;
}

}  // namespace

std::vector<RunRecord> read_results_csv(std::istream& in, const std::string& name) {
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) throw InputError(name + ": read error");
  const std::vector<CsvRow> rows = split_csv(text, name);
  if (rows.empty()) throw InputError(name + ":1: empty file, expected a header row");
  const CsvRow& head = rows[0];
  const std::map<std::string, size_t> col = csv_columns(head, name);
  const std::set<std::string> extras(extra_metric_names().begin(), extra_metric_names().end());
  if (rows.size() < 2)
    throw InputError(name + ":" + std::to_string(head.line + 1) + ": no result rows");
  std::vector<RunRecord> out;
  std::set<std::string> ids;
  for (size_t ri = 1; ri < rows.size(); ++ri) {
    const CsvRow& row = rows[ri];
    const std::string at = name + ":" + std::to_string(row.line);
    if (row.fields.size() != head.fields.size())
      throw InputError(at + ": " + std::to_string(row.fields.size()) + " fields, the header has " +
                       std::to_string(head.fields.size()));
    const RowReader rr(row, col, at);
    const std::string& id = rr.cell("job_id");
    if (id.empty()) throw InputError(at + ": empty job_id");
    if (!ids.insert(id).second) throw InputError(at + ": job_id " + id + " appears twice");
    out.push_back(read_row(rr, col, extras));
  }
  return out;
}

std::vector<RunRecord> read_results_csv(const std::string& path) {
  std::error_code ec;
  const auto st = std::filesystem::status(path, ec);
  if (std::filesystem::is_directory(st))
    throw InputError(path + ": is a folder, not a results.csv");
  if (std::filesystem::exists(st) && !std::filesystem::is_regular_file(st))
    throw InputError(path + ": not a regular file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path + ": cannot open");
  return read_results_csv(in, path);
}

}  // namespace tom::coord
