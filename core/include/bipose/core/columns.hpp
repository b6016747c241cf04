// CSV column names of the bimanual files, defined once: a demonstration (and the
// first columns of a sim log), the bimanual model's variables (the first columns of
// a regress or replay output), the commanded accelerations and the stiffness of
// the variable-gain policy (a sim log's last columns, inspect --gain-profile). Readers, writers,
// tests and fuzz seeds use these arrays; scripts read them from `bipose schema
// --json` (tools/cmd_schema.cpp). Layout: docs/data-formats.md.
#pragma once

#include <cstddef>

namespace bipose::columns {

/// t, then the measured left (l), right (r) and object (o) pose: p x y z, q w x y z.
constexpr int kDemoCount = 22;
constexpr const char* kDemo[kDemoCount] = {"t",    "l_px", "l_py", "l_pz", "l_qw", "l_qx", "l_qy", "l_qz",
                                           "r_px", "r_py", "r_pz", "r_qw", "r_qx", "r_qy", "r_qz", "o_px",
                                           "o_py", "o_pz", "o_qw", "o_qx", "o_qy", "o_qz"};

/// t, then the left and right attractor pose: the model's variables, in xi order.
constexpr int kAttractorCount = 15;
constexpr const char* kAttractor[kAttractorCount] = {
    "t",        "l_att_px", "l_att_py", "l_att_pz", "l_att_qw", "l_att_qx", "l_att_qy", "l_att_qz",
    "r_att_px", "r_att_py", "r_att_pz", "r_att_qw", "r_att_qx", "r_att_qy", "r_att_qz"};

/// Commanded linear and angular acceleration, left then right arm.
constexpr int kAccelerationCount = 12;
constexpr const char* kAcceleration[kAccelerationCount] = {"l_acc_x", "l_acc_y", "l_acc_z", "l_dw_x", "l_dw_y", "l_dw_z",
                                                           "r_acc_x", "r_acc_y", "r_acc_z", "r_dw_x", "r_dw_y", "r_dw_z"};

/// The variable-impedance policy's stiffness eigenvalues (ascending, 1/s^2),
/// translational (kp) then rotational (ko), left then right arm, and the gains' source.
constexpr int kStiffnessCount = 13;
constexpr const char* kStiffness[kStiffnessCount] = {"l_kp_0", "l_kp_1", "l_kp_2", "l_ko_0", "l_ko_1",
                                                     "l_ko_2", "r_kp_0", "r_kp_1", "r_kp_2", "r_ko_0",
                                                     "r_ko_1", "r_ko_2", "gain_source"};

/// Writes names[from..N) comma-separated to any stream-like `os` (`os << const char*`),
/// with a comma before the first one when `lead`.
template <class Out, std::size_t N>
void put(Out& os, const char* const (&names)[N], std::size_t from = 0, bool lead = false) noexcept(noexcept(os << "")) {
  for (std::size_t i = from; i < N; ++i) {
    if (lead || i > from) os << ",";
    os << names[i];
  }
}

}  // namespace bipose::columns
