// SPDX-License-Identifier: Apache-2.0
// Checks of the Unreal plugin against the C API's description (bindings/abi/gk_abi.py ->
// glovekit-abi.json, issue 10 item 5). The plugin includes <glovekit/glovekit.h> itself, so its
// declarations cannot drift; what can is (a) the skeleton it publishes, if the header gains or
// renames a joint, (b) the enum values and struct layouts its engine files rely on, as this
// compiler sees them against the C compiler's measurement, (c) the C identifiers used by the
// engine files that cannot be compiled here (no Unreal), and (d) the plugin's declared version.
// Each check returns its problems, one sentence each; none means the plugin matches.
#pragma once

#include <glovekit/glovekit.h>

#include <cctype>
#include <cstddef>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "GloveKitSkeleton.h"

namespace gk::unreal::abi {

using nlohmann::json;
using Problems = std::vector<std::string>;

inline bool is_max_enum(const std::string &member) {
  const std::string suffix = "_MAX_ENUM";
  return member.size() > suffix.size() &&
         member.compare(member.size() - suffix.size(), suffix.size(), suffix) == 0;
}

/// (a) Every gk_joint of the description is a bone of the published skeleton, named as the
/// enum member says (GK_JOINT_THUMB_TIP -> "thumb_tip"), and the bone count is GK_JOINT_COUNT.
inline Problems check_joints(const json &desc, const HandSkeleton &skeleton) {
  Problems p;
  if (!desc.contains("enums") || !desc["enums"].contains("gk_joint")) {
    return {"the description has no enum gk_joint"};
  }
  const json &joints = desc["enums"]["gk_joint"];
  int described = 0;
  for (auto it = joints.begin(); it != joints.end(); ++it) {
    const std::string member = it.key();
    if (is_max_enum(member)) continue;
    ++described;
    const int64_t value = it.value().get<int64_t>();
    std::string expected_name = member.substr(std::string("GK_JOINT_").size());
    for (char &c : expected_name)
      c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    int bone = -1;
    for (int b = 0; b < kBoneCount; ++b) {
      if (skeleton.joint_of_bone[static_cast<size_t>(b)] == value) bone = b;
    }
    if (bone < 0) {
      p.push_back(member + " (" + std::to_string(value) +
                  ") has no bone in the plugin's skeleton (it maps GK_JOINT_COUNT = " +
                  std::to_string(kBoneCount) + " joints)");
      continue;
    }
    const std::string name = skeleton.bone_name[static_cast<size_t>(bone)];
    if (name != expected_name) {
      p.push_back(member + " is published as bone '" + name + "', expected '" + expected_name +
                  "'");
    }
  }
  if (described != kBoneCount) {
    p.push_back("the description has " + std::to_string(described) +
                " gk_joint members, the plugin's skeleton " + std::to_string(kBoneCount) +
                " bones");
  }
  const json &constants = desc.value("constants", json::object());
  if (!constants.contains("GK_JOINT_COUNT") || constants["GK_JOINT_COUNT"] != kBoneCount) {
    p.push_back("GK_JOINT_COUNT is " + constants.value("GK_JOINT_COUNT", json()).dump() +
                " in the description, " + std::to_string(kBoneCount) + " in the plugin");
  }
  return p;
}

/// One enum member as this compiler sees it.
struct EnumMember {
  const char *enum_name;
  const char *member;
  int64_t value;
};

/// (b) The enums the plugin's code switches on or passes, member by member in both directions.
inline Problems check_enums(const json &desc, const std::vector<EnumMember> &compiled) {
  Problems p;
  std::map<std::string, std::map<std::string, int64_t>> by_enum;
  for (const EnumMember &m : compiled) by_enum[m.enum_name][m.member] = m.value;
  for (const auto &[name, members] : by_enum) {
    if (!desc["enums"].contains(name)) {
      p.push_back("enum " + name + " is missing from the description");
      continue;
    }
    const json &described = desc["enums"][name];
    for (const auto &[member, value] : members) {
      if (!described.contains(member)) {
        p.push_back(name + "::" + member + " is missing from the description");
      } else if (described[member].get<int64_t>() != value) {
        p.push_back(name + "::" + member + " is " + described[member].dump() +
                    " in the description, " + std::to_string(value) + " in the plugin's build");
      }
    }
    for (auto it = described.begin(); it != described.end(); ++it) {
      if (members.count(it.key()) == 0) {
        p.push_back(name + "::" + it.key() + " of the description is not known to the plugin");
      }
    }
  }
  return p;
}

/// One struct field as this compiler lays it out.
struct Field {
  const char *struct_name;
  size_t struct_size;
  const char *field;
  size_t offset;
  size_t size;
};

/// (b) The structs the plugin reads: size and every field's offset and size, both directions.
inline Problems check_structs(const json &desc, const std::vector<Field> &compiled) {
  Problems p;
  std::map<std::string, std::vector<const Field *>> by_struct;
  for (const Field &f : compiled) by_struct[f.struct_name].push_back(&f);
  for (const auto &[name, fields] : by_struct) {
    if (!desc["structs"].contains(name)) {
      p.push_back("struct " + name + " is missing from the description");
      continue;
    }
    const json &s = desc["structs"][name];
    if (s["size"].get<size_t>() != fields.front()->struct_size) {
      p.push_back("sizeof(" + name + ") is " + s["size"].dump() + " in the description, " +
                  std::to_string(fields.front()->struct_size) + " in the plugin's build");
    }
    std::set<std::string> known;
    for (const Field *f : fields) {
      known.insert(f->field);
      const json *found = nullptr;
      for (const json &d : s["fields"]) {
        if (d["name"] == f->field) found = &d;
      }
      if (found == nullptr) {
        p.push_back(name + "." + f->field + " is missing from the description");
        continue;
      }
      if ((*found)["offset"].get<size_t>() != f->offset ||
          (*found)["size"].get<size_t>() != f->size) {
        p.push_back(name + "." + f->field + " is at " + (*found)["offset"].dump() + " (size " +
                    (*found)["size"].dump() + ") in the description, at " +
                    std::to_string(f->offset) + " (size " + std::to_string(f->size) +
                    ") in the plugin's build");
      }
    }
    for (const json &d : s["fields"]) {
      if (known.count(d["name"].get<std::string>()) == 0) {
        p.push_back(name + "." + d["name"].get<std::string>() +
                    " of the description is not known to the plugin");
      }
    }
  }
  return p;
}

/// A source file of the plugin.
struct Source {
  std::string path;
  std::string text;
};

inline std::vector<Source> read_sources(const std::filesystem::path &dir) {
  std::vector<Source> out;
  for (const auto &e : std::filesystem::recursive_directory_iterator(dir)) {
    const std::string ext = e.path().extension().string();
    if (!e.is_regular_file() || (ext != ".h" && ext != ".cpp")) continue;
    if (e.path().string().find("ThirdParty") != std::string::npos) continue;
    std::ifstream in(e.path());
    std::stringstream ss;
    ss << in.rdbuf();
    out.push_back({e.path().string(), ss.str()});
  }
  return out;
}

/// The names #defined by a header text (macros the description does not carry: GK_VERSION,
/// GK_VERSION_MAJOR_OF, ...).
inline std::set<std::string> defined_macros(const std::string &header_text) {
  std::set<std::string> names;
  const std::regex define(R"(#define\s+(GK_[A-Z0-9_]+))");
  for (std::sregex_iterator it(header_text.begin(), header_text.end(), define), end; it != end;
       ++it) {
    names.insert((*it)[1].str());
  }
  return names;
}

/// (c) Every gk_ / GK_ identifier in the plugin's sources is in the description (a function, a
/// type, an enum member, a constant) or a macro of the header: the engine files that are not
/// compiled here call nothing that the header no longer has.
inline Problems check_identifiers(const json &desc, const std::vector<Source> &sources,
                                  const std::set<std::string> &header_macros) {
  std::set<std::string> known(header_macros);
  for (const char *section : {"functions", "structs", "enums", "callbacks", "constants"}) {
    for (auto it = desc[section].begin(); it != desc[section].end(); ++it) known.insert(it.key());
  }
  for (auto it = desc["enums"].begin(); it != desc["enums"].end(); ++it) {
    for (auto m = it.value().begin(); m != it.value().end(); ++m) known.insert(m.key());
  }
  for (const json &o : desc["opaque"]) known.insert(o.get<std::string>());
  Problems p;
  const std::regex identifier(R"(\b(gk_[a-z0-9_]+|GK_[A-Z0-9_]+)\b)");
  for (const Source &s : sources) {
    std::set<std::string> reported;
    for (std::sregex_iterator it(s.text.begin(), s.text.end(), identifier), end; it != end; ++it) {
      const std::string name = (*it)[1].str();
      if (known.count(name) == 0 && reported.insert(name).second) {
        p.push_back(s.path + " uses " + name + ", which the C API does not have");
      }
    }
  }
  return p;
}

/// (d) The plugin descriptor names the library version it is built for, and a Live Link module.
inline Problems check_uplugin(const json &desc, const json &uplugin) {
  Problems p;
  if (uplugin.value("VersionName", "") != desc["version"].get<std::string>()) {
    p.push_back("GloveKit.uplugin VersionName is '" + uplugin.value("VersionName", "") +
                "', the C API is version " + desc["version"].get<std::string>());
  }
  bool module = false;
  for (const json &m : uplugin.value("Modules", json::array())) {
    module = module || (m.value("Name", "") == "GloveKit" && m.value("Type", "") == "Runtime");
  }
  if (!module) p.push_back("GloveKit.uplugin has no Runtime module named GloveKit");
  bool live_link = false;
  for (const json &d : uplugin.value("Plugins", json::array())) {
    live_link = live_link || (d.value("Name", "") == "LiveLink" && d.value("Enabled", false));
  }
  if (!live_link) p.push_back("GloveKit.uplugin does not enable the LiveLink plugin");
  return p;
}

}  // namespace gk::unreal::abi
