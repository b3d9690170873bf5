// Tessellation of the analytic head (regular and jittered grids in (u, v))
// with a duplicated lip contact line, and the assembly of SynthHead.
#include "exclone/synth/procedural_head.h"

#include "exclone/core/errors.h"
#include "exclone/synth/expressions.h"

#include <algorithm>
#include <cmath>
#include <random>

#include "head_model.h"
#include "landmarks.h"
#include <Eigen/Geometry>

namespace exclone::synth {
namespace {

// A uniform double in [0, 1) from the raw 64-bit output: std::mt19937_64 is
// specified exactly by the standard, the distributions are not, so this
// keeps seeded heads identical across standard libraries.
double Uniform01(std::mt19937_64& rng) {
  return static_cast<double>(rng() >> 11) * 0x1.0p-53;
}

// Grid lines 0..n (rows) or 0..n−1 (columns) uniform, with the line nearest
// to each `snap` value moved onto it. Returns the indices of the snapped
// lines in `snapped`.
std::vector<double> Lines(int count,
                          double offset,
                          double spacing,
                          const std::vector<double>& snap,
                          std::vector<int>* snapped) {
  std::vector<double> lines(static_cast<std::size_t>(count));
  for (int i = 0; i < count; ++i) lines[i] = offset + i * spacing;
  snapped->clear();
  for (double s : snap) {
    const int i = std::clamp(
        static_cast<int>(std::lround((s - offset) / spacing)), 0, count - 1);
    lines[i] = s;
    snapped->push_back(i);
  }
  return lines;
}

// Smallest interior angle of triangle (a, b, c), radians.
double MinAngle(const Vertices& x, int a, int b, int c) {
  const int ids[3] = {a, b, c};
  double smallest = 3.2;
  for (int k = 0; k < 3; ++k) {
    const Vec3 p = x.row(ids[k]);
    const Vec3 e1 = Vec3(x.row(ids[(k + 1) % 3])) - p;
    const Vec3 e2 = Vec3(x.row(ids[(k + 2) % 3])) - p;
    smallest = std::min(smallest, std::atan2(e1.cross(e2).norm(), e1.dot(e2)));
  }
  return smallest;
}

struct Grid {
  int rows = 0;     // rows 1..rows below the pole (row `rows` is the neck)
  int columns = 0;  // per row
  int mouth_row = 0, corner_right = 0, corner_left = 0;
  std::vector<Vec2> uv;  // pole, then row-major rows 1..rows
};

Grid BuildGrid(const HeadOptions& options) {
  const Eigen::Vector3d mouth = MouthParameters(options.style);
  const bool jittered = options.tessellation == Tessellation::kJittered;
  Grid g;
  g.columns = jittered
                  ? static_cast<int>(std::lround(options.resolution * 1.27)) | 1
                  : options.resolution;
  g.rows = std::max(8, static_cast<int>(std::lround(g.columns * 2.0 / 3.0)));
  if (jittered) g.rows += 1;

  std::vector<int> snapped;
  const double du = 1.0 / g.columns;
  // Jittered grids start half a column off so even their unjittered lines
  // differ from the regular grid's.
  const std::vector<double> cols = Lines(g.columns, jittered ? 0.5 * du : 0.0,
                                         du, {mouth[0], mouth[1]}, &snapped);
  g.corner_right = snapped[0];
  g.corner_left = snapped[1];
  const std::vector<double> rows =
      Lines(g.rows + 1, 0.0, 1.0 / g.rows, {mouth[2]}, &snapped);
  g.mouth_row = snapped[0];
  if (g.mouth_row <= 0 || g.mouth_row >= g.rows ||
      g.corner_left - g.corner_right < 2) {
    throw InvalidInputError("MakeHead: resolution " +
                            std::to_string(options.resolution) +
                            " is too coarse to hold the mouth");
  }

  std::mt19937_64 rng(options.seed);
  const double jitter = jittered ? 0.3 : 0.0;
  g.uv.reserve(1 + static_cast<std::size_t>(g.rows) * g.columns);
  g.uv.emplace_back(0.5, 0.0);
  for (int i = 1; i <= g.rows; ++i) {
    for (int j = 0; j < g.columns; ++j) {
      double u = cols[j], v = rows[i];
      // Random numbers are drawn for every vertex so a constraint never
      // shifts the sequence of the others.
      const double ju = jitter * (2 * Uniform01(rng) - 1);
      const double jv = jitter * (2 * Uniform01(rng) - 1);
      const bool corner =
          i == g.mouth_row && (j == g.corner_left || j == g.corner_right);
      if (!corner) u += ju * du;
      if (i != g.mouth_row && i != g.rows) v += jv / g.rows;
      g.uv.emplace_back(u - std::floor(u), v);
    }
  }
  return g;
}

}  // namespace

bool HeadOptions::Check(std::string* why) const {
  if (resolution < 24 || resolution > 1024) {
    if (why) {
      *why =
          "resolution must be in [24, 1024], got " + std::to_string(resolution);
    }
    return false;
  }
  return true;
}

const SynthLandmark& SynthHead::Landmark(const std::string& name) const {
  for (const SynthLandmark& l : landmarks) {
    if (l.name == name) return l;
  }
  throw InvalidInputError("SynthHead has no landmark '" + name + "'");
}

Vec3 HeadSurfacePoint(HeadStyle style, const Vec2& parameter) {
  const double u = parameter.x() - std::floor(parameter.x());
  return internal::SurfacePoint(internal::Params(style), u, parameter.y());
}

Eigen::Vector3d MouthParameters(HeadStyle style) {
  const internal::StyleParams& p = internal::Params(style);
  return {internal::UFromTheta(-p.mouth_half_theta),
          internal::UFromTheta(p.mouth_half_theta),
          internal::VFromElevation(p.mouth_e)};
}

SynthHead MakeHead(const HeadOptions& options) {
  std::string why;
  if (!options.Check(&why)) throw InvalidInputError("MakeHead: " + why);
  const Grid g = BuildGrid(options);
  const bool jittered = options.tessellation == Tessellation::kJittered;

  SynthHead head;
  head.style = options.style;
  head.parameters = g.uv;
  head.lip_side.assign(g.uv.size(), 0);
  auto id = [&](int i, int j) {
    j = (j % g.columns + g.columns) % g.columns;
    return i == 0 ? 0 : 1 + (i - 1) * g.columns + j;
  };
  // Lower-lip copies of the contact line's interior vertices, appended after
  // the grid, from the right corner to the left.
  std::vector<int> lower(static_cast<std::size_t>(g.columns), -1);
  for (int j = g.corner_right + 1; j < g.corner_left; ++j) {
    const int upper = id(g.mouth_row, j);
    lower[j] = static_cast<int>(head.parameters.size());
    head.parameters.push_back(g.uv[upper]);
    head.lip_side[upper] = 1;
    head.lip_side.push_back(-1);
  }
  for (int j = g.corner_left - 1; j > g.corner_right; --j) {
    head.lip_pairs.emplace_back(VertexId(id(g.mouth_row, j)),
                                VertexId(lower[j]));
  }
  head.mouth_corner_left = VertexId(id(g.mouth_row, g.corner_left));
  head.mouth_corner_right = VertexId(id(g.mouth_row, g.corner_right));

  const int n = static_cast<int>(head.parameters.size());
  head.mesh.positions.resize(n, 3);
  for (int v = 0; v < n; ++v) {
    head.mesh.positions.row(v) =
        HeadSurfacePoint(options.style, head.parameters[v]).transpose();
  }

  // Faces of the band between rows i and i+1: A(i, j) B(i+1, j) C(i+1, j+1)
  // D(i, j+1) is counter-clockwise seen from outside (u runs toward +X and
  // v downward on the face). Faces below the mouth row use the lower copies.
  std::mt19937_64 rng(options.seed ^ 0x9E3779B97F4A7C15ull);
  std::vector<std::vector<int>> polygons;
  for (int i = 0; i < g.rows; ++i) {
    for (int j = 0; j < g.columns; ++j) {
      auto top = [&](int jj) {
        const int c = (jj % g.columns + g.columns) % g.columns;
        return i == g.mouth_row && lower[c] >= 0 ? lower[c] : id(i, jj);
      };
      const int a = top(j), d = top(j + 1);
      const int b = id(i + 1, j), c = id(i + 1, j + 1);
      bool split_ac = Uniform01(rng) < 0.5;
      if (jittered && i > 0) {
        // A random diagonal, unless it makes a sliver (smallest angle under
        // 20°) and the other diagonal is better: slivers have unstable
        // normals, which no test mesh should have.
        const double ac = std::min(MinAngle(head.mesh.positions, a, b, c),
                                   MinAngle(head.mesh.positions, a, c, d));
        const double bd = std::min(MinAngle(head.mesh.positions, a, b, d),
                                   MinAngle(head.mesh.positions, b, c, d));
        constexpr double kSliver = 20.0 * 3.14159265358979 / 180.0;
        if (split_ac && ac < kSliver && bd > ac) split_ac = false;
        if (!split_ac && bd < kSliver && ac > bd) split_ac = true;
      }
      if (i == 0) {
        polygons.push_back({a, b, c});
      } else if (!jittered) {
        polygons.push_back({a, b, c, d});
      } else if (split_ac) {
        polygons.push_back({a, b, c});
        polygons.push_back({a, c, d});
      } else {
        polygons.push_back({a, b, d});
        polygons.push_back({b, c, d});
      }
    }
  }

  head.mesh.topology = MeshTopology::FromPolygons(n, polygons);

  head.expressions =
      AllExpressionDisplacements(options.style, head.parameters, head.lip_side);
  head.landmarks = internal::ComputeLandmarks(head);
  return head;
}

const std::vector<std::string>& LandmarkNames() {
  static const std::vector<std::string> kNames = {"nose_tip",
                                                  "head_top",
                                                  "side_left",
                                                  "side_right",
                                                  "nose_top",
                                                  "eye_socket_left",
                                                  "eye_socket_right",
                                                  "nose_bottom",
                                                  "nose_bottom_left",
                                                  "nose_bottom_right",
                                                  "lip_top",
                                                  "lip_bottom",
                                                  "chin",
                                                  "throat",
                                                  "mouth_corner_left",
                                                  "mouth_corner_right"};
  return kNames;
}

std::string StyleName(HeadStyle style) {
  switch (style) {
    case HeadStyle::kBigEars:
      return "big-ears";
    case HeadStyle::kWideMouth:
      return "wide-mouth";
    case HeadStyle::kLongSnout:
      return "long-snout";
    case HeadStyle::kHuman:
      break;
  }
  return "human";
}

HeadStyle ParseStyle(const std::string& name) {
  for (HeadStyle s : {HeadStyle::kHuman, HeadStyle::kBigEars,
                      HeadStyle::kWideMouth, HeadStyle::kLongSnout}) {
    if (StyleName(s) == name) return s;
  }
  throw InvalidInputError("unknown head style '" + name +
                          "' (expected human, big-ears, wide-mouth or "
                          "long-snout)");
}

std::string TessellationName(Tessellation tessellation) {
  return tessellation == Tessellation::kJittered ? "jittered" : "regular";
}

Tessellation ParseTessellation(const std::string& name) {
  if (name == "regular") return Tessellation::kRegular;
  if (name == "jittered") return Tessellation::kJittered;
  throw InvalidInputError("unknown tessellation '" + name +
                          "' (expected regular or jittered)");
}

}  // namespace exclone::synth
