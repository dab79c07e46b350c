// FBX, glTF and Collada through assimp (Debian's libassimp-dev): the skeleton the
// animations move becomes a RawSkeleton of BVH-like joints, each animation (take) one
// RawClip sampled at the animation's key rate.
//
// Every joint gets six channels: translation (the node's animated translation minus its
// rest translation, which is the joint's offset) and rotation (R0^-1 * R(t) as Z Y X
// angles in radians, with pre = R0, the rest rotation), so that with every channel 0 the
// raw clip is the file's rest pose and each frame is the node's animated transform.
// Nodes above the skeleton's root and the file's unit and axes (FBX: UnitScaleFactor,
// UpAxis, FrontAxis, CoordAxis in the scene's metadata) are folded into the root joint
// and metres_per_unit, so positions come out in metres with y up.

#include <assimp/config.h>
#include <assimp/scene.h>
#include <assimp/Importer.hpp>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <iterator>
#include <map>
#include <set>
#include <string>
#include <vector>

#include <glm/gtc/quaternion.hpp>
#include <glm/mat3x3.hpp>

#include "core/error.h"
#include "indexer/assimp_library.h"
#include "indexer/readers.h"
#include "indexer/text.h"

namespace s2m::indexer {

namespace {

glm::mat3 to_mat3(const aiQuaternion& q) { return glm::mat3_cast(glm::quat(q.w, q.x, q.y, q.z)); }
glm::vec3 to_vec3(const aiVector3D& v) { return {v.x, v.y, v.z}; }

// Angles (a, b, c) with m = Rz(a) * Ry(b) * Rx(c).
glm::vec3 euler_zyx(const glm::mat3& m) {
  // glm is column major: m[col][row].
  const float s = std::clamp(-m[0][2], -1.0f, 1.0f);
  const float b = std::asin(s);
  if (std::abs(s) < 0.99999f) return {std::atan2(m[0][1], m[0][0]), b, std::atan2(m[1][2], m[2][2])};
  return {std::atan2(-m[1][0], m[1][1]), b, 0.0f};  // gimbal lock: put all of the z-x turn on z
}

// A metadata value of the scene as a number, or `fallback`.
double metadata_number(const aiScene* scene, const char* key, double fallback) {
  if (!scene->mMetaData) return fallback;
  int32_t i = 0;
  if (scene->mMetaData->Get(key, i)) return i;
  double d = 0;
  if (scene->mMetaData->Get(key, d)) return d;
  float f = 0;
  if (scene->mMetaData->Get(key, f)) return f;
  return fallback;
}

std::string clip_suffix(const std::string& s) {
  std::string out;
  for (char c : s) out += (std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '.') ? c : '_';
  return out;
}

template <class Key>
int key_before(const Key* keys, unsigned n, double t) {
  // The last key at or before t (0 when t is before the first).
  int lo = 0, hi = static_cast<int>(n) - 1;
  while (lo < hi) {
    const int mid = (lo + hi + 1) / 2;
    if (keys[mid].mTime <= t)
      lo = mid;
    else
      hi = mid - 1;
  }
  return lo;
}

aiVector3D sample(const aiVectorKey* k, unsigned n, double t) {
  const int i = key_before(k, n, t);
  if (i + 1 >= static_cast<int>(n) || t <= k[i].mTime) return k[i].mValue;
  const double u = (t - k[i].mTime) / (k[i + 1].mTime - k[i].mTime);
  return k[i].mValue + static_cast<float>(u) * (k[i + 1].mValue - k[i].mValue);
}

aiQuaternion sample(const aiQuatKey* k, unsigned n, double t) {
  const int i = key_before(k, n, t);
  if (i + 1 >= static_cast<int>(n) || t <= k[i].mTime) return k[i].mValue;
  aiQuaternion out;
  aiQuaternion::Interpolate(out, k[i].mValue, k[i + 1].mValue,
                            static_cast<float>((t - k[i].mTime) / (k[i + 1].mTime - k[i].mTime)));
  return out.Normalize();
}

void collect(const aiNode* n, std::map<std::string, const aiNode*>& by_name) {
  by_name.emplace(n->mName.C_Str(), n);
  for (unsigned i = 0; i < n->mNumChildren; ++i) collect(n->mChildren[i], by_name);
}

bool below(const aiNode* n, const aiNode* ancestor) {
  for (; n; n = n->mParent)
    if (n == ancestor) return true;
  return false;
}

// An FBX take's own time span (its AnimationStack's LocalStart and LocalStop) with both
// set to 0, which assimp reads as "no span: every key": a span that misses the keys (Unity's
// HumanoidRun.fbx: frames 1-24 for keys at 89-576) would leave one key per curve. Blender
// reads the keys whatever the span says. Binary FBX: a property record's name string is
// followed by its type strings and, for a KTime, an 'L' and 8 bytes; ASCII FBX: `P:
// "LocalStart", "KTime", "Time", "",N`. Returns whether it cleared any.
bool clear_take_spans(std::string& bytes) {
  bool changed = false;
  const bool binary = bytes.rfind("Kaydara FBX Binary", 0) == 0;
  for (const std::string key : {"LocalStart", "LocalStop"}) {
    for (size_t at = bytes.find(key); at != std::string::npos; at = bytes.find(key, at + key.size())) {
      size_t k = at + key.size();
      if (binary) {
        // The name is a string record: 'S', its length, the bytes; then 3 more ("KTime",
        // "Time", "") and the value.
        if (at < 5 || bytes[at - 5] != 'S') continue;
        bool ok = true;
        for (int i = 0; i < 3 && ok; ++i) {
          if (k + 5 > bytes.size() || bytes[k] != 'S') {
            ok = false;
            break;
          }
          uint32_t n;
          std::memcpy(&n, bytes.data() + k + 1, 4);
          k += 5 + n;
        }
        if (!ok || k + 9 > bytes.size() || bytes[k] != 'L') continue;
        std::memset(bytes.data() + k + 1, 0, 8);
        changed = true;
      } else {
        const std::string tail = "\", \"KTime\", \"Time\", \"\",";
        if (at == 0 || bytes[at - 1] != '"' || bytes.compare(k, tail.size(), tail) != 0) continue;
        size_t v = k + tail.size(), e = v;
        while (e < bytes.size() && (std::isdigit(static_cast<unsigned char>(bytes[e])) || bytes[e] == '-')) ++e;
        if (e == v) continue;
        bytes.replace(v, e - v, "0");
        changed = true;
      }
    }
  }
  return changed;
}

std::vector<RawClip> read_scene(const std::filesystem::path& path) {
  const std::string file = path.string();
  Assimp::Importer importer;
  importer.SetPropertyBool(AI_CONFIG_IMPORT_FBX_PRESERVE_PIVOTS, false);  // pivots folded into the nodes and keys
  importer.SetPropertyBool(AI_CONFIG_IMPORT_FBX_READ_MATERIALS, false);
  importer.SetPropertyBool(AI_CONFIG_IMPORT_FBX_READ_TEXTURES, false);
  importer.SetPropertyBool(AI_CONFIG_IMPORT_FBX_READ_CAMERAS, false);
  importer.SetPropertyBool(AI_CONFIG_IMPORT_FBX_READ_LIGHTS, false);
  const aiScene* scene = nullptr;
  std::string fbx;
  if (lower(path.extension().string()) == ".fbx") {
    std::ifstream in(path, std::ios::binary);
    fbx.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
    if (!in.bad() && !fbx.empty()) {  // read once, from these bytes
      clear_take_spans(fbx);
      scene = importer.ReadFileFromMemory(fbx.data(), fbx.size(), 0, "fbx");
    }
  }
  if (scene == nullptr && importer.GetErrorString()[0] == '\0') scene = importer.ReadFile(file, 0);
  if (!scene || !scene->mRootNode) {
    const std::string why = importer.GetErrorString();
    throw core::InputError(file,
                           "not a readable FBX/glTF/Collada file (assimp: " + (why.empty() ? "no scene" : why) + ")");
  }
  if (scene->mNumAnimations == 0) {
    if (scene->mNumMeshes > 0)
      throw core::InputError(file, "it has " + std::to_string(scene->mNumMeshes) +
                                       (scene->mNumMeshes == 1 ? " mesh" : " meshes") +
                                       " but no animation: there is no motion to index");
    throw core::InputError(file, "it has no animation: there is no motion to index");
  }

  // The skeleton: the nodes the animations move and the bones of skinned meshes, from
  // their lowest common ancestor down (mesh nodes left out; leaf bones kept, they are
  // where end sites such as the head's top are).
  std::map<std::string, const aiNode*> by_name;
  collect(scene->mRootNode, by_name);
  std::vector<const aiNode*> moved;
  for (unsigned a = 0; a < scene->mNumAnimations; ++a)
    for (unsigned c = 0; c < scene->mAnimations[a]->mNumChannels; ++c)
      if (auto it = by_name.find(scene->mAnimations[a]->mChannels[c]->mNodeName.C_Str()); it != by_name.end())
        moved.push_back(it->second);
  for (unsigned m = 0; m < scene->mNumMeshes; ++m)
    for (unsigned b = 0; b < scene->mMeshes[m]->mNumBones; ++b)
      if (auto it = by_name.find(scene->mMeshes[m]->mBones[b]->mName.C_Str()); it != by_name.end())
        moved.push_back(it->second);
  if (moved.empty()) throw core::InputError(file, "its animations move no node of the scene: no skeleton to index");
  const aiNode* root = moved.front();
  for (const aiNode* n : moved)
    while (!below(n, root)) root = root->mParent;

  // Units and axes: FBX states them in the scene's metadata; glTF is metres and y up;
  // assimp's Collada importer applies the file's own unit and up axis to the nodes.
  const std::string ext = lower(path.extension().string());
  double metres_per_unit = 1.0;
  glm::mat3 axes(1.0f);
  if (ext == ".fbx") {
    metres_per_unit = metadata_number(scene, "UnitScaleFactor", 1.0) / 100.0;
    if (!(metres_per_unit > 0) || !std::isfinite(metres_per_unit))
      throw core::InputError(file, "UnitScaleFactor " + std::to_string(metres_per_unit * 100) + " is not a length");
    const int up = static_cast<int>(metadata_number(scene, "UpAxis", 1));
    const int front = static_cast<int>(metadata_number(scene, "FrontAxis", 2));
    const int coord = static_cast<int>(metadata_number(scene, "CoordAxis", 0));
    const float up_sign = metadata_number(scene, "UpAxisSign", 1) < 0 ? -1.0f : 1.0f;
    const float front_sign = metadata_number(scene, "FrontAxisSign", 1) < 0 ? -1.0f : 1.0f;
    const float coord_sign = metadata_number(scene, "CoordAxisSign", 1) < 0 ? -1.0f : 1.0f;
    if (std::set<int>{up, front, coord} != std::set<int>{0, 1, 2})
      throw core::InputError(file, "UpAxis, FrontAxis and CoordAxis (" + std::to_string(up) + ", " +
                                       std::to_string(front) + ", " + std::to_string(coord) +
                                       ") do not name three different axes");
    // Rows: our x is the file's coord axis, y its up axis, z its front axis.
    glm::mat3 rows(0.0f);
    rows[coord][0] = coord_sign;
    rows[up][1] = up_sign;
    rows[front][2] = front_sign;
    if (glm::determinant(rows) < 0) rows[coord][0] = -coord_sign;  // a left-handed system: mirror x
    axes = rows;
  }
  // The nodes above the skeleton: their transform goes into the root joint.
  aiMatrix4x4 above;
  for (const aiNode* n = root->mParent; n; n = n->mParent) above = n->mTransformation * above;
  aiVector3D above_scale, above_position;
  aiQuaternion above_rotation;
  above.Decompose(above_scale, above_rotation, above_position);
  const float k = (std::abs(above_scale.x) + std::abs(above_scale.y) + std::abs(above_scale.z)) / 3.0f;
  if (!(k > 0) || std::abs(above_scale.x - k) > 1e-3f * k || std::abs(above_scale.y - k) > 1e-3f * k ||
      std::abs(above_scale.z - k) > 1e-3f * k)
    throw core::InputError(file, "the nodes above the skeleton's root " + std::string(root->mName.C_Str()) +
                                     " scale it unevenly; only a uniform scale is supported");
  const glm::mat3 q_above = axes * to_mat3(above_rotation);
  const glm::vec3 c_above = axes * to_vec3(above_position) / k;  // in the skeleton's units

  // The root node may scale the skeleton (Blender's armature object: 100 in a file in
  // centimetres): its uniform scale goes into the unit too, its own translation not.
  aiVector3D root_scale, root_position;
  aiQuaternion root_rotation;
  root->mTransformation.Decompose(root_scale, root_rotation, root_position);
  const float rs = (std::abs(root_scale.x) + std::abs(root_scale.y) + std::abs(root_scale.z)) / 3.0f;
  if (!(rs > 0) || std::abs(root_scale.x - rs) > 1e-3f * rs || std::abs(root_scale.y - rs) > 1e-3f * rs ||
      std::abs(root_scale.z - rs) > 1e-3f * rs)
    throw core::InputError(file, "the skeleton's root " + std::string(root->mName.C_Str()) +
                                     " is scaled unevenly; only a uniform scale is supported");

  RawSkeleton sk;
  sk.degrees = false;
  sk.units_known = true;
  sk.metres_per_unit = metres_per_unit * k * rs;
  std::vector<const aiNode*> nodes;
  std::vector<glm::mat3> rest_rotation;
  std::vector<glm::vec3> rest_translation;
  // A node below the root may have a constant uniform scale (an XSI rig's face bones at
  // 0.1): it scales every translation below it, which is baked into their offsets and
  // keys (`scale_above`: the product of the scales above each joint, root excluded).
  std::vector<float> scale_above, own_scale;
  // Depth first, parents before children, as RawSkeleton wants.
  std::vector<std::pair<const aiNode*, int>> stack = {{root, -1}};
  while (!stack.empty()) {
    const auto [n, parent] = stack.back();
    stack.pop_back();
    if (n->mNumMeshes > 0) continue;
    const int index = static_cast<int>(sk.joints.size());
    RawJoint j;
    j.name = n->mName.C_Str();
    j.parent = parent;
    aiVector3D s, t;
    aiQuaternion r;
    n->mTransformation.Decompose(s, r, t);
    glm::mat3 r0 = to_mat3(r);
    glm::vec3 t0 = to_vec3(t);
    float own = 1.0f;
    const float above_me =
        parent < 0 ? 1.0f : scale_above[static_cast<size_t>(parent)] * own_scale[static_cast<size_t>(parent)];
    if (parent < 0) {
      r0 = q_above * r0, t0 = (c_above + q_above * t0) / rs;
    } else if (std::abs(s.x - 1) > 1e-3f || std::abs(s.y - 1) > 1e-3f || std::abs(s.z - 1) > 1e-3f) {
      own = (s.x + s.y + s.z) / 3.0f;
      // A node's scale moves only what lies below it: on a node without children (a face
      // rig's teeth) any scale is harmless, and none is baked.
      bool has_children = false;
      for (unsigned c = 0; c < n->mNumChildren; ++c) has_children = has_children || n->mChildren[c]->mNumMeshes == 0;
      if (!has_children) own = 1.0f;
      if (has_children && (!(own > 0) || std::abs(s.x - own) > 1e-3f * own || std::abs(s.y - own) > 1e-3f * own ||
                           std::abs(s.z - own) > 1e-3f * own))
        throw core::InputError(file, "skeleton node " + j.name + " is scaled unevenly (" + std::to_string(s.x) + ", " +
                                         std::to_string(s.y) + ", " + std::to_string(s.z) +
                                         "); only a uniform scale is supported");
    }
    t0 *= above_me;
    scale_above.push_back(above_me);
    own_scale.push_back(own);
    j.offset = t0;
    j.pre = r0;
    j.first_channel = sk.channel_count;
    j.channel_count = 6;
    j.translation_slot = {0, 1, 2};
    j.rotations = {{2, 3}, {1, 4}, {0, 5}};
    sk.channel_count += 6;
    sk.joints.push_back(j);
    nodes.push_back(n);
    rest_rotation.push_back(r0);
    rest_translation.push_back(t0);
    for (unsigned i = n->mNumChildren; i-- > 0;) stack.push_back({n->mChildren[i], index});
  }
  if (sk.joints.size() > 100000) throw core::InputError(file, "more than 100000 skeleton nodes");
  // The joints by node name (a channel names its node; nodes of one name: every one).
  std::multimap<std::string, size_t> joint_of_node;
  for (size_t i = 0; i < nodes.size(); ++i) joint_of_node.emplace(nodes[i]->mName.C_Str(), i);
  // A scale that changes over a take cannot be baked: refused, naming the node.
  for (unsigned a = 0; a < scene->mNumAnimations; ++a)
    for (unsigned c = 0; c < scene->mAnimations[a]->mNumChannels; ++c) {
      const aiNodeAnim* ch = scene->mAnimations[a]->mChannels[c];
      const auto [first, last] = joint_of_node.equal_range(ch->mNodeName.C_Str());
      for (auto it = first; it != last; ++it) {
        const size_t i = it->second;
        if (i == 0) continue;
        bool has_children = false;  // as above: a childless node's scale moves nothing
        for (unsigned m = 0; m < nodes[i]->mNumChildren; ++m)
          has_children = has_children || nodes[i]->mChildren[m]->mNumMeshes == 0;
        if (!has_children) continue;
        for (unsigned k = 0; k < ch->mNumScalingKeys; ++k) {
          const aiVector3D& v = ch->mScalingKeys[k].mValue;
          const float o = own_scale[i];
          if (std::abs(v.x - o) > 1e-3f * o || std::abs(v.y - o) > 1e-3f * o || std::abs(v.z - o) > 1e-3f * o)
            throw core::InputError(file, "skeleton node " + sk.joints[i].name + " is scaled to (" +
                                             std::to_string(v.x) + ", " + std::to_string(v.y) + ", " +
                                             std::to_string(v.z) + ") in animation \"" +
                                             scene->mAnimations[a]->mName.C_Str() +
                                             "\"; only a constant scale below the root is supported");
        }
      }
    }

  std::vector<RawClip> clips;
  const std::string stem = path.stem().string();
  for (unsigned a = 0; a < scene->mNumAnimations; ++a) {
    const aiAnimation* anim = scene->mAnimations[a];
    const std::string take = anim->mName.length ? anim->mName.C_Str() : "take " + std::to_string(a + 1);
    std::vector<const aiNodeAnim*> channel(nodes.size(), nullptr);
    // The frame step is the smallest spacing of the channels' keys that is at least half
    // their median: keys twice at nearly one time (Mixamo's hips in three.js's mixamo.fbx:
    // 999 keys over 505 ticks, some 1e-7 apart) must not make a millionfold frame rate.
    double t0 = INFINITY, t1 = -INFINITY, step = INFINITY;
    std::vector<double> spacing;
    for (unsigned c = 0; c < anim->mNumChannels; ++c) {
      const aiNodeAnim* ch = anim->mChannels[c];
      const auto [first, last] = joint_of_node.equal_range(ch->mNodeName.C_Str());
      for (auto it = first; it != last; ++it) channel[it->second] = ch;
      auto times = [&](const auto* keys, unsigned n) {
        for (unsigned i = 0; i < n; ++i) {
          t0 = std::min(t0, keys[i].mTime), t1 = std::max(t1, keys[i].mTime);
          if (i > 0 && keys[i].mTime > keys[i - 1].mTime) spacing.push_back(keys[i].mTime - keys[i - 1].mTime);
        }
      };
      times(ch->mPositionKeys, ch->mNumPositionKeys);
      times(ch->mRotationKeys, ch->mNumRotationKeys);
    }
    if (!std::isfinite(t0)) throw core::InputError(file, "animation \"" + take + "\" has no position or rotation keys");
    if (!spacing.empty()) {
      std::nth_element(spacing.begin(), spacing.begin() + static_cast<std::ptrdiff_t>(spacing.size() / 2),
                       spacing.end());
      const double median = spacing[spacing.size() / 2];
      for (double d : spacing)  // the smallest spacing that is no near-duplicate key
        if (d >= 0.5 * median) step = std::min(step, d);
    }
    const double tps = anim->mTicksPerSecond > 0 ? anim->mTicksPerSecond : 25.0;
    if (!std::isfinite(step)) step = tps / 30.0;  // a single pose: one frame
    RawClip clip;
    clip.name = scene->mNumAnimations == 1 ? stem : stem + "_" + clip_suffix(take);
    clip.source = file;
    clip.skeleton_source = file;
    clip.fps = tps / step;
    if (const double r = std::round(clip.fps); r > 0 && std::abs(clip.fps - r) < 1e-3 * r) clip.fps = r;
    const double span = (t1 - t0) / step;
    if (!(clip.fps > 0) || !std::isfinite(clip.fps) || span > 1e7)
      throw core::InputError(file, "animation \"" + take + "\": keys " + std::to_string(step) + " ticks apart at " +
                                       std::to_string(tps) + " ticks/s do not make a usable frame rate");
    clip.frame_count = static_cast<int>(std::floor(span + 1e-6)) + 1;
    clip.skeleton = sk;
    clip.values.resize(static_cast<size_t>(clip.frame_count) * static_cast<size_t>(sk.channel_count), 0.0f);
    for (int f = 0; f < clip.frame_count; ++f) {
      const double t = t0 + f * step;
      float* v = clip.values.data() + static_cast<size_t>(f) * static_cast<size_t>(sk.channel_count);
      for (size_t i = 0; i < nodes.size(); ++i, v += 6) {
        const aiNodeAnim* ch = channel[i];
        if (!ch) continue;
        const RawJoint& j = sk.joints[i];
        glm::vec3 tr = j.offset;
        glm::mat3 rot = rest_rotation[i];
        if (ch->mNumPositionKeys > 0) tr = scale_above[i] * to_vec3(sample(ch->mPositionKeys, ch->mNumPositionKeys, t));
        if (ch->mNumRotationKeys > 0) rot = to_mat3(sample(ch->mRotationKeys, ch->mNumRotationKeys, t));
        if (j.parent < 0) {
          if (ch->mNumPositionKeys > 0) tr = (c_above + q_above * tr) / rs;
          if (ch->mNumRotationKeys > 0) rot = q_above * rot;
        }
        const glm::vec3 d = tr - j.offset;
        const glm::vec3 e = euler_zyx(glm::transpose(rest_rotation[i]) * rot);
        for (int c = 0; c < 3; ++c) v[c] = d[c], v[3 + c] = e[c];
        for (int c = 0; c < 6; ++c)
          if (!std::isfinite(v[c]))
            throw core::InputError(file, "animation \"" + take + "\": node " + j.name +
                                             " has a value that is not "
                                             "finite at frame " +
                                             std::to_string(f + 1));
      }
    }
    clips.push_back(std::move(clip));
  }
  return clips;
}

}  // namespace
}  // namespace s2m::indexer

// libs2m_assimp.so's entry point (indexer/assimp_library.h).
extern "C" const void* s2m_assimp_functions() {
  static const s2m::indexer::AssimpFunctions table{&s2m::indexer::read_scene};
  return &table;
}
