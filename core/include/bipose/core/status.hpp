// Status codes of every fallible core/runtime call. No exceptions anywhere in
// core/ and runtime/: a call returns a Status and leaves its outputs in a
// documented safe state when it is not Status::ok.
#pragma once

#include <cstdint>

namespace bipose {

enum class Status : std::uint8_t {
  ok = 0,
  // Model-file reader (one distinct code per refusal; docs/model-format.md).
  bad_magic,
  unknown_version,
  bad_schema,
  dims_exceed_capacity,
  size_mismatch,
  crc_mismatch,
  non_finite_value,
  covariance_not_spd,
  priors_not_normalised,
  buffer_too_small,
  bad_header_field,
  // Runtime tick faults (the runtime holds the last valid attractor, damping only).
  no_model,
  non_finite_input,
  non_unit_quaternion,
  object_frame_jump,
  time_backwards,
  numerical_failure,
  bad_argument,
  time_jump,  // t advanced by more than FaultLimits::max_time_step since the last ok tick
  // Model-file reader, meaning of the fields (appended: the values above are logged as numbers).
  gain_out_of_range,  // a bimanual gain outside GainRange (core/attractor.hpp)
  bad_var_name,       // a variable name breaking the rule of var_name_char (core/model_file.hpp), or not unique
  reg_out_of_range,   // the regularisation outside [0, kMaxReg]
  bad_frame_kinds,    // frame kinds not the schema's: bimanual {partner, object} or {object}, generic all generic
  bad_quat_ref,       // a hemisphere reference not in the trainer's sign (first non-zero component positive)
  // Informational, not a fault: the outputs are valid (see outputs_valid).
  time_clamped,  // t outside the model's trained range: regressed at the nearest end of the range
  // Load of the fixed-point runtime: a valid file in an order it does not implement.
  unsupported_order,
  // Model-file reader (appended): a value the runtime cannot use.
  mean_out_of_range,  // a mean outside +-kMaxInputMagnitude (core/limits.hpp)
  // Runtime tick (appended): the regressed attractor moved further than
  // FaultLimits' speed bound times dt since the last accepted tick; the
  // output is the rate-limited step toward it (docs/runtime.md "Attractor guard").
  attractor_limited,
};

/// Number of status codes (the values are 0 .. kStatusCount - 1; append above the last).
constexpr int kStatusCount = int(Status::attractor_limited) + 1;

/// Short stable name of a status (for logs and tools).
constexpr const char* status_name(Status s) noexcept {
  switch (s) {
    case Status::ok: return "ok";
    case Status::bad_magic: return "bad_magic";
    case Status::unknown_version: return "unknown_version";
    case Status::bad_schema: return "bad_schema";
    case Status::dims_exceed_capacity: return "dims_exceed_capacity";
    case Status::size_mismatch: return "size_mismatch";
    case Status::crc_mismatch: return "crc_mismatch";
    case Status::non_finite_value: return "non_finite_value";
    case Status::covariance_not_spd: return "covariance_not_spd";
    case Status::priors_not_normalised: return "priors_not_normalised";
    case Status::buffer_too_small: return "buffer_too_small";
    case Status::bad_header_field: return "bad_header_field";
    case Status::no_model: return "no_model";
    case Status::non_finite_input: return "non_finite_input";
    case Status::non_unit_quaternion: return "non_unit_quaternion";
    case Status::object_frame_jump: return "object_frame_jump";
    case Status::time_backwards: return "time_backwards";
    case Status::numerical_failure: return "numerical_failure";
    case Status::bad_argument: return "bad_argument";
    case Status::time_jump: return "time_jump";
    case Status::gain_out_of_range: return "gain_out_of_range";
    case Status::bad_var_name: return "bad_var_name";
    case Status::reg_out_of_range: return "reg_out_of_range";
    case Status::bad_frame_kinds: return "bad_frame_kinds";
    case Status::bad_quat_ref: return "bad_quat_ref";
    case Status::time_clamped: return "time_clamped";
    case Status::unsupported_order: return "unsupported_order";
    case Status::mean_out_of_range: return "mean_out_of_range";
    case Status::attractor_limited: return "attractor_limited";
  }
  return "unknown";
}

/// The statuses read_model (core/model_file.hpp) may return.
constexpr bool is_reader_status(Status s) noexcept {
  switch (s) {
    case Status::ok:
    case Status::bad_argument:
    case Status::bad_magic:
    case Status::unknown_version:
    case Status::bad_schema:
    case Status::dims_exceed_capacity:
    case Status::size_mismatch:
    case Status::crc_mismatch:
    case Status::non_finite_value:
    case Status::covariance_not_spd:
    case Status::priors_not_normalised:
    case Status::bad_header_field:
    case Status::gain_out_of_range:
    case Status::bad_var_name:
    case Status::reg_out_of_range:
    case Status::bad_frame_kinds:
    case Status::bad_quat_ref:
    case Status::mean_out_of_range:
      return true;
    default:
      return false;
  }
}

/// Whether a regression or tick status comes with valid outputs: ok, or
/// time_clamped (the input was outside the trained range and was clamped into
/// it; the caller is told, nothing is held). Everything else is a fault,
/// attractor_limited included: its attractor is not the model's but the
/// rate-limited step toward it.
constexpr bool outputs_valid(Status s) noexcept { return s == Status::ok || s == Status::time_clamped; }

/// The statuses a runtime tick may return (runtime/reproducer.hpp,
/// docs/runtime.md): ok, time_clamped or a tick fault; never a reader status.
constexpr bool is_tick_status(Status s) noexcept {
  switch (s) {
    case Status::ok:
    case Status::time_clamped:
    case Status::no_model:
    case Status::non_finite_input:
    case Status::non_unit_quaternion:
    case Status::object_frame_jump:
    case Status::time_backwards:
    case Status::time_jump:
    case Status::numerical_failure:
    case Status::attractor_limited:
      return true;
    default:
      return false;
  }
}

}  // namespace bipose
