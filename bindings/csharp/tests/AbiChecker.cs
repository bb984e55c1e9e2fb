// SPDX-License-Identifier: Apache-2.0
// Compares the binding assembly with the C API's description (glovekit-abi.json, made from the
// headers by bindings/abi/gk_abi.py with the C compiler's layouts) and lists every difference:
// a missing, extra or mistyped function, parameter, struct, field, offset, size, enum value,
// callback or constant. An empty list means the binding matches the header.
//
// Matching rules (what the binding's sources promise, see src/Structs.cs and src/Enums.cs):
// - types by their [CName("gk_...")] attribute;
// - struct fields by the C name in PascalCase (struct_size -> StructSize), in the C order;
// - enum members by the C name without the enum's common prefix, PascalCase (MAX_ENUM omitted);
// - constants by the C name without GK_, PascalCase, in GloveKit.Constants;
// - functions by the DllImport method's name (= the C symbol), every overload checked.
using System;
using System.Collections.Generic;
using System.Linq;
using System.Reflection;
using System.Runtime.InteropServices;
using GloveKit;

namespace GloveKit.Tests {
  public sealed class AbiChecker {
    private readonly Dictionary<string, object> abi_;
    private readonly Assembly assembly_;
    private readonly List<string> errors_ = new List<string>();
    private readonly Dictionary<string, Type> byCName_ = new Dictionary<string, Type>();
    private Dictionary<string, object> structs_, enums_, callbacks_;
    private HashSet<string> opaque_;

    public AbiChecker(Dictionary<string, object> abi, Assembly assembly) {
      abi_ = abi;
      assembly_ = assembly;
    }

    /// <summary>Every difference, one line each; empty when the binding matches.</summary>
    public List<string> Check() {
      errors_.Clear();
      foreach (Type t in assembly_.GetTypes()) {
        var cn = (CNameAttribute)Attribute.GetCustomAttribute(t, typeof(CNameAttribute));
        if (cn == null) continue;
        if (byCName_.ContainsKey(cn.Name)) Error("two types claim C name " + cn.Name);
        byCName_[cn.Name] = t;
      }
      structs_ = Obj(abi_["structs"]);
      enums_ = Obj(abi_["enums"]);
      callbacks_ = Obj(abi_["callbacks"]);
      opaque_ = new HashSet<string>(((List<object>)abi_["opaque"]).Cast<string>());
      CheckConstants();
      CheckEnums();
      CheckStructs();
      CheckCallbacks();
      CheckOpaque();
      CheckFunctions();
      return new List<string>(errors_);
    }

    private void Error(string message) { errors_.Add(message); }
    private static Dictionary<string, object> Obj(object o) { return (Dictionary<string, object>)o; }
    private static long Int(object o) { return Convert.ToInt64(o); }

    /// <summary>snake_case -> PascalCase, keeping the case inside each part (mag_uT -> MagUT).</summary>
    public static string Pascal(string snake) {
      return string.Concat(snake.Split('_').Where(p => p.Length > 0)
                               .Select(p => char.ToUpperInvariant(p[0]) + p.Substring(1)));
    }

    /// <summary>UPPER_SNAKE -> PascalCase (GYRO_BIAS -> GyroBias).</summary>
    public static string PascalUpper(string upper) {
      return string.Concat(upper.Split('_').Where(p => p.Length > 0)
                               .Select(p => p.Substring(0, 1) + p.Substring(1).ToLowerInvariant()));
    }

    private void CheckConstants() {
      Type constants = assembly_.GetType("GloveKit.Constants");
      if (constants == null) {
        Error("no class GloveKit.Constants");
        return;
      }
      var seen = new HashSet<string>();
      foreach (var kv in Obj(abi_["constants"])) {
        string name = PascalUpper(kv.Key.Substring(3));
        seen.Add(name);
        FieldInfo f = constants.GetField(name, BindingFlags.Public | BindingFlags.Static);
        if (f == null || !f.IsLiteral) {
          Error(string.Format("constant {0}: no Constants.{1}", kv.Key, name));
        } else if (Convert.ToInt64(f.GetRawConstantValue()) != Int(kv.Value)) {
          Error(string.Format("constant {0}: C {1}, C# Constants.{2} = {3}", kv.Key, kv.Value, name,
                              f.GetRawConstantValue()));
        }
      }
      foreach (FieldInfo f in constants.GetFields(BindingFlags.Public | BindingFlags.Static)) {
        if (!seen.Contains(f.Name)) Error("constant Constants." + f.Name + " is not in the header");
      }
    }

    private void CheckEnums() {
      foreach (var kv in enums_) {
        Type t;
        if (!byCName_.TryGetValue(kv.Key, out t) || !t.IsEnum) {
          Error("enum " + kv.Key + ": no C# enum with [CName(\"" + kv.Key + "\")]");
          continue;
        }
        Type underlying = Enum.GetUnderlyingType(t);
        if (underlying != typeof(int) && underlying != typeof(uint)) {
          Error(string.Format("enum {0}: C# {1} is {2}, not 32 bits", kv.Key, t.Name, underlying.Name));
        }
        var members = Obj(kv.Value);
        string prefix = CommonPrefix(members.Keys.ToList());
        var expected = new HashSet<string>();
        foreach (var m in members) {
          if (m.Key.EndsWith("_MAX_ENUM", StringComparison.Ordinal)) continue;
          string name = PascalUpper(m.Key.Substring(prefix.Length));
          expected.Add(name);
          FieldInfo f = t.GetField(name, BindingFlags.Public | BindingFlags.Static);
          if (f == null) {
            Error(string.Format("enum {0}: {1} missing (C# {2}.{3})", kv.Key, m.Key, t.Name, name));
          } else if (Convert.ToInt64(f.GetRawConstantValue()) != Int(m.Value)) {
            Error(string.Format("enum {0}: {1} is {2} in C, {3}.{4} = {5} in C#", kv.Key, m.Key, m.Value, t.Name,
                                name, f.GetRawConstantValue()));
          }
        }
        foreach (FieldInfo f in t.GetFields(BindingFlags.Public | BindingFlags.Static)) {
          if (!expected.Contains(f.Name)) Error(string.Format("enum {0}: C# {1}.{2} is not in the header", kv.Key, t.Name, f.Name));
        }
      }
      foreach (var kv in byCName_) {
        if (kv.Value.IsEnum && !enums_.ContainsKey(kv.Key)) Error("C# enum " + kv.Value.Name + ": no C enum " + kv.Key);
      }
    }

    /// <summary>The names' longest common prefix that ends with '_' ("GK_SEGMENT_").</summary>
    public static string CommonPrefix(List<string> names) {
      string p = names[0];
      foreach (string n in names) {
        int i = 0;
        while (i < p.Length && i < n.Length && p[i] == n[i]) ++i;
        p = p.Substring(0, i);
      }
      return p.Substring(0, p.LastIndexOf('_') + 1);
    }

    private void CheckStructs() {
      foreach (var kv in structs_) {
        Type t;
        if (!byCName_.TryGetValue(kv.Key, out t) || !t.IsValueType || t.IsEnum) {
          Error("struct " + kv.Key + ": no C# struct with [CName(\"" + kv.Key + "\")]");
          continue;
        }
        var s = Obj(kv.Value);
        if (!t.IsLayoutSequential) Error("struct " + kv.Key + ": C# " + t.Name + " is not LayoutKind.Sequential");
        int size = Marshal.SizeOf(t);
        if (size != Int(s["size"])) {
          Error(string.Format("struct {0}: sizeof {1} in C, Marshal.SizeOf({2}) = {3}", kv.Key, s["size"], t.Name, size));
        }
        var cFields = ((List<object>)s["fields"]).Select(Obj).ToList();
        FieldInfo[] csFields = t.GetFields(BindingFlags.Public | BindingFlags.NonPublic | BindingFlags.Instance);
        if (csFields.Length != cFields.Count) {
          Error(string.Format("struct {0}: {1} fields in C, {2} in C# {3}", kv.Key, cFields.Count, csFields.Length, t.Name));
        }
        for (int i = 0; i < cFields.Count; ++i) {
          string cName = (string)cFields[i]["name"];
          string name = Pascal(cName);
          FieldInfo f = t.GetField(name, BindingFlags.Public | BindingFlags.Instance);
          string where = string.Format("struct {0}.{1}", kv.Key, cName);
          if (f == null) {
            Error(where + ": no field " + t.Name + "." + name);
            continue;
          }
          if (i < csFields.Length && csFields[i].Name != name) {
            Error(where + ": field " + i + " in C# is " + csFields[i].Name + ", not " + name);
          }
          long offset = Marshal.OffsetOf(t, name).ToInt64();
          if (offset != Int(cFields[i]["offset"])) {
            Error(string.Format("{0}: offset {1} in C, Marshal.OffsetOf = {2}", where, cFields[i]["offset"], offset));
          }
          string why = FieldTypeMismatch((string)cFields[i]["type"], f, Int(cFields[i]["size"]));
          if (why != null) Error(where + ": " + why);
        }
      }
      foreach (var kv in byCName_) {
        if (kv.Value.IsValueType && !kv.Value.IsEnum && !structs_.ContainsKey(kv.Key)) {
          Error("C# struct " + kv.Value.Name + ": no C struct " + kv.Key);
        }
      }
    }

    private static readonly Dictionary<string, Type> Scalars = new Dictionary<string, Type> {
      { "uint8_t", typeof(byte) },   { "int8_t", typeof(sbyte) },  { "uint16_t", typeof(ushort) },
      { "int16_t", typeof(short) },  { "uint32_t", typeof(uint) }, { "int32_t", typeof(int) },
      { "uint64_t", typeof(ulong) }, { "int64_t", typeof(long) },  { "float", typeof(float) },
      { "double", typeof(double) },  { "char", typeof(byte) },
    };

    private static string Strip(string c) {
      c = c.Replace("const ", "").Trim();
      while (c.Contains("  ")) c = c.Replace("  ", " ");
      return c;
    }

    /// <summary>Why the field cannot hold the C type, or null when it can.</summary>
    private string FieldTypeMismatch(string cType, FieldInfo f, long cSize) {
      cType = Strip(cType);
      Type ft = f.FieldType;
      var marshalAs = (MarshalAsAttribute)Attribute.GetCustomAttribute(f, typeof(MarshalAsAttribute));
      int bracket = cType.IndexOf('[');
      if (bracket >= 0) {
        string element = cType.Substring(0, bracket);
        long count = 1;
        foreach (string dim in cType.Substring(bracket + 1).TrimEnd(']').Split(new[] { "][" }, StringSplitOptions.None)) {
          count *= long.Parse(dim);
        }
        if (element == "char" && ft == typeof(string)) {
          if (marshalAs == null || marshalAs.Value != UnmanagedType.ByValTStr || marshalAs.SizeConst != count) {
            return "C " + cType + " needs [MarshalAs(ByValTStr, SizeConst = " + count + ")]";
          }
          return null;
        }
        if (!ft.IsArray) return "C " + cType + " is an array, C# " + ft.Name + " is not";
        if (marshalAs == null || marshalAs.Value != UnmanagedType.ByValArray || marshalAs.SizeConst != count) {
          return "C " + cType + " needs [MarshalAs(ByValArray, SizeConst = " + count + ")]";
        }
        return ValueTypeMismatch(element, ft.GetElementType());
      }
      if (cType == "char *" || cType == "void *" || callbacks_.ContainsKey(cType)) {
        if (ft == typeof(IntPtr)) return null;
        if (callbacks_.ContainsKey(cType) && IsCType(ft, cType)) return null;
        return "C " + cType + " needs IntPtr, C# has " + ft.Name;
      }
      return ValueTypeMismatch(cType, ft);
    }

    private bool IsCType(Type t, string cName) {
      Type mapped;
      return byCName_.TryGetValue(cName, out mapped) && mapped == t;
    }

    /// <summary>A C value type (scalar, enum, struct) against a C# type.</summary>
    private string ValueTypeMismatch(string cType, Type t) {
      Type scalar;
      if (Scalars.TryGetValue(cType, out scalar)) {
        return scalar == t ? null : "C " + cType + " needs " + scalar.Name + ", C# has " + t.Name;
      }
      if (enums_.ContainsKey(cType) || structs_.ContainsKey(cType)) {
        return IsCType(t, cType) ? null : "C " + cType + " needs the C# type with [CName(\"" + cType + "\")], C# has " + t.Name;
      }
      return "C type " + cType + " is unknown to the checker";
    }

    private void CheckCallbacks() {
      foreach (var kv in callbacks_) {
        Type t;
        if (!byCName_.TryGetValue(kv.Key, out t) || !typeof(Delegate).IsAssignableFrom(t)) {
          Error("callback " + kv.Key + ": no C# delegate with [CName(\"" + kv.Key + "\")]");
          continue;
        }
        var ufp = (UnmanagedFunctionPointerAttribute)Attribute.GetCustomAttribute(t, typeof(UnmanagedFunctionPointerAttribute));
        if (ufp == null || ufp.CallingConvention != CallingConvention.Cdecl) {
          Error("callback " + kv.Key + ": C# " + t.Name + " needs [UnmanagedFunctionPointer(Cdecl)]");
        }
        var cb = Obj(kv.Value);
        MethodInfo invoke = t.GetMethod("Invoke");
        CheckSignature("callback " + kv.Key, (string)cb["ret"], ((List<object>)cb["params"]).Cast<string>().ToList(),
                       invoke, true);
      }
    }

    private void CheckOpaque() {
      foreach (string o in opaque_) {
        Type t;
        if (!byCName_.TryGetValue(o, out t) || !typeof(SafeHandle).IsAssignableFrom(t)) {
          Error("opaque " + o + ": no SafeHandle with [CName(\"" + o + "\")]");
        }
      }
    }

    private void CheckFunctions() {
      var functions = Obj(abi_["functions"]);
      var imports = new Dictionary<string, List<MethodInfo>>();
      foreach (Type t in assembly_.GetTypes()) {
        foreach (MethodInfo m in t.GetMethods(BindingFlags.Public | BindingFlags.NonPublic | BindingFlags.Static)) {
          if ((m.Attributes & MethodAttributes.PinvokeImpl) == 0) continue;
          var dll = (DllImportAttribute)Attribute.GetCustomAttribute(m, typeof(DllImportAttribute));
          string entry = dll != null && !string.IsNullOrEmpty(dll.EntryPoint) ? dll.EntryPoint : m.Name;
          if (dll != null && dll.Value != "glovekit") Error("DllImport " + m.Name + ": library \"" + dll.Value + "\", not \"glovekit\"");
          if (dll != null && dll.CallingConvention != CallingConvention.Cdecl) Error("DllImport " + m.Name + ": not Cdecl");
          List<MethodInfo> list;
          if (!imports.TryGetValue(entry, out list)) imports[entry] = list = new List<MethodInfo>();
          list.Add(m);
        }
      }
      foreach (var kv in functions) {
        List<MethodInfo> overloads;
        if (!imports.TryGetValue(kv.Key, out overloads)) {
          Error("function " + kv.Key + ": no DllImport");
          continue;
        }
        var fn = Obj(kv.Value);
        var ps = ((List<object>)fn["params"]).Select(p => (string)Obj(p)["type"]).ToList();
        foreach (MethodInfo m in overloads) CheckSignature("function " + kv.Key, (string)fn["ret"], ps, m, false);
      }
      foreach (string name in imports.Keys) {
        if (!functions.ContainsKey(name)) Error("DllImport " + name + " is not a function of the header");
      }
    }

    private void CheckSignature(string what, string cRet, List<string> cParams, MethodInfo m, bool isCallback) {
      ParameterInfo[] ps = m.GetParameters();
      if (ps.Length != cParams.Count) {
        Error(string.Format("{0}: {1} parameters in C, {2} in C# {3}", what, cParams.Count, ps.Length, m));
        return;
      }
      string r = ReturnMismatch(Strip(cRet), m.ReturnType);
      if (r != null) Error(what + " result: " + r);
      for (int i = 0; i < ps.Length; ++i) {
        string why = ParamMismatch(Strip(cParams[i]), ps[i].ParameterType, isCallback);
        if (why != null) Error(string.Format("{0} parameter {1} ({2}): {3}", what, i, ps[i].Name, why));
      }
    }

    private string ReturnMismatch(string cType, Type t) {
      if (cType == "void") return t == typeof(void) ? null : "C void, C# " + t.Name;
      if (cType == "char *") return t == typeof(IntPtr) ? null : "C const char * must be returned as IntPtr, not " + t.Name;
      return ValueTypeMismatch(cType, t);
    }

    /// <summary>Why a C# parameter cannot carry the C parameter, or null.</summary>
    private string ParamMismatch(string cType, Type t, bool isCallback) {
      if (!cType.EndsWith("*", StringComparison.Ordinal)) {
        if (callbacks_.ContainsKey(cType)) {
          return IsCType(t, cType) ? null : "C " + cType + " needs its delegate, C# has " + t.Name;
        }
        return ValueTypeMismatch(cType, t);
      }
      if (t == typeof(IntPtr)) return null;  // any pointer may be passed as an address
      if (isCallback) return "C " + cType + " reaches a callback as IntPtr, not " + t.Name;
      string pointee = cType.Substring(0, cType.Length - 1).Trim();
      bool isByRef = t.IsByRef;
      Type inner = isByRef ? t.GetElementType() : t;
      if (pointee.EndsWith("*", StringComparison.Ordinal)) {  // T ** of an opaque handle: out handle
        string handle = pointee.Substring(0, pointee.Length - 1).Trim();
        if (!opaque_.Contains(handle)) return "C " + cType + " is unknown to the checker";
        if (isByRef && (inner == typeof(IntPtr) || IsCType(inner, handle))) return null;
        return "C " + cType + " needs out IntPtr or out of the SafeHandle with [CName(\"" + handle + "\")]";
      }
      if (opaque_.Contains(pointee)) {
        return !isByRef && IsCType(t, pointee) ? null : "C " + cType + " needs IntPtr or its SafeHandle, C# has " + t.Name;
      }
      if (pointee == "char") {
        return !isByRef && (t == typeof(byte[]) || t == typeof(string)) ? null
               : "C " + cType + " needs byte[] (UTF-8, NUL-terminated) or string, C# has " + t.Name;
      }
      if (pointee == "void") return "C void * needs IntPtr, C# has " + t.Name;
      // T * of a scalar, enum or struct: ref/out T or T[]
      if (!isByRef && !t.IsArray) return "C " + cType + " needs ref/out " + pointee + " or an array, C# has " + t.Name;
      Type element = isByRef ? inner : t.GetElementType();
      return ValueTypeMismatch(pointee, element);
    }
  }
}
