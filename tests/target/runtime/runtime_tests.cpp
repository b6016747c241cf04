// The float runtime on the target (Cortex-M4F / M7 under QEMU): load an
// exported model (model_k10p2.cpp, `bipose export`), both orders, ticks with
// moving arms, sign invariance, faults, a corrupted copy refused. The linked
// image is also the input of scripts/check-no-heap.sh (no heap symbols, no
// double soft-float).
#include <cstring>

#include "bipose/runtime/reproducer.hpp"
#include "target_check.hpp"

extern const std::uint8_t bipose_target_model[];
extern const std::size_t bipose_target_model_size;

using namespace bipose;
using S = float;

namespace {
Reproducer<S, 10, 2> g_rep, g_rep2;
std::uint8_t g_copy[32768];  // room for the embedded model, whatever its format's header size

bool finite(const TickOutput<S>& o) {
  return o.left.attractor_p.allFinite() && o.left.attractor_q.allFinite() && o.left.acc_lin.allFinite() &&
         o.left.acc_ang.allFinite() && o.right.attractor_p.allFinite() && o.right.attractor_q.allFinite() &&
         o.right.acc_lin.allFinite() && o.right.acc_ang.allFinite();
}
bool same(const TickOutput<S>& a, const TickOutput<S>& b) {
  return a.left.attractor_p == b.left.attractor_p && a.left.attractor_q == b.left.attractor_q &&
         a.left.acc_lin == b.left.acc_lin && a.left.acc_ang == b.left.acc_ang &&
         a.right.attractor_p == b.right.attractor_p && a.right.attractor_q == b.right.attractor_q &&
         a.right.acc_lin == b.right.acc_lin && a.right.acc_ang == b.right.acc_ang;
}
}  // namespace

int main() {
  const ReproductionOrder orders[2] = {ReproductionOrder::product_then_gmr, ReproductionOrder::gmr_then_product};
  for (ReproductionOrder order : orders) {
    TARGET_CHECK(g_rep.load(bipose_target_model, bipose_target_model_size, order) == Status::ok);
    TARGET_CHECK(g_rep2.load(bipose_target_model, bipose_target_model_size, order) == Status::ok);
    TickInput<S> in;
    in.left.p = Vec3<S>(0.5f, 0.3f, 0.2f);
    in.right.p = Vec3<S>(0.5f, -0.3f, 0.25f);
    in.right.q = Quat<S>(0.2f, 0.1f, 0.95f, 0.2f).normalized();
    in.object.p = Vec3<S>(0.9f, 0.0f, -0.1f);
    TickOutput<S> out, out2;
    int ok = 0, finite_n = 0, same_n = 0;
    for (int n = 0; n < 200; ++n) {
      in.t = S(n) * 0.04f;
      in.left.p[0] = 0.5f + 0.001f * S(n);
      in.left.q = qexp<S>(Vec3<S>(0.01f * S(n), 0.2f, 0.0f));
      ok += outputs_valid(g_rep.tick(in, out));  // time_clamped near the ends of the model's range
      finite_n += finite(out);
      TickInput<S> flipped = in;
      flipped.left.q = -flipped.left.q;
      if (n % 2) flipped.object.q = -flipped.object.q;
      g_rep2.tick(flipped, out2);
      same_n += same(out, out2);
    }
    TARGET_CHECK(ok == 200);
    TARGET_CHECK(finite_n == 200);
    TARGET_CHECK(same_n == 200);
    // Faults: distinct status, finite output, recovery.
    TickInput<S> bad = in;
    bad.t += 0.001f;
    bad.right.v[1] = __builtin_nanf("");
    TARGET_CHECK(g_rep.tick(bad, out) == Status::non_finite_input && finite(out));
    bad = in;
    bad.t -= 1.0f;
    TARGET_CHECK(g_rep.tick(bad, out) == Status::time_backwards && finite(out));
    in.t += 0.002f;
    TARGET_CHECK(g_rep.tick(in, out) == Status::ok);
  }
  // A corrupted copy is refused with the right status.
  TARGET_CHECK(bipose_target_model_size <= sizeof g_copy);
  std::memcpy(g_copy, bipose_target_model, bipose_target_model_size);
  g_copy[1000] ^= 0x04;
  TARGET_CHECK(g_rep.load(g_copy, bipose_target_model_size) == Status::crc_mismatch);
  TARGET_CHECK(!g_rep.loaded());
  TARGET_CHECK(g_rep.load(g_copy, 100) == Status::size_mismatch);
  return bipose_target::finish("runtime_tests (target)");
}
