// dsr compare --html: the page opens in headless Chromium with no error in its console, shows the
// numbers of the JSON report, and its wipe, flip, zoom and pixel read-out work (the page's own
// "#selftest", which drives them and logs what they showed).
#include <cstdlib>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "test_util.hpp"

namespace dsr {
namespace {

namespace fs = std::filesystem;

std::string slurp(const fs::path &file) {
  std::ifstream in(file, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

constexpr const char *kChromium = "/usr/bin/chromium"; // Debian's chromium (tools/install-deps.sh)

TEST(HtmlReport, OpensInChromiumAndShowsTheReportsNumbers) {
  if (!fs::exists(kChromium)) GTEST_SKIP() << "no " << kChromium << " (Debian package chromium)";
  const fs::path dir = test::temp_dir("html_report");
  const std::string room = std::string(DSR_SOURCE_DIR) + "/scenes/default/room.gltf";
  const std::string cli = DSR_CLI;
  for (const std::string shadows : {"raytraced", "none"})
    ASSERT_EQ(std::system((cli + " render " + room + " --camera view --width 48 --height 32 --aov id,Z --shadows " +
                           shadows + " -o " + (dir / (shadows + ".exr")).string() + " 2> /dev/null")
                              .c_str()),
              0);
  const fs::path html = dir / "report.html", json = dir / "report.json", out = dir / "stdout.txt";
  const int rc = std::system((cli + " compare " + (dir / "none.exr").string() + " " + (dir / "raytraced.exr").string() +
                              " --max-abs 0.01 --ignore-edges --html " + html.string() + " --report " + json.string() +
                              " > " + out.string())
                                 .c_str());
  ASSERT_EQ(WEXITSTATUS(rc), 1); // the shadows differ
  const std::string printed = slurp(out);
  const nlohmann::json report = nlohmann::json::parse(slurp(json));

  const fs::path dom = dir / "dom.html", log = dir / "chromium.log";
  const std::string browser = std::string(kChromium) +
                              " --headless --no-sandbox --disable-gpu --disable-quic --no-first-run "
                              "--disable-background-networking --disable-component-update --disable-sync "
                              "--user-data-dir=" +
                              (dir / "profile").string() + " --enable-logging=stderr --v=0 --dump-dom 'file://" +
                              html.string() + "#selftest' > " + dom.string() + " 2> " + log.string();
  ASSERT_EQ(std::system(browser.c_str()), 0) << slurp(log);

  // The console: the page's two lines and nothing else (an exception would be an "Uncaught" line).
  std::vector<std::string> console;
  std::istringstream lines(slurp(log));
  for (std::string line; std::getline(lines, line);)
    if (line.find(":CONSOLE") != std::string::npos) console.push_back(line);
  ASSERT_EQ(console.size(), 2u) << slurp(log);
  EXPECT_NE(console[0].find("\"dsr-report-ready\""), std::string::npos) << console[0];
  EXPECT_NE(console[1].find("dsr-selftest-ok pixel"), std::string::npos) << console[1];

  // The page shows what the report says.
  const std::string page = slurp(dom);
  EXPECT_NE(page.find("data-ready=\"1\""), std::string::npos);
  std::string verdict = printed.substr(printed.rfind("FAILED"));
  verdict = verdict.substr(0, verdict.find('\n'));
  EXPECT_NE(page.find("<h1 id=\"verdict\" class=\"failed\">" + verdict + "</h1>"), std::string::npos) << verdict;
  for (const auto &check : report["checks"]) {
    EXPECT_NE(page.find("<td>" + check["tolerance"].get<std::string>() + "</td>"), std::string::npos);
    EXPECT_NE(page.find("<td>" + check["detail"].get<std::string>() + "</td>"), std::string::npos) << check.dump();
  }
  for (const auto &channel : report["channels"])
    EXPECT_NE(page.find("<td>" + channel["name"].get<std::string>() + "</td><td>" +
                        std::to_string(channel["compared"].get<uint64_t>()) + "</td>"),
              std::string::npos)
        << channel.dump();
  ASSERT_GT(report["materials"].size(), 1u);
  size_t rows = 0;
  const size_t table = page.find("id=\"materials\"");
  const std::string materials = page.substr(table, page.find("</table>", table) - table);
  for (size_t at = materials.find("<tr><td>"); at != std::string::npos; at = materials.find("<tr><td>", at + 1))
    ++rows;
  EXPECT_EQ(rows, report["materials"].size());
  // The pixel read-out names the worst pixel of the report.
  const auto at = report["pixel_error"]["max_abs_at"];
  EXPECT_NE(console[1].find("pixel " + std::to_string(at[0].get<int>()) + "," + std::to_string(at[1].get<int>())),
            std::string::npos)
      << console[1];
}

} // namespace
} // namespace dsr
