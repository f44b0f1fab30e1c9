#include "command.h"

namespace pw::prep {

void RegisterScanCommands(CLI::App& app, RunFn& run) {}

}  // namespace pw::prep
