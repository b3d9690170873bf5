#include "exclone/core/atomic_file.h"

#include <atomic>
#include <fstream>
#include <random>
#include <sstream>
#include <system_error>

#include <unistd.h>

#include "exclone/core/errors.h"

namespace exclone {
namespace fs = std::filesystem;

namespace {

fs::path TemporaryPathFor(const fs::path& path) {
  static std::atomic<unsigned> counter{0};
  std::ostringstream name;
  name << "." << path.filename().string() << ".tmp." << ::getpid() << "."
       << counter++;
  return path.parent_path() / name.str();
}

}  // namespace

void WriteFileAtomically(const fs::path& path,
                         const std::function<void(std::ostream&)>& write,
                         bool binary) {
  std::error_code ec;
  if (!path.parent_path().empty()) {
    fs::create_directories(path.parent_path(), ec);
    if (ec) {
      throw IoError(path.string() + ": cannot create folder '" +
                    path.parent_path().string() + "': " + ec.message());
    }
  }
  const fs::path tmp = TemporaryPathFor(path);
  try {
    std::ofstream out(tmp, binary ? std::ios::binary | std::ios::trunc
                                  : std::ios::trunc);
    if (!out) throw IoError(path.string() + ": cannot create file");
    write(out);
    out.flush();
    if (!out) throw IoError(path.string() + ": write failed (disk full?)");
    out.close();
    if (out.fail()) throw IoError(path.string() + ": close failed");
  } catch (...) {
    fs::remove(tmp, ec);
    throw;
  }
  fs::rename(tmp, path, ec);
  if (ec) {
    fs::remove(tmp, ec);
    throw IoError(path.string() + ": cannot move the finished file in place: " +
                  ec.message());
  }
}

std::string ReadFileToString(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError(path.string() + ": cannot open file for reading");
  std::string data;
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  if (size < 0) throw IoError(path.string() + ": cannot determine file size");
  data.resize(static_cast<std::size_t>(size));
  in.seekg(0, std::ios::beg);
  in.read(data.data(), size);
  if (in.gcount() != size) throw IoError(path.string() + ": short read");
  return data;
}

}  // namespace exclone
