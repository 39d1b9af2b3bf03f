#include "copterhealth/multicopter/simulator.hpp"

#include "copterhealth/core/error.hpp"
#include "copterhealth/core/interrupt.hpp"
#include "copterhealth/core/random.hpp"
#include "copterhealth/multicopter/dynamics.hpp"

namespace copterhealth::multicopter {

void simulate(const Scenario& scenario, std::uint64_t seed, Observer& observer,
              const StepCallback& on_step) {
  Random process_noise(Random::derive_seed(seed, 0));
  Random measurement_noise(Random::derive_seed(seed, 1));
  const Vector<kStateDim> measurement_variance = scenario.measurement_std.variances();
  const Vector<kStateDim> process_variance = scenario.process_std.variances();
  SensorSuite sensors(measurement_variance, scenario.anomalies, scenario.T);

  State truth = scenario.initial_state;
  const State initial_estimate = truth + measurement_noise.normal(measurement_variance);
  observer.reset(initial_estimate, measurement_variance.asDiagonal().toDenseMatrix());
  State estimate = initial_estimate;

  StepRecord record;
  for (long k = 1; k <= scenario.step_count(); ++k) {
    throw_if_interrupted();
    record.k = k;
    record.t = scenario.time_of_step(k);
    // The controller acts on the previous estimate and the setpoint in force at t(k-1) (eq. 2-3).
    const MissionPoint& target = scenario.mission_at(scenario.time_of_step(k - 1));
    record.u = control(scenario.vehicle, scenario.controller, estimate, {target.position, target.psi});
    // Eq. (7): x(k) = f(x(k-1), u(k)) + w(k).
    truth = euler_step(scenario.vehicle, scenario.T, truth, record.u) + process_noise.normal(process_variance);
    if (!truth.allFinite())  // never written as numbers: the scenario asked for the impossible
      throw InputError(scenario.name, 0, "",
                       "the simulated vehicle left the range of a double at t = " + std::to_string(record.t) +
                           " s: its vehicle, noise, controller or mission values are beyond what the model can fly");
    record.truth = truth;
    record.y = sensors.measure(k, truth, measurement_noise);
    record.anomaly = sensors.active(k);
    record.mode_true = record.anomaly ? status_of(record.anomaly->sensor) : HealthStatus::healthy;
    estimate = observer.step({record.u, record.y, truth});
    record.estimate = &estimate;
    record.mission = &scenario.mission_at(record.t);
    if (on_step) on_step(record, observer);
  }
}

}  // namespace copterhealth::multicopter
