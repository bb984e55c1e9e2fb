// SPDX-License-Identifier: Apache-2.0
#include "calibration/ellipsoid_fit.hpp"

#include <fmt/format.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace gk::calibration {

DirectionBins::DirectionBins(int bin_count) {
  if (bin_count < 4 || bin_count > 1024) {
    throw std::invalid_argument("DirectionBins: bin count must be in 4..1024");
  }
  // Fibonacci lattice: equal-area cells, no pole clustering (unlike latitude-longitude grids).
  const double golden_angle = kPi * (3.0 - std::sqrt(5.0));
  const double n = static_cast<double>(bin_count);
  centres_.reserve(static_cast<std::size_t>(bin_count));
  for (int i = 0; i < bin_count; ++i) {
    const double z = 1.0 - (2.0 * i + 1.0) / n;
    const double r = std::sqrt(std::max(0.0, 1.0 - z * z));
    const double phi = golden_angle * i;
    centres_.emplace_back(r * std::cos(phi), r * std::sin(phi), z);
  }
}

int DirectionBins::bin_of(const Eigen::Vector3d &direction) const {
  // The nearest centre on the sphere is the one of largest dot product; the length of direction
  // does not change the argmax, so no normalisation is needed.
  if (!direction.allFinite() || direction.squaredNorm() == 0.0) return -1;
  int best = 0;
  double best_dot = centres_[0].dot(direction);
  for (std::size_t i = 1; i < centres_.size(); ++i) {
    const double d = centres_[i].dot(direction);
    if (d > best_dot) {
      best_dot = d;
      best = static_cast<int>(i);
    }
  }
  return best;
}

double direction_coverage(std::span<const Eigen::Vector3d> samples,
                          const SensorCorrection &correction, const DirectionBins &bins) {
  std::vector<char> hit(static_cast<std::size_t>(bins.bin_count()), 0);
  int hits = 0;
  for (const auto &v : samples) {
    const int b = bins.bin_of(correction.correction * (v - correction.bias));
    if (b >= 0 && !hit[static_cast<std::size_t>(b)]) {
      hit[static_cast<std::size_t>(b)] = 1;
      ++hits;
    }
  }
  return static_cast<double>(hits) / static_cast<double>(bins.bin_count());
}

const char *to_string(FitError error) {
  switch (error) {
    case FitError::None:
      return "ok";
    case FitError::BadOptions:
      return "bad options";
    case FitError::NonFinite:
      return "non-finite sample";
    case FitError::TooFewSamples:
      return "too few samples";
    case FitError::Planar:
      return "samples lie in a plane (rotation about one axis only)";
    case FitError::LowCoverage:
      return "too little of the sphere covered";
    case FitError::NotPositiveDefinite:
      return "fit is not an ellipsoid (not positive definite)";
    case FitError::NotConverged:
      return "refinement did not converge";
  }
  return "unknown";
}

EllipsoidFitOptions accel_fit_options(double local_g_m_s2) {
  EllipsoidFitOptions o;
  o.reference_norm = local_g_m_s2;
  o.form = CorrectionForm::UpperTriangular;
  return o;
}

EllipsoidFitOptions mag_fit_options(double field_norm_uT) {
  EllipsoidFitOptions o;
  o.reference_norm = field_norm_uT;
  o.form = CorrectionForm::Symmetric;
  return o;
}

namespace {

using Matrix9d = Eigen::Matrix<double, 9, 9>;
using Vector9d = Eigen::Matrix<double, 9, 1>;

EllipsoidFitResult refuse(EllipsoidFitResult r, FitError e, std::string message) {
  r.error = e;
  r.message = std::move(message);
  return r;
}

// Parameter vector p = [c0..c5, b0, b1, b2]; the six c fill C by the chosen form.
Eigen::Matrix3d matrix_of(const Vector9d &p, CorrectionForm form) {
  Eigen::Matrix3d c;
  if (form == CorrectionForm::Symmetric) {
    c << p[0], p[1], p[2], p[1], p[3], p[4], p[2], p[4], p[5];
  } else {
    c << p[0], p[1], p[2], 0, p[3], p[4], 0, 0, p[5];
  }
  return c;
}

Vector9d params_of(const Eigen::Matrix3d &c, const Eigen::Vector3d &b) {
  Vector9d p;
  p << c(0, 0), c(0, 1), c(0, 2), c(1, 1), c(1, 2), c(2, 2), b[0], b[1], b[2];
  return p;
}

// Sum of squared radial residuals; with jtj/jtr also the Gauss-Newton normal equations.
double accumulate(std::span<const Eigen::Vector3d> samples, const Vector9d &p, CorrectionForm form,
                  double norm, Matrix9d *jtj, Vector9d *jtr) {
  const Eigen::Matrix3d c = matrix_of(p, form);
  const Eigen::Vector3d b = p.tail<3>();
  double cost = 0.0;
  if (jtj) jtj->setZero();
  if (jtr) jtr->setZero();
  for (const auto &v : samples) {
    const Eigen::Vector3d d = v - b;
    const Eigen::Vector3d u = c * d;
    const double len = u.norm();
    const double r = len - norm;
    cost += r * r;
    if (!jtj || len == 0.0) continue;
    // dr/dC_jk = e_j d_k with e = u/|u|; dr/db = -C^T e.
    const Eigen::Vector3d e = u / len;
    Vector9d j;
    if (form == CorrectionForm::Symmetric) {
      j << e[0] * d[0], e[0] * d[1] + e[1] * d[0], e[0] * d[2] + e[2] * d[0], e[1] * d[1],
          e[1] * d[2] + e[2] * d[1], e[2] * d[2], 0, 0, 0;
    } else {
      j << e[0] * d[0], e[0] * d[1], e[0] * d[2], e[1] * d[1], e[1] * d[2], e[2] * d[2], 0, 0, 0;
    }
    j.tail<3>() = -(c.transpose() * e);
    jtj->selfadjointView<Eigen::Upper>().rankUpdate(j);
    *jtr += j * r;
  }
  if (jtj) {
    const Matrix9d full = jtj->selfadjointView<Eigen::Upper>();
    *jtj = full;
  }
  return cost;
}

// Brings C to its canonical representative of the chosen form with positive "diagonal": row sign
// flips (upper-triangular) or eigenvalue sign flips (symmetric) are rotations on the left, which
// leave |C d| unchanged. Returns false if C is singular.
bool canonicalise(Eigen::Matrix3d &c, CorrectionForm form) {
  if (form == CorrectionForm::UpperTriangular) {
    for (int i = 0; i < 3; ++i) {
      if (c(i, i) < 0) c.row(i) *= -1.0;
      if (!(c(i, i) > 0)) return false;
    }
    return true;
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(c);
  Eigen::Vector3d l = es.eigenvalues().cwiseAbs();
  if (!(l.minCoeff() > 1e-12 * l.maxCoeff())) return false;
  c = es.eigenvectors() * l.asDiagonal() * es.eigenvectors().transpose();
  return true;
}

}  // namespace

EllipsoidFitResult fit_ellipsoid(std::span<const Eigen::Vector3d> samples,
                                 const EllipsoidFitOptions &o) {
  EllipsoidFitResult res;
  res.samples = samples.size();
  if (!(o.reference_norm >= 0.0) || !std::isfinite(o.reference_norm) || o.min_samples < 10 ||
      o.coverage_bins < 4 || o.coverage_bins > 1024 || o.max_iterations < 1 ||
      !(o.min_eigenvalue_ratio >= 0.0) || !(o.min_coverage >= 0.0) || !(o.max_residual_rms > 0.0)) {
    return refuse(res, FitError::BadOptions,
                  "fit options out of range (norm >= 0, min_samples >= 10, bins 4..1024, "
                  "iterations >= 1, thresholds >= 0)");
  }
  for (std::size_t i = 0; i < samples.size(); ++i) {
    if (!samples[i].allFinite()) {
      return refuse(res, FitError::NonFinite, fmt::format("sample {} is not finite", i));
    }
  }
  if (samples.size() < o.min_samples) {
    return refuse(res, FitError::TooFewSamples,
                  fmt::format("{} samples, at least {} needed", samples.size(), o.min_samples));
  }

  // Normalise for conditioning: y = (v - mean) / scale, scale = RMS distance from the mean.
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto &v : samples) mean += v;
  mean /= static_cast<double>(samples.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto &v : samples) cov += (v - mean) * (v - mean).transpose();
  cov /= static_cast<double>(samples.size());
  const double scale = std::sqrt(cov.trace());
  if (!(scale > 0.0)) {
    return refuse(res, FitError::Planar, "all samples are the same point");
  }
  const Eigen::Vector3d eig = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(cov).eigenvalues();
  res.eigenvalue_ratio = eig[0] / eig[2];
  if (res.eigenvalue_ratio < o.min_eigenvalue_ratio) {
    return refuse(res, FitError::Planar,
                  fmt::format("sample covariance eigenvalue ratio {:.4f} < {:.4f}: the points lie "
                              "near a plane; rotate the unit about more than one axis",
                              res.eigenvalue_ratio, o.min_eigenvalue_ratio));
  }

  // Step 1, eq. 6 as a general quadric: y^T Q y + 2 g^T y = 1, least squares on 9 coefficients.
  Matrix9d dtd = Matrix9d::Zero();
  Vector9d dt1 = Vector9d::Zero();
  for (const auto &v : samples) {
    const Eigen::Vector3d y = (v - mean) / scale;
    Vector9d row;
    row << y[0] * y[0], y[1] * y[1], y[2] * y[2], 2 * y[0] * y[1], 2 * y[0] * y[2], 2 * y[1] * y[2],
        2 * y[0], 2 * y[1], 2 * y[2];
    dtd.selfadjointView<Eigen::Upper>().rankUpdate(row);
    dt1 += row;
  }
  const Matrix9d dtd_full = dtd.selfadjointView<Eigen::Upper>();
  const Vector9d q = dtd_full.ldlt().solve(dt1);
  Eigen::Matrix3d qa;
  qa << q[0], q[3], q[4], q[3], q[1], q[5], q[4], q[5], q[2];
  const Eigen::Vector3d qg = q.segment<3>(6);
  const Eigen::FullPivLU<Eigen::Matrix3d> lu(qa);
  if (!q.allFinite() || !lu.isInvertible()) {
    return refuse(res, FitError::NotPositiveDefinite, "quadric fit is singular");
  }
  // (y - c)^T Q (y - c) = 1 + c^T Q c with c = -Q^-1 g.
  const Eigen::Vector3d centre_y = -lu.solve(qg);
  const double k = 1.0 + centre_y.dot(qa * centre_y);
  const Eigen::Matrix3d e_y = qa / k;
  Eigen::LLT<Eigen::Matrix3d> llt(e_y);
  if (!(k > 0.0) || llt.info() != Eigen::Success) {
    return refuse(res, FitError::NotPositiveDefinite,
                  "the fitted quadric is not an ellipsoid (A not positive definite); the data "
                  "may be too noisy or cover too little of the sphere");
  }
  // Back to sample units: |C_unit (v - b)| = 1 with b = mean + scale * c.
  const Eigen::Vector3d b0 = mean + scale * centre_y;
  Eigen::Matrix3d c_unit;
  if (o.form == CorrectionForm::UpperTriangular) {
    c_unit = llt.matrixU();  // e_y = U^T U
  } else {
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(e_y);
    c_unit = es.operatorSqrt();
  }
  c_unit /= scale;
  const double norm =
      o.reference_norm > 0.0 ? o.reference_norm : 1.0 / std::cbrt(c_unit.determinant());
  Vector9d p = params_of(c_unit * norm, b0);

  // Step 2: Levenberg-Marquardt on the radial residual |C (v - b)| - norm.
  Matrix9d jtj;
  Vector9d jtr;
  double cost = accumulate(samples, p, o.form, norm, &jtj, &jtr);
  double lambda = 1e-3;
  int it = 0;
  for (; it < o.max_iterations; ++it) {
    Matrix9d a = jtj;
    a.diagonal() += lambda * jtj.diagonal().cwiseMax(1e-12);
    const Vector9d step = a.ldlt().solve(-jtr);
    if (!step.allFinite()) break;
    const Vector9d p_new = p + step;
    const double cost_new = accumulate(samples, p_new, o.form, norm, nullptr, nullptr);
    if (cost_new < cost) {
      const double gain = cost - cost_new;
      p = p_new;
      cost = accumulate(samples, p, o.form, norm, &jtj, &jtr);
      lambda = std::max(lambda * 0.1, 1e-12);
      if (gain <= 1e-14 * cost || step.norm() <= 1e-12 * p.norm()) {
        ++it;
        break;
      }
    } else {
      lambda *= 10.0;
      if (lambda > 1e12) break;
    }
  }
  res.iterations = it;

  Eigen::Matrix3d c = matrix_of(p, o.form);
  if (!p.allFinite() || !canonicalise(c, o.form)) {
    return refuse(res, FitError::NotPositiveDefinite, "refined correction is singular");
  }
  double field_norm = norm;
  if (o.reference_norm == 0.0) {
    // Keep det(C) = 1: the estimated field norm preserves the nominal sensitivity on average.
    const double s = std::cbrt(c.determinant());
    c /= s;
    field_norm = norm / s;
  }
  res.correction.correction = c;
  res.correction.bias = p.tail<3>();
  res.field_norm = field_norm;

  double sum_sq = 0.0;
  for (const auto &v : samples) {
    const double r = (c * (v - res.correction.bias)).norm() - field_norm;
    sum_sq += r * r;
  }
  res.residual_rms = std::sqrt(sum_sq / static_cast<double>(samples.size())) / field_norm;
  res.coverage = direction_coverage(samples, res.correction, DirectionBins(o.coverage_bins));

  if (!std::isfinite(res.residual_rms) || res.residual_rms > o.max_residual_rms) {
    return refuse(res, FitError::NotConverged,
                  fmt::format("residual RMS {:.4f} of the field norm > {:.4f}: samples in "
                              "motion, a disturbed field, or too few orientations",
                              res.residual_rms, o.max_residual_rms));
  }
  if (res.coverage < o.min_coverage) {
    return refuse(res, FitError::LowCoverage,
                  fmt::format("coverage {:.2f} < {:.2f}: rotate the unit through more "
                              "orientations",
                              res.coverage, o.min_coverage));
  }
  return res;
}

MagAlignmentResult align_mag_to_accel(std::span<const Eigen::Vector3d> accel_m_s2,
                                      std::span<const Eigen::Vector3d> mag_uT) {
  MagAlignmentResult res;
  res.samples = accel_m_s2.size();
  if (accel_m_s2.size() != mag_uT.size()) {
    res.error = FitError::BadOptions;
    res.message = "accel and mag sample counts differ";
    return res;
  }
  std::vector<Eigen::Vector3d> a, m;
  a.reserve(accel_m_s2.size());
  m.reserve(mag_uT.size());
  for (std::size_t i = 0; i < accel_m_s2.size(); ++i) {
    if (!accel_m_s2[i].allFinite() || !mag_uT[i].allFinite() || accel_m_s2[i].norm() == 0.0 ||
        mag_uT[i].norm() == 0.0) {
      res.error = FitError::NonFinite;
      res.message = fmt::format("pair {} is not finite or zero", i);
      return res;
    }
    a.push_back(accel_m_s2[i].normalized());
    m.push_back(mag_uT[i].normalized());
  }
  if (a.size() < 10) {
    res.error = FitError::TooFewSamples;
    res.message = fmt::format("{} pairs, at least 10 needed", a.size());
    return res;
  }
  Eigen::Matrix3d r = Eigen::Matrix3d::Identity();
  double cosine = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i) cosine += a[i].dot(m[i]);
  cosine /= static_cast<double>(a.size());
  using Matrix4d = Eigen::Matrix4d;
  using Vector4d = Eigen::Vector4d;
  for (int it = 0; it < 30; ++it) {
    // r_i = a_i . (R m_i) - cos; with R <- (I + [delta]x) R: dr/ddelta = (R m_i x a_i)^T.
    Matrix4d jtj = Matrix4d::Zero();
    Vector4d jtr = Vector4d::Zero();
    for (std::size_t i = 0; i < a.size(); ++i) {
      const Eigen::Vector3d u = r * m[i];
      Vector4d j;
      j << u.cross(a[i]), -1.0;
      const double e = a[i].dot(u) - cosine;
      jtj += j * j.transpose();
      jtr += j * e;
    }
    const Eigen::SelfAdjointEigenSolver<Matrix4d> es(jtj);
    if (!(es.eigenvalues()[0] > 1e-3 * es.eigenvalues()[3])) {
      res.error = FitError::Planar;
      res.message =
          "the orientations leave the mag-to-accel rotation unobservable; tilt the unit, do not "
          "only turn it about the vertical";
      return res;
    }
    const Vector4d step = jtj.ldlt().solve(-jtr);
    const Eigen::Vector3d delta = step.head<3>();
    if (delta.norm() > 0.0) r = Eigen::AngleAxisd(delta.norm(), delta.normalized()) * r;
    cosine += step[3];
    if (delta.norm() < 1e-12) break;
  }
  double sum_sq = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    const double e = a[i].dot(r * m[i]) - cosine;
    sum_sq += e * e;
  }
  res.R_accel_from_mag = r;
  // a is up (specific force at rest), so a . h = |h| cos(90 deg + dip) = -|h| sin(dip).
  res.dip_angle_rad = std::asin(std::clamp(-cosine, -1.0, 1.0));
  res.residual_rms = std::sqrt(sum_sq / static_cast<double>(a.size()));
  return res;
}

}  // namespace gk::calibration
