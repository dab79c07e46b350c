#include "viewer/render.h"

#include <fcntl.h>
#include <gif_lib.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <random>

#include "core/camera.h"
#include "core/error.h"
#include "core/pose.h"
#include "viewer/render_library.h"

namespace s2m::viewer {

using core::kJoints;

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr int kShift = 4;  // sub-pixel bits for OpenCV drawing: smooth motion of anti-aliased lines
constexpr float kOne = 1 << kShift;

cv::Point fixed(const cv::Point2f& p) { return {cvRound(p.x * kOne), cvRound(p.y * kOne)}; }

enum class Side { kMiddle, kLeft, kRight };

Side side_of(int j) {
  const std::string_view n = core::kJointName[j];
  if (n.starts_with("left_")) return Side::kLeft;
  if (n.starts_with("right_")) return Side::kRight;
  return Side::kMiddle;
}

// Half-thickness of each joint's bone (from its parent), metres: {preview capsule,
// reference-sheet mannequin volume}.
constexpr std::array<std::array<float, 2>, kJoints> kBoneRadius = {{
    {0.03f, 0.03f},                      // pelvis (no bone)
    {0.05f, 0.095f},  {0.05f, 0.095f},   // hips
    {0.055f, 0.11f},  {0.055f, 0.12f},   // lower, upper spine
    {0.05f, 0.115f},                     // collar
    {0.045f, 0.075f}, {0.045f, 0.075f},  // thighs (to the knees)
    {0.038f, 0.055f}, {0.038f, 0.055f},  // shins (to the feet)
    {0.03f, 0.05f},   {0.03f, 0.05f},    // neck
    {0.03f, 0.03f},                      // head (drawn as a disc)
    {0.035f, 0.065f}, {0.035f, 0.065f},  // clavicles (to the shoulders)
    {0.035f, 0.052f}, {0.035f, 0.052f},  // upper arms (to the elbows)
    {0.03f, 0.042f},  {0.03f, 0.042f},   // forearms (to the wrists)
    {0.026f, 0.04f},  {0.026f, 0.04f},   // hands
}};

float bone_radius(int j, bool mannequin) { return kBoneRadius[static_cast<size_t>(j)][mannequin ? 1 : 0]; }

cv::Scalar side_colour(Side s) {
  switch (s) {
    case Side::kLeft: return {205, 120, 45};  // BGR: blue
    case Side::kRight: return {50, 70, 215};  // red
    case Side::kMiddle: break;
  }
  return {95, 95, 100};
}

cv::Scalar mix(const cv::Scalar& a, const cv::Scalar& b, double t) { return a * (1 - t) + b * t; }

const cv::Scalar kBackground(248, 247, 244);
const cv::Scalar kFloor(234, 233, 228);
const cv::Scalar kGrid(208, 207, 200);
const cv::Scalar kShadow(214, 213, 207);
const cv::Scalar kTrailAhead(175, 205, 175);
const cv::Scalar kTrailDone(60, 140, 60);
const cv::Scalar kText(60, 60, 60);

// Where the floor under the root lands, as a fraction of the picture's height. The
// floor takes less of the picture the flatter the camera looks (from the horizon it is
// a line), so the figure can stand lower.
float ground_row(double pitch) {
  const float flat = 1.0f - std::min(1.0f, std::abs(std::sin(static_cast<float>(pitch))) / 0.26f);
  return 0.82f + 0.1f * flat;
}

std::string seconds_text(double s) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.2f s", s);
  return buf;
}

// What plays at output time t: a range's label, or the seam between two.
std::string segment_label(const Animation& a, double t) {
  for (const Seam& s : a.seams) {
    if (t < s.start - 1e-9 || t > s.end + 1e-9 || s.kind == SeamKind::kCut) continue;
    const char* what = s.kind == SeamKind::kTransition ? "transition" : "interpolation";
    return std::string(what) + " " + std::to_string(s.from + 1) + " > " + std::to_string(s.to + 1);
  }
  for (size_t i = a.ranges.size(); i-- > 0;)
    if (t >= a.ranges[i].start - 1e-9) return std::to_string(i + 1) + ": " + a.ranges[i].label;
  return a.ranges.empty() ? std::string() : "1: " + a.ranges.front().label;
}

void check_written(bool ok, const std::filesystem::path& path, const std::string& what) {
  if (!ok) throw core::InputError(path.string(), "cannot write the " + what + " (is the folder there and writable?)");
}

}  // namespace

struct FigureRenderer::View {
  core::CameraAxes axes;
  glm::vec3 toward;  // unit vector from the figure to the camera
  float scale = 1;   // pixels per metre
  glm::vec3 ground;  // floor point under the root: lands at `origin`
  cv::Point2f origin;

  cv::Point2f project(const glm::vec3& p) const {
    const glm::vec3 d = p - ground;
    return {origin.x + scale * glm::dot(axes.ex, d), origin.y - scale * glm::dot(axes.ey, d)};
  }
  float depth(const glm::vec3& p) const { return glm::dot(toward, p); }
};

FigureRenderer::FigureRenderer(const Animation& animation, const RenderOptions& options)
    : animation_(animation), options_(options) {
  const int n = animation.frame_count();
  positions_.resize(static_cast<size_t>(n));
  float lowest = 1e30f;
  for (int f = 0; f < n; ++f) {
    positions_[static_cast<size_t>(f)] = animation.positions(f);
    const auto& p = positions_[static_cast<size_t>(f)];
    lowest = std::min({lowest, p[core::kLeftFoot].y, p[core::kRightFoot].y});
  }
  // Standing height from the rest pose: top of the head to the ankles, plus the ankle.
  std::array<glm::quat, kJoints> rest;
  rest.fill(glm::quat(1, 0, 0, 0));
  core::JointPositions p;
  core::forward_kinematics(animation.rest_offsets, rest, glm::vec3(0.0f), p);
  float lo = 0, hi = 0;
  for (const glm::vec3& x : p) lo = std::min(lo, x.y), hi = std::max(hi, x.y);
  const float ankle = 0.045f * (hi - lo);
  height_ = std::max(0.2f, (hi - lo) + ankle);
  floor_y_ = n > 0 ? lowest - ankle : 0.0f;
}

FigureRenderer::View FigureRenderer::view_for(int frame, cv::Size size) const {
  View v;
  v.axes = core::camera_axes(static_cast<float>(options_.yaw), static_cast<float>(options_.pitch));
  v.toward = glm::normalize(v.axes.toward_camera());
  v.scale = std::min(0.6f * size.height / height_, 1.2f * size.width / height_);
  const glm::vec3& root = positions_[static_cast<size_t>(frame)][core::kPelvis];
  v.ground = glm::vec3(root.x, floor_y_, root.z);
  v.origin = cv::Point2f(0.5f * size.width, ground_row(options_.pitch) * size.height);
  return v;
}

void FigureRenderer::draw(int frame, cv::Mat& image, cv::Size size) const {
  if (image.size() != size || image.type() != CV_8UC3) image.create(size, CV_8UC3);
  image.setTo(kBackground);
  const View v = view_for(frame, size);
  const auto& pos = positions_[static_cast<size_t>(frame)];

  // Floor: a square of 0.5 m cells around the ground point, snapped to the world grid
  // so it slides under a moving figure.
  const float cell = 0.5f, reach = 4.0f;
  const float gx = std::round(v.ground.x / cell) * cell, gz = std::round(v.ground.z / cell) * cell;
  auto floor_point = [&](float x, float z) { return fixed(v.project(glm::vec3(x, floor_y_, z))); };
  const std::vector<cv::Point> quad = {floor_point(gx - reach, gz - reach), floor_point(gx + reach, gz - reach),
                                       floor_point(gx + reach, gz + reach), floor_point(gx - reach, gz + reach)};
  cv::fillConvexPoly(image, quad, kFloor, cv::LINE_AA, kShift);
  for (float d = -reach; d <= reach + 1e-3f; d += cell) {
    cv::line(image, floor_point(gx + d, gz - reach), floor_point(gx + d, gz + reach), kGrid, 1, cv::LINE_AA, kShift);
    cv::line(image, floor_point(gx - reach, gz + d), floor_point(gx + reach, gz + d), kGrid, 1, cv::LINE_AA, kShift);
  }
  // Shadow: a disc on the floor under the root.
  {
    std::vector<cv::Point> disc;
    for (int k = 0; k < 24; ++k) {
      const float a = static_cast<float>(2 * kPi * k / 24);
      disc.push_back(floor_point(v.ground.x + 0.28f * std::cos(a), v.ground.z + 0.28f * std::sin(a)));
    }
    cv::fillConvexPoly(image, disc, kShadow, cv::LINE_AA, kShift);
  }
  // The root's path on the floor: all of it faint, the part already travelled darker.
  {
    std::vector<cv::Point> path;
    path.reserve(positions_.size());
    for (const auto& p : positions_) path.push_back(floor_point(p[core::kPelvis].x, p[core::kPelvis].z));
    const int thin = std::max(1, size.height / 400), thick = std::max(2, size.height / 200);
    cv::polylines(image, path, false, kTrailAhead, thin, cv::LINE_AA, kShift);
    const std::vector<cv::Point> done(path.begin(), path.begin() + frame + 1);
    if (done.size() > 1) cv::polylines(image, done, false, kTrailDone, thick, cv::LINE_AA, kShift);
  }

  // Bones as capsules (thick anti-aliased lines have round caps), far ones first.
  struct Item {
    float depth;
    int joint;  // the bone from kParent[joint] to joint; kPelvis stands for the head
  };
  std::array<Item, kJoints> items;
  int count = 0;
  for (int j = 1; j < kJoints; ++j) {
    if (j == core::kHead) continue;
    items[static_cast<size_t>(count++)] = {v.depth(0.5f * (pos[j] + pos[core::kParent[j]])), j};
  }
  const glm::vec3 head_centre = pos[core::kUpperNeck] + 0.55f * (pos[core::kHead] - pos[core::kUpperNeck]);
  const float head_radius = 0.55f * glm::length(animation_.rest_offsets[core::kHead]);
  items[static_cast<size_t>(count++)] = {v.depth(head_centre), core::kPelvis};
  std::sort(items.begin(), items.begin() + count, [](const Item& a, const Item& b) { return a.depth < b.depth; });
  float dmin = items[0].depth, dmax = items[static_cast<size_t>(count - 1)].depth;
  const float drange = std::max(1e-3f, dmax - dmin);
  for (int i = 0; i < count; ++i) {
    const Item& it = items[static_cast<size_t>(i)];
    // Farther parts fade a little towards the background: depth at a glance.
    const double fade = 0.35 * (1.0 - (it.depth - dmin) / drange);
    if (it.joint == core::kPelvis) {
      const cv::Scalar fill = mix(side_colour(Side::kMiddle), kBackground, fade);
      const int r = std::max(3, cvRound(head_radius * v.scale * kOne));
      cv::circle(image, fixed(v.project(head_centre)), r, mix(fill, cv::Scalar(0, 0, 0), 0.35), -1, cv::LINE_AA,
                 kShift);
      cv::circle(image, fixed(v.project(head_centre)), std::max(2, r - cvRound(2 * kOne)), fill, -1, cv::LINE_AA,
                 kShift);
      continue;
    }
    const int j = it.joint;
    const cv::Scalar fill = mix(side_colour(side_of(j)), kBackground, fade);
    const cv::Scalar edge = mix(fill, cv::Scalar(0, 0, 0), 0.35);
    const int thickness = std::max(2, cvRound(2 * bone_radius(j, false) * v.scale));
    const cv::Point a = fixed(v.project(pos[core::kParent[j]])), b = fixed(v.project(pos[j]));
    cv::line(image, a, b, edge, thickness + 2, cv::LINE_AA, kShift);
    cv::line(image, a, b, fill, thickness, cv::LINE_AA, kShift);
    const int jr = std::max(cvRound(1.5 * kOne), cvRound(0.3 * thickness * kOne));
    cv::circle(image, b, jr, mix(fill, cv::Scalar(255, 255, 255), 0.55), -1, cv::LINE_AA, kShift);
  }

  if (options_.labels) {
    const double fs = std::max(0.35, size.height / 1100.0);
    const int th = size.height > 700 ? 2 : 1;
    const int line = cvRound(22 * fs / 0.45);
    const double t = frame / animation_.fps;
    const std::string top =
        "frame " + std::to_string(frame) + "/" + std::to_string(frame_count() - 1) + "  " + seconds_text(t);
    cv::putText(image, top, {10, line}, cv::FONT_HERSHEY_SIMPLEX, fs, kText, th, cv::LINE_AA);
    cv::putText(image, segment_label(animation_, t), {10, 2 * line}, cv::FONT_HERSHEY_SIMPLEX, fs, kText, th,
                cv::LINE_AA);
    // The legend, top right: which colour is which side.
    int base = 0;
    const int w_left = cv::getTextSize("left", cv::FONT_HERSHEY_SIMPLEX, fs, th, &base).width;
    const int w_right = cv::getTextSize("right", cv::FONT_HERSHEY_SIMPLEX, fs, th, &base).width;
    const int x_right = size.width - 10 - w_right, x_left = x_right - cvRound(12 * fs / 0.45) - w_left;
    cv::putText(image, "left", {x_left, line}, cv::FONT_HERSHEY_SIMPLEX, fs, side_colour(Side::kLeft), th, cv::LINE_AA);
    cv::putText(image, "right", {x_right, line}, cv::FONT_HERSHEY_SIMPLEX, fs, side_colour(Side::kRight), th,
                cv::LINE_AA);
  }
}

void FigureRenderer::draw_mannequin(int frame, cv::Mat& gray, cv::Size size) const {
  if (gray.size() != size || gray.type() != CV_8UC1) gray.create(size, CV_8UC1);
  gray.setTo(255);
  const View v = view_for(frame, size);
  const auto& pos = positions_[static_cast<size_t>(frame)];
  struct Item {
    float depth;
    int joint;
  };
  std::vector<Item> items;
  for (int j = 1; j < kJoints; ++j)
    if (j != core::kHead) items.push_back({v.depth(0.5f * (pos[j] + pos[core::kParent[j]])), j});
  const glm::vec3 head_centre = pos[core::kUpperNeck] + 0.5f * (pos[core::kHead] - pos[core::kUpperNeck]);
  items.push_back({v.depth(head_centre), core::kPelvis});
  std::sort(items.begin(), items.end(), [](const Item& a, const Item& b) { return a.depth < b.depth; });
  const float dmin = items.front().depth, drange = std::max(1e-3f, items.back().depth - dmin);
  for (size_t i = 0; i < items.size(); ++i) {
    // Each part its own grey (near dark, far light), so the edge filter finds the
    // outline of a limb in front of the body as well as the silhouette.
    const double g = 185 - 95 * (items[i].depth - dmin) / drange + (i % 2 ? 8 : -8);
    if (items[i].joint == core::kPelvis) {
      const float r = 0.62f * glm::length(animation_.rest_offsets[core::kHead]);
      cv::circle(gray, fixed(v.project(head_centre)), cvRound(r * v.scale * kOne), cv::Scalar(g), -1, cv::LINE_AA,
                 kShift);
      continue;
    }
    const int j = items[i].joint;
    const int thickness = std::max(2, cvRound(2 * bone_radius(j, true) * v.scale));
    cv::line(gray, fixed(v.project(pos[core::kParent[j]])), fixed(v.project(pos[j])), cv::Scalar(g), thickness,
             cv::LINE_AA, kShift);
  }
}

std::vector<int> key_frames(int frame_count, int count) {
  std::vector<int> out;
  if (frame_count <= 0 || count <= 0) return out;
  count = std::min(count, frame_count);
  for (int k = 0; k < count; ++k)
    out.push_back(count == 1 ? 0
                             : static_cast<int>(std::lround(static_cast<double>(k) * (frame_count - 1) / (count - 1))));
  return out;
}

int render_video(const Animation& animation, const std::filesystem::path& path, const RenderOptions& options) {
  const std::string ext = path.extension().string();
  // mp4v (MPEG-4 part 2) is what Debian's OpenCV + FFmpeg encode without extra codecs.
  const int fourcc =
      ext == ".avi" ? cv::VideoWriter::fourcc('M', 'J', 'P', 'G') : cv::VideoWriter::fourcc('m', 'p', '4', 'v');
  const cv::Size size(options.width, options.height);
  cv::VideoWriter writer(path.string(), cv::CAP_FFMPEG, fourcc, animation.fps, size, true);
  if (!writer.isOpened())
    throw core::InputError(path.string(), "cannot open a video writer for it (OpenCV's FFmpeg backend, " +
                                              std::string(ext == ".avi" ? "MJPG" : "mp4v") +
                                              "): is the folder there and writable?");
  const FigureRenderer r(animation, options);
  cv::Mat frame;
  for (int f = 0; f < r.frame_count(); ++f) {
    r.draw(f, frame, size);
    writer.write(frame);
  }
  writer.release();
  return r.frame_count();
}

namespace {

// The GIF's one palette: a 6 x 6 x 6 colour cube and 40 more greys. The previews are flat
// colours, greys and their anti-aliased edges, which this holds without dithering.
struct GifPalette {
  std::array<GifColorType, 256> colours;
  std::vector<uint8_t> lut;  // [(r >> 3) * 1024 + (g >> 3) * 32 + (b >> 3)] -> index

  GifPalette() : lut(32 * 32 * 32) {
    int n = 0;
    for (int r = 0; r < 6; ++r)
      for (int g = 0; g < 6; ++g)
        for (int b = 0; b < 6; ++b)
          colours[static_cast<size_t>(n++)] = {static_cast<GifByteType>(r * 51), static_cast<GifByteType>(g * 51),
                                               static_cast<GifByteType>(b * 51)};
    for (int k = 0; n < 256; ++k) {
      const auto v = static_cast<GifByteType>(3 + k * 252 / 39);
      colours[static_cast<size_t>(n++)] = {v, v, v};
    }
    for (int r = 0; r < 32; ++r)
      for (int g = 0; g < 32; ++g)
        for (int b = 0; b < 32; ++b) {
          const int cr = r * 8 + 4, cg = g * 8 + 4, cb = b * 8 + 4;
          int best = 0, best_d = 1 << 30;
          for (int i = 0; i < 256; ++i) {
            const int dr = cr - colours[static_cast<size_t>(i)].Red, dg = cg - colours[static_cast<size_t>(i)].Green,
                      db = cb - colours[static_cast<size_t>(i)].Blue;
            const int d = 3 * dr * dr + 4 * dg * dg + 2 * db * db;
            if (d < best_d) best_d = d, best = i;
          }
          lut[static_cast<size_t>(r * 1024 + g * 32 + b)] = static_cast<uint8_t>(best);
        }
  }
  uint8_t index(const cv::Vec3b& bgr) const {
    return lut[static_cast<size_t>((bgr[2] >> 3) * 1024 + (bgr[1] >> 3) * 32 + (bgr[0] >> 3))];
  }
};

class GifWriter {
 public:
  GifWriter(const std::filesystem::path& path, cv::Size size) : path_(path), size_(size) {
    int err = 0;
    // Opened here rather than by EGifOpenFileName, which creates files readable by their
    // owner only.
    const int fd = ::open(path.string().c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0666);
    if (fd < 0) throw core::InputError(path.string(), "cannot write the GIF (is the folder there and writable?)");
    gif_ = EGifOpenFileHandle(fd, &err);
    if (!gif_) {
      ::close(fd);
      throw core::InputError(path.string(), std::string("cannot write the GIF: ") + GifErrorString(err));
    }
    EGifSetGifVersion(gif_, true);
    ColorMapObject* map = GifMakeMapObject(256, palette().colours.data());
    const bool ok = map && EGifPutScreenDesc(gif_, size.width, size.height, 8, 0, map) == GIF_OK;
    GifFreeMapObject(map);
    // NETSCAPE2.0 application extension: loop for ever.
    static const GifByteType kApp[] = "NETSCAPE2.0";
    static const GifByteType kLoop[] = {1, 0, 0};
    check(ok && EGifPutExtensionLeader(gif_, APPLICATION_EXT_FUNC_CODE) == GIF_OK &&
          EGifPutExtensionBlock(gif_, 11, kApp) == GIF_OK && EGifPutExtensionBlock(gif_, 3, kLoop) == GIF_OK &&
          EGifPutExtensionTrailer(gif_) == GIF_OK);
    row_.resize(static_cast<size_t>(size.width));
  }
  ~GifWriter() {
    if (gif_) {
      int err = 0;
      EGifCloseFile(gif_, &err);
    }
  }

  // One frame shown for `delay_cs` hundredths of a second.
  void add(const cv::Mat& bgr, int delay_cs) {
    GraphicsControlBlock gcb{};
    gcb.DisposalMode = DISPOSE_DO_NOT;
    gcb.UserInputFlag = false;
    gcb.DelayTime = delay_cs;
    gcb.TransparentColor = NO_TRANSPARENT_COLOR;
    GifByteType ext[4];
    EGifGCBToExtension(&gcb, ext);
    check(EGifPutExtension(gif_, GRAPHICS_EXT_FUNC_CODE, 4, ext) == GIF_OK &&
          EGifPutImageDesc(gif_, 0, 0, size_.width, size_.height, false, nullptr) == GIF_OK);
    const GifPalette& pal = palette();
    for (int y = 0; y < size_.height; ++y) {
      const cv::Vec3b* src = bgr.ptr<cv::Vec3b>(y);
      for (int x = 0; x < size_.width; ++x) row_[static_cast<size_t>(x)] = pal.index(src[x]);
      check(EGifPutLine(gif_, row_.data(), size_.width) == GIF_OK);
    }
  }

  void close() {
    int err = 0;
    const int r = EGifCloseFile(gif_, &err);
    gif_ = nullptr;
    if (r != GIF_OK)
      throw core::InputError(path_.string(), std::string("writing the GIF failed: ") + GifErrorString(err));
  }

 private:
  static const GifPalette& palette() {
    static const GifPalette p;
    return p;
  }
  void check(bool ok) {
    if (!ok)
      throw core::InputError(path_.string(), std::string("writing the GIF failed: ") + GifErrorString(gif_->Error));
  }

  std::filesystem::path path_;
  cv::Size size_;
  GifFileType* gif_ = nullptr;
  std::vector<GifPixelType> row_;
};

// Grid of `n` tiles filling `area` whose tiles are nearest to `aspect` (width / height).
cv::Size tile_grid(int n, cv::Size area, double aspect) {
  int best_cols = 1;
  double best = -1;
  for (int cols = 1; cols <= n; ++cols) {
    const int rows = (n + cols - 1) / cols;
    const double w = static_cast<double>(area.width) / cols, h = static_cast<double>(area.height) / rows;
    const double fit = std::min(w / aspect, h);  // height of the largest tile of that aspect that fits
    if (fit > best) best = fit, best_cols = cols;
  }
  return {best_cols, (n + best_cols - 1) / best_cols};
}

}  // namespace

int render_gif(const Animation& animation, const std::filesystem::path& path, const RenderOptions& options) {
  const cv::Size size(options.width, options.height);
  const FigureRenderer r(animation, options);
  GifWriter gif(path, size);
  cv::Mat frame;
  // GIF delays are whole hundredths of a second: carry the rounding so the total is right.
  double shown = 0;
  for (int f = 0; f < r.frame_count(); ++f) {
    r.draw(f, frame, size);
    const double due = (f + 1) * 100.0 / animation.fps;
    const int delay = std::max(1, static_cast<int>(std::lround(due - shown)));
    shown += delay;
    gif.add(frame, delay);
  }
  gif.close();
  return r.frame_count();
}

int render_contact_sheet(const Animation& animation, const std::filesystem::path& path, const RenderOptions& options,
                         int key_frame_count) {
  const cv::Size sheet_size(options.width, options.height);
  const std::vector<int> frames = key_frames(animation.frame_count(), key_frame_count);
  const int n = static_cast<int>(frames.size());
  const int pad = 4;
  const cv::Size grid = tile_grid(n, sheet_size, 0.8);
  const cv::Size tile((sheet_size.width - pad * (grid.width + 1)) / grid.width,
                      (sheet_size.height - pad * (grid.height + 1)) / grid.height);
  cv::Mat sheet(sheet_size, CV_8UC3, cv::Scalar(225, 225, 222));
  const FigureRenderer r(animation, options);
  cv::Mat image;
  for (int i = 0; i < n; ++i) {
    r.draw(frames[static_cast<size_t>(i)], image, tile);
    const int col = i % grid.width, row = i / grid.width;
    image.copyTo(
        sheet(cv::Rect(pad + col * (tile.width + pad), pad + row * (tile.height + pad), tile.width, tile.height)));
  }
  check_written(cv::imwrite(path.string(), sheet, {cv::IMWRITE_PNG_COMPRESSION, 9}), path, "contact sheet");
  return n;
}

namespace {

// The hand-drawn look (3A2A, section 3.4): the edge image's contours are cut into
// short strokes, and each stroke is drawn twice with a little random offset and wobble
// in graphite of varying darkness, onto paper with grain.
void pencil_strokes(const cv::Mat& edges, cv::Mat& ink, cv::Point at, std::mt19937& rng) {
  cv::Mat grown;
  cv::dilate(edges, grown, cv::getStructuringElement(cv::MORPH_ELLIPSE, {3, 3}));
  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(grown, contours, cv::RETR_LIST, cv::CHAIN_APPROX_NONE);
  std::uniform_int_distribution<int> length(14, 40);
  std::normal_distribution<float> jitter(0.0f, 0.9f);
  std::uniform_int_distribution<int> darkness(40, 110);
  for (const auto& c : contours) {
    if (c.size() < 6) continue;
    for (size_t start = 0; start < c.size();) {
      const size_t len = std::min(c.size() - start, static_cast<size_t>(length(rng)));
      for (int pass = 0; pass < 2; ++pass) {
        const cv::Point2f offset(jitter(rng), jitter(rng));
        const cv::Point2f bend(0.6f * jitter(rng), 0.6f * jitter(rng));
        std::vector<cv::Point> stroke;
        // Overshoot the ends a little, as a quick pencil line does.
        for (size_t k = 0; k < len + 2; k += 2) {
          const size_t idx = (start + std::min(k, len - 1) + c.size() - 1) % c.size();
          const float s = static_cast<float>(k) / static_cast<float>(len + 1);
          const float arc = 4 * s * (1 - s);  // the wobble peaks mid-stroke
          const cv::Point2f p = cv::Point2f(c[idx] + at) + offset + arc * bend;
          stroke.push_back(fixed(p));
        }
        if (stroke.size() < 2) continue;
        const int shade = darkness(rng) + pass * 45;
        cv::polylines(ink, stroke, false, cv::Scalar(shade), 1, cv::LINE_AA, kShift);
      }
      start += len > 6 ? len - 3 : len;  // strokes overlap a little
    }
  }
}

cv::Mat paper(cv::Size size, uint32_t seed) {
  cv::Mat noise(size, CV_32F);
  cv::RNG grain_rng(seed);
  grain_rng.fill(noise, cv::RNG::NORMAL, 0, 1);
  // Soft, low grain: paper-like on screen and in print, and a PNG that stays small.
  cv::GaussianBlur(noise, noise, {0, 0}, 2.5);
  cv::Mat grain;
  noise.convertTo(grain, CV_8U, 14.0, 128);
  cv::Mat out(size, CV_8UC3);
  for (int y = 0; y < size.height; ++y) {
    const uint8_t* g = grain.ptr<uint8_t>(y);
    cv::Vec3b* o = out.ptr<cv::Vec3b>(y);
    for (int x = 0; x < size.width; ++x) {
      const int d = g[x] - 128;
      o[x] = cv::Vec3b(cv::saturate_cast<uint8_t>(232 + d), cv::saturate_cast<uint8_t>(241 + d),
                       cv::saturate_cast<uint8_t>(246 + d));
    }
  }
  return out;
}

}  // namespace

int render_reference_sheet(const Animation& animation, const std::filesystem::path& path, const RenderOptions& options,
                           int key_frame_count) {
  const cv::Size page(options.width, options.height);
  std::mt19937 rng(options.seed);  // the same seed draws the same sheet
  cv::Mat sheet = paper(page, options.seed);
  cv::Mat ink(page, CV_8UC1, cv::Scalar(255));

  const int margin = page.width / 18;
  const double title_scale = page.width / 1240.0;
  const std::string title = options.title.empty() ? "sketch2mocap reference sheet" : options.title;
  cv::putText(sheet, title, {margin, margin + cvRound(30 * title_scale)}, cv::FONT_HERSHEY_SCRIPT_SIMPLEX,
              1.3 * title_scale, cv::Scalar(70, 60, 55), std::max(1, cvRound(2 * title_scale)), cv::LINE_AA);
  const std::vector<int> frames = key_frames(animation.frame_count(), key_frame_count);
  const int n = static_cast<int>(frames.size());
  char sub[160];
  std::snprintf(sub, sizeof sub, "%d key frames of %.2f s at %.0f fps, camera yaw %.1f deg, pitch %.1f deg, %s edges",
                n, animation.duration(), animation.fps, options.yaw * 180 / kPi, options.pitch * 180 / kPi,
                options.edges == EdgeFilter::kCanny ? "Canny" : "Sobel");
  cv::putText(sheet, sub, {margin, margin + cvRound(62 * title_scale)}, cv::FONT_HERSHEY_SIMPLEX, 0.55 * title_scale,
              cv::Scalar(90, 85, 80), 1, cv::LINE_AA);

  const int top = margin + cvRound(90 * title_scale), bottom = margin;
  const cv::Size area(page.width - 2 * margin, page.height - top - bottom);
  const cv::Size grid = tile_grid(n, area, 0.75);
  const int gap = cvRound(18 * title_scale), label_h = cvRound(28 * title_scale);
  const cv::Size cell((area.width - gap * (grid.width - 1)) / grid.width,
                      (area.height - gap * (grid.height - 1)) / grid.height);
  const cv::Size tile(cell.width, cell.height - label_h);

  const FigureRenderer r(animation, options);
  cv::Mat mannequin, edges, gx, gy;
  for (int i = 0; i < n; ++i) {
    const int f = frames[static_cast<size_t>(i)];
    const cv::Point at(margin + (i % grid.width) * (cell.width + gap), top + (i / grid.width) * (cell.height + gap));
    r.draw_mannequin(f, mannequin, tile);
    if (options.edges == EdgeFilter::kCanny) {
      cv::Canny(mannequin, edges, 20, 60);
    } else {
      cv::Sobel(mannequin, gx, CV_16S, 1, 0);
      cv::Sobel(mannequin, gy, CV_16S, 0, 1);
      cv::Mat ax, ay, mag;
      cv::convertScaleAbs(gx, ax);
      cv::convertScaleAbs(gy, ay);
      cv::addWeighted(ax, 0.5, ay, 0.5, 0, mag);
      cv::threshold(mag, edges, 24, 255, cv::THRESH_BINARY);
    }
    // A light wash inside the silhouette so the figure reads at a glance.
    cv::Mat body = mannequin < 250;
    cv::Mat roi = sheet(cv::Rect(at, tile));
    roi.setTo(cv::Scalar(222, 228, 232), body);
    pencil_strokes(edges, ink, at, rng);
    // The floor line under the figure and the frame around the tile.
    const int floor_y = at.y + cvRound(ground_row(options.pitch) * tile.height);
    std::vector<cv::Point> ground = {fixed(cv::Point2f(at.x + 0.3f * tile.width, floor_y + 0.5f)),
                                     fixed(cv::Point2f(at.x + 0.7f * tile.width, floor_y - 0.5f))};
    cv::polylines(ink, ground, false, cv::Scalar(120), 1, cv::LINE_AA, kShift);
    cv::rectangle(ink, cv::Rect(at, cell), cv::Scalar(200), 1, cv::LINE_AA);
    char label[96];
    std::snprintf(label, sizeof label, "%d   frame %d   %.2f s", i + 1, f, f / animation.fps);
    cv::putText(sheet, label, {at.x + 8, at.y + cell.height - cvRound(9 * title_scale)}, cv::FONT_HERSHEY_SIMPLEX,
                0.55 * title_scale, cv::Scalar(80, 75, 70), 1, cv::LINE_AA);
  }
  // Graphite darkens the paper: multiply by the ink layer.
  for (int y = 0; y < page.height; ++y) {
    const uint8_t* k = ink.ptr<uint8_t>(y);
    cv::Vec3b* o = sheet.ptr<cv::Vec3b>(y);
    for (int x = 0; x < page.width; ++x) {
      if (k[x] == 255) continue;
      for (int c = 0; c < 3; ++c) o[x][c] = static_cast<uint8_t>(o[x][c] * k[x] / 255);
    }
  }
  check_written(cv::imwrite(path.string(), sheet, {cv::IMWRITE_PNG_COMPRESSION, 3}), path, "reference sheet");
  return n;
}

}  // namespace s2m::viewer

extern "C" const s2m::viewer::RenderFunctions* s2m_render_functions() {
  static const s2m::viewer::RenderFunctions f{s2m::viewer::render_video, s2m::viewer::render_gif,
                                              s2m::viewer::render_contact_sheet, s2m::viewer::render_reference_sheet};
  return &f;
}
