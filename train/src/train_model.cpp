#include "bipose/train/train_model.hpp"

#include <utility>

#include "bipose/train/csv.hpp"
#include "bipose/train/model_io.hpp"

namespace bipose::train {

TrainingSet bimanual_set(const std::string& dir, const BimanualOptions& opt, const OutputFiles* outputs) {
  TrainingSet s;
  std::vector<BimanualDemo> demos = load_bimanual_dir(dir, s.warnings);
  if (outputs)
    for (const auto& d : demos) outputs->not_input(d.file);
  HemisphereRefs refs;
  s.data = preprocess_bimanual(demos, opt, refs, s.warnings);
  s.info = bimanual_info(opt, refs);
  return s;
}

bipose::ModelInfo generic_info(const GenericData& g) {
  bipose::ModelInfo info;
  info.schema = bipose::Schema::generic;
  info.Q = static_cast<std::uint16_t>(g.quats.size());
  for (std::size_t q = 0; q < g.quats.size(); ++q) {
    info.quat_start[q] = static_cast<std::uint16_t>(g.quats[q].start);
    for (int c = 0; c < 4; ++c) info.quat_ref[q][c] = g.quats[q].ref[c];
  }
  return info;
}

TrainingSet generic_set(const std::string& samples_csv, const std::string& frames_csv,
                        const std::vector<std::string>& quat_names, const OutputFiles* outputs) {
  if (outputs)
    for (const std::string& f : {samples_csv, frames_csv}) outputs->not_input(f);
  TrainingSet s;
  const GenericData g = load_generic(samples_csv, frames_csv, quat_names, &s.warnings);
  s.data = generic_tpdata(g);
  s.info = generic_info(g);
  return s;
}

int states_with_filled_bins(const TPData& data, int kmin, int kmax, Compat compat) {
  while (kmax > kmin && !time_bin_shortfall(data, kmax, compat).empty()) --kmax;
  return kmax;
}

TrainResult train_set(const TrainingSet& set, const TrainOptions& opt) {
  const TPData& data = set.data;
  const int kmax = opt.auto_states ? states_with_filled_bins(data, opt.kmin, opt.kmax, opt.em.compat) : opt.kmax;
  TrainResult r;
  if (opt.kmin == kmax) {
    EMOptions em = opt.em;
    em.K = opt.kmin;
    r.em = train_tpgmm(data, em);
  } else {
    Selection sel = select_states(data, opt.kmin, kmax, opt.em);
    r.table = std::move(sel.table);
    r.em = std::move(sel.best);
  }
  r.info = set.info;
  r.info.iterations = static_cast<std::uint32_t>(r.em.iterations);
  r.info.em_capped = r.em.capped;
  r.info.loglik = r.em.loglik;
  r.info.bic = bic(r.em.loglik, data.N(), r.em.model.K, r.em.model.P, r.em.model.D);
  r.bytes = model_bytes(r.em.model, r.info);
  return r;
}

}  // namespace bipose::train
