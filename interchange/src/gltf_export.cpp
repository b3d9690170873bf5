// glTF 2.0 binary export through tinygltf (see gltf_export.h for the
// layout and the dense-animation schemes).
#include "exclone/interchange/gltf_export.h"

#include "exclone/core/atomic_file.h"
#include "exclone/core/errors.h"
#include "exclone/core/log.h"
#include "exclone/interchange/dense_basis.h"

#include <cmath>
#include <cstring>
#include <sstream>
#include <tiny_gltf.h>

namespace exclone::interchange {
namespace {

// Appends raw little-endian data as its own buffer view (4-byte aligned,
// which every accessor here needs) and returns the view's index.
int AddView(tinygltf::Model& model,
            const void* data,
            size_t bytes,
            int target) {
  auto& buffer = model.buffers[0].data;
  while (buffer.size() % 4) buffer.push_back(0);
  tinygltf::BufferView view;
  view.buffer = 0;
  view.byteOffset = buffer.size();
  view.byteLength = bytes;
  view.target = target;
  const auto* p = static_cast<const unsigned char*>(data);
  buffer.insert(buffer.end(), p, p + bytes);
  model.bufferViews.push_back(view);
  return static_cast<int>(model.bufferViews.size()) - 1;
}

// A float accessor over `values` (count × components floats) with min/max
// (required for POSITION and animation inputs, harmless elsewhere).
int AddFloatAccessor(tinygltf::Model& model,
                     const std::vector<float>& values,
                     int components,
                     int type,
                     int target) {
  const size_t count = values.size() / components;
  tinygltf::Accessor a;
  a.bufferView = AddView(model, values.data(), values.size() * 4, target);
  a.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
  a.count = count;
  a.type = type;
  a.minValues.assign(components, std::numeric_limits<double>::infinity());
  a.maxValues.assign(components, -std::numeric_limits<double>::infinity());
  for (size_t i = 0; i < count; ++i) {
    for (int c = 0; c < components; ++c) {
      const double v = values[i * components + c];
      a.minValues[c] = std::min(a.minValues[c], v);
      a.maxValues[c] = std::max(a.maxValues[c], v);
    }
  }
  if (count == 0) {
    a.minValues.clear();
    a.maxValues.clear();
  }
  model.accessors.push_back(a);
  return static_cast<int>(model.accessors.size()) - 1;
}

void Validate(const GlbContent& c, const DenseAnimationOptions& options) {
  std::string why;
  if (!options.Check(&why)) throw InvalidInputError(why);
  const int nv = c.neutral.num_vertices();
  if (c.neutral.topology.empty() || c.neutral.topology.num_vertices() != nv) {
    throw InvalidInputError("glb export: the neutral mesh needs faces");
  }
  if (!c.neutral.positions.allFinite()) {
    throw InvalidInputError("glb export: non-finite neutral position");
  }
  for (int i = 0; i < c.blendshapes.size(); ++i) {
    if (c.blendshapes.deltas[i].rows() != nv ||
        !c.blendshapes.deltas[i].allFinite()) {
      throw InvalidInputError("glb export: blendshape '" +
                              c.blendshapes.names[i] +
                              "' has another vertex count or non-finite "
                              "values");
    }
  }
  if (c.blendshape_weights.size() > 0 &&
      c.blendshape_weights.cols() != c.blendshapes.size()) {
    throw InvalidInputError(
        "glb export: blendshape weights need one column per blendshape");
  }
  if (c.dense.num_frames() > 0) {
    if (c.dense.num_vertices() != nv) {
      throw InvalidInputError(
          "glb export: the dense animation has another vertex count than "
          "the neutral");
    }
    if (c.blendshape_weights.rows() > 0 &&
        c.blendshape_weights.rows() != c.dense.num_frames()) {
      throw InvalidInputError(
          "glb export: blendshape weights and the dense animation have "
          "different frame counts");
    }
  }
}

std::vector<float> Flatten(const Vertices& v) {
  std::vector<float> out(v.size());
  for (Eigen::Index i = 0; i < v.rows(); ++i)
    for (int c = 0; c < 3; ++c) out[3 * i + c] = static_cast<float>(v(i, c));
  return out;
}

}  // namespace

bool HaveGltfExport() { return true; }

bool DenseAnimationOptions::Check(std::string* why) const {
  if (!(max_error > 0) || !std::isfinite(max_error)) {
    if (why) *why = "dense max_error must be positive (mesh units)";
    return false;
  }
  if (max_components < 1) {
    if (why) *why = "dense max_components must be at least 1";
    return false;
  }
  return true;
}

GlbExportSummary WriteGlb(const std::filesystem::path& path,
                          const GlbContent& content,
                          const DenseAnimationOptions& options) {
  Validate(content, options);
  const Mesh& mesh = content.neutral;
  const int nv = mesh.num_vertices();
  GlbExportSummary summary;
  summary.num_vertices = nv;
  summary.num_triangles = mesh.topology.num_triangles();

  tinygltf::Model model;
  model.asset.version = "2.0";
  model.asset.generator = "exclone";
  model.buffers.resize(1);

  tinygltf::Primitive prim;
  prim.mode = TINYGLTF_MODE_TRIANGLES;
  prim.attributes["POSITION"] =
      AddFloatAccessor(model, Flatten(mesh.positions), 3, TINYGLTF_TYPE_VEC3,
                       TINYGLTF_TARGET_ARRAY_BUFFER);
  {
    const Triangles& t = mesh.topology.triangles();
    std::vector<uint32_t> idx(t.size());
    for (Eigen::Index i = 0; i < t.rows(); ++i)
      for (int c = 0; c < 3; ++c) idx[3 * i + c] = uint32_t(t(i, c));
    tinygltf::Accessor a;
    a.bufferView = AddView(model, idx.data(), idx.size() * 4,
                           TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER);
    a.componentType = TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT;
    a.count = idx.size();
    a.type = TINYGLTF_TYPE_SCALAR;
    model.accessors.push_back(a);
    prim.indices = static_cast<int>(model.accessors.size()) - 1;
  }

  tinygltf::Value::Array target_names;
  const auto add_target = [&](const std::vector<float>& deltas,
                              const std::string& name) {
    std::map<std::string, int> target;
    target["POSITION"] = AddFloatAccessor(model, deltas, 3, TINYGLTF_TYPE_VEC3,
                                          TINYGLTF_TARGET_ARRAY_BUFFER);
    prim.targets.push_back(target);
    target_names.emplace_back(name);
  };
  for (int i = 0; i < content.blendshapes.size(); ++i) {
    add_target(Flatten(content.blendshapes.deltas[i]),
               content.blendshapes.names[i]);
  }
  summary.num_blendshape_targets = content.blendshapes.size();

  // Weight curves: #keyframes × #targets, filled per scheme below.
  const int nb = content.blendshapes.size();
  Eigen::MatrixXf weights;
  double frame_rate = content.weights_frame_rate;
  std::string interpolation = "LINEAR";
  tinygltf::Value::Object dense_info;
  const Animation& dense = content.dense;
  if (dense.num_frames() > 0) {
    frame_rate = dense.frame_rate;
    const int nf = dense.num_frames();
    if (options.scheme == DenseScheme::kPcaBasis) {
      const MorphBasis mb = CompressMotion(
          dense, mesh.positions, options.max_error, options.max_components);
      const int K = static_cast<int>(mb.basis.rows());
      for (int k = 0; k < K; ++k) {
        std::vector<float> b(mb.basis.row(k).data(),
                             mb.basis.row(k).data() + 3 * nv);
        char name[32];
        std::snprintf(name, sizeof(name), "pca_%03d", k);
        add_target(b, name);
      }
      weights.setZero(nf, nb + K);
      weights.rightCols(K) = mb.weights;
      summary.num_dense_targets = K;
      summary.dense_max_error = mb.max_error;
      summary.dense_rms_error = mb.rms_error;
      summary.dense_met_tolerance = mb.met_tolerance;
      if (!mb.met_tolerance) {
        LogWarning(path.string(), ": dense animation kept ", K,
                   " components (max_components) with a max error of ",
                   mb.max_error, " > ", options.max_error, " mesh units");
      }
      dense_info["scheme"] = tinygltf::Value(std::string("pca_basis"));
      dense_info["max_error"] = tinygltf::Value(mb.max_error);
      dense_info["rms_error"] = tinygltf::Value(mb.rms_error);
      dense_info["tolerance"] = tinygltf::Value(options.max_error);
    } else {
      interpolation = "STEP";
      for (int f = 0; f < nf; ++f) {
        Vertices d = dense.Frame(f) - mesh.positions;
        char name[32];
        std::snprintf(name, sizeof(name), "frame_%04d", f);
        add_target(Flatten(d), name);
      }
      weights.setZero(nf, nb + nf);
      for (int f = 0; f < nf; ++f) weights(f, nb + f) = 1.0f;
      summary.num_dense_targets = nf;
      dense_info["scheme"] = tinygltf::Value(std::string("per_frame_morphs"));
    }
    dense_info["targets"] = tinygltf::Value(summary.num_dense_targets);
    dense_info["first_target"] = tinygltf::Value(nb);
    if (content.blendshape_weights.rows() > 0) {
      weights.leftCols(nb) = content.blendshape_weights.cast<float>();
    }
  } else if (content.blendshape_weights.rows() > 0) {
    weights = content.blendshape_weights.cast<float>();
  }

  tinygltf::Mesh gmesh;
  gmesh.name = content.name;
  gmesh.primitives.push_back(prim);
  if (!prim.targets.empty()) {
    gmesh.weights.assign(prim.targets.size(), 0.0);
    tinygltf::Value::Object extras;
    extras["targetNames"] = tinygltf::Value(target_names);
    gmesh.extras = tinygltf::Value(extras);
  }
  model.meshes.push_back(gmesh);
  tinygltf::Node node;
  node.name = content.name;
  node.mesh = 0;
  model.nodes.push_back(node);
  tinygltf::Scene scene;
  scene.nodes.push_back(0);
  model.scenes.push_back(scene);
  model.defaultScene = 0;

  if (weights.rows() > 0 && weights.cols() > 0) {
    const int nf = static_cast<int>(weights.rows());
    std::vector<float> times(nf), values(weights.size());
    const double start = dense.num_frames() > 0 ? dense.start_frame : 0.0;
    for (int f = 0; f < nf; ++f) {
      times[f] = static_cast<float>((start + f) / frame_rate);
      for (int k = 0; k < weights.cols(); ++k)
        values[f * weights.cols() + k] = weights(f, k);
    }
    if (start < 0) {
      throw InvalidInputError(
          "glb export: animation times must not be negative (start frame " +
          std::to_string(start) + ")");
    }
    tinygltf::AnimationSampler sampler;
    sampler.input = AddFloatAccessor(model, times, 1, TINYGLTF_TYPE_SCALAR, 0);
    sampler.output =
        AddFloatAccessor(model, values, 1, TINYGLTF_TYPE_SCALAR, 0);
    sampler.interpolation = interpolation;
    tinygltf::AnimationChannel channel;
    channel.sampler = 0;
    channel.target_node = 0;
    channel.target_path = "weights";
    tinygltf::Animation anim;
    anim.name = content.name;
    anim.samplers.push_back(sampler);
    anim.channels.push_back(channel);
    model.animations.push_back(anim);
    summary.num_frames = nf;
  }
  if (!dense_info.empty()) {
    tinygltf::Value::Object asset_extras;
    asset_extras["exclone_dense"] = tinygltf::Value(dense_info);
    model.asset.extras = tinygltf::Value(asset_extras);
  }
  while (model.buffers[0].data.size() % 4) model.buffers[0].data.push_back(0);

  WriteFileAtomically(path, [&](std::ostream& out) {
    tinygltf::TinyGLTF writer;
    if (!writer.WriteGltfSceneToStream(&model, out, /*prettyPrint=*/false,
                                       /*writeBinary=*/true)) {
      throw IoError(path.string() + ": tinygltf could not write the glb");
    }
  });
  summary.file_bytes = std::filesystem::file_size(path);
  return summary;
}

}  // namespace exclone::interchange
