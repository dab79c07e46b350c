#include "indexer/name_map.h"

#include <fstream>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/json_text.h"
#include "indexer/text.h"

namespace s2m::indexer {

namespace {

// One map from a compact table; "a>b@f" means `f` of the way from a to b.
NameMap make_map(std::string name, bool cmu_units, const std::array<const char*, core::kJoints>& spec,
                 std::vector<std::string> signature = {}) {
  NameMap m;
  m.name = std::move(name);
  m.cmu_units = cmu_units;
  m.signature = std::move(signature);
  for (int j = 0; j < core::kJoints; ++j) {
    std::string s = spec[j];
    const size_t gt = s.find('>');
    if (gt == std::string::npos) {
      m.joints[j].from = s;
    } else {
      const size_t at = s.find('@');
      m.joints[j].from = s.substr(0, gt);
      m.joints[j].toward = s.substr(gt + 1, at - gt - 1);
      m.joints[j].at = std::stof(s.substr(at + 1));
    }
  }
  return m;
}

std::string strip_namespace(const std::string& name) {
  const size_t colon = name.rfind(':');
  return lower(colon == std::string::npos ? name : name.substr(colon + 1));
}

int find_point(const RawSkeleton& sk, const std::string& name) {
  const std::string want = strip_namespace(name);
  for (size_t i = 0; i < sk.joints.size(); ++i)
    if (strip_namespace(sk.joints[i].name) == want) return static_cast<int>(i);
  return -1;
}

bool is_ancestor(const RawSkeleton& sk, int ancestor, int joint) {
  for (int j = sk.joints[joint].parent; j >= 0; j = sk.joints[j].parent)
    if (j == ancestor) return true;
  return false;
}

}  // namespace

// Order of the entries follows core::Joint: pelvis, hips, lower/upper spine, collar,
// knees, feet, lower/upper neck, head, shoulders, elbows, hand dummies, hands.
const std::vector<NameMap>& builtin_name_maps() {
  static const std::vector<NameMap> maps = {
      // CMU ASF: a joint is the end of the bone that leads to it.
      make_map("cmu-asf", true, {"root",      "lhipjoint", "rhipjoint", "lowerback", "upperback", "thorax", "lfemur",
                                 "rfemur",    "ltibia",    "rtibia",    "lowerneck", "upperneck", "head",   "lclavicle",
                                 "rclavicle", "lhumerus",  "rhumerus",  "lradius",   "rradius",   "lwrist", "rwrist"}),
      // CMU BVH conversions (cgspeed naming): a joint is a BVH joint's origin. The
      // layout follows cgspeed's release, which keeps every ASF segment.
      // The release folds the ASF's thorax and wrist segments into zero offsets (Neck sits
      // on Spine1, LeftFingerBase on LeftHand), so the upper spine joint is put half way up
      // Spine -> Spine1, the collar at Spine1 (the bone ending there carries it) and the hand
      // at the finger base, which the builder moves on to the first point beyond the wrist
      // (LeftHandIndex1, or LFingers in the older release).
      make_map("cmu-bvh-cgspeed", true,
               {"Hips",           "LeftUpLeg",    "RightUpLeg", "Spine",     "Spine>Spine1@0.5",
                "Spine1",         "LeftLeg",      "RightLeg",   "LeftFoot",  "RightFoot",
                "Neck1",          "Head",         "Head_End",   "LeftArm",   "RightArm",
                "LeftForeArm",    "RightForeArm", "LeftHand",   "RightHand", "LeftFingerBase",
                "RightFingerBase"},
               {"LHipJoint", "RHipJoint", "LowerBack", "Neck"}),
      // CMU BVH conversions, "3dsMax-friendly" release. It folds the ASF's thorax and
      // wrist segments into zero offsets (lowerneck sits on Chest2, lhand on LeftWrist),
      // so the upper spine joint is put half way up Chest -> Chest2 and the hand at the
      // wrist, with its dummy on the forearm.
      make_map("cmu-bvh-3dsmax", true,
               {"Hips",
                "LeftHip",
                "RightHip",
                "Chest",
                "Chest>Chest2@0.5",
                "Chest2",
                "LeftKnee",
                "RightKnee",
                "LeftAnkle",
                "RightAnkle",
                "Neck",
                "Head",
                "Head_End",
                "LeftShoulder",
                "RightShoulder",
                "LeftElbow",
                "RightElbow",
                "LeftElbow>LeftWrist@0.67",
                "RightElbow>RightWrist@0.67",
                "LeftWrist",
                "RightWrist"},
               {"LHipJoint", "RHipJoint", "lowerback", "lowerneck"}),
      // Mixamo: one neck bone, so the two neck joints sit a third and two thirds up it.
      make_map(
          "mixamo", false,
          {"Hips",        "LeftUpLeg",       "RightUpLeg",      "Spine",       "Spine2",          "Neck",
           "LeftLeg",     "RightLeg",        "LeftFoot",        "RightFoot",   "Neck>Head@0.333", "Neck>Head@0.667",
           "HeadTop_End", "LeftArm",         "RightArm",        "LeftForeArm", "RightForeArm",    "LeftHand",
           "RightHand",   "LeftHandMiddle1", "RightHandMiddle1"}),
      // What `sketch2mocap blend` writes (viewer/bvh_export.h): every standard joint is a
      // BVH joint of the same name, at its point.
      make_map("sketch2mocap", false, {"pelvis",      "left_hip",        "right_hip",        "lower_spine",
                                       "upper_spine", "collar",          "left_knee",        "right_knee",
                                       "left_foot",   "right_foot",      "lower_neck",       "upper_neck",
                                       "head",        "left_shoulder",   "right_shoulder",   "left_elbow",
                                       "right_elbow", "left_hand_dummy", "right_hand_dummy", "left_hand",
                                       "right_hand"}),
  };
  return maps;
}

NameMap read_name_map(const std::filesystem::path& path) {
  return parse_name_map(read_file(path), path.string(), path.stem().string());
}

NameMap parse_name_map(std::string_view text, const std::string& file, const std::string& default_name) {
  const nlohmann::json j = core::parse_json(text, file);
  if (!j.is_object()) throw core::InputError(file, "a name map is a JSON object with \"joints\"");
  NameMap m;
  m.name = default_name;
  if (j.contains("name")) {
    if (!j["name"].is_string()) throw core::InputError(file, "\"name\" must be a string");
    m.name = j["name"].get<std::string>();
  }
  if (j.contains("cmu_units")) {
    if (!j["cmu_units"].is_boolean()) throw core::InputError(file, "\"cmu_units\" must be true or false");
    m.cmu_units = j["cmu_units"].get<bool>();
  }
  if (!j.contains("joints") || !j["joints"].is_object()) throw core::InputError(file, "needs an object \"joints\"");
  const auto& joints = j["joints"];
  for (auto it = joints.begin(); it != joints.end(); ++it)
    if (core::joint_from_name(it.key()) < 0)
      throw core::InputError(file, "\"" + it.key() + "\" is not a standard joint (see `sketch2mocap index --help`)");
  for (int k = 0; k < core::kJoints; ++k) {
    const std::string key(core::kJointName[k]);
    if (!joints.contains(key)) throw core::InputError(file, "joint \"" + key + "\" is missing from \"joints\"");
    const auto& v = joints[key];
    if (v.is_string()) {
      m.joints[k].from = v.get<std::string>();
    } else if (v.is_object() && v.contains("between") && v["between"].is_array() && v["between"].size() == 2 &&
               v["between"][0].is_string() && v["between"][1].is_string() && v.contains("at") && v["at"].is_number()) {
      m.joints[k].from = v["between"][0].get<std::string>();
      m.joints[k].toward = v["between"][1].get<std::string>();
      m.joints[k].at = v["at"].get<float>();
      if (!(m.joints[k].at >= 0.0f && m.joints[k].at <= 1.0f))
        throw core::InputError(file, "joint \"" + key + "\": \"at\" must lie in [0, 1]");
    } else {
      throw core::InputError(file,
                             "joint \"" + key + "\" must be a name or {\"between\": [\"A\", \"B\"], \"at\": 0.5}");
    }
  }
  return m;
}

std::optional<ResolvedMap> resolve(const NameMap& map, const RawSkeleton& skeleton, std::vector<std::string>* missing) {
  ResolvedMap r;
  bool ok = true;
  for (int k = 0; k < core::kJoints; ++k) {
    const MapPoint& p = map.joints[k];
    r[k].from = find_point(skeleton, p.from);
    if (r[k].from < 0) {
      ok = false;
      if (missing) missing->push_back(p.from);
    }
    if (!p.toward.empty()) {
      r[k].toward = find_point(skeleton, p.toward);
      r[k].at = p.at;
      if (r[k].toward < 0) {
        ok = false;
        if (missing) missing->push_back(p.toward);
      } else if (r[k].from >= 0 && !is_ancestor(skeleton, r[k].from, r[k].toward)) {
        ok = false;
        if (missing) missing->push_back(p.toward + " (not below " + p.from + ")");
      }
    }
  }
  for (const std::string& name : map.signature)
    if (find_point(skeleton, name) < 0) {
      ok = false;
      if (missing) missing->push_back(name);
    }
  if (!ok) return std::nullopt;
  return r;
}

ChosenMap choose_name_map(const RawSkeleton& skeleton, const NameMap* user, const std::string& file) {
  std::vector<std::string> best_missing;
  const NameMap* best = nullptr;
  auto consider = [&](const NameMap& m) -> std::optional<ResolvedMap> {
    std::vector<std::string> missing;
    auto r = resolve(m, skeleton, &missing);
    if (!r && (best == nullptr || missing.size() < best_missing.size())) {
      best = &m;
      best_missing = missing;
    }
    return r;
  };
  std::string why_not;
  auto given = [](const NameMap& m, const ResolvedMap& r, const std::string& how) {
    ChosenMap c{m, r, how, false, {}, {}};
    c.why.fill(how);
    return c;
  };
  std::string why_not_names;
  if (user) {
    if (auto r = consider(*user)) return given(*user, *r, "map " + user->name + " (--map)");
  } else {
    for (const NameMap& m : builtin_name_maps())
      if (auto r = consider(m)) return given(m, *r, "builtin map " + m.name);
    if (auto named = map_by_names(skeleton, &why_not_names)) return std::move(*named);
    if (auto built = build_name_map(skeleton, &why_not)) {
      for (std::string& w : built->why)
        if (w.empty()) w = "geometry of the rest pose";
      return std::move(*built);
    }
  }
  std::string list;
  for (size_t i = 0; i < best_missing.size() && i < 6; ++i) list += (i ? ", " : "") + best_missing[i];
  if (best_missing.size() > 6) list += ", ...";
  throw core::InputError(file, "no name map fits this skeleton: the closest, " + best->name + ", needs " + list +
                                   (user ? ""
                                         : "; the names do not tell the joints (" + why_not_names +
                                               "); no map could be built from its hierarchy either (" + why_not +
                                               "); pass --map FILE with your own naming"));
}

}  // namespace s2m::indexer
