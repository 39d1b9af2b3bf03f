#include "copterhealth/core/step_time.hpp"

#include <algorithm>
#include <cmath>

namespace copterhealth {

StepTimeSummary summarise_step_times(std::vector<double> times_us, double sample_period) {
  StepTimeSummary s;
  s.sample_period = sample_period;
  if (times_us.empty()) return s;
  std::sort(times_us.begin(), times_us.end());
  const auto quantile = [&](double p) {
    const auto rank = static_cast<std::size_t>(std::ceil(p * static_cast<double>(times_us.size())));
    return times_us[std::clamp<std::size_t>(rank, 1, times_us.size()) - 1];
  };
  s.steps = static_cast<long>(times_us.size());
  s.p50 = quantile(0.5);
  s.p99 = quantile(0.99);
  s.p999 = quantile(0.999);
  s.max = times_us.back();
  if (s.p999 > 0.0) s.realtime_margin = sample_period * 1e6 / s.p999;
  return s;
}

StepTimeSummary StepTimer::summary(double sample_period) const { return summarise_step_times(times_, sample_period); }

}  // namespace copterhealth
