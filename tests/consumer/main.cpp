// Uses the installed library: the health degree of an isotropic Gaussian centred on the mission
// point against its closed form (chi distribution with 3 degrees of freedom), and the built-in
// paper scenario (embedded YAML, read through yaml-cpp inside the library).
#include <cmath>
#include <cstdio>
#include <numbers>

#include "copterhealth/health/region_probability.hpp"
#include "copterhealth/io/scenario_file.hpp"

int main() {
  using namespace copterhealth;
  const double sigma = 0.2, eps = 0.3, r = eps / sigma;
  const Vector3 center(0.0, 0.0, -5.0);
  const double H = health::ball_probability(center, sigma * sigma * Matrix3::Identity(), center, eps);
  const double expected = std::erf(r / std::sqrt(2.0)) - std::sqrt(2.0 / std::numbers::pi) * r * std::exp(-r * r / 2.0);
  const multicopter::Scenario scenario = io::load_scenario("paper");
  std::printf("H = %.17g (closed form %.17g), scenario %s: %ld steps\n", H, expected, scenario.name.c_str(),
              scenario.step_count());
  return std::abs(H - expected) < 1e-12 && scenario.step_count() == 16000 ? 0 : 1;
}
