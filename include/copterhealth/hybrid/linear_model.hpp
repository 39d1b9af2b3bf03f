// The linear jump-Markov model: in mode j,
//   x(k) = F_j x(k-1) + w,  w ~ N(0, Q_j);     y(k) = H_j x(k) + v,  v ~ N(0, R_j),
// a HybridModel on which the EKF is the Kalman filter and the IMM is the textbook (FilterPy)
// IMM. No row is suspect in any mode: the modes differ only through their matrices, so every
// observation policy gives the same result. Sizes are template parameters so that the same
// model serves the `imm` verb (all Dynamic, read from JSON) and fixed-size benchmarks and tests.
#pragma once

#include <stdexcept>
#include <string>
#include <utility>

#include "copterhealth/hybrid/model.hpp"

namespace copterhealth::hybrid {

/// The transition of a linear model needs no input.
struct NoInput {};

template <int StateDim, int MeasurementDim, int ModeCount>
class BasicLinearJumpMarkovModel {
 public:
  static constexpr int kStateDim = StateDim;
  static constexpr int kMeasurementDim = MeasurementDim;
  static constexpr int kModeCount = ModeCount;
  using State = Vector<StateDim>;
  using Input = NoInput;
  using Measurement = Vector<MeasurementDim>;

  /// The matrices of one mode.
  struct Mode {
    Matrix<StateDim, StateDim> F;              // transition
    Matrix<MeasurementDim, StateDim> H;        // observation
    Covariance<StateDim> Q;                    // process noise
    Covariance<MeasurementDim> R;              // measurement noise
  };

  /// Throws std::invalid_argument if there is no mode or the modes' sizes disagree (a
  /// programmer error: the JSON reader refuses such input with a message naming the field).
  explicit BasicLinearJumpMarkovModel(const PerMode<Mode, ModeCount>& modes) {
    if (modes.empty()) throw std::invalid_argument("linear model: no mode");
    if constexpr (ModeCount == Eigen::Dynamic) modes_.resize(modes.size());
    const auto n = modes.front().F.rows();
    const auto m = modes.front().H.rows();
    for (std::size_t j = 0; j < modes.size(); ++j) {
      const Mode& mode = modes[j];
      if (mode.F.rows() != n || mode.F.cols() != n || mode.H.rows() != m || mode.H.cols() != n ||
          mode.Q.rows() != n || mode.Q.cols() != n || mode.R.rows() != m || mode.R.cols() != m)
        throw std::invalid_argument("linear model: mode " + std::to_string(j) + " has inconsistent sizes");
      modes_[j] = {mode.F, mode.Q,
                   {mode.H, mode.R, RowMask<MeasurementDim>::Constant(m, false), Vector<MeasurementDim>::Zero(m),
                    RowMask<MeasurementDim>::Constant(m, false), /*has_stuck_rows=*/false,
                    RowMask<MeasurementDim>::Constant(m, false), Vector<MeasurementDim>::Ones(m)}};
    }
  }

  int state_dim() const { return static_cast<int>(modes_.front().F.rows()); }
  int measurement_dim() const { return static_cast<int>(modes_.front().observation.H.rows()); }
  int mode_count() const { return static_cast<int>(modes_.size()); }

  State transition(int mode, const State& x, const Input&) const { return at(mode).F * x; }
  const Matrix<StateDim, StateDim>& transition_jacobian(int mode, const State&, const Input&) const {
    return at(mode).F;
  }
  const Covariance<StateDim>& process_noise(int mode) const { return at(mode).Q; }
  const Observation<StateDim, MeasurementDim>& observation(int mode) const { return at(mode).observation; }

 private:
  struct Stored {
    Matrix<StateDim, StateDim> F;
    Covariance<StateDim> Q;
    Observation<StateDim, MeasurementDim> observation;  // H, R; no suspect row, no angular row
  };
  const Stored& at(int mode) const { return modes_[static_cast<std::size_t>(mode)]; }

  PerMode<Stored, ModeCount> modes_;
};

/// The model of the `imm` verb: every size known only at run time.
using LinearJumpMarkovModel = BasicLinearJumpMarkovModel<kDynamic, kDynamic, kDynamic>;

static_assert(HybridModel<LinearJumpMarkovModel>);

}  // namespace copterhealth::hybrid
