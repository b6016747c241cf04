// Generic TP-GMM CSV (any D, P; docs/data-formats.md):
//   samples.csv       demo, <D variable names>        (first variable = GMR input)
//   frames.csv        demo, step, frame, A00..A(D-1)(D-1), b0..b(D-1)
//                     (row-major A; step = 0-based row of that demo, -1 = every step)
//   repro_input.csv   <input name>
//   repro_frames.csv  step, frame, A.., b..            (step -1 = every step)
// A may be any invertible matrix; frame-local data are A^-1 (xi - b) computed
// with an LU solve. Errors name FILE:LINE:COLUMN (InputError).
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "bipose/train/tpgmm.hpp"

namespace bipose_train {

struct TaskFrame {
  Eigen::MatrixXd A;
  Eigen::VectorXd b;
};

struct GenericData {
  std::vector<std::string> vars;         // D
  std::vector<long> demo_ids;            // distinct demo ids, in order of first appearance
  std::vector<int> demo_of;              // per sample: index into demo_ids
  Eigen::MatrixXd xi;                    // D x N, global
  std::vector<std::vector<TaskFrame>> frames;  // per sample, P frames
  int P = 0;
};

GenericData load_generic(const std::string& samples_csv, const std::string& frames_csv);
/// Frame-local data X^(j) = A_j^-1 (xi - b_j).
TPData generic_tpdata(const GenericData& g);

struct ReproInput {
  std::string input_name;
  std::vector<double> input;                  // per step
  std::vector<int> line;                      // per step: its line in the input CSV
  std::vector<std::vector<TaskFrame>> frames; // per step, P frames
};
/// `D` and `P` are the model's (checked against the files).
ReproInput load_repro(const std::string& input_csv, const std::string& frames_csv, int D, int P);

/// Throws InputError "<where>frame is singular ..." when A is not safely
/// invertible (reciprocal condition number below 1e-12 or non-finite).
void check_invertible(const Eigen::MatrixXd& A, const std::string& where);

}  // namespace bipose_train
