#include "copterhealth/multicopter/shs_model.hpp"

namespace copterhealth::multicopter {

ShsModel::ShsModel(const Scenario& scenario)
    : vehicle_(scenario.vehicle),
      T_(scenario.T),
      process_noise_(scenario.process_std.variances().asDiagonal()) {
  ObservationType healthy;
  healthy.H = Matrix<kMeasurementDim, kStateDim>::Identity();
  healthy.R = scenario.measurement_std.variances().asDiagonal();
  healthy.suspect = RowMask<kMeasurementDim>::Constant(false);
  healthy.anomaly_variance = Vector<kMeasurementDim>::Zero();
  healthy.angular = RowMask<kMeasurementDim>::Constant(false);
  healthy.angular[kPhi] = healthy.angular[kTheta] = healthy.angular[kPsi] = true;
  observations_[mode_of(HealthStatus::healthy)] = healthy;
  for (std::size_t s = 0; s < kSensors.size(); ++s) {
    const Sensor sensor = kSensors[s];
    ObservationType faulty = healthy;
    for (StateIndex row : rows_of(sensor)) {
      faulty.suspect[row] = true;  // eq. (9)-(10): C_j removes the sensor's rows
      faulty.anomaly_variance[row] = scenario.estimator.anomaly_variance[s];
    }
    observations_[mode_of(status_of(sensor))] = faulty;
  }
}

}  // namespace copterhealth::multicopter
