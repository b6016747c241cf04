// `bipose demos -o DIR [--seed S] [--count N] [--noise SIGMA] [--rate HZ]
//               [--offset-var M] [--amplitude-var S] [--stance-yaw-var DEG] [--quiet]`:
// kinesthetic-like sweep demonstrations from the Simbody plant, one bimanual
// demonstration CSV per demonstration (DIR/demo_01.csv, ...).
#include <sys/stat.h>

#include <cerrno>
#include <cstdio>
#include <cmath>
#include <cstring>
#include <sstream>
#include <string>
#include <vector>

#include "bipose/sim/demos.hpp"
#include "bipose/train/files.hpp"
#include "cli.hpp"

namespace {

void make_dir(const std::string& dir) {
  std::string cur;
  for (size_t i = 0; i <= dir.size(); ++i) {
    if (i == dir.size() || dir[i] == '/') {
      if (!cur.empty() && ::mkdir(cur.c_str(), 0755) != 0 && errno != EEXIST)
        throw std::runtime_error("cannot create directory " + cur + ": " + std::strerror(errno));
    }
    if (i < dir.size()) cur += dir[i];
  }
}

std::string help() {
  using bipose_cli::format;
  const bipose::sim::DemoConfig d;
  return format("usage: bipose demos -o DIR [options]\n\n"
                "Kinesthetic-like sweep demonstrations from the Simbody plant, one bimanual CSV per\n"
                "demonstration (DIR/demo_01.csv, ...; docs/simulation.md). A seed reproduces a set exactly.\n\n"
                "options:\n"
                "  -o DIR                output directory, created (required)\n"
                "  --seed S              0..2^63-1 (default %llu)\n"
                "  --count N             demonstrations, 1..99 (default %d)\n"
                "  --noise SIGMA         sensor noise: positions SIGMA [m], orientations 5 SIGMA [rad], >= 0 "
                "(default %g)\n"
                "  --rate HZ             recorded samples per second, (0, 1000] (default %g)\n"
                "  --offset-var M        sigma of the sweep's offset [m] (default %g)\n"
                "  --amplitude-var S     sigma of the swing-amplitude scale [1] (default %g)\n"
                "  --stance-yaw-var DEG  sigma of the whole stance's yaw [deg], [0, 30] (default %g)\n"
                "  --quiet               no progress lines\n",
                static_cast<unsigned long long>(d.seed), d.count, d.noise, d.rate, d.offset_var, d.amplitude_var,
                d.stance_yaw_var);
}

int run_demos(const bipose_cli::Args& args) {
  using namespace bipose_cli;
  ArgParser ap(args);
  std::string out, v;
  if (!ap.option("-o", out))
    throw UsageError("usage: bipose demos -o DIR [--seed S] [--count N] [--noise SIGMA] [--rate HZ]");
  bipose::sim::DemoConfig cfg;
  if (ap.option("--seed", v)) {
    cfg.seed = static_cast<std::uint64_t>(parse_int("--seed", v, 0, LLONG_MAX));
  }
  if (ap.option("--count", v)) {
    cfg.count = static_cast<int>(parse_int("--count", v, 1, 99));
  }
  if (ap.option("--noise", v)) {
    cfg.noise = parse_double("--noise", v);
    if (!(cfg.noise >= 0)) throw UsageError("--noise must be >= 0");
  }
  if (ap.option("--rate", v)) {
    cfg.rate = parse_double("--rate", v);
    if (!(cfg.rate > 0 && cfg.rate <= 1000)) throw UsageError("--rate must be in (0, 1000]");
  }
  if (ap.option("--offset-var", v)) cfg.offset_var = parse_double("--offset-var", v);
  if (ap.option("--amplitude-var", v)) cfg.amplitude_var = parse_double("--amplitude-var", v);
  if (ap.option("--stance-yaw-var", v)) {
    cfg.stance_yaw_var = parse_double("--stance-yaw-var", v);
    if (!(cfg.stance_yaw_var >= 0 && cfg.stance_yaw_var <= 30)) throw UsageError("--stance-yaw-var must be in [0, 30] degrees");
  }
  const bool quiet = ap.flag("--quiet");
  if (!ap.positionals().empty()) throw UsageError("unexpected argument");
  make_dir(out);
  // Every file is checked before the (slow) generation and written together.
  bipose_train::OutputFiles outputs;
  std::vector<std::string> paths;
  for (int k = 0; k < cfg.count; ++k) {
    char name[32];
    std::snprintf(name, sizeof name, "/demo_%02d.csv", k + 1);
    paths.push_back(out + name);
    outputs.add(paths.back(), "-o");
  }
  const auto demos = bipose::sim::generate_demos(cfg);
  if (demos.size() != outputs.size()) throw std::runtime_error("demos: generated " + std::to_string(demos.size()) +
                                                               " demonstrations, expected " + std::to_string(cfg.count));
  std::vector<std::string> contents;
  for (const auto& d : demos) {
    std::ostringstream f;
    bipose::sim::write_demo_csv(f, d);
    contents.push_back(f.str());
  }
  outputs.commit(contents);
  for (size_t k = 0; k < demos.size(); ++k) {
    const std::string& path = paths[k];
    if (!quiet) {
      const auto& o = demos[k].object;
      std::printf("%s: %zu samples, object p=(%.3f, %.3f, %.3f) yaw=%.1f deg, stance %.2f deg, tracking err %.2g m, grip err %.2g m\n",
                  path.c_str(), demos[k].samples.size(), o.p[0], o.p[1], o.p[2],
                  2.0 * std::atan2(o.q[3], o.q[0]) * 180.0 / 3.14159265358979,
                  demos[k].stance_yaw * 180.0 / 3.14159265358979, demos[k].max_tracking_error,
                  demos[k].max_constraint_error);
    }
  }
  return 0;
}

}  // namespace
BIPOSE_SUBCOMMAND(sim_demos, "demos", "generate sweep demonstrations in the Simbody plant (-o DIR)", run_demos, help);
