// The testable cores of `exclone export|import|controls`.
#include "exclone/interchange/jobs.h"

#include "exclone/controls/intensity.h"
#include "exclone/controls/mixing.h"
#include "exclone/controls/temporal.h"
#include "exclone/core/errors.h"
#include "exclone/core/mesh_io.h"
#include "exclone/interchange/mdd.h"
#include "exclone/interchange/region_io.h"

#include <algorithm>
#include <cctype>
#include <set>
#include <sstream>

namespace exclone::interchange {
namespace {

std::string Lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(),
                 [](unsigned char c) { return std::tolower(c); });
  return s;
}

void WriteAnimation(const std::filesystem::path& path, const Animation& a) {
  const std::string ext = Lower(path.extension().string());
  if (ext == ".pc2") {
    WritePc2(path, a);
  } else if (ext == ".mdd") {
    WriteMdd(path, a);
  } else {
    throw IoError(path.string() + ": point cache output must be .pc2 or .mdd");
  }
}

std::string FileSafe(const std::string& name) {
  std::string s = name;
  for (char& c : s) {
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' ||
          c == '.'))
      c = '_';
  }
  if (s.empty() || s == "." || s == "..") s = "_" + s;
  return s;
}

}  // namespace

Animation ReadAnimation(const std::filesystem::path& path, double frame_rate) {
  const std::string ext = Lower(path.extension().string());
  if (ext == ".pc2") return ReadPc2(path, frame_rate);
  if (ext == ".mdd") return ReadMdd(path, frame_rate);
  throw IoError(path.string() + ": animations must be .pc2 or .mdd");
}

ExportJobSummary RunExportJob(const ExportJob& job) {
  ExportJobSummary s;
  const ImportedMesh imported = ImportMesh(job.mesh);
  const Mesh& mesh = imported.mesh;
  s.num_vertices = mesh.num_vertices();
  BlendshapeSet shapes = imported.blendshapes;
  if (!job.blendshapes.empty()) {
    shapes = ReadBlendshapeFolder(job.blendshapes, mesh.positions);
  }
  s.num_blendshapes = shapes.size();
  Animation anim;
  if (!job.animation.empty()) {
    anim = ReadAnimation(job.animation, job.frame_rate);
    if (anim.num_vertices() != mesh.num_vertices()) {
      std::ostringstream os;
      os << job.animation.string() << ": " << anim.num_vertices()
         << " vertices, the mesh " << job.mesh.string() << " has "
         << mesh.num_vertices();
      throw InvalidInputError(os.str());
    }
  }
  s.num_frames = anim.num_frames();
  const std::string ext = Lower(job.out.extension().string());
  if (ext == ".glb") {
    GlbContent content;
    content.neutral = mesh;
    content.blendshapes = shapes;
    content.dense = anim;
    content.name = job.mesh.stem().string();
    s.format = "glb";
    s.glb = WriteGlb(job.out, content, job.dense);
  } else if (ext == ".pc2" || ext == ".mdd") {
    if (anim.num_frames() == 0) {
      throw InvalidInputError("export to " + job.out.string() +
                              " needs --animation");
    }
    s.format = ext.substr(1);
    WriteAnimation(job.out, anim);
  } else {
    s.format = "obj-sequence";
    std::filesystem::create_directories(job.out);
    if (anim.num_frames() == 0) {
      anim.frame_rate = job.frame_rate;
      anim.Resize(1, mesh.num_vertices());
      anim.SetFrame(0, mesh.positions);
    }
    WriteObjSequence(job.out, "frame_", mesh.topology, anim);
    s.num_frames = anim.num_frames();
  }
  if (std::filesystem::is_regular_file(job.out)) {
    s.bytes = std::filesystem::file_size(job.out);
  }
  return s;
}

ImportSummary RunImportJob(const ImportJob& job) {
  const ImportedMesh m = ImportMesh(job.input, job.options);
  std::filesystem::create_directories(job.out);
  WriteObj(job.out / "mesh.obj", m.mesh, ObjWriteOptions{0, true, ""});
  if (m.blendshapes.size() > 0) {
    BlendshapeSet safe = m.blendshapes;
    std::set<std::string> used;
    for (auto& n : safe.names) {
      std::string base = FileSafe(n), cand = base;
      for (int k = 2; used.count(cand); ++k)
        cand = base + "_" + std::to_string(k);
      used.insert(cand);
      n = cand;
    }
    WriteBlendshapeFolder(job.out / "blendshapes", m.mesh.topology,
                          m.mesh.positions, safe);
  }
  return m.summary;
}

ControlsJobSummary RunControlsJob(const ControlsJob& job) {
  ControlsJobSummary s;
  const Mesh mesh = ImportMesh(job.mesh).mesh;
  const Vertices& neutral = mesh.positions;
  Animation anim = ReadAnimation(job.animation, job.frame_rate);
  s.num_vertices = mesh.num_vertices();
  s.frames_in = anim.num_frames();
  if (anim.num_vertices() != mesh.num_vertices()) {
    std::ostringstream os;
    os << job.animation.string() << ": " << anim.num_vertices()
       << " vertices, the mesh has " << mesh.num_vertices();
    throw InvalidInputError(os.str());
  }
  if (!job.mix.empty()) {
    std::vector<Animation> extra;
    extra.reserve(job.mix.size());
    for (const auto& [p, w] : job.mix)
      extra.push_back(ReadAnimation(p, job.frame_rate));
    std::vector<controls::MixSource> sources = {{&anim, {1.0}}};
    for (size_t i = 0; i < extra.size(); ++i)
      sources.push_back({&extra[i], {job.mix[i].second}});
    anim = controls::MixAnimations(neutral, sources, anim.num_frames(),
                                   anim.frame_rate);
    s.steps.push_back("mixed " + std::to_string(extra.size()) +
                      " animation(s)");
  }
  std::vector<controls::Region> regions;
  if (!job.regions_json.empty()) {
    regions = ReadRegionsJson(job.regions_json, mesh.num_vertices());
  }
  if (!job.landmarks_json.empty()) {
    const auto d = controls::DefaultFaceRegions(
        neutral, ReadLandmarksJson(job.landmarks_json));
    regions.insert(regions.end(), d.begin(), d.end());
  }
  for (const auto& r : regions) s.regions.push_back(r.name);
  if (job.intensity != 1.0 || !job.region_gains.empty()) {
    controls::IntensityOptions io;
    io.global = job.intensity;
    io.region_gains = job.region_gains;
    anim = controls::ScaleMotion(
        anim, neutral, controls::VertexGains(mesh.num_vertices(), regions, io));
    s.steps.push_back("intensity");
  }
  if (job.lowpass_hz > 0) {
    controls::LowPassOptions lo;
    lo.cutoff_hz = job.lowpass_hz;
    lo.order = job.lowpass_order;
    anim = controls::LowPassFilter(anim, lo);
    s.steps.push_back("low-pass " + std::to_string(job.lowpass_hz) + " Hz");
  }
  if (job.speed != 1.0) {
    anim = controls::RemapTime(anim, job.speed);
    s.steps.push_back("speed " + std::to_string(job.speed));
  }
  s.frames_out = anim.num_frames();
  WriteAnimation(job.out, anim);
  return s;
}

}  // namespace exclone::interchange
