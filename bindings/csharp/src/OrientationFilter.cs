// SPDX-License-Identifier: Apache-2.0
// The engine's per-unit quaternion EKF for offline use on any IMU's samples (docs/fusion.md).
using System;
using GloveKit.Interop;

namespace GloveKit {
  /// <summary>One orientation filter: gyro, accelerometer and (optionally) magnetometer in,
  /// q_world_from_imu (w, x, y, z), world East-North-Up, out. Used by one thread at a time.</summary>
  public sealed class OrientationFilter : IDisposable {
    private readonly FilterHandle handle_;
    private readonly double[] q_ = new double[4];

    /// <summary>gk_orientation_filter_create() with the engine's default parameters.</summary>
    public OrientationFilter() : this(FilterOptions.Create()) {}

    public OrientationFilter(FilterOptions options) {
      options.StructSize = Sizes.Of<FilterOptions>();
      FilterHandle h;
      Result r = Native.gk_orientation_filter_create(out h, ref options);
      if (r != Result.Ok) {
        var e = GloveKitException.FromLast(r);
        if (h != null) h.SetHandleAsInvalid();
        throw e;
      }
      handle_ = h;
    }

    public void Dispose() { handle_.Dispose(); }

    /// <summary>q_world_from_imu (w, x, y, z) after the last update.</summary>
    public double[] QWorldFromImu { get { return (double[])q_.Clone(); } }

    /// <summary>Feeds one sample. <paramref name="magUT"/> may be null (a 6D step).</summary>
    /// <param name="gyroRadS">Angular rate in the IMU's axes, rad/s, 3 values.</param>
    /// <param name="accelMS2">Specific force in the IMU's axes, m/s^2 (+g up at rest), 3 values.</param>
    /// <param name="magUT">Magnetic field in the IMU's axes, microtesla, 3 values, or null.</param>
    /// <param name="dtS">Time since the previous sample, s (> 0); skipped with BadInput otherwise.</param>
    /// <returns>The update's flags; <see cref="QWorldFromImu"/> holds the orientation.</returns>
    public FilterFlags Update(double[] gyroRadS, double[] accelMS2, double[] magUT, double dtS) {
      Require3(gyroRadS, "gyroRadS");
      Require3(accelMS2, "accelMS2");
      if (magUT != null) Require3(magUT, "magUT");
      if (handle_.IsClosed) throw new ObjectDisposedException("GloveKit.OrientationFilter");
      uint flags;
      GloveKitException.Check(Native.gk_orientation_filter_update(handle_, q_, out flags, gyroRadS, accelMS2, magUT, dtS));
      return (FilterFlags)flags;
    }

    private static void Require3(double[] v, string name) {
      if (v == null) throw new ArgumentNullException(name);
      if (v.Length != 3) throw new ArgumentException(name + " must have 3 values, not " + v.Length, name);
    }
  }
}
