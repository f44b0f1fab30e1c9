// What the tests that drive programs share: a file read whole, whether a tool is on the PATH, and
// the npm packages of the interop tests (installed into the build tree, never the source tree).
#pragma once

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <iterator>
#include <string>

namespace pw::test {

// The whole file; empty when it cannot be read.
inline std::string Slurp(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
}

inline bool HaveTool(const std::string& name) {
  return std::system(("command -v " + name + " > /dev/null 2>&1").c_str()) == 0;
}

// The folder of the interop tests' npm packages (tests/interop/npm_install.sh pins them).
inline std::string NpmModules() { return std::string(PW_BINARY_DIR) + "/interop"; }

inline bool HaveNpmPackages(std::initializer_list<const char*> packages) {
  for (const char* p : packages)
    if (!std::filesystem::exists(NpmModules() + "/node_modules/" + p + "/package.json"))
      return false;
  return true;
}

// Installs the pinned packages; returns the script's exit status.
inline int InstallNpmPackages() {
  return std::system(
      (std::string(PW_SOURCE_DIR) + "/tests/interop/npm_install.sh " + NpmModules()).c_str());
}

}  // namespace pw::test
