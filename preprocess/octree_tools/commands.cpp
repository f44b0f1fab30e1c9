#include "command.h"

namespace pw::prep {

void RegisterOctreeCommands(CLI::App& app, RunFn& run) {}

}  // namespace pw::prep
