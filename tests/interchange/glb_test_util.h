// A minimal independent GLB reader for the tests: parses the container and
// the JSON with nlohmann and decodes float/uint accessors straight from the
// binary chunk, so the exporter is checked against the glTF 2.0 spec rather
// than against tinygltf.
#pragma once

#include "exclone/core/atomic_file.h"

#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace exclone::test {

struct Glb {
  nlohmann::json json;
  std::string bin;

  explicit Glb(const std::filesystem::path& path) {
    const std::string b = ReadFileToString(path);
    auto u32 = [&](size_t at) {
      uint32_t v;
      std::memcpy(&v, b.data() + at, 4);  // little-endian host
      return v;
    };
    if (b.size() < 20 || u32(0) != 0x46546C67u || u32(4) != 2 ||
        u32(8) != b.size())
      throw std::runtime_error("bad GLB header");
    const uint32_t json_len = u32(12);
    if (u32(16) != 0x4E4F534Au) throw std::runtime_error("no JSON chunk");
    json = nlohmann::json::parse(b.substr(20, json_len));
    const size_t at = 20 + json_len;
    if (at + 8 <= b.size() && u32(at + 4) == 0x004E4942u) {
      bin = b.substr(at + 8, u32(at));
    }
  }

  // Accessor values as doubles (FLOAT or UNSIGNED_INT components).
  std::vector<double> Accessor(int index) const {
    const auto& a = json["accessors"][index];
    const auto& v = json["bufferViews"][a["bufferView"].get<int>()];
    const size_t offset = v.value("byteOffset", 0) + a.value("byteOffset", 0);
    const std::string type = a["type"];
    const int comps = type == "SCALAR" ? 1
                      : type == "VEC3" ? 3
                      : type == "VEC4" ? 4
                                       : 2;
    const size_t n = a["count"].get<size_t>() * comps;
    std::vector<double> out(n);
    for (size_t i = 0; i < n; ++i) {
      if (a["componentType"] == 5126) {
        float f;
        std::memcpy(&f, bin.data() + offset + 4 * i, 4);
        out[i] = f;
      } else {
        uint32_t u;
        std::memcpy(&u, bin.data() + offset + 4 * i, 4);
        out[i] = u;
      }
    }
    return out;
  }
};

// Runs the Khronos validator through node if it is installed in
// build/node-tools (scripts/install-node-tools). Returns false (and sets
// *skip_reason) when it is not available; otherwise fills *report with the
// validator's JSON summary.
inline bool RunGltfValidator(const std::filesystem::path& file,
                             nlohmann::json* report,
                             std::string* skip_reason) {
  const char* env = std::getenv("EXCLONE_GLTF_VALIDATOR");
  const std::filesystem::path module =
      env ? std::filesystem::path(env)
          : std::filesystem::absolute(
                "build/node-tools/node_modules/gltf-validator");
  if (!std::filesystem::exists(module / "package.json")) {
    *skip_reason = "gltf-validator not installed at " + module.string() +
                   " (run scripts/install-node-tools)";
    return false;
  }
  if (std::system("node --version > /dev/null 2>&1") != 0) {
    *skip_reason = "node not found (apt-get install nodejs)";
    return false;
  }
  const auto out = file.string() + ".validator.json";
  const std::string cmd = "node tests/interchange/validate_gltf.js '" +
                          module.string() + "' '" + file.string() + "' > '" +
                          out + "'";
  if (std::system(cmd.c_str()) != 0) {
    throw std::runtime_error("validator failed to run: " + cmd);
  }
  *report = nlohmann::json::parse(ReadFileToString(out));
  return true;
}

}  // namespace exclone::test
