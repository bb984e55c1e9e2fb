// SPDX-License-Identifier: Apache-2.0
// Offline calibration of accelerometers and magnetometers by ellipsoid fitting (paper eqs. 5-8).
//
// A triaxial sensor rotated through many orientations in a constant field measures points on the
// ellipsoid of eq. 6: (v - b)^T A (v - b) = |field|^2 with A = C^T C, C = G = M^-1. The fit finds
// the correction C and the bias b such that |C (v - b)| equals the reference norm:
//   1. algebraic linear least squares for the general quadric (9 coefficients), which gives the
//      centre b and A; C is the symmetric square root or the Cholesky factor of A;
//   2. Levenberg-Marquardt on the 9 parameters of C (symmetric or upper-triangular) and b,
//      minimising sum_i (|C (v_i - b)| - norm)^2, the radial error in field units.
// Only A is observable from norms: C is known up to a rotation on the left. The form chosen fixes
// that rotation: Symmetric (the least rotation, natural for soft iron) or UpperTriangular (the
// calibrated x axis stays on the sensor's x axis, the y axis in the sensor's x-y plane).
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "calibration/sensor_model.hpp"

namespace gk::calibration {

/// Directions on the sphere binned into equal-area cells around the points of a Fibonacci
/// lattice. The coverage figure is the fraction of cells holding at least one direction.
class DirectionBins {
 public:
  /// bin_count cells, 4..1024. Allocates the cell table once.
  explicit DirectionBins(int bin_count = 50);

  int bin_count() const { return static_cast<int>(centres_.size()); }
  /// Index of the cell nearest to direction (any non-zero length); -1 for zero or non-finite.
  int bin_of(const Eigen::Vector3d &direction) const;
  const Eigen::Vector3d &centre(int bin) const { return centres_[static_cast<std::size_t>(bin)]; }

 private:
  std::vector<Eigen::Vector3d> centres_;
};

/// Fraction of the cells of bins hit by the directions of (C (v_i - b)). Allocates a count table.
double direction_coverage(std::span<const Eigen::Vector3d> samples,
                          const SensorCorrection &correction, const DirectionBins &bins);

enum class CorrectionForm : std::uint8_t { Symmetric, UpperTriangular };

/// Why a fit was refused. Values are stable (they may be logged or stored).
enum class FitError : std::uint8_t {
  None = 0,
  BadOptions = 1,           ///< options out of range
  NonFinite = 2,            ///< a sample holds NaN or infinity
  TooFewSamples = 3,        ///< fewer than min_samples
  Planar = 4,               ///< the points lie near a plane: rotation about one axis only
  LowCoverage = 5,          ///< calibrated directions cover too little of the sphere
  NotPositiveDefinite = 6,  ///< the quadric is not an ellipsoid (A not positive definite)
  NotConverged = 7,         ///< the refinement diverged or the residual stayed too large
};
const char *to_string(FitError error);

struct EllipsoidFitOptions {
  /// Norm of the field in sample units (accel: m/s^2; mag: uT). 0: estimate it as the norm that
  /// keeps det(C) = 1, i.e. the nominal sensitivity on average (magnetometers in an unknown field).
  double reference_norm = kStandardGravity_m_s2;
  CorrectionForm form = CorrectionForm::UpperTriangular;
  std::size_t min_samples = 30;
  /// Smallest accepted ratio of the smallest to the largest eigenvalue of the sample covariance.
  /// A full sphere gives 1, a hemisphere 0.25, a circle (rotation in one plane) about 0.
  double min_eigenvalue_ratio = 0.05;
  /// Smallest accepted coverage (fraction of direction cells hit), checked after the fit.
  double min_coverage = 0.3;
  int coverage_bins = 50;
  int max_iterations = 100;
  /// Largest accepted residual RMS in units of the field norm (a poor ellipsoid means moving
  /// samples, disturbed field or a wrong model).
  double max_residual_rms = 0.05;
};

struct EllipsoidFitResult {
  FitError error = FitError::None;
  std::string message;            ///< empty on success; otherwise what was wrong, with figures
  SensorCorrection correction;    ///< C and b: calibrated = C (v - b)
  double field_norm = 0.0;        ///< norm the correction maps onto (given or estimated)
  double residual_rms = 0.0;      ///< RMS of (|C (v - b)| - norm) / norm over the samples
  double coverage = 0.0;          ///< fraction of direction cells hit after calibration
  double eigenvalue_ratio = 0.0;  ///< smallest / largest eigenvalue of the sample covariance
  int iterations = 0;             ///< Levenberg-Marquardt iterations used
  std::size_t samples = 0;

  bool ok() const { return error == FitError::None; }
};

/// Fits the ellipsoid of eq. 6 to samples (nominal SI vectors in the IMU frame, e.g. from
/// convert_unit() with nominal_calibration()). Refuses degenerate data with a reason. Offline:
/// allocates; 2000 samples take well under a millisecond (see BM_EllipsoidFit).
EllipsoidFitResult fit_ellipsoid(std::span<const Eigen::Vector3d> samples,
                                 const EllipsoidFitOptions &options);

/// Rotation of the calibrated magnetometer frame onto the calibrated accelerometer frame.
struct MagAlignmentResult {
  FitError error = FitError::None;
  std::string message;
  /// calibrated mag in the accel frame = R_accel_from_mag * (C_mag (v - b_mag)).
  Eigen::Matrix3d R_accel_from_mag = Eigen::Matrix3d::Identity();
  double dip_angle_rad = 0.0;  ///< angle between the field and the horizontal plane
  double residual_rms = 0.0;   ///< RMS of the cosine residual (dimensionless)
  std::size_t samples = 0;
  bool ok() const { return error == FitError::None; }
};

/// The ellipsoid fit leaves the magnetometer's frame free up to a rotation (symmetric gauge, eq. 6
/// sees only norms). At rest the angle between gravity and the field is the same in every
/// orientation, so the rotation R that makes (a_i . R m_i) / (|a_i| |m_i|) constant is observable
/// from paired rest samples of calibrated accel and mag. Gauss-Newton on R (left perturbation) and
/// the cosine. Refuses fewer than 10 pairs, non-finite values, and orientation sets that leave R
/// unobservable (e.g. turning about the vertical only): FitError::Planar.
MagAlignmentResult align_mag_to_accel(std::span<const Eigen::Vector3d> accel_m_s2,
                                      std::span<const Eigen::Vector3d> mag_uT);

/// Options for an accelerometer fit: norm g (or the local g given), upper-triangular correction.
EllipsoidFitOptions accel_fit_options(double local_g_m_s2 = kStandardGravity_m_s2);
/// Options for a magnetometer fit: symmetric correction (soft iron), field norm estimated (0) or
/// given in uT.
EllipsoidFitOptions mag_fit_options(double field_norm_uT = 0.0);

}  // namespace gk::calibration
