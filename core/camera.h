#pragma once
// The orthographic camera every part uses to look at the standard skeleton: the one the
// matcher searches (engine/match/pose_math.h uses it; shaders/match_common.glsl and the page's
// cameraAxes in web/app.js mirror it) and the one the viewer renders with, so that a
// preview shows the figure as the query matched it. Angles are radians here and
// everywhere inside; degrees appear only in JSON and text.

#include <cmath>
#include <glm/geometric.hpp>
#include <glm/vec3.hpp>

namespace s2m::core {

// Screen axes at yaw / pitch (radians): a world point P lands at (dot(ex, P), dot(ey, P)),
// y up. Yaw turns the camera about the vertical axis; pitch > 0 looks down from above
// the horizon. (ex, ey, ex x ey) is right-handed, so the picture is never mirrored;
// ex x ey points from the figure towards the camera.
struct CameraAxes {
  glm::vec3 ex, ey;
  glm::vec3 toward_camera() const { return glm::cross(ex, ey); }
};

inline CameraAxes camera_axes(float yaw, float pitch) {
  const float cy = std::cos(yaw), sy = std::sin(yaw), cp = std::cos(pitch), sp = std::sin(pitch);
  return {glm::vec3(cy, 0.0f, sy), glm::vec3(sp * sy, cp, -sp * cy)};
}

}  // namespace s2m::core
