#include "engine/sketch/image_strokes.h"

#include <algorithm>
#include <cassert>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <fstream>
#include <glm/common.hpp>
#include <glm/geometric.hpp>
#include <nlohmann/json.hpp>
#include <numeric>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/ximgproc.hpp>
#include <sstream>

#include "core/error.h"
#include "engine/sketch/pencil.h"

namespace s2m::engine {

namespace {

using core::InputError;

std::string fmt(double v, int digits = 0) {
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(digits);
  s << v;
  return s.str();
}

float length(const std::vector<glm::vec2>& p) {
  float l = 0;
  for (size_t i = 1; i < p.size(); ++i) l += glm::distance(p[i - 1], p[i]);
  return l;
}

// ---- The skeleton as a graph ----

struct Edge {
  int a = -1, b = -1;          // nodes at the first and last point; -1, -1: a ring without nodes
  std::vector<glm::vec2> pts;  // working pixels, from a to b
  bool alive = true;
};

struct Graph {
  std::vector<glm::vec2> nodes;
  std::vector<Edge> edges;

  std::vector<int> degrees() const {
    std::vector<int> d(nodes.size(), 0);
    for (const Edge& e : edges)
      if (e.alive && e.a >= 0) ++d[e.a], ++d[e.b];
    return d;
  }
  // The alive edge ends at node n: (edge, true when the edge starts there).
  std::vector<std::pair<int, bool>> ends_at(int n) const {
    std::vector<std::pair<int, bool>> out;
    for (size_t i = 0; i < edges.size(); ++i) {
      if (!edges[i].alive) continue;
      if (edges[i].a == n) out.push_back({static_cast<int>(i), true});
      if (edges[i].b == n) out.push_back({static_cast<int>(i), false});
    }
    return out;
  }
};

// The one-pixel skeleton (0 or non-zero, a zero border) as nodes and edges. Pixels are
// m-adjacent: 4-neighbours, and diagonal neighbours that share no 4-neighbour with them,
// so a staircase has two neighbours per pixel and is not read as junctions.
Graph trace_graph(const cv::Mat& skel) {
  const int w = skel.cols, h = skel.rows;
  auto on = [&](int x, int y) { return x >= 0 && y >= 0 && x < w && y < h && skel.at<uchar>(y, x) != 0; };
  std::vector<cv::Point> px;
  cv::Mat_<int> id(h, w, -1);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      if (on(x, y)) id(y, x) = static_cast<int>(px.size()), px.push_back({x, y});
  auto neighbours = [&](int i) {
    std::vector<int> out;
    const cv::Point p = px[i];
    static const int orth[4][2] = {{1, 0}, {-1, 0}, {0, 1}, {0, -1}};
    static const int diag[4][2] = {{1, 1}, {1, -1}, {-1, 1}, {-1, -1}};
    for (const auto& d : orth)
      if (on(p.x + d[0], p.y + d[1])) out.push_back(id(p.y + d[1], p.x + d[0]));
    for (const auto& d : diag)
      if (on(p.x + d[0], p.y + d[1]) && !on(p.x + d[0], p.y) && !on(p.x, p.y + d[1]))
        out.push_back(id(p.y + d[1], p.x + d[0]));
    return out;
  };
  const int n = static_cast<int>(px.size());
  std::vector<std::vector<int>> nb(n);
  for (int i = 0; i < n; ++i) nb[i] = neighbours(i);

  // Nodes: end points on their own, touching junction pixels as one.
  std::vector<int> parent(n);
  std::iota(parent.begin(), parent.end(), 0);
  auto find = [&](int i) {
    while (parent[i] != i) i = parent[i] = parent[parent[i]];
    return i;
  };
  for (int i = 0; i < n; ++i)
    if (nb[i].size() >= 3)
      for (int j : nb[i])
        if (nb[j].size() >= 3) parent[find(i)] = find(j);
  Graph g;
  std::vector<int> node_of(n, -1), root_node(n, -1);
  std::vector<int> cluster_size;
  for (int i = 0; i < n; ++i) {
    if (nb[i].size() == 2 || nb[i].empty()) continue;
    const int r = find(i);
    if (root_node[r] < 0) {
      root_node[r] = static_cast<int>(g.nodes.size());
      g.nodes.push_back(glm::vec2(0));
      cluster_size.push_back(0);
    }
    node_of[i] = root_node[r];
    g.nodes[node_of[i]] += glm::vec2(px[i].x, px[i].y);
    ++cluster_size[node_of[i]];
  }
  for (size_t k = 0; k < g.nodes.size(); ++k) g.nodes[k] /= static_cast<float>(cluster_size[k]);

  auto pt = [&](int i) { return glm::vec2(px[i].x, px[i].y); };
  std::vector<bool> visited(n, false);
  for (int p = 0; p < n; ++p) {
    if (node_of[p] < 0) continue;
    for (int q : nb[p]) {
      if (node_of[q] >= 0) {
        // Two nodes side by side: touching junction pixels are one node, so one of them
        // is an end point with this as its only neighbour: one edge, added once.
        if (node_of[q] != node_of[p] && p < q) g.edges.push_back({node_of[p], node_of[q], {pt(p), pt(q)}});
        continue;
      }
      if (visited[q]) continue;
      Edge e{node_of[p], -1, {pt(p), pt(q)}};
      visited[q] = true;
      int prev = p, cur = q;
      while (node_of[cur] < 0) {
        int next = -1;
        for (int c : nb[cur])
          if (c != prev) next = c;
        if (next < 0 || (node_of[next] < 0 && visited[next])) break;  // cannot happen on a thinned line
        visited[next] = true;
        e.pts.push_back(pt(next));
        prev = cur, cur = next;
      }
      if (node_of[cur] < 0) continue;
      e.b = node_of[cur];
      g.edges.push_back(std::move(e));
    }
  }
  // Rings: every pixel has two neighbours, so no node was found on them.
  for (int s = 0; s < n; ++s) {
    if (node_of[s] >= 0 || visited[s] || nb[s].size() != 2) continue;
    Edge e{-1, -1, {pt(s)}};
    visited[s] = true;
    int prev = s, cur = nb[s][0];
    while (cur != s && !visited[cur]) {
      visited[cur] = true;
      e.pts.push_back(pt(cur));
      const int next = nb[cur][0] == prev ? nb[cur][1] : nb[cur][0];
      prev = cur, cur = next;
    }
    e.pts.push_back(pt(s));
    if (e.pts.size() >= 4) g.edges.push_back(std::move(e));
  }
  return g;
}

// The direction an edge leaves its end (start or not), measured over `reach` pixels of it.
glm::vec2 leaving(const Edge& e, bool start, float reach) {
  const auto& p = e.pts;
  const size_t n = p.size();
  const glm::vec2 from = start ? p[0] : p[n - 1];
  reach = std::min(reach, 0.3f * length(p));
  glm::vec2 to = start ? p[n - 1] : p[0];
  float walked = 0;
  for (size_t k = 1; k < n; ++k) {
    const glm::vec2 a = start ? p[k - 1] : p[n - k], b = start ? p[k] : p[n - 1 - k];
    walked += glm::distance(a, b);
    if (walked >= reach) {
      to = b;
      break;
    }
  }
  const glm::vec2 d = to - from;
  return glm::length(d) > 0 ? d / glm::length(d) : glm::vec2(0);
}

// The points of edge e oriented so that they end at (end_here) or start from its node n.
std::vector<glm::vec2> oriented(const Edge& e, bool starts_at_node, bool want_start) {
  std::vector<glm::vec2> p = e.pts;
  if (starts_at_node != want_start) std::reverse(p.begin(), p.end());
  return p;
}

// Joins edges i and j at their ends there (i's end `i_start`, j's `j_start`) into one.
void join(Graph& g, int i, bool i_start, int j, bool j_start) {
  Edge& ei = g.edges[i];
  Edge& ej = g.edges[j];
  std::vector<glm::vec2> pts = oriented(ei, i_start, false);  // ends at the joint
  const std::vector<glm::vec2> rest = oriented(ej, j_start, true);
  pts.insert(pts.end(), rest.begin(), rest.end());
  const int a = i_start ? ei.b : ei.a, b = j_start ? ej.b : ej.a;
  ei.alive = ej.alive = false;
  g.edges.push_back({a, b, std::move(pts)});
}

struct Cleaning {
  float spur = 0, gap = 0, reach = 0;
};

// One pass of step 4 of the header; true when something changed.
bool clean_once(Graph& g, const Cleaning& c) {
  std::vector<int> deg = g.degrees();
  // Spurs, shortest first, each while its junction still has three edges.
  std::vector<int> order;
  for (size_t i = 0; i < g.edges.size(); ++i)
    if (g.edges[i].alive && g.edges[i].a >= 0 && g.edges[i].a != g.edges[i].b) order.push_back(static_cast<int>(i));
  std::sort(order.begin(), order.end(), [&](int x, int y) { return length(g.edges[x].pts) < length(g.edges[y].pts); });
  // A loop shorter than two spurs is a hole between lines drawn over each other, no head.
  for (Edge& e : g.edges)
    if (e.alive && e.a >= 0 && e.a == e.b && length(e.pts) < 2 * c.spur) {
      e.alive = false;
      return true;
    }
  for (int i : order) {
    Edge& e = g.edges[i];
    if (length(e.pts) >= c.spur) break;
    const bool a_free = deg[e.a] == 1, b_free = deg[e.b] == 1;
    if (a_free != b_free && deg[a_free ? e.b : e.a] >= 3) {
      // A spur that carries on one of the junction's other edges within 30 degrees is
      // that stroke's own end, drawn on past where the others leave it (the spine's top
      // above the arms, where the three lines overlap until they part): kept on it.
      const int n = a_free ? e.b : e.a;
      const bool e_start = e.a == n;
      const glm::vec2 d = leaving(e, e_start, c.reach);
      float straight = std::cos(30.0f * 3.14159265f / 180.0f);
      int other = -1;
      bool other_start = false;
      for (const auto& [o, start] : g.ends_at(n)) {
        if (o == i || g.edges[o].a == g.edges[o].b) continue;
        const float s = -glm::dot(d, leaving(g.edges[o], start, c.reach));
        if (s > straight) straight = s, other = o, other_start = start;
      }
      if (other >= 0)
        join(g, i, e_start, other, other_start);
      else
        e.alive = false;
      return true;
    }
    if (deg[e.a] >= 2 && deg[e.b] >= 2) {  // contract: b becomes a, halfway between
      e.alive = false;
      const int keep = e.a, gone = e.b;
      g.nodes[keep] = 0.5f * (g.nodes[keep] + g.nodes[gone]);
      for (Edge& o : g.edges) {
        if (!o.alive) continue;
        if (o.a == gone) o.a = keep;
        if (o.b == gone) o.b = keep;
      }
      return true;
    }
  }
  // Gaps: two free ends facing each other, closest first, unless a third free end is as
  // near (three strokes meeting at a gap: the stroke reader attaches them as they are).
  std::vector<int> free_nodes;
  for (size_t n = 0; n < g.nodes.size(); ++n)
    if (deg[n] == 1) free_nodes.push_back(static_cast<int>(n));
  float best = c.gap;
  int bu = -1, bv = -1;
  for (size_t x = 0; x < free_nodes.size(); ++x)
    for (size_t y = x + 1; y < free_nodes.size(); ++y) {
      const int u = free_nodes[x], v = free_nodes[y];
      const float d = glm::distance(g.nodes[u], g.nodes[v]);
      if (d >= best) continue;
      const auto eu = g.ends_at(u)[0], ev = g.ends_at(v)[0];
      const glm::vec2 across = d > 0 ? (g.nodes[v] - g.nodes[u]) / d : glm::vec2(0);
      const glm::vec2 tu = -leaving(g.edges[eu.first], eu.second, c.reach);
      const glm::vec2 tv = -leaving(g.edges[ev.first], ev.second, c.reach);
      if (d > 0 && (glm::dot(tu, across) < std::cos(0.25f * 3.14159265f) ||
                    glm::dot(tv, -across) < std::cos(0.25f * 3.14159265f)))
        continue;
      // Crowded: a third free end as near that points at the gap too. Another pair's
      // ends nearby (both arms broken at the same height) are no third stroke here.
      bool crowded = false;
      const glm::vec2 mid = 0.5f * (g.nodes[u] + g.nodes[v]);
      for (int o : free_nodes) {
        if (o == u || o == v) continue;
        const float dm = glm::distance(g.nodes[o], mid);
        if (dm >= std::max(d, c.reach)) continue;
        const auto eo = g.ends_at(o)[0];
        const glm::vec2 to = -leaving(g.edges[eo.first], eo.second, c.reach);
        if (dm <= 0 || glm::dot(to, (mid - g.nodes[o]) / dm) >= std::cos(0.25f * 3.14159265f)) crowded = true;
      }
      if (crowded) continue;
      best = d, bu = u, bv = v;
    }
  if (bu >= 0) {
    const auto eu = g.ends_at(bu)[0], ev = g.ends_at(bv)[0];
    if (eu.first == ev.first) {  // one stroke's two ends: a ring with a gap
      Edge& e = g.edges[eu.first];
      e.a = e.b = -1;
      e.pts.push_back(e.pts.front());
    } else {
      join(g, eu.first, eu.second, ev.first, ev.second);
    }
    return true;
  }
  // A node with two edges: one stroke through it.
  for (size_t n = 0; n < g.nodes.size(); ++n) {
    if (deg[n] != 2) continue;
    const auto ends = g.ends_at(static_cast<int>(n));
    if (ends[0].first == ends[1].first) {  // a ring through this node only
      Edge& e = g.edges[ends[0].first];
      e.a = e.b = -1;
      return true;
    }
    // Two strokes meeting at a corner (turning more than 60 degrees) stay two: a spine
    // with one arm, or legs drawn over each other, ending there.
    const float straight = -glm::dot(leaving(g.edges[ends[0].first], ends[0].second, c.reach),
                                     leaving(g.edges[ends[1].first], ends[1].second, c.reach));
    if (straight < 0.5f) continue;
    join(g, ends[0].first, ends[0].second, ends[1].first, ends[1].second);
    return true;
  }
  return false;
}

// Step 5's first fallback: the shortest edge to a free end from a junction of three or
// more, if under kStub of the figure (a spine's top above the arms, a neck).
bool remove_stub(Graph& g, float max_length, float reach) {
  const std::vector<int> deg = g.degrees();
  int best = -1;
  float best_len = max_length;
  for (size_t i = 0; i < g.edges.size(); ++i) {
    const Edge& e = g.edges[i];
    if (!e.alive || e.a < 0 || e.a == e.b) continue;
    if (!((deg[e.a] == 1 && deg[e.b] >= 3) || (deg[e.b] == 1 && deg[e.a] >= 3))) continue;
    if (length(e.pts) < best_len) best_len = length(e.pts), best = static_cast<int>(i);
  }
  if (best < 0) return false;
  // Carried on by the edge that continues it within 30 degrees (the spine's top drawn
  // on above the arms), else dropped.
  const Edge& e = g.edges[best];
  const int n = deg[e.a] == 1 ? e.b : e.a;
  const bool e_start = e.a == n;
  const glm::vec2 d = leaving(e, e_start, reach);
  float straight = std::cos(30.0f * 3.14159265f / 180.0f);
  int other = -1;
  bool other_start = false;
  for (const auto& [i, start] : g.ends_at(n)) {
    if (i == best || g.edges[i].a == g.edges[i].b) continue;
    const float s = -glm::dot(d, leaving(g.edges[i], start, reach));
    if (s > straight) straight = s, other = i, other_start = start;
  }
  if (other < 0)
    g.edges[best].alive = false;
  else
    join(g, best, e_start, other, other_start);
  return true;
}

// Step 5's second fallback: the straightest pair of edges through one junction becomes one
// stroke; false when no pair is within 30 degrees of straight.
bool merge_straightest(Graph& g, float reach, float short_edge) {
  const std::vector<int> deg = g.degrees();
  float best = std::cos(30.0f * 3.14159265f / 180.0f);
  int bi = -1, bj = -1;
  bool bis = false, bjs = false, with_short = false;
  for (size_t n = 0; n < g.nodes.size(); ++n) {
    if (deg[n] < 3) continue;
    const auto ends = g.ends_at(static_cast<int>(n));
    for (size_t x = 0; x < ends.size(); ++x)
      for (size_t y = x + 1; y < ends.size(); ++y) {
        if (ends[x].first == ends[y].first) continue;  // a loop's two ends
        const float straight = -glm::dot(leaving(g.edges[ends[x].first], ends[x].second, reach),
                                         leaving(g.edges[ends[y].first], ends[y].second, reach));
        // A pair with a short edge (a neck between the arms and a head touching the
        // spine) goes first: the spine carried on through it.
        const bool has_short =
            std::min(length(g.edges[ends[x].first].pts), length(g.edges[ends[y].first].pts)) < short_edge;
        if (straight < std::cos(30.0f * 3.14159265f / 180.0f) || (with_short && !has_short)) continue;
        if (straight > best || (has_short && !with_short))
          best = straight, bi = ends[x].first, bj = ends[y].first, bis = ends[x].second, bjs = ends[y].second,
          with_short = has_short;
      }
  }
  if (bi < 0) return false;
  join(g, bi, bis, bj, bjs);
  return true;
}

// The point of p at arc length `at` from its start (or from its end when !from_start).
glm::vec2 point_at(const std::vector<glm::vec2>& p, float at, bool from_start) {
  const size_t n = p.size();
  float walked = 0;
  for (size_t k = 1; k < n; ++k) {
    const glm::vec2 a = from_start ? p[k - 1] : p[n - k], b = from_start ? p[k] : p[n - 1 - k];
    const float seg = glm::distance(a, b);
    if (walked + seg >= at && seg > 0) return a + (b - a) * ((at - walked) / seg);
    walked += seg;
  }
  return from_start ? p.back() : p.front();
}

// Where two lines (a point and a direction each) cross; false when nearly parallel.
bool cross_point(glm::vec2 p, glm::vec2 dp, glm::vec2 q, glm::vec2 dq, glm::vec2& at) {
  const float det = dp.x * dq.y - dp.y * dq.x;
  if (std::abs(det) < 0.05f) return false;  // within about 3 degrees of parallel
  const glm::vec2 w = q - p;
  at = p + dp * ((w.x * dq.y - w.y * dq.x) / det);
  return true;
}

// Step 6. Thinning moves a fork: where two lines part at a shallow angle their ink is
// one line until they are a line's width apart, so the thinned junction lies further
// out than where they met (hips below the pelvis, shoulders below the collar). Each
// open stroke's end that lies at another stroke (at its end or along it) is moved back
// to where the two strokes' lines cross: each line fitted to its stroke beyond the
// distorted zone (`skip` to `skip + reach` from the junction), if they part within 50
// degrees and the crossing lies behind the end, at most `max_shift` back, on ink all the
// way (9 in 10 of the pixels from it to the end: the lines were drawn over each other
// there, a pencil's gap aside). The part of
// the stroke within `skip` of the old end is replaced by the straight line to the
// crossing. A stroke that ended at the old junction on the other side (the spine below
// the legs' fork) is cut back to the crossing.
void refine_forks(std::vector<std::vector<glm::vec2>>& strokes, const cv::Mat& ink, float line_width, float near,
                  float skip, float reach, float max_shift) {
  const std::vector<std::vector<glm::vec2>> before = strokes;
  auto inked = [&](glm::vec2 a, glm::vec2 b) {
    const int n = std::max(1, static_cast<int>(std::ceil(glm::distance(a, b))));
    int on = 0;
    for (int k = 0; k <= n; ++k) {
      const glm::vec2 q = a + (b - a) * (static_cast<float>(k) / n);
      const int x = static_cast<int>(std::lround(q.x)), y = static_cast<int>(std::lround(q.y));
      on += x >= 0 && y >= 0 && x < ink.cols && y < ink.rows && ink.at<uchar>(y, x) != 0;
    }
    return on >= 0.9 * (n + 1);
  };
  auto open = [](const std::vector<glm::vec2>& p) { return p.size() >= 3 && p.front() != p.back(); };
  // Direction leaving an end of p along the stretch [skip, skip + reach] from it (to
  // its other end if shorter), and a point on that line; false when under half `reach`
  // of it is left.
  auto end_line = [&](const std::vector<glm::vec2>& p, bool at_start, glm::vec2& on, glm::vec2& dir, float from = -1,
                      float over = -1) {
    if (from < 0) from = skip;
    if (over < 0) over = reach;
    const float len = length(p);
    if (len < from + 0.5f * over) return false;
    const glm::vec2 a = point_at(p, from, at_start), b = point_at(p, std::min(from + over, len), at_start);
    if (glm::distance(a, b) < 0.25f * over) return false;
    on = a, dir = (b - a) / glm::distance(a, b);
    return true;
  };
  struct Cut {
    size_t stroke;
    bool at_start;
    glm::vec2 to;
    bool extend;  // back to the crossing, else cut back to it
  };
  std::vector<Cut> cuts;
  for (size_t si = 0; si < strokes.size(); ++si) {
    if (!open(before[si])) continue;
    for (bool at_start : {true, false}) {
      const std::vector<glm::vec2>& s = before[si];
      const glm::vec2 end = at_start ? s.front() : s.back();
      glm::vec2 s_on, s_dir;
      if (!end_line(s, at_start, s_on, s_dir)) continue;
      // The stroke this end meets, nearest first.
      size_t best = before.size(), best_k = 0;
      float best_d = near;
      for (size_t ti = 0; ti < before.size(); ++ti) {
        if (ti == si || before[ti].size() < 2) continue;
        for (size_t k = 0; k < before[ti].size(); ++k) {
          const float d = glm::distance(before[ti][k], end);
          if (d < best_d) best_d = d, best = ti, best_k = k;
        }
      }
      if (best == before.size()) continue;
      const std::vector<glm::vec2>& t = before[best];
      glm::vec2 t_on, t_dir;
      bool t_backwards = false;  // s leaves towards t's start
      const float t_from_start = length({t.begin(), t.begin() + static_cast<long>(best_k) + 1});
      const float t_to_end = length({t.begin() + static_cast<long>(best_k), t.end()});
      const bool t_ends_here = open(t) && std::min(t_from_start, t_to_end) < skip;
      if (t_ends_here) {
        if (!end_line(t, t_from_start < t_to_end, t_on, t_dir)) continue;
      } else {
        // Along t: its tangent over `reach` either side of the meeting point, pointing the
        // way s leaves.
        const glm::vec2 a = point_at(t, std::max(0.0f, t_from_start - reach), true);
        const glm::vec2 b = point_at(t, std::min(length(t), t_from_start + reach), true);
        if (glm::distance(a, b) <= 0) continue;
        t_on = t[best_k], t_dir = (b - a) / glm::distance(a, b);
        if (glm::dot(t_dir, s_dir) < 0) t_dir = -t_dir, t_backwards = true;
      }
      const float cos_part = glm::dot(s_dir, t_dir);
      if (cos_part < std::cos(50.0f * 3.14159265f / 180.0f)) continue;
      // Where both strokes end at the fork (two legs below the spine), both thinned lines
      // bend towards each other for as long as their ink is one: the narrower the angle,
      // the longer. Both are fitted again from where they are 1.5 line widths apart (the
      // width is about (skip - 2) / 2) over half `reach`, when long enough. A stroke
      // leaving one that passes on (an arm off the spine) keeps its first fit: further
      // out its line would be its forearm's.
      if (t_ends_here) {
        const float sin_part = std::sqrt(std::max(1e-4f, 1 - cos_part * cos_part));
        const float apart = 1.5f * 0.5f * (skip - 2) / sin_part;
        glm::vec2 on, dir;
        if (apart > skip && end_line(s, at_start, on, dir, apart, 0.5f * reach) &&
            end_line(t, t_from_start < t_to_end, t_on, t_dir, apart, 0.5f * reach))
          s_on = on, s_dir = dir;
      }
      glm::vec2 at;
      bool crossed = cross_point(s_on, s_dir, t_on, t_dir, at);
      float back = crossed ? glm::dot(end - at, s_dir) : 0;  // how far behind the end
      if (crossed && (back <= 0 || glm::distance(at, end) > max_shift || !inked(at, end))) crossed = false;
      // Where the lines do not cross behind the end (drawn side by side: two arms over
      // each other, one shorter), only the walk back below can tell where s began.
      if (!crossed) {
        if (t_ends_here) continue;
        at = t[best_k], back = 0;
      }
      if (!t_ends_here) {
        // Leaving a line that passes on at a shallow angle (an arm off the spine), the
        // two lines' ink is wider than one line for as long as they overlap: walked back
        // along t from the crossing while its ink across is over 1.4 line widths, the
        // overlap's start is where s was drawn from when that is further back (a small
        // error in s's direction moves the crossing far along a nearly parallel t).
        const bool forward = !t_backwards;  // s leaves the way t goes: behind is t's start
        const glm::vec2 normal(-t_dir.y, t_dir.x);
        auto across = [&](glm::vec2 c) {
          int n = 1;
          for (float sign : {1.0f, -1.0f})
            for (int k = 1; k <= static_cast<int>(4 * line_width) + 2; ++k) {
              const glm::vec2 q = c + normal * (sign * static_cast<float>(k));
              const int x = static_cast<int>(std::lround(q.x)), y = static_cast<int>(std::lround(q.y));
              if (x < 0 || y < 0 || x >= ink.cols || y >= ink.rows || ink.at<uchar>(y, x) == 0) break;
              ++n;
            }
          return static_cast<float>(n);
        };
        const float at_arc = t_from_start + (forward ? -1.0f : 1.0f) * glm::dot(end - at, t_dir);
        int thin = 0;
        glm::vec2 start_of_overlap = at;
        for (float a = at_arc; a > 0 && a < length(t) && glm::distance(point_at(t, a, true), end) <= max_shift;
             a += forward ? -1.0f : 1.0f) {
          const glm::vec2 c = point_at(t, a, true);
          if (across(c) <= 1.4f * line_width) {
            if (++thin == 3) break;
          } else {
            thin = 0, start_of_overlap = c;
          }
        }
        if (glm::dot(end - start_of_overlap, s_dir) > back) at = start_of_overlap, crossed = true;
      }
      if (!crossed) continue;
      cuts.push_back({si, at_start, at, true});
      // A third stroke ending at the old junction and heading back along s's line past
      // the crossing (the spine below the legs' fork) is cut back to it.
      for (size_t ui = 0; ui < before.size(); ++ui) {
        if (ui == si || ui == best || !open(before[ui])) continue;
        const std::vector<glm::vec2>& u = before[ui];
        for (bool u_start : {true, false}) {
          const glm::vec2 u_end = u_start ? u.front() : u.back();
          glm::vec2 u_on, u_dir;
          if (glm::distance(u_end, end) > near || !end_line(u, u_start, u_on, u_dir)) continue;
          if (glm::dot(at - u_end, u_dir) <= 0) continue;  // the crossing is not along u
          cuts.push_back({ui, u_start, at, false});
        }
      }
    }
  }
  for (const Cut& c : cuts) {
    std::vector<glm::vec2>& p = strokes[c.stroke];
    if (!c.at_start) std::reverse(p.begin(), p.end());
    // Extended: the points within `skip` of the old end (the fork's distortion) give way
    // to the line from the crossing. Cut back: the points up to the crossing go.
    const float drop_length = c.extend ? skip : glm::distance(p.front(), c.to);
    size_t drop = 0;
    float walked = 0;
    while (drop + 2 < p.size()) {
      walked += glm::distance(p[drop], p[drop + 1]);
      if (walked > drop_length) break;
      ++drop;
    }
    p.erase(p.begin(), p.begin() + static_cast<long>(drop));
    if (c.extend)
      p.insert(p.begin(), c.to);
    else
      p.front() = c.to;
    if (!c.at_start) std::reverse(p.begin(), p.end());
  }
}

// Points every `step` pixels along p (its ends kept), scaled by `s`.
std::vector<glm::vec2> thin_out(const std::vector<glm::vec2>& p, float step, float s) {
  std::vector<glm::vec2> out{p.front() * s};
  float since = 0;
  for (size_t k = 1; k + 1 < p.size(); ++k) {
    since += glm::distance(p[k - 1], p[k]);
    if (since >= step) out.push_back(p[k] * s), since = 0;
  }
  out.push_back(p.back() * s);
  return out;
}

// The width and height an image's header states, for the formats whose header says it
// plainly (PNG, GIF, BMP, PNM, JPEG, WebP), so that a small file claiming a huge image is
// refused before a pixel is decoded. False when the format is another or the header is cut.
bool header_size(const std::string& b, long long& w, long long& h) {
  auto u8 = [&](size_t i) { return i < b.size() ? static_cast<unsigned char>(b[i]) : 0u; };
  auto be16 = [&](size_t i) { return (u8(i) << 8) | u8(i + 1); };
  auto le16 = [&](size_t i) { return u8(i) | (u8(i + 1) << 8); };
  auto be32 = [&](size_t i) {
    return (static_cast<long long>(u8(i)) << 24) | (u8(i + 1) << 16) | (u8(i + 2) << 8) | u8(i + 3);
  };
  auto le32 = [&](size_t i) {
    return static_cast<int32_t>(u8(i) | (u8(i + 1) << 8) | (u8(i + 2) << 16) |
                                (static_cast<uint32_t>(u8(i + 3)) << 24));
  };
  if (b.size() >= 24 && b.compare(0, 8, "\x89PNG\r\n\x1a\n") == 0 && b.compare(12, 4, "IHDR") == 0) {
    w = be32(16), h = be32(20);
    return true;
  }
  if (b.size() >= 10 && (b.compare(0, 6, "GIF87a") == 0 || b.compare(0, 6, "GIF89a") == 0)) {
    w = le16(6), h = le16(8);
    return true;
  }
  if (b.size() >= 26 && b.compare(0, 2, "BM") == 0) {
    if (le32(14) == 12) {  // OS/2 BITMAPCOREHEADER: 16-bit sides
      w = le16(18), h = le16(20);
    } else {
      w = std::llabs(le32(18)), h = std::llabs(le32(22));
    }
    return true;
  }
  if (b.size() >= 3 && b[0] == 'P' && b[1] >= '1' && b[1] <= '6') {
    // "P5", then width and height in ASCII, with whitespace and # comments between.
    size_t i = 2;
    long long v[2] = {-1, -1};
    for (int k = 0; k < 2; ++k) {
      for (;;) {
        while (i < b.size() && std::isspace(static_cast<unsigned char>(b[i]))) ++i;
        if (i < b.size() && b[i] == '#') {
          while (i < b.size() && b[i] != '\n') ++i;
          continue;
        }
        break;
      }
      long long n = 0;
      size_t digits = 0;
      for (; i < b.size() && std::isdigit(static_cast<unsigned char>(b[i])) && digits < 12; ++i, ++digits)
        n = n * 10 + (b[i] - '0');
      if (digits == 0) return false;
      v[k] = n;
    }
    w = v[0], h = v[1];
    return true;
  }
  if (b.size() >= 4 && u8(0) == 0xFF && u8(1) == 0xD8) {
    // JPEG: the segments up to a start of frame (SOF0-SOF15 but DHT, JPG and DAC).
    for (size_t i = 2, n = 0; i + 9 < b.size() && n < 10000; ++n) {
      if (u8(i) != 0xFF) return false;
      const unsigned m = u8(i + 1);
      if (m == 0xFF) {
        ++i;
        continue;
      }
      if (m >= 0xC0 && m <= 0xCF && m != 0xC4 && m != 0xC8 && m != 0xCC) {
        h = be16(i + 5), w = be16(i + 7);
        return true;
      }
      if (m == 0xD8 || (m >= 0xD0 && m <= 0xD7) || m == 0x01) {
        i += 2;
        continue;
      }
      i += 2 + static_cast<size_t>(be16(i + 2));
    }
    return false;
  }
  if (b.size() >= 30 && b.compare(0, 4, "RIFF") == 0 && b.compare(8, 4, "WEBP") == 0) {
    if (b.compare(12, 4, "VP8 ") == 0) {
      w = le16(26) & 0x3FFF, h = le16(28) & 0x3FFF;
      return true;
    }
    if (b.compare(12, 4, "VP8L") == 0) {
      const uint32_t bits = static_cast<uint32_t>(le32(21));
      w = (bits & 0x3FFF) + 1, h = ((bits >> 14) & 0x3FFF) + 1;
      return true;
    }
    if (b.compare(12, 4, "VP8X") == 0) {
      w = (u8(24) | (u8(25) << 8) | (u8(26) << 16)) + 1, h = (u8(27) | (u8(28) << 8) | (u8(29) << 16)) + 1;
      return true;
    }
  }
  return false;
}

}  // namespace

cv::Mat decode_image(const std::string& bytes, const std::string& where) {
  if (bytes.empty()) throw InputError(where, "the image is empty (0 bytes)");
  auto too_large = [&](long long w, long long h, const char* from) {
    return InputError(where, "the image is " + std::to_string(w) + " x " + std::to_string(h) + " pixels" + from +
                                 "; each side must be " + std::to_string(kMinImageSide) + " to " +
                                 std::to_string(kMaxImageSide));
  };
  if (long long w = 0, h = 0; header_size(bytes, w, h) && (w > kMaxImageSide || h > kMaxImageSide))
    throw too_large(w, h, " (its header says, before any pixel is decoded)");
  cv::Mat img;
  try {
    const cv::Mat buf(1, static_cast<int>(bytes.size()), CV_8U, const_cast<char*>(bytes.data()));
    img = cv::imdecode(buf, cv::IMREAD_GRAYSCALE);
  } catch (const cv::Exception&) {
    // The decoder's own words name its source files and assertions: not the user's.
    throw InputError(where, "not a readable image: the decoder refused it (a damaged file, or one too large: at most " +
                                std::to_string(kMaxImageSide) + " pixels a side)");
  }
  if (img.empty())
    throw InputError(where, "not an image OpenCV can read (PNG, JPEG, BMP, TIFF, WebP, PNM), or a damaged one");
  if (std::min(img.cols, img.rows) < kMinImageSide || std::max(img.cols, img.rows) > kMaxImageSide)
    throw InputError(where, "the image is " + std::to_string(img.cols) + " x " + std::to_string(img.rows) +
                                " pixels; each side must be " + std::to_string(kMinImageSide) + " to " +
                                std::to_string(kMaxImageSide));
  return img;
}

cv::Mat read_image(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, "cannot open the image");
  std::ostringstream bytes;
  bytes << in.rdbuf();
  if (in.bad()) throw InputError(path, "cannot read the image");
  return decode_image(bytes.str(), path);
}

ImageStrokes trace_strokes(const cv::Mat& image, const std::string& where) {
  assert(image.depth() == CV_8U && (image.channels() == 1 || image.channels() == 3));
  cv::Mat grey;
  if (image.channels() == 3)
    cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
  else
    grey = image;
  const int long_side = std::max(grey.cols, grey.rows);
  const double scale = long_side > kWorkSize ? static_cast<double>(kWorkSize) / long_side : 1.0;
  cv::Mat work;
  if (scale < 1)
    cv::resize(grey, work, cv::Size(), scale, scale, cv::INTER_AREA);
  else
    work = grey.clone();
  const int side = std::max(work.cols, work.rows);

  // 1. Ink: darker than its neighbourhood by more than the paper's noise.
  cv::Mat smooth, local;
  cv::GaussianBlur(work, smooth, cv::Size(3, 3), 0);
  const int block = std::max(15, side / 12) | 1;
  cv::blur(smooth, local, cv::Size(block, block), cv::Point(-1, -1), cv::BORDER_REPLICATE);
  cv::Mat diff;
  cv::absdiff(smooth, local, diff);
  std::vector<uchar> d(diff.begin<uchar>(), diff.end<uchar>());
  std::nth_element(d.begin(), d.begin() + d.size() / 2, d.end());
  const double noise = 1.4826 * d[d.size() / 2];
  const double offset = std::clamp(4.0 * noise, 8.0, 40.0);
  cv::Mat ink;
  cv::adaptiveThreshold(smooth, ink, 255, cv::ADAPTIVE_THRESH_MEAN_C, cv::THRESH_BINARY_INV, block, offset);
  // Specks.
  cv::Mat labels, stats, centroids;
  const int count = cv::connectedComponentsWithStats(ink, labels, stats, centroids, 8, CV_32S);
  const int min_area = std::max(6, (side / 250) * (side / 250));
  std::vector<uchar> keep(count, 0);
  for (int k = 1; k < count; ++k) keep[k] = stats.at<int>(k, cv::CC_STAT_AREA) >= min_area;
  for (int y = 0; y < ink.rows; ++y)
    for (int x = 0; x < ink.cols; ++x) ink.at<uchar>(y, x) = keep[labels.at<int>(y, x)] ? 255 : 0;

  const int ink_pixels = cv::countNonZero(ink);
  if (ink_pixels == 0)
    throw InputError(where,
                     "no ink found: the page is empty, or its lines are too faint (no line darker than the "
                     "paper around it by " +
                         fmt(offset) + " grey levels)");
  const double share = static_cast<double>(ink_pixels) / (static_cast<double>(ink.cols) * ink.rows);
  if (share > kMaxInkShare)
    throw InputError(where, "ink covers " + fmt(100 * share) + "% of the image (at most " + fmt(100 * kMaxInkShare) +
                                "%): not a line drawing on light paper (a photograph, a filled shape, light lines "
                                "on a dark ground?)");
  const cv::Rect box = cv::boundingRect(ink);
  const double figure = std::max(box.width, box.height);
  if (figure < 0.05 * side)
    throw InputError(where, "the ink is only " + fmt(figure / scale) + " pixels across, " + fmt(100 * figure / side) +
                                "% of the image: draw the figure larger (at least 5%)");

  // Only the ink's box is thinned (thinning is most of the reading's time), with a margin
  // for the closing below: lines wider than kMaxLineWidth of the figure are refused.
  const int margin = static_cast<int>(kMaxLineWidth * figure) + 4;
  const cv::Rect roi = cv::Rect(box.x - margin, box.y - margin, box.width + 2 * margin, box.height + 2 * margin) &
                       cv::Rect(0, 0, ink.cols, ink.rows);
  ink = ink(roi).clone();
  const glm::vec2 origin(static_cast<float>(roi.x), static_cast<float>(roi.y));

  // 2. Thinning; the line width is the ink's area over its centre line's length.
  cv::Mat skel;
  cv::ximgproc::thinning(ink, skel, cv::ximgproc::THINNING_ZHANGSUEN);
  double line_width = static_cast<double>(ink_pixels) / std::max(1, cv::countNonZero(skel));
  if (line_width > kMaxLineWidth * figure)
    throw InputError(where, "the ink is one blob, not lines: " + fmt(line_width / scale) +
                                " pixels thick on a figure " + fmt(figure / scale) +
                                " pixels across (lines must be under " + fmt(100 * kMaxLineWidth) +
                                "% of the figure's size)");
  // Gaps narrower than the line: closed, then thinned again.
  const int close = std::max(3, static_cast<int>(std::lround(line_width)) | 1);
  cv::morphologyEx(ink, ink, cv::MORPH_CLOSE, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(close, close)));
  // Holes smaller than a spur's square are ink (between lines drawn close together), unless
  // round (kRoundHole) and over two lines wide: a small head's inside. Filling those too
  // lost the heads of eval's stroke figures on paper (the heads are small there), which
  // then read upside down more often: of 200 such drawings, 29.5% were under 20 degrees
  // with round holes filled, 34.5% with them kept (eval --input image, random poses).
  {
    std::vector<std::vector<cv::Point>> contours;
    std::vector<cv::Vec4i> tree;
    cv::findContours(ink, contours, tree, cv::RETR_CCOMP, cv::CHAIN_APPROX_SIMPLE);
    const double max_hole = std::pow(std::max(kSpur * figure, 3.0 * line_width), 2);
    for (size_t k = 0; k < contours.size(); ++k) {
      if (tree[k][3] < 0) continue;
      const double area = cv::contourArea(contours[k]), perimeter = cv::arcLength(contours[k], true);
      if (area >= max_hole) continue;
      const bool round = perimeter > 0 && 4 * CV_PI * area / (perimeter * perimeter) > kRoundHole &&
                         area > std::pow(2.0 * line_width, 2);
      if (!round) cv::drawContours(ink, contours, static_cast<int>(k), cv::Scalar(255), cv::FILLED);
    }
  }
  cv::copyMakeBorder(ink, ink, 1, 1, 1, 1, cv::BORDER_CONSTANT, 0);
  cv::ximgproc::thinning(ink, skel, cv::ximgproc::THINNING_ZHANGSUEN);

  // 3-4. The graph, cleaned.
  Graph g = trace_graph(skel);
  constexpr size_t kMaxPieces = 400;
  if (g.edges.size() > kMaxPieces)
    throw InputError(where, "the ink is not a stick figure: its centre lines have " + std::to_string(g.edges.size()) +
                                " pieces between junctions (text, hatching or a photograph?)");
  Cleaning c;
  c.spur = static_cast<float>(std::max(kSpur * figure, 3.0 * line_width));
  c.gap = static_cast<float>(kGap * figure);
  c.reach = static_cast<float>(std::max(4.0 * line_width, 0.05 * figure));
  while (clean_once(g, c)) {
  }
  auto alive = [&] { return std::count_if(g.edges.begin(), g.edges.end(), [](const Edge& e) { return e.alive; }); };
  // 5. Too many for a figure: continue the straightest through their junctions.
  while (alive() > kMaxImageStrokes && (remove_stub(g, static_cast<float>(kStub * figure), c.reach) ||
                                        merge_straightest(g, c.reach, static_cast<float>(kStub * figure)))) {
    while (clean_once(g, c)) {
    }
  }

  ImageStrokes out;
  out.width = image.cols;
  out.height = image.rows;
  out.line_width = line_width / scale;
  std::vector<std::vector<glm::vec2>> lines;
  for (Edge& e : g.edges)
    if (e.alive && length(e.pts) >= c.spur) lines.push_back(e.pts);
  refine_forks(lines, ink, static_cast<float>(line_width), static_cast<float>(2 * line_width + 2),
               static_cast<float>(2 * line_width + 2), c.reach, static_cast<float>(kMaxForkShift * figure));
  // Back to the image's pixels (the border added before thinning taken off, the box's
  // corner added).
  for (auto& l : lines) {
    for (glm::vec2& p : l) p += origin - glm::vec2(1);
    out.strokes.push_back(thin_out(l, 2.0f, static_cast<float>(1 / scale)));
  }
  if (out.strokes.empty())
    throw InputError(where, "no lines found: the ink is only specks and short marks (" + std::to_string(ink_pixels) +
                                " pixels of ink)");
  return out;
}

namespace {

// The first sharp corner of an open polyline from one end: the point, at least a tenth
// of its length from either end, where the line turns by more than 60 degrees measured
// over a tenth of its length each way (its largest turn there); none on a closed or
// smooth line. An index into p.
std::optional<size_t> first_corner(const std::vector<glm::vec2>& p, bool from_start) {
  if (p.size() < 5 || p.front() == p.back()) return std::nullopt;
  std::vector<float> arc(p.size(), 0);
  for (size_t k = 1; k < p.size(); ++k) arc[k] = arc[k - 1] + glm::distance(p[k - 1], p[k]);
  const float len = arc.back(), w = 0.1f * len;
  if (len <= 0) return std::nullopt;
  const auto turn = [&](size_t k) {
    const glm::vec2 before = p[k] - point_at(p, arc[k] - w, true), after = point_at(p, arc[k] + w, true) - p[k];
    if (glm::length(before) <= 0 || glm::length(after) <= 0) return 0.0f;
    return std::acos(std::clamp(glm::dot(glm::normalize(before), glm::normalize(after)), -1.0f, 1.0f));
  };
  const float sharp = 60.0f * 3.14159265f / 180.0f;
  std::optional<size_t> best;
  float best_turn = sharp;
  for (size_t n = 0; n < p.size(); ++n) {
    const size_t k = from_start ? n : p.size() - 1 - n;
    if (arc[k] < w || arc[k] > len - w) continue;
    const float t = turn(k);
    if (t > best_turn)
      best_turn = t, best = k;
    else if (best && t < sharp)
      break;  // past the first corner
  }
  return best;
}

}  // namespace

namespace {

// Every way of joining two open strokes of `lines` that meet end to end (within 3 line
// widths) into one, in order of the pair: what a limb traced as two strokes at a corner was.
std::vector<std::vector<std::vector<glm::vec2>>> corner_joins(const std::vector<std::vector<glm::vec2>>& lines,
                                                              double line_width) {
  std::vector<std::vector<std::vector<glm::vec2>>> out;
  const float touch = static_cast<float>(std::max(3 * line_width, 4.0));
  for (size_t i = 0; i < lines.size(); ++i)
    for (size_t j = i + 1; j < lines.size(); ++j) {
      const auto& a = lines[i];
      const auto& b = lines[j];
      if (a.front() == a.back() || b.front() == b.back()) continue;
      for (int ends = 0; ends < 4; ++ends) {
        const bool a_last = ends & 1, b_first = !(ends & 2);
        if (glm::distance(a_last ? a.back() : a.front(), b_first ? b.front() : b.back()) > touch) continue;
        std::vector<glm::vec2> joined = a_last ? a : std::vector<glm::vec2>(a.rbegin(), a.rend());
        if (b_first)
          joined.insert(joined.end(), b.begin() + 1, b.end());
        else
          joined.insert(joined.end(), b.rbegin() + 1, b.rend());
        std::vector<std::vector<glm::vec2>> cut = lines;
        cut[i] = std::move(joined);
        cut.erase(cut.begin() + static_cast<long>(j));
        out.push_back(std::move(cut));
      }
    }
  return out;
}

// image_query's reading with parts attaching within `attach` (parse_query); nullopt when
// no reading makes a figure, `why` then the first reading's error.
std::optional<Query> read_traced(const ImageStrokes& traced, const std::string& where, float attach, std::string& why) {
  const auto parse = [&](const std::vector<std::vector<glm::vec2>>& lines) {
    nlohmann::json strokes = nlohmann::json::array();
    for (const auto& l : lines) {
      nlohmann::json pts = nlohmann::json::array();
      for (const glm::vec2& p : l) pts.push_back({p.x, p.y});
      strokes.push_back({{"points", pts}});
    }
    return parse_query({{"width", traced.width}, {"height", traced.height}, {"poses", {{{"strokes", strokes}}}}}, where,
                       attach);
  };
  const auto count = [](const Query& q, Part a, Part b) {
    int n = 0;
    for (const Stroke& st : q.poses[0].strokes) n += st.part == a || st.part == b;
    return n;
  };
  std::vector<std::vector<glm::vec2>> lines = traced.strokes;
  std::optional<Query> read;
  try {
    read = parse(lines);
  } catch (const InputError& e) {
    why = e.message();
  }
  // No leg read (or no figure at all): a spine that runs on into the legs drawn over each
  // other (a side view, the thigh at a corner to the spine) is one traced line. Split at
  // the first corner from each end in turn, longest stroke first, and kept if it then
  // reads with a leg.
  if (!read || count(*read, Part::kLeftLeg, Part::kRightLeg) == 0) {
    std::vector<size_t> order(lines.size());
    for (size_t i = 0; i < order.size(); ++i) order[i] = i;
    std::sort(order.begin(), order.end(), [&](size_t a, size_t b) { return length(lines[a]) > length(lines[b]); });
    bool split = false;
    for (size_t i : order) {
      for (bool from_start : {true, false}) {
        const std::optional<size_t> k = first_corner(lines[i], from_start);
        if (!k) continue;
        std::vector<std::vector<glm::vec2>> cut = lines;
        cut[i].assign(lines[i].begin(), lines[i].begin() + static_cast<long>(*k) + 1);
        cut.emplace_back(lines[i].begin() + static_cast<long>(*k), lines[i].end());
        try {
          Query q = parse(cut);
          if (count(q, Part::kLeftLeg, Part::kRightLeg) == 0) continue;
          read = std::move(q), lines = std::move(cut), split = true;
          break;
        } catch (const InputError&) {
        }
      }
      if (split) break;
    }
  }
  // Still no figure: two strokes meeting end to end at a corner (thigh and shin at a
  // bent knee, kept apart as strokes meeting at a corner are) may be one limb. Each such
  // pair joined in turn; the first that reads with a leg and a spine without a sharp
  // corner is kept, else the first that reads with a leg (a spine joined to a thigh).
  const auto spine_bends = [&](const Query& q, const std::vector<std::vector<glm::vec2>>& ls) {
    for (size_t k = 0; k < ls.size() && k < q.poses[0].strokes.size(); ++k)
      if (q.poses[0].strokes[k].part == Part::kSpine) return first_corner(ls[k], true).has_value();
    return false;
  };
  if (!read) {
    std::optional<Query> bent;
    std::vector<std::vector<glm::vec2>> bent_lines;
    for (std::vector<std::vector<glm::vec2>>& cut : corner_joins(lines, traced.line_width)) {
      try {
        Query q = parse(cut);
        if (count(q, Part::kLeftLeg, Part::kRightLeg) == 0) continue;
        if (!spine_bends(q, cut)) {
          read = std::move(q), lines = std::move(cut);
          break;
        }
        if (!bent) bent = std::move(q), bent_lines = std::move(cut);
      } catch (const InputError&) {
      }
    }
    if (!read && bent) read = std::move(bent), lines = std::move(bent_lines);
  }
  if (!read) return std::nullopt;
  // A spine read with a sharp corner ran on into a thigh (the legs drawn over each
  // other, and the shin traced apart where the two lines part): cut at its first corner
  // from the collar, the rest joined to the one stroke that goes on from its far end, if
  // that reads.
  for (size_t si = 0; si < lines.size() && si < read->poses[0].strokes.size(); ++si) {
    if (read->poses[0].strokes[si].part != Part::kSpine) continue;
    const std::vector<glm::vec2>& sp = lines[si];
    const Sketch2D& sk = read->poses[0].skeleton;
    const glm::vec2 collar(sk.joints[core::kCollar].x, -sk.joints[core::kCollar].y);
    const bool collar_first = glm::distance(sp.front(), collar) <= glm::distance(sp.back(), collar);
    const std::optional<size_t> k = first_corner(sp, collar_first);
    if (!k) break;
    std::vector<glm::vec2> spine(sp.begin(), sp.begin() + static_cast<long>(*k) + 1),
        rest(sp.begin() + static_cast<long>(*k), sp.end());
    if (!collar_first) {
      spine.assign(sp.begin() + static_cast<long>(*k), sp.end()),
          rest.assign(sp.begin(), sp.begin() + static_cast<long>(*k) + 1);
      std::reverse(rest.begin(), rest.end());
    }
    // rest runs from the corner to the spine's old far end.
    std::vector<std::vector<glm::vec2>> cut = lines;
    cut[si] = spine;
    std::optional<size_t> next;
    int nexts = 0;
    for (size_t j = 0; j < lines.size(); ++j) {
      if (j == si || lines[j].front() == lines[j].back()) continue;
      const float d =
          std::min(glm::distance(lines[j].front(), rest.back()), glm::distance(lines[j].back(), rest.back()));
      if (d < 0.1f * length(sp)) next = j, ++nexts;
    }
    if (nexts == 1) {
      std::vector<glm::vec2> on = lines[*next];
      if (glm::distance(on.back(), rest.back()) < glm::distance(on.front(), rest.back()))
        std::reverse(on.begin(), on.end());
      rest.insert(rest.end(), on.begin() + 1, on.end());
      cut[*next] = rest;
    } else if (nexts == 0) {
      cut.push_back(rest);
    } else {
      break;
    }
    try {
      Query q = parse(cut);
      if (count(q, Part::kLeftLeg, Part::kRightLeg) > 0) read = std::move(q), lines = std::move(cut);
    } catch (const InputError&) {
    }
    break;
  }
  // One arm (or leg) read: an image shows one line where two limbs were drawn over each
  // other, as in a side view; the other takes the same line.
  for (const auto& [a, b] : {std::pair{Part::kLeftArm, Part::kRightArm}, std::pair{Part::kLeftLeg, Part::kRightLeg}}) {
    if (count(*read, a, b) != 1) continue;
    for (const Stroke& st : read->poses[0].strokes)
      if (st.part == a || st.part == b) lines.push_back(st.canvas_points);
    try {
      read = parse(lines);
    } catch (const InputError&) {
      lines.pop_back();  // the one limb stays one
    }
  }
  return read;
}

}  // namespace

Query image_query(const ImageStrokes& traced, const std::string& where) {
  const auto too_many = [&] {
    return InputError(where, std::to_string(traced.strokes.size()) + " strokes traced, more than a stick figure's " +
                                 std::to_string(kMaxImageStrokes) +
                                 " (spine, head, two arms, two legs): are there other drawings, text or shading on "
                                 "the page? (--image-debug shows what was read)");
  };
  // One or two strokes more than a figure's may be limbs bent sharply, each traced as two
  // strokes meeting at a corner: read_traced joins one such pair when the strokes do not
  // read; with two too many, each pair is joined first in turn.
  if (traced.strokes.size() > kMaxImageStrokes + 2) throw too_many();
  std::vector<ImageStrokes> tries;
  if (traced.strokes.size() == kMaxImageStrokes + 2) {
    for (std::vector<std::vector<glm::vec2>>& joined : corner_joins(traced.strokes, traced.line_width))
      tries.push_back({traced.width, traced.height, std::move(joined), traced.line_width});
  } else {
    tries.push_back(traced);
  }
  // Strokes traced from ink meet where the ink does: first read with parts attaching
  // close to the spine's ends, then, when nothing reads so (strokes apart on the paper),
  // as hand-drawn strokes are.
  std::string why;
  for (const float attach : {kTightAttach, kPartAttach})
    for (const ImageStrokes& t : tries)
      if (std::optional<Query> q = read_traced(t, where, attach, why)) return *std::move(q);
  if (traced.strokes.size() > kMaxImageStrokes) throw too_many();
  throw InputError(
      where, "the " + std::to_string(traced.strokes.size()) + " strokes traced do not make a stick figure: " + why);
}

std::optional<Sketch2D> read_pencil_drawing(const std::vector<std::vector<glm::vec2>>& strokes, uint32_t seed) {
  glm::vec2 lo(1e30f), hi(-1e30f);
  for (const auto& st : strokes)
    for (const glm::vec2& p : st) lo = glm::min(lo, p), hi = glm::max(hi, p);
  if (!(lo.x <= hi.x)) return std::nullopt;
  const glm::vec2 margin(0.15f * std::max(hi.x - lo.x, hi.y - lo.y) + 10.0f);
  const glm::vec2 origin = lo - margin, size = hi - lo + 2.0f * margin;
  std::vector<std::vector<glm::vec2>> page = strokes;
  for (auto& st : page)
    for (glm::vec2& p : st) p -= origin;
  const cv::Mat image = draw_pencil(page, size.x, size.y, pencil_style(seed));
  try {
    const Query q = image_query(trace_strokes(image, "eval drawing"), "eval drawing");
    Sketch2D s = q.poses.at(0).skeleton;
    const float sx = static_cast<float>(image.cols) / size.x, sy = static_cast<float>(image.rows) / size.y;
    for (glm::vec2& j : s.joints) j = glm::vec2(j.x / sx + origin.x, j.y / sy - origin.y);  // y up
    return s;
  } catch (const InputError&) {
    return std::nullopt;
  }
}

cv::Mat draw_reading(const cv::Mat& image, const Query& query) {
  cv::Mat out;
  if (image.channels() == 1)
    cv::cvtColor(image, out, cv::COLOR_GRAY2BGR);
  else
    out = image.clone();
  out = out * 0.45 + cv::Scalar(140, 140, 140);  // faded, so the strokes stand out
  const double s = std::max(out.cols, out.rows) / 800.0;
  const int thick = std::max(2, static_cast<int>(std::lround(3 * s)));
  // BGR per part: spine, head, left arm, right arm, left leg, right leg.
  const cv::Scalar colours[] = {{200, 90, 20},  {160, 40, 160}, {30, 30, 220},
                                {20, 140, 250}, {40, 160, 40},  {150, 150, 0}};
  if (query.poses.empty()) return out;
  const KeyPose& pose = query.poses[0];
  for (const Stroke& st : pose.strokes) {
    std::vector<cv::Point> pts;
    for (const glm::vec2& p : st.canvas_points)
      pts.push_back({static_cast<int>(std::lround(p.x)), static_cast<int>(std::lround(p.y))});
    const cv::Scalar col = colours[static_cast<int>(st.part)];
    cv::polylines(out, pts, false, col, thick, cv::LINE_AA);
    const cv::Point at = pts[pts.size() / 2] + cv::Point(thick * 2, -thick * 2);
    cv::putText(out, to_string(st.part), at, cv::FONT_HERSHEY_SIMPLEX, 0.5 * s, col, std::max(1, thick / 2),
                cv::LINE_AA);
  }
  // The skeleton's joints (Sketch2D has y up: the canvas's y negated).
  for (int j = 0; j < core::kJoints; ++j) {
    if (!pose.skeleton.present[j]) continue;
    const glm::vec2 p = pose.skeleton.joints[j];
    const cv::Point c(static_cast<int>(std::lround(p.x)), static_cast<int>(std::lround(-p.y)));
    cv::circle(out, c, thick + 2, cv::Scalar(0, 0, 0), cv::FILLED, cv::LINE_AA);
    cv::circle(out, c, thick, cv::Scalar(255, 255, 255), cv::FILLED, cv::LINE_AA);
  }
  return out;
}

}  // namespace s2m::engine
