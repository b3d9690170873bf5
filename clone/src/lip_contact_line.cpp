// §2.3 Lip contact line, eq. 19 (Noh & Neumann 2001).
//
// The paper's meshes close the mouth with duplicated vertices; open-slit
// meshes (ICT, MakeHuman's open variant) have a mouth boundary loop instead,
// whose two halves between the corners are the upper and lower lip lines.
// Both lines are parametrised by normalised arc length from corner to
// corner; eq. 19 interpolates a polyline at a parameter. The target's lines
// are moved onto the deformed source's only while the enclosing source
// triangles are found; the same displacement spreads ring by ring while any
// triangle is flipped.
#include "exclone/clone/lip_contact_line.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <queue>

#include "exclone/core/errors.h"
#include "exclone/core/geometry.h"

namespace exclone::clone {
namespace {

std::vector<double> ArcLengthParameters(const Vertices& p,
                                        const std::vector<int>& line) {
  std::vector<double> s(line.size(), 0.0);
  for (std::size_t i = 1; i < line.size(); ++i) {
    s[i] = s[i - 1] + (p.row(line[i]) - p.row(line[i - 1])).norm();
  }
  const double total = s.empty() ? 0.0 : s.back();
  for (double& v : s) v = total > 0 ? v / total : 0.0;
  return s;
}

int NearestVertex(const Vertices& p, const std::vector<int>& among,
                  const Vec3& q, double* distance = nullptr) {
  int best = -1;
  double best_d = std::numeric_limits<double>::infinity();
  for (int v : among) {
    const double d = (p.row(v).transpose() - q).squaredNorm();
    if (d < best_d) {
      best_d = d;
      best = v;
    }
  }
  if (distance) *distance = std::sqrt(best_d);
  return best;
}

double MeanUp(const Vertices& p, const std::vector<int>& line, const Vec3& up) {
  double s = 0;
  for (int v : line) s += p.row(v).dot(up.transpose());
  return line.empty() ? 0.0 : s / static_cast<double>(line.size());
}

bool FindDuplicated(const Mesh& mesh, const std::optional<Vec3>& cr,
                    const std::optional<Vec3>& cl, const LipOptions& o,
                    LipLines* out) {
  const Vertices& p = mesh.positions;
  auto groups = DuplicateVertexGroups(p, o.duplicate_tolerance);
  // Only vertices of the mesh's polygons: a topology restricted to one part
  // (the skin of a target with eyeballs) keeps the other parts' vertices,
  // whose coincident pairs are no lips.
  for (auto& g : groups) {
    g.erase(std::remove_if(g.begin(), g.end(),
                           [&](VertexId v) { return mesh.topology.VertexFaces(v).empty(); }),
            g.end());
  }
  groups.erase(std::remove_if(groups.begin(), groups.end(),
                              [](const std::vector<VertexId>& g) { return g.size() < 2; }),
               groups.end());
  if (groups.empty()) return false;
  Vec3 axis = Vec3::UnitX(), origin = Vec3::Zero();
  double width = 0;
  if (cr && cl) {
    origin = *cr;
    axis = *cl - *cr;
    width = axis.norm();
    if (width > 0) axis /= width;
  }
  struct G {
    double key;
    int upper, lower;
  };
  std::vector<G> kept;
  for (const auto& g : groups) {
    const Vec3 q = p.row(g.front().value()).transpose();
    if (width > 0) {
      const double t = (q - origin).dot(axis);
      const double off = (q - origin - t * axis).norm();
      if (t < -0.1 * width || t > 1.1 * width || off > 0.3 * width) continue;
    }
    // The paper: neighbours above → upper lip vertex, below → lower.
    int upper = -1, lower = -1;
    double hi = -1e300, lo = 1e300;
    for (VertexId v : g) {
      double sum = 0;
      int k = 0;
      for (int u : mesh.topology.VertexNeighbors(v)) {
        sum += (p.row(u) - p.row(v.value())).dot(o.up.transpose());
        ++k;
      }
      const double m = k ? sum / k : 0.0;
      if (m > hi) {
        hi = m;
        upper = v.value();
      }
      if (m < lo) {
        lo = m;
        lower = v.value();
      }
    }
    if (upper == lower) continue;
    kept.push_back({(q - origin).dot(axis), upper, lower});
  }
  if (kept.size() < 2) return false;
  std::sort(kept.begin(), kept.end(),
            [](const G& a, const G& b) { return a.key < b.key; });
  LipLines lines;
  lines.kind = LipLines::Kind::kDuplicated;
  for (const G& g : kept) {
    lines.upper.push_back(g.upper);
    lines.lower.push_back(g.lower);
    lines.duplicate_groups.push_back({g.upper, g.lower});
  }
  // The mouth corners are usually single vertices where the two lips meet,
  // just beyond the last duplicated pair: a common neighbour of both members
  // that lies further out along the mouth axis.
  std::vector<char> grouped(p.rows(), 0);
  for (const auto& g : groups) {
    for (VertexId v : g) grouped[v.value()] = 1;
  }
  auto corner_beyond = [&](const G& end, double direction) {
    int best = -1;
    double best_key = end.key;
    for (int u : mesh.topology.VertexNeighbors(VertexId(end.upper))) {
      if (grouped[u]) continue;
      bool shared = false;
      for (int w : mesh.topology.VertexNeighbors(VertexId(end.lower))) {
        shared |= (w == u);
      }
      const double key = (p.row(u).transpose() - origin).dot(axis);
      if (shared && direction * (key - best_key) > 0) {
        best = u;
        best_key = key;
      }
    }
    return best;
  };
  const int right = corner_beyond(kept.front(), -1.0);
  const int left = corner_beyond(kept.back(), 1.0);
  if (right >= 0) {
    lines.upper.insert(lines.upper.begin(), right);
    lines.lower.insert(lines.lower.begin(), right);
  }
  if (left >= 0) {
    lines.upper.push_back(left);
    lines.lower.push_back(left);
  }
  lines.corner_right = lines.upper.front();
  lines.corner_left = lines.upper.back();
  lines.upper_param = ArcLengthParameters(p, lines.upper);
  lines.lower_param = ArcLengthParameters(p, lines.lower);
  *out = std::move(lines);
  return true;
}

bool FindOpenSlit(const Mesh& mesh, const Vec3& cr, const Vec3& cl,
                  const LipOptions& o, LipLines* out) {
  const Vertices& p = mesh.positions;
  const double width = (cl - cr).norm();
  const auto loops = mesh.topology.BoundaryLoops();
  int best = -1;
  double best_cost = std::numeric_limits<double>::infinity();
  for (std::size_t l = 0; l < loops.size(); ++l) {
    std::vector<int> ids;
    for (VertexId v : loops[l]) ids.push_back(v.value());
    double dr, dl;
    NearestVertex(p, ids, cr, &dr);
    NearestVertex(p, ids, cl, &dl);
    if (dr + dl < best_cost) {
      best_cost = dr + dl;
      best = static_cast<int>(l);
    }
  }
  // The slit must pass near both corners (within a quarter mouth width).
  if (best < 0 || best_cost > 0.5 * width) return false;
  std::vector<int> loop;
  for (VertexId v : loops[best]) loop.push_back(v.value());
  const int r = NearestVertex(p, loop, cr), l = NearestVertex(p, loop, cl);
  if (r == l) return false;
  const int n = static_cast<int>(loop.size());
  const int ir = static_cast<int>(std::find(loop.begin(), loop.end(), r) - loop.begin());
  std::vector<int> forward{r}, backward{r};
  for (int k = 1; k < n; ++k) {
    const int v = loop[(ir + k) % n];
    forward.push_back(v);
    if (v == l) break;
  }
  for (int k = 1; k < n; ++k) {
    const int v = loop[(ir - k + n) % n];
    backward.push_back(v);
    if (v == l) break;
  }
  LipLines lines;
  lines.kind = LipLines::Kind::kOpenSlit;
  const bool forward_up = MeanUp(p, forward, o.up) >= MeanUp(p, backward, o.up);
  lines.upper = forward_up ? forward : backward;
  lines.lower = forward_up ? backward : forward;
  lines.corner_right = r;
  lines.corner_left = l;
  lines.upper_param = ArcLengthParameters(p, lines.upper);
  lines.lower_param = ArcLengthParameters(p, lines.lower);
  *out = std::move(lines);
  return true;
}

}  // namespace

bool LipOptions::Check(std::string* why) const {
  auto fail = [&](const char* m) {
    if (why) *why = m;
    return false;
  };
  if (!(duplicate_tolerance >= 0)) return fail("duplicate_tolerance < 0");
  if (!(lip_region_radius > 0)) return fail("lip_region_radius must be > 0");
  if (max_propagation_rings < 0) return fail("max_propagation_rings < 0");
  if (!up.allFinite() || up.norm() < 1e-12) return fail("up must be non-zero");
  return true;
}

LipLines FindLipLines(const Mesh& mesh, const std::optional<Vec3>& corner_right,
                      const std::optional<Vec3>& corner_left,
                      const LipOptions& options) {
  LipLines lines;
  if (mesh.topology.empty()) return lines;
  if (FindDuplicated(mesh, corner_right, corner_left, options, &lines)) {
    return lines;
  }
  if (corner_right && corner_left &&
      FindOpenSlit(mesh, *corner_right, *corner_left, options, &lines)) {
    return lines;
  }
  return LipLines{};
}

Vec3 PointAtParameter(const Vertices& positions, const std::vector<int>& line,
                      const std::vector<double>& param, double s) {
  if (line.empty()) throw InvalidInputError("PointAtParameter: empty line");
  if (s <= param.front()) return positions.row(line.front()).transpose();
  if (s >= param.back()) return positions.row(line.back()).transpose();
  const auto it = std::upper_bound(param.begin(), param.end(), s);
  const std::size_t n1 = static_cast<std::size_t>(it - param.begin());
  const std::size_t n0 = n1 - 1;
  const double tn = param[n0], tn1 = param[n1];
  const double span = tn1 - tn;
  if (!(span > 0)) return positions.row(line[n0]).transpose();
  // (19): c = 3D(t_{n+1})·(s − t_n)/(t_{n+1} − t_n)
  //         + 3D(t_n)·(t_{n+1} − s)/(t_{n+1} − t_n)
  return (positions.row(line[n1]).transpose() * (s - tn) +
          positions.row(line[n0]).transpose() * (tn1 - s)) /
         span;
}

std::vector<int> LabelLipRegions(const Mesh& mesh, const LipLines& lines,
                                 const LipOptions& options) {
  const int n = mesh.num_vertices();
  std::vector<int> label(n, 0);
  if (!lines.found()) return label;
  const Vertices& p = mesh.positions;
  const double width =
      (p.row(lines.corner_left) - p.row(lines.corner_right)).norm();
  const double radius = options.lip_region_radius * width;
  // Two Dijkstra runs over the edges (one per lip), bounded by the radius.
  auto distances = [&](const std::vector<int>& seeds) {
    std::vector<double> d(n, std::numeric_limits<double>::infinity());
    using Item = std::pair<double, int>;
    std::priority_queue<Item, std::vector<Item>, std::greater<Item>> q;
    for (int v : seeds) {
      if (v == lines.corner_left || v == lines.corner_right) continue;
      d[v] = 0;
      q.push({0.0, v});
    }
    while (!q.empty()) {
      const auto [dv, v] = q.top();
      q.pop();
      if (dv > d[v] || dv > radius) continue;
      for (int u : mesh.topology.VertexNeighbors(VertexId(v))) {
        const double du = dv + (p.row(u) - p.row(v)).norm();
        if (du < d[u] && du <= radius) {
          d[u] = du;
          q.push({du, u});
        }
      }
    }
    return d;
  };
  const std::vector<double> du = distances(lines.upper);
  const std::vector<double> dl = distances(lines.lower);
  for (int v = 0; v < n; ++v) {
    if (du[v] <= radius && du[v] < dl[v]) label[v] = 1;
    if (dl[v] <= radius && dl[v] < du[v]) label[v] = -1;
  }
  for (int v : lines.upper) label[v] = 1;
  for (int v : lines.lower) label[v] = -1;
  label[lines.corner_left] = 0;
  label[lines.corner_right] = 0;
  return label;
}

LipSeparation MeasureLipSeparation(const Vertices& positions,
                                   const LipLines& lines, const Vec3& up,
                                   double margin) {
  LipSeparation r;
  if (!lines.found() || lines.upper.empty() || lines.lower.empty()) return r;
  const Vec3 u = up.normalized();
  // Parameters of the deformed lines (arc length changes as the lips move,
  // but the correspondence along them is the neutral one).
  constexpr int kSamples = 21;
  r.min = std::numeric_limits<double>::infinity();
  for (int k = 0; k < kSamples; ++k) {
    const double s = margin + (1.0 - 2.0 * margin) * k / (kSamples - 1);
    const Vec3 a = PointAtParameter(positions, lines.upper, lines.upper_param, s);
    const Vec3 b = PointAtParameter(positions, lines.lower, lines.lower_param, s);
    const double gap = (a - b).dot(u);
    r.min = std::min(r.min, gap);
    r.mean += gap / kSamples;
  }
  r.valid = true;
  return r;
}

bool LipContactOptions::Check(std::string* why) const {
  auto fail = [&](const char* m) {
    if (why) *why = m;
    return false;
  };
  if (samples < 2) return fail("lip contact samples must be >= 2");
  if (!(falloff > 0)) return fail("lip contact falloff must be > 0");
  if (passes < 1) return fail("lip contact passes must be >= 1");
  return true;
}

namespace {

// The two vertices of `line` that bracket parameter s, and the weight of
// the second (eq. 19).
void Bracket(const std::vector<int>& line, const std::vector<double>& param,
             double s, int* v0, int* v1, float* t) {
  const auto it = std::upper_bound(param.begin(), param.end(), s);
  std::size_t n1 = static_cast<std::size_t>(it - param.begin());
  n1 = std::clamp<std::size_t>(n1, 1, line.size() - 1);
  const std::size_t n0 = n1 - 1;
  const double span = param[n1] - param[n0];
  *v0 = line[n0];
  *v1 = line[n1];
  *t = span > 0 ? static_cast<float>(std::clamp((s - param[n0]) / span, 0.0, 1.0))
                : 0.0f;
}

}  // namespace

LipContact BuildLipContact(const Mesh& mesh, const LipLines& lines,
                           const Vec3& up, const LipContactOptions& options) {
  std::string why;
  if (!options.Check(&why)) throw InvalidInputError("lip contact: " + why);
  LipContact c;
  if (!lines.found() || lines.upper.size() < 2 || lines.lower.size() < 2) {
    return c;
  }
  c.up = up.normalized();
  c.passes = options.passes;
  const int k = options.samples;
  for (int i = 0; i < k; ++i) {
    const double s = static_cast<double>(i) / (k - 1);
    int a, b;
    float t;
    Bracket(lines.upper, lines.upper_param, s, &a, &b, &t);
    c.upper0.push_back(a);
    c.upper1.push_back(b);
    c.upper_t.push_back(t);
    Bracket(lines.lower, lines.lower_param, s, &a, &b, &t);
    c.lower0.push_back(a);
    c.lower1.push_back(b);
    c.lower_t.push_back(t);
  }
  const Vertices& p = mesh.positions;
  const int n = mesh.num_vertices();
  const double width =
      (p.row(lines.corner_left) - p.row(lines.corner_right)).norm();
  const double radius = options.falloff * width;
  if (!(radius > 0)) return LipContact{};
  // Per lip: Dijkstra from its line (corners excluded), remembering the
  // parameter of the line vertex each distance started from.
  auto run = [&](const std::vector<int>& line, const std::vector<double>& param,
                 std::vector<double>* d, std::vector<double>* at) {
    d->assign(n, std::numeric_limits<double>::infinity());
    at->assign(n, 0.0);
    using Item = std::pair<double, int>;
    std::priority_queue<Item, std::vector<Item>, std::greater<Item>> q;
    for (std::size_t i = 0; i < line.size(); ++i) {
      const int v = line[i];
      if (v == lines.corner_left || v == lines.corner_right) continue;
      (*d)[v] = 0;
      (*at)[v] = param[i];
      q.push({0.0, v});
    }
    while (!q.empty()) {
      const auto [dv, v] = q.top();
      q.pop();
      if (dv > (*d)[v]) continue;
      for (int u : mesh.topology.VertexNeighbors(VertexId(v))) {
        const double du = dv + (p.row(u) - p.row(v)).norm();
        if (du < (*d)[u] && du < radius) {
          (*d)[u] = du;
          (*at)[u] = (*at)[v];
          q.push({du, u});
        }
      }
    }
  };
  std::vector<double> du, dl, su, sl;
  run(lines.upper, lines.upper_param, &du, &su);
  run(lines.lower, lines.lower_param, &dl, &sl);
  for (int v = 0; v < n; ++v) {
    if (v == lines.corner_left || v == lines.corner_right) continue;
    const bool upper = du[v] < radius && du[v] <= dl[v];
    const bool lower = dl[v] < radius && dl[v] < du[v];
    if (!upper && !lower) continue;
    const double d = upper ? du[v] : dl[v];
    const double s = upper ? su[v] : sl[v];
    const double w = (1 - d / radius) * (1 - d / radius);
    c.vertex.push_back(v);
    c.at.push_back(static_cast<float>(s * (k - 1)));
    c.weight.push_back(static_cast<float>(upper ? w : -w));
  }
  // The duplicated members of a closed mouth sit on both lines at distance
  // 0 from both: the loop above gives them to the upper lip; put each
  // lower-line vertex back on its own lip.
  std::vector<char> on_lower(n, 0);
  for (int v : lines.lower) on_lower[v] = 1;
  for (int v : lines.upper) on_lower[v] = 0;
  for (std::size_t i = 0; i < c.vertex.size(); ++i) {
    if (on_lower[c.vertex[i]]) c.weight[i] = -std::abs(c.weight[i]);
  }
  c.SetNeutral(mesh.positions);
  return c;
}

void LipContact::SetNeutral(const Vertices& neutral) {
  const std::size_t k = upper0.size();
  upper_h0.resize(k);
  lower_h0.resize(k);
  auto height = [&](int v) { return neutral.row(v).dot(up.transpose()); };
  for (std::size_t j = 0; j < k; ++j) {
    upper_h0[j] = static_cast<float>((1 - upper_t[j]) * height(upper0[j]) +
                                     upper_t[j] * height(upper1[j]));
    lower_h0[j] = static_cast<float>((1 - lower_t[j]) * height(lower0[j]) +
                                     lower_t[j] * height(lower1[j]));
  }
}

int LipContact::Resolve(float* motion) const {
  if (empty()) return 0;
  const std::size_t k = upper0.size();
  // The deficits live on the stack for the usual sample counts (33 by
  // default): Resolve runs once per frame in live playback.
  constexpr std::size_t kStack = 256;
  float stack[kStack];
  std::vector<float> heap;
  float* deficit = stack;
  if (k > kStack) {
    heap.resize(k);
    deficit = heap.data();
  }
  const float ux = static_cast<float>(up.x()), uy = static_cast<float>(up.y()),
              uz = static_cast<float>(up.z());
  // Height change of vertex v along up (the neutral heights are stored).
  auto lift = [&](int v) {
    const std::size_t i = 3 * static_cast<std::size_t>(v);
    return motion[i] * ux + motion[i + 1] * uy + motion[i + 2] * uz;
  };
  int overlapping = 0;
  for (int pass = 0; pass < passes; ++pass) {
    bool any = false;
    for (std::size_t j = 0; j < k; ++j) {
      const float hu = upper_h0[j] + (1 - upper_t[j]) * lift(upper0[j]) +
                       upper_t[j] * lift(upper1[j]);
      const float hl = lower_h0[j] + (1 - lower_t[j]) * lift(lower0[j]) +
                       lower_t[j] * lift(lower1[j]);
      deficit[j] = std::max(0.0f, hl - hu);
      if (deficit[j] > 0) {
        any = true;
        if (pass == 0) ++overlapping;
      }
    }
    if (!any) break;
    for (std::size_t i = 0; i < vertex.size(); ++i) {
      const std::size_t j0 = std::min(static_cast<std::size_t>(at[i]), k - 2);
      const float t = std::clamp(at[i] - static_cast<float>(j0), 0.0f, 1.0f);
      const float push =
          0.5f * weight[i] * ((1 - t) * deficit[j0] + t * deficit[j0 + 1]);
      if (push == 0) continue;
      const std::size_t at = 3 * static_cast<std::size_t>(vertex[i]);
      motion[at] += push * ux;
      motion[at + 1] += push * uy;
      motion[at + 2] += push * uz;
    }
  }
  return overlapping;
}

int CountFlippedTriangles(const MeshTopology& topology, const Vertices& before,
                          const Vertices& after) {
  const Triangles& t = topology.triangles();
  int flipped = 0;
  for (Eigen::Index i = 0; i < t.rows(); ++i) {
    auto normal = [&](const Vertices& p) {
      const Vec3 a = p.row(t(i, 0)).transpose();
      return Vec3((p.row(t(i, 1)).transpose() - a)
                      .cross(p.row(t(i, 2)).transpose() - a));
    };
    if (normal(before).dot(normal(after)) < 0) ++flipped;
  }
  return flipped;
}

Vertices AlignLipLines(const Mesh& target, const LipLines& target_lines,
                       const Vertices& onto_positions,
                       const LipLines& onto_lines, const LipOptions& options,
                       LipAlignmentSummary* summary) {
  LipAlignmentSummary s;
  const int n = target.num_vertices();
  Vertices moved = target.positions;
  if (!target_lines.found() || !onto_lines.found()) {
    if (summary) *summary = s;
    return moved;
  }
  Vertices d = Vertices::Zero(n, 3);
  std::vector<char> in(n, 0);
  auto place = [&](const std::vector<int>& line, const std::vector<double>& t,
                   const std::vector<int>& onto, const std::vector<double>& so) {
    for (std::size_t i = 0; i < line.size(); ++i) {
      const Vec3 c = PointAtParameter(onto_positions, onto, so, t[i]);  // (19)
      d.row(line[i]) = c.transpose() - target.positions.row(line[i]);
      in[line[i]] = 1;
    }
  };
  place(target_lines.upper, target_lines.upper_param, onto_lines.upper,
        onto_lines.upper_param);
  place(target_lines.lower, target_lines.lower_param, onto_lines.lower,
        onto_lines.lower_param);
  moved = target.positions + d;
  // Only triangles with a moved vertex can flip: count over those.
  const Triangles& tris = target.topology.triangles();
  auto count_flips = [&]() {
    int flipped = 0;
    for (Eigen::Index i = 0; i < tris.rows(); ++i) {
      if (!in[tris(i, 0)] && !in[tris(i, 1)] && !in[tris(i, 2)]) continue;
      const Vec3 a0 = target.positions.row(tris(i, 0)).transpose();
      const Vec3 n0 = (target.positions.row(tris(i, 1)).transpose() - a0)
                          .cross(target.positions.row(tris(i, 2)).transpose() - a0);
      const Vec3 a1 = moved.row(tris(i, 0)).transpose();
      const Vec3 n1 = (moved.row(tris(i, 1)).transpose() - a1)
                          .cross(moved.row(tris(i, 2)).transpose() - a1);
      if (n0.dot(n1) < 0) ++flipped;
    }
    return flipped;
  };
  s.flipped_before = count_flips();
  s.flipped_after = s.flipped_before;
  std::vector<int> frontier;
  for (int v = 0; v < n; ++v) {
    if (in[v]) frontier.push_back(v);
  }
  while (s.flipped_after > 0 && s.rings < options.max_propagation_rings) {
    // The next ring takes the mean displacement of its moved neighbours.
    std::vector<int> next;
    for (int v : frontier) {
      for (int u : target.topology.VertexNeighbors(VertexId(v))) {
        if (!in[u]) {
          in[u] = 2;  // pending
          next.push_back(u);
        }
      }
    }
    if (next.empty()) break;
    for (int u : next) {
      Vec3 sum = Vec3::Zero();
      int k = 0;
      for (int w : target.topology.VertexNeighbors(VertexId(u))) {
        if (in[w] == 1) {
          sum += d.row(w).transpose();
          ++k;
        }
      }
      if (k) d.row(u) = (sum / k).transpose();
    }
    for (int u : next) in[u] = 1;
    frontier = next;
    ++s.rings;
    moved = target.positions + d;
    s.flipped_after = count_flips();
  }
  if (summary) *summary = s;
  return moved;
}

}  // namespace exclone::clone
