// Option helpers shared by the orchestrator's commands (declared in cli.h).
#include <algorithm>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <optional>
#include <vector>

#include "sim/base/error.h"
#include "workers/cli/cli.h"
#include "workers/dds/dds.h"
#include "workers/dds/dds_config.h"

namespace tom::workers {

std::string dds_config(const std::string& choice) {
  if (choice == "auto") return std::getenv("CYCLONEDDS_URI") ? std::string() : dds::local_config();
  if (choice.empty()) return {};
  if (choice == "local") return dds::local_config();
  if (!std::filesystem::exists(choice))
    throw InputError("--dds-config: no such file '" + choice + "'");
  std::error_code ec;
  if (!std::filesystem::is_regular_file(choice, ec))
    throw InputError("--dds-config '" + choice + "': not a regular file");
  // Cyclone's own parser would fail later, at the first participant, with
  // a line of its log and a bare error code.
  std::ifstream in(choice, std::ios::binary);
  if (!in) throw InputError("--dds-config '" + choice + "': cannot read: " + std::strerror(errno));
  std::string head(3, '\0');
  in.read(head.data(), 3);
  if (head != "\xEF\xBB\xBF") {  // else skip the UTF-8 byte-order mark
    in.clear();
    in.seekg(0);
  }
  char c = 0;
  while (in.get(c) && std::isspace(static_cast<unsigned char>(c))) {
  }
  if (!in || c != '<')
    throw InputError("--dds-config '" + choice + "': not a Cyclone XML configuration (" +
                     "it does not start with '<')");
  return dds::config_file(choice);
}

void check_domain(long domain) {
  if (domain < 0 || domain > static_cast<long>(dds::kMaxDomain))
    throw InputError("--domain must be in 0.." + std::to_string(dds::kMaxDomain) + " (got " +
                     std::to_string(domain) + ")");
}

void check_number_options(CLI::App& app) {
  // CLI11 converts unsigned text with strtoull in base 0, so "010" would be
  // octal 8: plain decimal digits only, no leading zero. (A CLI11 validator
  // answers "" for a valid text: its contract, not this project's style.)
  static const CLI::Validator unsigned_text(
      [](std::string& text) -> std::string {
        uint64_t v = 0;
        const char* end = text.data() + text.size();
        const auto [p, ec] = std::from_chars(text.data(), end, v);
        if (text.empty() || ec != std::errc() || p != end || (text.size() > 1 && text[0] == '0'))
          return "expected a non-negative integer in decimal digits, got '" + text + "'";
        return "";
      },
      "");
  static const CLI::Validator finite_text(
      [](std::string& text) -> std::string {
        char* end = nullptr;
        const double v = std::strtod(text.c_str(), &end);
        if (text.empty() || *end != '\0') return "expected a number, got '" + text + "'";
        if (!std::isfinite(v)) return "expected a finite number, got '" + text + "'";
        return "";
      },
      "");
  for (CLI::Option* o : app.get_options()) {
    // The type name is followed by the descriptions of other validators
    // ("FLOAT:FLOAT in [...]"): the type is what comes before the first ':'.
    const std::string full = o->get_type_name();
    const std::string type = full.substr(0, full.find(':'));
    if (type == "UINT") o->check(unsigned_text);
    if (type == "FLOAT") o->check(finite_text);
  }
  for (CLI::App* sub : app.get_subcommands(std::function<bool(CLI::App*)>()))
    check_number_options(*sub);
}

namespace {

// nullopt if every item of a `delim`-separated list is non-empty; otherwise
// what is empty.
std::optional<std::string> empty_item_problem(std::string value, char delim) {
  // CLI11 also reads "[5,6]" as a list, and drops its empty items too.
  if (value.size() >= 2 && value.front() == '[' && value.back() == ']')
    value = value.substr(1, value.size() - 2);
  if (value.empty()) return "an empty list";
  const std::string d(1, delim);
  if (value.front() == delim || value.back() == delim || value.find(d + d) != std::string::npos)
    return "an empty item in the list (two '" + d + "' in a row, or one at an end)";
  return std::nullopt;
}

}  // namespace

void check_list_items(CLI::App& app, int argc, const char* const* argv) {
  for (int i = 1; i < argc; ++i)  // help first, whatever else the line holds
    if (std::strcmp(argv[i], "-h") == 0 || std::strcmp(argv[i], "--help") == 0) return;
  auto find_sub = [](CLI::App* a, const std::string& name) -> CLI::App* {
    for (CLI::App* sub : a->get_subcommands(std::function<bool(CLI::App*)>()))
      if (sub->check_name(name)) return sub;
    return nullptr;
  };
  CLI::App* cur = &app;
  std::string path;  // "plan", "report", ...: where the option was given
  for (int i = 1; i < argc; ++i) {
    const std::string tok = argv[i];
    if (tok.size() < 2 || tok[0] != '-') {
      if (CLI::App* sub = find_sub(cur, tok)) {
        cur = sub;
        path += (path.empty() ? "" : " ") + tok;
      }
      continue;
    }
    const auto eq = tok.find('=');
    const std::string name = tok.substr(0, eq);
    const CLI::Option* o = cur->get_option_no_throw(name);
    if (!o || o->get_type_size_max() == 0) continue;  // unknown (CLI11 says so) or a flag
    // Every value the option takes: after '=' or the next token, then (a
    // list option) the tokens that follow up to the next option.
    std::vector<std::string> values;
    if (eq != std::string::npos) values.push_back(tok.substr(eq + 1));
    const int most = std::max(1, o->get_items_expected_max());
    for (int k = static_cast<int>(values.size()); k < most && i + 1 < argc; ++k) {
      const std::string next = argv[i + 1];
      const bool number = next.size() > 1 && next[0] == '-' && std::isdigit(next[1]);
      if (k > 0 && (next.empty() || (next[0] == '-' && !number) || find_sub(cur, next))) break;
      values.push_back(next);
      ++i;
    }
    if (o->get_delimiter() == '\0') continue;
    for (const std::string& v : values) {
      if (const auto why = empty_item_problem(v, o->get_delimiter()))
        throw InputError(path + (path.empty() ? "" : " ") + name + " '" + v + "': " + *why);
    }
  }
}

void check_writable(const std::string& path, bool by_rename) {
  if (path.empty()) throw InputError("output path is empty; give a file name");
  std::error_code ec;
  const auto st = std::filesystem::status(path, ec);
  if (std::filesystem::is_directory(st))
    throw InputError("output '" + path + "' is a folder; give a file name");
  if (by_rename && std::filesystem::exists(st) && !std::filesystem::is_regular_file(st))
    throw InputError("output '" + path + "' is not a regular file; give a file name");
  // A device written in place: no probe file beside it (that would be in /dev).
  if (std::filesystem::exists(st) && !std::filesystem::is_regular_file(st)) return;
  const std::string probe = path + ".probe";
  std::FILE* f = std::fopen(probe.c_str(), "wb");
  if (!f) {
    if (errno == ENOSPC || errno == EDQUOT || errno == EIO)
      throw IoError("output '" + path + "' cannot be written: " + std::strerror(errno));
    throw InputError("output '" + path + "' is not writable: " + std::strerror(errno));
  }
  std::fclose(f);
  std::remove(probe.c_str());
}

void make_folder(const std::string& path, const std::string& what) {
  std::error_code ec;
  std::filesystem::create_directories(path, ec);
  // A full or failing disk is no fault of the path given (exit 1, not 2).
  if (ec == std::errc::no_space_on_device || ec == std::errc::io_error ||
      (ec && ec.value() == EDQUOT &&
       (ec.category() == std::generic_category() || ec.category() == std::system_category())))
    throw IoError(what + " '" + path + "': cannot create the folder: " + ec.message());
  if (ec || !std::filesystem::is_directory(path))
    throw InputError(what + " '" + path + "': cannot create the folder" +
                     (ec ? ": " + ec.message() : ": a file of that name is in the way"));
}

}  // namespace tom::workers
