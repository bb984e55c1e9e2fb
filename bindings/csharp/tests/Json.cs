// SPDX-License-Identifier: Apache-2.0
// A small JSON reader for the ABI description (objects, arrays, strings, integers, true/false/
// null): the test needs no JSON package beyond what Debian's Mono ships.
using System;
using System.Collections.Generic;
using System.Globalization;
using System.Text;

namespace GloveKit.Tests {
  public static class Json {
    /// <summary>Objects become Dictionary&lt;string, object&gt;, arrays List&lt;object&gt;,
    /// numbers long (or double with a fraction or exponent).</summary>
    public static object Parse(string text) {
      int i = 0;
      object v = Value(text, ref i);
      Space(text, ref i);
      if (i != text.Length) throw new FormatException("JSON: trailing text at " + i);
      return v;
    }

    private static void Space(string s, ref int i) {
      while (i < s.Length && char.IsWhiteSpace(s[i])) ++i;
    }

    private static object Value(string s, ref int i) {
      Space(s, ref i);
      if (i >= s.Length) throw new FormatException("JSON: unexpected end");
      char c = s[i];
      if (c == '{') {
        var o = new Dictionary<string, object>();
        ++i;
        Space(s, ref i);
        if (s[i] == '}') { ++i; return o; }
        while (true) {
          Space(s, ref i);
          string key = Str(s, ref i);
          Space(s, ref i);
          Expect(s, ref i, ':');
          o[key] = Value(s, ref i);
          Space(s, ref i);
          if (s[i] == ',') { ++i; continue; }
          Expect(s, ref i, '}');
          return o;
        }
      }
      if (c == '[') {
        var a = new List<object>();
        ++i;
        Space(s, ref i);
        if (s[i] == ']') { ++i; return a; }
        while (true) {
          a.Add(Value(s, ref i));
          Space(s, ref i);
          if (s[i] == ',') { ++i; continue; }
          Expect(s, ref i, ']');
          return a;
        }
      }
      if (c == '"') return Str(s, ref i);
      if (string.CompareOrdinal(s, i, "true", 0, 4) == 0) { i += 4; return true; }
      if (string.CompareOrdinal(s, i, "false", 0, 5) == 0) { i += 5; return false; }
      if (string.CompareOrdinal(s, i, "null", 0, 4) == 0) { i += 4; return null; }
      int start = i;
      while (i < s.Length && "+-0123456789.eE".IndexOf(s[i]) >= 0) ++i;
      string num = s.Substring(start, i - start);
      if (num.Length == 0) throw new FormatException("JSON: unexpected '" + c + "' at " + start);
      if (num.IndexOfAny(new[] { '.', 'e', 'E' }) >= 0) return double.Parse(num, CultureInfo.InvariantCulture);
      return long.Parse(num, CultureInfo.InvariantCulture);
    }

    private static void Expect(string s, ref int i, char c) {
      if (i >= s.Length || s[i] != c) throw new FormatException("JSON: expected '" + c + "' at " + i);
      ++i;
    }

    private static string Str(string s, ref int i) {
      Expect(s, ref i, '"');
      var b = new StringBuilder();
      while (s[i] != '"') {
        if (s[i] == '\\') {
          ++i;
          switch (s[i]) {
            case 'n': b.Append('\n'); break;
            case 't': b.Append('\t'); break;
            case 'r': b.Append('\r'); break;
            case 'b': b.Append('\b'); break;
            case 'f': b.Append('\f'); break;
            case 'u': b.Append((char)int.Parse(s.Substring(i + 1, 4), NumberStyles.HexNumber)); i += 4; break;
            default: b.Append(s[i]); break;
          }
        } else {
          b.Append(s[i]);
        }
        ++i;
      }
      ++i;
      return b.ToString();
    }
  }
}
