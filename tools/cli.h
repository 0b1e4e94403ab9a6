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
  const fs::path p = fs::absolute(fs::path(path), ec);
  if (ec || path.empty()) return *why = "not a path", false;
  const bool exists = fs::exists(p, ec);
  if (exists && fs::is_directory(p, ec) != directory)
    return *why = directory ? "exists and is not a directory" : "is a directory", false;
  // Where the output is made: a file's folder; a folder itself, or its nearest existing ancestor.
  fs::path dir = directory && exists ? p : p.parent_path();
  while (directory && !fs::exists(dir, ec) && dir != dir.root_path()) dir = dir.parent_path();
  if (!fs::exists(dir, ec)) return *why = "its folder " + dir.string() + " does not exist", false;
  if (!fs::is_directory(dir, ec)) return *why = dir.string() + " is not a directory", false;
  if (::access(dir.c_str(), W_OK | X_OK) != 0)
    return *why = dir.string() + ": " + std::strerror(errno), false;
  return true;
}

// Numbers from argument text, strictly (triage/text_parse.h).
using text::parse_number;
using text::parse_u64;

}  // namespace triage::cli
