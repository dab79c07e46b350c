#pragma once
// Pictures of an animation, drawn with OpenCV, headless: a preview video (.mp4, .avi),
// an animated GIF, a contact sheet of key frames (.png), and a reference sheet for 2D
// animators after "3A2A: A Character Animation Pipeline for 3D-Assisted 2D-Animation"
// (key frames rendered as a mannequin, edge-filtered with Canny or Sobel, redrawn with
// jittered pencil strokes on paper, laid out on an A4 page at 150 dpi).
//
// The camera is the orthographic one of the matcher (core/camera.h) at a yaw and pitch,
// so a preview at the query's angles shows the figure as it matched the sketch. It
// follows the root across the floor; the figure's standing height fills about 60% of
// the view. Left limbs are blue, right limbs red, the middle grey; the floor is a 0.5 m
// grid and the root's path is drawn on it (travelled part darker).

#include <filesystem>
#include <opencv2/core/mat.hpp>
#include <cmath>
#include <string>
#include <vector>

#include "viewer/blend.h"

namespace s2m::viewer {

enum class EdgeFilter { kCanny, kSobel };

struct RenderOptions {
  int width = 640, height = 480;          // pixels of a frame (video, GIF) or of the whole sheet
  double yaw = M_PI / 6, pitch = M_PI / 12;  // camera, radians (30 and 15 degrees)
  bool labels = true;                     // frame number and time in a corner
  std::string title;                      // printed on sheets
  EdgeFilter edges = EdgeFilter::kCanny;  // reference sheet only
  uint32_t seed = 1;                      // reference sheet: the pencil's jitter
};

// Draws frames of one animation. Forward kinematics of every frame is done once here.
class FigureRenderer {
 public:
  FigureRenderer(const Animation& animation, const RenderOptions& options);

  // Frame `frame` into `image` (resized to `size` as CV_8UC3 BGR when it is not).
  void draw(int frame, cv::Mat& image, cv::Size size) const;
  // The figure alone as solid grey body volumes on white (CV_8UC1): the "3D render"
  // that the reference sheet edge-filters. Nearer parts are darker.
  void draw_mannequin(int frame, cv::Mat& gray, cv::Size size) const;

  int frame_count() const { return static_cast<int>(positions_.size()); }

 private:
  struct View;
  View view_for(int frame, cv::Size size) const;

  const Animation& animation_;
  RenderOptions options_;
  std::vector<core::JointPositions> positions_;
  float floor_y_ = 0;
  float height_ = 1.75f;  // standing height, metres
};

// `count` frames spread evenly from the first to the last (fewer when the animation
// is shorter).
std::vector<int> key_frames(int frame_count, int count);

// Each writes `path` and returns how many frames or key frames it holds; they throw
// InputError when the file cannot be written.
int render_video(const Animation& animation, const std::filesystem::path& path, const RenderOptions& options);
int render_gif(const Animation& animation, const std::filesystem::path& path, const RenderOptions& options);
int render_contact_sheet(const Animation& animation, const std::filesystem::path& path, const RenderOptions& options,
                         int key_frame_count);
int render_reference_sheet(const Animation& animation, const std::filesystem::path& path, const RenderOptions& options,
                           int key_frame_count);

// A4 at 150 dpi, portrait: the reference sheet's default page.
inline constexpr int kA4Width150 = 1240, kA4Height150 = 1754;

}  // namespace s2m::viewer
