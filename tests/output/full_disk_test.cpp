// Outputs on a full disk (a small tmpfs, where the test may mount one) and under a signal: every
// write says so with the path and the system's reason, exit 2, and leaves nothing behind.
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <thread>

#include <sys/mount.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include "output/atomic_file.hpp"
#include "test_util.hpp"

namespace dsr {
namespace {

namespace fs = std::filesystem;

const std::string kRoom = std::string(DSR_SOURCE_DIR) + "/scenes/default/room.gltf";

std::string slurp(const fs::path &file) {
  std::ifstream in(file);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// The files in `dir`, hidden ones too.
std::vector<std::string> listing(const fs::path &dir) {
  std::vector<std::string> names;
  for (const auto &e : fs::directory_iterator(dir))
    names.push_back(e.path().filename().string());
  return names;
}

struct SmallDisk {
  fs::path dir;
  bool mounted = false;
  explicit SmallDisk(const std::string &name) : dir(test::temp_dir("full_disk") / name) {
    fs::create_directories(dir);
    mounted = ::mount("tmpfs", dir.c_str(), "tmpfs", 0, "size=64k") == 0;
  }
  ~SmallDisk() {
    if (mounted) ::umount(dir.c_str());
  }
};

TEST(FullDisk, EveryOutputSaysSoAndLeavesNothing) {
  SmallDisk disk("outputs");
  if (!disk.mounted) GTEST_SKIP() << "cannot mount a tmpfs here (needs root in a mount namespace)";
  { // Fill it: nothing is left for any output's data.
    std::FILE *filler = std::fopen((disk.dir / "filler").c_str(), "wb");
    ASSERT_NE(filler, nullptr);
    const std::string block(1024, 'x');
    while (std::fwrite(block.data(), 1, block.size(), filler) == block.size() && std::fflush(filler) == 0) {
    }
    std::fclose(filler);
  }
  const fs::path ok = test::temp_dir("full_disk") / "ok.exr", err = test::temp_dir("full_disk") / "err.txt";
  for (const std::string &output :
       {"--png " + (disk.dir / "preview.png").string(), "--stats " + (disk.dir / "stats.json").string(),
        "-o " + (disk.dir / "image.exr").string() + " --aov all"}) {
    SCOPED_TRACE(output);
    const std::string o = output.rfind("-o ", 0) == 0 ? "" : " -o " + ok.string();
    const int rc = std::system((std::string(DSR_CLI) + " render " + kRoom + " --camera view --width 160 --height 120" +
                                o + " " + output + " 2> " + err.string())
                                   .c_str());
    EXPECT_EQ(WEXITSTATUS(rc), 2) << slurp(err);
    EXPECT_NE(slurp(err).find("No space left on device"), std::string::npos) << slurp(err);
    EXPECT_NE(slurp(err).find(disk.dir.string()), std::string::npos) << slurp(err);
    EXPECT_EQ(listing(disk.dir), std::vector<std::string>{"filler"}); // no output, no temporary
  }
  // compare's heat map and report likewise.
  for (const std::string &output :
       {"--heatmap " + (disk.dir / "heat.png").string(), "--report " + (disk.dir / "report.json").string()}) {
    SCOPED_TRACE(output);
    const int rc = std::system((std::string(DSR_CLI) + " compare " + ok.string() + " " + ok.string() + " " + output +
                                " > /dev/null 2> " + err.string())
                                   .c_str());
    EXPECT_EQ(WEXITSTATUS(rc), 2) << slurp(err);
    EXPECT_NE(slurp(err).find("No space left on device"), std::string::npos) << slurp(err);
    EXPECT_EQ(listing(disk.dir), std::vector<std::string>{"filler"});
  }
}

// SIGTERM in the middle of a large write: exit 128 + 15 and no temporary left.
TEST(Signals, ATerminatedWriteRemovesItsTemporary) {
  const fs::path dir = test::temp_dir("full_disk") / "signal";
  fs::create_directories(dir);
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    ::execl(DSR_CLI, DSR_CLI, "render", kRoom.c_str(), "--camera", "view", "--width", "4096", "--height", "4096",
            "--aov", "all", "--shadows", "none", "-o", (dir / "big.exr").c_str(), static_cast<char *>(nullptr));
    ::_exit(127);
  }
  // Wait for the temporary to appear (the write has begun), then terminate.
  bool writing = false;
  for (int i = 0; i < 6000 && !writing; ++i) {
    for (const std::string &name : listing(dir))
      writing = writing || name.find(".tmp.") != std::string::npos;
    if (!writing) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ASSERT_TRUE(writing) << "the render never began writing";
  ::kill(child, SIGTERM);
  int status = 0;
  ::waitpid(child, &status, 0);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 128 + SIGTERM);
  EXPECT_TRUE(listing(dir).empty()) << listing(dir).front();
}

// Two threads of one process writing one output at once (a batch's jobs share the process, and
// temporaries named by PID once collided, corrupting 4 runs in 5): each write has its own
// temporary, so the file left is one of the two texts, whole, and no temporary remains.
TEST(Outputs, ConcurrentWritersOfOneFileLeaveOneWholeFile) {
  const fs::path dir = test::temp_dir("full_disk") / "concurrent";
  fs::create_directories(dir);
  const fs::path file = dir / "same.json";
  const std::string a(4 << 20, 'a'), b(4 << 20, 'b');
  for (int round = 0; round < 5; ++round) {
    std::thread first([&] { write_text_atomically(file, a); });
    std::thread second([&] { write_text_atomically(file, b); });
    first.join();
    second.join();
    const std::string left = slurp(file);
    EXPECT_TRUE(left == a + "\n" || left == b + "\n") << "round " << round << ": " << left.size() << " bytes";
    EXPECT_EQ(listing(dir), std::vector<std::string>{"same.json"}) << "round " << round;
  }
}

std::string output_of(const std::string &command) {
  const fs::path out = test::temp_dir("full_disk") / "progress.txt";
  EXPECT_EQ(std::system((command + " > " + out.string() + " 2>&1").c_str()), 0) << command;
  return slurp(out);
}

// A long render shows a progress bar on a terminal (script(1) gives it one), nothing when stderr
// is a file or with --quiet. DSR_PROGRESS_DELAY_MS=0 shows it at once, for the test's speed.
TEST(Progress, ABarOnATerminalOnly) {
  if (output_of("(script -qec 'test -t 2 && echo dsr-has-a-tty' /dev/null || true)").find("dsr-has-a-tty") ==
      std::string::npos)
    GTEST_SKIP() << "script(1) cannot make a pseudo-terminal here (no /dev/pts)";
  const std::string render = "DSR_PROGRESS_DELAY_MS=0 " + std::string(DSR_CLI) + " render " + kRoom +
                             " --camera view --width 32 --height 24 --spp 16 -o " +
                             (test::temp_dir("full_disk") / "p.exr").string();
  const std::string on_terminal = output_of("script -qec '" + render + "' /dev/null");
  EXPECT_NE(on_terminal.find("samples 16/16"), std::string::npos) << on_terminal;
  // A one-sample render with many lights: the bar moves with the shaded tiles.
  const std::string one_sample = "DSR_PROGRESS_DELAY_MS=0 " + std::string(DSR_CLI) + " render " + kRoom +
                                 " --camera view --width 1920 --height 1080 --shadows none -o " +
                                 (test::temp_dir("full_disk") / "q.exr").string();
  const std::string tiles = output_of("script -qec '" + one_sample + "' /dev/null");
  EXPECT_NE(tiles.find("samples 1/1"), std::string::npos) << tiles;
  EXPECT_EQ(output_of(render).find("samples"), std::string::npos);
  EXPECT_EQ(output_of("script -qec '" + render + " --quiet' /dev/null").find("samples"), std::string::npos);
}

} // namespace
} // namespace dsr
