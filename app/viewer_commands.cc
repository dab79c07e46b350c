// `blend` and `render`: merging chosen clip ranges into one animation (Yoo 2012, section
// 3.5), exporting it as BVH, and drawing previews and reference sheets.

#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>

#include "app/commands.h"
#include "app/timeline_io.h"
#include "core/database.h"
#include "core/error.h"
#include "indexer/builder.h"
#include "indexer/readers.h"
#include "viewer/blend.h"
#include "viewer/bvh_export.h"
#include "viewer/render.h"
#include "viewer/render_library.h"
#include "viewer/timeline.h"

namespace fs = std::filesystem;

namespace s2m::app {

namespace {

// ---- the timeline flags both commands share ---------------------------------------

struct TimelineArgs {
  std::vector<std::string> clips;
  std::string timeline, from_query;
  int top = 3;
  double window = 1.0;
  double fps = 30;
  std::string skeleton;
  std::string bind_pose = "rest";
  double transition = 0.4;
  CLI::Option* fps_opt = nullptr;
  CLI::Option* transition_opt = nullptr;
  CLI::Option* skeleton_opt = nullptr;
  CLI::Option* bind_opt = nullptr;
};

void add_timeline_flags(CLI::App* cmd, TimelineArgs& t, bool with_bind_pose) {
  cmd->add_option("--clip", t.clips,
                  "A range of a clip: NAME, NAME:START-END or either with @AT, e.g. walk:0.5-2.0 or run:60f-240f@1.8. "
                  "Times are seconds (1.5) or source frames (180f); AT is where the range starts on the output "
                  "timeline (seconds, or output frames with f). Repeat for more ranges; without @AT a range starts "
                  "--transition seconds before the previous one ends")
      ->take_all();
  cmd->add_option("--timeline", t.timeline,
                  "Timeline JSON: {\"ranges\": [{\"clip\": NAME, \"start\": s, \"end\": s, \"at\": s}, ...], and "
                  "optionally \"fps\", \"transition\", \"skeleton\", \"bind_pose\", \"camera\": {\"yaw\", \"pitch\"}} "
                  "(README.md gives the format); --clip ranges follow its ranges");
  cmd->add_option("--from-query", t.from_query,
                  "Output of `query --json`: its top results become the ranges, each --window seconds either side "
                  "of the matched pose; the camera is the first result's");
  cmd->add_option("--top", t.top, "With --from-query: how many results of each sketched pose to use")
      ->check(CLI::Range(1, 1000))
      ->capture_default_str();
  cmd->add_option("--window", t.window, "With --from-query: seconds of the clip kept before and after each match")
      ->check(CLI::Range(0.05, 60.0))
      ->capture_default_str();
  t.fps_opt = cmd->add_option("--fps", t.fps, "Output frames per second")
                  ->check(CLI::Range(1.0, 1000.0))
                  ->capture_default_str();
  t.transition_opt =
      cmd->add_option("--transition", t.transition,
                      "Seconds of overlap given to a range without @AT: it starts this long before the previous one "
                      "ends and the two blend over the overlap (at most half of either range); 0 puts them end to "
                      "end, a cut")
          ->check(CLI::Range(0.0, 60.0))
          ->capture_default_str();
  t.skeleton_opt = cmd->add_option("--skeleton", t.skeleton,
                                   "Clip whose bone lengths the output uses; the others are retargeted to it "
                                   "(default: the first range's clip)");
  if (with_bind_pose)
    t.bind_opt = cmd->add_option("--bind-pose", t.bind_pose,
                                 "rest: the skeleton clip's rest pose becomes the BVH's rest pose; mean: its mean "
                                 "pose (Pena 2011, a performance-guided bind pose)")
                     ->check(CLI::IsMember({"rest", "mean"}))
                     ->capture_default_str();
}

// The timeline of a `query --json` output file.
viewer::Timeline read_query_timeline(const std::string& path, int top, double window) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw core::InputError(path, "cannot open the file");
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(in);
  } catch (const nlohmann::json::parse_error& e) {
    throw core::InputError(path, std::string("not valid JSON (expected the output of `query --json`): ") + e.what());
  }
  return timeline_from_query(j, path, top, window);
}

bool any_timeline(const TimelineArgs& t) { return !t.clips.empty() || !t.timeline.empty() || !t.from_query.empty(); }

viewer::Timeline gather_timeline(const TimelineArgs& t) {
  if (!t.timeline.empty() && !t.from_query.empty())
    throw core::UsageError("", "give --timeline or --from-query, not both");
  viewer::Timeline tl;
  if (!t.timeline.empty()) tl = read_timeline(t.timeline);
  if (!t.from_query.empty()) tl = read_query_timeline(t.from_query, t.top, t.window);
  for (const std::string& c : t.clips) {
    try {
      tl.ranges.push_back(parse_clip_range(c));
    } catch (const core::InputError& e) {
      throw core::UsageError(e.file(), e.message());  // a malformed flag; an unknown clip is found later (exit 1)
    }
  }
  // Flags given on the command line win over the file's settings.
  if (t.fps_opt->count() || !tl.fps) tl.fps = t.fps;
  if (t.transition_opt->count() || !tl.transition) tl.transition = t.transition;
  if (t.skeleton_opt->count()) tl.skeleton = t.skeleton;
  if (t.bind_opt && (t.bind_opt->count() || !tl.bind_pose)) tl.bind_pose = t.bind_pose;
  if (!(*tl.fps > 0)) throw core::InputError(t.timeline, "\"fps\" must be above 0");
  if (*tl.transition < 0) throw core::InputError(t.timeline, "\"transition\" must be 0 or more seconds");
  if (tl.bind_pose && *tl.bind_pose != "rest" && *tl.bind_pose != "mean")
    throw core::InputError(t.timeline, "\"bind_pose\" must be \"rest\" or \"mean\", not \"" + *tl.bind_pose + "\"");
  return tl;
}

viewer::Animation blend_timeline(const core::Database& db, const viewer::Timeline& tl,
                                 std::vector<viewer::ResolvedRange>* resolved_out = nullptr) {
  if (tl.skeleton) core::find_clip(db.motion, *tl.skeleton, "--skeleton");  // named as the user gave it
  return viewer::blend_timeline(db.motion, tl, resolved_out);
}

const char* seam_name(viewer::SeamKind k) {
  switch (k) {
    case viewer::SeamKind::kTransition: return "transition";
    case viewer::SeamKind::kInterpolation: return "interpolation";
    case viewer::SeamKind::kCut: return "cut";
  }
  return "?";
}

void print_summary(const viewer::Animation& a, const std::vector<viewer::ResolvedRange>& ranges) {
  std::printf("blended %zu ranges into %d frames (%.2f s at %g fps) on the skeleton of %s\n", ranges.size(),
              a.frame_count(), a.duration(), a.fps, a.skeleton_clip.c_str());
  for (size_t i = 0; i < ranges.size(); ++i) {
    std::printf("  %zu  %-28s at %6.2f-%6.2f s\n", i + 1, ranges[i].label.c_str(), ranges[i].at, ranges[i].out_end());
    if (i < a.seams.size()) {
      const viewer::Seam& s = a.seams[i];
      std::printf("     %s %.2f-%.2f s\n", seam_name(s.kind), s.start, s.end);
    }
  }
}

// ---- blend -----------------------------------------------------------------------

struct BlendArgs {
  std::string database, output, save_timeline;
  TimelineArgs timeline;
};

int run_blend(const BlendArgs& a) {
  if (!any_timeline(a.timeline))
    throw core::UsageError("blend",
                           "which ranges? give --clip NAME[:START-END], --timeline FILE or --from-query QUERY.json");
  viewer::Timeline tl = gather_timeline(a.timeline);
  const core::Database db = core::read_database(a.database);
  std::vector<viewer::ResolvedRange> ranges;
  const viewer::Animation anim = blend_timeline(db, tl, &ranges);
  viewer::write_bvh(anim, a.output);
  print_summary(anim, ranges);
  std::printf("wrote %s (%zu joints, %d frames)\n", a.output.c_str(), viewer::bvh_hierarchy().size(),
              anim.frame_count());
  if (!a.save_timeline.empty()) {
    std::ofstream out(a.save_timeline, std::ios::binary);
    out << timeline_to_json(tl);
    if (!out) throw core::InputError(a.save_timeline, "cannot write the timeline");
    std::printf("wrote %s\n", a.save_timeline.c_str());
  }
  return 0;
}

// ---- render ----------------------------------------------------------------------

struct RenderArgs {
  std::string input, output;
  TimelineArgs timeline;
  std::optional<double> yaw, pitch;
  std::string size;
  int frames = 8;
  bool sheet = false;
  std::string edges = "canny";
  std::string title;
  uint32_t seed = 1;
  bool no_labels = false;
};

cv::Size parse_size(const std::string& s) {
  int w = 0, h = 0;
  char x = 0, extra = 0;
  if (std::sscanf(s.c_str(), "%d%c%d%c", &w, &x, &h, &extra) != 3 || (x != 'x' && x != 'X') || w < 16 || h < 16 ||
      w > 16384 || h > 16384)
    throw core::UsageError("--size " + s, "expected WIDTHxHEIGHT in pixels, 16 to 16384, e.g. 640x480");
  return {w, h};
}

// A BVH read through the indexer (the viewer itself never parses text).
viewer::Animation animation_from_bvh(const std::string& path) {
  const indexer::StandardClip c = indexer::build_standard_clip(indexer::read_bvh(path), {});
  viewer::Animation a;
  a.fps = c.info.fps;
  a.skeleton_clip = c.info.name;
  a.rest_offsets = c.rest_offsets;
  a.rotations = c.rotations;
  a.root_positions = c.root_positions;
  a.ranges.push_back({fs::path(path).filename().string(), 0.0, a.duration()});
  return a;
}

int run_render(const RenderArgs& a) {
  const std::string ext = fs::path(a.output).extension().string();
  const bool video = ext == ".mp4" || ext == ".avi", gif = ext == ".gif", image = ext == ".png" || ext == ".jpg";
  if (!video && !gif && !image)
    throw core::UsageError(a.output,
                           "render writes .mp4 or .avi (video), .gif (animation) or .png / .jpg (contact "
                           "sheet, or a reference sheet with --sheet)");
  if (a.sheet && !image) throw core::UsageError(a.output, "--sheet writes a .png (or .jpg) page");

  const bool is_bvh = fs::path(a.input).extension() == ".bvh" || fs::path(a.input).extension() == ".BVH";
  viewer::Animation anim;
  std::optional<viewer::CameraAngles> camera;
  if (is_bvh) {
    // A timeline only lends its camera to a BVH.
    if (!a.timeline.timeline.empty()) camera = read_timeline(a.timeline.timeline).camera;
    if (!a.timeline.from_query.empty()) camera = read_query_timeline(a.timeline.from_query, 1, 1.0).camera;
    anim = animation_from_bvh(a.input);
  } else {
    if (!any_timeline(a.timeline))
      throw core::UsageError(a.input,
                             "which part of the database? give --clip NAME[:START-END], --timeline FILE or "
                             "--from-query QUERY.json");
    const viewer::Timeline tl = gather_timeline(a.timeline);
    camera = tl.camera;
    const core::Database db = core::read_database(a.input);
    anim = blend_timeline(db, tl);
  }

  viewer::RenderOptions opt;
  // Flags are degrees; the timeline's camera and the renderer's are radians.
  opt.yaw = a.yaw ? *a.yaw * M_PI / 180 : camera ? camera->yaw : opt.yaw;
  opt.pitch = a.pitch ? *a.pitch * M_PI / 180 : camera ? camera->pitch : opt.pitch;
  opt.labels = !a.no_labels;
  opt.title = a.title;
  opt.edges = a.edges == "sobel" ? viewer::EdgeFilter::kSobel : viewer::EdgeFilter::kCanny;
  opt.seed = a.seed;
  cv::Size size = a.sheet ? cv::Size(viewer::kA4Width150, viewer::kA4Height150)
                  : image ? cv::Size(1280, 720)
                          : cv::Size(640, 480);
  if (!a.size.empty()) size = parse_size(a.size);
  // Video encoders want even sizes.
  if (video) size = cv::Size(size.width & ~1, size.height & ~1);
  opt.width = size.width;
  opt.height = size.height;

  int n = 0;
  const char* what = "";
  if (video) {
    n = viewer::render_functions().video(anim, a.output, opt), what = "frames";
  } else if (gif) {
    n = viewer::render_functions().gif(anim, a.output, opt), what = "frames";
  } else if (a.sheet) {
    n = viewer::render_functions().reference_sheet(anim, a.output, opt, a.frames), what = "key frames on a reference sheet";
  } else {
    n = viewer::render_functions().contact_sheet(anim, a.output, opt, a.frames), what = "key frames on a contact sheet";
  }
  std::printf("wrote %s: %d %s, %dx%d, camera yaw %.1f pitch %.1f degrees%s\n", a.output.c_str(), n, what, size.width,
              size.height, opt.yaw * 180 / M_PI, opt.pitch * 180 / M_PI, camera && !a.yaw && !a.pitch ? " (the query's)" : "");
  return 0;
}

}  // namespace

void add_viewer_commands(CLI::App& app, std::vector<Command>& out) {
  auto ba_ptr = std::make_shared<BlendArgs>();
  BlendArgs& ba = *ba_ptr;
  CLI::App* blend = app.add_subcommand(
      "blend",
      "Merge ranges of clips into one animation (transitions over overlaps, interpolation over gaps, the "
      "root connected) and write it as BVH");
  blend->add_option("database", ba.database, "Database file written by `index`")->required();
  add_timeline_flags(blend, ba.timeline, true);
  blend
      ->add_option("-o,--output", ba.output,
                   "BVH file to write (27 joints named after the standard skeleton, "
                   "metres, y up)")
      ->required();
  blend->add_option("--save-timeline", ba.save_timeline,
                    "Also write the timeline that was blended as JSON (e.g. to keep what --from-query chose)");
  out.push_back({blend, [ba_ptr] { return run_blend(*ba_ptr); }});

  auto ra_ptr = std::make_shared<RenderArgs>();
  RenderArgs& ra = *ra_ptr;
  CLI::App* render = app.add_subcommand(
      "render",
      "Draw an animation headless: a video (.mp4, .avi), an animated GIF, a contact sheet of key frames "
      "(.png) or, with --sheet, a printable reference sheet for 2D animators");
  render
      ->add_option("input", ra.input,
                   "A database (then say which part with --clip, --timeline or --from-query, as for `blend`) or a "
                   "BVH file (read with the indexer's reader; --timeline or --from-query then only lend their camera)")
      ->required();
  add_timeline_flags(render, ra.timeline, false);
  render->add_option("-o,--output", ra.output, "Output: .mp4 / .avi, .gif, or .png / .jpg")->required();
  render->add_option("--yaw", ra.yaw,
                     "Camera yaw, degrees (default: the query's camera with --from-query or a timeline's \"camera\", "
                     "else 30)");
  render
      ->add_option("--pitch", ra.pitch,
                   "Camera pitch, degrees above the horizon (default: the query's camera, else 15)")
      ->check(CLI::Range(-89.0, 89.0));
  render->add_option("--size", ra.size,
                     "WIDTHxHEIGHT in pixels of a video or GIF frame (default 640x480) or of the whole sheet "
                     "(contact sheet 1280x720, reference sheet A4 at 150 dpi: 1240x1754)");
  render->add_option("--frames", ra.frames, "Key frames on a contact or reference sheet, spread evenly in time")
      ->check(CLI::Range(1, 64))
      ->capture_default_str();
  render->add_flag("--sheet", ra.sheet,
                   "A reference sheet (3A2A): key frames as edge-filtered mannequins redrawn in pencil on an A4 page");
  render->add_option("--edges", ra.edges, "Edge filter of the reference sheet: canny or sobel")
      ->check(CLI::IsMember({"canny", "sobel"}))
      ->capture_default_str();
  render->add_option("--title", ra.title, "Title printed on a reference sheet");
  render->add_option("--seed", ra.seed, "Seed of the reference sheet's pencil jitter")->capture_default_str();
  render->add_flag("--no-labels", ra.no_labels, "No frame number, time and range in the corner of each picture");
  out.push_back({render, [ra_ptr] { return run_render(*ra_ptr); }});
}

}  // namespace s2m::app
