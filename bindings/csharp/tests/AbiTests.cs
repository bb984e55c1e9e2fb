// SPDX-License-Identifier: Apache-2.0
// The binding against the header's description (issue 10 item 5): a header change that the
// binding misses fails here. GK_ABI_JSON names the description (ctest sets it to the build's
// glovekit-abi.json).
using System;
using System.Collections.Generic;
using System.IO;
using System.Linq;
using System.Reflection;
using System.Runtime.InteropServices;
using GloveKit;
using NUnit.Framework;

namespace GloveKit.Tests.Abi {
  [TestFixture]
  public class AbiTests {
    private static Assembly Binding { get { return typeof(Device).Assembly; } }

    private static Dictionary<string, object> LoadDescription() {
      string path = Environment.GetEnvironmentVariable("GK_ABI_JSON");
      Assert.IsFalse(string.IsNullOrEmpty(path), "GK_ABI_JSON is not set (ctest sets it)");
      Assert.IsTrue(File.Exists(path), "no ABI description at " + path);
      return (Dictionary<string, object>)Json.Parse(File.ReadAllText(path));
    }

    private static Dictionary<string, object> O(object o) { return (Dictionary<string, object>)o; }
    private static List<object> L(object o) { return (List<object>)o; }

    [Test]
    public void TheBindingMatchesTheHeaderDescription() {
      var abi = LoadDescription();
      List<string> errors = new AbiChecker(abi, Binding).Check();
      Assert.IsEmpty(errors, "binding differs from the header:\n" + string.Join("\n", errors));
      Assert.AreEqual(Constants.VersionMajor + "." + Constants.VersionMinor + "." + Constants.VersionPatch,
                      (string)abi["version"]);
    }

    [Test]
    public void EveryStructSizeAndFieldOffsetIsTheCCompilers() {
      var abi = LoadDescription();
      var byCName = Binding.GetTypes()
                        .Select(t => new { t, c = (CNameAttribute)Attribute.GetCustomAttribute(t, typeof(CNameAttribute)) })
                        .Where(x => x.c != null).ToDictionary(x => x.c.Name, x => x.t);
      int structs = 0, fields = 0;
      foreach (var kv in O(abi["structs"])) {
        Assert.IsTrue(byCName.ContainsKey(kv.Key), "no C# struct for " + kv.Key);
        Type t = byCName[kv.Key];
        Assert.AreEqual(Convert.ToInt32(O(kv.Value)["size"]), Marshal.SizeOf(t), "sizeof(" + kv.Key + ")");
        foreach (object f in L(O(kv.Value)["fields"])) {
          string name = AbiChecker.Pascal((string)O(f)["name"]);
          Assert.AreEqual(Convert.ToInt64(O(f)["offset"]), Marshal.OffsetOf(t, name).ToInt64(),
                          "offsetof(" + kv.Key + ", " + O(f)["name"] + ")");
          ++fields;
        }
        ++structs;
      }
      Assert.AreEqual(O(abi["structs"]).Count, structs);
      Assert.Greater(structs, 20);
      Assert.Greater(fields, 150);
      Console.WriteLine("checked {0} structs, {1} field offsets", structs, fields);
    }

    [Test]
    public void TheNativeLibraryIsTheVersionTheBindingWasWrittenFor() {
      Assert.AreEqual(Library.BindingVersion, Library.Version);
      Assert.AreEqual((string)LoadDescription()["version"], Library.VersionString);
      Assert.IsTrue(Library.IsCompatible);
    }

    // Each change below is one a header edit could make; the checker must name each one.
    private static readonly List<KeyValuePair<string, Action<Dictionary<string, object>>>> Mutations =
        new List<KeyValuePair<string, Action<Dictionary<string, object>>>> {
          Mutation("struct gk_frame: sizeof 1064 in C, Marshal.SizeOf(Frame) = 1056", a => O(O(a["structs"])["gk_frame"])["size"] = 1064L),
          Mutation("struct gk_hand_pose.joints: offset 160 in C, Marshal.OffsetOf = 156", a => O(L(O(O(a["structs"])["gk_hand_pose"])["fields"]).First(f => (string)O(f)["name"] == "joints"))["offset"] = 160L),
          Mutation("struct gk_stats: 13 fields in C", a => L(O(O(a["structs"])["gk_stats"])["fields"]).Add(
              new Dictionary<string, object> { { "name", "reconnects" }, { "type", "uint64_t" }, { "offset", 152L }, { "size", 8L } })),
          Mutation("struct gk_glove_info.rate_hz: C double needs Double, C# has Single", a => O(L(O(O(a["structs"])["gk_glove_info"])["fields"])[7])["type"] = "double"),
          Mutation("struct gk_unit_sample.mag_uT: C float[4] needs [MarshalAs(ByValArray, SizeConst = 4)]", a => O(L(O(O(a["structs"])["gk_unit_sample"])["fields"])[2])["type"] = "float[4]"),
          Mutation("struct gk_device_info.serial: C char[48] needs [MarshalAs(ByValTStr, SizeConst = 48)]", a => O(L(O(O(a["structs"])["gk_device_info"])["fields"])[3])["type"] = "char[48]"),
          Mutation("struct gk_frame.received_utc_ns: no field", a => O(L(O(O(a["structs"])["gk_frame"])["fields"])[7])["name"] = "received_utc_ns"),
          Mutation("struct gk_new_thing: no C# struct", a => O(a["structs"])["gk_new_thing"] =
              new Dictionary<string, object> { { "size", 4L }, { "align", 4L }, { "fields", new List<object>() } }),
          Mutation("enum gk_result: GK_ERROR_TIMEOUT is -60", a => O(O(a["enums"])["gk_result"])["GK_ERROR_TIMEOUT"] = -60L),
          Mutation("enum gk_link_state: GK_LINK_STATE_PAUSED missing", a => O(O(a["enums"])["gk_link_state"])["GK_LINK_STATE_PAUSED"] = 6L),
          Mutation("enum gk_segment: C# Segment.LittleDistal is not in the header", a => O(O(a["enums"])["gk_segment"]).Remove("GK_SEGMENT_LITTLE_DISTAL")),
          Mutation("constant GK_UNITS_PER_SIDE: C 20", a => O(a["constants"])["GK_UNITS_PER_SIDE"] = 20L),
          Mutation("constant GK_MAX_GLOVES: no Constants.MaxGloves", a => O(a["constants"])["GK_MAX_GLOVES"] = 2L),
          Mutation("constant Constants.PathCapacity is not in the header", a => O(a["constants"]).Remove("GK_PATH_CAPACITY")),
          Mutation("function gk_device_pause: no DllImport", a => O(a["functions"])["gk_device_pause"] =
              new Dictionary<string, object> { { "ret", "gk_result" }, { "params", new List<object> {
                  new Dictionary<string, object> { { "name", "device" }, { "type", "gk_device *" } } } } }),
          Mutation("DllImport gk_device_record_stop is not a function of the header", a => O(a["functions"]).Remove("gk_device_record_stop")),
          Mutation("function gk_device_start: 2 parameters in C", a => L(O(O(a["functions"])["gk_device_start"])["params"]).Add(
              new Dictionary<string, object> { { "name", "flags" }, { "type", "uint32_t" } })),
          Mutation("function gk_calibration_start parameter 2 (flags): C uint64_t needs UInt64", a =>
              O(L(O(O(a["functions"])["gk_calibration_start"])["params"])[2])["type"] = "uint64_t"),
          Mutation("function gk_device_get_stats parameter 2 (stats): C gk_glove_info needs", a =>
              O(L(O(O(a["functions"])["gk_device_get_stats"])["params"])[2])["type"] = "gk_glove_info *"),
          Mutation("function gk_joint_parent result: C uint32_t needs UInt32", a => O(O(a["functions"])["gk_joint_parent"])["ret"] = "uint32_t"),
          Mutation("callback gk_link_callback: 6 parameters in C", a => L(O(O(a["callbacks"])["gk_link_callback"])["params"]).Insert(4, "uint32_t")),
          Mutation("opaque gk_recorder: no SafeHandle", a => L(a["opaque"]).Add("gk_recorder")),
        };

    private static KeyValuePair<string, Action<Dictionary<string, object>>> Mutation(
        string expected, Action<Dictionary<string, object>> change) {
      return new KeyValuePair<string, Action<Dictionary<string, object>>>(expected, change);
    }

    [Test]
    public void EveryKindOfHeaderChangeTheBindingMissesFailsTheCheck() {
      var missed = new List<string>();
      foreach (var m in Mutations) {
        var abi = LoadDescription();
        m.Value(abi);
        List<string> errors = new AbiChecker(abi, Binding).Check();
        if (!errors.Any(e => e.Contains(m.Key))) {
          missed.Add(m.Key + "\n    got: " + (errors.Count == 0 ? "no error" : string.Join("\n         ", errors)));
        }
      }
      Assert.IsEmpty(missed, "changes the checker did not report:\n" + string.Join("\n", missed));
    }
  }
}
