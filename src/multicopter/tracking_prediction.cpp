#include "copterhealth/multicopter/tracking_prediction.hpp"

#include <cmath>
#include <stdexcept>

#include <Eigen/Cholesky>
#include <unsupported/Eigen/MatrixFunctions>

#include "copterhealth/core/random.hpp"

namespace copterhealth::multicopter {

TrackingPredictor::Axis TrackingPredictor::discretise(double position_gain, double velocity_gain, double hold_std) {
  if (!(position_gain > 0.0) || !(velocity_gain > 0.0) || !std::isfinite(position_gain * velocity_gain))
    throw std::invalid_argument("TrackingPredictor: the loop's gains must be positive and finite");
  Matrix<2, 2> A;
  A << 0.0, 1.0, -velocity_gain * position_gain, -velocity_gain;
  const double q = 2.0 * velocity_gain * velocity_gain * position_gain * hold_std * hold_std;
  // Van Loan: exp([-A, G q G^T; 0, A^T] h) = [., Phi^-1 Qd; 0, Phi^T].
  Matrix<4, 4> M = Matrix<4, 4>::Zero();
  M.topLeftCorner<2, 2>() = -A;
  M(1, 3) = q;
  M.bottomRightCorner<2, 2>() = A.transpose();
  const Matrix<4, 4> E = (M * kPredictionStep).exp();
  Axis axis;
  axis.transition = E.bottomRightCorner<2, 2>().transpose();
  Matrix<2, 2> Qd = axis.transition * E.topRightCorner<2, 2>();
  Qd = 0.5 * (Qd + Qd.transpose()).eval();
  axis.noise_root = Eigen::LLT<Matrix<2, 2>>(Qd).matrixL();
  return axis;
}

TrackingPredictor::TrackingPredictor(const health::ForecastSettings& settings, const health::HealthSet& set,
                                     const PositionLoopGains& gains, double hold_std)
    : settings_(settings), set_(set), horizon_steps_(settings.horizon_steps(kPredictionStep)) {
  if (!(hold_std > 0.0) || !std::isfinite(hold_std))
    throw std::invalid_argument("TrackingPredictor: hold_std must be positive and finite");
  horizontal_ = discretise(gains.xy_p, gains.xy_vel_p, hold_std);
  vertical_ = discretise(gains.z_p, gains.z_vel_p, hold_std);
}

bool TrackingPredictor::due(double t) const {
  return settings_.enabled() && (!started_ || t >= last_ + settings_.interval);
}

health::Forecast TrackingPredictor::predict(double t, std::span<const KinematicEstimate> modes, const Vector3& centre,
                                            std::uint64_t seed) {
  started_ = true;
  last_ = t;
  std::vector<double> weights;
  for (const KinematicEstimate& mode : modes) weights.push_back(mode.weight);
  const std::vector<int> particles = health::allocate_particles(weights, settings_.particles);
  health::FirstPassageCount count(horizon_steps_);
  Random random(seed);
  const long steps = horizon_steps_.back();
  for (std::size_t j = 0; j < modes.size(); ++j) {
    if (particles[j] == 0) continue;
    const Eigen::LLT<Covariance<6>> llt(modes[j].covariance);
    if (llt.info() != Eigen::Success) throw std::invalid_argument("TrackingPredictor: a covariance is not positive definite");
    const Matrix<6, 6> L = llt.matrixL();
    count.begin(modes[j].weight);
    for (int p = 0; p < particles[j]; ++p) {
      Vector<6> z;
      for (int i = 0; i < 6; ++i) z[i] = random.normal();
      const Vector<6> start = modes[j].mean + L * z;
      // Per axis the deviation from the setpoint and the velocity.
      std::array<Vector<2>, 3> x;
      for (int a = 0; a < 3; ++a) x[a] = Vector<2>(start[a] - centre[a], start[3 + a]);
      long exit = health::FirstPassageCount::kNever;
      for (long i = 1; i <= steps && exit == health::FirstPassageCount::kNever; ++i) {
        Vector3 position;
        for (int a = 0; a < 3; ++a) {
          const Axis& axis = a < 2 ? horizontal_ : vertical_;
          const Vector<2> w(random.normal(), random.normal());
          x[a] = axis.transition * x[a] + axis.noise_root * w;
          position[a] = centre[a] + x[a][0];
        }
        if (!set_.contains(position, centre)) exit = i;
      }
      count.add(exit);
    }
  }
  return count.finish();
}

}  // namespace copterhealth::multicopter
