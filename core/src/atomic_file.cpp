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

AtomicFileWriter::AtomicFileWriter(fs::path path, bool binary)
    : path_(std::move(path)), tmp_(TemporaryPathFor(path_)) {
  std::error_code ec;
  if (!path_.parent_path().empty()) {
    fs::create_directories(path_.parent_path(), ec);
    if (ec) {
      throw IoError(path_.string() + ": cannot create folder '" +
                    path_.parent_path().string() + "': " + ec.message());
    }
  }
  out_.open(tmp_, binary ? std::ios::binary | std::ios::trunc : std::ios::trunc);
  if (!out_) {
    fs::remove(tmp_, ec);
    throw IoError(path_.string() + ": cannot create file");
  }
}

AtomicFileWriter::~AtomicFileWriter() {
  if (committed_) return;
  out_.close();
  std::error_code ec;
  fs::remove(tmp_, ec);
}

std::ostream& AtomicFileWriter::stream() { return out_; }

void AtomicFileWriter::Commit() {
  std::error_code ec;
  out_.flush();
  const bool written = static_cast<bool>(out_);
  out_.close();
  if (!written || out_.fail()) {
    fs::remove(tmp_, ec);
    throw IoError(path_.string() +
                  (written ? ": close failed" : ": write failed (disk full?)"));
  }
  fs::rename(tmp_, path_, ec);
  if (ec) {
    fs::remove(tmp_, ec);
    throw IoError(path_.string() +
                  ": cannot move the finished file in place: " + ec.message());
  }
  committed_ = true;
}

void WriteFileAtomically(const fs::path& path,
                         const std::function<void(std::ostream&)>& write,
                         bool binary) {
  AtomicFileWriter file(path, binary);
  write(file.stream());
  file.Commit();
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
