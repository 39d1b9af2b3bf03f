#include "copterhealth/health/threshold_rule.hpp"

#include <cmath>
#include <stdexcept>

namespace copterhealth::health {

int threshold_health(Region region, const Vector3& estimate, const Vector3& center, double eps) {
  if (!(eps > 0.0) || !std::isfinite(eps) || !estimate.allFinite() || !center.allFinite())
    throw std::invalid_argument("threshold_health: eps must be positive and finite, positions finite");
  const Vector3 offset = estimate - center;
  const bool inside = region == Region::box ? offset.cwiseAbs().maxCoeff() <= eps : offset.norm() <= eps;
  return inside ? 1 : 0;
}

}  // namespace copterhealth::health
