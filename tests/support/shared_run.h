// Tool runs that several test processes read: ctest runs every case in its own process, so a
// suite's set-up (a cook, a comparison run) would otherwise run once per case, and two cases
// started together by `ctest -j` would both run it. A shared run is made once per build of
// the tools and kept beside them (TRIAGE_BIN_DIR/shared-runs/NAME-KEY), under a file lock: a
// second process waits for the first and reads its files. A failed run is not kept, so every
// case that needs it runs it again and reports its own failure.
#pragma once

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>

#include "support/tool_run.h"

namespace triage::test {

// The run's exit status and what it printed (kept in DIR/output.txt), and where its files are
// (removed again if it failed).
struct SharedRun : RunResult {
  std::filesystem::path dir;
};

// A file's modification time, for a key: an edited scene file is cooked again.
inline std::string file_stamp(const std::filesystem::path& file) {
  std::error_code ec;
  const auto t = std::filesystem::last_write_time(file, ec);
  return ec ? std::string("-") : std::to_string(t.time_since_epoch().count());
}

// Runs `make(dir)` once for NAME and `key` (anything the result depends on beyond the tools:
// the command lines, a scene's text or its file's file_stamp()). The key also holds the
// modification times of triage-cook and triage-run in TRIAGE_BIN_DIR, so a rebuilt tool runs
// it again.
inline SharedRun shared_run(const std::string& name, const std::string& key,
                            const std::function<RunResult(const std::filesystem::path&)>& make) {
  namespace fs = std::filesystem;
  std::string stamp = key;
  for (const char* tool : {"triage-cook", "triage-run"}) {
    // Appended piece by piece: g++ 12 warns (-Wrestrict, a false positive) on `"|" + std::string`.
    stamp.append("|").append(tool).append("=");
    stamp.append(file_stamp(fs::path(TRIAGE_BIN_DIR) / tool));
  }
  const fs::path root = fs::path(TRIAGE_BIN_DIR) / "shared-runs";
  fs::create_directories(root);
  SharedRun r;
  r.dir = root / (name + "-" + std::to_string(std::hash<std::string>{}(stamp)));
  const int lock = ::open((root / (name + ".lock")).c_str(), O_CREAT | O_RDWR | O_CLOEXEC, 0644);
  if (lock < 0 || ::flock(lock, LOCK_EX) != 0) {
    r.output = "shared_run: cannot lock " + (root / (name + ".lock")).string();
    if (lock >= 0) ::close(lock);
    return r;
  }
  if (fs::exists(r.dir / "done")) {
    r.status = 0;
    r.output = slurp(r.dir / "output.txt");
  } else {
    fs::remove_all(r.dir);  // an earlier process stopped half-way
    fs::create_directories(r.dir);
    static_cast<RunResult&>(r) = make(r.dir);
    if (r.status == 0) {
      std::ofstream(r.dir / "output.txt", std::ios::binary) << r.output;
      std::ofstream(r.dir / "done") << stamp << "\n";
      // Runs of earlier builds of the tools, no longer read.
      for (const auto& e : fs::directory_iterator(root))
        if (const std::string f = e.path().filename().string();
            e.is_directory() && e.path() != r.dir && f.substr(0, f.rfind('-')) == name)
          fs::remove_all(e.path());
    } else {
      fs::remove_all(r.dir);
    }
  }
  ::flock(lock, LOCK_UN);
  ::close(lock);
  return r;
}

}  // namespace triage::test
