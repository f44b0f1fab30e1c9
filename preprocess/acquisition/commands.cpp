#include "command.h"

namespace pw::prep {

void RegisterAcquisitionCommands(CLI::App& app, RunFn& run) {}

}  // namespace pw::prep
