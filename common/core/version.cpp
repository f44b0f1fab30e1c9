#include "core/version.h"

namespace pw::core {

const char* Version() { return PW_VERSION; }

}  // namespace pw::core
