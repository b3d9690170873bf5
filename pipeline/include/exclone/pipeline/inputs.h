// Inputs of the end-to-end jobs (`exclone run`, `exclone batch`, `exclone
// demo`): faces and recordings given as files or as built-in specs, so a
// fresh clone can run the whole pipeline with no outside data.
//
// Built-in specs (comma-separated key=value options after the name):
//   faces:      builtin:STYLE[,tessellation=regular|jittered][,resolution=N]
//                            [,seed=S]
//               STYLE is human, big-ears, wide-mouth or long-snout
//               (synth::ParseStyle); defaults: regular, 96, seed 1 — the head
//               the committed recordings were made on.
//   recordings: builtin:tour[,frames=N][,noise=MM][,dropout=F][,seed=S]
//                           [,style=STYLE][,resolution=N]
//               the default expression tour (synth::DefaultPerformance) on
//               the 45-marker default layout; frames=N keeps the 4 s but
//               samples it at N frames (for quick tests).
// Anything else is a path (faces: OBJ/PLY; recordings: C3D/TRC/CSV).
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "exclone/core/animation.h"
#include "exclone/core/markers.h"
#include "exclone/core/mesh_topology.h"
#include "exclone/solve/marker_map.h"
#include "exclone/synth/procedural_head.h"

namespace exclone::pipeline {

/// True if `spec` starts with "builtin:".
bool IsBuiltinSpec(const std::string& spec);

/// The head options of a built-in face spec.
/// \throws InvalidInputError naming the spec and the bad key or value.
synth::HeadOptions ParseBuiltinFace(const std::string& spec);

/// A source or target face.
struct FaceInput {
  std::string name;  ///< output folder name (file stem or style name)
  std::string spec;  ///< as given
  Mesh mesh;         ///< mesh units (built-in: cm)
  /// Built-in faces: the generated head (expressions, for reference errors).
  std::optional<synth::SynthHead> head;
  std::optional<synth::HeadOptions> head_options;
  /// Landmarks file (clone/landmarks.h); empty: the automatic §3 search.
  std::filesystem::path landmarks;
};

/// Reads or generates a face. `name` empty: derived from the spec.
/// \throws IoError naming the file; InvalidInputError for a bad spec.
FaceInput LoadFace(const std::string& spec, const std::string& name = "",
                   const std::filesystem::path& landmarks = {});

/// Default output name of a face spec: the file stem, or for built-ins the
/// style name with the tessellation (when jittered) and resolution (when
/// not 96), e.g. "big-ears-jittered-72".
std::string FaceName(const std::string& spec);

/// A recording to solve.
struct RecordingInput {
  std::string name;  ///< output folder name
  std::string spec;
  MarkerSequence sequence;
  std::vector<std::string> warnings;  ///< from the reader
  /// The marker map if one was given (else bound automatically).
  std::optional<solve::MarkerMap> map;
  std::filesystem::path map_path;
  /// Built-in recordings: expression weights per frame
  /// (synth::ExpressionNames() order) and the head they were performed on,
  /// so the outputs can be scored against exact references.
  std::vector<std::vector<double>> weights;
  std::optional<synth::HeadOptions> head_options;
  /// Built-in recordings: the exact marker map of the generator, valid on
  /// a source made with the same head options (used instead of binding
  /// when no map is given and the source is that head).
  std::optional<solve::MarkerMap> builtin_map;
};

/// Reads or generates a recording and, if `map` is given, its marker map.
/// \throws IoError naming the file; InvalidInputError for a bad spec.
RecordingInput LoadRecording(const std::string& spec,
                             const std::filesystem::path& map = {},
                             const std::string& name = "");

/// Default output name of a recording spec: the file stem or "tour".
std::string RecordingName(const std::string& spec);

/// 64-bit FNV-1a hash accumulator for content-keyed caches.
class ContentHash {
 public:
  void Add(const void* data, std::size_t bytes);
  void Add(const std::string& text);
  void Add(const Mesh& mesh);  ///< positions (bytes) and faces
  void AddFile(const std::filesystem::path& path);  ///< the file's bytes
  std::uint64_t value() const { return h_; }
  /// 16 hex digits.
  std::string Hex() const;

 private:
  std::uint64_t h_ = 1469598103934665603ull;
};

}  // namespace exclone::pipeline
