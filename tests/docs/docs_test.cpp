// The documentation cannot drift from the program: docs/cli.md lists exactly the options of each
// command's --help; every C++ and CMake block of the docs is a part of a file of docs/examples
// (which the build compiles and runs); every shell block of the README and docs/ runs and exits 0
// (unless the line before it says `<!-- not run: why -->`); every `docs/design.md §N` cited in
// the code names a section that exists.
#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "test_util.hpp"

namespace dsr {
namespace {

namespace fs = std::filesystem;
const fs::path kSource = DSR_SOURCE_DIR;

std::string read_text(const fs::path &file) {
  std::ifstream in(file);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::vector<std::string> lines_of(const std::string &text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);)
    lines.push_back(line);
  return lines;
}

struct CodeBlock {
  std::string language; // the info string's first word
  std::string argument; // its second word: the file a json block is written to
  std::string text;
  int line = 0;         // of the opening fence
  bool not_run = false; // the line before the fence is <!-- not run: ... -->
};

std::vector<CodeBlock> code_blocks(const fs::path &markdown) {
  const std::vector<std::string> lines = lines_of(read_text(markdown));
  std::vector<CodeBlock> blocks;
  for (size_t i = 0; i < lines.size(); ++i) {
    if (lines[i].rfind("```", 0) != 0) continue;
    CodeBlock block;
    std::istringstream info(lines[i].substr(3));
    info >> block.language >> block.argument;
    block.line = int(i) + 1;
    block.not_run = i > 0 && lines[i - 1].rfind("<!-- not run:", 0) == 0;
    for (++i; i < lines.size() && lines[i].rfind("```", 0) != 0; ++i)
      block.text += lines[i] + "\n";
    blocks.push_back(block);
  }
  return blocks;
}

std::vector<fs::path> user_docs() {
  std::vector<fs::path> files = {kSource / "README.md", kSource / "CONTRIBUTING.md"};
  for (const auto &entry : fs::directory_iterator(kSource / "docs"))
    if (entry.path().extension() == ".md") files.push_back(entry.path());
  std::sort(files.begin(), files.end());
  return files;
}

std::string run_and_capture(const std::string &command, int *status) {
  std::string out;
  FILE *pipe = ::popen(command.c_str(), "r");
  if (!pipe) return out;
  std::array<char, 4096> buffer;
  while (size_t n = std::fread(buffer.data(), 1, buffer.size(), pipe))
    out.append(buffer.data(), n);
  *status = ::pclose(pipe);
  return out;
}

// The long options (and -o) a --help text lists, --help itself left out.
std::set<std::string> options_in_help(const std::string &help) {
  std::set<std::string> options;
  const std::regex option(R"((?:^|[ ,])(-o|--[a-z][a-z0-9-]*))");
  for (const std::string &line : lines_of(help)) {
    if (line.find_first_not_of(' ') == std::string::npos || line[line.find_first_not_of(' ')] != '-') continue;
    const std::string head = line.substr(0, line.find("  ", line.find_first_not_of(' ')));
    for (std::sregex_iterator m(head.begin(), head.end(), option), end; m != end; ++m)
      if ((*m)[1] != "--help") options.insert((*m)[1]);
  }
  return options;
}

// The options in the first column of the tables of section `## dsr <command>` of docs/cli.md.
std::set<std::string> options_in_cli_doc(const std::string &command) {
  std::set<std::string> options;
  bool in_section = false;
  const std::regex option(R"((?:^|[` ])(-o|--[a-z][a-z0-9-]*))");
  for (const std::string &line : lines_of(read_text(kSource / "docs/cli.md"))) {
    if (line.rfind("## ", 0) == 0) in_section = line == "## dsr " + command;
    if (!in_section || line.rfind("| `", 0) != 0) continue;
    const std::string cell = line.substr(1, line.find(" |", 1));
    for (std::sregex_iterator m(cell.begin(), cell.end(), option), end; m != end; ++m)
      options.insert((*m)[1]);
  }
  return options;
}

TEST(Docs, CliReferenceListsExactlyTheOptionsOfEachCommand) {
  for (const std::string command : {"render", "info", "validate", "compare", "batch", "post"}) {
    SCOPED_TRACE(command);
    int status = -1;
    const std::set<std::string> help =
        options_in_help(run_and_capture(std::string(DSR_CLI) + " " + command + " --help", &status));
    ASSERT_EQ(status, 0);
    ASSERT_GT(help.size(), 2u);
    const std::set<std::string> documented = options_in_cli_doc(command);
    for (const std::string &o : help)
      EXPECT_TRUE(documented.count(o)) << o << " is in --help but not in docs/cli.md";
    for (const std::string &o : documented)
      EXPECT_TRUE(help.count(o)) << o << " is in docs/cli.md but not in --help";
  }
}

TEST(Docs, TheCheckSeesAMissingOption) {
  EXPECT_EQ(options_in_help("  -o,--output TEXT REQUIRED   x\n  --half   y\n  -h,--help  z\n"),
            (std::set<std::string>{"-o", "--output", "--half"}));
  EXPECT_TRUE(options_in_cli_doc("no-such-command").empty());
  EXPECT_TRUE(options_in_cli_doc("render").count("--width"));
  EXPECT_FALSE(options_in_cli_doc("render").count("--report")); // validate's, not render's
}

TEST(Docs, EveryCppAndCmakeBlockIsPartOfACompiledExample) {
  std::map<fs::path, std::string> examples;
  for (const auto &entry : fs::directory_iterator(kSource / "docs/examples"))
    examples[entry.path()] = read_text(entry.path());
  int checked = 0;
  for (const fs::path &doc : user_docs())
    for (const CodeBlock &block : code_blocks(doc)) {
      if (block.language != "cpp" && block.language != "cmake") continue;
      bool found = false;
      for (const auto &[file, text] : examples)
        found = found || text.find(block.text) != std::string::npos;
      EXPECT_TRUE(found) << doc.filename() << ":" << block.line << " is not part of any file of docs/examples/";
      ++checked;
    }
  EXPECT_GE(checked, 3);
}

// Runs the shell blocks of one document in order, in a fresh folder that holds the repository's
// scenes and test data and a build/ with dsr, writing each `json FILE` block to FILE first.
void run_shell_blocks(const fs::path &doc) {
  const fs::path dir = test::temp_dir("docs_" + doc.stem().string());
  fs::remove_all(dir);
  fs::create_directories(dir / "build");
  for (const char *name : {"scenes", "tests", "docs"})
    fs::create_directory_symlink(kSource / name, dir / name);
  fs::create_symlink(DSR_CLI, dir / "build/dsr");
  fs::create_symlink(DSR_GEN, dir / "build/dsr-gen");
  int ran = 0;
  for (const CodeBlock &block : code_blocks(doc)) {
    if (block.language == "json" && !block.argument.empty()) {
      std::ofstream(dir / block.argument) << block.text;
      continue;
    }
    if (block.language != "sh" || block.not_run) continue;
    SCOPED_TRACE(doc.filename().string() + ":" + std::to_string(block.line));
    const fs::path script = dir / ("block_" + std::to_string(block.line) + ".sh");
    std::ofstream(script) << "set -euo pipefail\ncd '" << dir.string() << "'\nexport PATH='" << (dir / "build").string()
                          << "':$PATH\n"
                          << block.text;
    int status = -1;
    const std::string output = run_and_capture("bash '" + script.string() + "' 2>&1", &status);
    EXPECT_EQ(status, 0) << block.text << "\n" << output;
    ++ran;
  }
  testing::Test::RecordProperty("shell_blocks_run", ran);
}

class DocShellExamples : public testing::TestWithParam<std::string> {};

TEST_P(DocShellExamples, Run) { run_shell_blocks(kSource / GetParam()); }

INSTANTIATE_TEST_SUITE_P(Docs, DocShellExamples,
                         testing::Values("README.md", "CONTRIBUTING.md", "docs/cli.md", "docs/library.md",
                                         "docs/accuracy.md", "docs/formats.md", "docs/design.md"),
                         [](const auto &info) {
                           std::string name = fs::path(info.param).stem().string();
                           std::erase(name, '.');
                           return name;
                         });

// CONTRIBUTING.md's commit convention, as tools/hooks/commit-msg enforces it.
TEST(Docs, CommitHookRefusesWhatTheConventionForbids) {
  const auto hook_accepts = [](const std::string &message) {
    const fs::path file = test::temp_dir("commit_msg") / "message";
    std::ofstream(file) << message;
    int status = -1;
    run_and_capture((kSource / "tools/hooks/commit-msg").string() + " '" + file.string() + "' 2>&1", &status);
    return status == 0;
  };
  EXPECT_TRUE(hook_accepts("Cull lights per tile row\n\nBody with the numbers.\n"));
  EXPECT_TRUE(hook_accepts(std::string(72, 'x') + "\n"));
  EXPECT_FALSE(hook_accepts(std::string(73, 'x') + "\n"));
  EXPECT_FALSE(hook_accepts("Subject\nno blank line before the body\n"));
  EXPECT_FALSE(hook_accepts("\n\nBody without a subject\n"));
}

TEST(Docs, EveryDesignCitationNamesASection) {
  std::set<std::string> sections;
  const std::regex heading(R"(^## ([0-9]+)\. )");
  for (const std::string &line : lines_of(read_text(kSource / "docs/design.md"))) {
    std::smatch m;
    if (std::regex_search(line, m, heading)) sections.insert(m[1]);
  }
  ASSERT_GE(sections.size(), 8u);
  const std::regex citation(R"(docs/design\.md(?:'s)? §([0-9]+))");
  int citations = 0;
  for (const char *folder : {"src", "include", "tests", "bench", "docs", "fuzz", "tools"})
    for (const auto &entry : fs::recursive_directory_iterator(kSource / folder)) {
      if (!entry.is_regular_file() || entry.path().string().find("/data/") != std::string::npos) continue;
      const std::string text = read_text(entry.path());
      for (std::sregex_iterator m(text.begin(), text.end(), citation), end; m != end; ++m) {
        EXPECT_TRUE(sections.count((*m)[1])) << entry.path() << " cites docs/design.md §" << (*m)[1];
        ++citations;
      }
    }
  EXPECT_GE(citations, 20);
}

} // namespace
} // namespace dsr
