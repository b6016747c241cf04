// Caller-owned mutable state of a reproduction (docs/runtime.md "Storage and
// kernels"): one struct per reproduction path, each member with one meaning,
// and the fault history of tick(). Symmetric matrices are packed lower
// (core/linalg.hpp). No heap; reset() starts a new reproduction.
#pragma once

#include <cstddef>
#include <cstdint>

#include "bipose/core/frames.hpp"
#include "bipose/core/linalg.hpp"
#include "bipose/core/order.hpp"
#include "bipose/runtime/fault_state.hpp"
#include "bipose/runtime/types.hpp"

namespace bipose {

/// Per-component products conditioned on t (product_then_gmr), N variables
/// with time first: the component's mean output is y_k(t) = a_k - g_k t,
/// or a_k itself when the products change every tick (evaluated at this t;
/// g unused).
template <class S, int N, int K_MAX>
struct ComponentProducts {
  static constexpr std::size_t uK = std::size_t(K_MAX), uN = std::size_t(N);
  S a[uK][uN];
  S g[uK][uN];
  bool valid = false;  ///< a, g hold y_k(t) = a_k - g_k t for the current frames
};

/// GMR on t within one frame (gmr_then_product), O outputs: the weights,
/// each component's mean minus the mixture mean (dev, formed in place), the
/// mixture mean and covariance (+ reg I, packed).
template <class S, int O, int K_MAX>
struct FrameRegression {
  static constexpr std::size_t uK = std::size_t(K_MAX), uO = std::size_t(O);
  S w[uK];
  S dev[uK][uO];
  S m[uO];
  S X[std::size_t(la::packed_size(O))];
};

/// Bimanual product_then_gmr (D = 15): the object-frame cache, keyed by the
/// object pose (with a partner frame the object frame's information vector in
/// its own coordinates; without one the summed transformed precision and
/// information vector of the object frames), the conditioned products, and
/// one component's joint precision being built.
template <class S, int K_MAX>
struct BimanualProductState {
  static constexpr int N = bimanual::D, kPacked = la::packed_size(N);
  static constexpr std::size_t uK = std::size_t(K_MAX), uN = std::size_t(N), uPacked = std::size_t(kPacked);
  S static_lam[uK][uPacked];
  S static_eta[uK][uN];
  Pose<S> static_object;
  bool static_valid = false;
  ComponentProducts<S, N, K_MAX> comp;
  S lam[uPacked];  ///< joint precision of the component, then its factor
  S eta[uN];       ///< information vector of the component
  S w[uK];         ///< GMR weights
#if BIPOSE_RT_SOA
  // The same quantities for W components at once (Model::lane_mat's lanes):
  // the object-frame cache, one group's joint precision being built, and the
  // components' means at this t (with a partner frame).
  static constexpr std::size_t uG = std::size_t(la::lane_groups<S>(K_MAX));
  la::Lanes<S> lane_static_lam[uG][uPacked];
  la::Lanes<S> lane_static_eta[uG][uN];
  la::Lanes<S> lane_a[uG][uN - 1];
  la::Lanes<S> lane_lam[uPacked];
  la::Lanes<S> lane_eta[uN];
  // A frame's rotation blocks broadcast to the lanes (LaneRotations), plain
  // and with the hemisphere rule's signs. Here rather than on the stack: the
  // congruence reads them between its stores to lane_lam, and a stack
  // address 4 KiB apart from lane_lam made the loads wait on those stores
  // (measured: 6.0 against 4.0 us per tick in bench_runtime).
  la::Lanes<S> lane_rot[2][5][16];
#endif
};

/// Bimanual gmr_then_product (D = 15, P <= 2): per frame the GMR (frame-local
/// mean m_j, covariance X_j) and its world mean; for P = 2 the product in
/// frame 0's coordinates, X_0 + C X_1 C^T (C = A_0^T A_1), and its factor.
template <class S, int K_MAX>
struct BimanualGmrFirstState {
  static constexpr int O = bimanual::D - 1, kPacked = la::packed_size(O);
  static constexpr std::size_t uO = std::size_t(O), uPacked = std::size_t(kPacked);
  FrameRegression<S, O, K_MAX> gmr;
  S mean[2][uO];     ///< world means of frames 0 and 1
  S X0[uPacked];     ///< frame 0's GMR covariance X_0
  S sum[uPacked];    ///< X_0 + C X_1 C^T, then its factor
  S inv_diag[uO];
  S y[uO];
};

/// Workspace of a bimanual reproduction (regress_bimanual, tick): the state
/// of both orders (a model may be swapped for one of the other order) and
/// the fault history of tick(). Only K_MAX sizes it: a bimanual model has
/// D = 15, and no state is kept per frame.
template <class S, int K_MAX>
struct Workspace {
  BimanualProductState<S, K_MAX> product;
  BimanualGmrFirstState<S, K_MAX> gmr_first;
  S out[std::size_t(bimanual::D - 1)];  ///< the regression's outputs before they are accepted
  FaultState<S, Pose<S>> fault;  ///< tick()'s fault history (fault_state.hpp)

  /// Forgets caches and fault history (a new reproduction, or a new model).
  void reset() noexcept {
    product.static_valid = false;
    product.comp.valid = false;
    fault.reset();
  }
};

/// Workspace of the generic path (evaluate, any D <= D_MAX): per frame the
/// cached A, b, A^-1 and, per frame and component, its transformed precision,
/// information vector and mean (product_then_gmr: only a frame that changed
/// is transformed again); the products; scratch. About
/// P_MAX K_MAX (D_MAX + 3) (D_MAX + 2) / 2 scalars (on x86-64 as lanes, W
/// components side by side, with about 2.5 D_MAX^2 lanes of scratch).
template <class S, int D_MAX, int K_MAX, int P_MAX>
struct GenericWorkspace {
  static_assert(D_MAX <= la::kMaxKernelN, "the dense kernels of core/linalg.hpp take D <= kMaxKernelN");
  static constexpr int kPacked = la::packed_size(D_MAX);
  static constexpr std::size_t uD = std::size_t(D_MAX), uK = std::size_t(K_MAX), uP = std::size_t(P_MAX),
                               uDD = uD * uD, uPacked = std::size_t(kPacked);
  S A[uP][uDD];     ///< frame j's A (row-major, stride D)
  S b[uP][uD];
  S Ainv[uP][uDD];  ///< A^-1 (stride D), or for gmr_then_product that of A's output block (stride D - 1)
  bool frame_valid[uP] = {};        ///< A, b, Ainv hold frames[j]
  bool frame_transformed[uP] = {};  ///< lam, eta, mean hold frame j's transforms (product_then_gmr)
  ReproductionOrder cache_order = ReproductionOrder::product_then_gmr;
#if BIPOSE_RT_SOA
  // The model's components side by side (product_then_gmr; filled on the
  // first call after reset(), so that only the generic path's users pay for
  // them): each precision's factor Z (Lambda = Z^T Z, packed lower) and mu.
  // Then the transforms per frame for W components at once, and the scratch
  // of one group: A^-1 broadcast to the lanes, Y = Z A^-1, one product's
  // joint precision (then its factor), its information vector, the
  // hemisphere rule's signs, u = L^-1 Lambda_yt and the outputs.
  static constexpr std::size_t uG = std::size_t(la::lane_groups<S>(K_MAX));
  bool model_lanes = false;                       ///< lane_prec_factor, lane_mu hold the model's
  la::Lanes<S> lane_prec_factor[uP][uG][uPacked];  ///< Z of component (j, g W + w); spare lanes repeat K - 1
  la::Lanes<S> lane_mu[uP][uG][uD];
  la::Lanes<S> lane_lam[uP][uG][uPacked];  ///< A^-T Lambda_jk A^-1
  la::Lanes<S> lane_eta[uP][uG][uD];       ///< its information vector, lam (A mu_jk + b)
  la::Lanes<S> lane_mean[uP][uG][uD];      ///< A mu_jk + b, only the rows of the model's quaternion blocks
  la::Lanes<S> lane_B[uDD];
  la::Lanes<S> lane_Y[uDD];
  la::Lanes<S> lane_M[uPacked];
  la::Lanes<S> lane_v[uD];
  la::Lanes<S> lane_sg[uD];
  la::Lanes<S> lane_u[uD];
  la::Lanes<S> lane_a[uD];
  la::Lanes<S> lane_inv_diag[uD];
#else
  S lam[uP][uK][uPacked];  ///< A^-T Lambda_jk A^-1
  S eta[uP][uK][uD];       ///< its information vector, lam (A mu_jk + b)
  S mean[uP][uK][uD];      ///< A mu_jk + b
#endif
  ComponentProducts<S, D_MAX, K_MAX> comp;
  // The products' marginals of t (product_then_gmr): mean, 1 / Sigma_tt and
  // log(pi_k) - 1/2 log(2 pi Sigma_tt), the GMR weights' terms.
  S comp_mu_t[uK];
  S comp_inv_stt[uK];
  S comp_lw0[uK];
  FrameRegression<S, D_MAX, K_MAX> gmr;
  S w[uK];       ///< GMR weights
  S M[uPacked];  ///< a product's joint precision, then its factor
  S v[uD];       ///< its information vector
  S lt[uPacked];  ///< gmr_then_product: one frame's precision in the world
  S e[uD];        ///< and its information vector
  S m0[uD];       ///< frame 0's world mean (the hemisphere reference)
  S inv_diag[uD];
  S G[2 * uDD];  ///< scratch: Gauss-Jordan, B^T A B, L^-1 A^-1
  S x[uD], y[uD];

  void reset() noexcept {
    comp.valid = false;
    for (int j = 0; j < P_MAX; ++j) frame_valid[j] = frame_transformed[j] = false;
#if BIPOSE_RT_SOA
    model_lanes = false;
#endif
  }
};

}  // namespace bipose
