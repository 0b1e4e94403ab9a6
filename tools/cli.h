// Shared command-line helpers for the tools: argument reading and error reporting in one
// format, "<tool>: error: <what>: <ErrorName>: <message> (<detail>)", exit status 1.
#pragma once

#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <string>

#include "triage/error.h"
#include "triage/text_parse.h"

namespace triage::cli {

inline int fail(const char* tool, const std::string& what, Error e, const std::string& detail = "") {
  std::fprintf(stderr, "%s: error: %s: %s: %s%s%s%s\n", tool, what.c_str(), error_name(e), error_message(e),
               detail.empty() ? "" : " (", detail.c_str(), detail.empty() ? "" : ")");
  return 1;
}

inline int usage_error(const char* tool, const std::string& msg) {
  std::fprintf(stderr, "%s: error: %s (see %s --help)\n", tool, msg.c_str(), tool);
  return 2;
}

// Whether the command will be able to write an output, checked before any work starts (a cook
// must not run for a minute and then find its depfile's folder missing). A file (`directory`
// false: a pack, a depfile, a CSV) needs its folder to exist and be writable; a folder (an
// output or cache directory, made on demand) needs its nearest existing ancestor to be a
// writable folder. On failure `why` gets the reason; the caller reports FileWriteFailed.
inline bool writable(const std::string& path, bool directory, std::string* why) {
  namespace fs = std::filesystem;
  std::error_code ec;
  fs::path p = fs::absolute(fs::path(path), ec);
  if (ec || path.empty()) {
    *why = "not a path";
    return false;
  }
  if (directory && fs::exists(p, ec)) {
    if (!fs::is_directory(p, ec)) {
      *why = "exists and is not a directory";
      return false;
    }
  } else if (!directory && fs::is_directory(p, ec)) {
    *why = "is a directory";
    return false;
  }
  fs::path dir = p.parent_path();
  if (directory)
    while (!dir.empty() && !fs::exists(dir, ec) && dir != dir.root_path()) dir = dir.parent_path();
  if (directory && fs::exists(p, ec)) dir = p;
  if (!fs::exists(dir, ec)) {
    *why = "its folder " + dir.string() + " does not exist";
    return false;
  }
  if (!fs::is_directory(dir, ec)) {
    *why = dir.string() + " is not a directory";
    return false;
  }
  if (::access(dir.c_str(), W_OK | X_OK) != 0) {
    *why = dir.string() + ": " + std::strerror(errno);
    return false;
  }
  return true;
}

// Numbers from argument text, strictly (triage/text_parse.h).
using text::parse_number;
using text::parse_u64;

}  // namespace triage::cli
