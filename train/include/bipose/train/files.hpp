// Where the host tools read and write (docs/reliability.md, "Where we write").
//
// Every file a command writes goes through OutputFiles, checked before any
// work is done and written at the very end:
//
//   OutputFiles out;
//   out.add(model_path, "-o");       // refuses what it must not replace (below)
//   out.not_input(demo_file);        // refuses an output that is one of the inputs
//   ... the work ...
//   out.commit({bytes});             // every temporary written, then every rename
//
// add() follows a symbolic link to the file it names (the link stays, its
// target is replaced), refuses "-" (bipose never writes to standard output
// through -o), an existing target that is not a regular file (directory,
// device, FIFO, socket; also through /dev/stdout and other magic links), a
// missing or unwritable directory, a name whose temporary cannot be created
// (too long with the ".tmp.<pid>" suffix, a read-only file system: add()
// creates and removes the temporary once), and a path that is the same file
// as an earlier output. Files are compared by device and inode (a missing
// file by its directory's and its name), never by spelling. commit() writes
// each content to a temporary file next to its target (`TARGET.tmp.<pid>`),
// flushed to disk; only when every temporary is complete are they renamed
// over their targets. On any failure (full disk, file-size limit, I/O error)
// every temporary is removed, the targets are untouched, and
// std::runtime_error says which file failed.
//
// Permissions: a new file gets 0666 less the umask (or the directory's
// default ACL), like any Unix tool; a replaced file keeps its permission bits
// (without set-user/group-ID), so retraining never widens or narrows who may
// read a file the user already has.
//
// Catchable termination signals (SIGINT, SIGTERM, SIGHUP, SIGQUIT, SIGPIPE,
// SIGALRM, SIGUSR1/2, SIGXCPU, SIGVTALRM, SIGPROF, SIGPWR): while a temporary
// exists, or a folder made by NewDirectories is not yet kept, a handler removes
// them (unlink, rmdir) and re-raises the signal with its default action, so
// the exit status is the signal's. The renames run with those signals blocked:
// a signal then takes effect after the last rename, and every target is
// either its old or its new complete file. A signal the caller ignores (nohup)
// or handles itself stays as it was. Only SIGKILL, a crash (SIGSEGV, SIGABRT)
// and power loss can leave a `TARGET.tmp.<pid>` or a new empty folder behind.
#pragma once

#include <cstdint>
#include <string>
#include <sys/types.h>
#include <vector>

namespace bipose::train {

class OutputFiles {
 public:
  /// Registers an output; `role` names it in messages ("-o", "--header").
  /// Returns its index for commit(). Throws std::runtime_error "PATH: reason".
  std::size_t add(const std::string& path, const std::string& role);
  /// Throws when `input` is the same file as a registered output.
  void not_input(const std::string& input) const;
  /// contents[i] for output i: temporaries first, then the renames.
  void commit(const std::vector<std::string>& contents) const;
  /// The file output i replaces (after following symbolic links).
  const std::string& target(std::size_t i) const { return outs_[i].target; }
  std::size_t size() const { return outs_.size(); }

 private:
  struct Out {
    std::string path, role, target;
    bool exists = false;
    dev_t dev = 0;  // the file's (exists) or its directory's
    ino_t ino = 0;
    std::string name;  // basename of target (identity of a file not there yet)
    mode_t mode = 0;  // an existing target's permission bits, kept (above)
  };
  std::vector<Out> outs_;
};

/// Output folders: `dir` and its missing parents created (mode 0777 less the
/// umask), each one removed again (rmdir: only while empty) when the command
/// fails before keep() (destructor) or is ended by a catchable signal (above).
/// An existing folder is used as it is and never removed. Throws
/// std::runtime_error "DIR (role): reason" ("-", a path through a file).
class NewDirectories {
 public:
  NewDirectories(const std::string& dir, const std::string& role);
  ~NewDirectories();
  /// The command succeeded: the folders stay.
  void keep();
  /// Whether `dir` itself was created (it did not exist).
  bool created() const { return !made_.empty(); }
  NewDirectories(const NewDirectories&) = delete;
  NewDirectories& operator=(const NewDirectories&) = delete;

 private:
  void undo();
  std::vector<std::string> made_;  // outermost first
  std::vector<int> slots_;        // signal-cleanup registrations, as made_
};

/// What a tool wrote into folders it created, so that a later run may delete
/// them and nothing else (a tool deletes only what it wrote). The record file
/// lists each such folder (device, inode, path) and each file written there
/// (device, inode, size, modification time, name); a folder is removable when
/// the record made it and it holds only recorded files, unchanged.
class WrittenRecord {
 public:
  /// Reads `record_path` when it exists (an unreadable record records nothing).
  explicit WrittenRecord(std::string record_path, std::string tool);
  /// Throws std::runtime_error (nothing removed) when `dir` exists and was not
  /// made by this record, or holds anything it did not record (a user's
  /// file, a subfolder, a file changed since). A missing `dir` is fine.
  void check_removable(const std::string& dir) const;
  /// check_removable, then unlinks the recorded files and removes the folder;
  /// the record (saved) forgets it.
  void remove(const std::string& dir);
  /// Records `dir`, made by this run, and every regular file in it now; saves.
  void record(const std::string& dir);
  const std::string& path() const { return path_; }

 private:
  struct File {
    std::string name;
    unsigned long long dev = 0, ino = 0, size = 0;
    long long mtime_s = 0, mtime_ns = 0;
  };
  struct Dir {
    std::string path;
    unsigned long long dev = 0, ino = 0;
    std::vector<File> files;
  };
  const Dir* find(const std::string& dir) const;
  void save() const;
  std::string path_, tool_;
  std::vector<Dir> dirs_;
};

/// One output: OutputFiles with `path` alone, then commit.
void write_file_atomic(const std::string& path, const std::string& bytes);
void write_file_atomic(const std::string& path, const std::vector<std::uint8_t>& bytes);

/// Reads a whole file (or pipe) as bytes, at most `max_bytes`. Throws
/// InputError "FILE: reason": cannot open WHAT; a directory or a device
/// (/dev/zero never ends) is not a WHAT; larger than max_bytes.
std::vector<std::uint8_t> read_file_bytes(const std::string& path, std::size_t max_bytes,
                                          const std::string& what = "file");

/// The text of a CSV file read by the tools (bounded like read_file_bytes).
constexpr std::size_t kMaxCsvBytes = std::size_t(1) << 31;  // 2 GiB

}  // namespace bipose::train
