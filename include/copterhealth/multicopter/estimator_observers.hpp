// The paper's estimators as observers in the loop (Table 1): the single EKF on the healthy
// model (the SCS baseline) and the classic and modified IMM on the SHS model.
#pragma once

#include <memory>
#include <string>

#include "copterhealth/hybrid/ekf.hpp"
#include "copterhealth/hybrid/imm.hpp"
#include "copterhealth/multicopter/observer.hpp"
#include "copterhealth/multicopter/shs_model.hpp"

namespace copterhealth::multicopter {

/// The SCS-based observer: one EKF that assumes the healthy status q1 throughout.
class EkfObserver final : public Observer {
 public:
  explicit EkfObserver(const Scenario& scenario);
  std::string_view name() const override { return "ekf"; }
  void reset(const State& initial_estimate, const StateCovariance& initial_covariance) override;
  const State& step(const ObserverInput& input) override;
  void snapshot(EstimateSnapshot& out) const override;
  bool mode_estimates(ModeEstimates& out) const override;
  const hybrid::Ekf<ShsModel>& filter() const { return filter_; }

 private:
  hybrid::Ekf<ShsModel> filter_;
};

/// The SHS-based observer: an IMM over the health statuses, classic (Table 2) or modified
/// (Table 3), on the paper's four modes (ShsModel) or with the stuck branch (StuckAwareShsModel).
/// It reports the statuses' probabilities (the sums over each status's modes) and recognises a
/// status when its probability reaches mu_T.
template <class Model>
class ImmObserver final : public Observer {
 public:
  ImmObserver(const Scenario& scenario, const hybrid::ImmOptions& options, std::string name);
  std::string_view name() const override { return name_; }
  void reset(const State& initial_estimate, const StateCovariance& initial_covariance) override;
  const State& step(const ObserverInput& input) override;
  void snapshot(EstimateSnapshot& out) const override;
  bool mode_estimates(ModeEstimates& out) const override;
  const hybrid::Imm<Model>& filter() const { return filter_; }

 private:
  Model model_;
  hybrid::ImmOptions options_;
  typename Model::ModeMatrix transition_;
  typename Model::ModeVector initial_probabilities_;
  std::string name_;
  hybrid::Imm<Model> filter_;
};

/// The IMM observer the scenario asks for (with or without the stuck branch).
std::unique_ptr<Observer> make_imm_observer(const Scenario& scenario, const hybrid::ImmOptions& options,
                                            std::string name);

/// The options of the classic and modified IMM that a scenario's estimator settings select.
hybrid::ImmOptions classic_imm_options(const Scenario& scenario);
hybrid::ImmOptions modified_imm_options(const Scenario& scenario);

}  // namespace copterhealth::multicopter
