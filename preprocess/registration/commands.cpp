#include "command.h"

namespace pw::prep {

void RegisterRegistrationCommands(CLI::App& app, RunFn& run) {}

}  // namespace pw::prep
