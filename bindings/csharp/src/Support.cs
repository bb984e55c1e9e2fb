// SPDX-License-Identifier: Apache-2.0
// Small pieces the rest of the binding stands on: the C name of each mirrored type, the
// attribute IL2CPP looks for on native-callable methods, the header's constants, UTF-8 strings.
using System;
using System.Runtime.InteropServices;
using System.Text;

namespace AOT {
  /// <summary>Marks a static method that native code calls through a function pointer. Unity's
  /// IL2CPP recognises the attribute by its full name, AOT.MonoPInvokeCallbackAttribute, from any
  /// assembly, and generates a native entry point for the method; Mono's JIT ignores it. Defined
  /// here (internal, so it cannot clash with UnityEngine's own copy in user code) so that the
  /// binding needs no UnityEngine reference.</summary>
  [AttributeUsage(AttributeTargets.Method)]
  internal sealed class MonoPInvokeCallbackAttribute : Attribute {
    public MonoPInvokeCallbackAttribute(Type delegateType) { DelegateType = delegateType; }
    public Type DelegateType { get; private set; }
  }
}

namespace GloveKit {
  /// <summary>The C name of a mirrored enum, struct, callback or opaque handle: what the ABI check
  /// (tests/AbiTests.cs) matches each C declaration with.</summary>
  [AttributeUsage(AttributeTargets.Struct | AttributeTargets.Enum | AttributeTargets.Delegate |
                  AttributeTargets.Class)]
  public sealed class CNameAttribute : Attribute {
    public CNameAttribute(string name) { Name = name; }
    public string Name { get; private set; }
  }

  /// <summary>The header's integer constants; names are the C names without GK_ in PascalCase.</summary>
  public static class Constants {
    public const int VersionMajor = 0;
    public const int VersionMinor = 12;
    public const int VersionPatch = 3;
    /// <summary>IMUs on one side: upper arm, forearm, hand and 15 phalanges.</summary>
    public const int UnitsPerSide = 18;
    public const int UriCapacity = 512;
    public const int SerialCapacity = 32;
    public const int HandJointCount = 26;
    /// <summary>Long fingers in HandGeometry's per-finger arrays: index, middle, ring, little.</summary>
    public const int FingerCount = 4;
    public const int JointCount = 28;
    public const int DofCount = 27;
    public const int PathCapacity = 1024;
    /// <summary>The furthest Device.TryGetPoseAt predicts past the newest solved frame, ns (50 ms).
    /// Since 0.12.0.</summary>
    public const long PosePredictionLimitNs = 50000000;
    /// <summary>Solved frames kept per side for Device.TryGetPoseAt. Since 0.12.0.</summary>
    public const int PoseHistoryFrames = 128;
    /// <summary>The longest gap between two frames Device.TryGetPoseAt interpolates across, ns.
    /// Since 0.12.0.</summary>
    public const long PoseInterpolationGapNs = 100000000;
    /// <summary>Digits in HandGestures' curl and splay arrays: thumb = 0 .. little = 4.</summary>
    public const int DigitCount = 5;
    /// <summary>glovekit/firmware.h: 1 where the library has the firmware functions. The Windows
    /// build has not (the header says 0 there): <see cref="Firmware"/>'s methods then throw
    /// PlatformNotSupportedException rather than EntryPointNotFoundException.</summary>
    public const int HasFirmwareUpdate = 1;
  }

  /// <summary>UTF-8 in and out of the library: every string of the C API is UTF-8, whatever the
  /// platform's ANSI code page is, so strings are converted here rather than by the marshaller.</summary>
  internal static class Utf8 {
    /// <summary>NUL-terminated UTF-8 bytes of <paramref name="s"/>; null stays null (C NULL).</summary>
    internal static byte[] Encode(string s) {
      if (s == null) return null;
      var bytes = new byte[Encoding.UTF8.GetByteCount(s) + 1];
      Encoding.UTF8.GetBytes(s, 0, s.Length, bytes, 0);
      return bytes;
    }

    /// <summary>The string a `const char *` points to; "" for NULL.</summary>
    internal static string Decode(IntPtr p) {
      if (p == IntPtr.Zero) return "";
      int n = 0;
      while (Marshal.ReadByte(p, n) != 0) ++n;
      var bytes = new byte[n];
      Marshal.Copy(p, bytes, 0, n);
      return Encoding.UTF8.GetString(bytes);
    }
  }
}
