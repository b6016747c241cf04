// The text `bipose schema --json` prints: the bimanual schema and the tools'
// conventions as JSON, from the C++ definitions themselves (core/columns.hpp,
// core/frames.hpp, core/order.hpp, core/status.hpp, runtime/impedance.hpp), so
// that scripts read them instead of keeping a copy (scripts/perf_report.py,
// tests/experiments/check_defaults.py). One builder for the command
// (tools/cmd_schema.cpp) and the Python module's schema() (python/).
#pragma once

#include <string>

#include "bipose/core/columns.hpp"
#include "bipose/core/frames.hpp"
#include "bipose/core/model_file.hpp"
#include "bipose/core/order.hpp"
#include "bipose/core/status.hpp"
#include "bipose/runtime/impedance.hpp"
#include "bipose/train/model_io.hpp"
#include "cli.hpp"

namespace bipose::cli {

namespace schema_detail {
template <std::size_t N>
inline std::string names(const char* const (&v)[N]) {
  std::string s = "[";
  for (std::size_t i = 0; i < N; ++i) s += (i ? ", \"" : "\"") + std::string(v[i]) + "\"";
  return s + "]";
}
}  // namespace schema_detail

inline std::string schema_json() {
  using schema_detail::names;
  std::string st = "[";
  for (int s = 0; s < kStatusCount; ++s)
    st += (s ? ", \"" : "\"") + std::string(status_name(Status(s))) + "\"";
  st += "]";
  const ImpedanceConfig<double> ic;
  // The block table (core/frames.hpp); frame kinds from the header builder of each P.
  std::string sizes = "[", blocks = "[";
  for (int b = 0; b < bimanual::kBlockCount; ++b) {
    const bimanual::Block& k = bimanual::kBlocks[b];
    sizes += (b ? ", " : "") + std::to_string(k.size);
    blocks += format("%s{\"offset\": %d, \"size\": %d, \"kind\": \"%s\"}", b ? ", " : "", k.offset, k.size,
                     bimanual::block_kind_name(k.kind));
  }
  sizes += "]";
  blocks += "]";
  std::string kinds = "{";
  for (int P = 1; P <= 2; ++P) {
    ModelInfo m;
    const Quat<double> refs[3] = {quat_identity<double>(), quat_identity<double>(), quat_identity<double>()};
    const ArmGains<double> gains[2];
    set_bimanual_header(m, P, refs, gains);
    kinds += (P > 1 ? ", \"" : "\"") + std::to_string(P) + "\": [";
    for (int j = 0; j < P; ++j)
      kinds += (j ? ", \"" : "\"") + std::string(train::frame_kind_name(m.frame_kind[j])) + "\"";
    kinds += "]";
  }
  kinds += "}";
  return format(
      "{\n"
      "  \"model_format_version\": %u,\n"
      "  \"columns\": {\n    \"demo\": %s,\n    \"attractor\": %s,\n    \"acceleration\": %s,\n"
      "    \"stiffness\": %s\n  },\n"
      "  \"bimanual\": {\"D\": %d, \"time\": %d, \"left_pos\": %d, \"left_quat\": %d, \"right_pos\": %d, "
      "\"right_quat\": %d, \"block_sizes\": %s, \"blocks\": %s, \"frame_kinds\": %s},\n"
      "  \"orders\": [\"%s\", \"%s\"],\n"
      "  \"statuses\": %s,\n"
      "  \"impedance_defaults\": {\"k_pos\": [%.17g, %.17g], \"k_rot\": [%.17g, %.17g], \"sigma_pos_m\": %.17g, "
      "\"sigma_rot_rad\": %.17g, \"zeta\": %.17g, \"rate_fraction\": %.17g, \"staged\": %s}\n"
      "}\n",
      unsigned(kModelFormatVersion), names(columns::kDemo).c_str(), names(columns::kAttractor).c_str(),
      names(columns::kAcceleration).c_str(), names(columns::kStiffness).c_str(), bimanual::D, bimanual::kTime,
      bimanual::kLeftPos, bimanual::kLeftQuat, bimanual::kRightPos, bimanual::kRightQuat, sizes.c_str(),
      blocks.c_str(), kinds.c_str(), order_name(ReproductionOrder::product_then_gmr),
      order_name(ReproductionOrder::gmr_then_product), st.c_str(), ic.pos[0].k_min, ic.pos[0].k_max, ic.rot[0].k_min,
      ic.rot[0].k_max, ic.pos[0].sigma_ref, ic.rot[0].sigma_ref, ic.zeta, ic.rate_fraction,
      ic.staged ? "true" : "false");
}

}  // namespace bipose::cli
