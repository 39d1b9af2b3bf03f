// The 0/1 threshold rule of the paper's Fig. 13, the baseline the health degree is compared
// with: healthy (1) when the estimated position is inside the health set, else 0. It ignores
// the estimate's uncertainty, which is the point of the comparison.
#pragma once

#include "copterhealth/core/types.hpp"
#include "copterhealth/health/region_probability.hpp"

namespace copterhealth::health {

/// 1 when `estimate` lies in the health set of `region` around `center` (boundary included),
/// else 0. eps > 0 and finite, estimate and center finite (std::invalid_argument otherwise).
int threshold_health(Region region, const Vector3& estimate, const Vector3& center, double eps);

}  // namespace copterhealth::health
