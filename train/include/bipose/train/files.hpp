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
// target is replaced), refuses an existing target that is not a regular file
// (directory, device, FIFO, socket), a missing or unwritable directory, and a
// path that is the same file as an earlier output. Files are compared by
// device and inode (a missing file by its directory's and its name), never by
// spelling. commit() writes each content to a temporary file next to its
// target (`TARGET.tmp.<pid>`, the target's permissions), flushed to disk; only
// when every temporary is complete are they renamed over their targets. On any
// failure (full disk, file-size limit, I/O error) every temporary is removed,
// the targets are untouched, and std::runtime_error says which file failed.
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
    mode_t mode = 0666;
  };
  std::vector<Out> outs_;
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
