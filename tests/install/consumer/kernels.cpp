// Links the installed bipose::runtime_kernels: the kernels are declared by the
// header and resolved from the library (BIPOSE_RUNTIME_COMPILED_KERNELS).
#include <bipose/runtime/bimanual_kernels.hpp>
#include <cstdio>

#if !defined(BIPOSE_RUNTIME_COMPILED_KERNELS)
#error "bipose::runtime_kernels must define BIPOSE_RUNTIME_COMPILED_KERNELS"
#endif

int main() {
  // Joint precision 2 I (15 x 15, packed lower) and information vector e_0:
  // conditioning on t gives 1/Sigma_tt = 2 and v = L^-1 eta_y = 0.
  double M[bipose::rt::pidx(14, 14) + 1] = {};
  double eta[15] = {1.0};
  for (int i = 0; i < 15; ++i) M[bipose::rt::pidx(i, i)] = 2.0;
  bipose::rt::ConditionedComponent<double> c;
  const bool ok = bipose::rt::packed_condition_on_time(M, eta, c);
  std::printf("consumer_kernels: ok %d, 1/Sigma_tt %.3g, v_0 %.3g\n", int(ok), c.inv_stt, c.v[0]);
  return ok && c.inv_stt == 2.0 && c.v[0] == 0.0 ? 0 : 1;
}
