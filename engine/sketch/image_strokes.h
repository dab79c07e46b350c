#pragma once
// A drawing on paper as a query: a photographed or scanned stick figure (or one drawn in
// another program) read into strokes, which the stroke reader (query.h: read_parts) then
// turns into parts by their geometry, as it does for the sketch pad's "any order" mode.
//
//   1. Ink: the image in grey, at most kWorkSize pixels on its long side; ink is what is
//      darker than the mean of its neighbourhood (cv::adaptiveThreshold, a window of a
//      twelfth of the long side) by more than 4 times the paper's own noise (its median
//      absolute deviation from that mean), 8 to 40 grey levels, so uneven light
//      and grainy paper stay paper. Specks under (long side / 250)^2 pixels are dropped,
//      gaps narrower than the line are closed (a morphological closing), and holes
//      smaller than a spur's square filled unless round (kRoundHole): a small head.
//   2. Thinning to one-pixel lines (cv::ximgproc::thinning, Zhang-Suen).
//   3. The skeleton as a graph (m-adjacency, so a staircase is a path, not a junction):
//      end points and junctions (touching junction pixels are one) are its nodes, the
//      pixel chains between them its edges, a ring without nodes a closed edge.
//   4. Cleaning, until nothing changes: spurs (an edge from a junction to a free end,
//      shorter than kSpur of the figure's size or 3 line widths: thinning's whiskers) are
//      removed, unless one of the junction's other edges carries straight on into it
//      (within 30 degrees: the spine's top, drawn on past where the arms leave it, where
//      the three lines overlap until they part), which keeps it as its end; edges that
//      short between two nodes that are no free ends are contracted (strokes meeting
//      near, not at, one point); loops under two spurs long (holes between close lines)
//      are removed; two free ends facing each other across a gap (at most kGap of the
//      figure's size, both strokes pointing at the gap within 45 degrees) are joined; a
//      node left with two edges joins them into one. A node with two edges turning by
//      more than 60 degrees keeps them apart: two strokes meeting at a corner.
//   5. Strokes are the edges (a loop through a junction, the head drawn touching the
//      spine, is one closed stroke). Where there are more than a figure's six: the
//      shortest edge from a junction to a free end, if under kStub of the figure (the
//      spine's top drawn on above the arms), is one stroke with the edge there that
//      continues it within 30 degrees, or dropped when none does; else the two edges at
//      one junction that continue each other best (within 30 degrees of straight on: a
//      spine crossed by the arms' line; pairs with an edge under kStub first) are one
//      stroke; until six remain or neither applies.
//   6. Forks moved back to where the lines met: two lines parting at a shallow angle
//      are one line of ink until they are a line's width apart, so the thinned fork
//      lies further out than where they were drawn from (hips below the pelvis,
//      shoulders below the collar). A stroke's end at another stroke (its end or along
//      it) moves back to where the two strokes' lines cross (each fitted beyond the
//      junction's distorted zone), if they part within 50 degrees, the crossing is
//      behind the end by at most kMaxForkShift of the figure and on ink all the way; a
//      stroke that ended at the old fork on the far side (the spine below the legs) is
//      cut back to the crossing.
// Lines drawn over each other cannot be told apart in an image: both arms drawn as one
// line (a side view) read as one arm.
// Every failure is a core::InputError naming the image and what was wrong with it: not
// readable as an image, too small or too large, an empty page, ink covering the page or
// drawn as one blob (trace_strokes); more strokes than a figure has, or strokes the
// stroke reader cannot place (image_query, so that what was traced can still be shown).

#include <cstdint>
#include <glm/vec2.hpp>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "engine/sketch/image_library.h"  // ImageStrokes
#include "engine/sketch/query.h"

namespace s2m::engine {

inline constexpr int kWorkSize = 1000;        // long side, pixels, the image is read at
inline constexpr int kMaxImageStrokes = 6;    // spine, head, two arms, two legs
inline constexpr double kSpur = 0.06;         // of the figure's size (its ink's larger extent)
inline constexpr double kGap = 0.06;          // of the figure's size
inline constexpr double kStub = 0.15;         // of the figure's size
inline constexpr double kMaxForkShift = 0.3;  // of the figure's size
inline constexpr double kMaxInkShare = 0.25;  // of the image's area
// A hole in the ink this round or rounder (4 pi area / perimeter^2: a circle 1, a sliver
// between two close lines far less) is kept open: a head.
inline constexpr double kRoundHole = 0.65;
inline constexpr double kMaxLineWidth = 0.08;  // of the figure's size: wider is a blob

// What was read from an image: its size and the strokes traced, in the image's pixels
// (y down, as a canvas), each as a polyline; closed strokes end where they began.

// Reads an image file (anything OpenCV's imgcodecs reads: PNG, JPEG, BMP, TIFF, WebP)
// or its bytes as grey levels. Throws core::InputError naming `where` for a file that
// cannot be opened, is empty or is not an image, and for a side outside
// kMinImageSide..kMaxImageSide.
cv::Mat read_image(const std::string& path);
cv::Mat decode_image(const std::string& bytes, const std::string& where);

// Steps 1-6 above on an 8-bit grey or BGR image.
ImageStrokes trace_strokes(const cv::Mat& image, const std::string& where);

// The traced strokes as a one-pose query of unnamed strokes (parse_query: read_parts
// gives every stroke its part), the canvas the image. Side views, where an image shows
// one line for two limbs drawn over each other: a figure read without a leg (or not at
// all) is tried with a line cut at its first sharp corner (a spine running on into the
// thigh), then with each pair of strokes meeting end to end joined (a knee traced as a
// corner between two strokes), preferring a spine without a sharp corner; a spine read
// with a sharp corner is cut there, its rest joined to the stroke going on from it; one
// arm or one leg read gets its other side on the same line. Read first with parts
// attaching within kTightAttach (strokes traced from ink meet where it does), then, when
// nothing reads, within kPartAttach. One or two strokes more than kMaxImageStrokes are read
// only when pairs meeting end to end join into one each (a limb bent sharply: its corner
// keeps the two apart when traced). Throws core::InputError naming `where` for more strokes
// than that, and when the stroke reader cannot place a stroke, adding how many were traced.
Query image_query(const ImageStrokes& traced, const std::string& where);

// `eval --input image` (EvalOptions::read_drawing): strokes (canvas units, y down) drawn
// in pencil (engine/sketch/pencil.h, the style from `seed`) on a page around them with a margin,
// read back as `query --image` reads a drawing, and the skeleton mapped back to the
// strokes' canvas units (y up, as Sketch2D); nullopt when the drawing does not read.
std::optional<Sketch2D> read_pencil_drawing(const std::vector<std::vector<glm::vec2>>& strokes, uint32_t seed);

// What was read, drawn over the image (faded): each stroke in its part's colour and
// named, the extracted joints as dots. BGR, the image's size.
cv::Mat draw_reading(const cv::Mat& image, const Query& query);

}  // namespace s2m::engine
