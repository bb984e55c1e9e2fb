// SPDX-License-Identifier: Apache-2.0
// Firmware images and the firmware update of a glove (firmware.h), thinly: one method per C
// function, results as exceptions, the progress callback as a .NET delegate.
using System;
using System.Runtime.InteropServices;
using GloveKit.Interop;

namespace GloveKit {
  /// <summary>A firmware update failed or an image was refused; <see cref="Failure"/> tells the
  /// kinds apart (the command-line tool maps each to an exit code).</summary>
  public sealed class FirmwareException : GloveKitException {
    public FirmwareException(Result result, string message, FirmwareFailure failure, bool deviceTouched)
        : base(result, message) {
      Failure = failure;
      DeviceTouched = deviceTouched;
    }
    public FirmwareFailure Failure { get; private set; }
    /// <summary>False guarantees the glove's flash is as it was.</summary>
    public bool DeviceTouched { get; private set; }
  }

  /// <summary>Progress of <see cref="Firmware.Update"/>: bytes done of this phase's total.</summary>
  public delegate void FirmwareProgressHandler(FirmwarePhase phase, ulong done, ulong total);

  public static class Firmware {
    private static void Require() {
      if (Environment.OSVersion.Platform == PlatformID.Win32NT) {
        throw new PlatformNotSupportedException(
            "this build of GloveKit has no firmware update (GK_HAS_FIRMWARE_UPDATE is 0 on Windows: " +
            "libsodium and libusb are not in its build; docs/firmware-update.md)");
      }
    }

    public static string FailureName(FirmwareFailure failure) {
      Require();
      return Utf8.Decode(Native.gk_firmware_failure_string((int)failure));
    }

    /// <summary>Writes a new Ed25519 key pair (the secret key file gets mode 0600).</summary>
    public static void Keygen(string secretKeyPath, string publicKeyPath) {
      Require();
      GloveKitException.Check(Native.gk_firmware_keygen(Utf8.Encode(secretKeyPath), Utf8.Encode(publicKeyPath)));
    }

    /// <summary>Packs and signs a raw flash image into a .gkfw image.</summary>
    public static void Pack(string outPath, string binPath, uint firmwareVersion, uint hardwareId,
                            uint loadAddress, string secretKeyPath) {
      Require();
      GloveKitException.Check(Native.gk_firmware_pack(Utf8.Encode(outPath), Utf8.Encode(binPath), firmwareVersion,
                                                      hardwareId, loadAddress, Utf8.Encode(secretKeyPath)));
    }

    /// <summary>Checks a .gkfw image; <paramref name="publicKeyPath"/> null: the vendor key, "":
    /// no signature check. A refused image throws FirmwareException with the failure.</summary>
    public static FirmwareInfo Verify(string imagePath, string publicKeyPath) {
      Require();
      var info = FirmwareInfo.Create();
      Result r = Native.gk_firmware_verify(ref info, Utf8.Encode(imagePath), Utf8.Encode(publicKeyPath));
      if (r == Result.ErrorCorruptData) {
        throw new FirmwareException(r, Library.LastErrorMessage, (FirmwareFailure)info.Failure, false);
      }
      GloveKitException.Check(r);
      return info;
    }

    /// <summary>Writes the DfuSe file (.dfu) of a verified image.</summary>
    public static void WriteDfu(string dfuPath, string imagePath, string publicKeyPath) {
      Require();
      GloveKitException.Check(Native.gk_firmware_write_dfu(Utf8.Encode(dfuPath), Utf8.Encode(imagePath),
                                                           Utf8.Encode(publicKeyPath)));
    }

    /// <summary>The handler of the running Update (the library allows one progress callback per
    /// call; updates on several threads at once share this one slot, so each is serialised).</summary>
    private static FirmwareProgressHandler progress_;
    private static readonly object UpdateLock = new object();
    private static readonly FirmwareProgressCallback ProgressTrampolineDelegate = ProgressTrampoline;

    [AOT.MonoPInvokeCallback(typeof(FirmwareProgressCallback))]
    private static void ProgressTrampoline(FirmwarePhase phase, ulong done, ulong total, IntPtr payload) {
      try {
        var h = progress_;
        if (h != null) h(phase, done, total);
      } catch (Exception) {
        // Nothing may unwind into the library.
      }
    }

    /// <summary>gk_firmware_update(): checks the image and the glove, reboots the glove into its
    /// bootloader and programs it. <paramref name="deviceUri"/> null means "dfu://".</summary>
    public static FirmwareReport Update(string imagePath, string deviceUri, string publicKeyPath = null,
                                        bool allowDowngrade = false, uint? expectedHardwareId = null,
                                        uint bootloaderWaitMs = 0, FirmwareProgressHandler progress = null) {
      Require();
      var report = FirmwareReport.Create();
      var options = FirmwareUpdateOptions.Create();
      byte[] uri = Utf8.Encode(deviceUri), key = Utf8.Encode(publicKeyPath);
      GCHandle uriPin = default(GCHandle), keyPin = default(GCHandle);
      lock (UpdateLock) {
        try {
          if (uri != null) {
            uriPin = GCHandle.Alloc(uri, GCHandleType.Pinned);
            options.DeviceUri = uriPin.AddrOfPinnedObject();
          }
          if (key != null) {
            keyPin = GCHandle.Alloc(key, GCHandleType.Pinned);
            options.PublicKeyPath = keyPin.AddrOfPinnedObject();
          }
          options.AllowDowngrade = allowDowngrade ? 1 : 0;
          options.HasExpectedHardwareId = expectedHardwareId.HasValue ? 1 : 0;
          options.ExpectedHardwareId = expectedHardwareId.GetValueOrDefault();
          options.BootloaderWaitMs = bootloaderWaitMs;
          if (progress != null) {
            progress_ = progress;
            options.Progress = Marshal.GetFunctionPointerForDelegate(ProgressTrampolineDelegate);
          }
          Result r = Native.gk_firmware_update(ref report, Utf8.Encode(imagePath), ref options);
          if (r != Result.Ok) {
            throw new FirmwareException(r, Library.LastErrorMessage, (FirmwareFailure)report.Failure,
                                        report.DeviceTouched != 0);
          }
          return report;
        } finally {
          progress_ = null;
          if (uriPin.IsAllocated) uriPin.Free();
          if (keyPin.IsAllocated) keyPin.Free();
        }
      }
    }
  }
}
