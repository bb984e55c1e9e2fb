// SPDX-License-Identifier: Apache-2.0
// A symmetric 6x6 matrix kept as the 21 entries of its upper triangle: the QEKF's error
// covariance P (docs/fusion.md, "Cost"). Entries (r, c) and (c, r) are one stored value, so P is
// symmetric by construction: an update writes each of the 21 entries once, and no pass that
// averages P with its transpose is needed.
#pragma once

#include <Eigen/Core>

#include <array>
#include <cmath>

// Loops over P's entries are unrolled completely, so that every index() is a constant: a
// rolled loop would compute the packed position of each entry at run time (measured: 20 %
// more instructions per update than the dense 6x6 code it replaces).
#if defined(__clang__)
#define GK_UNROLL_FULLY _Pragma("unroll")
#elif defined(__GNUC__)
#define GK_UNROLL_FULLY _Pragma("GCC unroll 8")
#else
#define GK_UNROLL_FULLY
#endif

namespace gk::fusion {

template <typename T>
class SymMat6 {
 public:
  static constexpr int kDim = 6;
  static constexpr int kEntries = kDim * (kDim + 1) / 2;

  /// Position of entry (r, c), in either order, in the packed upper triangle (row by row:
  /// (0,0) (0,1) ... (0,5) (1,1) ... (5,5)).
  static constexpr int index(int r, int c) {
    const int i = r < c ? r : c;
    const int j = r < c ? c : r;
    return i * kDim - i * (i - 1) / 2 + (j - i);
  }

  /// All entries zero.
  static SymMat6 zero() { return SymMat6(); }
  /// The identity.
  static SymMat6 identity() {
    SymMat6 m;
    for (int i = 0; i < kDim; ++i) m(i, i) = T(1);
    return m;
  }
  /// The symmetric matrix whose upper triangle is that of @p upper (its lower triangle unread).
  static SymMat6 from_upper(const Eigen::Matrix<T, kDim, kDim> &upper) {
    SymMat6 m;
    for (int i = 0; i < kDim; ++i) {
      for (int j = i; j < kDim; ++j) m(i, j) = upper(i, j);
    }
    return m;
  }

  T &operator()(int r, int c) { return v_[index(r, c)]; }
  const T &operator()(int r, int c) const { return v_[index(r, c)]; }

  /// Column @p c (= row c).
  Eigen::Matrix<T, kDim, 1> col(int c) const {
    Eigen::Matrix<T, kDim, 1> out;
    for (int i = 0; i < kDim; ++i) out(i) = (*this)(i, c);
    return out;
  }
  /// The full matrix (for tests, traces and eigenvalue checks; the filter never forms it).
  Eigen::Matrix<T, kDim, kDim> dense() const {
    Eigen::Matrix<T, kDim, kDim> out;
    for (int i = 0; i < kDim; ++i) {
      for (int j = 0; j < kDim; ++j) out(i, j) = (*this)(i, j);
    }
    return out;
  }
  bool all_finite() const {
    for (const T v : v_) {
      if (!std::isfinite(v)) return false;
    }
    return true;
  }
  void set_zero() { v_.fill(T(0)); }
  /// The packed entries, in the order of index().
  const std::array<T, kEntries> &packed() const { return v_; }

  friend bool operator==(const SymMat6 &a, const SymMat6 &b) { return a.v_ == b.v_; }
  friend bool operator!=(const SymMat6 &a, const SymMat6 &b) { return !(a == b); }

 private:
  std::array<T, kEntries> v_{};
};

}  // namespace gk::fusion
