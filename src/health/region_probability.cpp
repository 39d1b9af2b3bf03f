// Gaussian probabilities of the health set (paper eq. 11, 13-14). The methods and their
// error bounds are derived in docs/health-degree.md ("docs N" below are its sections).
//
// Everything is computed in units of eps: x = (p - center) / eps ~ N(d, S), S = cov / eps^2,
// and the health set becomes the unit ball or the unit cube. Both are convex, which the
// quadrature relies on (docs 3.3): the Gaussian measure of the sections of a convex set is
// log-concave (Prekopa-Leindler), so every integrand below is a standard normal density
// times a log-concave function.
#include "copterhealth/health/region_probability.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numbers>
#include <optional>
#include <stdexcept>
#include <string>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

#include "copterhealth/core/error.hpp"
#include "copterhealth/health/detail/ruben_reciprocals.hpp"

namespace copterhealth::health {
namespace {

using detail::kRubenMaxTerms;
using detail::kRubenReciprocals;

constexpr double kEpsilon = std::numeric_limits<double>::epsilon();

// Eigenvalues at or below this fraction of the largest are treated as exactly zero: they
// are under the eigensolver's backward error (~eps ||S||), and dropping one changes the
// probability only at second order, O(lambda_i / lambda_max) (docs section 3.1).
constexpr double kNegligibleVarianceRatio = 8.0 * kEpsilon;

// Eigenvalues below -kIndefiniteRatio * lambda_max mean the covariance is not positive
// semi-definite (the JSON validator uses the same bound); smaller negative ones are rounding.
constexpr double kIndefiniteRatio = 1e-12;

// Residual allowed of the closed-form eigensolver before QR iteration is used instead.
constexpr double kDirectSolverTolerance = 64.0 * kEpsilon;

// ---------------------------------------------------------------------------------------
// 1. The standard normal distribution
// ---------------------------------------------------------------------------------------

constexpr double kInvSqrt2 = 1.0 / std::numbers::sqrt2;
constexpr double kInvSqrt2Pi = std::numbers::inv_sqrtpi / std::numbers::sqrt2;

double normal_density(double z) { return kInvSqrt2Pi * std::exp(-0.5 * z * z); }

// P(Z > z).
double normal_upper_tail(double z) { return 0.5 * std::erfc(z * kInvSqrt2); }

// The 10-point Gauss-Legendre rule on [-1, 1]: nodes +-x_k, weights w_k.
constexpr std::array<double, 5> kGauss10Nodes = {0.14887433898163122, 0.43339539412924721, 0.67940956829902444,
                                                 0.86506336668898454, 0.97390652851717174};
constexpr std::array<double, 5> kGauss10Weights = {0.29552422471475287, 0.26926671930999635, 0.21908636251598204,
                                                   0.14945134915058059, 0.066671344308688138};

// Kronrod's 61-point extension of the 30-point Gauss-Legendre rule on [-1, 1] (as tabulated
// for QUADPACK's QK61, Piessens et al. 1983): nodes +-x_k with x_0 = 0; the Gauss nodes are
// the odd-numbered Kronrod nodes.
constexpr std::array<double, 31> kKronrodNodes = {
    0.0,                 0.051471842555317698, 0.10280693796673702, 0.15386991360858354,
    0.20452511668230988, 0.25463692616788985,  0.30407320227362505, 0.35270472553087812,
    0.4004012548303944,  0.44703376953808915,  0.49248046786177857, 0.53662414814201986,
    0.57934523582636166, 0.62052618298924289,  0.66006106412662691, 0.69785049479331585,
    0.73379006245322675, 0.76777743210482619,  0.79972783582183904, 0.82956576238276836,
    0.85720523354606115, 0.88256053579205274,  0.90557330769990785, 0.92620004742927431,
    0.94437444474856003, 0.96002186496830755,  0.97311632250112623, 0.98366812327974718,
    0.99163099687040457, 0.99689348407464951,  0.9994844100504906};
constexpr std::array<double, 31> kKronrodWeights = {
    0.051494729429451568, 0.051426128537459023, 0.051221547849258774, 0.05088179589874961,
    0.050405921402782349, 0.04979568342707421,  0.049055434555029781, 0.048185861757087133,
    0.047185546569299151, 0.04605923827100699,  0.044814800133162663, 0.043452539701356069,
    0.041969810215164244, 0.040374538951535956, 0.038678945624727595, 0.03688236465182123,
    0.034979338028060025, 0.032981447057483723, 0.030907257562387762, 0.028754048765041292,
    0.026509954882333101, 0.0241911620780806,   0.021828035821609193, 0.019414141193942382,
    0.016920889189053271, 0.014369729507045804, 0.011823015253496341, 0.0092732796595177639,
    0.0066307039159312926, 0.003890461127099884, 0.0013890136986770077};
constexpr std::array<double, 15> kGauss30Weights = {  // at Kronrod nodes 1, 3, .., 29
    0.10285265289355884, 0.1017623897484055,   0.099593420586795267, 0.096368737174644253,
    0.092122522237786122, 0.086899787201082976, 0.080755895229420213, 0.073755974737705204,
    0.065974229882180491, 0.057493156217619065, 0.048402672830594053, 0.03879919256962705,
    0.028784707883323369, 0.018466468311090958, 0.007968192496166605};

/// P(lo <= Z <= hi) for Z ~ N(0, 1), with a small relative error everywhere: a difference of
/// two tails is taken only where it cannot cancel badly (their ratio stays below ~0.62).
double normal_interval(double lo, double hi) {
  if (!(lo < hi)) return 0.0;
  if (lo < 0.0 && hi > 0.0) return 0.5 * (std::erf(hi * kInvSqrt2) - std::erf(lo * kInvSqrt2));
  if (hi <= 0.0) {  // reflect into 0 <= lo < hi
    const double upper = -lo;
    lo = -hi;
    hi = upper;
  }
  const double width = hi - lo;
  if (width <= 0.5 && width * hi <= 1.0) {
    // Narrow interval: 10-point Gauss-Legendre on the density. Its error term,
    // w^21 (10!)^4 / (21 (20!)^3) phi^(20), is below 2e-24 relative when w <= 1/2, w hi <= 1.
    const double centre = 0.5 * (lo + hi), half = 0.5 * width;
    double sum = 0.0;
    for (std::size_t k = 0; k < kGauss10Weights.size(); ++k) {
      const double dz = half * kGauss10Nodes[k];
      sum += kGauss10Weights[k] * (normal_density(centre - dz) + normal_density(centre + dz));
    }
    return half * sum;
  }
  return normal_upper_tail(lo) - normal_upper_tail(hi);
}

/// P(chi^2_dof > x) for dof = 1, 2, 3, in closed form.
double chi_square_upper_tail(int dof, double x) {
  const double half = 0.5 * x;
  switch (dof) {
    case 1: return std::erfc(std::sqrt(half));
    case 2: return std::exp(-half);
    default: return std::erfc(std::sqrt(half)) + 2.0 * std::sqrt(half / std::numbers::pi) * std::exp(-half);
  }
}

// ---------------------------------------------------------------------------------------
// 2. Quadrature of a standard normal density times a log-concave function (docs 3.3)
// ---------------------------------------------------------------------------------------

struct Estimate {
  double value = 0.0;
  double error = 0.0;
};

// Relative accuracy asked of every one-dimensional integral.
constexpr double kQuadratureTolerance = 1e-14;
// Segments one piece may be split into by the adaptive rule (at most 61 (2n - 1) calls).
constexpr std::size_t kMaxSegments = 24;
// Half-width, in standard deviations of z, of the window about the mode guess that one
// 61-point rule covers: beyond the mode the integrand falls at least like exp(-t^2/2), and
// exp(-8.5^2/2) < 3e-16, while the 30-point Gauss rule is still exact to rounding on a
// Gaussian over [-8.5, 8.5].
constexpr double kWindow = 8.5;
constexpr int kMaxBreaks = 8;
constexpr double kSqrtHalfPi = 1.2533141373155003;  // int_0^inf exp(-t^2/2) dt

template <class F>
Estimate gauss_kronrod(F& f, double a, double b) {
  const double centre = 0.5 * (a + b), half = 0.5 * (b - a);
  double kronrod = kKronrodWeights[0] * f(centre), gauss = 0.0;
  for (std::size_t k = 1; k < kKronrodNodes.size(); ++k) {
    const double dz = half * kKronrodNodes[k];
    const double pair = f(centre - dz) + f(centre + dz);
    kronrod += kKronrodWeights[k] * pair;
    if (k % 2 == 1) gauss += kGauss30Weights[k / 2] * pair;
  }
  kronrod *= half;
  gauss *= half;
  // QUADPACK's error model for a non-negative integrand: the Kronrod result's error scales
  // like the 3/2 power of its difference from the Gauss result (without QUADPACK's 50 eps
  // floor, which would stop us short of the accuracy the erfc-based integrands support).
  const double scale = std::abs(kronrod);
  const double difference = std::abs(kronrod - gauss);
  const double error = scale > 0.0 ? scale * std::min(1.0, std::pow(200.0 * difference / scale, 1.5))
                                   : difference;
  return {kronrod, error};
}

/// Globally adaptive Gauss-Kronrod on [a, b]: the segment with the largest error estimate is
/// halved until the total meets the tolerance or kMaxSegments are in use (bounded cost, and
/// no heap: the segments live on the stack).
template <class F>
Estimate adaptive_gauss_kronrod(F& f, double a, double b, double absolute_tolerance,
                               double relative_tolerance = kQuadratureTolerance) {
  struct Segment {
    double a, b;
    Estimate estimate;
  };
  std::array<Segment, kMaxSegments> segments;
  segments[0] = {a, b, gauss_kronrod(f, a, b)};
  std::size_t count = 1;
  Estimate total = segments[0].estimate;
  while (count < segments.size() &&
         total.error > std::max(absolute_tolerance, relative_tolerance * total.value)) {
    std::size_t worst = 0;
    for (std::size_t i = 1; i < count; ++i)
      if (segments[i].estimate.error > segments[worst].estimate.error) worst = i;
    const Segment halved = segments[worst];
    const double middle = 0.5 * (halved.a + halved.b);
    if (!(halved.a < middle && middle < halved.b)) break;  // at the resolution of doubles
    segments[worst] = {halved.a, middle, gauss_kronrod(f, halved.a, middle)};
    segments[count++] = {middle, halved.b, gauss_kronrod(f, middle, halved.b)};
    total = {};
    for (std::size_t i = 0; i < count; ++i) {
      total.value += segments[i].estimate.value;
      total.error += segments[i].estimate.error;
    }
  }
  return total;
}

/// int_lo^hi f for f = phi(z) g(z) with g log-concave on [lo, hi] (zero outside). Such an f
/// is unimodal and beyond its mode falls at least like a unit Gaussian,
///   f(e + t) <= f(e) exp(-t^2/2)  for t >= 0, e past the mode,
/// so the window mode +- kWindow is integrated first and each side beyond it only while its
/// remaining tail, at most f(e) sqrt(pi/2), is not negligible. `breaks` are points where g is
/// not analytic (kinks); `vanishing_ends`: g vanishes like a square root at lo and hi, which
/// the substitution z = end -+ h w^2 makes analytic. `relative_tolerance`: the accuracy asked,
/// relative to the integral.
template <class F>
Estimate integrate_log_concave(F& f, double lo, double hi, double mode, std::span<const double> breaks,
                               bool vanishing_ends, double relative_tolerance = kQuadratureTolerance) {
  if (!(lo < hi)) return {};
  mode = std::clamp(mode, lo, hi);
  const double window_lo = std::max(lo, mode - kWindow), window_hi = std::min(hi, mode + kWindow);
  std::array<double, 6 + kMaxBreaks> cuts;
  std::size_t count = 0;
  for (const double cut : {lo, hi, window_lo, window_hi, mode - 2.0 * kWindow, mode + 2.0 * kWindow})
    if (cut >= lo && cut <= hi) cuts[count++] = cut;
  for (const double cut : breaks)
    if (cut > lo && cut < hi && count < cuts.size()) cuts[count++] = cut;
  std::sort(cuts.begin(), cuts.begin() + count);
  count = static_cast<std::size_t>(std::unique(cuts.begin(), cuts.begin() + count) - cuts.begin());
  if (vanishing_ends && count == 2) cuts[count++] = 0.5 * (lo + hi);  // one substituted end per piece
  std::sort(cuts.begin(), cuts.begin() + count);
  const std::size_t pieces = count - 1;

  auto integrate_piece = [&](std::size_t i, double absolute_tolerance) {
    const double a = cuts[i], b = cuts[i + 1], length = b - a;
    if (vanishing_ends && i == 0) {
      auto substituted = [&](double w) { return f(a + length * w * w) * 2.0 * length * w; };
      return adaptive_gauss_kronrod(substituted, 0.0, 1.0, absolute_tolerance, relative_tolerance);
    }
    if (vanishing_ends && i == pieces - 1) {
      auto substituted = [&](double w) { return f(b - length * w * w) * 2.0 * length * w; };
      return adaptive_gauss_kronrod(substituted, 0.0, 1.0, absolute_tolerance, relative_tolerance);
    }
    return adaptive_gauss_kronrod(f, a, b, absolute_tolerance, relative_tolerance);
  };

  Estimate total;
  auto add = [&total](const Estimate& piece) {
    total.value += piece.value;
    total.error += piece.error;
  };
  // The window's pieces: cuts[first] = window_lo .. cuts[last] = window_hi.
  const auto index_of = [&](double cut) {
    return static_cast<std::size_t>(std::lower_bound(cuts.begin(), cuts.begin() + count, cut) - cuts.begin());
  };
  const std::size_t first = index_of(window_lo), last = index_of(window_hi);
  for (std::size_t i = first; i < last; ++i) add(integrate_piece(i, 0.0));

  const double f_mode = (mode > lo && mode < hi) ? f(mode) : 0.0;
  // Walks one side outwards from the window; `step` is +1 (right) or -1 (left).
  auto walk = [&](std::size_t edge_index, int step) {
    double f_previous = f_mode;
    for (std::size_t edge = edge_index;;) {
      if (cuts[edge] == lo || cuts[edge] == hi) return;
      const double f_edge = f(cuts[edge]);
      const double tail_bound = f_edge * kSqrtHalfPi;
      if (f_edge <= f_previous && tail_bound <= relative_tolerance * total.value) {
        total.error += tail_bound;
        return;
      }
      f_previous = f_edge;
      add(integrate_piece(step > 0 ? edge : edge - 1, relative_tolerance * total.value));
      edge = step > 0 ? edge + 1 : edge - 1;
    }
  };
  walk(last, +1);
  walk(first, -1);
  return total;
}

// ---------------------------------------------------------------------------------------
// 3. Ball (docs section 3)
// ---------------------------------------------------------------------------------------

/// sum_i (b_i + sigma_i z_i)^2 <= 1 with z ~ N(0, I): the ball problem in principal axes,
/// in units of the radius, after the deterministic directions were removed.
/// sigma ascending and positive.
struct ReducedBall {
  int dims = 0;
  std::array<double, 3> sigma{};
  std::array<double, 3> offset{};
};

struct Range {
  double lo = 0.0;
  double hi = 0.0;
};

/// The z with (b + sigma z)^2 <= b^2 + slack, i.e. sigma^2 z^2 + 2 b sigma z <= slack: the
/// roots taken without cancellation (the small one from the product of the roots).
Range quadratic_range(double b, double sigma, double slack) {
  const double radius_squared = b * b + slack;
  if (!(radius_squared > 0.0)) return {};
  const double root = std::sqrt(radius_squared);
  if (b >= 0.0) return {-(b + root) / sigma, slack / (sigma * (b + root))};
  return {-slack / (sigma * (root - b)), (root - b) / sigma};
}

/// Mode, in z_first, of the Gaussian restricted to the ball section over coordinates
/// first..dims-1 whose slack (radius^2 minus the squared offsets) is `slack`. Outside the
/// section the mode is y_i = b_i / (1 + mu lambda_i) with |y| = radius (the trust-region
/// problem); Newton on 1/|y(mu)| - 1/radius converges monotonically from mu = 0.
double section_mode(const ReducedBall& ball, int first, double slack) {
  if (slack >= 0.0) return 0.0;
  double radius_squared = slack;
  for (int i = first; i < ball.dims; ++i) radius_squared += ball.offset[i] * ball.offset[i];
  if (!(radius_squared > 0.0)) return 0.0;
  const double inverse_radius = 1.0 / std::sqrt(radius_squared);
  double mu = 0.0;
  for (int iteration = 0; iteration < 50; ++iteration) {
    double norm_squared = 0.0, slope_sum = 0.0;
    for (int i = first; i < ball.dims; ++i) {
      const double variance = ball.sigma[i] * ball.sigma[i];
      const double y = ball.offset[i] / (1.0 + mu * variance);
      norm_squared += y * y;
      slope_sum += y * y * variance / (1.0 + mu * variance);
    }
    const double norm = std::sqrt(norm_squared);
    const double residual = 1.0 / norm - inverse_radius;
    const double slope = slope_sum / (norm_squared * norm);
    if (std::abs(residual) <= 1e-12 * inverse_radius || !(slope > 0.0)) break;
    mu -= residual / slope;
  }
  const double variance = ball.sigma[first] * ball.sigma[first];
  return -ball.offset[first] * mu * ball.sigma[first] / (1.0 + mu * variance);
}

/// Docs section 3.3: nested quadrature over z_0 (.. z_{dims-2}), erfc in the innermost
/// coordinate (the largest sigma). `slack` = 1 - sum over the remaining coordinates of b_i^2
/// minus what the outer coordinates used; each level to `relative_tolerance` of its integral.
Estimate ball_quadrature(const ReducedBall& ball, int coordinate, double slack,
                         double relative_tolerance = kQuadratureTolerance) {
  const double b = ball.offset[coordinate], sigma = ball.sigma[coordinate];
  // y_j^2 may use the radius^2 left by the outer coordinates: slack + sum_{i>=j} b_i^2.
  double later_offsets_squared = 0.0;
  for (int i = coordinate + 1; i < ball.dims; ++i) later_offsets_squared += ball.offset[i] * ball.offset[i];
  const Range range = quadratic_range(b, sigma, slack + later_offsets_squared);
  if (coordinate == ball.dims - 1) return {normal_interval(range.lo, range.hi), 0.0};
  double worst_inner_error = 0.0;  // relative
  auto integrand = [&](double z) {
    const double inner_slack = slack - sigma * z * (2.0 * b + sigma * z);
    const Estimate inner = ball_quadrature(ball, coordinate + 1, inner_slack, relative_tolerance);
    if (inner.value > 0.0) worst_inner_error = std::max(worst_inner_error, inner.error / inner.value);
    return normal_density(z) * inner.value;
  };
  Estimate result = integrate_log_concave(integrand, range.lo, range.hi,
                                          section_mode(ball, coordinate, slack), {}, true, relative_tolerance);
  result.error += worst_inner_error * result.value;
  return result;
}

/// Docs 3.4: an upper bound on P for a mean outside the unit ball (`distance` = |b| > 1). The
/// ball lies in every slab |u . x| <= 1 of unit normal u, and u . x is normal, so P is at most
/// that slab's probability; taken for u along the mean and along each principal axis, the least.
double slab_bound(const ReducedBall& ball, double distance) {
  double along_mean = 0.0;  // the variance of u . x for u = b / |b|
  double bound = 1.0;
  for (int i = 0; i < ball.dims; ++i) {
    const double b = ball.offset[i], sigma = ball.sigma[i];
    along_mean += (b / distance) * (b / distance) * sigma * sigma;
    bound = std::min(bound, normal_interval((-1.0 - b) / sigma, (1.0 - b) / sigma));
  }
  const double sigma = std::sqrt(along_mean);
  if (sigma > 0.0) bound = std::min(bound, normal_interval((-1.0 - distance) / sigma, (1.0 - distance) / sigma));
  return bound;
}

/// A quadrature rule of at most kMaxSize nodes, held without allocation.
struct QuadratureRule {
  static constexpr int kMaxSize = 48;
  std::array<double, kMaxSize> nodes{}, weights{};
  std::size_t count = 0;
};

/// Golub-Welsch: the n-point Gauss rule of the weight whose Jacobi matrix has zero diagonal and
/// off_diagonal(k), k = 1..n-1, beside it: the nodes are the matrix's eigenvalues, the weights
/// `mass` times the squared first components of its unit eigenvectors.
template <class OffDiagonal>
QuadratureRule golub_welsch(int n, OffDiagonal off_diagonal, double mass) {
  constexpr int kMax = QuadratureRule::kMaxSize;
  using Jacobi = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMax, kMax>;
  Jacobi jacobi = Jacobi::Zero(n, n);
  for (int k = 1; k < n; ++k) jacobi(k, k - 1) = jacobi(k - 1, k) = off_diagonal(k);
  const Eigen::SelfAdjointEigenSolver<Jacobi> solver(jacobi);
  QuadratureRule rule;
  for (int k = 0; k < n; ++k) {
    rule.nodes[rule.count] = solver.eigenvalues()[k];
    rule.weights[rule.count++] = mass * solver.eigenvectors()(0, k) * solver.eigenvectors()(0, k);
  }
  return rule;
}

// The rule sizes the Gauss-Hermite path takes in turn in each outer coordinate (docs 3.7).
constexpr std::array<int, 9> kHermiteLadder = {3, 4, 6, 8, 12, 16, 24, 32, 48};

/// The n-point Gauss-Hermite rules of the standard normal density (probabilists' Hermite
/// polynomials), n = kHermiteLadder[level]: sum_k weights[k] f(nodes[k]) = E f(Z), Z ~ N(0, 1), for
/// every polynomial f of degree below 2n; the Jacobi matrix has sqrt(k) beside its diagonal (no
/// packaged library has the rule). Computed when the library is loaded, not in a flight's step.
const std::array<QuadratureRule, kHermiteLadder.size()> kHermiteRules = [] {
  std::array<QuadratureRule, kHermiteLadder.size()> rules;
  for (std::size_t l = 0; l < rules.size(); ++l)
    rules[l] = golub_welsch(kHermiteLadder[l], [](int k) { return std::sqrt(static_cast<double>(k)); }, 1.0);
  return rules;
}();

const QuadratureRule& hermite_rule(int level) { return kHermiteRules[static_cast<std::size_t>(level)]; }

// The largest slope, in the inner coordinate's standard deviations per outer one, at which the
// Gauss-Hermite path is tried (docs 3.7): beyond it the ball's boundary crosses the outer
// coordinates' mass and the rules converge too slowly to be worth their cost.
constexpr double kMaxHermiteSlope = 2.0;

// Two successive Gauss-Hermite rules in one coordinate are taken to have converged when they
// agree to this fraction of the tolerance (docs 3.7): a rule that has not converged can agree
// with the next by chance. Agreement to the whole tolerance let errors of up to 9.5 times it
// through on 5 of 4154 random components the rules answered; so did a first pair of 6 and 8
// points for every coordinate (3.3 times, once in 12 000).
constexpr double kHermiteAgreement = 0.1;

// The rules are tried only where the outer coordinates' mass beyond the cut |x_outer| = 1 (where
// the inner probability vanishes, not analytically) is below this fraction of the tolerance: a rule
// with no node beyond the cut follows the integrand's analytic continuation there, and converges to
// the wrong value (docs 3.7).
constexpr double kCutMass = 1e-2;

/// The half-width w of the window of a standard normal coordinate that holds all but kCutMass x
/// `tolerance` of its mass: P(|Z| > w) <= exp(-w^2 / 2) = kCutMass x tolerance.
double cut_window(double tolerance) { return std::sqrt(-2.0 * std::log(kCutMass * tolerance)); }

// The first (thinnest) coordinate alone, for mass_beyond_cut.
constexpr std::array<int, 1> kFirstCoordinate = {0};

/// An upper bound on P(sum_j x_j^2 >= 1) over the given coordinates (x_j = b_j + sigma_j z_j):
/// the cut is at least 1 - |b| away, and |sigma z| <= sigma_max |z|, so the bound is the
/// chi-square (2 degrees of freedom, which bounds 1 too) tail exp(-((1 - |b|) / sigma_max)^2 / 2).
double mass_beyond_cut(const ReducedBall& ball, std::span<const int> coordinates) {
  double offset_squared = 0.0, largest = 0.0;
  for (const int j : coordinates) {
    offset_squared += ball.offset[j] * ball.offset[j];
    largest = std::max(largest, ball.sigma[j]);
  }
  const double distance = 1.0 - std::sqrt(offset_squared);
  if (!(distance > 0.0)) return 1.0;
  const double t = distance / largest;
  return std::exp(-0.5 * t * t);
}

/// The ladder level a coordinate's rules start at, from its slope (hermite_plan): 3 and 4 points
/// below a slope of 0.003, 4 and 6 below 0.05, 6 and 8 below 0.3, else 8 and 12.
int hermite_start_level(double slope) { return slope <= 0.003 ? 0 : slope <= 0.05 ? 1 : slope <= 0.3 ? 2 : 3; }

/// The Gauss-Hermite path's plan (docs 3.7): the coordinate integrated exactly (innermost), the
/// outer ones, and the ladder level each outer one starts at; inner = -1 when the path is not
/// tried.
struct HermitePlan {
  int inner = -1;
  int outer_count = 0;
  std::array<int, 2> outer{};
  std::array<int, 2> start{};
};

/// The inner coordinate is the one whose interval moves least, in its own standard deviations, as
/// the others range over +-6 of theirs, among those whose outer coordinates' mass stays clear of
/// the cut (mass_beyond_cut within kCutMass x `tolerance`); none when no coordinate qualifies or
/// every slope is too steep. An outer coordinate that moves the interval little starts with small
/// rules (hermite_start_level).
HermitePlan hermite_plan(const ReducedBall& ball, double tolerance) {
  HermitePlan plan;
  double best_slope = kMaxHermiteSlope;
  std::array<double, 3> best_slopes{};
  for (int inner = 0; inner < ball.dims; ++inner) {
    double room = 1.0;  // radius^2 left at the outer coordinates' mean
    std::array<int, 2> outer{};
    int outer_count = 0;
    for (int j = 0; j < ball.dims; ++j)
      if (j != inner) {
        room -= ball.offset[j] * ball.offset[j];
        outer[outer_count++] = j;
      }
    if (!(room > 0.0) ||
        mass_beyond_cut(ball, std::span(outer.data(), static_cast<std::size_t>(outer_count))) > kCutMass * tolerance)
      continue;
    std::array<double, 3> slopes{};
    double slope = 0.0;
    for (int j = 0; j < ball.dims; ++j)
      if (j != inner) {
        slopes[j] = (std::abs(ball.offset[j]) + 6.0 * ball.sigma[j]) * ball.sigma[j] /
                    (std::sqrt(room) * ball.sigma[inner]);
        slope = std::max(slope, slopes[j]);
      }
    if (slope <= best_slope) {
      best_slope = slope;
      best_slopes = slopes;
      plan.inner = inner;
    }
  }
  if (plan.inner < 0) return plan;
  for (int j = 0; j < ball.dims; ++j)
    if (j != plan.inner) {
      plan.outer[plan.outer_count] = j;
      plan.start[plan.outer_count] = hermite_start_level(best_slopes[j]);
      ++plan.outer_count;
    }
  return plan;
}

/// The Gauss-Hermite rules of the given ladder levels in the outer coordinates, the inner one
/// exact: sum over the nodes of the weights times P(x_inner^2 <= 1 - sum_outer x_j^2). NaN when
/// some node leaves the inner coordinate no room: the integrand is cut off between the nodes,
/// which no polynomial rule follows.
double ball_hermite_sum(const ReducedBall& ball, const HermitePlan& plan, std::array<int, 2> levels) {
  const double b = ball.offset[plan.inner], sigma = ball.sigma[plan.inner];
  const QuadratureRule& first = hermite_rule(levels[0]);
  const QuadratureRule& second = hermite_rule(plan.outer_count == 2 ? levels[1] : 0);
  const int o0 = plan.outer[0], o1 = plan.outer[1];
  double sum = 0.0;
  for (std::size_t k = 0; k < first.count; ++k) {
    const double x = ball.offset[o0] + ball.sigma[o0] * first.nodes[k];
    double row = 0.0;
    for (std::size_t l = 0; l < (plan.outer_count == 2 ? second.count : 1); ++l) {
      const double y = plan.outer_count == 2 ? ball.offset[o1] + ball.sigma[o1] * second.nodes[l] : 0.0;
      const double room = 1.0 - x * x - y * y;  // the radius^2 the outer coordinates left
      if (!(room > 0.0)) return std::numeric_limits<double>::quiet_NaN();  // a kink between the nodes
      const Range range = quadratic_range(b, sigma, room - b * b);
      row += (plan.outer_count == 2 ? second.weights[l] : 1.0) * normal_interval(range.lo, range.hi);
    }
    sum += first.weights[k] * row;
  }
  return sum;
}

/// Docs 3.7: Gauss-Hermite rules in one or two outer coordinates, each refined on its own:
/// `sum(l_0, l_1)` is the rule pair's sum at those ladder levels (NaN when a node leaves no room).
/// At levels (l_0, l_1) the sum is compared with the sums with one coordinate's rule at its next
/// level. When each such difference is within kHermiteAgreement x `tolerance`, the answer is the
/// sum with both at their next level, by the combination S(l_0 + 1, l_1) + S(l_0, l_1 + 1) - S(l_0, l_1),
/// and the differences are its error estimate; otherwise each coordinate that did not agree moves up
/// the ladder. Empty when the ladder ends or a node leaves no room.
template <class Sum>
std::optional<Estimate> refine_rules(int outer_count, std::array<int, 2> level, double tolerance, Sum&& sum_at) {
  constexpr int kLevels = static_cast<int>(kHermiteLadder.size());
  std::array<std::array<double, kLevels>, kLevels> memo;  // S at (l_0, l_1), infinity until computed
  for (auto& row : memo) row.fill(std::numeric_limits<double>::infinity());
  auto sum = [&](int l0, int l1) {
    double& entry = memo[static_cast<std::size_t>(l0)][static_cast<std::size_t>(l1)];
    if (std::isinf(entry)) entry = sum_at(l0, l1);
    return entry;
  };
  if (outer_count == 1) level[1] = 0;
  for (;;) {
    for (int j = 0; j < outer_count; ++j)
      if (level[j] + 1 >= kLevels) return std::nullopt;
    const double base = sum(level[0], level[1]);
    if (std::isnan(base)) return std::nullopt;  // a wider rule reaches the cut too
    std::array<double, 2> refined{}, difference{};
    bool converged = true;
    for (int j = 0; j < outer_count; ++j) {
      refined[j] = j == 0 ? sum(level[0] + 1, level[1]) : sum(level[0], level[1] + 1);
      if (std::isnan(refined[j])) return std::nullopt;
      difference[j] = std::abs(refined[j] - base);
      converged = converged && difference[j] <= kHermiteAgreement * tolerance;
    }
    if (converged) {
      double value = base, error = 0.0;
      for (int j = 0; j < outer_count; ++j) {
        value += refined[j] - base;
        error += difference[j];
      }
      return Estimate{value, error};
    }
    for (int j = 0; j < outer_count; ++j)
      if (difference[j] > kHermiteAgreement * tolerance) ++level[j];
  }
}

/// Docs 3.7: the ball probability by Gauss-Hermite rules in the outer principal coordinates of
/// hermite_plan, the inner one exact (refine_rules); empty when the plan has no inner coordinate or
/// the rules do not agree.
std::optional<Estimate> ball_hermite(const ReducedBall& ball, double tolerance) {
  const HermitePlan plan = hermite_plan(ball, tolerance);
  if (plan.inner < 0) return std::nullopt;
  return refine_rules(plan.outer_count, plan.start, tolerance,
                      [&](int l0, int l1) { return ball_hermite_sum(ball, plan, {l0, l1}); });
}

/// The design point (docs 3.4, 3.7): the unit vector in standardised coordinates z
/// (x = b + sigma z) towards the most likely point of the sphere |x| = 1, argmin |z| there. Its x
/// is x_i = b_i / (1 + mu sigma_i^2) with mu the root of |x(mu)| = 1 (negative for a mean inside,
/// positive outside), found by Newton's method on 1 / |x(mu)| - 1 inside a bracket that bisection
/// keeps. Empty when the root is not found or z is too short to give a direction.
struct DesignPoint {
  std::array<double, 3> direction{};  // unit, in z
  double distance = 0.0;              // |z|: the Mahalanobis distance from the mean to the sphere
};

std::optional<DesignPoint> design_point(const ReducedBall& ball) {
  double offset_squared = 0.0, largest = 0.0;
  for (int i = 0; i < ball.dims; ++i) {
    offset_squared += ball.offset[i] * ball.offset[i];
    largest = std::max(largest, ball.sigma[i] * ball.sigma[i]);
  }
  const bool inside = offset_squared < 1.0;
  double lo = inside ? -1.0 / largest : 0.0, hi = inside ? 0.0 : 1e300;  // mu in (lo, hi)
  double mu = 0.0;
  std::array<double, 3> x{};
  for (int iteration = 0; iteration < 60; ++iteration) {
    double norm_squared = 0.0, slope_sum = 0.0;  // |x|^2 and -d|x|^2/dmu / 2
    for (int i = 0; i < ball.dims; ++i) {
      const double variance = ball.sigma[i] * ball.sigma[i], scale = 1.0 / (1.0 + mu * variance);
      x[i] = ball.offset[i] * scale;
      norm_squared += x[i] * x[i];
      slope_sum += x[i] * x[i] * variance * scale;
    }
    const double norm = std::sqrt(norm_squared), residual = 1.0 / norm - 1.0;  // increases with mu
    if (std::abs(norm - 1.0) <= 1e-13) break;
    (residual > 0.0 ? hi : lo) = mu;
    const double step = mu - residual / (slope_sum / (norm_squared * norm));
    mu = step > lo && step < hi ? step : (hi >= 1e300 ? std::max(2.0 * lo, 1.0 / largest) : 0.5 * (lo + hi));
    if (iteration == 59) return std::nullopt;
  }
  std::array<double, 3> z{};
  double length_squared = 0.0;
  for (int i = 0; i < ball.dims; ++i) {
    z[i] = (x[i] - ball.offset[i]) / ball.sigma[i];
    length_squared += z[i] * z[i];
  }
  const double distance = std::sqrt(length_squared);
  if (!(length_squared > 1e-20)) {  // the mean on the sphere: the normal's direction, sigma b
    length_squared = 0.0;
    for (int i = 0; i < ball.dims; ++i) {
      z[i] = ball.sigma[i] * ball.offset[i];
      length_squared += z[i] * z[i];
    }
    if (!(length_squared > 0.0)) return std::nullopt;
  }
  const double length = std::sqrt(length_squared);
  DesignPoint point{{}, distance};
  for (int i = 0; i < ball.dims; ++i) point.direction[i] = z[i] / length;
  return point;
}

/// Docs 3.4: the design point's rigorous bound, with d its Mahalanobis distance taken 1e-9 short
/// (for the root's last digits). For a mean inside, the ball holds the Mahalanobis ball of radius d
/// about the mean: 1 - P <= P(chi^2_dims > d^2). Outside, the ball lies beyond the tangent plane at
/// the design point: P <= Phi(-d).
double design_point_bound(const DesignPoint& design, int dims, bool inside) {
  const double d = design.distance * (1.0 - 1e-9);
  return inside ? chi_square_upper_tail(dims, d * d) : normal_upper_tail(d);
}

/// Docs 3.7: the ball probability by Gauss-Hermite rules in standardised coordinates turned so
/// that the inner one runs along the design point's direction e (design_point): x = b +
/// sigma (t e + u_1 p + u_2 q), the inner t exactly (|x|^2 <= 1 is an interval of t, the roots of a
/// quadratic) and the outer u by refine_rules from 4 and 6 points. At the design point the
/// interval's end does not move to first order with u, which leaves only the sphere's curvature
/// for the rules to follow: they converge where the principal axes' rules, whose inner end moves
/// with the outer coordinates, do not. Tried only where the lines along e miss the ball for at most
/// kCutMass x `tolerance` of the outer mass (their shadow's distance from u = 0 is the least of the
/// support function |v / sigma| - (v / sigma) . b over unit v in the outer plane, sampled at 48
/// angles and taken at 0.97 of it). Empty otherwise or when the rules do not agree.
std::optional<Estimate> ball_design_hermite(const ReducedBall& ball, const DesignPoint& design, double tolerance) {
  using V = Eigen::Vector3d;
  const V e(design.direction.data()), sigma(ball.sigma.data()), b(ball.offset.data());
  // An orthonormal basis of the plane (3-D) or line (2-D) orthogonal to e.
  V p, q = V::Zero();
  if (ball.dims == 2) {
    p = V(-e[1], e[0], 0.0);
  } else {
    int least = 0;
    for (int i = 1; i < 3; ++i)
      if (std::abs(e[i]) < std::abs(e[least])) least = i;
    p = e.cross(V::Unit(least)).normalized();
    q = e.cross(p);
  }
  const int outer_count = ball.dims - 1;
  // The shadow's distance from the origin of the outer plane (none: the lines miss the ball).
  double shadow = std::numeric_limits<double>::infinity();
  for (int k = 0; k < (outer_count == 2 ? 48 : 2); ++k) {
    const double angle = outer_count == 2 ? 2.0 * std::numbers::pi * k / 48.0 : std::numbers::pi * k;
    const V w = (std::cos(angle) * p + std::sin(angle) * q).cwiseQuotient(sigma.cwiseMax(1e-300));
    shadow = std::min(shadow, w.norm() - w.dot(b));
  }
  const double reach = 0.97 * shadow;
  if (!(shadow > 0.0) || std::exp(-0.5 * reach * reach) > kCutMass * tolerance) return std::nullopt;
  // |b + t d + u_1 P + u_2 Q|^2 <= 1 with d = sigma e, P = sigma p, Q = sigma q (elementwise).
  const V d = sigma.cwiseProduct(e), P = sigma.cwiseProduct(p), Q = sigma.cwiseProduct(q);
  const double a = d.squaredNorm(), bd = b.dot(d), Pd = P.dot(d), Qd = Q.dot(d);
  const double bb = b.squaredNorm() - 1.0, bP = b.dot(P), bQ = b.dot(Q), PP = P.squaredNorm(), PQ = P.dot(Q),
               QQ = Q.squaredNorm();
  auto sum_at = [&](int l0, int l1) {
    const QuadratureRule& first = hermite_rule(l0);
    const QuadratureRule& second = hermite_rule(outer_count == 2 ? l1 : 0);
    double total = 0.0;
    for (std::size_t k = 0; k < first.count; ++k) {
      const double u = first.nodes[k];
      double row = 0.0;
      for (std::size_t l = 0; l < (outer_count == 2 ? second.count : 1); ++l) {
        const double v = outer_count == 2 ? second.nodes[l] : 0.0;
        const double beta = bd + u * Pd + v * Qd;
        const double gamma = bb + 2.0 * (u * bP + v * bQ) + u * u * PP + 2.0 * u * v * PQ + v * v * QQ;
        const double discriminant = beta * beta - a * gamma;
        if (!(discriminant > 0.0)) return std::numeric_limits<double>::quiet_NaN();  // the line misses
        const double root = -beta - std::copysign(std::sqrt(discriminant), beta);    // no cancellation
        const double t1 = root / a, t2 = gamma / root;
        row += (outer_count == 2 ? second.weights[l] : 1.0) * normal_interval(std::min(t1, t2), std::max(t1, t2));
      }
      total += first.weights[k] * row;
    }
    return total;
  };
  return refine_rules(outer_count, {1, 1}, tolerance, sum_at);
}

/// Docs 3.7: the ball probability with Gauss-Hermite rules of 8, 12 and 16 points in the first
/// coordinate (the smallest sigma) only, and ball_quadrature for the other two: for a boundary
/// that crosses the mass of the second coordinate, where the full rule cannot converge. Taken
/// as soon as two successive rules agree to kHermiteAgreement x `tolerance`; empty otherwise.
std::optional<Estimate> ball_hermite_outer(const ReducedBall& ball, double tolerance) {
  if (ball.dims != 3 || mass_beyond_cut(ball, kFirstCoordinate) > kCutMass * tolerance) return std::nullopt;
  double slack = 1.0;
  for (int i = 0; i < 3; ++i) slack -= ball.offset[i] * ball.offset[i];
  const double b = ball.offset[0], sigma = ball.sigma[0];
  const double inner = std::max(kQuadratureTolerance, 0.01 * tolerance);  // far below the rules' agreement
  auto sum = [&](const QuadratureRule& rule) {
    double total = 0.0;
    for (std::size_t k = 0; k < rule.count; ++k) {
      const double z = rule.nodes[k], x = b + sigma * z;
      if (!(x * x < 1.0)) return std::numeric_limits<double>::quiet_NaN();  // cut off: as ball_hermite_sum
      total += rule.weights[k] * ball_quadrature(ball, 1, slack - sigma * z * (2.0 * b + sigma * z), inner).value;
    }
    return total;
  };
  // Each rule only when the one before did not settle it: levels 3, 4, 5 are 8, 12, 16 points.
  const double q8 = sum(hermite_rule(3));
  const double q12 = std::isnan(q8) ? q8 : sum(hermite_rule(4));
  if (std::abs(q12 - q8) <= kHermiteAgreement * tolerance) return Estimate{q12, std::abs(q12 - q8)};
  const double q16 = std::isnan(q12) ? q12 : sum(hermite_rule(5));
  if (std::abs(q16 - q12) <= kHermiteAgreement * tolerance) return Estimate{q16, std::abs(q16 - q12)};
  return std::nullopt;
}

/// Docs 3.8: the isotropic ball, P(||b + sigma z|| <= 1) for z ~ N(0, I_3), in closed form (the
/// non-central chi distribution with 3 degrees of freedom): with mu = |b|,
/// t1 = (1 - mu) / sigma and t2 = -(1 + mu) / sigma,
///   P = [Phi(t1) - Phi(t2)] - (sigma / mu) phi(t1) (1 - exp(-2 mu / sigma^2)),
/// the second term 2 phi(1 / sigma) / sigma at mu = 0. `error` bounds the rounding of the two
/// terms, which cancel when a wide spread has its mean far outside.
Estimate isotropic_ball(double distance, double sigma) {
  const double t1 = (1.0 - distance) / sigma, t2 = -(1.0 + distance) / sigma;
  const double interval = normal_interval(t2, t1);
  const double shell = distance > 0.0
                           ? (sigma / distance) * normal_density(t1) * -std::expm1(-2.0 * distance / (sigma * sigma))
                           : 2.0 / sigma * normal_density(t1);
  return {interval - shell, 8.0 * kEpsilon * (interval + shell)};
}

// A reduced ball is taken as isotropic when its standard deviations differ by at most this
// fraction of the tolerance, relative to the largest (docs 3.8): the closed form's error is then
// at most 13 times the relative difference, 0.13 of the tolerance.
constexpr double kIsotropyGap = 0.01;

// A reduced ball's first coordinate is thin, and the flights take it by Gauss-Hermite rules over
// discs (ball_thin_hermite) before Ruben's series, when its sigma is below this (in radii) and
// below kThinRatio of the next: the series would then need more than ~1 / (2 sigma^2) = 100
// chi-square terms (docs 3.7).
constexpr double kThinSigma = 0.07;
constexpr double kThinRatio = 0.3;

/// Docs section 3.2: Ruben (1962), P(Q <= 1) for Q = sum_i lambda_i (z_i + delta_i)^2, as the
/// mixture sum_k a_k P(chi^2_{n+2k} <= 1/beta), beta = lambda_min, whose weights a_k >= 0
/// sum to 1. Truncated after K terms the remainder lies in [0, (1 - sum_{k<K} a_k) F_{n+2K}].
/// Empty when K would exceed kRubenMaxTerms. The dimension n is a template parameter so that
/// the loops over it unroll and the running sums stay in registers.
template <int n>
std::optional<Estimate> ruben_series(const ReducedBall& ball, double absolute_tolerance) {
  std::array<double, n> variance{}, q{}, c{};
  for (int i = 0; i < n; ++i) variance[i] = ball.sigma[i] * ball.sigma[i];
  const double beta = variance[0];
  const double half_y = 0.5 / beta;  // P(chi^2 <= y), y = 1 / beta
  double half_noncentrality = 0.0;
  for (int i = 0; i < n; ++i) half_noncentrality += 0.5 * ball.offset[i] * ball.offset[i] / variance[i];
  // The weights a_k are Poisson-like around half_noncentrality and the chi-square terms
  // around half_y; both must stay where exp() is a normal number and the series is short.
  if (half_y > 700.0 || half_noncentrality > 700.0) return std::nullopt;

  // a_0 = prod_i sqrt(beta/lambda_i) exp(-sum delta_i^2 / 2) and
  //   k a_k = 1/2 sum_{r<k} a_r G_{k-r},  G_m = sum_i q_i^(m-1) (q_i + m c_i),
  // with q_i = 1 - beta/lambda_i in [0, 1) and c_i = beta delta_i^2 / lambda_i (Ruben 1962;
  // Farebrother 1984, AS 204). G is geometric-times-linear in m, so the convolution is
  // sum_i (q_i U_i + c_i V_i) with U_i = sum_r a_r q_i^(k-1-r), V_i = sum_r a_r (k-r) q_i^(k-1-r),
  // carried by U_i <- q_i U_i + a_k, V_i <- q_i V_i + U_i: linear cost, positive terms only.
  // Expanding the update, a_{k+1} = (X_k + Y a_k) / (2(k+1)) with
  // X_k = sum_i q_i (q_i + c_i) U_i + q_i c_i V_i (the sums before a_k enters) and the
  // constant Y = sum_i (q_i + c_i): a single multiply-add on the loop's dependency chain.
  double a = std::exp(-half_noncentrality);  // a_k, starting at a_0
  std::array<double, n> u_weight{}, v_weight{};
  double y_weight = 0.0;
  for (int i = 0; i < n; ++i) {
    const double ratio = beta / variance[i];
    a *= std::sqrt(ratio);
    q[i] = 1.0 - ratio;
    c[i] = ratio * ball.offset[i] * ball.offset[i] / variance[i];
    u_weight[i] = q[i] * (q[i] + c[i]);
    v_weight[i] = q[i] * c[i];
    y_weight += q[i] + c[i];
  }
  // U_i and V_i of the last two dimensions as one packet (two doubles, so SSE2 updates both in
  // one operation), the first of three as scalars.
  using Pair = Eigen::Array2d;
  constexpr int p0 = n - 2;
  const Pair q_pair(q[p0], q[p0 + 1]), u_weight_pair(u_weight[p0], u_weight[p0 + 1]),
      v_weight_pair(v_weight[p0], v_weight[p0 + 1]);
  Pair u_pair = Pair::Zero(), v_pair = Pair::Zero();
  double u_first = 0.0, v_first = 0.0;  // n == 3 only

  // Chi-square side: t_j = exp(-y/2) (y/2)^(n/2+j) / Gamma(n/2+j+1), so that
  // F_{n+2k}(y) = sum_{j>=k} t_j and, with S_k = a_0 + .. + a_k,
  // sum_{k<K} a_k F_{n+2k} = sum_{j<K} t_j S_j + S_{K-1} F_{n+2K}: positive terms only.
  const double half_n = 0.5 * n;
  // t_0 = exp(-y/2) (y/2)^(n/2) / Gamma(n/2 + 1), with Gamma(2) = 1, Gamma(5/2) = 3 sqrt(pi)/4.
  double t = std::exp(-half_y) * half_y *
             (n == 3 ? std::sqrt(half_y) / (0.75 * std::sqrt(std::numbers::pi)) : 1.0);
  double upper = chi_square_upper_tail(n, 2.0 * half_y);  // P(chi^2_{n+2k} > y), k = 0
  double weight_sum = 0.0, weight_compensation = 0.0;     // S_k (Neumaier summation)
  double weighted = 0.0;                                  // sum_{j<=k} t_j S_j

  double order = 1.0;  // k + 1, kept as a double (no int-to-double conversion per term)
  const std::array<double, 2>* reciprocals = kRubenReciprocals<n>.data();  // term k's
  // Term k in two halves: S_k, the chi-square sums and t_{k+1}; then a_{k+1}. The truncation
  // test sits between the halves of every 8th term, so that the seven terms before it run
  // without a branch (the test costs more than a term).
  auto chi_square_half = [&] {
    const double sum = weight_sum + a;
    // Neumaier's compensation, the larger addend first (max and min: no branch).
    weight_compensation += (std::max(weight_sum, a) - sum) + std::min(weight_sum, a);
    weight_sum = sum;
    weighted += t * (weight_sum + weight_compensation);
    upper += t;
    t *= half_y * order * (*reciprocals)[0];  // t_{k+1}
  };
  auto weight_half = [&] {
    // Summed as a tree and with h Y formed apart, the chain a_k -> a_{k+1} is one multiply-add.
    const Pair products = u_weight_pair * u_pair + v_weight_pair * v_pair;
    const double pair_sum = products[0] + products[1];
    const double x_weight = n == 3 ? (u_weight[0] * u_first + v_weight[0] * v_first) + pair_sum : pair_sum;
    const double half_reciprocal = (*reciprocals)[1];  // 1 / (2(k+1))
    const double next = half_reciprocal * x_weight + (half_reciprocal * y_weight) * a;  // a_{k+1}
    u_pair = q_pair * u_pair + a;
    v_pair = q_pair * v_pair + u_pair;
    if constexpr (n == 3) {
      u_first = q[0] * u_first + a;
      v_first = q[0] * v_first + u_first;
    }
    a = next;
    order += 1.0;
    ++reciprocals;
  };
  static_assert(kRubenMaxTerms % 8 == 0);
  for (int k = 7; k < kRubenMaxTerms; k += 8) {
    for (int j = 0; j < 7; ++j) {
      chi_square_half();
      weight_half();
    }
    chi_square_half();

    // Truncation after K = k+1 terms. F_{n+2K}(y) = 1 - upper while that is accurate; beyond,
    // sum_{j>=K} t_j <= t_K / (1 - rho) with rho = (y/2) / (n/2 + K + 1) < 1.
    const double partial = weight_sum + weight_compensation;  // S_k
    const double rho_denominator = half_n + order + 1.0;
    const bool complement_accurate = upper <= 0.5;
    if (complement_accurate || half_y < rho_denominator) {
      const double tail_weight = std::max(0.0, 1.0 - partial);
      const double chi_square_bound = complement_accurate ? 1.0 - upper : t;  // times 1/(1 - rho)
      const double one_minus_rho = complement_accurate ? 1.0 : (rho_denominator - half_y) / rho_denominator;
      const double lower_estimate = weighted + partial * chi_square_bound;  // <= P
      // Stop when the remainder is below half an ulp of the sum (or below the caller's
      // absolute tolerance), or when 1 - S is down to the rounding the a_k carry (a few eps)
      // and cannot be resolved further.
      if (tail_weight * chi_square_bound <=
              std::max(0.5 * kEpsilon * lower_estimate, absolute_tolerance) * one_minus_rho ||
          tail_weight <= 4.0 * kEpsilon) {
        double chi_square_tail;  // F_{n+2K}(y), accurately
        if (complement_accurate) {
          chi_square_tail = 1.0 - upper;
        } else {
          // Summed until what is left, at most the next term over 1 - rho (the ratios fall), is
          // below an ulp of the sum or a tenth of the caller's tolerance.
          chi_square_tail = 0.0;
          double term = t;
          for (double j = k + 1; term > 0.0; ++j) {
            chi_square_tail += term;
            const double ratio = half_y / (half_n + j + 1.0);
            term *= ratio;
            if (ratio < 1.0 && term <= std::max(kEpsilon * chi_square_tail, 0.1 * absolute_tolerance) * (1.0 - ratio))
              break;
          }
        }
        return Estimate{weighted + partial * chi_square_tail, tail_weight * chi_square_tail};
      }
    }
    weight_half();
  }
  return std::nullopt;
}

// The most radii disc_series takes at once.
constexpr int kMaxRadii = 80;

/// Docs 3.7: Ruben's series (section 3.2) for the disc (b_0 + s_0 z_0)^2 + (b_1 + s_1 z_1)^2 <= r_j^2
/// at several radii at once, into `probabilities`: the weights a_k depend on the disc's shape only,
/// so they are computed once, and only the chi-square terms F_{2+2k}(r_j^2 / beta) are per radius.
/// Each probability is within `absolute_tolerance` (the series' rigorous truncation bound). False
/// when a radius or the non-centrality takes the series out of range or past kRubenMaxTerms.
bool disc_series(const ReducedBall& disc, std::span<const double> radius_squared, double absolute_tolerance,
                 std::span<double> probabilities) {
  const int count = static_cast<int>(radius_squared.size());
  if (count > kMaxRadii || disc.dims != 2) return false;
  const std::array<double, 2> variance = {disc.sigma[0] * disc.sigma[0], disc.sigma[1] * disc.sigma[1]};
  const double beta = variance[0];
  const double half_noncentrality = 0.5 * (disc.offset[0] * disc.offset[0] / variance[0] +
                                           disc.offset[1] * disc.offset[1] / variance[1]);
  if (half_noncentrality > 700.0) return false;
  std::array<double, kMaxRadii> half_y{}, t{}, upper{}, weighted{};
  for (int j = 0; j < count; ++j) {
    half_y[j] = 0.5 * radius_squared[static_cast<std::size_t>(j)] / beta;  // 0: an empty disc, P = 0
    if (!(half_y[j] >= 0.0) || half_y[j] > 700.0) return false;
    upper[j] = std::exp(-half_y[j]);  // P(chi^2_2 > y)
    t[j] = upper[j] * half_y[j];      // t_0 = exp(-y/2) (y/2) / Gamma(2)
  }
  // The weights as in ruben_series: a_{k+1} = (X_k + Y a_k) / (2 (k + 1)), X_k from the running
  // sums U_i, V_i before a_k enters.
  double a = std::exp(-half_noncentrality);
  std::array<double, 2> q{}, u_weight{}, v_weight{}, u{}, v{};
  double y_weight = 0.0;
  for (int i = 0; i < 2; ++i) {
    const double ratio = beta / variance[i];
    a *= std::sqrt(ratio);
    q[i] = 1.0 - ratio;
    const double c = ratio * disc.offset[i] * disc.offset[i] / variance[i];
    u_weight[i] = q[i] * (q[i] + c);
    v_weight[i] = q[i] * c;
    y_weight += q[i] + c;
  }
  double weight_sum = 0.0, weight_compensation = 0.0;  // S_k (Neumaier summation)
  for (int k = 0; k < kRubenMaxTerms; ++k) {
    const double sum = weight_sum + a;
    weight_compensation += (std::max(weight_sum, a) - sum) + std::min(weight_sum, a);
    weight_sum = sum;
    const double partial = weight_sum + weight_compensation;  // S_k
    const double reciprocal = 1.0 / (k + 2.0);
    for (int j = 0; j < count; ++j) {
      weighted[j] += t[j] * partial;
      upper[j] += t[j];                        // P(chi^2_{2 + 2(k+1)} > y_j)
      t[j] *= half_y[j] * reciprocal;          // t_{k+1}
    }
    if (k % 8 == 7) {  // truncation after K = k + 1 terms, as in ruben_series
      const double tail_weight = std::max(0.0, 1.0 - partial);
      double bound = 0.0;  // the largest F_{2+2K}(y_j), bounded from above
      bool bounded = true;
      for (int j = 0; j < count; ++j) {
        const double rho_denominator = k + 3.0;  // n/2 + K + 1
        if (upper[j] <= 0.5) bound = std::max(bound, 1.0 - upper[j]);
        else if (half_y[j] < rho_denominator)
          bound = std::max(bound, t[j] * rho_denominator / (rho_denominator - half_y[j]));
        else bounded = false;
      }
      if (bounded && (tail_weight * bound <= absolute_tolerance || tail_weight <= 4.0 * kEpsilon)) {
        // F_{2+2K}(y_j): 1 - upper where that is accurate, else the sum of the t_m from m = K on,
        // all radii together, until what is left (at most the next term over 1 - rho) is below a
        // tenth of the tolerance or an ulp of the sum.
        std::array<double, kMaxRadii> chi_square{}, term{};
        bool summing = false;
        for (int j = 0; j < count; ++j) {
          chi_square[j] = upper[j] <= 0.5 ? 1.0 - upper[j] : 0.0;
          term[j] = upper[j] <= 0.5 ? 0.0 : t[j];
          summing = summing || term[j] > 0.0;
        }
        for (double m = k + 1.0; summing; ++m) {
          const double reciprocal = 1.0 / (m + 2.0);
          summing = false;
          for (int j = 0; j < count; ++j) {
            chi_square[j] += term[j];
            term[j] *= half_y[j] * reciprocal;
            const double rho = half_y[j] * reciprocal;
            const double rest = rho < 1.0 ? term[j] / (1.0 - rho) : std::numeric_limits<double>::infinity();
            summing = summing || (term[j] > 0.0 && rest > std::max(kEpsilon * chi_square[j], 0.1 * absolute_tolerance));
          }
        }
        for (int j = 0; j < count; ++j)
          probabilities[static_cast<std::size_t>(j)] = std::clamp(weighted[j] + partial * chi_square[j], 0.0, 1.0);
        return true;
      }
    }
    const double x_weight = u_weight[0] * u[0] + v_weight[0] * v[0] + u_weight[1] * u[1] + v_weight[1] * v[1];
    const double next = (x_weight + y_weight * a) / (2.0 * (k + 1.0));
    for (int i = 0; i < 2; ++i) {
      u[i] = q[i] * u[i] + a;
      v[i] = q[i] * v[i] + u[i];
    }
    a = next;
  }
  return false;
}

/// The n-point Gauss-Legendre rules on [-1, 1], n = kLegendreLadder[level] (the Jacobi matrix has
/// k / sqrt(4 k^2 - 1) beside its diagonal, the weights sum to 2), computed when the library is loaded.
/// Two successive rules from kTrustedLegendreLevel (16 points) on are trusted when they agree; the
/// ball's rules over its thin axis start there, the box's tensor rules from 8 points.
constexpr std::array<int, 6> kLegendreLadder = {8, 12, 16, 24, 32, 48};
constexpr int kTrustedLegendreLevel = 2;

const std::array<QuadratureRule, kLegendreLadder.size()> kLegendreRules = [] {
  std::array<QuadratureRule, kLegendreLadder.size()> rules;
  for (std::size_t l = 0; l < rules.size(); ++l)
    rules[l] = golub_welsch(kLegendreLadder[l], [](int k) { return k / std::sqrt(4.0 * k * k - 1.0); }, 2.0);
  return rules;
}();

/// A Gauss-Legendre rule on [lo, hi] for the standard normal density (its weights times phi), so
/// that, as a Gauss-Hermite rule, sum_k weights[k] f(nodes[k]) ~ E f(Z) over [lo, hi].
QuadratureRule legendre_rule(int level, double lo, double hi) {
  const QuadratureRule& rule = kLegendreRules[static_cast<std::size_t>(level)];
  const double middle = 0.5 * (lo + hi), half = 0.5 * (hi - lo);
  QuadratureRule out;
  for (; out.count < rule.count; ++out.count) {
    out.nodes[out.count] = middle + half * rule.nodes[out.count];
    out.weights[out.count] = half * rule.weights[out.count] * normal_density(out.nodes[out.count]);
  }
  return out;
}

/// The disc (b_0 + s_0 z_0)^2 + (b_1 + s_1 z_1)^2 <= r^2 where Ruben's series cannot go (a disc
/// concentrated near its circle, docs 3.7): settled by the design point's bounds, else by the rules
/// turned to it (ball_design_hermite in two dimensions). Empty when neither answers.
std::optional<double> disc_by_design_point(const ReducedBall& disc, double radius_squared, double tolerance) {
  if (!(radius_squared > 0.0)) return 0.0;
  const double radius = std::sqrt(radius_squared);
  const ReducedBall unit{2, {disc.sigma[0] / radius, disc.sigma[1] / radius, 0.0},
                         {disc.offset[0] / radius, disc.offset[1] / radius, 0.0}};
  const std::optional<DesignPoint> design = design_point(unit);
  if (!design) return std::nullopt;
  const bool inside = std::hypot(unit.offset[0], unit.offset[1]) < 1.0;
  if (design_point_bound(*design, 2, inside) <= tolerance) return inside ? 1.0 : 0.0;
  const std::optional<Estimate> rules = ball_design_hermite(unit, *design, tolerance);
  if (!rules) return std::nullopt;
  return std::clamp(rules->value, 0.0, 1.0);
}

/// Docs 3.7: a thin first coordinate (the smallest sigma) by one-dimensional rules, and at each of
/// their nodes the disc left to the other two by disc_series, which the thin coordinate alone made
/// slow or out of range in the three-dimensional series (its terms grow with
/// lambda_max / lambda_min and 1 / lambda_min). Where the thin coordinate's mass reaches no cut
/// (|x_0| = 1, kCutMass), its Gauss-Hermite rules climb the ladder from the level its slope gives
/// (as hermite_plan, against the disc's smaller sigma) up to 16 points; where it does, the integrand
/// vanishes beyond the cut and Gauss-Legendre rules of 16, 24, 32 and 48 points cover the admissible
/// part of the window that holds all but kCutMass x `tolerance` of the mass (the disc's probability
/// is an entire function of its squared radius, so the integrand is smooth up to the cut). Two
/// successive rules must agree to kHermiteAgreement x `tolerance`; the discs are summed to a
/// hundredth of it, by disc_series, or where that is out of range and `discs_by_design_point`
/// disc by disc at their design points (slower: the first try, before the series in three
/// dimensions, goes without). Empty when a disc finds no answer or no pair agrees.
std::optional<Estimate> ball_thin_hermite(const ReducedBall& ball, double tolerance, bool discs_by_design_point) {
  if (ball.dims != 3) return std::nullopt;
  const double b = ball.offset[0], sigma = ball.sigma[0];
  const double room = 1.0 - b * b;  // none: the mean beyond the cut, the rules over its near side
  const bool cut = !(room > 0.0) || mass_beyond_cut(ball, kFirstCoordinate) > kCutMass * tolerance;
  // The Legendre rules' window: the admissible z within it.
  const double window = cut_window(tolerance);
  const double lo = std::max((-1.0 - b) / sigma, -window), hi = std::min((1.0 - b) / sigma, window);
  if (!(lo < hi)) return std::nullopt;
  const ReducedBall disc{2, {ball.sigma[1], ball.sigma[2], 0.0}, {ball.offset[1], ball.offset[2], 0.0}};
  const int first = cut ? kTrustedLegendreLevel
                        : hermite_start_level((std::abs(b) + 6.0 * sigma) * sigma / (std::sqrt(room) * ball.sigma[1]));
  const int last = cut ? static_cast<int>(kLegendreLadder.size()) - 1 : 5;  // 48 or 16 points
  for (int level = first; level < last; ++level) {
    const QuadratureRule coarse = cut ? legendre_rule(level, lo, hi) : hermite_rule(level);
    const QuadratureRule fine = cut ? legendre_rule(level + 1, lo, hi) : hermite_rule(level + 1);
    std::array<double, kMaxRadii> radius_squared{}, probability{};
    const std::size_t count = coarse.count + fine.count;
    for (std::size_t k = 0; k < count; ++k) {
      const double x = b + sigma * (k < coarse.count ? coarse.nodes[k] : fine.nodes[k - coarse.count]);
      radius_squared[k] = std::max(1.0 - x * x, 0.0);
    }
    if (!disc_series(disc, std::span(radius_squared.data(), count), 0.01 * tolerance,
                     std::span(probability.data(), count))) {
      if (!discs_by_design_point) return std::nullopt;
      for (std::size_t k = 0; k < count; ++k) {  // out of the series' range: each disc on its own
        const std::optional<double> p = disc_by_design_point(disc, radius_squared[k], 0.01 * tolerance);
        if (!p) return std::nullopt;
        probability[k] = *p;
      }
    }
    double q_coarse = 0.0, q_fine = 0.0;
    for (std::size_t k = 0; k < coarse.count; ++k) q_coarse += coarse.weights[k] * probability[k];
    for (std::size_t k = 0; k < fine.count; ++k) q_fine += fine.weights[k] * probability[coarse.count + k];
    if (std::abs(q_fine - q_coarse) <= kHermiteAgreement * tolerance)
      return Estimate{q_fine, std::abs(q_fine - q_coarse)};
  }
  return std::nullopt;
}

// ---------------------------------------------------------------------------------------
// 4. Box (docs section 4): the cube |x_i| <= 1, sequentially or in whitened coordinates
// ---------------------------------------------------------------------------------------

/// { z in R^Dim : A z <= c }: the six faces of the cube.
template <int Dim>
struct Polytope {
  Eigen::Matrix<double, 6, Dim> A;
  Eigen::Matrix<double, 6, 1> c;
};

/// What the quadrature needs to know about a polytope along its first coordinate.
struct Profile {
  Range range;                       // extent of z_0 (empty when the polytope is)
  std::array<double, kMaxBreaks> breaks{};
  int break_count = 0;               // z_0 of the vertices: where the sections change shape
  double mode = 0.0;                 // z_0 of the point nearest the origin
};

template <int Dim>
bool contains(const Polytope<Dim>& polytope, const Vector<Dim>& z) {
  const Eigen::Matrix<double, 6, 1> slack = polytope.c - polytope.A * z;
  for (int k = 0; k < 6; ++k) {
    const double scale = std::abs(polytope.c[k]) + polytope.A.row(k).cwiseAbs().dot(z.cwiseAbs());
    if (slack[k] < -1e-12 * scale) return false;
  }
  return true;
}

/// Projection of the origin on {z : A_S z = c_S} for the rows in `rows` (count <= Dim);
/// empty when those rows are (nearly) linearly dependent.
template <int Dim>
std::optional<Vector<Dim>> project_origin(const Polytope<Dim>& polytope, const std::array<int, 3>& rows,
                                          int count) {
  if (count == 0) return Vector<Dim>::Zero();
  Eigen::Matrix<double, Eigen::Dynamic, Dim, 0, 3, Dim> normals(count, Dim);
  Eigen::Matrix<double, Eigen::Dynamic, 1, 0, 3, 1> levels(count);
  for (int i = 0; i < count; ++i) {
    normals.row(i) = polytope.A.row(rows[i]);
    levels[i] = polytope.c[rows[i]];
  }
  const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, 3, 3> gram = normals * normals.transpose();
  // Only exactly dependent rows are refused: nearly parallel faces are common (a thin
  // covariance direction stretches the cube into a long prism) and give genuine vertices;
  // a point from an ill-conditioned solve is still checked for feasibility by the caller.
  if (gram.determinant() == 0.0) return std::nullopt;
  // A vertex (count == Dim) is solved for directly: the normal equations would square the
  // condition number of a stretched polytope and push its vertices off their own faces.
  const Vector<Dim> point = count == Dim ? Vector<Dim>(normals.fullPivLu().solve(levels))
                                         : Vector<Dim>(normals.transpose() * gram.partialPivLu().solve(levels));
  if (!point.allFinite()) return std::nullopt;
  return point;
}

/// Vertices and nearest point by enumeration of active sets: a vertex is where Dim faces
/// meet; the point nearest the origin is the projection of the origin on the face (of some
/// dimension) that contains it, so it is the feasible projection of least norm.
template <int Dim>
Profile profile(const Polytope<Dim>& polytope) {
  Profile result;
  result.range = {std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity()};
  double nearest = std::numeric_limits<double>::infinity();
  auto consider = [&](const std::array<int, 3>& rows, int count) {
    const std::optional<Vector<Dim>> point = project_origin(polytope, rows, count);
    if (!point || !contains(polytope, *point)) return;
    const double z0 = (*point)[0];
    if (count == Dim) {
      result.range.lo = std::min(result.range.lo, z0);
      result.range.hi = std::max(result.range.hi, z0);
      if (result.break_count < kMaxBreaks) result.breaks[result.break_count++] = z0;
    }
    if (point->squaredNorm() < nearest) {
      nearest = point->squaredNorm();
      result.mode = z0;
    }
  };
  consider({0, 0, 0}, 0);
  for (int i = 0; i < 6; ++i) {
    consider({i, 0, 0}, 1);
    for (int j = i + 1; j < 6; ++j) {
      consider({i, j, 0}, 2);
      if constexpr (Dim == 3)
        for (int k = j + 1; k < 6; ++k) consider({i, j, k}, 3);
    }
  }
  if (!(result.range.lo < result.range.hi)) result.range = {};
  return result;
}

/// P(z_last in its interval) for the given outer coordinates: the innermost level.
template <int Dim>
double innermost_probability(const Polytope<Dim>& polytope, const Vector<Dim>& outer) {
  constexpr int last = Dim - 1;
  double lo = -std::numeric_limits<double>::infinity(), hi = std::numeric_limits<double>::infinity();
  for (int k = 0; k < 6; ++k) {
    const double coefficient = polytope.A(k, last);
    if (coefficient == 0.0) continue;  // a face parallel to z_last: the outer range holds it
    const double bound = (polytope.c[k] - polytope.A.row(k).head(last).dot(outer.head(last))) / coefficient;
    if (coefficient > 0.0) hi = std::min(hi, bound);
    else lo = std::max(lo, bound);
  }
  return normal_interval(lo, hi);
}

/// The section of a polytope at z_0 = value, in the remaining coordinates.
Polytope<2> section(const Polytope<3>& polytope, double value) {
  Polytope<2> result;
  result.A = polytope.A.rightCols<2>();
  result.c = polytope.c - polytope.A.col(0) * value;
  return result;
}

Estimate polygon_probability(const Polytope<2>& polygon) {
  const Profile shape = profile(polygon);
  auto integrand = [&](double z) { return normal_density(z) * innermost_probability(polygon, Vector<2>(z, 0.0)); };
  return integrate_log_concave(integrand, shape.range.lo, shape.range.hi, shape.mode,
                               std::span<const double>(shape.breaks.data(), shape.break_count), false);
}

Estimate polyhedron_probability(const Polytope<3>& polyhedron) {
  const Profile shape = profile(polyhedron);
  double worst_inner_error = 0.0;
  auto integrand = [&](double z) {
    const Estimate inner = polygon_probability(section(polyhedron, z));
    if (inner.value > 0.0) worst_inner_error = std::max(worst_inner_error, inner.error / inner.value);
    return normal_density(z) * inner.value;
  };
  Estimate result = integrate_log_concave(integrand, shape.range.lo, shape.range.hi, shape.mode,
                                          std::span<const double>(shape.breaks.data(), shape.break_count), false);
  result.error += worst_inner_error * result.value;
  return result;
}

/// Docs section 4: sequential conditioning x = d + L z with S = L L^T (Cholesky). Coordinate i
/// then depends on z_0..z_i only, so each level's range comes from one pair of faces and the
/// integrands have no kinks: one window per level. For well-conditioned S only (the caller
/// checks), since 1/L_ii sets how steep the inner integrands are.
Estimate box_sequential(const Matrix3& L, const Vector3& d) {
  auto range = [&](int i, double shift) {  // z_i with |d_i + shift + L_ii z_i| <= 1
    return Range{(-1.0 - d[i] - shift) / L(i, i), (1.0 - d[i] - shift) / L(i, i)};
  };
  double worst_inner_error = 0.0;
  auto level1 = [&](double z0) {
    const Range r = range(1, L(1, 0) * z0);
    auto integrand = [&](double z1) {
      const Range inner = range(2, L(2, 0) * z0 + L(2, 1) * z1);
      return normal_density(z1) * normal_interval(inner.lo, inner.hi);
    };
    const Estimate inner = integrate_log_concave(integrand, r.lo, r.hi, 0.0, {}, false);
    if (inner.value > 0.0) worst_inner_error = std::max(worst_inner_error, inner.error / inner.value);
    return inner.value;
  };
  auto integrand = [&](double z0) { return normal_density(z0) * level1(z0); };
  const Range r = range(0, 0.0);
  Estimate result = integrate_log_concave(integrand, r.lo, r.hi, 0.0, {}, false);
  result.error += worst_inner_error * result.value;
  return result;
}

// The sequential form is used when every conditional variance L_ii^2 is at least this
// fraction of the marginal S_ii; nearer singular, the whitened polytope (docs section 4).
constexpr double kSequentialConditioning = 1e-4;

/// z in `range` with lo < slope z < hi (all z when slope is 0 and lo < 0 < hi, none when not).
Range restrict(Range range, double slope, double lo, double hi) {
  if (slope == 0.0) return lo < 0.0 && 0.0 < hi ? range : Range{};
  const double a = lo / slope, b = hi / slope;
  return {std::max(range.lo, std::min(a, b)), std::min(range.hi, std::max(a, b))};
}

/// Docs section 4, flights only: the sequential form by tensor Gauss-Legendre rules of 8 to 48
/// points (kLegendreLadder) in z_0 and z_1. Each coordinate's range is cut to the window |z| <= w that holds all
/// but kCutMass x `tolerance` of its mass, and to where the levels inside it keep a range of their own
/// in their windows: a coordinate that moves an inner interval steeply (a thin direction oblique to
/// the axes) then spans only the narrow band where the inner probability changes, not its whole
/// window. The ranges come from pairs of faces, so the integrands are analytic on them. Two
/// successive rules must agree to kHermiteAgreement x `tolerance` (three below 16 points); empty when
/// none do, and the full computation answers.
std::optional<Estimate> box_legendre(const Matrix3& L, const Vector3& d, double tolerance) {
  const double w = cut_window(tolerance);
  // The shift s_i = sum_{j<i} L_ij z_j that keeps level i's interval |d_i + s_i + L_ii z_i| <= 1
  // within reach of its window: -1 - d_i - w L_ii < s_i < 1 - d_i + w L_ii.
  auto reach = [&](int i) { return Range{-1.0 - d[i] - w * L(i, i), 1.0 - d[i] + w * L(i, i)}; };
  auto own = [&](int i, double shift) {  // z_i with |d_i + shift + L_ii z_i| <= 1, in the window
    return Range{std::max((-1.0 - d[i] - shift) / L(i, i), -w), std::min((1.0 - d[i] - shift) / L(i, i), w)};
  };
  const Range reach1 = reach(1), reach2 = reach(2);
  Range r0 = restrict(own(0, 0.0), L(1, 0), reach1.lo, reach1.hi);
  const double spread2 = std::abs(L(2, 1)) * w;  // what z_1 in its window can add to s_2
  r0 = restrict(r0, L(2, 0), reach2.lo - spread2, reach2.hi + spread2);
  if (!(r0.lo < r0.hi)) return Estimate{0.0, 0.0};
  // Where an inner interval's end crosses the edge of its window, the inner probability turns
  // between 0 and its plateau: the pieces between such points are integrated one by one.
  auto crossings = [&](int i, double base, double slope) {  // z with (+-1 - d_i - base - slope z) / L_ii = +-w
    std::array<double, 4> at{};
    for (int k = 0; k < 4; ++k) at[k] = ((k < 2 ? 1.0 : -1.0) - d[i] - base - (k % 2 ? w : -w) * L(i, i)) / slope;
    return at;
  };
  auto composite = [&](int level, Range range, std::span<const double> breaks, auto&& f) {
    // The slots no break fills stay at range.hi, where they close no piece.
    std::array<double, 10> cuts;
    cuts.fill(range.hi);
    cuts[0] = range.lo;
    std::size_t count = 1;
    for (const double cut : breaks)
      if (cut > range.lo && cut < range.hi && count + 1 < cuts.size()) cuts[count++] = cut;
    std::sort(cuts.begin(), cuts.end());
    double total = 0.0;
    for (std::size_t piece = 0; piece + 1 < cuts.size() && cuts[piece] < range.hi; ++piece) {
      const QuadratureRule rule = legendre_rule(level, cuts[piece], cuts[piece + 1]);
      for (std::size_t k = 0; k < rule.count; ++k) total += rule.weights[k] * f(rule.nodes[k]);
    }
    return total;
  };
  // z_0 turns level 1's interval directly, and the innermost one through L_20 (taken at z_1 = 0).
  std::array<double, 8> breaks0{};
  std::size_t break_count = 0;
  for (const int i : {1, 2})
    if (L(i, 0) != 0.0)
      for (const double cut : crossings(i, 0.0, L(i, 0))) breaks0[break_count++] = cut;
  auto sum = [&](int level) {
    return composite(level, r0, std::span<const double>(breaks0.data(), break_count), [&](double z0) {
      const Range r1 = restrict(own(1, L(1, 0) * z0), L(2, 1), reach2.lo - L(2, 0) * z0, reach2.hi - L(2, 0) * z0);
      if (!(r1.lo < r1.hi)) return 0.0;
      const std::array<double, 4> breaks1 = crossings(2, L(2, 0) * z0, L(2, 1));
      return composite(level, r1, std::span<const double>(breaks1.data(), L(2, 1) != 0.0 ? 4 : 0), [&](double z1) {
        const double shift = L(2, 0) * z0 + L(2, 1) * z1;
        return normal_interval((-1.0 - d[2] - shift) / L(2, 2), (1.0 - d[2] - shift) / L(2, 2));
      });
    });
  };
  // Below kTrustedLegendreLevel three successive rules must agree: two low-order rules can agree by
  // chance on a tail they both miss (8 and 12 points over a window's far end).
  double coarser = sum(0), coarse = sum(1);
  for (int level = 2; level < static_cast<int>(kLegendreLadder.size()); ++level) {
    const double fine = sum(level);
    double difference = std::abs(fine - coarse);
    if (level - 1 < kTrustedLegendreLevel) difference = std::max(difference, std::abs(coarse - coarser));
    if (difference <= kHermiteAgreement * tolerance) return Estimate{fine, difference};
    coarser = coarse;
    coarse = fine;
  }
  return std::nullopt;
}

// ---------------------------------------------------------------------------------------
// 5. Arguments and the principal axes
// ---------------------------------------------------------------------------------------

void check_arguments(const char* function, const Vector3& mean, const Matrix3& cov, const Vector3& center,
                     double eps) {
  if (!(eps > 0.0) || !std::isfinite(eps))
    throw std::invalid_argument(std::string(function) + ": eps must be positive and finite, got " +
                                std::to_string(eps));
  if (!mean.allFinite() || !center.allFinite() || !cov.allFinite())
    throw std::invalid_argument(std::string(function) + ": mean, center and cov must be finite");
}

/// x = (p - center) / eps ~ N(offset, V diag(variance) V^T) with variance ascending (>= 0).
struct PrincipalAxes {
  Vector3 variance;
  Matrix3 axes;  // columns: eigenvectors
  Vector3 mean;  // d = (mean - center) / eps in the original axes
};

PrincipalAxes principal_axes(const char* function, const Vector3& mean, const Matrix3& cov,
                             const Vector3& center, double eps) {
  // Divide twice rather than by eps^2, which could overflow or underflow on its own.
  const Matrix3 scaled = (0.5 * (cov + cov.transpose()) / eps) / eps;
  // The closed-form 3x3 solver is four times faster than QR iteration; it is kept only when
  // its eigenvectors are orthonormal and reproduce S to a few ulps of ||S||.
  Eigen::SelfAdjointEigenSolver<Matrix3> solver;
  solver.computeDirect(scaled);
  const Matrix3& axes = solver.eigenvectors();
  const double size = scaled.cwiseAbs().maxCoeff();
  const bool accurate =
      (axes.transpose() * axes - Matrix3::Identity()).cwiseAbs().maxCoeff() <= kDirectSolverTolerance &&
      (axes * solver.eigenvalues().asDiagonal() * axes.transpose() - scaled).cwiseAbs().maxCoeff() <=
          kDirectSolverTolerance * size;
  if (!accurate) solver.compute(scaled);
  Vector3 variance = solver.eigenvalues();
  const double largest = std::max(variance[2], 0.0);
  if (variance[0] < -kIndefiniteRatio * largest)
    throw NumericalError(std::string(function) + ": covariance is not positive semi-definite (eigenvalue " +
                         std::to_string(variance[0] * eps * eps) + ")");
  for (int i = 0; i < 3; ++i)
    if (variance[i] <= kNegligibleVarianceRatio * largest) variance[i] = 0.0;
  return {variance, solver.eigenvectors(), (mean - center) / eps};
}

/// The largest bound on 1 - P (or on P) that settles P at 1 (or at 0): the tolerance, or at full
/// accuracy (tolerance 0) half an ulp of 1 (or half the least subnormal).
double settles_at_one_within(double tolerance) { return std::max(0.5 * 0.5 * kEpsilon, tolerance); }
double settles_at_zero_within(double tolerance) {
  return std::max(0.5 * std::numeric_limits<double>::denorm_min(), tolerance);
}

ProbabilityEstimate make(double probability, double error, ProbabilityMethod method) {
  return {std::clamp(probability, 0.0, 1.0), error, method};
}

/// Docs 3.4 without the principal axes: the shortcut bounds with ||S||_F >= lambda_max in place
/// of lambda_max (S = cov / eps^2, symmetric). For x - d ~ N(0, S), |x - d|^2 <= lambda_max chi^2_3,
/// so the ball of radius |1 - |d|| about the mean d bounds the answer:
///   |d| < 1:  1 - P <= P(chi^2_3 > (1 - |d|)^2 / ||S||_F)   (the unit ball contains that ball)
///   |d| > 1:  P     <= P(chi^2_3 > (|d| - 1)^2 / ||S||_F)   (that ball misses the unit ball)
/// Empty unless S is positive definite (its Cholesky factorisation succeeds), so that a
/// covariance the full computation would refuse is never settled here.
struct QuickBall {
  bool mean_inside = false;  // |d| < 1: the bound is on 1 - P; else on P
  double bound = 1.0;
};

std::optional<QuickBall> quick_ball_bound(const Vector3& mean, const Matrix3& cov, const Vector3& center,
                                          double eps) {
  const Matrix3 scaled = (0.5 * (cov + cov.transpose()) / eps) / eps;
  const Eigen::LLT<Matrix3> cholesky(scaled);
  if (cholesky.info() != Eigen::Success) return std::nullopt;
  const double distance = ((mean - center) / eps).norm();
  if (distance == 1.0) return std::nullopt;
  const double frobenius = scaled.norm();
  if (!(frobenius > 0.0) || !std::isfinite(frobenius)) return std::nullopt;
  const double gap = distance < 1.0 ? 1.0 - distance : distance - 1.0;
  return QuickBall{distance < 1.0, chi_square_upper_tail(3, gap * gap / frobenius)};
}

}  // namespace

// ---------------------------------------------------------------------------------------
// Public functions
// ---------------------------------------------------------------------------------------

std::string_view to_string(Region region) { return region == Region::box ? "box" : "ball"; }

bool parse(std::string_view text, Region& region) {
  if (text == "ball") region = Region::ball;
  else if (text == "box") region = Region::box;
  else return false;
  return true;
}

std::string_view to_string(ProbabilityMethod method) {
  switch (method) {
    case ProbabilityMethod::exact: return "exact";
    case ProbabilityMethod::ruben_series: return "ruben-series";
    case ProbabilityMethod::nested_quadrature: return "nested-quadrature";
    case ProbabilityMethod::gauss_legendre: return "gauss-legendre";
    case ProbabilityMethod::gauss_hermite: return "gauss-hermite";
  }
  return "?";
}

namespace {

/// The ball probability to the last digits (tolerance 0) or, for the flights, to an absolute
/// `tolerance`: the shortcuts of docs 3.4 settle at 0 or 1 when their bound is within it, and
/// Ruben's series stops once its remainder is (docs 3.4, "tolerance shortcut").
ProbabilityEstimate ball_estimate(const Vector3& mean, const Matrix3& cov, const Vector3& center, double eps,
                                  double tolerance) {
  check_arguments("ball_probability", mean, cov, center, eps);
  const double settles_at_one = settles_at_one_within(tolerance), settles_at_zero = settles_at_zero_within(tolerance);
  // The shortcuts of docs 3.4 first, with a bound that needs no eigendecomposition: they settle
  // most of the filter's steps (spread much smaller than eps) for the price of a 3 x 3 Cholesky.
  if (const std::optional<QuickBall> quick = quick_ball_bound(mean, cov, center, eps)) {
    if (quick->mean_inside && quick->bound <= settles_at_one) return make(1.0, quick->bound, ProbabilityMethod::exact);
    if (!quick->mean_inside && quick->bound <= settles_at_zero)
      return make(0.0, quick->bound, ProbabilityMethod::exact);
  }
  const PrincipalAxes principal = principal_axes("ball_probability", mean, cov, center, eps);
  const Vector3 offset = principal.axes.transpose() * principal.mean;

  // Zero-variance directions are constants: they use up part of the radius (docs 3.1).
  double radius_squared = 1.0;
  ReducedBall ball;
  for (int i = 0; i < 3; ++i) {
    if (principal.variance[i] == 0.0) {
      radius_squared -= offset[i] * offset[i];
    } else {
      ball.sigma[ball.dims] = std::sqrt(principal.variance[i]);
      ball.offset[ball.dims] = offset[i];
      ++ball.dims;
    }
  }
  if (ball.dims == 0) return make(radius_squared >= 0.0 ? 1.0 : 0.0, 0.0, ProbabilityMethod::exact);
  if (!(radius_squared > 0.0)) return make(0.0, 0.0, ProbabilityMethod::exact);
  const double radius = std::sqrt(radius_squared);
  double offset_squared = 0.0;
  for (int i = 0; i < ball.dims; ++i) {
    ball.sigma[i] /= radius;
    ball.offset[i] /= radius;
    offset_squared += ball.offset[i] * ball.offset[i];
  }
  const double slack = 1.0 - offset_squared;

  if (ball.dims == 1) {
    const Range range = quadratic_range(ball.offset[0], ball.sigma[0], slack);
    return make(normal_interval(range.lo, range.hi), 0.0, ProbabilityMethod::exact);
  }

  // Rigorous bounds from the balls around the mean inside and outside the unit ball
  // (docs 3.4): when they settle the answer to half an ulp, they are the answer.
  const double distance = std::sqrt(offset_squared);
  const double largest_variance = ball.sigma[ball.dims - 1] * ball.sigma[ball.dims - 1];
  if (distance < 1.0) {
    const double outside = chi_square_upper_tail(ball.dims, (1.0 - distance) * (1.0 - distance) / largest_variance);
    if (outside <= settles_at_one) return make(1.0, outside, ProbabilityMethod::exact);
  } else {
    const double inside = chi_square_upper_tail(ball.dims, (distance - 1.0) * (distance - 1.0) / largest_variance);
    if (inside <= settles_at_zero) return make(0.0, inside, ProbabilityMethod::exact);
    const double slab = slab_bound(ball, distance);
    if (slab <= settles_at_zero) return make(0.0, slab, ProbabilityMethod::exact);
  }
  const double isotropy_gap = std::max(kIsotropyGap * tolerance, 4.0 * kEpsilon);
  if (ball.dims == 3 && ball.sigma[2] - ball.sigma[0] <= isotropy_gap * ball.sigma[2]) {
    const double sigma = std::sqrt((ball.sigma[0] * ball.sigma[0] + ball.sigma[1] * ball.sigma[1] +
                                    ball.sigma[2] * ball.sigma[2]) / 3.0);
    const Estimate isotropic = isotropic_ball(distance, sigma);
    const double anisotropy = 13.0 * (ball.sigma[2] - ball.sigma[0]) / ball.sigma[2];
    // To the last digits only where the terms do not cancel (then relative error ~ eps).
    if (tolerance > 0.0 || isotropic.error <= 32.0 * kEpsilon * isotropic.value)
      return make(isotropic.value, isotropic.error + anisotropy, ProbabilityMethod::exact);
  }

  if (tolerance > 0.0 && ball.dims == 3 && ball.sigma[0] <= kThinRatio * ball.sigma[1] && ball.sigma[0] < kThinSigma)
    if (const std::optional<Estimate> hermite = ball_thin_hermite(ball, tolerance, false))
      return make(hermite->value, hermite->error, ProbabilityMethod::gauss_hermite);
  // The reduced ball has radius 1: an absolute tolerance on P is one on the series.
  if (const std::optional<Estimate> series =
          ball.dims == 2 ? ruben_series<2>(ball, tolerance) : ruben_series<3>(ball, tolerance))
    return make(series->value, series->error, ProbabilityMethod::ruben_series);
  // The design point's bounds (docs 3.4), where the series does not answer.
  const std::optional<DesignPoint> design = design_point(ball);
  if (design) {
    const bool inside = distance < 1.0;
    const double bound = design_point_bound(*design, ball.dims, inside);
    if (bound <= (inside ? settles_at_one : settles_at_zero))
      return make(inside ? 1.0 : 0.0, bound, ProbabilityMethod::exact);
  }
  if (tolerance > 0.0) {
    if (const std::optional<Estimate> hermite = ball_hermite(ball, tolerance))
      return make(hermite->value, hermite->error, ProbabilityMethod::gauss_hermite);
    if (const std::optional<Estimate> hermite = design ? ball_design_hermite(ball, *design, tolerance) : std::nullopt)
      return make(hermite->value, hermite->error, ProbabilityMethod::gauss_hermite);
    if (const std::optional<Estimate> hermite = ball_thin_hermite(ball, tolerance, true))
      return make(hermite->value, hermite->error, ProbabilityMethod::gauss_hermite);
    if (const std::optional<Estimate> hermite = ball_hermite_outer(ball, tolerance))
      return make(hermite->value, hermite->error, ProbabilityMethod::gauss_hermite);
  }
  // The flights' last resort to their tolerance: each of the (at most) two levels to a quarter
  // of it relative to its integral, so that the sum of the errors stays within it (P <= 1).
  const Estimate quadrature =
      ball_quadrature(ball, 0, slack, tolerance > 0.0 ? std::max(kQuadratureTolerance, 0.25 * tolerance)
                                                      : kQuadratureTolerance);
  return make(quadrature.value, quadrature.error, ProbabilityMethod::nested_quadrature);
}

/// The box probability to the last digits (tolerance 0) or, for the flights, to an absolute
/// `tolerance`: the marginal bounds settle at 0 or 1 when they are within it, and the sequential
/// form goes by Gauss-Legendre rules (box_legendre) before the full quadrature.
ProbabilityEstimate box_estimate(const Vector3& mean, const Matrix3& cov, const Vector3& center, double eps,
                                 double tolerance) {
  check_arguments("box_probability", mean, cov, center, eps);
  const Vector3 offset = (mean - center) / eps;
  const bool diagonal = cov(0, 1) == 0.0 && cov(0, 2) == 0.0 && cov(1, 2) == 0.0 && cov(1, 0) == 0.0 &&
                        cov(2, 0) == 0.0 && cov(2, 1) == 0.0;
  if (diagonal) {  // independent coordinates: the product of three intervals, exactly
    if ((cov.diagonal().array() < 0.0).any())
      throw NumericalError("box_probability: covariance has a negative variance");
    double probability = 1.0;
    for (int i = 0; i < 3; ++i) {
      const double sigma = std::sqrt(cov(i, i)) / eps;
      if (sigma == 0.0) probability *= std::abs(offset[i]) <= 1.0 ? 1.0 : 0.0;
      else probability *= normal_interval((-1.0 - offset[i]) / sigma, (1.0 - offset[i]) / sigma);
    }
    return make(probability, 0.0, ProbabilityMethod::exact);
  }

  const PrincipalAxes principal = principal_axes("box_probability", mean, cov, center, eps);
  const Matrix3 scaled = (0.5 * (cov + cov.transpose()) / eps) / eps;
  if (tolerance > 0.0) {  // Docs section 4: the box is the intersection of three slabs |x_i| <= 1
    const double settles_at_one = settles_at_one_within(tolerance), settles_at_zero = settles_at_zero_within(tolerance);
    double outside_some = 0.0, inside_all = 1.0;  // P >= 1 - sum_i P(|x_i| > 1), P <= min_i P(|x_i| <= 1)
    std::array<double, 3> slab{};
    for (int i = 0; i < 3; ++i) {
      const double sigma = std::sqrt(scaled(i, i));
      slab[i] = sigma > 0.0 ? normal_interval((-1.0 - offset[i]) / sigma, (1.0 - offset[i]) / sigma)
                            : (std::abs(offset[i]) <= 1.0 ? 1.0 : 0.0);
      outside_some += 1.0 - slab[i];
      inside_all = std::min(inside_all, slab[i]);
    }
    if (inside_all <= settles_at_zero) return make(0.0, inside_all, ProbabilityMethod::exact);
    if (outside_some <= settles_at_one) return make(1.0, outside_some, ProbabilityMethod::exact);
    // The rules take the most constrained coordinate outermost (Genz's variable order, on the
    // marginals): a box is the same for any order of its coordinates.
    std::array<int, 3> order{0, 1, 2};
    std::sort(order.begin(), order.end(), [&](int a, int b) { return slab[a] < slab[b]; });
    Matrix3 reordered;
    Vector3 reordered_offset;
    for (int i = 0; i < 3; ++i) {
      reordered_offset[i] = offset[order[i]];
      for (int j = 0; j < 3; ++j) reordered(i, j) = scaled(order[i], order[j]);
    }
    const Eigen::LLT<Matrix3> cholesky(reordered);
    if (cholesky.info() == Eigen::Success)
      if (const std::optional<Estimate> rules = box_legendre(cholesky.matrixL(), reordered_offset, tolerance))
        return make(rules->value, rules->error, ProbabilityMethod::gauss_legendre);
  }
  const Eigen::LLT<Matrix3> cholesky(scaled);
  if (cholesky.info() == Eigen::Success) {
    const Matrix3 L = cholesky.matrixL();
    if ((L.diagonal().array().square() >= kSequentialConditioning * scaled.diagonal().array()).all()) {
      const Estimate sequential = box_sequential(L, offset);
      return make(sequential.value, sequential.error, ProbabilityMethod::nested_quadrature);
    }
  }
  // x = d + W z with W = V_r diag(sqrt(lambda_r)) over the r positive variances, ascending:
  // the largest is innermost, where it is integrated exactly (docs section 4).
  Eigen::Matrix<double, 3, Eigen::Dynamic, 0, 3, 3> whitening(3, 0);
  for (int i = 0; i < 3; ++i) {
    if (principal.variance[i] == 0.0) continue;
    whitening.conservativeResize(Eigen::NoChange, whitening.cols() + 1);
    whitening.col(whitening.cols() - 1) = principal.axes.col(i) * std::sqrt(principal.variance[i]);
  }
  const int rank = static_cast<int>(whitening.cols());
  if (rank == 0) {
    const bool inside = (offset.array().abs() <= 1.0).all();
    return make(inside ? 1.0 : 0.0, 0.0, ProbabilityMethod::exact);
  }
  // Faces: W_i z <= 1 - d_i and -W_i z <= 1 + d_i.
  Eigen::Matrix<double, 6, Eigen::Dynamic, 0, 6, 3> normals(6, rank);
  normals << whitening, -whitening;
  Eigen::Matrix<double, 6, 1> levels;
  levels << (1.0 - offset.array()).matrix(), (1.0 + offset.array()).matrix();

  if (rank == 1) {
    Polytope<1> segment{normals, levels};
    return make(innermost_probability(segment, Vector<1>(Vector<1>::Zero())), 0.0, ProbabilityMethod::exact);
  }
  const Estimate quadrature = rank == 2 ? polygon_probability(Polytope<2>{normals, levels})
                                        : polyhedron_probability(Polytope<3>{normals, levels});
  return make(quadrature.value, quadrature.error, ProbabilityMethod::nested_quadrature);
}

/// `tolerance`, refused with std::invalid_argument naming `function` unless in [0, 1).
double checked_tolerance(const char* function, double tolerance) {
  if (!(tolerance >= 0.0 && tolerance < 1.0))
    throw std::invalid_argument(std::string(function) + ": tolerance must lie in [0, 1)");
  return tolerance;
}

}  // namespace

ProbabilityEstimate ball_probability_estimate(const Vector3& mean, const Matrix3& cov, const Vector3& center,
                                              double eps) {
  return ball_estimate(mean, cov, center, eps, 0.0);
}

ProbabilityEstimate ball_probability_estimate(const Vector3& mean, const Matrix3& cov, const Vector3& center,
                                              double eps, double tolerance) {
  return ball_estimate(mean, cov, center, eps, checked_tolerance("ball_probability_estimate", tolerance));
}

double ball_probability(const Vector3& mean, const Matrix3& cov, const Vector3& center, double eps) {
  return ball_probability_estimate(mean, cov, center, eps).probability;
}

ProbabilityEstimate box_probability_estimate(const Vector3& mean, const Matrix3& cov, const Vector3& center,
                                             double eps) {
  return box_estimate(mean, cov, center, eps, 0.0);
}

ProbabilityEstimate box_probability_estimate(const Vector3& mean, const Matrix3& cov, const Vector3& center,
                                             double eps, double tolerance) {
  return box_estimate(mean, cov, center, eps, checked_tolerance("box_probability_estimate", tolerance));
}

double box_probability(const Vector3& mean, const Matrix3& cov, const Vector3& center, double eps) {
  return box_probability_estimate(mean, cov, center, eps).probability;
}

double region_probability(Region region, const Vector3& mean, const Matrix3& cov, const Vector3& center,
                          double eps) {
  return region == Region::box ? box_probability(mean, cov, center, eps)
                               : ball_probability(mean, cov, center, eps);
}

double mixture_probability(Region region, std::span<const MixtureComponent> components, const Vector3& center,
                           double eps) {
  return mixture_probability(region, components, center, eps, 0.0);
}

double mixture_probability(Region region, std::span<const MixtureComponent> components, const Vector3& center,
                           double eps, double tolerance) {
  checked_tolerance("mixture_probability", tolerance);
  double total_weight = 0.0;
  int count = 0;
  for (const MixtureComponent& component : components) {
    if (!(component.weight >= 0.0) || !std::isfinite(component.weight))
      throw std::invalid_argument("mixture_probability: weights must be finite and non-negative");
    total_weight += component.weight;
    count += component.weight > 0.0 ? 1 : 0;
  }
  // The error budget tolerance * sum w is shared equally among the components: component j may
  // be off by tolerance * sum w / (count w_j), so a light component is computed more coarsely.
  const double budget = count > 0 ? tolerance * total_weight / count : 0.0;
  double health = 0.0;
  for (const MixtureComponent& component : components) {
    if (component.weight == 0.0) continue;
    if (tolerance > 0.0) {
      const double allowed = budget / component.weight;
      health += component.weight * (region == Region::ball
                                        ? ball_estimate(component.mean, component.cov, center, eps, allowed)
                                        : box_estimate(component.mean, component.cov, center, eps, allowed))
                                       .probability;
      continue;
    }
    health += component.weight * region_probability(region, component.mean, component.cov, center, eps);
  }
  return std::clamp(health, 0.0, 1.0);
}

}  // namespace copterhealth::health
