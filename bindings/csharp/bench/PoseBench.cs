// SPDX-License-Identifier: Apache-2.0
// Garbage and time per call of the per-frame pose and frame functions (issue 23), for the figures in
// bindings/csharp/README.md; prints figures, checks nothing. On sim:// (realtime=0) after a pose
// calibration, with the stream stopped so that every call reads the same history: a time
// between two frames (the interpolating path an XR app takes every frame) and the latest pose.
// Built with -define:GK_FILL_API for the TryFill* functions; without it, it measures a binding
// that has only the allocating TryGetPoseAt/TryGetLatestPose (the figures before issue 23).
// Usage (build tree, see bindings/csharp/CMakeLists.txt target gk_csharp_bench):
//   LD_LIBRARY_PATH=<dir of libglovekit.so> mono PoseBench.exe [calls]
using System;
using System.Diagnostics;
using GloveKit;

namespace GloveKit.Bench {
  public static class PoseBench {
    private delegate bool Call();

    private static void Measure(string what, int calls, Call call) {
      for (int i = 0; i < 200; ++i) call();  // JIT, first-call allocations, caches
      GC.Collect();
      int collections = GC.CollectionCount(0);
      long bytes0 = GC.GetAllocatedBytesForCurrentThread();
      var watch = Stopwatch.StartNew();
      for (int i = 0; i < calls; ++i) {
        if (!call()) throw new InvalidOperationException(what + ": no pose");
      }
      watch.Stop();
      long bytes = GC.GetAllocatedBytesForCurrentThread() - bytes0;
      Console.WriteLine("{0,-58} {1,8:F2} us/call {2,9:F1} bytes/call {3,5} gen0 GCs", what,
                        watch.Elapsed.TotalMilliseconds * 1000.0 / calls, (double)bytes / calls,
                        GC.CollectionCount(0) - collections);
    }

    public static int Main(string[] args) {
      int calls = args.Length > 0 ? int.Parse(args[0]) : 20000;
      using (Library.Initialize())
      using (Device d = Device.Open("sim://?realtime=0&side=right&seed=4")) {
        CalibrationReport report = d.Calibrate(CalibrationKind.Pose, TimeSpan.FromSeconds(90), null);
        if (report.Ok != 1) throw new InvalidOperationException(report.Message);
        HandPose first = d.WaitPose(Side.Right, 0, TimeSpan.FromSeconds(10));
        d.WaitPose(Side.Right, first.Index + 10, TimeSpan.FromSeconds(10));
        d.Stop();
        HandPose latest;
        d.TryGetLatestPose(Side.Right, out latest);
        HandPose p;
        HandVelocity v;
        d.TryGetPoseAt(Side.Right, latest.TNs - 1, out p, out v);
        long between = (v.FrameTNs[0] + latest.TNs) / 2;
        Console.WriteLine("{0}, {1} calls each, Mono {2}", Environment.Is64BitProcess ? "64-bit" : "32-bit", calls,
                          Environment.Version);
        Measure("TryGetPoseAt(out pose, out velocity) [allocating]", calls,
                () => d.TryGetPoseAt(Side.Right, between, out p, out v));
        Measure("TryGetLatestPose(out pose) [allocating]", calls, () => d.TryGetLatestPose(Side.Right, out p));
        Frame f;
        Measure("TryGetLatestFrame(out frame) [allocating]", calls, () => d.TryGetLatestFrame(Side.Right, out f));
#if GK_FILL_API
        var pose = default(HandPose);
        var velocity = default(HandVelocity);
        Measure("TryFillPoseAt(ref pose, ref velocity)", calls,
                () => d.TryFillPoseAt(Side.Right, between, ref pose, ref velocity));
        Measure("TryFillPoseAt(ref pose)", calls, () => d.TryFillPoseAt(Side.Right, between, ref pose));
        Measure("TryFillLatestPose(ref pose)", calls, () => d.TryFillLatestPose(Side.Right, ref pose));
        Measure("TryFillNextPose(ref pose) [returns at once]", calls,
                () => d.TryFillNextPose(Side.Right, 0, TimeSpan.Zero, ref pose));
        var frame = default(Frame);
        Measure("TryFillLatestFrame(ref frame)", calls, () => d.TryFillLatestFrame(Side.Right, ref frame));
#endif
      }
      return 0;
    }
  }
}
