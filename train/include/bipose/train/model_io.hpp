// Model export/import on the host, through core's writer and never-trusting
// reader (bipose/core/model_file.hpp; spec docs/model-format.md), plus the
// readable and JSON views of `bipose inspect`.
#pragma once

#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "bipose/core/model_file.hpp"
#include "bipose/train/tpgmm.hpp"

namespace bipose::train {

/// Host reading capacities (any model the trainer writes fits).
constexpr int kHostDMax = 64;
constexpr int kHostKMax = 64;
constexpr int kHostPMax = 8;

struct HostModel {
  bipose::ModelInfo info;
  TPGMM gmm;
  /// The same reader in float arithmetic (what a float runtime applies): a
  /// file SPD in double may not be in float. Tools warn when it is not ok.
  bipose::Status float_status = bipose::Status::ok;
};

/// Serialises: info's D, K, P are taken from the model; names from model.vars.
std::vector<std::uint8_t> model_bytes(const TPGMM& model, bipose::ModelInfo info);
/// model_bytes + atomic write (temporary file, rename).
void save_model(const std::string& path, const TPGMM& model, const bipose::ModelInfo& info);
/// The largest model file the host capacities allow (the most any tool reads).
std::size_t host_max_model_bytes();
/// The bytes of a model file, bounded by host_max_model_bytes(); throws
/// std::runtime_error "PATH: reason" (cannot open, a directory, empty, too large).
std::vector<std::uint8_t> read_model_bytes(const std::string& path);
/// read_model_bytes + parse_model: the one validity rule every tool applies.
/// Throws std::runtime_error "PATH: not a valid bipose model (<status>)".
HostModel load_model(const std::string& path);
HostModel parse_model(const std::string& name, const std::vector<std::uint8_t>& bytes);
/// "TOOL: warning: PATH is refused in float arithmetic (STATUS); a float runtime cannot load it".
void warn_float(std::FILE* f, const std::string& tool, const std::string& path, const HostModel& m);

/// "partner", "object" or "generic": the frame kind's name in every tool output.
const char* frame_kind_name(bipose::FrameKind k);
/// Frame j's name in every tool output (inspect text, frame relevance CSV and
/// JSON): "partner" or "object" for the bimanual frames (one of each at most),
/// "generic<j>" for generic frames (several per model), so names are unique.
std::string frame_name(const bipose::ModelInfo& info, int j);

/// Why `ch` cannot be in a variable name (bipose::var_name_char,
/// core/model_file.hpp), for messages: "has the byte ',' (0x2C); a variable
/// name is printable ASCII without space or any of <kVarNameForbidden> ...".
std::string var_name_byte_error(char ch);

/// JSON: D, K, P, vars, priors, mu[P][K][D], sigma[P][K][D][D] (frame-local),
/// plus schema, scalar, frame_kind, quat_start/quat_ref, gains, em_iterations,
/// loglik, bic, reg. Numbers printed with 17 significant digits.
std::string model_json(const HostModel& m);
/// A readable multi-line summary.
std::string model_summary(const HostModel& m, const std::string& path);

}  // namespace bipose::train
