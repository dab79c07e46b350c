// The shipped name maps and an armature's map, for the Blender add-on's retargeting
// (GET /api/name_maps, POST /api/rig_map: app/server_api.h).

#include <glm/vec3.hpp>
#include <map>
#include <string>
#include <vector>

#include "app/server_api.h"
#include "core/error.h"
#include "core/skeleton.h"
#include "indexer/name_map.h"

namespace s2m::app {

using nlohmann::json;

json name_maps_json() {
  json maps = json::array();
  for (const indexer::NameMap& m : indexer::builtin_name_maps()) {
    json joints = json::object();
    for (int j = 0; j < core::kJoints; ++j) {
      const indexer::MapPoint& p = m.joints[j];
      if (p.toward.empty())
        joints[core::kJointName[j]] = p.from;
      else
        joints[core::kJointName[j]] = {{"between", {p.from, p.toward}}, {"at", p.at}};
    }
    // An ASF point is the end of the bone of that name (indexer/name_map.h).
    maps.push_back({{"name", m.name}, {"anchor", m.name == "cmu-asf" ? "tail" : "head"}, {"joints", joints}});
  }
  return {{"maps", maps}};
}

json rig_map_json(const json& body) {
  const std::string where = "rig_map";
  if (!body.is_object() || !body.contains("bones") || !body["bones"].is_array())
    throw core::InputError(where, "the body is {\"bones\": [{\"name\", \"parent\", \"head\", \"tail\"}, ...]}");
  const json& bones = body["bones"];
  if (bones.empty()) throw core::InputError(where, "\"bones\" is empty");
  if (bones.size() > kMaxRigBones)
    throw RequestTooLarge(
        where, "bones", kMaxRigBones,
        "an armature of " + std::to_string(bones.size()) + " bones; at most " + std::to_string(kMaxRigBones));
  struct Bone {
    std::string name, parent;
    glm::vec3 head, tail;
  };
  std::vector<Bone> in;
  std::map<std::string, size_t> by_name;
  auto point = [&](const json& b, const char* key, const std::string& at) {
    if (!b.contains(key) || !b[key].is_array() || b[key].size() != 3)
      throw core::InputError(where, at + "." + key + " must be [x, y, z]");
    glm::vec3 v;
    for (int i = 0; i < 3; ++i) {
      if (!b[key][static_cast<size_t>(i)].is_number())
        throw core::InputError(where, at + "." + key + " must be three numbers");
      const double d = b[key][static_cast<size_t>(i)].get<double>();  // checked before it narrows to a float
      if (!std::isfinite(d) || std::abs(d) > 1e4)
        throw core::InputError(where, at + "." + key + " must be finite and within 10 km");
      v[i] = static_cast<float>(d);
    }
    return v;
  };
  for (size_t i = 0; i < bones.size(); ++i) {
    const json& b = bones[i];
    const std::string at = "bones[" + std::to_string(i) + "]";
    if (!b.is_object() || !b.contains("name") || !b["name"].is_string() || b["name"].get<std::string>().empty() ||
        b["name"].get<std::string>().size() > 200)
      throw core::InputError(where, at + ".name must be a name of 1 to 200 characters");
    Bone x{b["name"].get<std::string>(), "", point(b, "head", at), point(b, "tail", at)};
    if (b.contains("parent") && !b["parent"].is_null()) {
      if (!b["parent"].is_string()) throw core::InputError(where, at + ".parent must be a bone's name or null");
      x.parent = b["parent"].get<std::string>();
    }
    if (!by_name.emplace(x.name, i).second) throw core::InputError(where, at + ": a second bone named " + x.name);
    in.push_back(x);
  }
  // Parents before children, as RawSkeleton wants; an unknown parent or a cycle is refused.
  indexer::RawSkeleton sk;
  std::vector<int> index(in.size(), -1);
  std::vector<bool> has_children(in.size(), false);
  for (const Bone& b : in)
    if (!b.parent.empty()) {
      const auto it = by_name.find(b.parent);
      if (it == by_name.end()) throw core::InputError(where, "bone " + b.name + ": no bone named " + b.parent);
      has_children[it->second] = true;
    }
  const auto root = std::find_if(in.begin(), in.end(), [](const Bone& b) { return b.parent.empty(); });
  if (root == in.end()) throw core::InputError(where, "no bone is a root (every one has a parent)");
  // A virtual root at the origin holds every root bone, so several trees make one skeleton.
  indexer::RawJoint origin;
  origin.name = "(armature)";
  sk.joints.push_back(origin);
  for (size_t placed = 0, pass = 0; placed < in.size(); ++pass) {
    if (pass > in.size()) throw core::InputError(where, "the bones' parents make a cycle");
    for (size_t i = 0; i < in.size(); ++i) {
      if (index[i] >= 0) continue;
      const int parent = in[i].parent.empty() ? 0 : index[by_name[in[i].parent]];
      if (parent < 0) continue;
      indexer::RawJoint j;
      j.name = in[i].name;
      j.parent = parent;
      const glm::vec3 from = parent == 0 ? glm::vec3(0.0f) : in[by_name[in[i].parent]].head;
      j.offset = in[i].head - from;
      index[i] = static_cast<int>(sk.joints.size());
      sk.joints.push_back(j);
      ++placed;
      if (!has_children[i]) {
        indexer::RawJoint end;
        end.name = in[i].name + "_End";
        end.parent = index[i];
        end.offset = in[i].tail - in[i].head;
        sk.joints.push_back(end);
      }
    }
  }
  sk.units_known = true;
  const indexer::ChosenMap chosen = indexer::choose_name_map(sk, nullptr, "the armature");
  const int n = static_cast<int>(sk.joints.size());
  auto bone_point = [&](int j) -> json {
    if (j >= n) return {{"tail", sk.joints[static_cast<size_t>(chosen.added[static_cast<size_t>(j - n)].parent)].name}};
    const indexer::RawJoint& r = sk.joints[static_cast<size_t>(j)];
    if (r.parent > 0 && r.name == sk.joints[static_cast<size_t>(r.parent)].name + "_End" && !by_name.count(r.name))
      return {{"tail", sk.joints[static_cast<size_t>(r.parent)].name}};
    return r.name;
  };
  json joints = json::object();
  for (int j = 0; j < core::kJoints; ++j) {
    const indexer::ResolvedPoint& r = chosen.resolved[static_cast<size_t>(j)];
    if (r.from == 0)
      throw core::InputError(where, "the map puts " + std::string(core::kJointName[j]) + " at the origin");
    if (r.toward < 0)
      joints[core::kJointName[j]] = bone_point(r.from);
    else
      joints[core::kJointName[j]] = {{"between", {bone_point(r.from), bone_point(r.toward)}}, {"at", r.at}};
  }
  return {{"map", chosen.map.name}, {"how", chosen.how}, {"joints", joints}};
}

}  // namespace s2m::app
