// Demonstrations -> model bytes: what `bipose train` does between parsing its
// options and writing the file (docs/training.md). Two steps, so that a caller
// can report the loaders' warnings before EM starts:
//   TrainingSet s = bimanual_set(dir, bo, &outputs);  // or generic_set(...)
//   TrainResult r = train_set(s, opt);                // r.bytes: the model file
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "bipose/core/model_file.hpp"
#include "bipose/train/bimanual.hpp"
#include "bipose/train/files.hpp"
#include "bipose/train/generic.hpp"
#include "bipose/train/tpgmm.hpp"

namespace bipose::train {

/// `--states auto` searches 1..kAutoStatesMax, capped where time bins run out of samples.
constexpr int kAutoStatesMax = 15;

/// Training data and the model header the demonstrations fix (everything but
/// the EM outcome, which train_set adds).
struct TrainingSet {
  TPData data;
  bipose::ModelInfo info;
  Warnings warnings;  // the loaders' and preprocessing's, in order
};

/// A bimanual demonstration directory: loaded, preprocessed (steps 2-4), header
/// of bimanual_info. With outputs, every demonstration file read is refused as
/// one of them (OutputFiles::not_input) before preprocessing.
TrainingSet bimanual_set(const std::string& dir, const BimanualOptions& opt, const OutputFiles* outputs = nullptr);
/// Generic samples.csv + frames.csv (refused as outputs before they are read);
/// quat_names: the w variable of each quaternion block.
TrainingSet generic_set(const std::string& samples_csv, const std::string& frames_csv,
                        const std::vector<std::string>& quat_names, const OutputFiles* outputs = nullptr);
/// Model-file header of a generic model (schema, quaternion blocks and their references).
bipose::ModelInfo generic_info(const GenericData& g);

struct TrainOptions {
  EMOptions em;  // em.K is not read: the states are kmin..kmax
  /// One K (kmin == kmax) or the range [kmin, kmax] searched by lowest BIC.
  int kmin = EMOptions{}.K;
  int kmax = EMOptions{}.K;
  /// kmax lowered to the largest K whose time bins all hold enough samples.
  bool auto_states = false;
};

struct TrainResult {
  EMResult em;                      // the model kept
  std::vector<SelectionRow> table;  // with a range: one row per K tried; empty otherwise
  bipose::ModelInfo info;           // the header written, with the EM outcome and BIC
  std::vector<std::uint8_t> bytes;  // the model file
};

/// The largest K in [kmin, kmax] whose time bins all hold at least 2 samples
/// (time_bin_shortfall); kmin when none does.
int states_with_filled_bins(const TPData& data, int kmin, int kmax, Compat compat);

/// EM (or the BIC selection over a range), then the header and the model bytes.
TrainResult train_set(const TrainingSet& set, const TrainOptions& opt);

}  // namespace bipose::train
