// The project's rule that no function in sim/, sps/, coordinator/ or workers/
// runs over 80 lines (issue 13), checked on the source tree. A function is a
// brace block whose enclosing blocks are all namespaces, classes or structs;
// its length counts the lines from its opening to its closing brace. No
// function is exempt: the dashboard's page is an HTML file
// (workers/cli/dashboard/page.html), compiled in at build time.
#include <gtest/gtest.h>

#include <cctype>
#include <filesystem>
#include <regex>
#include <set>
#include <string>
#include <vector>

#include "tests/support/files.h"

namespace {

namespace fs = std::filesystem;

constexpr int kMaxLines = 80;

// The source with comments and the contents of string and character
// literals blanked out (newlines kept, so line numbers stay).
std::string code_only(const std::string& s) {
  std::string out = s;
  size_t i = 0;
  auto blank = [&](size_t from, size_t to) {
    for (size_t k = from; k < to && k < out.size(); ++k)
      if (out[k] != '\n') out[k] = ' ';
  };
  while (i < s.size()) {
    if (s.compare(i, 2, "//") == 0) {
      const size_t e = s.find('\n', i);
      blank(i, e == std::string::npos ? s.size() : e);
      i = e == std::string::npos ? s.size() : e;
    } else if (s.compare(i, 2, "/*") == 0) {
      const size_t e = s.find("*/", i + 2);
      const size_t end = e == std::string::npos ? s.size() : e + 2;
      blank(i, end);
      i = end;
    } else if (s[i] == 'R' && i + 1 < s.size() && s[i + 1] == '"' &&
               (i == 0 ||
                !(std::isalnum(static_cast<unsigned char>(s[i - 1])) || s[i - 1] == '_'))) {
      const size_t open = s.find('(', i + 2);
      const std::string close = ")" + s.substr(i + 2, open - (i + 2)) + "\"";
      const size_t e = s.find(close, open);
      const size_t end = e == std::string::npos ? s.size() : e + close.size();
      blank(i + 1, end);
      i = end;
    } else if (s[i] == '"' || s[i] == '\'') {
      const char q = s[i];
      size_t k = i + 1;
      while (k < s.size() && s[k] != q && s[k] != '\n') k += s[k] == '\\' ? 2 : 1;
      blank(i + 1, k);
      i = k + 1;
    } else {
      ++i;
    }
  }
  return out;
}

struct Long {
  std::string where;  // file:line
  std::string name;
  int lines = 0;
};

// Functions over kMaxLines in one file (path relative to the source root).
std::vector<Long> long_functions(const std::string& rel, const std::string& text) {
  enum Kind { kScope, kFunction, kBlock };
  struct Open {
    Kind kind;
    int line;
    std::string head;
  };
  static const std::regex scope(
      R"((\bnamespace\b|\bextern\s*"|\b(class|struct|union|enum)\b[^()]*$))");
  static const std::regex name(R"(([A-Za-z_][A-Za-z0-9_:~]*)\s*\()");
  const std::string code = code_only(text);
  std::vector<Open> stack;
  std::vector<Long> found;
  size_t head_start = 0;
  int line = 1;
  for (size_t i = 0; i < code.size(); ++i) {
    const char c = code[i];
    if (c == '\n') ++line;
    if (c == ';') head_start = i + 1;
    if (c == '{') {
      const std::string head = code.substr(head_start, i - head_start);
      bool in_scope_only = true;
      for (const Open& o : stack) in_scope_only &= o.kind == kScope;
      Kind k = kBlock;
      if (std::regex_search(head, scope) && head.find('=') == std::string::npos)
        k = kScope;
      else if (in_scope_only)
        k = kFunction;
      stack.push_back({k, line, head});
      head_start = i + 1;
    } else if (c == '}') {
      head_start = i + 1;
      if (stack.empty()) continue;
      const Open o = stack.back();
      stack.pop_back();
      const int n = line - o.line + 1;
      if (o.kind != kFunction || n <= kMaxLines) continue;
      std::smatch m;
      const std::string fn = std::regex_search(o.head, m, name) ? m[1].str() : "?";
      found.push_back({rel + ":" + std::to_string(o.line), rel + ":" + fn, n});
    }
  }
  return found;
}

// The long functions of the tree; `files` gets every file read.
std::vector<Long> scan_tree(std::set<std::string>* files) {
  std::vector<Long> all;
  const fs::path root = TOM_SOURCE_DIR;
  for (const char* dir : {"sim", "sps", "coordinator", "workers"}) {
    for (const auto& e : fs::recursive_directory_iterator(root / dir)) {
      const std::string ext = e.path().extension().string();
      if (ext != ".cc" && ext != ".h") continue;
      const std::string rel = fs::relative(e.path(), root).string();
      files->insert(rel);
      for (Long& l : long_functions(rel, tom::test::slurp(e.path()))) all.push_back(std::move(l));
    }
  }
  return all;
}

TEST(FunctionLength, TheScannerFindsALongFunctionAndIgnoresScopesAndLiterals) {
  std::string body;
  for (int i = 0; i < 85; ++i) body += "  x += " + std::to_string(i) + ";\n";
  const std::string src =
      "namespace a {\nstruct S {\n  int f() {\n" + body +
      "    return 0;\n  }\n};\nconst char* page() { return R\"(\n{\n" + body +
      ")\"; }\nint g() {\n  // }\n  const char* s = \"{\";\n  return 1;\n}\n}\n";
  const auto found = long_functions("t.cc", src);
  ASSERT_EQ(found.size(), 2u);
  EXPECT_EQ(found[0].name, "t.cc:f");
  EXPECT_EQ(found[0].lines, 88);          // lines 3..90
  EXPECT_EQ(found[1].name, "t.cc:page");  // a raw string counts
}

TEST(FunctionLength, NoFunctionInTheLibrariesRunsOverEightyLines) {
  std::string report;
  std::set<std::string> files;
  for (const Long& l : scan_tree(&files))
    report += "  " + l.where + " " + l.name + ": " + std::to_string(l.lines) + " lines\n";
  EXPECT_TRUE(report.empty()) << "functions over " << kMaxLines << " lines:\n" << report;
  // The scan reached the tree: a file of each library folder was read.
  for (const char* f : {"sim/belief.cc", "sps/placement.cc", "coordinator/dispatch.cc",
                        "workers/cli/dashboard/dashboard.cc"})
    EXPECT_EQ(files.count(f), 1u) << f << " was not scanned";
}

}  // namespace
