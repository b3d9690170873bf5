// The cloning operator: §2 of Noh & Neumann 2001 assembled once into a
// sparse matrix. The driver (CloneBuilder::Run) reads like the paper:
// correspondences, morph, projection, lip alignment, reverse projection,
// adjustment, assembly. Each phase lives in the file named after its section.
#include "exclone/clone/clone_operator.h"

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstring>
#include <exception>
#include <functional>
#include <future>
#include <iomanip>
#include <limits>
#include <mutex>
#include <optional>
#include <sstream>
#include <thread>

#if defined(__x86_64__)
#include <immintrin.h>
#endif

#include <Eigen/QR>
#include <Eigen/SVD>

#include <Eigen/Geometry>  // aabb_tree.h uses AlignedBox3d without including it

#include "exclone/clone/boundary_correspondence.h"
#include "exclone/clone/motion_gradient.h"
#include "exclone/clone/orientation.h"
#include "exclone/core/aabb_tree.h"
#include "exclone/core/atomic_file.h"
#include "exclone/core/errors.h"
#include "exclone/core/geometry.h"
#include "exclone/core/log.h"
#include "exclone/core/validation.h"
#include "gradient_apply.h"
#include "parallel.h"
#include "worker_pool.h"

namespace exclone::clone {

namespace {

using Clock = std::chrono::steady_clock;
double Seconds(Clock::time_point since) {
  return std::chrono::duration<double>(Clock::now() - since).count();
}

const char* KindName(LipLines::Kind k) {
  switch (k) {
    case LipLines::Kind::kDuplicated:
      return "duplicated";
    case LipLines::Kind::kOpenSlit:
      return "open_slit";
    default:
      return "none";
  }
}

void CheckMesh(const Mesh& mesh, const std::string& what) {
  if (mesh.topology.empty()) {
    throw InvalidInputError(what + " mesh has no faces");
  }
  if (mesh.positions.rows() != mesh.topology.num_vertices()) {
    throw InvalidInputError(what + " mesh: " +
                            std::to_string(mesh.positions.rows()) +
                            " positions for " +
                            std::to_string(mesh.topology.num_vertices()) +
                            " topology vertices");
  }
  for (Eigen::Index i = 0; i < mesh.positions.rows(); ++i) {
    if (!mesh.positions.row(i).allFinite()) {
      throw InvalidInputError(what + " mesh: vertex " + std::to_string(i) +
                              " is not finite (NaN or Inf)");
    }
  }
}

// Allowed triangles for points of lip label `side`: every triangle without
// a vertex of the other lip. (Restricting them to the labelled mouth region
// as well pinned points near the region's edge, e.g. under the nose, to
// that edge whenever the two meshes' regions differ in extent.)
std::vector<char> AllowedTriangles(const MeshTopology& topo,
                                   const std::vector<int>& labels, int side) {
  const Triangles& t = topo.triangles();
  std::vector<char> ok(t.rows(), 0);
  for (Eigen::Index i = 0; i < t.rows(); ++i) {
    bool other = false;
    for (int k = 0; k < 3; ++k) other |= labels[t(i, k)] == -side;
    ok[i] = !other;
  }
  return ok;
}

// The signed coordinate axis nearest the unit vector d when within
// max_angle_deg of it, else d.
Vec3 SnappedToAxis(const Vec3& d, double max_angle_deg) {
  const Vec3 axis = NearestSignedAxis(d);
  return d.dot(axis) >= std::cos(max_angle_deg * M_PI / 180) ? axis : d;
}

}  // namespace

double DetectFaceUnit(const Vertices& landmarks) {
  if (landmarks.rows() == 0 || !landmarks.allFinite()) return 1.0;
  const Eigen::RowVector3d c = landmarks.colwise().mean();
  const double rms =
      std::sqrt((landmarks.rowwise() - c).rowwise().squaredNorm().mean());
  if (!(rms > 0) || !std::isfinite(rms)) return 1.0;
  return std::pow(10.0, std::round(std::log10(rms / kFaceLandmarkRadiusCm)));
}

bool CloneOptions::Check(std::string* why) const {
  std::string w;
  if (!morph.Check(&w)) {
    if (why) *why = "morph: " + w;
    return false;
  }
  if (!projection.Check(&w)) {
    if (why) *why = "projection: " + w;
    return false;
  }
  if (!boundary.Check(&w)) {
    if (why) *why = "boundary: " + w;
    return false;
  }
  if (!adjustment.Check(&w)) {
    if (why) *why = "adjustment: " + w;
    return false;
  }
  if (jacobian_smoothing_passes < 0) {
    if (why) *why = "jacobian_smoothing_passes must be >= 0";
    return false;
  }
  for (const auto& override_rule : part_motion_overrides) {
    if (override_rule.first < 1) {
      if (why) *why = "part_motion_overrides: parts are numbered from 1 (got " +
                      std::to_string(override_rule.first) + ")";
      return false;
    }
  }
  for (const Vec3& up : {source_up, target_up}) {
    if (!up.allFinite() || !(up.norm() > 1e-12)) {
      if (why) *why = "source_up and target_up must be finite and non-zero";
      return false;
    }
  }
  if (icp_iterations < 0 || icp_samples < 1) {
    if (why) *why = "icp_iterations must be >= 0 and icp_samples >= 1";
    return false;
  }
  if (!(icp_lambda_start > 0) || !std::isfinite(icp_lambda_start) ||
      !(icp_lambda_end > 0) || !std::isfinite(icp_lambda_end)) {
    if (why) *why = "icp_lambda_start and icp_lambda_end must be finite and > 0";
    return false;
  }
  if (!(source_frame_max_change >= 0)) {
    if (why) *why = "source_frame_max_change must be >= 0";
    return false;
  }
  if (!std::isfinite(icp_lambda)) {
    if (why) *why = "icp_lambda must be finite";
    return false;
  }
  if (!dense.Check(&w)) {
    if (why) *why = "dense: " + w;
    return false;
  }
  if (lip_point_stride < 1) {
    if (why) *why = "lip_point_stride must be >= 1";
    return false;
  }
  if (!gradient.Check(&w)) {
    if (why) *why = "gradient: " + w;
    return false;
  }
  if (num_threads < 0) {
    if (why) *why = "num_threads must be >= 0";
    return false;
  }
  if (!contact.Check(&w)) {
    if (why) *why = "contact: " + w;
    return false;
  }
  if (!lips.Check(&w)) {
    if (why) *why = "lips: " + w;
    return false;
  }
  return true;
}

CloneOptions NaiveBaselineOptions() {
  CloneOptions o;
  o.correspond_in_source_frame = false;
  o.morph.affine = true;
  o.morph.estimate_lambda = false;
  o.morph.lambda = 0.0;
  o.project_source = false;
  o.reverse = ReverseProjection::kClosestPoint;
  o.adjustment.adjust_direction = false;
  o.adjustment.adjust_magnitude = false;
  o.use_lip_contact_line = false;
  o.boundary_loop_points = false;
  o.icp_iterations = 0;
  o.interpolation = MotionInterpolation::kLinear;
  // One mesh per face, as the paper and the baseline have it: every
  // vertex of every part follows.
  o.part_motion = PartMotion::kFollow;
  o.correspond_on_skin_only = false;
  return o;
}

CloneOptions PaperOptions() {
  CloneOptions o;
  o.morph = RbfMorphOptions{};  // pure multiquadrics, Hardy s_j, GCV λ
  o.lambda_along_source_axes = false;  // λ per x, y, z of the target
  o.correspond_in_source_frame = false;  // the target's own frame
  o.target_up_from_landmarks = false;
  o.project_source = true;
  o.reverse = ReverseProjection::kCylindrical;
  o.estimator = AdjustmentEstimator::kFramesAndBoxes;
  o.adjustment = MotionAdjustmentOptions{};
  o.use_lip_contact_line = true;
  o.lip_points_in_morph = true;
  o.boundary_loop_points = false;
  o.icp_iterations = 0;
  o.interpolation = MotionInterpolation::kLinear;
  // One mesh per face, as the paper and the baseline have it: every
  // vertex of every part follows.
  o.part_motion = PartMotion::kFollow;
  o.correspond_on_skin_only = false;
  return o;
}

std::string CloneSummary::BriefReport() const {
  std::ostringstream os;
  os << "source " << num_source_vertices << " v, target " << num_target_vertices
     << " v, " << num_landmarks << " landmarks + " << num_lip_correspondences
     << " lip points\n"
     << "units per cm of a face: source " << source_unit << ", target "
     << target_unit << "\n";
  if (frame_fitted) {
    Eigen::JacobiSVD<Mat3> svd(frame_linear);
    os << "correspondence " << (in_source_frame ? "in the source's" : "in the target's own")
       << " frame: the landmarks' affine map has scales " << svd.singularValues().transpose()
       << ", leave-one-out change " << frame_change << "\n";
  }
  os << "RBF lambda (x,y,z) = " << lambda.transpose()
     << ", GCV = " << gcv.transpose() << ", max landmark residual "
     << max_landmark_residual << "\n"
     << "projection: forward " << forward_ray_hits << " hits, "
     << forward_misses << " misses, " << forward_far_hits
     << " far; reverse " << reverse_ray_hits << " hits, " << reverse_misses
     << " misses, " << reverse_far_hits << " far\n"
     << "lips: source " << source_lips << ", target " << target_lips
     << ", flipped " << lip_flipped_before << " -> " << lip_flipped_after
     << " (" << lip_propagation_rings << " rings), contact pushes "
     << lip_contact_vertices << " vertices\n"
     << "scale outliers replaced " << adjustment.num_outlier_factors
     << ", mean scale " << adjustment.mean_scale.transpose() << "\n";
  if (!parts.empty()) {
    os << "secondary parts of the target:";
    for (std::size_t k = 0; k < parts.size(); ++k) {
      os << (k ? "," : "") << " " << k + 1 << " (" << parts[k].vertices << " v) "
         << PartMotionName(parts[k].motion);
    }
    os << "\n";
  }
  os << "time " << seconds_total << " s (morph " << seconds_morph
     << ", projection " << seconds_projection << ", lips " << seconds_lips
     << ", validation " << seconds_validation << ", reverse " << seconds_reverse << ", adjustment "
     << seconds_adjustment << ", assembly " << seconds_assembly << ")\n";
  return os.str();
}

namespace {

// The CSR skeleton of both assemblies: target vertex i has rows 3i..3i+2,
// each holding count(i) blocks of 3 columns (3v, 3v+1, 3v+2 of source
// vertex v), the same blocks in every row. The arrays are written in place
// (no intermediate copies): offsets first (counts on the threads, a serial
// prefix sum), then fill(i, &scratch, inner, values, n) writes the entries
// of vertex i on the threads, row a at inner/values + a·n (n = 3·count).
// Both callbacks recompute what they need rather than store it: fresh
// memory costs more here than the arithmetic. Scratch: per chunk.
template <typename Scratch, typename Count, typename Fill>
CloneOperator::Matrix AssembleRowBlocks(int nt, int ns, int num_threads,
                                        Count&& count, Fill&& fill) {
  CloneOperator::Matrix m(3 * static_cast<Eigen::Index>(nt),
                          3 * static_cast<Eigen::Index>(ns));
  int* outer = m.outerIndexPtr();
  outer[0] = 0;
  internal::ParallelChunks(nt, num_threads, 1024, [&](int, int begin, int end) {
    Scratch sc{};
    for (int i = begin; i < end; ++i) outer[3 * i + 1] = 3 * count(i, &sc);
  });
  for (int i = 0; i < nt; ++i) {
    const int n = outer[3 * i + 1];
    outer[3 * i + 1] = outer[3 * i] + n;
    outer[3 * i + 2] = outer[3 * i + 1] + n;
    outer[3 * i + 3] = outer[3 * i + 2] + n;
  }
  m.resizeNonZeros(outer[3 * nt]);
  int* inner = m.innerIndexPtr();
  float* values = m.valuePtr();
  internal::ParallelChunks(nt, num_threads, 1024, [&](int, int begin, int end) {
    Scratch sc{};
    for (int i = begin; i < end; ++i) {
      const int k = outer[3 * i];
      fill(i, &sc, inner + k, values + k, outer[3 * i + 1] - k);
    }
  });
  return m;
}

}  // namespace

CloneOperator::Matrix AssembleCloneMatrix(
    const MeshTopology& source_topology,
    const std::vector<SurfacePoint>& target_bindings,
    const std::vector<Mat3>& transforms, int num_threads) {
  const int nt = static_cast<int>(target_bindings.size());
  const int ns = source_topology.num_vertices();
  const Triangles& tris = source_topology.triangles();
  // Per target vertex, the vertices of its bound triangle (sorted, weights
  // of repeated vertices merged, zero weights dropped); unbound vertices
  // get no motion.
  using Weights = std::array<std::pair<int, double>, 3>;
  auto weights = [&](int i, Weights* vb) {
    const SurfacePoint& sp = target_bindings[i];
    int count = 0;
    if (!sp.triangle.is_valid()) return 0;
    for (int k = 0; k < 3; ++k) {
      const int v = tris(sp.triangle.value(), k);
      const double b = sp.barycentric[k];
      if (b == 0.0) continue;
      bool merged = false;
      for (int q = 0; q < count; ++q) {
        if ((*vb)[q].first == v) {
          (*vb)[q].second += b;
          merged = true;
        }
      }
      if (!merged) (*vb)[count++] = {v, b};
    }
    for (int x = 0; x < count; ++x) {  // at most 3: a bubble sort
      for (int y = x + 1; y < count; ++y) {
        if ((*vb)[y].first < (*vb)[x].first) std::swap((*vb)[x], (*vb)[y]);
      }
    }
    return count;
  };
  // Row 3i+a holds, for each vertex v_k, the three entries b_k·T_k(a, 0..2)
  // (eqs 17–18).
  return AssembleRowBlocks<Weights>(
      nt, ns, num_threads, weights,
      [&](int i, Weights* vb, int* inner, float* values, int n) {
        const int count = weights(i, vb);
        for (int a = 0; a < 3; ++a) {
          int k = a * n;
          for (int q = 0; q < count; ++q) {
            const auto [v, b] = (*vb)[q];
            for (int c = 0; c < 3; ++c, ++k) {
              inner[k] = 3 * v + c;
              values[k] = static_cast<float>(b * transforms[v](a, c));
            }
          }
        }
      });
}

namespace {

// The rows of the gradient-corrected operator, per target vertex: corner k
// adds T_k times the scalar weights of b_k [m_k + ½ G_k (p − x_k)]
// (GradientCorrectedCornerWeights); blocks of one source vertex are summed,
// then sorted by vertex. Count() finds the same blocks from the scalar
// weights alone (no 3×3 products, no block search), so the CSR skeleton
// and the summary's non-zero count cost a fraction of the fill.
class GradientRows {
 public:
  struct Scratch {
    std::vector<std::pair<int, double>> corner;
    std::vector<std::pair<int, Mat3>> blocks;
    std::vector<int> columns;
  };

  GradientRows(const MeshTopology& source_topology,
               const Vertices& source_positions,
               const std::vector<SurfacePoint>& target_bindings,
               const std::vector<Mat3>& transforms,
               const GradientStencil& stencil,
               const std::vector<int>& source_labels,
               const std::vector<int>& target_labels)
      : tris_(source_topology.triangles()),
        positions_(source_positions),
        bindings_(target_bindings),
        transforms_(transforms),
        stencil_(stencil),
        source_labels_(source_labels),
        target_labels_(target_labels),
        labelled_(!source_labels.empty() &&
                  target_labels.size() == target_bindings.size()) {}

  int num_target() const { return static_cast<int>(bindings_.size()); }

  // The number of 3×3 blocks of target vertex i (what Blocks() returns).
  int Count(int i, Scratch* sc) const {
    sc->columns.clear();
    ForEachCorner(i, sc, [&](int, int u, double w) {
      if (w != 0.0) sc->columns.push_back(u);
    });
    std::sort(sc->columns.begin(), sc->columns.end());
    return static_cast<int>(
        std::unique(sc->columns.begin(), sc->columns.end()) -
        sc->columns.begin());
  }

  // The blocks of target vertex i into sc->blocks, sorted by vertex.
  int Blocks(int i, Scratch* sc) const {
    sc->blocks.clear();
    ForEachCorner(i, sc, [&](int v, int u, double w) {
      if (w == 0.0) return;
      auto it = std::find_if(sc->blocks.begin(), sc->blocks.end(),
                             [u](const auto& e) { return e.first == u; });
      if (it == sc->blocks.end()) {
        sc->blocks.emplace_back(u, w * transforms_[v]);
      } else {
        it->second += w * transforms_[v];
      }
    });
    std::sort(sc->blocks.begin(), sc->blocks.end(),
              [](const auto& x, const auto& y) { return x.first < y.first; });
    return static_cast<int>(sc->blocks.size());
  }

 private:
  // f(corner vertex v, column vertex u, scalar weight w) for every entry
  // of every corner with b ≠ 0, in the order the fill sums them.
  template <typename F>
  void ForEachCorner(int i, Scratch* sc, F&& f) const {
    const SurfacePoint& sp = bindings_[i];
    if (!sp.triangle.is_valid()) return;
    Vec3 p = Vec3::Zero();
    for (int k = 0; k < 3; ++k) {
      p += sp.barycentric[k] *
           positions_.row(tris_(sp.triangle.value(), k)).transpose();
    }
    for (int k = 0; k < 3; ++k) {
      const int v = tris_(sp.triangle.value(), k);
      const double b = sp.barycentric[k];
      if (b == 0.0) continue;
      // A lip-labelled target vertex never reaches a source vertex of the
      // other lip (as its triangle does not): such a corner (a vertex
      // beside the other lip's region, near a mouth corner) has G = 0.
      if (labelled_ && internal::CornerReachesOtherLip(
                           stencil_, v, source_labels_, target_labels_[i])) {
        sc->corner.assign(1, {v, b});
      } else {
        GradientCorrectedCornerWeights(stencil_, positions_, v, b, p,
                                       &sc->corner);
      }
      for (const auto& [u, w] : sc->corner) f(v, u, w);
    }
  }

  const Triangles& tris_;
  const Vertices& positions_;
  const std::vector<SurfacePoint>& bindings_;
  const std::vector<Mat3>& transforms_;
  const GradientStencil& stencil_;
  const std::vector<int>& source_labels_;
  const std::vector<int>& target_labels_;
  const bool labelled_;
};

// Σ_i 9·Count(i): the operator's non-zeros without assembling it.
std::size_t GradientNonZeros(const GradientRows& rows, int num_threads) {
  std::atomic<std::size_t> total{0};
  internal::ParallelChunks(rows.num_target(), num_threads, 1024,
                           [&](int, int begin, int end) {
                             GradientRows::Scratch sc;
                             std::size_t n = 0;
                             for (int i = begin; i < end; ++i)
                               n += rows.Count(i, &sc);
                             total += 9 * n;
                           });
  return total;
}

}  // namespace

CloneOperator::Matrix AssembleCloneMatrix(
    const MeshTopology& source_topology,
    const Vertices& source_positions,
    const std::vector<SurfacePoint>& target_bindings,
    const std::vector<Mat3>& transforms,
    const GradientStencil& stencil,
    int num_threads,
    const std::vector<int>& source_labels,
    const std::vector<int>& target_labels) {
  const GradientRows rows(source_topology, source_positions, target_bindings,
                          transforms, stencil, source_labels, target_labels);
  return AssembleRowBlocks<GradientRows::Scratch>(
      rows.num_target(), source_topology.num_vertices(), num_threads,
      [&](int i, GradientRows::Scratch* sc) { return rows.Count(i, sc); },
      [&](int i, GradientRows::Scratch* sc, int* inner, float* values, int n) {
        rows.Blocks(i, sc);
        for (int a = 0; a < 3; ++a) {
          int k = a * n;
          for (const auto& [v, block] : sc->blocks) {
            for (int c = 0; c < 3; ++c, ++k) {
              inner[k] = 3 * v + c;
              values[k] = static_cast<float>(block(a, c));
            }
          }
        }
      });
}

namespace internal {

// The CSR matrix of a built gradient-corrected operator, assembled on the
// first matrix() call (Apply runs the factored form and never needs it):
// from the operator's own bindings, transforms and labels, the source
// topology and the stencil kept here. Shared by copies of the operator
// (their inputs are equal); call_once makes concurrent first calls safe.
struct LazyMatrix {
  MeshTopology source_topology;
  GradientStencil stencil;
  int num_threads = 0;
  std::once_flag once;
  CloneOperator::Matrix matrix;

  const CloneOperator::Matrix& Get(const Vertices& source_positions,
                                   const std::vector<SurfacePoint>& bindings,
                                   const std::vector<Mat3>& transforms,
                                   const std::vector<int>& source_labels,
                                   const std::vector<int>& target_labels) {
    std::call_once(once, [&] {
      CloneOperator::Matrix m = AssembleCloneMatrix(
          source_topology, source_positions, bindings, transforms, stencil,
          num_threads, source_labels, target_labels);
      matrix.swap(m);
    });
    return matrix;
  }
};

}  // namespace internal

const CloneOperator::Matrix& CloneOperator::matrix() const {
  if (!lazy_matrix_) return matrix_;
  return lazy_matrix_->Get(source_neutral_, bindings_, transforms_,
                           source_labels_, target_labels_);
}

namespace {

// The least-squares affine map target = linear·source + translation of the
// landmark pairs, and how much one landmark decides it: the largest
// ‖linear⁻¹·linear₋ᵢ − I‖_F over the maps fitted without landmark i
// (infinity with 4 landmarks: without one the map is not determined).
struct LandmarkFrame {
  Mat3 linear = Mat3::Identity();
  Vec3 translation = Vec3::Zero();
  Vec3 singular_values = Vec3::Ones();
  double change = 0;
  std::string most_influential;
};

// Least squares [linear | translation] over the landmark pairs, without
// pair `skip` (−1: all of them).
void FitLandmarkAffine(const LandmarkPairs& pairs, int skip, Mat3* linear,
                       Vec3* translation = nullptr) {
  const int m = static_cast<int>(pairs.source.rows());
  Eigen::MatrixXd P(m - (skip >= 0), 4), Y(m - (skip >= 0), 3);
  for (int i = 0, k = 0; i < m; ++i) {
    if (i == skip) continue;
    P(k, 0) = 1;
    P.row(k).tail<3>() = pairs.source.row(i);
    Y.row(k) = pairs.target.row(i);
    ++k;
  }
  const Eigen::MatrixXd X = P.colPivHouseholderQr().solve(Y);
  *linear = X.bottomRows(3).transpose();
  if (translation) *translation = X.row(0).transpose();
}

LandmarkFrame FitLandmarkFrame(const LandmarkPairs& pairs) {
  const int m = static_cast<int>(pairs.source.rows());
  LandmarkFrame f;
  FitLandmarkAffine(pairs, -1, &f.linear, &f.translation);
  f.singular_values = f.linear.jacobiSvd().singularValues();
  if (m <= 4) {
    f.change = std::numeric_limits<double>::infinity();
    return f;
  }
  const Mat3 inverse = f.linear.inverse();
  for (int i = 0; i < m; ++i) {
    Mat3 without;
    FitLandmarkAffine(pairs, i, &without);
    const double c = (inverse * without - Mat3::Identity()).norm();
    if (!(c <= f.change)) {
      f.change = c;
      f.most_influential = pairs.names[i];
    }
  }
  return f;
}

// Why the fitted map is no frame for the correspondence (empty: it is one).
std::string WhyNotAFrame(const LandmarkFrame& fit, double max_change) {
  if (!fit.linear.allFinite() || !fit.translation.allFinite()) return "it is not finite";
  if (!(fit.linear.determinant() > 0)) return "det <= 0: mirrored landmarks?";
  if (!(fit.singular_values(2) > 1e-3 * fit.singular_values(0))) {
    return "condition number above 1e3";
  }
  if (!std::isfinite(fit.change)) {
    return "4 landmarks: without any one of them no map is determined";
  }
  if (!(fit.change <= max_change)) {
    std::ostringstream os;
    os << std::setprecision(3) << "the landmarks do not determine it: without "
       << fit.most_influential << " it changes by " << fit.change << ", more than " << max_change;
    return os.str();
  }
  return "";
}

}  // namespace

// CloneOptions::correspond_in_source_frame: the target the builder works
// on is the user's mapped by x ↦ linear⁻¹ (x − translation); the outputs are
// carried back to `original` (the user's target positions).
struct TargetFrame {
  const Vertices* original = nullptr;
  Mat3 linear = Mat3::Identity();
  Vec3 translation = Vec3::Zero();
};

class CloneBuilder {
 public:
  CloneBuilder(const Mesh& source, const LandmarkSet& sl, const Mesh& target,
               const LandmarkSet& tl, const CloneOptions& o, CloneSummary* s,
               const TargetFrame* frame = nullptr)
      : source_(source), target_(target), sl_(sl), tl_(tl), o_(o), s_(*s),
        frame_(frame) {}

  CloneOperator Run() {
    const auto start = Clock::now();
    Validate();
    // The target-only work (mesh validation, the spatial index of the whole
    // target) runs on a second thread while the lips and the morph are
    // computed; its results are used in Project() and at the end.
    BackgroundJoiner joiner{&background_};
    if (internal::ResolveThreads(o_.num_threads) > 1) {
      background_ = std::thread([this] { RunTargetJobs(); });
    } else {
      RunTargetJobs();
    }
    FindLips();
    Morph();
    Project();
    AlignAndBind();
    Adjust();
    Assemble();
    SetPartRules();
    if (frame_) {
      for (Eigen::Index i = 0; i < op_.deformed_source_.rows(); ++i) {
        const Vec3 p = op_.deformed_source_.row(i).transpose();
        op_.deformed_source_.row(i) = (frame_->linear * p + frame_->translation).transpose();
      }
    }
    joiner.Join();
    FinishValidation();
    s_.seconds_total = Seconds(start);
    return std::move(op_);
  }

 private:
  void Warn(const std::string& w) {
    s_.warnings.push_back(w);
    LogWarning(w);
  }

  // Joins the background thread on every exit path (an exception in the
  // main stages must not leave a joinable std::thread behind).
  struct BackgroundJoiner {
    std::thread* t;
    void Join() {
      if (t->joinable()) t->join();
    }
    ~BackgroundJoiner() { Join(); }
  };

  void Validate() {
    std::string why;
    if (!o_.Check(&why)) throw InvalidInputError("clone options: " + why);
    CheckMesh(source_, "source");
    CheckMesh(target_, "target");
    FindParts();
    pairs_ = MatchLandmarks(sl_, tl_);
    s_.num_landmarks = static_cast<int>(pairs_.names.size());
    // The options' absolute quantities are for faces in centimetres: the
    // GCV's starting λ (source units², H is in source units) and its
    // tolerance (target units², GCV is in the units of y), the lips'
    // duplicate tolerance. Scaled by each mesh's detected unit, the same
    // faces in mm, cm or m give the same operator (only ratios are left).
    s_.source_unit = DetectFaceUnit(pairs_.source);
    s_.target_unit = DetectFaceUnit(pairs_.target);
    morph_options_ = o_.morph;
    morph_options_.lambda *= s_.source_unit * s_.source_unit;
    morph_options_.gcv_tolerance *= s_.target_unit * s_.target_unit;
    const Mat3 source_axes_on_target = SourceAxesOnTarget();
    if (o_.lambda_along_source_axes) morph_options_.lambda_frame = source_axes_on_target;
    source_lips_options_ = o_.lips;
    source_lips_options_.duplicate_tolerance *= s_.source_unit;
    source_lips_options_.up = o_.source_up.normalized();
    target_lips_options_ = o_.lips;
    target_lips_options_.duplicate_tolerance *= s_.target_unit;
    target_lips_options_.up =
        o_.target_up_from_landmarks
            ? SnappedToAxis(source_axes_on_target * o_.source_up.normalized(), 45.0)
            : Vec3(o_.target_up.normalized());
    // The lip contact runs on the outputs, in the user's target frame.
    contact_up_ = target_lips_options_.up;
    if (frame_) {
      contact_up_ = o_.target_up_from_landmarks
                        ? SnappedToAxis(PolarRotation(frame_->linear * LandmarkAffine()) *
                                            o_.source_up.normalized(),
                                        45.0)
                        : Vec3((frame_->linear * o_.target_up).normalized());
    }
    s_.num_source_vertices = source_.num_vertices();
    s_.num_target_vertices = target_.num_vertices();
  }

  // The user's target positions (the outputs' neutral).
  const Vertices& OriginalTarget() const {
    return frame_ ? *frame_->original : target_.positions;
  }

  // Target-only jobs (possibly on the background thread): touches only
  // icp_tree_, report_, target_surface_, background_error_ and
  // seconds_validation. The ICP's spatial index of the target comes first:
  // the main thread needs it soonest (after the lips and landmark morph).
  void RunTargetJobs() {
    try {
      if (o_.icp_iterations > 0 || o_.dense.iterations > 0) {
        icp_tree_.emplace(Skin().topology, Skin().positions);
      }
      icp_tree_ready_.set_value();
    } catch (...) {
      icp_tree_ready_.set_exception(std::current_exception());
      return;
    }
    try {
      const auto start = Clock::now();
      report_ = ValidateMesh(target_.topology, target_.positions);
      s_.seconds_validation = Seconds(start);
      if (o_.project_source) {
        target_surface_.emplace(Skin().topology, Skin().positions);
      }
    } catch (...) {
      background_error_ = std::current_exception();
    }
  }

  // A target made of several parts (a head with eyeballs, teeth, lashes,
  // target_parts.h): the largest is the skin, the correspondence is
  // computed on it alone (correspond_on_skin_only), and every other part
  // gets its rule.
  void FindParts() {
    parts_ = MeshParts(target_.topology);
    const int secondary = std::max(0, static_cast<int>(parts_.size()) - 1);
    part_rule_.assign(secondary, o_.part_motion);
    for (const auto& [part, rule] : o_.part_motion_overrides) {
      if (part > secondary) {
        throw InvalidInputError(
            "clone options: part_motion_overrides names part " + std::to_string(part) +
            ", but the target has " + std::to_string(secondary) +
            " secondary part(s) besides the skin");
      }
      part_rule_[part - 1] = rule;
    }
    // The source's skin likewise: the target is bound to it alone (a
    // source eyeball must not drive the target's lids).
    const std::vector<std::vector<int>> source_parts = MeshParts(source_.topology);
    if (source_parts.size() > 1 && o_.correspond_on_skin_only) {
      source_skin_.emplace(
          Mesh{PartTopology(source_.topology, source_parts[0]), source_.positions});
      source_skin_vertex_.assign(source_.num_vertices(), 0);
      for (int v : source_parts[0]) source_skin_vertex_[v] = 1;
      const Triangles& st = source_.topology.triangles();
      source_skin_triangles_.resize(st.rows());
      for (Eigen::Index t = 0; t < st.rows(); ++t) {
        source_skin_triangles_[t] = source_skin_vertex_[st(t, 0)];
      }
      Warn("source mesh has " + std::to_string(source_parts.size()) +
           " separate parts: the target is bound to the largest (" +
           std::to_string(source_parts[0].size()) +
           " vertices) alone; the others drive nothing");
    }
    if (secondary > 0 && o_.correspond_on_skin_only) {
      skin_.emplace(Mesh{PartTopology(target_.topology, parts_[0]), target_.positions});
      skin_points_.resize(static_cast<Eigen::Index>(parts_[0].size()), 3);
      for (std::size_t i = 0; i < parts_[0].size(); ++i) {
        skin_points_.row(i) = target_.positions.row(parts_[0][i]);
      }
    }
  }

  // The source's skin (the whole source when it is one part).
  const Mesh& SourceSkin() const { return source_skin_ ? *source_skin_ : source_; }

  // The skin's vertex positions (the whole target's when it is the skin):
  // what the projection axis and the ICP's size threshold are taken from.
  const Vertices& SkinPoints() const { return skin_ ? skin_points_ : target_.positions; }

  // The target the correspondence is computed on: the skin, or the whole
  // target when it is one part (or correspond_on_skin_only is off).
  const Mesh& Skin() const { return skin_ ? *skin_ : target_; }

  void SetPartRules() {
    std::vector<PartMotionRules::Part> rules;
    for (std::size_t k = 0; k < part_rule_.size(); ++k) {
      rules.push_back({parts_[k + 1], part_rule_[k]});
      s_.parts.push_back({static_cast<int>(parts_[k + 1].size()), part_rule_[k]});
    }
    if (!rules.empty()) op_.parts_ = PartMotionRules(std::move(rules), OriginalTarget());
  }

  // What the user should know about a target of several parts.
  std::string PartsWarning() const {
    std::string sizes;
    for (std::size_t k = 0; k < parts_.size() && k < 6; ++k) {
      sizes += (k ? ", " : "") + std::to_string(parts_[k].size());
    }
    if (parts_.size() > 6) sizes += ", …";
    std::string rules;
    for (std::size_t k = 0; k < part_rule_.size() && k < 6; ++k) {
      rules += (k ? ", " : "") + std::to_string(k + 1) + " " + PartMotionName(part_rule_[k]);
    }
    if (part_rule_.size() > 6) rules += ", …";
    return "target mesh has " + std::to_string(parts_.size()) + " separate parts (" + sizes +
           " vertices): the largest is cloned as the skin" +
           (skin_ ? " (the correspondence is computed on it alone)" : "") +
           "; the others move by their rule (" + rules +
           "): follow = vertex by vertex as the skin, still = not at all (eyeballs, upper "
           "teeth), rigid = as a whole with the skin they are bound to (lower teeth)";
  }

  // The validation warnings come first in the summary, as when the
  // validation ran before everything else.
  void FinishValidation() {
    if (background_error_) std::rethrow_exception(background_error_);
    std::vector<std::string> w;
    if (!report_.non_manifold_edges.empty()) {
      w.push_back("target mesh has " +
                  std::to_string(report_.non_manifold_edges.size()) +
                  " non-manifold edges");
    }
    if (!report_.inconsistent_orientation_edges.empty()) {
      w.push_back("target mesh is not consistently oriented (" +
                  std::to_string(report_.inconsistent_orientation_edges.size()) +
                  " edges)");
    }
    if (report_.SeemsInward()) w.push_back("target mesh seems oriented inward");
    if (parts_.size() > 1) w.push_back(PartsWarning());
    for (const std::string& m : w) LogWarning(m);
    s_.warnings.insert(s_.warnings.begin(), w.begin(), w.end());
  }

  // The background target surface, waited for (the only place the main
  // thread reads it before the final join).
  const ProjectionSurface* WaitForTargetSurface() {
    if (background_.joinable()) background_.join();
    if (background_error_) std::rethrow_exception(background_error_);
    return target_surface_ ? &*target_surface_ : nullptr;
  }

  std::optional<Vec3> Corner(const LandmarkSet& set, const std::string& name) {
    const int i = set.Find(name);
    if (i < 0) return std::nullopt;
    return set.landmarks[i].position;
  }

  void FindLips() {
    const auto start = Clock::now();
    if (o_.use_lip_contact_line) {
      const auto sr = Corner(sl_, o_.lip_corner_right);
      const auto sl = Corner(sl_, o_.lip_corner_left);
      const auto tr = Corner(tl_, o_.lip_corner_right);
      const auto tl = Corner(tl_, o_.lip_corner_left);
      internal::ParallelInvoke(
          o_.num_threads,
          [&] {
            op_.source_lips_ =
                FindLipLines(SourceSkin(), sr, sl, source_lips_options_);
          },
          [&] {
            op_.target_lips_ =
                FindLipLines(Skin(), tr, tl, target_lips_options_);
          });
      if (op_.source_lips_.found() != op_.target_lips_.found()) {
        Warn(std::string("lip contact line found on the ") +
             (op_.source_lips_.found() ? "source" : "target") +
             " only: lip handling is off");
        op_.source_lips_ = LipLines{};
        op_.target_lips_ = LipLines{};
      }
    }
    s_.source_lips = KindName(op_.source_lips_.kind);
    s_.target_lips = KindName(op_.target_lips_.kind);
    internal::ParallelInvoke(
        o_.num_threads,
        [&] {
          op_.source_labels_ =
              LabelLipRegions(SourceSkin(), op_.source_lips_, source_lips_options_);
        },
        [&] {
          op_.target_labels_ =
              LabelLipRegions(Skin(), op_.target_lips_, target_lips_options_);
        });
    if (o_.lip_contact && op_.target_lips_.found()) {
      op_.lip_contact_ =
          frame_ ? BuildLipContact(Mesh{Skin().topology, OriginalTarget()},
                                   op_.target_lips_, contact_up_, o_.contact)
                 : BuildLipContact(Skin(), op_.target_lips_, contact_up_, o_.contact);
      s_.lip_contact_vertices = static_cast<int>(op_.lip_contact_.vertex.size());
    }
    s_.seconds_lips += Seconds(start);
  }

  // Landmarks plus the lip lines matched by arc length (eq. 19).
  void Morph() {
    const auto start = Clock::now();
    std::vector<Vec3> src, dst;
    std::vector<std::string> names = pairs_.names;
    for (int i = 0; i < pairs_.source.rows(); ++i) {
      src.push_back(pairs_.source.row(i).transpose());
      dst.push_back(pairs_.target.row(i).transpose());
    }
    const LipLines& sl = op_.source_lips_;
    const LipLines& tl = op_.target_lips_;
    if (sl.found() && tl.found() && o_.lip_points_in_morph) {
      const Box3 box = BoundingBox(source_.positions);
      const double eps = 1e-6 * box.diagonal().norm();
      auto add = [&](int v, const Vec3& c, const std::string& name) {
        const Vec3 p = source_.positions.row(v).transpose();
        for (const Vec3& q : src) {
          if ((q - p).norm() <= eps) return;  // already a centre
        }
        src.push_back(p);
        dst.push_back(c);
        names.push_back(name);
        ++s_.num_lip_correspondences;
      };
      const Vertices& tp = target_.positions;
      const bool merged = sl.kind == LipLines::Kind::kDuplicated;
      const std::size_t stride = static_cast<std::size_t>(o_.lip_point_stride);
      for (std::size_t i = 0; i < sl.upper.size(); i += stride) {
        Vec3 c = PointAtParameter(tp, tl.upper, tl.upper_param, sl.upper_param[i]);
        if (merged) {
          // One contact line on the source: the middle of the target's lips.
          c = 0.5 * (c + PointAtParameter(tp, tl.lower, tl.lower_param,
                                          sl.upper_param[i]));
        }
        add(sl.upper[i], c, "lip_upper_" + std::to_string(i));
      }
      if (!merged) {
        for (std::size_t i = 0; i < sl.lower.size(); i += stride) {
          add(sl.lower[i],
              PointAtParameter(tp, tl.lower, tl.lower_param, sl.lower_param[i]),
              "lip_lower_" + std::to_string(i));
        }
      }
    }
    Vertices S(src.size(), 3), D(dst.size(), 3);
    for (std::size_t i = 0; i < src.size(); ++i) {
      S.row(i) = src[i].transpose();
      D.row(i) = dst[i].transpose();
    }
    RbfMorphSummary ms;
    morph_ = RbfMorph::Fit(S, D, morph_options_, &ms, names);
    if (o_.boundary_loop_points) AddBoundaryLoops(&S, &D, &names, &ms);
    const RbfMorph& morph = morph_;
    s_.lambda = ms.lambda;
    s_.gcv = ms.gcv;
    s_.gcv_iterations = ms.iterations;
    s_.max_landmark_residual = ms.max_landmark_residual;
    if (o_.icp_iterations > 0) RefineByClosestPoints(S, D, names);
    // Row by row as RbfMorph::Apply(Vertices) does, over the threads.
    morphed_.resize(source_.positions.rows(), 3);
    internal::ParallelChunks(
        static_cast<int>(source_.positions.rows()), o_.num_threads, 256,
        [&](int, int begin, int end) {
          for (int i = begin; i < end; ++i) {
            morphed_.row(i) =
                morph.Apply(Vec3(source_.positions.row(i).transpose()))
                    .transpose();
          }
        });
    if (!morphed_.allFinite()) {
      throw SolverError("RBF morph produced non-finite positions");
    }
    if (o_.dense.iterations > 0) RefineDense();
    s_.seconds_morph = Seconds(start);
  }

  // Each morphed source vertex pulled onto the target, smoothly
  // (dense_refinement.h); the lip lines paired by eq. 19 stay.
  void RefineDense() {
    std::vector<char> fixed;
    const LipLines& sl = op_.source_lips_;
    if (sl.found() && op_.target_lips_.found() && o_.lip_points_in_morph) {
      fixed.assign(source_.num_vertices(), 0);
      for (int v : sl.upper) fixed[v] = 1;
      for (int v : sl.lower) fixed[v] = 1;
    }
    icp_tree_ready_future_.get();
    DenseRefinementOptions o = o_.dense;
    o.num_threads = o_.num_threads;
    morphed_ = RefineDeformedSource(
        source_.topology, morphed_, Skin().topology, *icp_tree_,
        VertexNormals(Skin().topology, Skin().positions), fixed, o,
        &s_.dense);
  }

  // Points along matched boundary loops (neck cut, eye openings, an open
  // slit not already paired as lip lines) become extra centres; refit.
  void AddBoundaryLoops(Vertices* S, Vertices* D, std::vector<std::string>* names,
                        RbfMorphSummary* ms) {
    std::vector<char> skip(source_.num_vertices(), 0);
    if (o_.lip_points_in_morph && op_.source_lips_.found()) {
      for (int v : op_.source_lips_.upper) skip[v] = 1;
      for (int v : op_.source_lips_.lower) skip[v] = 1;
    }
    const BoundaryPairs bp =
        MatchBoundaryLoops(SourceSkin(), morph_.Apply(source_.positions), Skin(),
                           skip, *S, o_.boundary);
    s_.num_boundary_loops = bp.loops_matched;
    s_.num_boundary_correspondences = static_cast<int>(bp.source.rows());
    if (bp.source.rows() == 0) return;
    const Eigen::Index n = S->rows(), k = bp.source.rows();
    Vertices S2(n + k, 3), D2(n + k, 3);
    S2 << *S, bp.source;
    D2 << *D, bp.target;
    *S = std::move(S2);
    *D = std::move(D2);
    names->insert(names->end(), bp.names.begin(), bp.names.end());
    morph_ = RbfMorph::Fit(*S, *D, morph_options_, ms, *names);
  }

  // Non-rigid ICP: farthest-point samples of the source (seeded by the
  // landmark centres, so samples fill the gaps between them) pulled onto
  // their closest target points, refitted with the landmarks.
  void RefineByClosestPoints(const Vertices& S, const Vertices& D,
                             const std::vector<std::string>& names) {
    const Vertices& P = source_.positions;
    const int n = static_cast<int>(P.rows());
    const int k = std::min(o_.icp_samples, n);
    Eigen::VectorXd d2(n);
    for (int v = 0; v < n; ++v) {
      // Vertices off the source's skin are never sampled (0 stays 0).
      d2(v) = source_skin_ && !source_skin_vertex_[v]
                  ? 0.0
                  : (S.rowwise() - P.row(v)).rowwise().squaredNorm().minCoeff();
    }
    // Samples stop short of the existing centres (and of duplicated
    // vertices): two centres closer than this make the system singular.
    const double min_gap = 1e-3 * BoundingBox(P).diagonal().norm();
    std::vector<int> samples;
    for (int i = 0; i < k; ++i) {
      int best = 0;
      if (d2.maxCoeff(&best) <= min_gap * min_gap) break;
      samples.push_back(best);
      d2 = d2.cwiseMin((P.rowwise() - P.row(best)).rowwise().squaredNorm());
    }
    const int m = static_cast<int>(samples.size());
    Vertices S2(S.rows() + m, 3), D2(S.rows() + m, 3);
    S2.topRows(S.rows()) = S;
    D2.topRows(S.rows()) = D;
    std::vector<std::string> names2 = names;
    for (int i = 0; i < m; ++i) {
      S2.row(S.rows() + i) = P.row(samples[i]);
      if (!names2.empty()) names2.push_back("icp_" + std::to_string(i));
    }
    const Vertices normals = o_.icp_point_to_plane
                                 ? VertexNormals(Skin().topology, Skin().positions)
                                 : Vertices();
    const Triangles& tt = Skin().topology.triangles();
    // Boundary vertices and edges of the target skin: a closest point on
    // one of them is a sample past the target's extent.
    const MeshTopology& skin_topology = Skin().topology;
    const std::vector<char> boundary_vertex = skin_topology.BoundaryVertexMask();
    const auto on_boundary = [&](const ClosestPointHit& hit) {
      constexpr double kOnEdge = 1e-9;
      const int t = hit.triangle.value();
      int zeros = 0, inside = -1;
      for (int k = 0; k < 3; ++k) {
        if (hit.barycentric[k] <= kOnEdge) {
          ++zeros;
        } else {
          inside = k;
        }
      }
      if (zeros == 0) return false;
      if (zeros >= 2) return inside >= 0 && boundary_vertex[tt(t, inside)] != 0;
      // On the edge opposite the zero corner (a fan diagonal is interior).
      int a = -1, b = -1;
      for (int k = 0; k < 3; ++k) {
        if (hit.barycentric[k] > kOnEdge) (a < 0 ? a : b) = tt(t, k);
      }
      return skin_topology.IsBoundaryEdge(a, b);
    };
    // Per sample: its closest point lay on the boundary (this iteration).
    std::vector<char> past_boundary(static_cast<std::size_t>(m), 0);
    // The centres (landmarks and samples) stay the same in every
    // iteration, so the system (H and its decomposition, nearly all of a
    // refit's cost) is built once and each refit is O(n²).
    icp_tree_ready_future_.get();  // rethrows the tree's construction error
    const AabbTree& tree = *icp_tree_;
    const RbfMorphSystem system(S2, morph_options_, names2);
    // The samples under the current morph: the landmark morph's first, then
    // each refit's values at its own centres (H·W, no re-evaluation).
    Vertices morphed_samples(m, 3);
    for (int i = 0; i < m; ++i) {
      morphed_samples.row(i) =
          morph_.Apply(Vec3(P.row(samples[i]).transpose())).transpose();
    }
    Vertices fitted;
    const double target_gap = 1e-3 * BoundingBox(SkinPoints()).diagonal().norm();
    const double target_gap2 = target_gap * target_gap;
    // One λ for every refit and coordinate (CloneOptions::icp_lambda), in
    // the source's units like morph_options_.lambda.
    const double fixed_lambda =
        morph_options_.estimate_lambda && o_.icp_lambda > 0
            ? o_.icp_lambda * s_.source_unit * s_.source_unit
            : 0.0;
    for (int it = 0; it < o_.icp_iterations; ++it) {
      // Independent queries, each into its own row: the result does not
      // depend on the threads.
      internal::ParallelChunks(m, o_.num_threads, 128, [&](int, int begin, int end) {
      for (int i = begin; i < end; ++i) {
        const Vec3 q = morphed_samples.row(i).transpose();
        const auto hit = tree.ClosestPoint(q);
        const bool past = hit && on_boundary(*hit);
        past_boundary[static_cast<std::size_t>(i)] = past;
        Vec3 goal = hit && !(past && o_.icp_reject_boundary) ? hit->point : q;
        if (hit && o_.icp_point_to_plane && !(past && o_.icp_reject_boundary)) {
          // Move only along the target's (interpolated) normal: the
          // tangential position stays the smooth morph's, instead of the
          // closest point's, which jumps across facets.
          Vec3 nrm = Vec3::Zero();
          for (int k = 0; k < 3; ++k) {
            nrm += hit->barycentric[k] *
                   normals.row(tt(hit->triangle.value(), k)).transpose();
          }
          if (nrm.norm() > 0) {
            nrm.normalize();
            goal = q + (hit->point - q).dot(nrm) * nrm;
          }
        }
        D2.row(S.rows() + i) = goal.transpose();
      }
      });
      // A sample whose goal coincides with an earlier centre's target
      // (several samples snap to one mouth-corner vertex) would pull two
      // centres onto one point (a fold; at one place exactly, a singular
      // system): it stays where the current morph puts it this iteration.
      // (Before: it was dropped, which changed the centre set and needed a
      // new decomposition per iteration.)
      for (Eigen::Index r = S.rows(); r < S2.rows(); ++r) {
        for (Eigen::Index q = 0; q < r; ++q) {
          if ((D2.row(q) - D2.row(r)).squaredNorm() < target_gap2) {
            D2.row(r) = morphed_samples.row(r - S.rows());
            break;
          }
        }
      }
      const int last = o_.icp_iterations - 1;
      const double frac = last > 0 ? static_cast<double>(it) / last : 1.0;
      const double scale = std::pow(o_.icp_lambda_start, 1.0 - frac) *
                           std::pow(o_.icp_lambda_end, frac);
      RbfMorphSummary ms;
      morph_ = system.Fit(D2, &ms, scale, &fitted, fixed_lambda);
      morphed_samples = fitted.bottomRows(m);
      s_.icp_lambda = ms.lambda;
    }
    // What the last iteration saw.
    s_.icp_samples = m;
    s_.icp_boundary_samples =
        static_cast<int>(std::count(past_boundary.begin(), past_boundary.end(), char{1}));
  }

  // Projects the points with lip labels onto the surface, each lip side on
  // its own restricted surface.
  ProjectionResult ProjectBySide(const Vertices& points,
                                 const std::vector<int>& point_labels,
                                 const MeshTopology& onto_topo,
                                 const Vertices& onto_pos,
                                 const std::vector<int>& onto_labels,
                                 bool closest_only,
                                 const ProjectionSurface* full_surface = nullptr,
                                 const std::vector<char>* onto_mask = nullptr) {
    CylindricalProjectionOptions po = o_.projection;
    po.num_threads = o_.num_threads;
    const ProjectionAxis axis = closest_only ? ProjectionAxis{} : MakeAxis(po, SkinPoints());
    std::vector<int> groups[3];
    for (int i = 0; i < points.rows(); ++i) groups[point_labels[i] + 1].push_back(i);
    ProjectionResult all;
    all.points.resize(points.rows());
    all.positions = points;
    for (int side = -1; side <= 1; ++side) {
      const std::vector<int>& which = groups[side + 1];
      if (which.empty()) continue;
      const bool restrict = side != 0;
      std::optional<ProjectionSurface> own;
      if (restrict || !full_surface || onto_mask) {
        std::vector<char> allowed =
            restrict ? AllowedTriangles(onto_topo, onto_labels, side) : std::vector<char>{};
        if (onto_mask) {
          if (allowed.empty()) {
            allowed = *onto_mask;
          } else {
            for (std::size_t t = 0; t < allowed.size(); ++t) allowed[t] &= (*onto_mask)[t];
          }
        }
        own.emplace(onto_topo, onto_pos, std::move(allowed));
      }
      const ProjectionSurface& surface = own ? *own : *full_surface;
      ProjectionResult r = closest_only
                               ? ProjectClosest(points, which, surface, o_.num_threads)
                               : ProjectCylindrical(points, which, surface, axis, po);
      for (int i : which) {
        all.points[i] = r.points[i];
        all.positions.row(i) = r.positions.row(i);
      }
      all.num_ray_hits += r.num_ray_hits;
      all.num_misses += r.num_misses;
      all.num_far_hits += r.num_far_hits;
    }
    return all;
  }

  void Project() {
    const auto start = Clock::now();
    if (o_.project_source) {
      const ProjectionResult r = ProjectBySide(
          morphed_, op_.source_labels_, Skin().topology, Skin().positions,
          op_.target_labels_, false, WaitForTargetSurface());
      op_.deformed_source_ = r.positions;
      s_.forward_ray_hits = r.num_ray_hits;
      s_.forward_misses = r.num_misses;
      s_.forward_far_hits = r.num_far_hits;
      if (r.num_misses > 0) {
        Warn(std::to_string(r.num_misses) +
             " morphed source vertices: projection ray missed the target, "
             "closest point used");
      }
    } else {
      op_.deformed_source_ = morphed_;
    }
    s_.seconds_projection = Seconds(start);
  }

  void AlignAndBind() {
    auto start = Clock::now();
    LipAlignmentSummary las;
    Mesh deformed{source_.topology, op_.deformed_source_};
    const Vertices aligned =
        AlignLipLines(Skin(), op_.target_lips_, op_.deformed_source_,
                      op_.source_lips_, target_lips_options_, &las);
    s_.lip_flipped_before = las.flipped_before;
    s_.lip_flipped_after = las.flipped_after;
    s_.lip_propagation_rings = las.rings;
    if (las.flipped_after > 0) {
      Warn(std::to_string(las.flipped_after) +
           " target triangles stay flipped by the temporary lip alignment");
    }
    s_.seconds_lips += Seconds(start);
    start = Clock::now();
    const ProjectionResult r = ProjectBySide(
        aligned, op_.target_labels_, source_.topology, op_.deformed_source_,
        op_.source_labels_, o_.reverse == ReverseProjection::kClosestPoint, nullptr,
        source_skin_ ? &source_skin_triangles_ : nullptr);
    op_.bindings_ = r.points;
    s_.reverse_ray_hits = r.num_ray_hits;
    s_.reverse_misses = r.num_misses;
    s_.reverse_far_hits = r.num_far_hits;
    s_.seconds_reverse = Seconds(start);
  }

  // The source's axes carried onto the target: the rotation of the polar
  // split of LandmarkAffine (orthonormal; the identity when the fit is not
  // finite, e.g. fewer landmarks than MatchLandmarks lets through here:
  // the morph then refuses them itself).
  Mat3 SourceAxesOnTarget() const {
    const Mat3 A = LandmarkAffine();
    if (!A.allFinite()) return Mat3::Identity();
    const Mat3 R = PolarRotation(A);
    return R.allFinite() && (R.transpose() * R).isIdentity(1e-9) ? R : Mat3::Identity();
  }

  // Least squares [A | t] over the landmark pairs: A.
  Mat3 LandmarkAffine() const {
    Mat3 A;
    FitLandmarkAffine(pairs_, -1, &A);
    return A;
  }

  void Adjust() {
    const auto start = Clock::now();
    // In the source's frame the full local map is estimated (both
    // adjustments), carried back by the frame's linear map, and only then
    // split into what the options keep: the direction adjustment is the
    // rotation, the magnitude adjustment the stretch of the whole map from
    // the source to the user's target, as without the frame.
    MotionAdjustmentOptions adjustment = o_.adjustment;
    if (frame_) adjustment.adjust_direction = adjustment.adjust_magnitude = true;
    std::vector<std::vector<int>> shared;
    for (const auto& g : DuplicateVertexGroups(
             source_.positions, source_lips_options_.duplicate_tolerance)) {
      std::vector<int> ids;
      for (VertexId v : g) ids.push_back(v.value());
      shared.push_back(ids);
    }
    if (o_.estimator != AdjustmentEstimator::kFramesAndBoxes) {
      const int n = source_.num_vertices();
      op_.transforms_.assign(n, Mat3::Identity());
      std::vector<Mat3> J(n);
      if (o_.estimator == AdjustmentEstimator::kGlobalAffine) {
        const Mat3 A = LandmarkAffine();
        std::fill(J.begin(), J.end(), A);
      } else {
        for (int v = 0; v < n; ++v) {
          J[v] = morph_.Jacobian(source_.positions.row(v).transpose());
        }
      }
      for (int pass = 0; pass < o_.jacobian_smoothing_passes; ++pass) {
        std::vector<Mat3> next = J;
        for (int v = 0; v < n; ++v) {
          const IndexRange ring = source_.topology.VertexNeighbors(VertexId(v));
          for (int u : ring) next[v] += J[u];
          next[v] /= static_cast<double>(ring.size() + 1);
        }
        J.swap(next);
      }
      for (int v = 0; v < n; ++v) {
        Mat3 stretch;
        const Mat3 R = PolarRotation(J[v], &stretch);
        Mat3 T = Mat3::Identity();
        if (adjustment.adjust_magnitude) T = stretch;
        if (adjustment.adjust_direction) T = T * R;
        op_.transforms_[v] = T;
      }
      // Duplicates share the first member's transform (they coincide, so
      // the Jacobian is the same anyway).
      for (const auto& g : shared) {
        for (int v : g) op_.transforms_[v] = op_.transforms_[g.front()];
      }
    } else {
      op_.transforms_ =
          ComputeMotionTransforms(source_.topology, source_.positions,
                                  op_.deformed_source_, shared, adjustment,
                                  &s_.adjustment);
    }
    if (frame_) {
      const bool direction = o_.adjustment.adjust_direction;
      const bool magnitude = o_.adjustment.adjust_magnitude;
      for (Mat3& T : op_.transforms_) {
        T = frame_->linear * T;
        if (direction && magnitude) continue;
        Mat3 stretch;
        const Mat3 R = PolarRotation(T, &stretch);
        T = (magnitude ? stretch : Mat3::Identity()) * (direction ? R : Mat3::Identity());
      }
    }
    s_.seconds_adjustment = Seconds(start);
  }

  void Assemble() {
    const auto start = Clock::now();
    op_.source_neutral_ = source_.positions;
    op_.target_neutral_ = OriginalTarget();
    if (o_.interpolation != MotionInterpolation::kGradientCorrected) {
      // swap: Eigen 3.4's SparseMatrix has no move assignment (a copy of
      // tens of MB of fresh pages otherwise).
      CloneOperator::Matrix m = AssembleCloneMatrix(
          source_.topology, op_.bindings_, op_.transforms_, o_.num_threads);
      op_.matrix_.swap(m);
      op_.BuildCompact(o_.num_threads);
      s_.nonzeros = static_cast<std::size_t>(op_.matrix_.nonZeros());
      s_.seconds_assembly = Seconds(start);
      return;
    }
    // Source lip labels keep every gradient on its own lip (the mesh's
    // 1-ring already stops at an open slit and at duplicated lip lines;
    // the labels also exclude a mouth corner touching both).
    GradientStencil stencil = ComputeGradientStencil(
        source_.topology, source_.positions, o_.gradient, op_.source_labels_);
    for (int v = 0; v < stencil.num_vertices(); ++v) {
      s_.gradient_fallback_vertices +=
          stencil.offset[v + 1] == stencil.offset[v];
    }
    // The factored form Apply runs (gradient_apply.h). The CSR matrix (the
    // reference: matrix(), Save) is assembled only when asked for: ≈ 0.2 s
    // of a 100k-vertex build that Apply does not need. Its non-zeros are
    // counted here from the scalar weights (a fraction of that).
    op_.gradient_ = std::make_shared<const internal::GradientApply>(
        internal::MakeGradientFactors(source_.topology, source_.positions,
                                      op_.bindings_, op_.transforms_, stencil,
                                      op_.source_labels_, op_.target_labels_));
    s_.nonzeros =
        GradientNonZeros(GradientRows(source_.topology, source_.positions,
                                      op_.bindings_, op_.transforms_, stencil,
                                      op_.source_labels_, op_.target_labels_),
                         o_.num_threads);
    auto lazy = std::make_shared<internal::LazyMatrix>();
    lazy->source_topology = source_.topology;
    lazy->stencil = std::move(stencil);
    lazy->num_threads = o_.num_threads;
    op_.lazy_matrix_ = std::move(lazy);
    s_.seconds_assembly = Seconds(start);
  }

  const Mesh& source_;
  const Mesh& target_;
  std::vector<std::vector<int>> parts_;  // MeshParts(target): [0] the skin
  std::vector<PartMotion> part_rule_;    // per secondary part
  std::optional<Mesh> skin_;             // the skin's polygons, when parts > 1
  Vertices skin_points_;                 // and its vertices' positions
  std::optional<Mesh> source_skin_;      // the source's, when it has parts
  std::vector<char> source_skin_vertex_, source_skin_triangles_;
  const LandmarkSet& sl_;
  const LandmarkSet& tl_;
  const CloneOptions& o_;
  CloneSummary& s_;
  LandmarkPairs pairs_;
  RbfMorphOptions morph_options_;  // o_.morph in the meshes' units
  LipOptions source_lips_options_, target_lips_options_;  // o_.lips, ditto
  std::thread background_;
  std::exception_ptr background_error_;
  std::optional<AabbTree> icp_tree_;  // of the target, for the ICP
  std::promise<void> icp_tree_ready_;
  std::shared_future<void> icp_tree_ready_future_ =
      icp_tree_ready_.get_future().share();
  ValidationReport report_;
  std::optional<ProjectionSurface> target_surface_;
  RbfMorph morph_;
  Vertices morphed_;
  CloneOperator op_;
  const TargetFrame* frame_ = nullptr;
  Vec3 contact_up_ = Vec3::UnitY();  // the lip contact's up, user's frame
};

CloneOperator CloneOperator::Build(const Mesh& source,
                                   const LandmarkSet& source_landmarks,
                                   const Mesh& target,
                                   const LandmarkSet& target_landmarks,
                                   const CloneOptions& options,
                                   CloneSummary* summary) {
  CloneSummary local;
  CloneSummary* s = summary ? summary : &local;
  *s = CloneSummary{};
  if (options.correspond_in_source_frame) {
    std::string why;
    if (!options.Check(&why)) throw InvalidInputError("clone options: " + why);
    const LandmarkPairs pairs = MatchLandmarks(source_landmarks, target_landmarks);
    // Fewer landmarks, or coplanar ones: the plain build reports them.
    if (pairs.names.size() >= 4) {
      const LandmarkFrame fit = FitLandmarkFrame(pairs);
      s->frame_fitted = true;
      s->frame_linear = fit.linear;
      s->frame_translation = fit.translation;
      s->frame_change = fit.change;
      const std::string refused = WhyNotAFrame(fit, options.source_frame_max_change);
      if (refused.empty()) {
        const TargetFrame frame{&target.positions, fit.linear, fit.translation};
        const Mat3 inverse = fit.linear.inverse();
        auto into_source = [&](const Vec3& x) -> Vec3 { return inverse * (x - fit.translation); };
        // Vertex by vertex (a matrix product's blocking depends on the
        // number of rows, and with it the rounding: a vertex must map to
        // the same point whatever else the mesh holds).
        Mesh mapped{target.topology, Vertices(target.positions.rows(), 3)};
        for (Eigen::Index i = 0; i < target.positions.rows(); ++i) {
          mapped.positions.row(i) = into_source(target.positions.row(i).transpose()).transpose();
        }
        LandmarkSet mapped_landmarks = target_landmarks;
        for (Landmark& l : mapped_landmarks.landmarks) l.position = into_source(l.position);
        // What the options say in the target's frame, in the source's.
        CloneOptions o = options;
        o.target_up = (inverse * options.target_up).normalized();
        o.projection.axis_direction = (inverse * options.projection.axis_direction).normalized();
        o.projection.axis_point = into_source(options.projection.axis_point);
        CloneOperator op =
            CloneBuilder(source, source_landmarks, mapped, mapped_landmarks, o, s, &frame).Run();
        s->in_source_frame = true;
        s->target_unit = DetectFaceUnit(pairs.target);  // the user's, not the mapped one's
        return op;
      }
      CloneOperator op =
          CloneBuilder(source, source_landmarks, target, target_landmarks, options, s).Run();
      const std::string w = "the landmarks' affine map onto the target is not used as the "
                            "correspondence frame (" + refused +
                            "): the correspondence is computed in the target's own frame";
      s->warnings.push_back(w);
      LogWarning(w);
      return op;
    }
  }
  return CloneBuilder(source, source_landmarks, target, target_landmarks,
                      options, s)
      .Run();
}

Vertices CloneOperator::ApplyMotion(const Vertices& source_motion,
                                    bool lip_contact, int num_threads) const {
  if (source_motion.rows() != num_source_vertices()) {
    throw InvalidInputError("clone operator: motion has " +
                            std::to_string(source_motion.rows()) +
                            " vertices, the source has " +
                            std::to_string(num_source_vertices()));
  }
  const Eigen::VectorXf x =
      Eigen::Map<const Eigen::VectorXd>(source_motion.data(),
                                        source_motion.size())
          .cast<float>();
  Eigen::VectorXf y(3 * num_target_vertices());
  ApplyOptions options;
  options.num_threads = num_threads;
  Apply(x.data(), y.data(), options);
  FinishMotion(y.data(), lip_contact);
  Vertices out(num_target_vertices(), 3);
  Eigen::Map<Eigen::VectorXd>(out.data(), out.size()) = y.cast<double>();
  return out;
}

void CloneOperator::SetPartMotion(PartMotion all,
                                  const std::vector<std::pair<int, PartMotion>>& overrides) {
  PartMotionRules rules = parts_;
  for (int k = 1; k <= static_cast<int>(rules.parts().size()); ++k) rules.SetMotion(k, all);
  for (const auto& [k, rule] : overrides) rules.SetMotion(k, rule);
  parts_ = std::move(rules);
}

void CloneOperator::FinishMotion(float* target_motion, bool lip_contact) const {
  if (lip_contact) lip_contact_.Resolve(target_motion);
  parts_.Apply(target_motion);
}

void CloneOperator::BuildCompact(int num_threads) {
  compact_.clear();
  const int nt = static_cast<int>(matrix_.rows() / 3);
  if (matrix_.rows() != 3 * static_cast<Eigen::Index>(nt) || nt == 0 ||
      !matrix_.isCompressed()) {
    return;
  }
  const int* outer = matrix_.outerIndexPtr();
  const int* inner = matrix_.innerIndexPtr();
  const float* val = matrix_.valuePtr();
  std::vector<CompactBlock> blocks((static_cast<std::size_t>(nt) + kLanes - 1) /
                                   kLanes);
  // A 16-byte load at offset o reads floats o..o+3; o + 4 > last_x runs past
  // the motion (padding lanes read vertex 0: flagged too if it is the last).
  const int last_x = static_cast<int>(matrix_.cols());
  // Fills one vertex; false if its rows are not the one-triangle pattern:
  // the three rows of a vertex must hold the same vertices, as whole column
  // triples 3v, 3v+1, 3v+2 (what AssembleCloneMatrix writes); anything
  // else keeps the CSR product.
  auto fill = [&](int i) {
    CompactBlock& blk = blocks[i / kLanes];
    const int lane = i % kLanes;
    const int n = outer[3 * i + 1] - outer[3 * i];
    if (n % 3 != 0 || n > 9) return false;
    const int count = n / 3;
    for (int a = 0; a < 3; ++a) {
      const int b = outer[3 * i + a];
      if (outer[3 * i + a + 1] - b != n) return false;
      for (int q = 0; q < count; ++q) {
        const int col = inner[b + 3 * q];
        if (col % 3 != 0 || inner[b + 3 * q + 1] != col + 1 ||
            inner[b + 3 * q + 2] != col + 2) {
          return false;
        }
        if (a == 0) {
          blk.offset[q][lane] = col;
        } else if (blk.offset[q][lane] != col) {
          return false;
        }
        for (int c = 0; c < 3; ++c) {
          blk.m[9 * a + 3 * q + c][lane] = val[b + 3 * q + c];
        }
      }
    }
    if (count > 0) {
      blk.unbound &= ~(1 << lane);
      for (int q = count; q < 3; ++q) blk.offset[q][lane] = blk.offset[0][lane];
    }
    for (int q = 0; q < 3; ++q) {
      if (blk.offset[q][lane] + 4 > last_x) blk.reads_last_vertex = 1;
    }
    return true;
  };
  const int nb = static_cast<int>(blocks.size());
  std::vector<char> ok(static_cast<std::size_t>(internal::ResolveThreads(num_threads)), 1);
  const int used = internal::ParallelChunks(nb, num_threads, 256, [&](int chunk, int begin, int end) {
    for (int k = begin; k < end; ++k) {
      CompactBlock& blk = blocks[k];
      std::memset(blk.offset, 0, sizeof(blk.offset));
      std::memset(blk.m, 0, sizeof(blk.m));
      blk.unbound = (1 << kLanes) - 1;
      blk.reads_last_vertex = 0;
      const int last = std::min(nt, (k + 1) * kLanes);
      for (int i = k * kLanes; i < last && ok[chunk]; ++i) ok[chunk] = fill(i);
    }
  });
  for (int c = 0; c < used; ++c) {
    if (!ok[c]) return;
  }
  compact_ = std::move(blocks);
}

namespace {

// Every kernel below sums each output's 9 terms in the CSR order (slot,
// then coordinate) with separate multiplies and adds (no FMA contraction:
// the AVX2 copy does not enable FMA), and the zero-padded slots add +0
// after the real terms, so the result equals the CSR product's bit for bit
// on every path.

// One block of `lanes` (≤ L) vertices, portable: 4-byte loads of the source
// coordinates, loops the compiler vectorises. The whole kernel on non-x86
// targets; on x86 the last (partial) block and blocks that read the last
// source vertex.
template <typename Block, int L>
inline __attribute__((always_inline)) void ApplyBlockPortable(
    const Block& blk, int lanes, const float* source_motion, float* out) {
  float g[9][L];
  for (int q = 0; q < 3; ++q) {
    for (int l = 0; l < L; ++l) {
      const float* x = source_motion + blk.offset[q][l];
      g[3 * q][l] = x[0];
      g[3 * q + 1][l] = x[1];
      g[3 * q + 2][l] = x[2];
    }
  }
  float s[3][L];
  for (int a = 0; a < 3; ++a) {
    for (int l = 0; l < L; ++l) s[a][l] = blk.m[9 * a][l] * g[0][l];
    for (int k = 1; k < 9; ++k) {
      for (int l = 0; l < L; ++l) s[a][l] += blk.m[9 * a + k][l] * g[k][l];
    }
  }
  if (blk.unbound) {
    for (int l = 0; l < L; ++l) {
      if (blk.unbound & (1 << l)) s[0][l] = s[1][l] = s[2][l] = 0.0f;
    }
  }
  for (int l = 0; l < lanes; ++l) {
    out[3 * l] = s[0][l];
    out[3 * l + 1] = s[1][l];
    out[3 * l + 2] = s[2][l];
  }
}

inline int BlockLanes(std::size_t b, std::size_t nt, int lanes) {
  return static_cast<int>(std::min<std::size_t>(lanes, nt - lanes * b));
}

template <typename Block, int L>
void ApplyBlocksPortable(const Block* blocks, std::size_t num_blocks,
                         std::size_t nt, const float* x, float* y) {
  for (std::size_t b = 0; b < num_blocks; ++b) {
    ApplyBlockPortable<Block, L>(blocks[b], BlockLanes(b, nt, L), x,
                                 y + 3 * L * b);
  }
}

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#define EXCLONE_CLONE_HAVE_X86_KERNELS 1

// Why these kernels are written out: the portable loop gathers the 72
// source coordinates of a block with 72 4-byte loads and ≈75 shuffles
// (inserts), and writes the xyz-interleaved output through the stack. Here
// each source vertex is one 16-byte load (x, y, z and a float that is
// dropped) and four of them are transposed in registers (4 unpacks, 3
// shuffles per 4 or 8 vertices); the output is interleaved in registers
// (6 shuffles, plus 3 lane permutes for AVX2). The operator stream is
// prefetched a few blocks ahead: at 100k target vertices (14 MB per frame,
// beyond the L2) the kernel otherwise waits on it.

// Blocks ahead of the one being applied whose cache lines are prefetched
// into L1 (8 blocks, ≈8 KB; see the clone README for the distances tried).
constexpr std::size_t kPrefetchBlocks = 8;

template <typename Block>
inline __attribute__((always_inline)) void PrefetchAhead(const Block* blocks,
                                                         std::size_t b,
                                                         std::size_t n) {
  if (b + kPrefetchBlocks >= n) return;
  const char* p = reinterpret_cast<const char*>(blocks + b + kPrefetchBlocks);
  for (std::size_t i = 0; i < sizeof(Block); i += 64) {
    _mm_prefetch(p + i, _MM_HINT_T0);
  }
}

// Source vertices o[0..3] (offsets of their x) as x, y, z vectors.
inline __attribute__((always_inline)) void Gather4(const float* x,
                                                   const std::int32_t* o,
                                                   __m128* gx, __m128* gy,
                                                   __m128* gz) {
  const __m128 a0 = _mm_loadu_ps(x + o[0]);
  const __m128 a1 = _mm_loadu_ps(x + o[1]);
  const __m128 a2 = _mm_loadu_ps(x + o[2]);
  const __m128 a3 = _mm_loadu_ps(x + o[3]);
  const __m128 t0 = _mm_unpacklo_ps(a0, a1);  // x0 x1 y0 y1
  const __m128 t1 = _mm_unpacklo_ps(a2, a3);  // x2 x3 y2 y3
  const __m128 t2 = _mm_unpackhi_ps(a0, a1);  // z0 z1 .  .
  const __m128 t3 = _mm_unpackhi_ps(a2, a3);  // z2 z3 .  .
  *gx = _mm_movelh_ps(t0, t1);
  *gy = _mm_movehl_ps(t1, t0);
  *gz = _mm_movelh_ps(t2, t3);
}

// x0..3, y0..3, z0..3 → x0 y0 z0 x1 | y1 z1 x2 y2 | z2 x3 y3 z3.
inline __attribute__((always_inline)) void Interleave4(__m128 x, __m128 y,
                                                       __m128 z, float* out) {
  const __m128 rxy = _mm_shuffle_ps(x, y, _MM_SHUFFLE(2, 0, 2, 0));
  const __m128 ryz = _mm_shuffle_ps(y, z, _MM_SHUFFLE(3, 1, 3, 1));
  const __m128 rzx = _mm_shuffle_ps(z, x, _MM_SHUFFLE(3, 1, 2, 0));
  _mm_storeu_ps(out, _mm_shuffle_ps(rxy, rzx, _MM_SHUFFLE(2, 0, 2, 0)));
  _mm_storeu_ps(out + 4, _mm_shuffle_ps(ryz, rxy, _MM_SHUFFLE(3, 1, 2, 0)));
  _mm_storeu_ps(out + 8, _mm_shuffle_ps(rzx, ryz, _MM_SHUFFLE(3, 1, 3, 1)));
}

// SSE2 (the x86-64 baseline): a full block as two halves of 4 lanes.
template <typename Block, int L>
void ApplyBlocksSse2(const Block* blocks, std::size_t num_blocks,
                     std::size_t nt, const float* x, float* y) {
  static_assert(L == 8, "the x86 kernels are written for 8 lanes");
  for (std::size_t b = 0; b < num_blocks; ++b) {
    const Block& blk = blocks[b];
    PrefetchAhead(blocks, b, num_blocks);
    float* out = y + 3 * L * b;
    const int lanes = BlockLanes(b, nt, L);
    if (lanes < L || blk.reads_last_vertex) {
      ApplyBlockPortable<Block, L>(blk, lanes, x, out);
      continue;
    }
    for (int h = 0; h < 2; ++h) {
      __m128 g[9];
      for (int q = 0; q < 3; ++q) {
        Gather4(x, &blk.offset[q][4 * h], &g[3 * q], &g[3 * q + 1],
                &g[3 * q + 2]);
      }
      __m128 s[3];
      for (int a = 0; a < 3; ++a) {
        s[a] = _mm_mul_ps(_mm_load_ps(&blk.m[9 * a][4 * h]), g[0]);
        for (int k = 1; k < 9; ++k) {
          s[a] = _mm_add_ps(
              s[a], _mm_mul_ps(_mm_load_ps(&blk.m[9 * a + k][4 * h]), g[k]));
        }
      }
      if (blk.unbound) {
        const __m128i bits = _mm_setr_epi32(1 << (4 * h), 2 << (4 * h),
                                            4 << (4 * h), 8 << (4 * h));
        const __m128 keep = _mm_castsi128_ps(_mm_cmpeq_epi32(
            _mm_and_si128(_mm_set1_epi32(blk.unbound), bits),
            _mm_setzero_si128()));
        for (int a = 0; a < 3; ++a) s[a] = _mm_and_ps(s[a], keep);
      }
      Interleave4(s[0], s[1], s[2], out + 12 * h);
    }
  }
}

template <typename Block, int L>
__attribute__((target("avx2"))) void ApplyBlocksAvx2(
    const Block* blocks, std::size_t num_blocks, std::size_t nt,
    const float* x, float* y) {
  static_assert(L == 8, "the x86 kernels are written for 8 lanes");
  for (std::size_t b = 0; b < num_blocks; ++b) {
    const Block& blk = blocks[b];
    PrefetchAhead(blocks, b, num_blocks);
    float* out = y + 3 * L * b;
    const int lanes = BlockLanes(b, nt, L);
    if (lanes < L || blk.reads_last_vertex) {
      ApplyBlockPortable<Block, L>(blk, lanes, x, out);
      continue;
    }
    // Lanes l and l + 4 share a register: the in-lane transposes then give
    // x0..x7 in order.
    __m256 g[9];
    for (int q = 0; q < 3; ++q) {
      const std::int32_t* o = blk.offset[q];
      __m256 a[4];
      for (int l = 0; l < 4; ++l) {
        a[l] = _mm256_insertf128_ps(
            _mm256_castps128_ps256(_mm_loadu_ps(x + o[l])),
            _mm_loadu_ps(x + o[l + 4]), 1);
      }
      const __m256 t0 = _mm256_unpacklo_ps(a[0], a[1]);
      const __m256 t1 = _mm256_unpacklo_ps(a[2], a[3]);
      const __m256 t2 = _mm256_unpackhi_ps(a[0], a[1]);
      const __m256 t3 = _mm256_unpackhi_ps(a[2], a[3]);
      g[3 * q] = _mm256_shuffle_ps(t0, t1, _MM_SHUFFLE(1, 0, 1, 0));
      g[3 * q + 1] = _mm256_shuffle_ps(t0, t1, _MM_SHUFFLE(3, 2, 3, 2));
      g[3 * q + 2] = _mm256_shuffle_ps(t2, t3, _MM_SHUFFLE(1, 0, 1, 0));
    }
    __m256 s[3];
    for (int a = 0; a < 3; ++a) {
      s[a] = _mm256_mul_ps(_mm256_load_ps(blk.m[9 * a]), g[0]);
      for (int k = 1; k < 9; ++k) {
        s[a] = _mm256_add_ps(
            s[a], _mm256_mul_ps(_mm256_load_ps(blk.m[9 * a + k]), g[k]));
      }
    }
    if (blk.unbound) {
      const __m256i bits = _mm256_setr_epi32(1, 2, 4, 8, 16, 32, 64, 128);
      const __m256 keep = _mm256_castsi256_ps(_mm256_cmpeq_epi32(
          _mm256_and_si256(_mm256_set1_epi32(blk.unbound), bits),
          _mm256_setzero_si256()));
      for (int a = 0; a < 3; ++a) s[a] = _mm256_and_ps(s[a], keep);
    }
    // Per 128-bit lane as Interleave4, then the halves put in order.
    const __m256 rxy = _mm256_shuffle_ps(s[0], s[1], _MM_SHUFFLE(2, 0, 2, 0));
    const __m256 ryz = _mm256_shuffle_ps(s[1], s[2], _MM_SHUFFLE(3, 1, 3, 1));
    const __m256 rzx = _mm256_shuffle_ps(s[2], s[0], _MM_SHUFFLE(3, 1, 2, 0));
    const __m256 r0 = _mm256_shuffle_ps(rxy, rzx, _MM_SHUFFLE(2, 0, 2, 0));
    const __m256 r1 = _mm256_shuffle_ps(ryz, rxy, _MM_SHUFFLE(3, 1, 2, 0));
    const __m256 r2 = _mm256_shuffle_ps(rzx, ryz, _MM_SHUFFLE(3, 1, 3, 1));
    _mm256_storeu_ps(out, _mm256_permute2f128_ps(r0, r1, 0x20));
    _mm256_storeu_ps(out + 8, _mm256_permute2f128_ps(r2, r0, 0x30));
    _mm256_storeu_ps(out + 16, _mm256_permute2f128_ps(r1, r2, 0x31));
  }
}

bool CpuHasAvx2() {
  static const bool has = __builtin_cpu_supports("avx2");
  return has;
}
#endif

}  // namespace

bool CloneOperator::KernelAvailable(Kernel kernel) {
  switch (kernel) {
    case Kernel::kAuto:
    case Kernel::kPortable:
      return true;
#ifdef EXCLONE_CLONE_HAVE_X86_KERNELS
    case Kernel::kSse2:
      return true;
    case Kernel::kAvx2:
      return CpuHasAvx2();
    case Kernel::kAvx512:
      return CpuHasAvx2() && internal::GradientAvx512Available();
#endif
    default:
      return false;
  }
}

void CloneOperator::Apply(const float* source_motion,
                          float* target_motion) const {
  Apply(source_motion, target_motion, Kernel::kAuto);
}

namespace {

void CheckKernel(CloneOperator::Kernel kernel) {
  if (!CloneOperator::KernelAvailable(kernel)) {
    throw InvalidInputError(
        "clone operator: the requested Apply kernel is not available on this "
        "CPU or build");
  }
}

// The factored form's kernel for `kernel` (available).
internal::GradientApply::Simd GradientSimd(CloneOperator::Kernel kernel) {
  using Kernel = CloneOperator::Kernel;
  using Simd = internal::GradientApply::Simd;
  Simd simd = Simd::kPortable;
#ifdef EXCLONE_CLONE_HAVE_X86_KERNELS
  if (kernel == Kernel::kAuto) {
    kernel = CloneOperator::KernelAvailable(Kernel::kAvx512) ? Kernel::kAvx512
             : CpuHasAvx2()                                  ? Kernel::kAvx2
                                                             : Kernel::kSse2;
  }
  if (kernel == Kernel::kAvx512) {
    simd = Simd::kAvx512;
  } else if (kernel == Kernel::kAvx2 && internal::GradientAvx2Available()) {
    simd = Simd::kAvx2;
  } else if (kernel == Kernel::kSse2 && internal::GradientSse2Available()) {
    simd = Simd::kSse2;
  }
#else
  (void)kernel;
#endif
  return simd;
}

// The compact layout's kernel for `kernel` (available): kAvx2, kSse2 or
// kPortable.
CloneOperator::Kernel CompactKernel(CloneOperator::Kernel kernel) {
  using Kernel = CloneOperator::Kernel;
#ifdef EXCLONE_CLONE_HAVE_X86_KERNELS
  if (kernel == Kernel::kAuto || kernel == Kernel::kAvx512) {
    kernel = CpuHasAvx2() ? Kernel::kAvx2 : Kernel::kSse2;
  }
  return kernel;
#else
  (void)kernel;
  return Kernel::kPortable;
#endif
}

}  // namespace

void CloneOperator::ApplyCompactBlocks(std::size_t block_begin,
                                       std::size_t block_end,
                                       const float* source_motion,
                                       float* target_motion,
                                       Kernel kernel) const {
  // 120 bytes of operator per target vertex, streamed once; the source
  // motion (12 bytes per source vertex) stays in cache. Blocks
  // [block_begin, block_end): target vertices from kLanes · block_begin.
  const std::size_t nt =
      static_cast<std::size_t>(num_target_vertices()) - kLanes * block_begin;
  const CompactBlock* blocks = compact_.data() + block_begin;
  const std::size_t nb = block_end - block_begin;
  float* y = target_motion + 3 * kLanes * block_begin;
#ifdef EXCLONE_CLONE_HAVE_X86_KERNELS
  if (kernel == Kernel::kAvx2) {
    ApplyBlocksAvx2<CompactBlock, kLanes>(blocks, nb, nt, source_motion, y);
    return;
  }
  if (kernel == Kernel::kSse2) {
    ApplyBlocksSse2<CompactBlock, kLanes>(blocks, nb, nt, source_motion, y);
    return;
  }
#endif
  ApplyBlocksPortable<CompactBlock, kLanes>(blocks, nb, nt, source_motion, y);
}

void CloneOperator::Apply(const float* source_motion, float* target_motion,
                          Kernel kernel) const {
  CheckKernel(kernel);
  if (gradient_) {
    gradient_->Apply(source_motion, target_motion, GradientSimd(kernel));
    return;
  }
  if (compact_.empty()) {
    const Eigen::Map<const Eigen::VectorXf> x(source_motion, matrix_.cols());
    Eigen::Map<Eigen::VectorXf> y(target_motion, matrix_.rows());
    y.noalias() = matrix_ * x;
    return;
  }
  ApplyCompactBlocks(0, compact_.size(), source_motion, target_motion,
                     CompactKernel(kernel));
}

int CloneOperator::ApplyChunks(const ApplyOptions& options) const {
  const int nt = num_target_vertices();
  const int threads = internal::ResolveThreads(options.num_threads);
  long long chunks = std::min<long long>(
      threads, nt / std::max(1, options.min_target_vertices_per_thread));
  if (gradient_) {
    chunks = std::min<long long>(chunks, gradient_->num_segments());
  } else if (!compact_.empty()) {
    chunks =
        std::min<long long>(chunks, static_cast<long long>(compact_.size()));
  }
  chunks = std::min<long long>(chunks, internal::WorkerPool::kMaxChunks);
  return static_cast<int>(std::max<long long>(1, chunks));
}

void CloneOperator::Apply(const float* source_motion, float* target_motion,
                          const ApplyOptions& options) const {
  CheckKernel(options.kernel);
  if (options.num_threads < 0 || options.min_target_vertices_per_thread < 0) {
    throw InvalidInputError(
        "clone operator: Apply needs num_threads >= 0 and "
        "min_target_vertices_per_thread >= 0");
  }
  const int chunks = ApplyChunks(options);
  if (chunks <= 1) {
    Apply(source_motion, target_motion, options.kernel);
    return;
  }
  internal::WorkerPool& pool = internal::WorkerPool::Instance();
  if (gradient_) {
    const internal::GradientApply::Simd simd = GradientSimd(options.kernel);
    const internal::GradientApply& g = *gradient_;
    if (!g.ChunksOverlap(chunks)) {
      // One job: each chunk runs pass 1 over the blocks its target
      // vertices read (its own scratch), then its part of pass 2.
      auto chunk = [&](int c) {
        g.ApplyChunk(source_motion, target_motion, simd, c, chunks);
      };
      pool.RunChunks(chunks, chunk);
      return;
    }
    // Two jobs over one scratch (this thread's): pass 1 split, then pass 2.
    float* scratch = g.ThreadScratch();
    auto pass1 = [&](int c) {
      const internal::GradientApply::Range r = g.SplitRange(c, chunks);
      g.SourcePass(source_motion, scratch, simd, r.block_begin, r.block_end);
    };
    auto pass2 = [&](int c) {
      const internal::GradientApply::Range r = g.SplitRange(c, chunks);
      g.TargetPass(target_motion, scratch, simd, r.entry_begin, r.entry_end);
    };
    pool.RunChunks(chunks, pass1);
    pool.RunChunks(chunks, pass2);
    return;
  }
  if (compact_.empty()) {
    // The CSR product by ranges of target vertices: each row's sum as in
    // the whole product (Eigen's row-major kernel, row by row).
    const Eigen::Map<const Eigen::VectorXf> x(source_motion, matrix_.cols());
    const long long nt = num_target_vertices();
    auto chunk = [&](int c) {
      const Eigen::Index r0 = 3 * (nt * c / chunks);
      const Eigen::Index r1 = 3 * (nt * (c + 1) / chunks);
      Eigen::Map<Eigen::VectorXf> y(target_motion + r0, r1 - r0);
      y.noalias() = matrix_.middleRows(r0, r1 - r0) * x;
    };
    pool.RunChunks(chunks, chunk);
    return;
  }
  const Kernel kernel = CompactKernel(options.kernel);
  const long long nb = static_cast<long long>(compact_.size());
  auto chunk = [&](int c) {
    ApplyCompactBlocks(static_cast<std::size_t>(nb * c / chunks),
                       static_cast<std::size_t>(nb * (c + 1) / chunks),
                       source_motion, target_motion, kernel);
  };
  pool.RunChunks(chunks, chunk);
}

std::size_t CloneOperator::gradient_bytes() const {
  return gradient_ ? gradient_->layout_bytes() : 0;
}

std::size_t CloneOperator::gradient_scratch_bytes() const {
  return gradient_ ? gradient_->scratch_bytes() : 0;
}

Animation CloneOperator::ApplyAnimation(const Animation& source,
                                        int num_threads) const {
  if (source.num_vertices() != num_source_vertices()) {
    throw InvalidInputError("clone operator: the animation has " +
                            std::to_string(source.num_vertices()) +
                            " vertices per frame, the source mesh " +
                            std::to_string(num_source_vertices()));
  }
  Animation out;
  out.frame_rate = source.frame_rate;
  out.start_frame = source.start_frame;
  // Every row is written by ApplyFrames: no zero fill (on a fresh
  // 100k-vertex take the fill doubled the first-touch cost of the output).
  // ApplyFrames checks num_threads.
  out.frames.resize(source.num_frames(), 3 * num_target_vertices());
  ApplyFrames(source.frames.data(), source.num_frames(), out.frames.data(),
              num_threads);
  return out;
}

void CloneOperator::ApplyFrames(const float* source_frames, int num_frames,
                                float* target_frames, int num_threads) const {
  if (num_frames < 0 || num_threads < 0) {
    throw InvalidInputError(
        "clone operator: ApplyFrames needs num_frames >= 0 and num_threads >= 0");
  }
  const Eigen::Index ns = 3 * Eigen::Index(num_source_vertices());
  const Eigen::Index nt = 3 * Eigen::Index(num_target_vertices());
  const Eigen::VectorXf s0 =
      Eigen::Map<const Eigen::VectorXd>(source_neutral_.data(),
                                        source_neutral_.size())
          .cast<float>();
  const Eigen::VectorXf t0 =
      Eigen::Map<const Eigen::VectorXd>(target_neutral_.data(),
                                        target_neutral_.size())
          .cast<float>();
  const int nf = num_frames;
  const int threads = internal::ResolveThreads(num_threads);
  // Frames [f0, f1), each with the single-threaded Apply (or, for one
  // frame, the threaded one): every frame's bits are Apply's.
  ApplyOptions options;
  options.num_threads = nf == 1 ? num_threads : 1;
  auto frames = [&](int f0, int f1) {
    Eigen::VectorXf motion(ns), result(nt);
    for (int f = f0; f < f1; ++f) {
      motion = Eigen::Map<const Eigen::VectorXf>(source_frames + f * ns, ns) - s0;
      Apply(motion.data(), result.data(), options);
      FinishMotion(result.data());
      Eigen::Map<Eigen::VectorXf>(target_frames + f * nt, nt) = t0 + result;
    }
  };
  if (threads < 2 || nf < 2) {
    frames(0, nf);
    return;
  }
  // ≈ 8 chunks per thread, claimed as the threads get free: a thread
  // slowed by another process then holds up only its last few frames.
  const int per_chunk = std::max(
      {1, nf / (8 * threads), (nf + internal::WorkerPool::kMaxChunks - 1) /
                                  internal::WorkerPool::kMaxChunks});
  const int chunks = (nf + per_chunk - 1) / per_chunk;
  auto chunk = [&](int c) {
    frames(c * per_chunk, std::min(nf, (c + 1) * per_chunk));
  };
  internal::WorkerPool::Instance().RunChunks(chunks, chunk, threads - 1);
}

namespace {
// Version 1: matrix, neutrals, optional LIPC. Version 2 (a gradient-
// corrected operator with its factored form): the same plus a GRAD section
// (older readers reject the file by its magic instead of misreading it).
constexpr char kMagic[10] = {'E', 'X', 'C', 'L', 'O', 'N', 'E', 'O', 'P', '1'};
constexpr char kMagic2[10] = {'E', 'X', 'C', 'L', 'O', 'N', 'E', 'O', 'P', '2'};
constexpr char kContactTag[4] = {'L', 'I', 'P', 'C'};
constexpr char kGradientTag[4] = {'G', 'R', 'A', 'D'};
constexpr char kPartsTag[4] = {'P', 'A', 'R', 'T'};

template <typename T>
void Put(std::ostream& os, const T& v) {
  os.write(reinterpret_cast<const char*>(&v), sizeof(T));
}
template <typename T>
void PutArray(std::ostream& os, const T* p, std::size_t n) {
  os.write(reinterpret_cast<const char*>(p), static_cast<std::streamsize>(n * sizeof(T)));
}

class Reader {
 public:
  Reader(std::string data, std::string name)
      : data_(std::move(data)), name_(std::move(name)) {}
  template <typename T>
  void Get(T* out, std::size_t n = 1) {
    const std::size_t bytes = n * sizeof(T);
    if (bytes / sizeof(T) != n || pos_ + bytes > data_.size()) {
      throw IoError(name_ + ": truncated at byte " + std::to_string(pos_) +
                    " (file has " + std::to_string(data_.size()) + " bytes)");
    }
    std::memcpy(out, data_.data() + pos_, bytes);
    pos_ += bytes;
  }
  std::size_t pos() const { return pos_; }
  std::size_t size() const { return data_.size(); }

 private:
  std::string data_;
  std::string name_;
  std::size_t pos_ = 0;
};
}  // namespace

void CloneOperator::Save(const std::filesystem::path& path) const {
  WriteFileAtomically(path, [&](std::ostream& os) {
    os.write(gradient_ ? kMagic2 : kMagic, sizeof(kMagic));
    const std::int32_t ns = num_source_vertices(), nt = num_target_vertices();
    const Matrix& m = matrix();  // assembles a built gradient operator's
    const std::int64_t nnz = m.nonZeros();
    Put(os, ns);
    Put(os, nt);
    Put(os, nnz);
    PutArray(os, m.outerIndexPtr(), static_cast<std::size_t>(m.rows()) + 1);
    PutArray(os, m.innerIndexPtr(), static_cast<std::size_t>(nnz));
    PutArray(os, m.valuePtr(), static_cast<std::size_t>(nnz));
    PutArray(os, source_neutral_.data(), static_cast<std::size_t>(source_neutral_.size()));
    PutArray(os, target_neutral_.data(), static_cast<std::size_t>(target_neutral_.size()));
    if (gradient_) {
      // "GRAD", int32 #stencil entries, stencil offsets (#source + 1
      // int32), neighbours (int32), g (3 float each), T (9 float per
      // source vertex), per target vertex 3 corners (int32) and 12 floats
      // (b, c per corner).
      const internal::GradientFactors& f = gradient_->factors();
      os.write(kGradientTag, sizeof(kGradientTag));
      Put(os, static_cast<std::int32_t>(f.neighbor.size()));
      PutArray(os, f.offset.data(), f.offset.size());
      PutArray(os, f.neighbor.data(), f.neighbor.size());
      PutArray(os, f.g.data(), f.g.size());
      PutArray(os, f.t.data(), f.t.size());
      PutArray(os, f.corner.data(), f.corner.size());
      PutArray(os, f.w.data(), f.w.size());
    }
    if (!lip_contact_.empty()) {
      // "LIPC", int32 #samples, int32 #pushed, int32 passes, up (3 double),
      // per sample 4 int32 + 2 float, per pushed vertex int32 + 2 float.
      const LipContact& c = lip_contact_;
      os.write(kContactTag, sizeof(kContactTag));
      const std::int32_t k = static_cast<std::int32_t>(c.upper0.size());
      const std::int32_t m = static_cast<std::int32_t>(c.vertex.size());
      Put(os, k);
      Put(os, m);
      Put(os, static_cast<std::int32_t>(c.passes));
      PutArray(os, c.up.data(), 3);
      for (const auto* a : {&c.upper0, &c.upper1, &c.lower0, &c.lower1}) {
        PutArray(os, a->data(), a->size());
      }
      PutArray(os, c.upper_t.data(), c.upper_t.size());
      PutArray(os, c.lower_t.data(), c.lower_t.size());
      PutArray(os, c.vertex.data(), c.vertex.size());
      PutArray(os, c.at.data(), c.at.size());
      PutArray(os, c.weight.data(), c.weight.size());
    }
    if (!parts_.empty()) {
      // "PART", int32 #parts, per part int32 rule (PartMotion), int32
      // #vertices, the vertex ids (int32).
      os.write(kPartsTag, sizeof(kPartsTag));
      Put(os, static_cast<std::int32_t>(parts_.parts().size()));
      for (const PartMotionRules::Part& p : parts_.parts()) {
        Put(os, static_cast<std::int32_t>(p.motion));
        Put(os, static_cast<std::int32_t>(p.vertices.size()));
        PutArray(os, p.vertices.data(), p.vertices.size());
      }
    }
  });
}

CloneOperator CloneOperator::Load(const std::filesystem::path& path) {
  const std::string name = path.string();
  Reader r(ReadFileToString(path), name);
  char magic[sizeof(kMagic)];
  r.Get(magic, sizeof(kMagic));
  const bool version2 = std::memcmp(magic, kMagic2, sizeof(kMagic2)) == 0;
  if (!version2 && std::memcmp(magic, kMagic, sizeof(kMagic)) != 0) {
    if (std::memcmp(magic, kMagic, sizeof(kMagic) - 1) == 0) {
      throw IoError(name + ": clone operator file version '" +
                    std::string(1, magic[sizeof(kMagic) - 1]) +
                    "' is not supported (this build reads versions 1 and 2)");
    }
    throw IoError(name + ": not an exclone clone operator (bad magic at byte 0)");
  }
  std::int32_t ns = 0, nt = 0;
  std::int64_t nnz = 0;
  r.Get(&ns);
  r.Get(&nt);
  r.Get(&nnz);
  // At most every entry of the 3·nt × 3·ns matrix, int32-indexable (a
  // linear operator has ≤ 27 per target vertex, a gradient-corrected one
  // the 1-rings of its triangle); the file-size test bounds the allocation.
  if (ns <= 0 || nt <= 0 || nnz < 0 || nnz > 2147483647LL ||
      nnz / (3LL * nt) > 3LL * ns ||
      (3LL * nt + 1) * 4 + nnz * 8 + (ns + nt) * 24LL > static_cast<long long>(r.size())) {
    throw IoError(name + ": inconsistent sizes in the header (source " +
                  std::to_string(ns) + ", target " + std::to_string(nt) +
                  " vertices, " + std::to_string(nnz) + " non-zeros)");
  }
  std::vector<int> outer(3 * static_cast<std::size_t>(nt) + 1);
  std::vector<int> inner(static_cast<std::size_t>(nnz));
  std::vector<float> values(static_cast<std::size_t>(nnz));
  r.Get(outer.data(), outer.size());
  r.Get(inner.data(), inner.size());
  r.Get(values.data(), values.size());
  if (outer.front() != 0 || outer.back() != nnz) {
    throw IoError(name + ": corrupt row index");
  }
  for (std::size_t i = 1; i < outer.size(); ++i) {
    if (outer[i] < outer[i - 1]) throw IoError(name + ": corrupt row index");
  }
  for (std::size_t k = 0; k < inner.size(); ++k) {
    if (inner[k] < 0 || inner[k] >= 3 * ns) {
      throw IoError(name + ": column index out of range at entry " +
                    std::to_string(k));
    }
    if (!std::isfinite(values[k])) {
      throw IoError(name + ": non-finite value at entry " + std::to_string(k));
    }
  }
  CloneOperator op;
  op.source_neutral_.resize(ns, 3);
  op.target_neutral_.resize(nt, 3);
  r.Get(op.source_neutral_.data(), static_cast<std::size_t>(op.source_neutral_.size()));
  r.Get(op.target_neutral_.data(), static_cast<std::size_t>(op.target_neutral_.size()));
  std::optional<internal::GradientFactors> factors;
  if (version2) {
    char tag[sizeof(kGradientTag)];
    r.Get(tag, sizeof(tag));
    if (std::memcmp(tag, kGradientTag, sizeof(tag)) != 0) {
      throw IoError(name + ": missing gradient section at byte " +
                    std::to_string(r.pos() - sizeof(tag)));
    }
    std::int32_t entries = 0;
    r.Get(&entries);
    if (entries < 0 ||
        (ns + 1LL) * 4 + entries * 16LL + ns * 36LL + nt * 60LL >
            static_cast<long long>(r.size() - r.pos())) {
      throw IoError(name + ": inconsistent gradient section at byte " +
                    std::to_string(r.pos()));
    }
    internal::GradientFactors& f = factors.emplace();
    f.num_source = ns;
    f.num_target = nt;
    f.offset.resize(ns + 1);
    f.neighbor.resize(entries);
    f.g.resize(3 * static_cast<std::size_t>(entries));
    f.t.resize(9 * static_cast<std::size_t>(ns));
    f.corner.resize(3 * static_cast<std::size_t>(nt));
    f.w.resize(12 * static_cast<std::size_t>(nt));
    r.Get(f.offset.data(), f.offset.size());
    r.Get(f.neighbor.data(), f.neighbor.size());
    r.Get(f.g.data(), f.g.size());
    r.Get(f.t.data(), f.t.size());
    r.Get(f.corner.data(), f.corner.size());
    r.Get(f.w.data(), f.w.size());
    const std::string why = f.Validate();
    if (!why.empty()) throw IoError(name + ": gradient section: " + why);
  }
  // Optional sections, in this order: LIPC, PART.
  char tag[4] = {0, 0, 0, 0};
  bool have_tag = false;
  auto next_tag = [&] {
    have_tag = r.size() - r.pos() >= sizeof(tag);
    if (have_tag) r.Get(tag, sizeof(tag));
  };
  next_tag();
  if (have_tag && std::memcmp(tag, kContactTag, sizeof(tag)) == 0) {
    LipContact& c = op.lip_contact_;
    std::int32_t k = 0, m = 0, passes = 0;
    r.Get(&k);
    r.Get(&m);
    r.Get(&passes);
    if (k < 2 || m < 0 || m > nt || passes < 1 ||
        static_cast<long long>(k) * 24 + m * 12LL >
            static_cast<long long>(r.size() - r.pos())) {
      throw IoError(name + ": inconsistent lip contact section");
    }
    r.Get(c.up.data(), 3);
    c.passes = passes;
    for (auto* a : {&c.upper0, &c.upper1, &c.lower0, &c.lower1}) {
      a->resize(k);
      r.Get(a->data(), a->size());
      for (int v : *a) {
        if (v < 0 || v >= nt) throw IoError(name + ": lip contact vertex out of range");
      }
    }
    c.upper_t.resize(k);
    c.lower_t.resize(k);
    r.Get(c.upper_t.data(), c.upper_t.size());
    r.Get(c.lower_t.data(), c.lower_t.size());
    c.vertex.resize(m);
    c.at.resize(m);
    c.weight.resize(m);
    r.Get(c.vertex.data(), c.vertex.size());
    r.Get(c.at.data(), c.at.size());
    r.Get(c.weight.data(), c.weight.size());
    for (int i = 0; i < m; ++i) {
      if (c.vertex[i] < 0 || c.vertex[i] >= nt || !(c.at[i] >= 0) ||
          !(c.at[i] <= k - 1) || !std::isfinite(c.weight[i])) {
        throw IoError(name + ": corrupt lip contact entry " + std::to_string(i));
      }
    }
    if (!c.up.allFinite()) throw IoError(name + ": corrupt lip contact section");
    c.SetNeutral(op.target_neutral_);
    next_tag();
  }
  if (have_tag && std::memcmp(tag, kPartsTag, sizeof(tag)) == 0) {
    std::int32_t count = 0;
    r.Get(&count);
    if (count < 1 || count > nt) throw IoError(name + ": inconsistent parts section");
    std::vector<PartMotionRules::Part> parts(count);
    for (PartMotionRules::Part& p : parts) {
      std::int32_t rule = 0, size = 0;
      r.Get(&rule);
      r.Get(&size);
      if (rule < 0 || rule > static_cast<std::int32_t>(PartMotion::kRigid) || size < 1 ||
          size > nt || size * 4LL > static_cast<long long>(r.size() - r.pos())) {
        throw IoError(name + ": corrupt parts section at byte " + std::to_string(r.pos()));
      }
      p.motion = static_cast<PartMotion>(rule);
      p.vertices.resize(size);
      r.Get(p.vertices.data(), p.vertices.size());
    }
    try {
      op.parts_ = PartMotionRules(std::move(parts), op.target_neutral_);
    } catch (const InvalidInputError& e) {
      throw IoError(name + ": parts section: " + e.what());
    }
    next_tag();
  }
  if (have_tag) {
    throw IoError(name + ": unknown section at byte " + std::to_string(r.pos() - sizeof(tag)));
  }
  if (r.pos() != r.size()) {
    throw IoError(name + ": " + std::to_string(r.size() - r.pos()) +
                  " unexpected trailing bytes");
  }
  op.matrix_ = Eigen::Map<const Matrix>(3 * nt, 3 * ns, nnz, outer.data(),
                                        inner.data(), values.data());
  if (!factors) op.BuildCompact();
  if (factors) {
    op.gradient_ =
        std::make_shared<const internal::GradientApply>(std::move(*factors));
    // The factored form must be the matrix's operator: one probe motion
    // through both (float rounding of a consistent pair: ≈1e-6 of the
    // largest output; an edited or mismatched section: O(1)).
    Eigen::VectorXf x(3 * static_cast<Eigen::Index>(ns));
    for (Eigen::Index j = 0; j < x.size(); ++j) {
      x(j) = static_cast<float>(std::sin(0.37 * static_cast<double>(j) + 0.1));
    }
    const Eigen::VectorXf expected = op.matrix_ * x;
    Eigen::VectorXf y(expected.size());
    op.gradient_->Apply(x.data(), y.data(),
                        internal::GradientApply::Simd::kPortable);
    const float scale = expected.cwiseAbs().maxCoeff();
    const float diff = (y - expected).cwiseAbs().maxCoeff();
    if (!(diff <= 1e-4f * scale + 1e-30f)) {
      throw IoError(name + ": the gradient section does not match the matrix "
                    "(probe difference " + std::to_string(diff) + " of " +
                    std::to_string(scale) + ")");
    }
  }
  return op;
}

}  // namespace exclone::clone
