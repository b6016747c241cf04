// The reproduction order: one enum for the trainer's host reproduction, the
// runtime and the tools, with its command-line names.
#pragma once

#include <cstdint>
#include <cstring>

namespace bipose {

/// product_then_gmr: product of the linearly transformed Gaussians (eq. 4) per
/// component, then GMR on t (the paper's, the default). gmr_then_product: GMR on t
/// in every frame, then the product of the transformed per-frame outputs
/// (pbdlib-matlab v1.0). Chosen at load.
enum class ReproductionOrder : std::uint8_t { product_then_gmr, gmr_then_product };

/// "product-then-gmr" | "gmr-then-product" (the tools' --order values).
constexpr const char* order_name(ReproductionOrder o) noexcept {
  return o == ReproductionOrder::product_then_gmr ? "product-then-gmr" : "gmr-then-product";
}

/// The order named `name` (order_name's text); false and `out` unchanged otherwise.
inline bool order_from_name(const char* name, ReproductionOrder& out) noexcept {
  if (name == nullptr) return false;
  for (ReproductionOrder o : {ReproductionOrder::product_then_gmr, ReproductionOrder::gmr_then_product})
    if (std::strcmp(name, order_name(o)) == 0) {
      out = o;
      return true;
    }
  return false;
}

}  // namespace bipose
