// CSV input/output of the training tool (formats: docs/data-formats.md).
//
// A file is read whole and refused with a one-line std::runtime_error whose
// text starts with "FILE:LINE:COLUMN: " (LINE 1-based, COLUMN = 1-based field
// number) or "FILE: " when the whole file is at fault: empty files, binary
// data (NUL or other control bytes), a UTF-8 byte-order mark, comment lines,
// ';' or tab separators, duplicate column names, header-only files, rows with
// the wrong number of fields, unparsable, non-finite or out-of-range numbers.
#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "bipose/core/limits.hpp"  // kMaxInputMagnitude
#include "bipose/train/files.hpp"  // write_file_atomic, read_file_bytes

namespace bipose::train {

/// Thrown for every bad-input condition; what() is the one-line reason.
struct InputError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// The range of every number read from a CSV file, |x| <= 1e12: defined in
/// core (bipose/core/limits.hpp), the same bound the model reader puts on means.
using bipose::kMaxInputMagnitude;

/// A parsed CSV file: header names and raw fields of each data row.
class CsvTable {
 public:
  /// Reads `path`; throws InputError (empty, binary, header only, ragged rows).
  static CsvTable read(const std::string& path);
  /// Parses `text` as if it were the file `name`.
  static CsvTable parse(const std::string& name, const std::string& text);

  const std::string& file() const { return file_; }
  const std::vector<std::string>& header() const { return header_; }
  std::size_t rows() const { return rows_.size(); }
  int line(std::size_t row) const { return lines_[row]; }
  /// Column index of `name`, or -1; throws "FILE:LINE:COL: duplicate column
  /// name" when the header has it twice (a column read by name is never a
  /// silent first copy; columns read by position, as generic A/b for D > 10,
  /// may repeat names).
  int find(const std::string& name) const;
  /// Column index of `name`; throws "FILE:LINE: missing column 'name'" (LINE of the header).
  int require(const std::string& name) const;
  /// The finite number at (row, col) with |value| <= kMaxInputMagnitude;
  /// throws FILE:LINE:COL on parse errors, NaN, infinities and larger values.
  double number(std::size_t row, int col) const;
  const std::string& field(std::size_t row, int col) const { return rows_[row][std::size_t(col)]; }
  /// "FILE:LINE:COL: " prefix for messages about one cell (col -1: no column).
  std::string where(std::size_t row, int col = -1) const;

 private:
  std::string file_;
  std::vector<std::string> header_;
  int header_line_ = 1;
  std::vector<std::vector<std::string>> rows_;
  std::vector<int> lines_;
};

/// Shortest text that reads back as exactly `v` ("%.17g").
std::string format_double(double v);
/// Six significant digits ("%.6g"): numbers in messages and reports.
std::string format_g6(double v);

/// The 1-based line of the first data row of a CSV text with an empty field or
/// a non-finite number (e.g. a "nan" a writer printed), or 0 when there is none:
/// the last check before a tool writes a CSV. Words (status names) are text.
int first_non_finite_line(const std::string& csv);

}  // namespace bipose::train
