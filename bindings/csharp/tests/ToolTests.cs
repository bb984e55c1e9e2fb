// SPDX-License-Identifier: Apache-2.0
// The simulator's wire bytes and truth, the orientation filter, firmware images.
using System;
using System.IO;
using System.Linq;
using GloveKit;
using NUnit.Framework;

namespace GloveKit.Tests.Api {
  [TestFixture]
  public class SimulatorTests : WithLibrary {
    [Test]
    public void HelloAndFramesComeWithTheirTruth() {
      using (Simulator sim = Simulator.Open("sim://?seed=3&motion=fist&side=right")) {
        byte[] hello = sim.Hello(Side.Right);
        Assert.Greater(hello.Length, 8);
        SimTruth t1, t2;
        byte[] f1 = sim.NextFrame(Side.Right, out t1);
        byte[] f2 = sim.NextFrame(Side.Right, out t2);
        Assert.Greater(f1.Length, 18 * 18, "18 units of raw samples");
        CollectionAssert.AreNotEqual(f1, f2);
        Assert.AreEqual(Side.Right, t1.Side);
        Assert.AreEqual(t1.Sequence + 1, t2.Sequence);
        Assert.Greater(t2.DeviceTimeUs, t1.DeviceTimeUs);
        Assert.Greater(t2.TS, t1.TS);
        foreach (SimUnitTruth u in t2.Units) {
          Assert.AreEqual(1.0, Math.Sqrt(u.QWorldFromImu.Sum(x => (double)x * x)), 1e-4);
          Assert.AreEqual(1.0, Math.Sqrt(u.QBodyFromImu.Sum(x => (double)x * x)), 1e-4);
        }
        Assert.IsTrue(t2.Joints.All(j => j.Valid == 1));
        Assert.Greater(sim.NextFrame(Side.Right).Length, 0);
        var e = Assert.Throws<GloveKitException>(() => sim.Hello(Side.Left));
        Assert.AreEqual(Result.ErrorNotFound, e.Result);
        sim.Dispose();
        sim.Dispose();
        Assert.Throws<ObjectDisposedException>(() => sim.Hello(Side.Right));
      }
      var bad = Assert.Throws<GloveKitException>(() => Simulator.Open("sim://?seed=x"));
      Assert.AreEqual(Result.ErrorInvalidArgument, bad.Result);
      StringAssert.Contains("seed", bad.NativeMessage);
    }
  }

  [TestFixture]
  public class OrientationFilterTests {
    // A unit lying flat and still, its axes on East-North-Up: gravity on +Z, the field north and
    // down (a mid-latitude dip); the filter must settle on the identity orientation.
    private static readonly double[] Still = { 0, 0, 0 };
    private static readonly double[] Gravity = { 0, 0, 9.81 };
    private static readonly double[] Field = { 0, 20, -40 };

    [Test]
    public void AStillLevelUnitFacingNorthIsAtTheIdentity() {
      using (var filter = new OrientationFilter()) {
        FilterFlags flags = 0;
        for (int i = 0; i < 300; ++i) flags = filter.Update(Still, Gravity, Field, 0.01);
        Assert.AreEqual(FilterFlags.Valid | FilterFlags.HeadingValid, flags & (FilterFlags.Valid | FilterFlags.HeadingValid));
        double[] q = filter.QWorldFromImu;
        Assert.AreEqual(1.0, Math.Abs(q[0]), 1e-3, string.Join(", ", q));
        Assert.AreEqual(0.0, q[1], 1e-3);
        Assert.AreEqual(0.0, q[2], 1e-3);
        Assert.AreEqual(0.0, q[3], 1e-3);
        Assert.AreEqual(FilterFlags.BadInput, filter.Update(Still, Gravity, Field, -1.0) & FilterFlags.BadInput);
        Assert.Throws<ArgumentException>(() => filter.Update(new double[2], Gravity, Field, 0.01));
        Assert.Throws<ArgumentNullException>(() => filter.Update(Still, null, Field, 0.01));
      }
    }

    [Test]
    public void ASixDFilterHasNoHeadingAndOptionsAreChecked() {
      FilterOptions o = FilterOptions.Create();
      o.UseMagnetometer = 0;
      using (var filter = new OrientationFilter(o)) {
        FilterFlags flags = 0;
        for (int i = 0; i < 100; ++i) flags = filter.Update(Still, Gravity, null, 0.01);
        Assert.AreEqual(FilterFlags.Valid, flags & FilterFlags.Valid);
        Assert.AreEqual((FilterFlags)0, flags & FilterFlags.HeadingValid);
      }
      o.MagDelayS = -1f;
      var e = Assert.Throws<GloveKitException>(() => new OrientationFilter(o));
      Assert.AreEqual(Result.ErrorInvalidArgument, e.Result);
      var f = new OrientationFilter();
      f.Dispose();
      f.Dispose();
      Assert.Throws<ObjectDisposedException>(() => f.Update(Still, Gravity, Field, 0.01));
    }
  }

  /// <summary>firmware.h, thinly: sign, check and convert an image; an update that refuses a
  /// tampered image before it touches anything.</summary>
  [TestFixture]
  public class FirmwareTests : WithLibrary {
    [Test]
    public void AnImageIsSignedCheckedConvertedAndATamperedOneIsRefused() {
      string secret = Path.Combine(TempDir, "k.secret"), pub = Path.Combine(TempDir, "k.public");
      string bin = Path.Combine(TempDir, "fw.bin"), image = Path.Combine(TempDir, "fw.gkfw");
      Firmware.Keygen(secret, pub);
      File.WriteAllBytes(bin, Enumerable.Range(0, 4096).Select(i => (byte)(i * 7)).ToArray());
      uint version = Library.MakeVersion(1, 2, 3);
      Firmware.Pack(image, bin, version, 0x42, 0x08000000, secret);
      FirmwareInfo info = Firmware.Verify(image, pub);
      Assert.AreEqual(version, info.FirmwareVersion);
      Assert.AreEqual(0x42u, info.HardwareId);
      Assert.AreEqual(0x08000000u, info.LoadAddress);
      Assert.AreEqual(4096u, info.PayloadLength);
      Assert.AreEqual(1, info.SignatureChecked);
      Assert.AreEqual((int)FirmwareFailure.None, info.Failure);
      string dfu = Path.Combine(TempDir, "fw.dfu");
      Firmware.WriteDfu(dfu, image, pub);
      Assert.Greater(new FileInfo(dfu).Length, 4096);

      byte[] bytes = File.ReadAllBytes(image);
      bytes[bytes.Length / 2] ^= 0x01;  // one payload bit
      string tampered = Path.Combine(TempDir, "tampered.gkfw");
      File.WriteAllBytes(tampered, bytes);
      var e = Assert.Throws<FirmwareException>(() => Firmware.Verify(tampered, pub));
      Assert.AreEqual(Result.ErrorCorruptData, e.Result);
      Assert.AreEqual(FirmwareFailure.Hash, e.Failure);
      Assert.AreEqual("GK_FIRMWARE_FAILURE_HASH", Firmware.FailureName(e.Failure));

      var phases = new System.Collections.Generic.List<FirmwarePhase>();
      e = Assert.Throws<FirmwareException>(() => Firmware.Update(tampered, "sim://", pub, progress: (p, d, t) => phases.Add(p)));
      Assert.AreEqual(Result.ErrorCorruptData, e.Result);
      Assert.AreEqual(FirmwareFailure.Hash, e.Failure);
      Assert.IsFalse(e.DeviceTouched, "refused before anything was sent");
      var g = Assert.Throws<GloveKitException>(() => Firmware.Keygen(secret, secret));
      Assert.AreEqual(Result.ErrorInvalidArgument, g.Result);
    }
  }
}
