// The project version, from project() in the top-level CMakeLists.txt: every tool's --version and
// the models' generator field name the version that built them.
#pragma once

namespace pw::core {

const char* Version();

}  // namespace pw::core
