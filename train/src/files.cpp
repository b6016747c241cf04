#include "bipose/train/files.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <csignal>
#include <cstring>
#include <stdexcept>

#include "bipose/train/csv.hpp"

namespace bipose::train {

namespace {

std::string why() { return std::strerror(errno); }

const char* kind_of(mode_t m) {
  if (S_ISDIR(m)) return "a directory";
  if (S_ISCHR(m)) return "a character device";
  if (S_ISBLK(m)) return "a block device";
  if (S_ISFIFO(m)) return "a FIFO";
  if (S_ISSOCK(m)) return "a socket";
  return "not a regular file";
}

std::string dir_of(const std::string& p) {
  const std::size_t s = p.find_last_of('/');
  if (s == std::string::npos) return ".";
  return s == 0 ? "/" : p.substr(0, s);
}

std::string base_of(const std::string& p) {
  const std::size_t s = p.find_last_of('/');
  return s == std::string::npos ? p : p.substr(s + 1);
}

// Follows symbolic links to the path of the file they name (which may not
// exist yet: writing through a dangling link creates its target).
std::string resolve_links(const std::string& path) {
  std::string p = path;
  for (int hops = 0; hops < 40; ++hops) {
    struct stat st;
    if (::lstat(p.c_str(), &st) != 0 || !S_ISLNK(st.st_mode)) return p;
    std::string buf(4096, '\0');
    const ssize_t n = ::readlink(p.c_str(), &buf[0], buf.size());
    if (n < 0) throw std::runtime_error(path + ": cannot read symbolic link (" + why() + ")");
    buf.resize(static_cast<std::size_t>(n));
    p = (buf.empty() || buf[0] == '/') ? buf : dir_of(p) + "/" + buf;
  }
  throw std::runtime_error(path + ": too many levels of symbolic links");
}

std::string tmp_name(const std::string& target) {
  return target + ".tmp." + std::to_string(static_cast<long>(::getpid()));
}

// Writes everything to a new file (O_EXCL: never through a planted link).
bool write_new(const std::string& tmp, const std::string& bytes, mode_t mode, bool& created, std::string& err) {
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
  created = fd >= 0;
  if (fd < 0) {
    err = "cannot create the temporary file " + tmp + " (" + why() + ")";
    return false;
  }
  bool ok = true;
  std::size_t done = 0;
  while (ok && done < bytes.size()) {
    const ssize_t w = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0) {
      err = "write failed (" + (w < 0 ? why() : std::string("no progress")) + ")";
      ok = false;
    } else {
      done += static_cast<std::size_t>(w);
    }
  }
  if (ok && ::fchmod(fd, mode) != 0) {
    err = "cannot set permissions (" + why() + ")";
    ok = false;
  }
  if (ok && ::fsync(fd) != 0) {
    err = "write failed (" + why() + ")";
    ok = false;
  }
  if (::close(fd) != 0 && ok) {
    err = "write failed (" + why() + ")";
    ok = false;
  }
  return ok;
}

// A file-size limit (ulimit -f) delivers SIGXFSZ, whose default action kills
// the process and leaves the temporary behind; ignored, write() fails with
// EFBIG and the temporary is removed like after any other write error.
struct IgnoreSigxfsz {
  struct sigaction old {};
  IgnoreSigxfsz() {
    struct sigaction ign {};
    ign.sa_handler = SIG_IGN;
    sigemptyset(&ign.sa_mask);
    ::sigaction(SIGXFSZ, &ign, &old);
  }
  ~IgnoreSigxfsz() { ::sigaction(SIGXFSZ, &old, nullptr); }
  IgnoreSigxfsz(const IgnoreSigxfsz&) = delete;
  IgnoreSigxfsz& operator=(const IgnoreSigxfsz&) = delete;
};

}  // namespace

std::size_t OutputFiles::add(const std::string& path, const std::string& role) {
  const std::string who = path + " (" + role + ")";
  if (path.empty()) throw std::runtime_error(role + ": empty path");
  if (path.back() == '/') throw std::runtime_error(who + ": names a directory, not a file");
  Out o;
  o.path = path;
  o.role = role;
  o.target = resolve_links(path);
  const std::string shown = o.target == path ? who : who + ", a symbolic link to " + o.target;
  struct stat st;
  if (::stat(o.target.c_str(), &st) == 0) {
    if (!S_ISREG(st.st_mode))
      throw std::runtime_error(shown + ": is " + kind_of(st.st_mode) +
                               "; bipose writes only regular files (it replaces the file it writes)");
    o.exists = true;
    o.dev = st.st_dev;
    o.ino = st.st_ino;
    o.mode = st.st_mode & 07777;
  } else if (errno != ENOENT) {
    throw std::runtime_error(shown + ": " + why());
  }
  const std::string dir = dir_of(o.target);
  struct stat ds;
  if (::stat(dir.c_str(), &ds) != 0)
    throw std::runtime_error(shown + ": directory " + dir + " does not exist (" + why() + ")");
  if (!S_ISDIR(ds.st_mode)) throw std::runtime_error(shown + ": " + dir + " is not a directory");
  if (::access(dir.c_str(), W_OK | X_OK) != 0)
    throw std::runtime_error(shown + ": cannot write in directory " + dir + " (" + why() + ")");
  if (!o.exists) {
    o.dev = ds.st_dev;
    o.ino = ds.st_ino;
    o.name = base_of(o.target);
  }
  for (const Out& e : outs_)
    if (e.exists == o.exists && e.dev == o.dev && e.ino == o.ino && e.name == o.name)
      throw std::runtime_error(who + " and " + e.path + " (" + e.role + ") are the same file");
  outs_.push_back(o);
  return outs_.size() - 1;
}

void OutputFiles::not_input(const std::string& input) const {
  struct stat st;
  if (::stat(input.c_str(), &st) != 0) return;  // the reader reports a missing input
  for (const Out& o : outs_)
    if (o.exists && o.dev == st.st_dev && o.ino == st.st_ino)
      throw std::runtime_error(o.path + " (" + o.role + ") is the input file " + input +
                               "; refusing to overwrite it");
}

void OutputFiles::commit(const std::vector<std::string>& contents) const {
  if (contents.size() != outs_.size()) throw std::logic_error("OutputFiles::commit: one content per output");
  const IgnoreSigxfsz guard;
  std::vector<std::string> tmps;
  auto discard = [&tmps] {
    for (const std::string& t : tmps) ::unlink(t.c_str());
  };
  for (std::size_t i = 0; i < outs_.size(); ++i) {
    const std::string tmp = tmp_name(outs_[i].target);
    std::string err;
    bool created = false;
    if (!write_new(tmp, contents[i], outs_[i].mode, created, err)) {
      if (created) ::unlink(tmp.c_str());
      discard();
      throw std::runtime_error(outs_[i].path + ": " + err + "; nothing was written");
    }
    tmps.push_back(tmp);
  }
  for (std::size_t i = 0; i < outs_.size(); ++i) {
    if (::rename(tmps[i].c_str(), outs_[i].target.c_str()) != 0) {
      const std::string reason = why();
      tmps.erase(tmps.begin(), tmps.begin() + std::ptrdiff_t(i));
      discard();
      std::string done;
      for (std::size_t j = 0; j < i; ++j) done += (j ? ", " : "") + outs_[j].path;
      throw std::runtime_error(outs_[i].path + ": cannot rename the temporary file into place (" + reason + ")" +
                               (i ? "; already replaced: " + done : std::string()));
    }
  }
}

void write_file_atomic(const std::string& path, const std::string& bytes) {
  OutputFiles out;
  out.add(path, "output");
  out.commit({bytes});
}

void write_file_atomic(const std::string& path, const std::vector<std::uint8_t>& bytes) {
  write_file_atomic(path, std::string(bytes.begin(), bytes.end()));
}

std::vector<std::uint8_t> read_file_bytes(const std::string& path, std::size_t max_bytes, const std::string& what) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw InputError(path + ": cannot open " + what + " (" + why() + ")");
  // A directory or a device (/dev/zero never ends, /dev/tty waits) is never
  // an input; pipes are read, bounded.
  struct stat st;
  if (::fstat(fd, &st) == 0 && (S_ISDIR(st.st_mode) || S_ISCHR(st.st_mode) || S_ISBLK(st.st_mode))) {
    ::close(fd);
    throw InputError(path + ": is " + kind_of(st.st_mode) + ", not a " + what);
  }
  std::vector<std::uint8_t> out;
  std::uint8_t buf[65536];
  for (;;) {
    const ssize_t n = ::read(fd, buf, sizeof buf);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      const std::string reason = why();
      ::close(fd);
      throw InputError(path + ": read failed (" + reason + ")");
    }
    if (n == 0) break;
    if (out.size() + static_cast<std::size_t>(n) > max_bytes) {
      ::close(fd);
      throw InputError(path + ": larger than " + std::to_string(max_bytes) + " bytes, the largest " + what +
                       " bipose reads");
    }
    out.insert(out.end(), buf, buf + n);
  }
  ::close(fd);
  return out;
}

}  // namespace bipose::train
