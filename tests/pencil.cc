#include "tests/pencil.h"

#include <algorithm>
#include <filesystem>
#include <glm/geometric.hpp>

namespace s2m::testing {

std::vector<SketchFigure> sketch_figures(const std::string& dir) {
  std::vector<std::filesystem::path> files;
  for (const auto& e : std::filesystem::directory_iterator(dir))
    if (e.path().extension() == ".json") files.push_back(e.path());
  std::sort(files.begin(), files.end());
  std::vector<SketchFigure> out;
  for (const auto& f : files) {
    const engine::Query q = engine::read_query(f.string());
    for (size_t p = 0; p < q.poses.size(); ++p) {
      if (q.poses[p].strokes.empty()) continue;
      SketchFigure fig;
      // Appended, not concatenated in one expression: GCC 12 warns falsely (-Wrestrict) there.
      fig.name = f.stem().string();
      if (q.poses.size() > 1) fig.name.append("#").append(std::to_string(p));
      fig.query.width = q.width, fig.query.height = q.height;
      fig.query.poses = {q.poses[p]};
      fig.query.poses[0].time.reset();
      for (const engine::Stroke& s : q.poses[p].strokes) fig.strokes.push_back(s.canvas_points);
      out.push_back(std::move(fig));
    }
  }
  return out;
}

double joint_error(const engine::Sketch2D& want, const engine::Sketch2D& got, double scale,
                   std::array<double, core::kJoints>* per_joint) {
  float lo = 1e30f, hi = -1e30f;
  for (int j = 0; j < core::kJoints; ++j)
    if (want.present[j]) lo = std::min(lo, want.joints[j].y), hi = std::max(hi, want.joints[j].y);
  const double height = std::max(1e-6f, hi - lo);
  auto distance = [&](int wj, int gj) {
    if (!want.present[wj] || !got.present[gj]) return -1.0;
    return glm::distance(want.joints[wj], got.joints[gj] / static_cast<float>(scale)) / height;
  };
  std::array<double, core::kJoints> d{};
  d.fill(-1);
  // Arms (shoulder, elbow, hand) and legs (hip, knee, foot) each in the better labelling.
  const std::array<std::array<int, 4>, 2> groups = {
      std::array<int, 4>{core::kLeftShoulder, core::kLeftElbow, core::kLeftHand, core::kLeftHandDummy},
      std::array<int, 4>{core::kLeftHip, core::kLeftKnee, core::kLeftFoot, -1}};
  std::array<bool, core::kJoints> done{};
  for (const auto& g : groups) {
    double straight = 0, swapped = 0;
    for (int j : g)
      if (j >= 0) {
        const int m = core::kMirror[j];
        straight += std::max(0.0, distance(j, j)) + std::max(0.0, distance(m, m));
        swapped += std::max(0.0, distance(j, m)) + std::max(0.0, distance(m, j));
      }
    for (int j : g)
      if (j >= 0) {
        const int m = core::kMirror[j];
        d[j] = straight <= swapped ? distance(j, j) : distance(j, m);
        d[m] = straight <= swapped ? distance(m, m) : distance(m, j);
        done[j] = done[m] = true;
      }
  }
  for (int j = 0; j < core::kJoints; ++j)
    if (!done[j]) d[j] = distance(j, j);
  double sum = 0;
  int n = 0;
  if (per_joint) per_joint->fill(-1);
  for (int j = 0; j < core::kJoints; ++j) {
    if (d[j] < 0 || core::kMatchWeight[j] == 0) continue;
    sum += d[j], ++n;
    if (per_joint) (*per_joint)[j] = d[j];
  }
  return n ? sum / n : 1.0;
}

}  // namespace s2m::testing
