// The instantaneous health degree (paper eq. 11, 13-14): the probability that a Gaussian
// position estimate lies in the health set around the mission point, and its mixture
// version for the IMM's per-mode estimates.
//
// Notation (docs/health-degree.md):  p ~ N(mean, cov)   estimated position [m]
//                                    center             mission point pM(k) [m]
//                                    eps                radius of the health set [m]
// The health set is the Euclidean ball ||p - center|| <= eps of Definition 2 (the default)
// or the axis-aligned box |p_i - center_i| <= eps (the "polyhedron" of the text).
//
// Methods and error bounds are in docs/health-degree.md: the ball uses rigorous bounds, a closed
// form for an isotropic covariance, Ruben's series (rigorous truncation bound) when it converges
// quickly, Gauss-Hermite rules whose successive sums must agree (flights only, to a tolerance),
// and a nested Gauss-Kronrod quadrature otherwise; the box is an exact product for a diagonal
// covariance, and otherwise marginal bounds and Gauss-Legendre rules (flights only, to a
// tolerance) or a nested quadrature (sequential conditioning, or whitened coordinates when nearly
// singular). Results are in [0, 1], never NaN for valid arguments.
#pragma once

#include <array>
#include <span>
#include <string_view>

#include "copterhealth/core/types.hpp"

namespace copterhealth::health {

/// The shape of the health set.
enum class Region {
  ball,  // ||p - center||_2 <= eps (Definition 2; default)
  box,   // |p_i - center_i| <= eps for i = x, y, z
};

std::string_view to_string(Region region);
/// Parses "ball" or "box"; false when unknown (region is then unchanged).
bool parse(std::string_view text, Region& region);

/// How a probability was computed.
enum class ProbabilityMethod {
  exact,             // closed form: degenerate covariance, 1-D case, isotropic ball, diagonal box,
                     // or a rigorous bound within half an ulp (or the tolerance) of 0 or 1
  ruben_series,      // Ruben's mixture of chi-square CDFs with its truncation bound
  nested_quadrature, // Gauss-Kronrod over the outer coordinates, erfc in the innermost one
  gauss_hermite,     // Gauss-Hermite rules over the outer coordinates, erfc in the innermost one
                     // (to a tolerance only: mixture_probability with a tolerance)
  gauss_legendre,    // the box's sequential form by Gauss-Legendre rules (to a tolerance only)
};

std::string_view to_string(ProbabilityMethod method);

/// A probability with the method used and an estimate of its absolute error: a rigorous
/// truncation bound for `exact` and `ruben_series` (rounding not included), the quadrature's
/// own error estimate for `nested_quadrature`.
struct ProbabilityEstimate {
  double probability = 0.0;
  double error = 0.0;
  ProbabilityMethod method = ProbabilityMethod::exact;
};

/// P(||p - center|| <= eps) for p ~ N(mean, cov); cov symmetric positive semi-definite.
/// Throws std::invalid_argument for eps <= 0 or non-finite arguments and NumericalError for
/// a covariance with an eigenvalue below -1e-12 times its largest one.
double ball_probability(const Vector3& mean, const Matrix3& cov, const Vector3& center, double eps);
ProbabilityEstimate ball_probability_estimate(const Vector3& mean, const Matrix3& cov,
                                              const Vector3& center, double eps);
/// The same to an absolute `tolerance` (in [0, 1); 0 is the overload above): what
/// mixture_probability computes for one ball component (docs/health-degree.md sections 3.4, 3.6).
ProbabilityEstimate ball_probability_estimate(const Vector3& mean, const Matrix3& cov,
                                              const Vector3& center, double eps, double tolerance);

/// P(|p_i - center_i| <= eps for all i) for p ~ N(mean, cov); same contract as the ball.
double box_probability(const Vector3& mean, const Matrix3& cov, const Vector3& center, double eps);
ProbabilityEstimate box_probability_estimate(const Vector3& mean, const Matrix3& cov,
                                             const Vector3& center, double eps);
/// The same to an absolute `tolerance` (in [0, 1); 0 is the overload above): what
/// mixture_probability computes for one box component (docs/health-degree.md section 4).
ProbabilityEstimate box_probability_estimate(const Vector3& mean, const Matrix3& cov,
                                             const Vector3& center, double eps, double tolerance);

/// The ball or box probability.
double region_probability(Region region, const Vector3& mean, const Matrix3& cov,
                          const Vector3& center, double eps);

/// One Gaussian of the estimated position mixture: mode probability mu_j(k), estimate
/// ph_j(k) and position covariance P_j,pos(k) (eq. 13).
struct MixtureComponent {
  double weight = 0.0;
  Vector3 mean = Vector3::Zero();
  Matrix3 cov = Matrix3::Zero();
};

/// The estimated position as a mixture of at most kMaxComponents Gaussians (eq. 13), held
/// without allocation: what H(k) integrates.
struct PositionMixture {
  static constexpr int kMaxComponents = 16;
  std::array<MixtureComponent, kMaxComponents> components{};
  int count = 0;

  void clear() { count = 0; }
  void add(double weight, const Vector3& mean, const Matrix3& cov) { components[count++] = {weight, mean, cov}; }
  std::span<const MixtureComponent> view() const { return {components.data(), static_cast<std::size_t>(count)}; }
};

/// H(k) = sum_j mu_j(k) P_j(region) (eq. 13-14), clamped to [0, 1]. Weights must be finite
/// and non-negative (std::invalid_argument otherwise); their sum is not renormalised.
double mixture_probability(Region region, std::span<const MixtureComponent> components,
                           const Vector3& center, double eps);

/// The same to an absolute accuracy `tolerance` (in [0, 1)) per unit weight: the budget
/// tolerance * sum w is shared equally among the ball components, and component j, allowed an
/// error tolerance * sum w / (count w_j), counts as 0 or 1 when the rigorous bounds of
/// docs/health-degree.md section 3.4 place it that close, and otherwise stops Ruben's series
/// once its truncation bound is below it (box components likewise with the bounds and rules of
/// section 4). So |result - exact| <= tolerance * sum of weights (plus rounding). tolerance = 0
/// is the overload above.
double mixture_probability(Region region, std::span<const MixtureComponent> components,
                           const Vector3& center, double eps, double tolerance);

/// The absolute tolerance the flight evaluation computes H(k) to [choice]: far below any
/// difference H can show in a metric (docs/health-degree.md sections 3.4, 3.6 and 5).
inline constexpr double kFlightHealthTolerance = 1e-9;

}  // namespace copterhealth::health
