// ICT-FaceKit's `regions_and_landmarks.txt` (in ../shared/data/faces/
// ict_facekit/): lines "key id id ..." of 0-based vertex ids of neutral.obj
// (and of every identity and expression OBJ, which share its topology);
// '#' starts a comment line. Read here once for the tests and benchmarks
// that use ICT's own vertex facts as their independent truth (the 68
// Multi-PIE landmarks, the mouth corners, the boundary loops, the face
// region), never from the code under test.
//
// This library depends on the standard library only, so benchmarks can
// link it without GoogleTest.
#pragma once

#include <filesystem>
#include <map>
#include <string>
#include <vector>

namespace exclone::test {

struct IctFacts {
  std::filesystem::path file;
  /// Every line's key and its ids, in file order.
  std::map<std::string, std::vector<int>> lists;

  /// The ids of `key`. \throws std::runtime_error naming the file and key
  /// when the line is missing.
  const std::vector<int>& List(const std::string& key) const;
  /// The single id of `key` (e.g. mouth_corner_left_subject).
  int Id(const std::string& key) const;

  /// `landmarks_multipie68`: 68 ids in Multi-PIE / dlib order (0–16 jaw
  /// line, 17–26 brows, 27–35 nose, 36–47 eyes, 48–67 lips; the subject's
  /// right is −X).
  const std::vector<int>& MultiPie68() const { return List("landmarks_multipie68"); }
  int MouthCornerRight() const { return Id("mouth_corner_right_subject"); }
  int MouthCornerLeft() const { return Id("mouth_corner_left_subject"); }
  const std::vector<int>& MouthSlit() const { return List("boundary_mouth_slit"); }

  /// The hand-given landmarks of issues 3 and 4: the 68 Multi-PIE ids named
  /// mp68_00 … mp68_67, then mouth_corner_right and mouth_corner_left.
  void HandLandmarks(std::vector<int>* ids, std::vector<std::string>* names) const;
};

/// Reads `path`. \throws std::runtime_error naming the file when it cannot
/// be read or a line holds something other than ids.
IctFacts ReadIctFacts(const std::filesystem::path& path);

}  // namespace exclone::test
