// The folders' arrows: every #include of every source file of the tree points along an arrow that
// the table of docs/layout.md allows, every arrow it allows is taken by some include, and the
// table's arrows point one way (no cycle). A file in
// no module, an include that resolves to no file, a table row naming a folder or module that does
// not exist: each is named with its file and line.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "support/source_tree.hpp"

namespace {

namespace fs = std::filesystem;

const fs::path kRoot = BALANCER_SOURCE_DIR;
const char* const kTable = "docs/layout.md";

struct Module {
  std::string name;
  std::vector<std::string> places;  ///< folders (ending in /) or files, from the root
  std::set<std::string> may_include;
  std::set<std::string> generated;  ///< headers its build generates, as they are included
  int line = 0;                     ///< of the table
};

std::vector<std::string> words(const std::string& cell) {
  std::vector<std::string> out;
  std::string w;
  std::istringstream in(cell);
  while (in >> w) {
    w.erase(std::remove(w.begin(), w.end(), '`'), w.end());
    if (!w.empty() && w.back() == ',') w.pop_back();
    if (!w.empty() && w != "-") out.push_back(w);
  }
  return out;
}

std::vector<std::string> cells(const std::string& row) {
  std::vector<std::string> out;
  std::string cell;
  std::istringstream in(row.substr(row.find('|') + 1));
  while (std::getline(in, cell, '|')) out.push_back(cell);
  return out;
}

// The table's rows between its markers: | module | where | may include | generates |.
std::vector<Module> read_table(std::vector<std::string>& problems) {
  std::ifstream in(kRoot / kTable);
  std::vector<Module> out;
  bool inside = false;
  int n = 0;
  for (std::string line; std::getline(in, line);) {
    ++n;
    if (line.find("<!-- arrows -->") != std::string::npos) inside = true;
    if (line.find("<!-- /arrows -->") != std::string::npos) inside = false;
    if (!inside || line.rfind("| ", 0) != 0 || line.find("---") != std::string::npos) continue;
    const std::vector<std::string> c = cells(line);
    if (c.size() < 4) {
      problems.push_back(std::string(kTable) + ":" + std::to_string(n) + ": not 4 columns");
      continue;
    }
    const std::vector<std::string> name = words(c[0]);
    if (name.size() != 1 || name[0] == "module") continue;  // the header row
    Module m{name[0], words(c[1]), {}, {}, n};
    for (const std::string& w : words(c[2])) m.may_include.insert(w);
    for (const std::string& w : words(c[3])) m.generated.insert(w);
    out.push_back(m);
  }
  return out;
}

bool source_file(const std::string& f) {
  static const std::set<std::string> kExtensions = {".cpp", ".hpp", ".h", ".c", ".in"};
  return kExtensions.contains(fs::path(f).extension().string());
}

std::vector<std::string> source_files() {
  std::vector<std::string> out = balancer::test::tree_files(kRoot);
  std::erase_if(out, [](const std::string& f) { return !source_file(f); });
  return out;
}

// The module of a file: the row whose folder or file matches it longest.
const Module* module_of(const std::vector<Module>& table, const std::string& file) {
  const Module* best = nullptr;
  std::size_t best_length = 0;
  for (const Module& m : table) {
    for (const std::string& p : m.places) {
      const bool match = p.ends_with('/') ? file.starts_with(p) : file == p;
      if (match && p.size() > best_length) {
        best = &m;
        best_length = p.size();
      }
    }
  }
  return best;
}

struct Tree {
  std::vector<std::string> files;
  std::map<std::string, std::string> by_include_path;  ///< "balancer/x/y.hpp" -> its file
};

Tree read_tree() {
  Tree t{source_files(), {}};
  for (const std::string& f : t.files) {
    const std::size_t at = f.find("include/");
    if (at != std::string::npos && (at == 0 || f[at - 1] == '/'))
      t.by_include_path[f.substr(at + 8)] = f;
  }
  return t;
}

// What an include names: a file beside the includer, one under its module's folder (the tests'
// "support/..." from any folder of tests/), a public header, or a generated one.
struct Target {
  const Module* module = nullptr;
  bool found = false;
};
Target resolve(const std::vector<Module>& table, const Tree& tree, const std::string& includer,
               const std::string& included) {
  const auto in_tree = [&tree](const std::string& f) {
    return std::binary_search(tree.files.begin(), tree.files.end(), f);
  };
  const std::string beside =
      (fs::path(includer).parent_path() / included).lexically_normal().generic_string();
  if (in_tree(beside)) return {module_of(table, beside), true};
  if (const Module* own = module_of(table, includer)) {
    for (const std::string& p : own->places) {
      const std::string under = (fs::path(p) / included).lexically_normal().generic_string();
      if (p.ends_with('/') && in_tree(under)) return {module_of(table, under), true};
    }
  }
  if (const auto it = tree.by_include_path.find(included); it != tree.by_include_path.end())
    return {module_of(table, it->second), true};
  for (const Module& m : table) {
    if (m.generated.contains(included)) return {&m, true};
  }
  return {};
}

std::string at(const std::string& file, int line) {
  return file + ":" + std::to_string(line);
}

// Quoted includes, and angle-bracket ones of the project's own headers (balancer/...).
const std::regex kInclude(R"re(^\s*#\s*include\s*(?:"([^"]+)"|<(balancer/[^>]+)>))re");

// An arrow "from -> to" that some include takes.
using Arrows = std::set<std::pair<std::string, std::string>>;

void check_includes(const std::vector<Module>& table, const Tree& tree, const std::string& file,
                    Arrows& used, std::vector<std::string>& problems) {
  const Module* from = module_of(table, file);
  if (from == nullptr) {
    problems.push_back(file + ": in no module of " + kTable);
    return;
  }
  std::ifstream in(kRoot / file);
  int n = 0;
  for (std::string line; std::getline(in, line);) {
    ++n;
    std::smatch m;
    if (!std::regex_search(line, m, kInclude)) continue;
    const std::string included = m[1].matched ? m[1].str() : m[2].str();
    const Target to = resolve(table, tree, file, included);
    if (!to.found) {
      problems.push_back(at(file, n) + ": includes \"" + included +
                         "\", which is no file of the tree and no header the table's modules "
                         "generate");
    } else if (to.module == nullptr) {
      problems.push_back(at(file, n) + ": includes \"" + included + "\", in no module of " +
                         kTable);
    } else if (to.module != from && !from->may_include.contains(to.module->name)) {
      problems.push_back(at(file, n) + ": " + from->name + " includes \"" + included + "\" of " +
                         to.module->name + ", an arrow " + kTable + " does not allow");
    } else if (to.module != from) {
      used.insert({from->name, to.module->name});
    }
  }
}

// The table itself: known modules, existing places, and arrows that never lead back.
void check_table(const std::vector<Module>& table, std::vector<std::string>& problems) {
  std::map<std::string, const Module*> by_name;
  for (const Module& m : table) {
    if (!by_name.emplace(m.name, &m).second)
      problems.push_back(at(kTable, m.line) + ": module " + m.name + " twice");
    if (m.places.empty()) problems.push_back(at(kTable, m.line) + ": " + m.name + " is nowhere");
    for (const std::string& p : m.places) {
      if (!fs::exists(kRoot / p))
        problems.push_back(at(kTable, m.line) + ": " + m.name + "'s " + p + " does not exist");
    }
  }
  for (const Module& m : table) {
    for (const std::string& to : m.may_include) {
      if (!by_name.contains(to))
        problems.push_back(at(kTable, m.line) + ": " + m.name + " may include " + to +
                           ", which is no module");
    }
  }
  // Depth-first: a module met again on its own path closes a cycle.
  std::map<std::string, int> state;  // 1 on the path, 2 done
  std::vector<std::string> path;
  auto visit = [&](auto& self, const std::string& name) -> void {
    if (state[name] == 2 || !by_name.contains(name)) return;
    if (state[name] == 1) {
      std::string cycle;
      for (auto it = std::find(path.begin(), path.end(), name); it != path.end(); ++it)
        cycle += *it + " -> ";
      problems.push_back(std::string(kTable) + ": the arrows go round: " + cycle + name);
      return;
    }
    state[name] = 1;
    path.push_back(name);
    for (const std::string& to : by_name[name]->may_include) self(self, to);
    path.pop_back();
    state[name] = 2;
  };
  for (const Module& m : table) visit(visit, m.name);
}

std::string lines(const std::vector<std::string>& problems) {
  std::string out;
  for (const std::string& p : problems) out += p + "\n";
  return out;
}

TEST(Layout, TheTableNamesEveryModuleOnceAndItsArrowsPointOneWay) {
  std::vector<std::string> problems;
  const std::vector<Module> table = read_table(problems);
  ASSERT_GE(table.size(), 15u) << "the table between <!-- arrows --> and <!-- /arrows --> in "
                               << kTable << "\n"
                               << lines(problems);
  check_table(table, problems);
  EXPECT_TRUE(problems.empty()) << lines(problems);
}

TEST(Layout, EveryIncludeIsAnArrowTheTableAllowsAndEveryArrowIsTaken) {
  std::vector<std::string> problems;
  const std::vector<Module> table = read_table(problems);
  const Tree tree = read_tree();
  // The walk found the tree: the loop's own header and the robot file's loader among them.
  ASSERT_GT(tree.files.size(), 200u);
  ASSERT_TRUE(tree.by_include_path.contains("balancer/rt/loop/control_loop.hpp"));
  ASSERT_TRUE(tree.by_include_path.contains("balancer/config/config.hpp"));
  Arrows used;
  for (const std::string& f : tree.files) check_includes(table, tree, f, used, problems);
  // The table allows just what is used: an arrow no include takes is one to take out of it.
  for (const Module& m : table) {
    for (const std::string& to : m.may_include) {
      if (!used.contains({m.name, to}))
        problems.push_back(at(kTable, m.line) + ": " + m.name + " may include " + to +
                           ", but no file of " + m.name + " does: take the arrow out");
    }
  }
  EXPECT_TRUE(problems.empty()) << lines(problems);
}

}  // namespace
