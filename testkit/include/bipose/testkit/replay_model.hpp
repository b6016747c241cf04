// The replay image's embedded model: `bipose export --cpp` of a trained
// K = 10, P = 2 bimanual model (generated: scripts/gen-target-data.sh).
#pragma once

#include <cstddef>
#include <cstdint>

extern const std::uint8_t bipose_replay_model[];
extern const std::size_t bipose_replay_model_size;

namespace bipose_target {
inline const std::uint8_t* const kModel = bipose_replay_model;
inline const std::size_t& kModelSize = bipose_replay_model_size;
}  // namespace bipose_target
