// `bipose demos -o DIR [options]` (`bipose demos --help`):
// kinesthetic-like sweep demonstrations from the Simbody plant, one bimanual
// demonstration CSV per demonstration (DIR/demo_01.csv, ...).
#include <sys/stat.h>

#include <algorithm>
#include <climits>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include "bipose/sim/demos.hpp"
#include "bipose/train/bimanual.hpp"
#include "bipose/train/files.hpp"
#include "cli.hpp"

namespace {

// Every demonstration must be one `bipose train` reads: at least
// kMinDemoRows rows (train/include/bipose/train/bimanual.hpp), checked from
// the sample counts before any simulation.
// The fewest rows any demonstration of `cfg` has, and that demonstration's
// written duration.
long fewest_rows(const bipose::sim::DemoConfig& cfg, double* duration) {
  long fewest = LONG_MAX;
  for (const auto& var : bipose::sim::demo_variations(cfg)) {
    const long n = bipose::sim::demo_sample_count(cfg, var);
    if (n < fewest) {
      fewest = n;
      if (duration) *duration = bipose::sim::demo_written_duration(cfg, var);
    }
  }
  return fewest;
}

void check_rows(const bipose::sim::DemoConfig& cfg) {
  double shortest = 0;
  const long fewest = fewest_rows(cfg, &shortest);
  if (fewest >= bipose::train::kMinDemoRows) return;
  // The least rate to suggest: three significant digits, rounded up and
  // checked with the same count, so that the rate printed is one accepted.
  bipose::sim::DemoConfig c = cfg;
  const double need = (bipose::train::kMinDemoRows - 1) / shortest;
  const double unit = std::pow(10.0, std::floor(std::log10(need)) - 2);
  for (double k = std::ceil(need / unit - 1e-6); k < 2000; ++k) {
    c.rate = std::strtod(bipose::cli::format("%.3g", k * unit).c_str(), nullptr);  // as printed
    if (fewest_rows(c, nullptr) >= bipose::train::kMinDemoRows) break;
  }
  throw bipose::cli::UsageError(bipose::cli::format(
      "--rate %g: a demonstration of %g s would have %ld row(s); bipose train needs at least %d per demonstration "
      "(--rate %.3g or more)",
      cfg.rate, shortest, fewest, bipose::train::kMinDemoRows, c.rate));
}

// A new set never joins an old one: `bipose train DIR` would learn from both.
// Refused rather than replaced: replacing would delete files the user may
// want (a recording of their own named demo_01.csv), and refusing costs one
// `rm` or another folder name. What counts as a demonstration is train's rule
// (demonstration_name: *.csv, and the names train refuses, such as *.CSV).
void check_no_demonstrations(const std::string& dir) {
  struct stat st;
  if (::stat(dir.c_str(), &st) != 0 || !S_ISDIR(st.st_mode)) return;  // NewDirectories reports the rest
  std::error_code ec;
  std::vector<std::string> found;
  for (const auto& e : std::filesystem::directory_iterator(dir, ec))
    if (bipose::train::demonstration_name(e.path().filename().string()) != 0) found.push_back(e.path().filename().string());
  if (ec) throw std::runtime_error(dir + " (-o): cannot list directory (" + ec.message() + ")");
  if (found.empty()) return;
  std::sort(found.begin(), found.end());
  throw std::runtime_error(dir + " (-o): already holds demonstrations (" + found[0] +
                           (found.size() > 1 ? " and " + std::to_string(found.size() - 1) + " more" : std::string()) +
                           "); bipose demos writes a set into a new or demonstration-free folder, so that bipose "
                           "train never mixes two sets: remove them or choose another folder");
}

// Defaults are DemoConfig's (sim/include/bipose/sim/demos.hpp), printed from it.
std::string help() {
  const bipose::sim::DemoConfig d;
  return bipose::cli::format(
      "usage: bipose demos -o DIR [options]\n\n"
      "Kinesthetic-like sweep demonstrations from the Simbody plant, one bimanual CSV per\n"
      "demonstration (DIR/demo_01.csv, ...; docs/simulation.md).\n\noptions:\n"
      "  -o DIR                 output directory, created (required)\n"
      "  --seed S               seed of every draw (default %llu); the same seed gives the same files\n"
      "  --count N              demonstrations, 1..99 (default %d)\n"
      "  --rate HZ              recorded samples per second, (0, 1000] (default %g)\n"
      "  --noise SIGMA          sensor noise: SIGMA m on positions, 5 SIGMA rad on orientations, >= 0 (default %g)\n"
      "The demonstrator's variability, each spread evenly over +-VALUE across the demonstrations:\n"
      "  --stroke-length F      swing amplitude, relative, [0, 0.5] (default +-%g)\n"
      "  --stroke-direction DEG stroke direction: the broom and both hands turned about the vertical\n"
      "                         through the Cardan between the marks, [0, 30] deg (default +-%g)\n"
      "  --stroke-centre DEG    swing angle the stroke is centred on, [0, 20] deg (default +-%g)\n"
      "  --stroke-curvature DEG bow of the stroke at full swing, [0, 15] deg (default +-%g)\n"
      "  --placement M          formation offset along the area's x1, x2, [0, 0.1] m (default +-%g)\n"
      "  --duration-var F       duration, relative, [0, 0.3] (default +-%g)\n"
      "  --mark-ramp S          placement variations blend in after the start mark and out before\n"
      "                         the end mark over S seconds, [0.1, 3] s (default %g)\n"
      "  --time-align scale|none  scale: t is the nominal time axis (real time / duration scale);\n"
      "                         none: real time (default scale)\n"
      "  --stance-yaw-var DEG   sigma of a turn of the whole sweep about the vertical through the\n"
      "                         Cardan's start, [0, 30] deg (default %g)\n"
      "  --quiet                no per-demonstration lines\n",
      static_cast<unsigned long long>(d.seed), d.count, d.rate, d.noise, d.stroke_length, d.stroke_direction,
      d.stroke_centre, d.stroke_curvature, d.placement, d.duration_var, d.plant.geometry.mark_ramp,
      d.stance_yaw_var);
}

double ranged(bipose::cli::ArgParser& ap, const char* name, double lo, double hi, double current, const char* unit) {
  std::string v;
  if (!ap.option(name, v)) return current;
  const double x = bipose::cli::parse_double(name, v);
  if (!(x >= lo && x <= hi)) {
    char buf[160];
    std::snprintf(buf, sizeof buf, "%s must be in [%g, %g]%s%s, got %s", name, lo, hi, *unit ? " " : "", unit, v.c_str());
    throw bipose::cli::UsageError(buf);
  }
  return x;
}

int run_demos(const bipose::cli::Args& args) {
  using namespace bipose::cli;
  ArgParser ap(args);
  std::string out, v;
  bipose::sim::DemoConfig cfg;
  if (!ap.option("-o", out)) throw UsageError("usage: bipose demos -o DIR [options] (bipose demos --help)");
  if (ap.option("--seed", v)) {
    cfg.seed = static_cast<std::uint64_t>(parse_int("--seed", v, 0, LLONG_MAX));
  }
  if (ap.option("--count", v)) {
    cfg.count = static_cast<int>(parse_int("--count", v, 1, 99));
  }
  cfg.noise = ranged(ap, "--noise", 0.0, 1.0, cfg.noise, "m");
  if (ap.option("--rate", v)) {
    cfg.rate = parse_double("--rate", v);
    if (!(cfg.rate > 0 && cfg.rate <= 1000)) throw UsageError("--rate must be in (0, 1000] Hz");
  }
  cfg.stroke_length = ranged(ap, "--stroke-length", 0.0, 0.5, cfg.stroke_length, "");
  cfg.stroke_direction = ranged(ap, "--stroke-direction", 0.0, 30.0, cfg.stroke_direction, "deg");
  cfg.stroke_centre = ranged(ap, "--stroke-centre", 0.0, 20.0, cfg.stroke_centre, "deg");
  cfg.stroke_curvature = ranged(ap, "--stroke-curvature", 0.0, 15.0, cfg.stroke_curvature, "deg");
  cfg.placement = ranged(ap, "--placement", 0.0, 0.1, cfg.placement, "m");
  cfg.duration_var = ranged(ap, "--duration-var", 0.0, 0.3, cfg.duration_var, "");
  cfg.plant.geometry.mark_ramp = ranged(ap, "--mark-ramp", 0.1, 3.0, cfg.plant.geometry.mark_ramp, "s");
  if (ap.option("--time-align", v)) {
    if (v != "scale" && v != "none") throw UsageError("--time-align must be scale or none, got " + v);
    cfg.time_align = v == "scale";
  }
  cfg.stance_yaw_var = ranged(ap, "--stance-yaw-var", 0.0, 30.0, cfg.stance_yaw_var, "deg");
  const bool quiet = ap.flag("--quiet");
  if (!ap.positionals().empty()) throw UsageError("unexpected argument");
  check_rows(cfg);
  check_no_demonstrations(out);
  // The folder (and missing parents) removed again if the command fails or
  // is ended by a signal before the set is complete.
  bipose::train::NewDirectories folder(out, "-o");
  // Every file is checked before the (slow) generation and written together.
  bipose::train::OutputFiles outputs;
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
  folder.keep();
  for (size_t k = 0; k < demos.size(); ++k) {
    const std::string& path = paths[k];
    if (!quiet) {
      const auto& o = demos[k].object;
      const auto& var = demos[k].variation;
      constexpr double deg = 180.0 / 3.14159265358979;
      std::printf("%s: %zu samples, object p=(%.3f, %.3f, %.3f) yaw=%.1f deg; stroke length x%.3f, direction %.1f deg, "
                  "centre %.1f deg, curvature %.1f deg, placement (%.3f, %.3f) m, duration x%.3f, stance %.2f deg; "
                  "tracking err %.2g m, grip err %.2g m\n",
                  path.c_str(), demos[k].samples.size(), o.p[0], o.p[1], o.p[2], 2.0 * std::atan2(o.q[3], o.q[0]) * deg,
                  var.amplitude_scale, var.direction * deg, var.centre * deg, var.curvature * deg, var.offset[0],
                  var.offset[1], var.time_scale, demos[k].stance_yaw * deg, demos[k].max_tracking_error,
                  demos[k].max_constraint_error);
    }
  }
  return 0;
}

}  // namespace
BIPOSE_SUBCOMMAND(sim_demos, "demos", "generate sweep demonstrations in the Simbody plant (-o DIR)", run_demos, help);
