// Generic TP-GMM CSV (any D, P; docs/data-formats.md):
//   samples.csv       demo, <D variable names>        (first variable = GMR input)
//   frames.csv        demo, step, frame, A00..A(D-1)(D-1), b0..b(D-1)
//                     (row-major A; step = 0-based row of that demo, -1 = every step)
//   repro_input.csv   <input name>
//   repro_frames.csv  step, frame, A.., b..            (step -1 = every step)
// A may be any invertible matrix; frame-local data are A^-1 (xi - b) computed
// with an LU solve. Errors name FILE:LINE:COLUMN (InputError).
// Quaternion blocks (`bipose train --generic --quat NAME,...`): NAME is the w
// of four consecutive variables [w, x, y, z]. Each sample there must be a unit
// quaternion (within kQuatNormTol; renormalised), every frame must map the
// block by itself (A's rows and columns of the block apart from the other
// variables, that 4x4 orthogonal, b zero there: a frame rotates it as
// bimanual frames do), and the block is made hemisphere-consistent like the
// bimanual streams (docs/data-formats.md "Quaternion blocks").
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "bipose/core/frames.hpp"
#include "bipose/train/bimanual.hpp"
#include "bipose/train/tpgmm.hpp"

namespace bipose::train {

using TaskFrame = bipose::TaskFrame<double>;  // run-time size, on the heap

/// A declared quaternion block: its first index in xi and its hemisphere reference.
struct GenericQuat {
  int start = 0;
  bipose::Quat<double> ref = bipose::quat_identity<double>();
};

struct GenericData {
  std::vector<std::string> vars;         // D
  std::vector<long> demo_ids;            // distinct demo ids, in order of first appearance
  std::vector<int> demo_of;              // per sample: index into demo_ids
  Eigen::MatrixXd xi;                    // D x N, global
  std::vector<std::vector<TaskFrame>> frames;  // per sample, P frames
  int P = 0;
  std::vector<GenericQuat> quats;        // declared quaternion blocks, in xi order
};

/// `quat_names`: the w variable of each declared quaternion block (see above);
/// `warnings` receives nothing today (blocks of any range are handled).
GenericData load_generic(const std::string& samples_csv, const std::string& frames_csv,
                         const std::vector<std::string>& quat_names = {}, Warnings* warnings = nullptr);
/// Puts every declared quaternion block in one hemisphere: the samples (per
/// demo streams, g.quats[].ref set) and the frames' blocks (rewritten as E(q)
/// with q in one hemisphere per frame index), so that any sign of any input
/// gives bit-identical data. load_generic calls it; so do readers that build a
/// GenericData in code.
void make_generic_signs_consistent(GenericData& g, Warnings* warnings = nullptr);
/// Frame-local data X^(j) = A_j^-1 (xi - b_j), the declared quaternion blocks
/// then sign-continuous per demonstration (make_local_quats_continuous).
TPData generic_tpdata(const GenericData& g);

struct ReproInput {
  std::string input_name;
  std::vector<double> input;                  // per step
  std::vector<int> line;                      // per step: its line in the input CSV
  std::vector<std::vector<TaskFrame>> frames; // per step, P frames
};
/// `D` and `P` are the model's (checked against the files); every frame must map
/// each quaternion block starting at `quat_starts` by itself (as in training).
ReproInput load_repro(const std::string& input_csv, const std::string& frames_csv, int D, int P,
                      const std::vector<int>& quat_starts = {});

/// Throws InputError "<where>..." unless `f` maps the quaternion block at
/// `start` by itself: A's block rows/columns apart from the other variables,
/// the 4x4 orthogonal (1e-6), b zero there (1e-9).
void check_quat_frame(const TaskFrame& f, int start, const std::string& block_name, const std::string& where);

/// Throws InputError "<where>frame is singular ..." when A is not safely
/// invertible (reciprocal condition number below 1e-12 or non-finite).
void check_invertible(const Eigen::MatrixXd& A, const std::string& where);

}  // namespace bipose::train
