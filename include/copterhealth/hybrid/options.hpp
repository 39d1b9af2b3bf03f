// Switches of the estimators. The classic IMM is Table 2; the modified IMM is Table 3,
// whose two modifications can be switched on one at a time (docs/imm.md).
#pragma once

#include <string_view>

namespace copterhealth::hybrid {

/// How a mode treats the measurement rows it distrusts (Observation::suspect).
/// See docs/imm.md ("Observation policies") for the definitions and docs/estimator-comparison.md for the measurements behind the default.
enum class ObservationPolicy {
  drop,     // the paper's: suspect rows removed from the update and from the likelihood
  inflate,  // all rows used; suspect rows get R + V in the update and in the likelihood
  discard,  // suspect rows removed from the update; likelihood in the full space with S + V
};

/// The covariance each mode-matched filter starts its cycle from.
enum class CovarianceSetting {
  mixed,            // Table 2 step 1.4: mixed covariance with the spread term (classic IMM)
  own,              // Table 3 step 1.4, reading (a): P0_j = P_j(k-1|k-1)
  mixed_no_spread,  // Table 3 step 1.4, reading (b): P0_j = sum_i mu_ij P_i(k-1|k-1)
};

/// Table 3 step 5: Pi(k) = Theta Pi(k-1) Theta, with our reading of the missing eq. (16).
enum class TransitionUpdate {
  none,     // constant Pi (classic IMM)
  relabel,  // Theta exchanges rows/columns of the last recognised mode and the one now recognised
};

struct ImmOptions {
  CovarianceSetting covariance = CovarianceSetting::mixed;
  TransitionUpdate transition_update = TransitionUpdate::none;
  ObservationPolicy policy = ObservationPolicy::discard;
  double recognition_threshold = 0.9;  // mu_T of Table 2 step 3.3 [choice]
  /// Self-awareness, beyond the paper (docs/imm.md, "Self-awareness"): a window of the normalised
  /// innovations squared of each step's most probable mode and their degrees of freedom,
  /// forgetting with a memory of `consistency_memory` steps (0: off). When their mean per degree
  /// of freedom exceeds `unexplained_ratio` (0: never), no mode explains the data: none is
  /// recognised, and Imm::uncertainty_scale() says how much less sure the estimate is.
  double consistency_memory = 0.0;
  double unexplained_ratio = 0.0;
};

/// Table 2 exactly (with the given observation policy).
inline ImmOptions classic_imm_options(ObservationPolicy policy = ObservationPolicy::discard) {
  return {CovarianceSetting::mixed, TransitionUpdate::none, policy, 0.9};
}

/// Table 3 with both modifications on; the covariance reading defaults to mixed_no_spread.
inline ImmOptions modified_imm_options(ObservationPolicy policy = ObservationPolicy::discard) {
  return {CovarianceSetting::mixed_no_spread, TransitionUpdate::relabel, policy, 0.9};
}

std::string_view to_string(ObservationPolicy policy);
std::string_view to_string(CovarianceSetting setting);
std::string_view to_string(TransitionUpdate update);
/// Parse the names above ("drop", "mixed-no-spread", ...); false when unknown.
bool parse(std::string_view text, ObservationPolicy& policy);
bool parse(std::string_view text, CovarianceSetting& setting);
bool parse(std::string_view text, TransitionUpdate& update);

}  // namespace copterhealth::hybrid
