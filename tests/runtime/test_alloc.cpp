// Zero heap allocations through load and 1e5 ticks (global operator new and
// malloc are counted by testkit/src/alloc_counter.cpp).
#include <catch2/catch.hpp>

#include "bipose/testkit/alloc_counter.hpp"
#include "bipose/runtime/reproducer.hpp"
#include "bipose/testkit/model_factory.hpp"
#include "property.hpp"

using namespace bipose;

namespace {
Reproducer<double, 16, 2> g_rep_d;
Reproducer<float, 16, 2> g_rep_f;
GenericWorkspace<double, 8, 8, 3> g_gws;
Model<double, 8, 8, 3> g_gmodel;

template <class S, class R>
std::size_t run(R& rep, const std::vector<std::uint8_t>& bytes, ReproductionOrder order, int ticks) {
  TickInput<S> in;
  in.left.p = Vec3<S>(S(0.3), S(0.2), S(0.1));
  in.right.p = Vec3<S>(S(0.3), S(-0.2), S(0.1));
  in.right.q = Quat<S>(S(0.5), S(0.5), S(0.5), S(0.5));
  in.object.p = Vec3<S>(S(0.6), S(0), S(0));
  TickOutput<S> out;
  bipose_test::AllocationScope scope;
  if (rep.load(bytes.data(), bytes.size(), order) != Status::ok) return 999999;
  for (int n = 0; n < ticks; ++n) {
    in.t = S(n) * S(1e-4);
    in.left.p[0] += S(1e-7);
    in.left.v[0] = S(0.01);
    if (n == ticks / 2) in.object.p[1] += S(0.001);  // one object move: recompute the cache
    rep.tick(in, out);
    if (!outputs_valid(out.status)) return 888888;
  }
  return scope.count();
}
}  // namespace

TEST_CASE("load + 1e5 ticks allocate nothing (double and float, both orders)", "[runtime][alloc]") {
  INFO("malloc hooked: " << bipose_test::malloc_hooked());
  auto g = bipose_test::rng(501);
  const auto bytes = bipose_test::make_model_file(g, bipose_test::FactoryOptions{});
  for (ReproductionOrder order : {ReproductionOrder::product_then_gmr, ReproductionOrder::gmr_then_product}) {
    CHECK(run<double>(g_rep_d, bytes, order, 100000) == 0);
    CHECK(run<float>(g_rep_f, bytes, order, 100000) == 0);
  }
}

TEST_CASE("generic evaluate allocates nothing", "[runtime][alloc]") {
  auto g = bipose_test::rng(502);
  bipose_test::FactoryOptions o;
  o.K = 6;
  o.P = 3;
  const auto bytes = bipose_test::make_model_file(g, o, false, 7);
  TaskFrame<double, 8> frames[3];
  for (int j = 0; j < 3; ++j) {
    frames[j].A = MatN<double, 8>::Identity(7, 7);
    frames[j].A(1, 2) = 0.3 * (j + 1);
    frames[j].b = VecN<double, 8>::Constant(7, 0.1 * j);
  }
  double out[6];
  for (ReproductionOrder order : {ReproductionOrder::product_then_gmr, ReproductionOrder::gmr_then_product}) {
    int bad = 0;
    bipose_test::AllocationScope scope;
    bad += g_gmodel.load(bytes.data(), bytes.size(), order) != Status::ok;
    g_gws.reset();
    for (int n = 0; n < 10000; ++n) {
      frames[0].b[1] = 1e-4 * n;  // frame 0 moves every call
      if (n % 1000 == 0) frames[1].A(2, 3) = 1e-3 * n;  // frame 1's A changes now and then: new A^-1
      bad += !outputs_valid(evaluate(g_gmodel, g_gws, frames, 1e-3 * n, out));
    }
    const std::size_t allocs = scope.count();
    CHECK(bad == 0);
    CHECK(allocs == 0);
  }
}
