// hfsd_gen_params: writes the files derived from the parameter tables (cfg/HFSD.cfg,
// config/hfsd.yaml, the tables in README.md between <!-- params:begin ... --> markers) into a
// source tree, or checks that they are current. ./scripts/gen_params.sh runs it.
#include <cstdio>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "tools/param_files.hpp"

namespace {

bool readFile(const std::string& path, std::string& text) {
  std::ifstream f(path);
  if (!f) return false;
  std::stringstream s;
  s << f.rdbuf();
  text = s.str();
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 3 || (std::string(argv[1]) != "--write" && std::string(argv[1]) != "--check")) {
    std::fputs(
        "usage: hfsd_gen_params --write|--check SOURCE_DIR\n"
        "Writes (or checks) cfg/HFSD.cfg, config/hfsd.yaml and README.md's parameter tables from the\n"
        "parameter tables. Exit: 0 written / current, 1 a file differs (--check) or cannot be\n"
        "read or written, 2 usage.\n",
        stderr);
    return 2;
  }
  const bool write = std::string(argv[1]) == "--write";
  const std::string root = argv[2];
  int status = 0;
  try {
    std::string readme;
    if (!readFile(root + "/README.md", readme)) {
      std::fprintf(stderr, "hfsd_gen_params: cannot read %s/README.md\n", root.c_str());
      return 1;
    }
    const std::vector<std::pair<std::string, std::string>> files = {
        {"cfg/HFSD.cfg", hfsd::param_files::dynamicReconfigure()},
        {"config/hfsd.yaml", hfsd::param_files::yaml()},
        {"README.md", hfsd::param_files::updateMarkdown(readme)},
    };
    for (const auto& [rel, text] : files) {
      std::string current;
      const bool have = readFile(root + "/" + rel, current);
      if (have && current == text) continue;
      if (!write) {
        std::fprintf(stderr, "hfsd_gen_params: %s is not what the parameter tables give: run ./scripts/gen_params.sh\n",
                     rel.c_str());
        status = 1;
        continue;
      }
      std::ofstream f(root + "/" + rel, std::ios::trunc);
      f << text;
      if (!f) {
        std::fprintf(stderr, "hfsd_gen_params: cannot write %s/%s\n", root.c_str(), rel.c_str());
        return 1;
      }
      std::printf("wrote %s\n", rel.c_str());
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "hfsd_gen_params: %s\n", e.what());
    return 1;
  }
  return status;
}
