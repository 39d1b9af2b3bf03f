// Linear-algebra vocabulary shared by every layer. Fixed sizes on the hot path;
// Eigen::Dynamic where a size is only known at run time (the JSON linear model).
#pragma once

#include <Eigen/Core>

namespace copterhealth {

inline constexpr int kDynamic = Eigen::Dynamic;

template <int N>
using Vector = Eigen::Matrix<double, N, 1>;

template <int Rows, int Cols>
using Matrix = Eigen::Matrix<double, Rows, Cols>;

/// A covariance matrix of an N-dimensional quantity: symmetric positive semi-definite.
template <int N>
using Covariance = Eigen::Matrix<double, N, N>;

/// The Jacobian d(Out)/d(In), named J_out_in at the call site.
template <int Out, int In>
using Jacobian = Eigen::Matrix<double, Out, In>;

/// A per-row flag (for example "this measurement row is suspect in this mode").
template <int N>
using RowMask = Eigen::Array<bool, N, 1>;

using Vector3 = Vector<3>;
using Matrix3 = Matrix<3, 3>;

}  // namespace copterhealth
