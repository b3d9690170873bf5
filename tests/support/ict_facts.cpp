#include "ict_facts.h"

#include <cstdio>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace exclone::test {

const std::vector<int>& IctFacts::List(const std::string& key) const {
  const auto it = lists.find(key);
  if (it == lists.end()) {
    throw std::runtime_error(file.string() + ": no line '" + key + "'");
  }
  return it->second;
}

int IctFacts::Id(const std::string& key) const {
  const std::vector<int>& ids = List(key);
  if (ids.size() != 1) {
    throw std::runtime_error(file.string() + ": '" + key + "' holds " +
                             std::to_string(ids.size()) + " ids, not 1");
  }
  return ids[0];
}

void IctFacts::HandLandmarks(std::vector<int>* ids,
                             std::vector<std::string>* names) const {
  const std::vector<int>& mp = MultiPie68();
  for (std::size_t i = 0; i < mp.size(); ++i) {
    char name[16];
    std::snprintf(name, sizeof(name), "mp68_%02d", static_cast<int>(i));
    ids->push_back(mp[i]);
    names->push_back(name);
  }
  ids->push_back(MouthCornerRight());
  names->push_back("mouth_corner_right");
  ids->push_back(MouthCornerLeft());
  names->push_back("mouth_corner_left");
}

IctFacts ReadIctFacts(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path.string() + ": cannot be read");
  IctFacts facts;
  facts.file = path;
  std::string line;
  for (int number = 1; std::getline(in, line); ++number) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ls(line);
    std::string key;
    if (!(ls >> key)) continue;
    std::vector<int>& ids = facts.lists[key];
    int v;
    while (ls >> v) ids.push_back(v);
    if (!ls.eof()) {
      throw std::runtime_error(path.string() + ":" + std::to_string(number) +
                               ": '" + key + "' is followed by a non-id");
    }
  }
  return facts;
}

}  // namespace exclone::test
