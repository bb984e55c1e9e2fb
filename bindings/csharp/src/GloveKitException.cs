// SPDX-License-Identifier: Apache-2.0
// Every failed call becomes an exception that carries the result code and the library's message.
using System;
using GloveKit.Interop;

namespace GloveKit {
  /// <summary>A call into the library failed: <see cref="Result"/> is the C result code and the
  /// message is gk_last_error_message() of the calling thread, taken right after the call.</summary>
  public class GloveKitException : Exception {
    public GloveKitException(Result result, string message)
        : base(string.IsNullOrEmpty(message) ? ResultName(result) : ResultName(result) + ": " + message) {
      Result = result;
      NativeMessage = message ?? "";
    }

    /// <summary>The C result code, e.g. <see cref="GloveKit.Result.ErrorInvalidArgument"/>.</summary>
    public Result Result { get; private set; }
    /// <summary>gk_last_error_message() alone, without the code's name.</summary>
    public string NativeMessage { get; private set; }

    /// <summary>The result's C name, e.g. "GK_ERROR_TIMEOUT" (gk_result_string()).</summary>
    public static string ResultName(Result result) { return Utf8.Decode(Native.gk_result_string(result)); }

    /// <summary>Throws for anything but GK_OK.</summary>
    internal static void Check(Result result) {
      if (result != Result.Ok) throw FromLast(result);
    }

    internal static GloveKitException FromLast(Result result) {
      return new GloveKitException(result, Utf8.Decode(Native.gk_last_error_message()));
    }
  }

  /// <summary>gk_calibration_finish() refused the run (GK_ERROR_CALIBRATION_FAILED); the report
  /// says which side and unit and why. Nothing changed and the run starts over.</summary>
  public sealed class CalibrationFailedException : GloveKitException {
    public CalibrationFailedException(string message, CalibrationReport report)
        : base(Result.ErrorCalibrationFailed, message) {
      Report = report;
    }
    public CalibrationReport Report { get; private set; }
  }
}
