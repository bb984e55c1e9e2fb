// SPDX-License-Identifier: Apache-2.0
// The built-in simulated glove: the exact wire bytes a glove sends and the truth behind them.
using System;
using GloveKit.Interop;

namespace GloveKit {
  /// <summary>A simulator (gk_sim_open); never paced in real time. Used by one thread at a time.</summary>
  public sealed class Simulator : IDisposable {
    /// <summary>1024 bytes always hold one wire frame (glovekit.h).</summary>
    public const int FrameCapacity = 1024;
    private readonly SimHandle handle_;
    private readonly byte[] buffer_ = new byte[FrameCapacity];

    private Simulator(SimHandle handle) { handle_ = handle; }

    /// <summary>A simulator from a sim:// URI, e.g. "sim://?seed=3&amp;motion=fist&amp;side=right".</summary>
    public static Simulator Open(string uri) {
      if (uri == null) throw new ArgumentNullException("uri");
      SimHandle h;
      Result r = Native.gk_sim_open(out h, Utf8.Encode(uri));
      if (r != Result.Ok) {
        var e = GloveKitException.FromLast(r);
        if (h != null) h.SetHandleAsInvalid();
        throw e;
      }
      return new Simulator(h);
    }

    public void Dispose() { handle_.Dispose(); }

    private SimHandle H {
      get {
        if (handle_.IsClosed) throw new ObjectDisposedException("GloveKit.Simulator");
        return handle_;
      }
    }

    /// <summary>The wire bytes of a side's device-info packet (the hello).</summary>
    public byte[] Hello(Side side) {
      uint length;
      GloveKitException.Check(Native.gk_sim_hello(H, side, buffer_, (uint)buffer_.Length, out length));
      return Copy(length);
    }

    /// <summary>Advances a side by one frame: its wire bytes.</summary>
    public byte[] NextFrame(Side side) {
      uint length;
      GloveKitException.Check(Native.gk_sim_next_frame(H, side, buffer_, (uint)buffer_.Length, out length, IntPtr.Zero));
      return Copy(length);
    }

    /// <summary>Advances a side by one frame: its wire bytes and its ground truth.</summary>
    public byte[] NextFrame(Side side, out SimTruth truth) {
      uint length;
      truth = SimTruth.Create();
      GloveKitException.Check(Native.gk_sim_next_frame(H, side, buffer_, (uint)buffer_.Length, out length, ref truth));
      return Copy(length);
    }

    private byte[] Copy(uint length) {
      var bytes = new byte[length];
      Array.Copy(buffer_, bytes, (int)length);
      return bytes;
    }
  }
}
