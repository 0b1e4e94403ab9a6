#include "triage/platform/file.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <csignal>
#include <cstdlib>
#include <cstring>

namespace triage::platform {

namespace {

std::atomic<uint64_t> g_written{0};
#if TRIAGE_TEST_HOOKS
std::atomic<uint64_t> g_fail_after{0};
std::atomic<bool> g_env_read{false};
#endif

// The full-disk test hook (TRIAGE_TEST_HOOKS builds only): writes fail (ENOSPC) once
// TRIAGE_FAIL_WRITE_AFTER bytes have been written in this process; 0 or unset: never.
uint64_t fail_after() {
#if TRIAGE_TEST_HOOKS
  if (!g_env_read.exchange(true)) {
    if (const char* v = std::getenv("TRIAGE_FAIL_WRITE_AFTER")) g_fail_after = std::strtoull(v, nullptr, 10);
  }
  return g_fail_after.load();
#else
  return 0;
#endif
}

// write() of everything, honouring the simulated full disk.
bool write_all(int fd, const uint8_t* p, size_t n, int* err) {
  while (n > 0) {
    size_t chunk = n;
    const uint64_t limit = fail_after();
    if (limit) {
      const uint64_t done = g_written.load();
      if (done >= limit) {
        *err = ENOSPC;
        return false;
      }
      if (chunk > limit - done) chunk = size_t(limit - done);
    }
    const ssize_t w = ::write(fd, p, chunk);
    if (w < 0) {
      if (errno == EINTR) continue;
      *err = errno;
      return false;
    }
    g_written += uint64_t(w);
    p += w;
    n -= size_t(w);
  }
  return true;
}

std::string parent_dir(const std::string& path) {
  const size_t slash = path.find_last_of('/');
  if (slash == std::string::npos) return ".";
  if (slash == 0) return "/";
  return path.substr(0, slash);
}

}  // namespace

Error read_file(const std::string& path, std::vector<uint8_t>& out) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return errno == ENOENT ? Error::FileNotFound : Error::FileReadFailed;
  struct stat st {};
  if (fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd);
    return Error::FileReadFailed;
  }
  out.resize(size_t(st.st_size));
  size_t got = 0;
  while (got < out.size()) {
    const ssize_t r = ::read(fd, out.data() + got, out.size() - got);
    if (r < 0 && errno == EINTR) continue;
    if (r <= 0) {
      ::close(fd);
      return Error::FileReadFailed;
    }
    got += size_t(r);
  }
  ::close(fd);
  return Error::Ok;
}

namespace {
// The temporary being written, for the signal handler (async-signal-safe: a fixed buffer
// and a flag, read by unlink() in the handler).
char g_in_flight[4096];
volatile sig_atomic_t g_have_in_flight = 0;

void remove_in_flight_and_die(int sig) {
  if (g_have_in_flight) ::unlink(g_in_flight);
  ::signal(sig, SIG_DFL);
  ::raise(sig);
}

struct InFlight {
  explicit InFlight(const std::string& tmp) {
    if (tmp.size() < sizeof g_in_flight) {
      std::memcpy(g_in_flight, tmp.c_str(), tmp.size() + 1);
      g_have_in_flight = 1;
    }
  }
  ~InFlight() { g_have_in_flight = 0; }
};
}  // namespace

void remove_temporaries_on_signal() {
  for (int sig : {SIGINT, SIGTERM, SIGHUP}) {
    struct sigaction sa {};
    sa.sa_handler = remove_in_flight_and_die;
    sigemptyset(&sa.sa_mask);
    ::sigaction(sig, &sa, nullptr);
  }
}

Error write_file_atomic(const std::string& path, const void* data, size_t n, std::string* detail) {
  // The temporary lives beside the destination so that rename() stays on one filesystem.
  const std::string tmp = path + ".tmp." + std::to_string(::getpid());
  const InFlight in_flight(tmp);
  auto fail = [&](int err, const char* what) {
    if (detail) *detail = std::string(what) + ": " + std::strerror(err);
    ::unlink(tmp.c_str());
    return Error::FileWriteFailed;
  };
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) {
    if (detail) *detail = std::string("cannot create ") + tmp + ": " + std::strerror(errno);
    return Error::FileWriteFailed;
  }
  int err = 0;
  if (!write_all(fd, static_cast<const uint8_t*>(data), n, &err)) {
    ::close(fd);
    return fail(err, "write");
  }
  if (::fsync(fd) != 0) {
    err = errno;
    ::close(fd);
    return fail(err, "fsync");
  }
  if (::close(fd) != 0) return fail(errno, "close");
  if (::rename(tmp.c_str(), path.c_str()) != 0) return fail(errno, "rename");
  // Make the rename itself durable.
  const int dfd = ::open(parent_dir(path).c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dfd >= 0) {
    ::fsync(dfd);
    ::close(dfd);
  }
  return Error::Ok;
}

FileSource::~FileSource() { close(); }

Error FileSource::open(const std::string& path) {
  close();
  fd_ = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd_ < 0) return errno == ENOENT ? Error::FileNotFound : Error::FileReadFailed;
  struct stat st {};
  if (fstat(fd_, &st) != 0 || !S_ISREG(st.st_mode)) {
    close();
    return Error::FileReadFailed;
  }
  size_ = uint64_t(st.st_size);
  return Error::Ok;
}

void FileSource::close() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
  size_ = 0;
}

Error FileSource::read(uint64_t offset, void* dst, size_t n) {
  if (fd_ < 0 || offset > size_ || n > size_ - offset) return Error::FileReadFailed;
  auto* p = static_cast<uint8_t*>(dst);
  while (n > 0) {
    const ssize_t r = ::pread(fd_, p, n, off_t(offset));
    if (r < 0 && errno == EINTR) continue;
    if (r == 0) return Error::FileTruncated;  // the file is shorter now than when it was opened
    if (r < 0) return Error::FileReadFailed;
    p += r;
    n -= size_t(r);
    offset += uint64_t(r);
  }
  return Error::Ok;
}

bool file_exists(const std::string& path) {
  struct stat st {};
  return ::stat(path.c_str(), &st) == 0;
}

Error make_directories(const std::string& path) {
  if (path.empty()) return Error::InvalidArgument;
  std::string cur;
  size_t i = 0;
  while (i <= path.size()) {
    const size_t slash = path.find('/', i);
    const size_t end = slash == std::string::npos ? path.size() : slash;
    cur = path.substr(0, end);
    if (!cur.empty()) {
      if (::mkdir(cur.c_str(), 0755) != 0 && errno != EEXIST) return Error::FileWriteFailed;
    }
    if (slash == std::string::npos) break;
    i = slash + 1;
  }
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0 || !S_ISDIR(st.st_mode)) return Error::FileWriteFailed;
  return Error::Ok;
}

}  // namespace triage::platform
