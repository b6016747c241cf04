// port/host: a recorded CSV through the same loop.
#include <catch2/catch.hpp>

#include <cmath>
#include <sstream>

#include "bipose/core/columns.hpp"
#include "bipose/port/host_replay.hpp"

using namespace bipose;
using namespace bipose::port;

namespace {
struct EchoRuntime {  // passes the measured state through, so the HAL can be checked
  Status tick(const TickInput<double>& in, TickOutput<double>& out) noexcept {
    out.left.attractor_p = in.left.p;
    out.left.acc_lin = in.left.v;
    out.right.acc_ang = in.right.w;
    out.status = Status::ok;
    return Status::ok;
  }
};

std::string recording() {
  std::ostringstream os;
  columns::put(os, columns::kDemo);
  os << ",extra\n";
  for (int i = 0; i < 5; ++i) {
    const double t = 0.5 + 0.01 * i, yaw = 0.02 * i;  // right yaws at 2 rad/s
    os << t << ',' << 0.1 * i << ",0,0,1,0,0,0,0,0,0," << std::cos(yaw / 2) << ",0,0," << std::sin(yaw / 2)
       << ",0.8,0,0,1,0,0,0,junk\n";
  }
  return os.str();
}
}  // namespace

TEST_CASE("host replay: reads the demonstration columns, differentiates, runs the loop", "[port]") {
  std::istringstream is(recording());
  RecordedPoses rec;
  std::string err;
  REQUIRE(read_poses_csv(is, rec, err));
  REQUIRE(rec.t.size() == 5);
  EchoRuntime rt;
  const ReplayResult r = replay_with(rt, rec);
  REQUIRE(r.outputs.size() == 5);
  CHECK(r.t[2] == Approx(0.52));
  CHECK(r.outputs[2].left.attractor_p[0] == Approx(0.2));
  CHECK(r.outputs[2].left.acc_lin[0] == Approx(10.0));  // 0.1 m per 10 ms
  CHECK(r.outputs[0].left.acc_lin[0] == Approx(10.0));  // one-sided at the ends
  CHECK(r.outputs[2].right.acc_ang[2] == Approx(2.0).epsilon(1e-6));
  CHECK(r.stats.ticks == 5);
  std::ostringstream os;
  write_replay_csv(os, r);
  CHECK(os.str().rfind("t,l_att_px", 0) == 0);
  // The status column holds names (the enum's order is not part of the format).
  const std::string text = os.str();
  const std::size_t second = text.find('\n') + 1;
  const std::string row = text.substr(second, text.find('\n', second) - second);
  CHECK(row.substr(row.rfind(',') + 1) == status_name(r.outputs[0].status));
}

TEST_CASE("host replay: bad input is refused with line and column", "[port]") {
  RecordedPoses rec;
  std::string err;
  std::istringstream missing("t,l_px\n0,1\n");
  CHECK_FALSE(read_poses_csv(missing, rec, err));
  CHECK(err.find("missing column") != std::string::npos);
  std::string bad = recording();
  bad.replace(bad.find("0.8"), 3, "x.y");
  std::istringstream b(bad);
  CHECK_FALSE(read_poses_csv(b, rec, err));
  CHECK(err.find("(stream):2:16:") != std::string::npos);
  // The trainer's rule, not a looser one: a zero quaternion is refused.
  std::string zero = recording();
  zero.replace(zero.find(",0.8,0,0,1,0,0,0,"), 17, ",0.8,0,0,0,0,0,0,");
  std::istringstream z(zero);
  CHECK_FALSE(read_poses_csv(z, rec, err, "zero.csv"));
  CHECK(err.rfind("zero.csv:2:", 0) == 0);
}

TEST_CASE("host replay: a bad model is refused", "[port]") {
  std::istringstream is(recording());
  RecordedPoses rec;
  std::string err;
  REQUIRE(read_poses_csv(is, rec, err));
  const std::uint8_t junk[16] = {1, 2, 3};
  CHECK(replay(junk, sizeof junk, rec).load_status != Status::ok);
}
