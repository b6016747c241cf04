#include "bipose/train/files.hpp"

#include <dirent.h>
#include <fcntl.h>
#include <limits.h>
#include <pthread.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <sstream>
#include <stdexcept>

#include "bipose/train/csv.hpp"

namespace bipose::train {

namespace {

std::string why() { return std::strerror(errno); }

// ---- cleanup on a catchable termination signal -------------------------
//
// Fixed slots, so the handler reads nothing the heap owns. A slot is free (0),
// being filled (1), registered (2) or claimed by the handler (3); the handler
// claims a slot before reading its path, and the owner frees a slot only by
// taking it from 2 to 0, so a path is never rewritten under the handler.
constexpr int kTermSignals[] = {SIGHUP,  SIGINT,    SIGQUIT, SIGTERM, SIGPIPE, SIGALRM,
                                SIGUSR1, SIGUSR2,   SIGXCPU, SIGVTALRM, SIGPROF, SIGPWR};
constexpr int kCleanupSlots = 160;  // > 99 demonstrations + their folders
struct CleanupSlot {
  std::atomic<int> state{0};
  bool dir = false;  // rmdir (only while empty) instead of unlink
  char path[PATH_MAX];
};
CleanupSlot g_slots[kCleanupSlots];

sigset_t term_set() {
  sigset_t set;
  sigemptyset(&set);
  for (int sig : kTermSignals) sigaddset(&set, sig);
  return set;
}

extern "C" void cleanup_and_reraise(int sig) {
  bool mine[kCleanupSlots] = {};
  for (int i = 0; i < kCleanupSlots; ++i) {
    int expected = 2;
    mine[i] = g_slots[i].state.compare_exchange_strong(expected, 3);
  }
  for (int i = 0; i < kCleanupSlots; ++i)
    if (mine[i] && !g_slots[i].dir) ::unlink(g_slots[i].path);
  // Folders after the files they hold; a parent empties when its child goes.
  for (int pass = 0; pass < kCleanupSlots; ++pass) {
    bool progress = false;
    for (int i = 0; i < kCleanupSlots; ++i)
      if (mine[i] && g_slots[i].dir && (::rmdir(g_slots[i].path) == 0 || errno == ENOENT)) {
        mine[i] = false;
        progress = true;
      }
    if (!progress) break;
  }
  struct sigaction dfl {};
  dfl.sa_handler = SIG_DFL;
  sigemptyset(&dfl.sa_mask);
  ::sigaction(sig, &dfl, nullptr);
  sigset_t one;
  sigemptyset(&one);
  sigaddset(&one, sig);
  ::pthread_sigmask(SIG_UNBLOCK, &one, nullptr);
  ::raise(sig);
}

// Installed at each registration for every signal still at its default (so
// a process that reset one later is covered too); a signal the process
// ignores (nohup, a background job's SIGINT) or handles itself is left alone.
void install_handler() {
  for (int sig : kTermSignals) {
    struct sigaction old {};
    if (::sigaction(sig, nullptr, &old) != 0) continue;
    if ((old.sa_flags & SA_SIGINFO) || old.sa_handler != SIG_DFL) continue;
    struct sigaction sa {};
    sa.sa_handler = cleanup_and_reraise;
    sa.sa_mask = term_set();  // one cleanup at a time
    ::sigaction(sig, &sa, nullptr);
  }
}

// Blocks the termination signals in this thread for a scope: what happens in
// it (create + register, the renames) is never cut in half by one.
struct BlockTermSignals {
  sigset_t old;
  BlockTermSignals() {
    const sigset_t set = term_set();
    ::pthread_sigmask(SIG_BLOCK, &set, &old);
  }
  ~BlockTermSignals() { ::pthread_sigmask(SIG_SETMASK, &old, nullptr); }
  BlockTermSignals(const BlockTermSignals&) = delete;
  BlockTermSignals& operator=(const BlockTermSignals&) = delete;
};

// Registers a path for removal on a signal; -1 when no slot is free or the
// path is too long to be opened anyway (the caller refuses).
int register_cleanup(const std::string& path, bool dir) {
  install_handler();
  if (path.size() >= PATH_MAX) return -1;
  for (int i = 0; i < kCleanupSlots; ++i) {
    int expected = 0;
    if (!g_slots[i].state.compare_exchange_strong(expected, 1)) continue;
    std::memcpy(g_slots[i].path, path.c_str(), path.size() + 1);
    g_slots[i].dir = dir;
    g_slots[i].state.store(2);
    return i;
  }
  return -1;
}

void unregister_cleanup(int slot) {
  if (slot < 0) return;
  int expected = 2;
  if (g_slots[slot].state.compare_exchange_strong(expected, 0)) return;
  // Claimed: the handler runs in another thread and ends the process.
  for (;;) ::pause();
}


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

// A new file is created 0666 and the kernel applies the umask (or the
// folder's default ACL); replacing a file keeps its permission bits (`keep`,
// set-ID bits dropped: the new content is not what was marked), so a shared
// model stays shared and a private one private whatever the umask of the
// shell that rewrote it.
constexpr mode_t kNewFileMode = 0666;

// Writes everything to a new file (O_EXCL: never through a planted link),
// registered for removal on a signal from its creation on (`slot`).
bool write_new(const std::string& tmp, const std::string& bytes, const mode_t* keep, int& slot, std::string& err) {
  int fd = -1;
  {
    const BlockTermSignals block;
    fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, keep ? 0600 : kNewFileMode);
    if (fd >= 0) {
      slot = register_cleanup(tmp, false);
      if (slot < 0) {
        ::close(fd);
        ::unlink(tmp.c_str());
        err = "cannot create the temporary file " + tmp + " (too many outputs at once)";
        return false;
      }
    }
  }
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
  if (ok && keep && ::fchmod(fd, *keep & 0777) != 0) {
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

// Removes a temporary and forgets it.
void discard_tmp(const std::string& tmp, int& slot) {
  if (slot < 0) return;
  ::unlink(tmp.c_str());
  unregister_cleanup(slot);
  slot = -1;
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
  if (path == "-")
    throw std::runtime_error(who + ": bipose does not write to standard output; name a file (./- for a file named '-')");
  if (path.back() == '/') throw std::runtime_error(who + ": names a directory, not a file");
  install_handler();
  Out o;
  o.path = path;
  o.role = role;
  struct stat st;
  // The kernel's view first: /dev/stdout and /proc/self/fd/N are links only
  // it can follow (to a pipe, a terminal).
  if (::stat(path.c_str(), &st) == 0 && !S_ISREG(st.st_mode))
    throw std::runtime_error(who + ": is " + kind_of(st.st_mode) +
                             "; bipose writes only regular files (it replaces the file it writes)");
  o.target = resolve_links(path);
  const std::string shown = o.target == path ? who : who + ", a symbolic link to " + o.target;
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
  // The temporary is created and removed once now, so what would make commit()
  // fail on its name (too long with the suffix, a read-only file system, a
  // root-squashed share) is refused before any work.
  const std::string tmp = tmp_name(o.target);
  int err = 0;
  {
    const BlockTermSignals block;
    const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
    if (fd < 0) {
      err = errno;
    } else {
      ::close(fd);
      ::unlink(tmp.c_str());
    }
  }
  if (err == ENAMETOOLONG) {
    const long name_max = ::pathconf(dir.c_str(), _PC_NAME_MAX);
    throw std::runtime_error(shown + ": the name is too long for its temporary file (" +
                             std::to_string(base_of(tmp).size()) + " bytes with the suffix \".tmp.<pid>\"" +
                             (name_max > 0 ? ", the file system allows " + std::to_string(name_max) : std::string()) +
                             "); choose a shorter name");
  }
  if (err == EEXIST)
    throw std::runtime_error(shown + ": the temporary file " + tmp +
                             " already exists (left by a killed process?); remove it");
  if (err != 0) throw std::runtime_error(shown + ": cannot create the temporary file " + tmp + " (" + std::strerror(err) + ")");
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
  std::vector<int> slots;
  auto discard = [&tmps, &slots](std::size_t from) {
    for (std::size_t j = from; j < tmps.size(); ++j) discard_tmp(tmps[j], slots[j]);
  };
  for (std::size_t i = 0; i < outs_.size(); ++i) {
    const std::string tmp = tmp_name(outs_[i].target);
    std::string err;
    int slot = -1;
    if (!write_new(tmp, contents[i], outs_[i].exists ? &outs_[i].mode : nullptr, slot, err)) {
      discard_tmp(tmp, slot);
      discard(0);
      throw std::runtime_error(outs_[i].path + ": " + err + "; nothing was written");
    }
    tmps.push_back(tmp);
    slots.push_back(slot);
  }
  // Blocked: a signal takes effect after the last rename, never between two.
  const BlockTermSignals block;
  for (std::size_t i = 0; i < outs_.size(); ++i) {
    if (::rename(tmps[i].c_str(), outs_[i].target.c_str()) != 0) {
      const std::string reason = why();
      for (std::size_t j = 0; j < i; ++j) unregister_cleanup(slots[j]);  // renamed: gone
      discard(i);
      std::string done;
      for (std::size_t j = 0; j < i; ++j) done += (j ? ", " : "") + outs_[j].path;
      throw std::runtime_error(outs_[i].path + ": cannot rename the temporary file into place (" + reason + ")" +
                               (i ? "; already replaced: " + done : std::string()));
    }
  }
  for (int slot : slots) unregister_cleanup(slot);
}

NewDirectories::NewDirectories(const std::string& dir, const std::string& role) {
  const std::string who = dir + " (" + role + ")";
  if (dir.empty()) throw std::runtime_error(role + ": empty path");
  if (dir == "-") throw std::runtime_error(who + ": bipose does not write to standard output; name a folder");
  install_handler();
  try {
    std::string cur;
    for (std::size_t i = 0; i <= dir.size(); ++i) {
      if ((i == dir.size() || dir[i] == '/') && !cur.empty() && cur.back() != '/') {
        struct stat st;
        if (::stat(cur.c_str(), &st) != 0) {
          if (errno != ENOENT) throw std::runtime_error(who + ": " + cur + ": " + why());
          int err = 0, slot = -1;
          {
            const BlockTermSignals block;
            if (::mkdir(cur.c_str(), 0777) != 0)
              err = errno;
            else
              slot = register_cleanup(cur, true);
          }
          if (err != 0) throw std::runtime_error(who + ": cannot create directory " + cur + " (" + std::strerror(err) + ")");
          made_.push_back(cur);
          slots_.push_back(slot);
          if (slot < 0) throw std::runtime_error(who + ": cannot create directory " + cur + " (path too long)");
        } else if (!S_ISDIR(st.st_mode)) {
          throw std::runtime_error(who + ": " + cur + " is " + (S_ISREG(st.st_mode) ? "a file" : kind_of(st.st_mode)) +
                                   ", not a directory");
        }
      }
      if (i < dir.size()) cur += dir[i];
    }
  } catch (...) {
    undo();
    throw;
  }
}

NewDirectories::~NewDirectories() { undo(); }

void NewDirectories::undo() {
  for (std::size_t i = made_.size(); i-- > 0;) {
    ::rmdir(made_[i].c_str());  // only while empty
    unregister_cleanup(slots_[i]);
  }
  made_.clear();
  slots_.clear();
}

void NewDirectories::keep() {
  for (int slot : slots_) unregister_cleanup(slot);
  made_.clear();
  slots_.clear();
}

namespace {
const char* kRecordHeader = "# folders a bipose tool created and the files it wrote there, so that it may delete them "
                            "again (train/include/bipose/train/files.hpp, WrittenRecord)\n";

std::vector<std::string> entries_of(const std::string& dir) {
  DIR* h = ::opendir(dir.c_str());
  if (!h) throw std::runtime_error(dir + ": cannot list directory (" + why() + ")");
  std::vector<std::string> names;
  while (const dirent* e = ::readdir(h)) {
    const std::string n = e->d_name;
    if (n != "." && n != "..") names.push_back(n);
  }
  ::closedir(h);
  std::sort(names.begin(), names.end());
  return names;
}
}  // namespace

WrittenRecord::WrittenRecord(std::string record_path, std::string tool)
    : path_(std::move(record_path)), tool_(std::move(tool)) {
  struct stat st;
  if (::stat(path_.c_str(), &st) != 0 || !S_ISREG(st.st_mode)) return;
  std::string text;
  try {
    const std::vector<std::uint8_t> b = read_file_bytes(path_, std::size_t(1) << 24, "record");
    text.assign(b.begin(), b.end());
  } catch (const std::exception&) {
    return;  // records nothing: every folder is refused, never wrongly deleted
  }
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) {
    std::istringstream ls(line);
    std::string kind;
    ls >> kind;
    if (kind == "dir") {
      Dir d;
      if (!(ls >> d.dev >> d.ino) || ls.get() != ' ' || !std::getline(ls, d.path) || d.path.empty()) continue;
      dirs_.push_back(d);
    } else if (kind == "file" && !dirs_.empty()) {
      File f;
      if (!(ls >> f.dev >> f.ino >> f.size >> f.mtime_s >> f.mtime_ns) || ls.get() != ' ' || !std::getline(ls, f.name) ||
          f.name.empty())
        continue;
      dirs_.back().files.push_back(f);
    }
  }
}

const WrittenRecord::Dir* WrittenRecord::find(const std::string& dir) const {
  for (const Dir& d : dirs_)
    if (d.path == dir) return &d;
  return nullptr;
}

void WrittenRecord::check_removable(const std::string& dir) const {
  struct stat st;
  if (::lstat(dir.c_str(), &st) != 0) {
    if (errno == ENOENT) return;
    throw std::runtime_error(dir + ": " + why());
  }
  const Dir* d = find(dir);
  if (!d || !S_ISDIR(st.st_mode) || d->dev != st.st_dev || d->ino != st.st_ino)
    throw std::runtime_error(dir + ": exists and " + tool_ + " did not create it (not in " + path_ +
                             "); refusing to delete it: move it away or choose another output folder");
  for (const std::string& n : entries_of(dir)) {
    struct stat fs;
    const std::string p = dir + "/" + n;
    const auto same = [&](const File& f) {
      return f.name == n && f.dev == fs.st_dev && f.ino == fs.st_ino && f.size == static_cast<unsigned long long>(fs.st_size) &&
             f.mtime_s == fs.st_mtim.tv_sec && f.mtime_ns == fs.st_mtim.tv_nsec;
    };
    if (::lstat(p.c_str(), &fs) != 0 || !S_ISREG(fs.st_mode) || std::none_of(d->files.begin(), d->files.end(), same))
      throw std::runtime_error(p + ": not written by " + tool_ + " (or changed since); refusing to delete " + dir +
                               ": move it away or choose another output folder");
  }
}

void WrittenRecord::remove(const std::string& dir) {
  check_removable(dir);
  struct stat st;
  if (::lstat(dir.c_str(), &st) == 0) {
    // The recorded names only, never a fresh listing: a file that appears
    // after the check is not deleted, and then rmdir refuses the folder.
    for (const File& f : find(dir)->files)
      if (::unlink((dir + "/" + f.name).c_str()) != 0 && errno != ENOENT)
        throw std::runtime_error(dir + "/" + f.name + ": cannot delete (" + why() + ")");
    if (::rmdir(dir.c_str()) != 0) throw std::runtime_error(dir + ": cannot delete (" + why() + ")");
  }
  const auto before = dirs_.size();
  dirs_.erase(std::remove_if(dirs_.begin(), dirs_.end(), [&](const Dir& d) { return d.path == dir; }), dirs_.end());
  if (dirs_.size() != before) save();
}

void WrittenRecord::record(const std::string& dir) {
  if (dir.find('\n') != std::string::npos) return;  // not recordable: never deleted
  struct stat st;
  if (::lstat(dir.c_str(), &st) != 0 || !S_ISDIR(st.st_mode))
    throw std::runtime_error(dir + ": not a directory, cannot record it");
  Dir d;
  d.path = dir;
  d.dev = st.st_dev;
  d.ino = st.st_ino;
  for (const std::string& n : entries_of(dir)) {
    struct stat fs;
    if (n.find('\n') != std::string::npos || ::lstat((dir + "/" + n).c_str(), &fs) != 0 || !S_ISREG(fs.st_mode)) continue;
    File f;
    f.name = n;
    f.dev = fs.st_dev;
    f.ino = fs.st_ino;
    f.size = static_cast<unsigned long long>(fs.st_size);
    f.mtime_s = fs.st_mtim.tv_sec;
    f.mtime_ns = fs.st_mtim.tv_nsec;
    d.files.push_back(f);
  }
  dirs_.erase(std::remove_if(dirs_.begin(), dirs_.end(), [&](const Dir& e) { return e.path == dir; }), dirs_.end());
  dirs_.push_back(d);
  save();
}

void WrittenRecord::save() const {
  std::string text = kRecordHeader;
  for (const Dir& d : dirs_) {
    text += "dir " + std::to_string(d.dev) + " " + std::to_string(d.ino) + " " + d.path + "\n";
    for (const File& f : d.files)
      text += "file " + std::to_string(f.dev) + " " + std::to_string(f.ino) + " " + std::to_string(f.size) + " " +
              std::to_string(f.mtime_s) + " " + std::to_string(f.mtime_ns) + " " + f.name + "\n";
  }
  write_file_atomic(path_, text);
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
