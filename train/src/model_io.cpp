#include "bipose/train/model_io.hpp"

#include <cmath>
#include <cstdio>
#include <sstream>
#include <stdexcept>

#include "bipose/train/csv.hpp"

namespace bipose::train {

std::vector<std::uint8_t> model_bytes(const TPGMM& model, bipose::ModelInfo info) {
  if (model.D < 2 || model.D > kHostDMax || model.K < 1 || model.K > kHostKMax || model.P < 1 || model.P > kHostPMax)
    throw std::runtime_error("model dimensions outside D 2.." + std::to_string(kHostDMax) + ", K 1.." +
                             std::to_string(kHostKMax) + ", P 1.." + std::to_string(kHostPMax));
  info.D = static_cast<std::uint16_t>(model.D);
  info.K = static_cast<std::uint16_t>(model.K);
  info.P = static_cast<std::uint16_t>(model.P);
  info.reg = model.reg;
  const std::size_t D = std::size_t(model.D), K = std::size_t(model.K), P = std::size_t(model.P);
  std::vector<double> mu(P * K * D), sigma(P * K * D * D);
  for (std::size_t j = 0; j < P; ++j)
    for (std::size_t k = 0; k < K; ++k) {
      const Eigen::VectorXd& m = model.m(static_cast<int>(j), static_cast<int>(k));
      const Eigen::MatrixXd& s = model.s(static_cast<int>(j), static_cast<int>(k));
      for (std::size_t d = 0; d < D; ++d) mu[(j * K + k) * D + d] = m[static_cast<Eigen::Index>(d)];
      for (std::size_t r = 0; r < D; ++r)
        for (std::size_t c = 0; c < D; ++c)
          sigma[((j * K + k) * D + r) * D + c] = s(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(c));
    }
  std::vector<const char*> names(D, nullptr);
  for (std::size_t d = 0; d < D && d < model.vars.size(); ++d) {
    // The writer's rule (bad_var_name), said with the variable.
    const std::string& v = model.vars[d];
    const std::string at = "model writer: bad_var_name: variable " + std::to_string(d) + " name '" + v + "' ";
    if (v.empty() || v.size() > std::size_t(bipose::kVarNameMax))
      throw std::runtime_error(at + "is " + std::to_string(v.size()) + " bytes; a model keeps 1.." +
                               std::to_string(bipose::kVarNameMax));
    for (char ch : v)
      if (!bipose::var_name_char(ch)) throw std::runtime_error(at + var_name_byte_error(ch));
    names[d] = v.c_str();
  }
  std::vector<std::uint8_t> out(bipose::model_file_size(info));
  std::size_t written = 0;
  const bipose::Status st =
      bipose::write_model(info, names.data(), model.priors.data(), mu.data(), sigma.data(), out.data(), out.size(), &written);
  if (st != bipose::Status::ok) throw std::runtime_error(std::string("model writer: ") + bipose::status_name(st));
  out.resize(written);
  // Never write what cannot be read back.
  (void)parse_model("<new model>", out);
  return out;
}

void save_model(const std::string& path, const TPGMM& model, const bipose::ModelInfo& info) {
  write_file_atomic(path, model_bytes(model, info));
}

HostModel parse_model(const std::string& name, const std::vector<std::uint8_t>& bytes) {
  bipose::ModelView v;
  const bipose::Status st = bipose::read_model<kHostDMax, kHostKMax, kHostPMax>(bytes.data(), bytes.size(), v);
  if (st != bipose::Status::ok)
    throw std::runtime_error(name + ": not a valid bipose model (" + bipose::status_name(st) + ")");
  HostModel h;
  h.info = v.info;
  bipose::ModelView vf;
  h.float_status = bipose::read_model<kHostDMax, kHostKMax, kHostPMax, float>(bytes.data(), bytes.size(), vf);
  TPGMM& g = h.gmm;
  g = TPGMM::zeros(v.info.D, v.info.K, v.info.P);
  g.reg = v.info.reg;
  for (int d = 0; d < g.D; ++d) {
    char buf[bipose::kVarNameLen];
    v.name(d, buf);
    g.vars.emplace_back(buf);
  }
  for (int k = 0; k < g.K; ++k) g.priors[std::size_t(k)] = v.prior(k);
  for (int j = 0; j < g.P; ++j)
    for (int k = 0; k < g.K; ++k) {
      for (int d = 0; d < g.D; ++d) g.m(j, k)[d] = v.mu(j, k, d);
      for (int r = 0; r < g.D; ++r)
        for (int c = 0; c < g.D; ++c) g.s(j, k)(r, c) = v.sigma(j, k, r, c);
    }
  return h;
}

std::size_t host_max_model_bytes() {
  bipose::ModelInfo in;
  in.scalar = bipose::PayloadScalar::f64;
  in.D = kHostDMax;
  in.K = kHostKMax;
  in.P = kHostPMax;
  return bipose::model_file_size(in);
}

std::vector<std::uint8_t> read_model_bytes(const std::string& path) {
  const std::vector<std::uint8_t> bytes = read_file_bytes(path, host_max_model_bytes(), "model file");
  if (bytes.empty()) throw InputError(path + ": empty file, not a bipose model");
  return bytes;
}

void warn_float(std::FILE* f, const std::string& tool, const std::string& path, const HostModel& m) {
  std::fprintf(f, "%s: warning: %s is refused in float arithmetic (%s); a float runtime cannot load it\n", tool.c_str(),
               path.c_str(), bipose::status_name(m.float_status));
}

HostModel load_model(const std::string& path) { return parse_model(path, read_model_bytes(path)); }

const char* frame_kind_name(bipose::FrameKind k) {
  switch (k) {
    case bipose::FrameKind::partner: return "partner";
    case bipose::FrameKind::object: return "object";
    default: return "generic";
  }
}

std::string frame_name(const bipose::ModelInfo& info, int j) {
  const bipose::FrameKind k = info.frame_kind[j];
  return k == bipose::FrameKind::generic ? "generic" + std::to_string(j) : frame_kind_name(k);
}

std::string var_name_byte_error(char ch) {
  const unsigned char u = static_cast<unsigned char>(ch);
  char buf[128];
  if (u > 0x20 && u < 0x7F)
    std::snprintf(buf, sizeof buf, "has the byte '%c' (0x%02X)", ch, unsigned(u));
  else
    std::snprintf(buf, sizeof buf, "has the byte 0x%02X", unsigned(u));
  return std::string(buf) + "; a variable name is printable ASCII without space or any of " +
         bipose::kVarNameForbidden + " (it must read back from CSV, JSON and C++ comments)";
}

namespace {
// A JSON string: quote and backslash escaped, every byte outside printable
// ASCII as \u00XX (the reader admits printable ASCII names only, so this is
// a guard: the output is valid JSON whatever the bytes).
std::string jstr(const std::string& s) {
  std::string o = "\"";
  for (char c : s) {
    const unsigned char u = static_cast<unsigned char>(c);
    if (c == '"' || c == '\\') {
      o += '\\';
      o += c;
    } else if (u < 0x20 || u >= 0x7F) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\u%04x", unsigned(u));
      o += buf;
    } else {
      o += c;
    }
  }
  return o + "\"";
}
// A JSON number: 17 significant digits; a non-finite value is null (JSON has
// no NaN or Inf; the reader refuses non-finite values, so this is a guard).
std::string jnum(double v) { return std::isfinite(v) ? format_double(v) : std::string("null"); }
}  // namespace

std::string model_json(const HostModel& m) {
  const TPGMM& g = m.gmm;
  const bipose::ModelInfo& in = m.info;
  std::ostringstream o;
  o << "{\n";
  o << "  \"schema\": " << (in.schema == bipose::Schema::bimanual ? "\"bimanual\"" : "\"generic\"") << ",\n";
  o << "  \"scalar\": " << (in.scalar == bipose::PayloadScalar::f32 ? "\"float32\"" : "\"float64\"") << ",\n";
  o << "  \"D\": " << g.D << ",\n  \"K\": " << g.K << ",\n  \"P\": " << g.P << ",\n";
  o << "  \"vars\": [";
  for (int d = 0; d < g.D; ++d) o << (d ? ", " : "") << jstr(g.vars[std::size_t(d)]);
  o << "],\n  \"frame_kind\": [";
  for (int j = 0; j < g.P; ++j) o << (j ? ", " : "") << '"' << frame_kind_name(in.frame_kind[j]) << '"';
  o << "],\n  \"quat_start\": [";
  for (int q = 0; q < in.Q; ++q) o << (q ? ", " : "") << in.quat_start[q];
  o << "],\n  \"quat_ref\": [";
  for (int q = 0; q < in.Q; ++q) {
    o << (q ? ", " : "") << "[";
    for (int c = 0; c < 4; ++c) o << (c ? ", " : "") << jnum(in.quat_ref[q][c]);
    o << "]";
  }
  o << "],\n  \"gains\": {";
  const char* arm[2] = {"left", "right"};
  const char* gn[4] = {"kp", "kv", "ko", "kw"};
  for (int a = 0; a < 2; ++a) {
    o << (a ? ", " : "") << '"' << arm[a] << "\": {";
    for (int k = 0; k < 4; ++k) {
      o << (k ? ", " : "") << '"' << gn[k] << "\": [";
      for (int i = 0; i < 3; ++i) o << (i ? ", " : "") << jnum(in.gains[a][k][i]);
      o << "]";
    }
    o << "}";
  }
  o << "},\n";
  o << "  \"em_iterations\": " << in.iterations << ",\n";
  o << "  \"em_converged\": " << (in.em_capped ? "false" : "true") << ",\n";
  o << "  \"loglik\": " << jnum(in.loglik) << ",\n";
  o << "  \"bic\": " << jnum(in.bic) << ",\n";
  o << "  \"reg\": " << jnum(in.reg) << ",\n";
  o << "  \"format_version\": " << in.version << ",\n";
  o << "  \"max_attractor_speed\": [" << jnum(in.max_attractor_speed[0]) << ", " << jnum(in.max_attractor_speed[1])
    << "],\n";
  o << "  \"max_attractor_rate\": [" << jnum(in.max_attractor_rate[0]) << ", " << jnum(in.max_attractor_rate[1])
    << "],\n";
  o << "  \"priors\": [";
  for (int k = 0; k < g.K; ++k) o << (k ? ", " : "") << jnum(g.priors[std::size_t(k)]);
  o << "],\n  \"mu\": [";
  for (int j = 0; j < g.P; ++j) {
    o << (j ? ",\n    [" : "\n    [");
    for (int k = 0; k < g.K; ++k) {
      o << (k ? ", [" : "[");
      for (int d = 0; d < g.D; ++d) o << (d ? ", " : "") << jnum(g.m(j, k)[d]);
      o << "]";
    }
    o << "]";
  }
  o << "\n  ],\n  \"sigma\": [";
  for (int j = 0; j < g.P; ++j) {
    o << (j ? ",\n    [" : "\n    [");
    for (int k = 0; k < g.K; ++k) {
      o << (k ? ",\n     [" : "\n     [");
      for (int r = 0; r < g.D; ++r) {
        o << (r ? ", [" : "[");
        for (int c = 0; c < g.D; ++c) o << (c ? ", " : "") << jnum(g.s(j, k)(r, c));
        o << "]";
      }
      o << "]";
    }
    o << "]";
  }
  o << "\n  ]\n}\n";
  return o.str();
}

std::string model_summary(const HostModel& m, const std::string& path) {
  const TPGMM& g = m.gmm;
  const bipose::ModelInfo& in = m.info;
  std::ostringstream o;
  char buf[256];
  o << path << ": bipose model, format " << in.version << ", schema "
    << (in.schema == bipose::Schema::bimanual ? "bimanual" : "generic") << ", "
    << (in.scalar == bipose::PayloadScalar::f32 ? "float32" : "float64") << "\n";
  o << "  D = " << g.D << " variables:";
  for (const auto& v : g.vars) o << " " << v;
  o << "\n  K = " << g.K << " states, P = " << g.P << " frames:";
  for (int j = 0; j < g.P; ++j) o << " " << frame_name(in, j);
  std::snprintf(buf, sizeof buf, "\n  training: %u EM iterations%s, average log-likelihood %.6g, BIC %.6g, reg %.3g\n",
                unsigned(in.iterations), in.em_capped ? " (stopped at --max-iter, not converged)" : "", in.loglik,
                in.bic, in.reg);
  o << buf;
  for (int q = 0; q < in.Q; ++q) {
    std::snprintf(buf, sizeof buf, "  hemisphere reference %d (xi[%u]): [%.6f, %.6f, %.6f, %.6f]\n", q,
                  unsigned(in.quat_start[q]), in.quat_ref[q][0], in.quat_ref[q][1], in.quat_ref[q][2], in.quat_ref[q][3]);
    o << buf;
  }
  if (in.schema == bipose::Schema::bimanual) {
    const char* arm[2] = {"left", "right"};
    for (int a = 0; a < 2; ++a) {
      std::snprintf(buf, sizeof buf, "  gains %-5s kp [%g %g %g] kv [%g %g %g] ko [%g %g %g] kw [%g %g %g]\n", arm[a],
                    in.gains[a][0][0], in.gains[a][0][1], in.gains[a][0][2], in.gains[a][1][0], in.gains[a][1][1],
                    in.gains[a][1][2], in.gains[a][2][0], in.gains[a][2][1], in.gains[a][2][2], in.gains[a][3][0],
                    in.gains[a][3][1], in.gains[a][3][2]);
      o << buf;
    }
    for (int a = 0; a < 2; ++a) {
      const double v = in.max_attractor_speed[a], w = in.max_attractor_rate[a];
      std::snprintf(buf, sizeof buf, "  attractor guard %-5s %s m/s, %s rad/s%s\n", arm[a],
                    v > 0 ? format_g6(v).c_str() : "none", w > 0 ? format_g6(w).c_str() : "none",
                    in.version < 2 ? " (format 1: no guard)" : "");
      o << buf;
    }
  }
  o << "  state  prior     " << g.vars[0] << "-centre   (frame 0)\n";
  for (int k = 0; k < g.K; ++k) {
    std::snprintf(buf, sizeof buf, "  %5d  %.5f  %.6g\n", k, g.priors[std::size_t(k)], g.m(0, k)[0]);
    o << buf;
  }
  return o.str();
}

}  // namespace bipose::train
