// Uses the installed headers: a quaternion round trip through core.
#include <bipose/core/quaternion.hpp>
#include <cstdio>

int main() {
  const bipose::Quat<double> q = bipose::qexp<double>(bipose::Vec3<double>(0.1, 0.2, 0.3));
  const double err = (bipose::qlog(q) - bipose::Vec3<double>(0.1, 0.2, 0.3)).norm();
  std::printf("consumer: log(exp(r)) error %.3g\n", err);
  return err < 1e-12 ? 0 : 1;
}
