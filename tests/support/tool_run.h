// Running the tools as a user does, for the CLI tests: the exit status and everything printed,
// files read back whole, and a temporary directory removed at the end. The test program
// defines TRIAGE_BIN_DIR (where triage-cook and triage-run are built).
#pragma once

#include <stdlib.h>
#include <sys/wait.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "support/temp_dir.h"

namespace triage::test {

struct RunResult {
  int status = -1;  // the exit status; 128 when killed by a signal
  std::string output;
};

// Runs a shell command line; stderr goes with stdout.
inline RunResult run_command(const std::string& cmd) {
  RunResult r;
  FILE* p = popen((cmd + " 2>&1").c_str(), "r");
  if (!p) return r;
  char buf[4096];
  size_t n;
  while ((n = fread(buf, 1, sizeof buf, p)) > 0) r.output.append(buf, n);
  const int st = pclose(p);
  r.status = WIFEXITED(st) ? WEXITSTATUS(st) : 128;
  return r;
}

// Runs TRIAGE_BIN_DIR/<args> with `env` (VAR=value ..., or env's own -u VAR) set for it.
inline RunResult run(const std::string& args, const std::string& env = "") {
  return run_command((env.empty() ? "" : "env " + env + " ") + std::string(TRIAGE_BIN_DIR) + "/" + args);
}

#ifdef TRIAGE_SHARED_CONTENT_DIR
// The real third-party content the tests read: TRIAGE_CONTENT_DIR, else ../shared/content.
inline std::filesystem::path content_dir() {
  if (const char* env = std::getenv("TRIAGE_CONTENT_DIR")) return env;
  return TRIAGE_SHARED_CONTENT_DIR;
}
#endif

inline std::string slurp(const std::filesystem::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

// Column `name` of a CSV (a header line, then rows), as numbers; empty when there is no such
// column.
inline std::vector<double> csv_column(const std::string& text, const std::string& name) {
  std::istringstream in(text);
  std::string line;
  std::getline(in, line);
  int col = -1, c = 0;
  for (size_t pos = 0;; ++c) {
    const size_t next = line.find(',', pos);
    if (line.substr(pos, next - pos) == name) col = c;
    if (next == std::string::npos) break;
    pos = next + 1;
  }
  std::vector<double> out;
  if (col < 0) return out;
  while (std::getline(in, line)) {
    size_t pos = 0;
    for (int k = 0; k < col; ++k) pos = line.find(',', pos) + 1;
    out.push_back(std::stod(line.substr(pos, line.find(',', pos) - pos)));
  }
  return out;
}

}  // namespace triage::test
