// Conformance with pbdlib-matlab v1.0 on ../shared/data/pbdlib-data02:
// `--compat pbdlib --reg 1e-4 --states 3` reproduces reference/*/model.json and
// both reference/*/regress.csv to 1e-9, through the library's host
// reproduction (a product, bipose::train::reproduce) and through the CLI; the
// same model file through testkit's dense reference (the one the runtime
// conforms to) reproduces both regress.csv too, so that reference is checked
// against pbdlib itself. Skips (WARN) when the shared directory is absent.
#include <catch2/catch.hpp>

#include "bipose/train/csv.hpp"
#include "bipose/train/generic.hpp"
#include "bipose/train/model_io.hpp"
#include "bipose/train/reproduce.hpp"
#include "bipose/train/train_model.hpp"
#include "bipose/testkit/reference.hpp"
#include "train_helpers.hpp"

using namespace bipose::train;
using namespace train_test;

namespace {
bool have_reference() {
  if (fs::exists(pbdlib_dir() + "/reference/product-then-gmr/model.json")) return true;
  WARN("pbdlib reference data absent (" << pbdlib_dir() << "): conformance skipped");
  return false;
}

EMResult train_reference() {
  const GenericData g = load_generic(pbdlib_dir() + "/samples.csv", pbdlib_dir() + "/frames.csv");
  EMOptions o;
  o.K = 3;
  o.reg = 1e-4;
  o.compat = Compat::pbdlib;
  return train_tpgmm(generic_tpdata(g), o);
}

double model_vs_json(const TPGMM& m, const Json& j) {
  REQUIRE(static_cast<int>(j["D"].num) == m.D);
  REQUIRE(static_cast<int>(j["K"].num) == m.K);
  REQUIRE(static_cast<int>(j["P"].num) == m.P);
  double e = 0.0;
  for (int k = 0; k < m.K; ++k) e = std::max(e, std::fabs(m.priors[std::size_t(k)] - j["priors"][std::size_t(k)].num));
  for (int p = 0; p < m.P; ++p)
    for (int k = 0; k < m.K; ++k)
      for (int r = 0; r < m.D; ++r) {
        e = std::max(e, std::fabs(m.m(p, k)[r] - j["mu"][std::size_t(p)][std::size_t(k)][std::size_t(r)].num));
        for (int c = 0; c < m.D; ++c)
          e = std::max(e, std::fabs(m.s(p, k)(r, c) -
                                    j["sigma"][std::size_t(p)][std::size_t(k)][std::size_t(r)][std::size_t(c)].num));
      }
  return e;
}

// Max abs difference over the reference's columns (matched by name).
double csv_vs_reference(const std::string& ours, const std::string& ref) {
  const CsvTable a = CsvTable::read(ours), b = CsvTable::read(ref);
  REQUIRE(a.rows() == b.rows());
  double e = 0.0;
  for (std::size_t c = 0; c < b.header().size(); ++c) {
    const int ac = a.require(b.header()[c]);
    for (std::size_t r = 0; r < b.rows(); ++r)
      e = std::max(e, std::fabs(a.number(r, ac) - b.number(r, static_cast<int>(c))));
  }
  return e;
}
}  // namespace

TEST_CASE("pbdlib conformance: model.json", "[train][conformance]") {
  if (!have_reference()) return;
  const EMResult r = train_reference();
  for (const char* order : {"product-then-gmr", "gmr-then-product"}) {
    const Json j = parse_json(read_text(pbdlib_dir() + "/reference/" + order + "/model.json"));
    CHECK(r.iterations == static_cast<int>(j["em_iterations"].num));
    const double e = model_vs_json(r.model, j);
    INFO("max |model - reference| = " << e);
    CHECK(e < 1e-9);
    std::vector<std::string> vars;
    for (const auto& v : j["vars"].arr) vars.push_back(v.str);
    CHECK(vars == r.model.vars);
  }
}

// pbdlib's reproduction input and, for both orders, its regress.csv: the largest
// |y[c] - regress.csv| over every row, y = repro(order, row), must stay below 1e-9.
template <class Repro>
void check_against_pbdlib_regress(const char* what, Repro repro) {
  const ReproInput in = load_repro(pbdlib_dir() + "/repro_input.csv", pbdlib_dir() + "/repro_frames.csv", 3, 2);
  for (bipose::ReproductionOrder o : {bipose::ReproductionOrder::product_then_gmr, bipose::ReproductionOrder::gmr_then_product}) {
    const CsvTable ref = CsvTable::read(pbdlib_dir() + "/reference/" + order_name(o) + "/regress.csv");
    REQUIRE(ref.rows() == in.input.size());
    double e = 0.0;
    for (std::size_t n = 0; n < in.input.size(); ++n) {
      const Eigen::VectorXd y = repro(o, in.input[n], in.frames[n]);
      for (int c = 0; c < 2; ++c) e = std::max(e, std::fabs(y[c] - ref.number(n, c)));
    }
    INFO(order_name(o) << ": max |" << what << " - pbdlib| = " << e);
    WARN(order_name(o) << ": max |" << what << " - pbdlib| = " << e);
    CHECK(e < 1e-9);
  }
}

TEST_CASE("pbdlib conformance: regress.csv in both orders (library)", "[train][conformance]") {
  if (!have_reference()) return;
  const EMResult r = train_reference();
  check_against_pbdlib_regress("regress", [&](bipose::ReproductionOrder o, double t, const std::vector<TaskFrame>& f) {
    // pbdlib's product-then-gmr weighs components by the product's marginal of t.
    return Eigen::VectorXd(reproduce(r.model, t, f, o, {}, TimeWeights::product_marginal).mu);
  });
}

TEST_CASE("pbdlib conformance: regress.csv in both orders (the dense reference, on the model file)",
          "[train][conformance]") {
  if (!have_reference()) return;
  const EMResult r = train_reference();
  const GenericData g = load_generic(pbdlib_dir() + "/samples.csv", pbdlib_dir() + "/frames.csv");
  const bipose_test::DenseReference dense(model_bytes(r.model, generic_info(g)));
  check_against_pbdlib_regress("dense reference", [&](bipose::ReproductionOrder o, double t,
                                                      const std::vector<TaskFrame>& frames) {
    std::vector<Eigen::MatrixXd> A;
    std::vector<Eigen::VectorXd> b;
    for (const TaskFrame& f : frames) {
      A.push_back(f.A);
      b.push_back(f.b);
    }
    return Eigen::VectorXd(dense.eval(o, A, b, t, false, /*product_marginal=*/true).x);
  });
}

TEST_CASE("pbdlib conformance through the CLI (train, inspect --json, regress)", "[train][conformance][cli]") {
  if (!have_reference()) return;
  TempDir d("conf");
  const std::string D = pbdlib_dir();
  const RunResult t = run_bipose("train --generic " + D + "/samples.csv " + D + "/frames.csv --compat pbdlib --reg 1e-4 --states 3 -o " +
                                 d.str("m.bin"));
  INFO(t.err);
  REQUIRE(t.code == 0);
  const RunResult j = run_bipose("inspect " + d.str("m.bin") + " --json");
  REQUIRE(j.code == 0);
  const Json ours = parse_json(j.out);
  const Json ref = parse_json(read_text(D + "/reference/product-then-gmr/model.json"));
  CHECK(ours["em_iterations"].num == ref["em_iterations"].num);
  TPGMM m = load_model(d.str("m.bin")).gmm;
  CHECK(model_vs_json(m, ref) < 1e-9);
  // The JSON itself round-trips the model to 1e-9 (17 digits, in fact exactly).
  for (int k = 0; k < 3; ++k) CHECK(ours["priors"][std::size_t(k)].num == m.priors[std::size_t(k)]);
  for (const char* order : {"product-then-gmr", "gmr-then-product"}) {
    const RunResult r = run_bipose("regress " + d.str("m.bin") + " --input " + D + "/repro_input.csv --frames " + D +
                                   "/repro_frames.csv --order " + order + " --compat pbdlib -o " + d.str("r.csv"));
    INFO(r.err);
    REQUIRE(r.code == 0);
    const CsvTable out = CsvTable::read(d.str("r.csv"));
    CHECK(out.header() == std::vector<std::string>{"t", "x1", "x2"});
    const double e = csv_vs_reference(d.str("r.csv"), D + "/reference/" + order + "/regress.csv");
    INFO(order << ": max |regress - reference| = " << e);
    CHECK(e < 1e-9);
  }
}
