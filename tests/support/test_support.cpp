#include "test_support.h"

#include <cstdlib>
#include <fstream>

namespace exclone::test {
namespace fs = std::filesystem;

fs::path SharedDataDir() {
  const char* env = std::getenv("EXCLONE_SHARED_DATA");
  fs::path dir = env && *env ? fs::path(env) : fs::path("../shared/data");
  std::error_code ec;
  if (fs::is_directory(dir, ec) && fs::exists(dir / "README.md", ec)) {
    return fs::absolute(dir, ec);
  }
  return {};
}

fs::path SharedData(const std::string& relative) {
  const fs::path dir = SharedDataDir();
  return dir.empty() ? fs::path() : dir / relative;
}

void WriteBytes(const fs::path& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  out.close();
  ASSERT_TRUE(out.good()) << "cannot write " << path;
}

fs::path CreateTestDir() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  std::string name = std::string(info->test_suite_name()) + "." + info->name();
  for (char& c : name) {
    if (c == '/') c = '_';
  }
  const fs::path dir = fs::temp_directory_path() / "exclone_tests" / name;
  std::error_code ec;
  fs::remove_all(dir, ec);
  fs::create_directories(dir);
  return dir;
}

}  // namespace exclone::test
