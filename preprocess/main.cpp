// pw-prep: everything before rendering (acquisition, scan tools, registration, octree building).
#include <exception>
#include <string>

#include "command.h"
#include "core/version.h"

int main(int argc, char** argv) {
  CLI::App app{"pw-prep: pointwall preprocessing (scans, registration, colour, octree models)"};
  app.set_version_flag("--version", std::string("pw-prep ") + pw::core::Version());
  app.require_subcommand(1);
  pw::prep::RunFn run;
  pw::prep::RegisterScanCommands(app, run);
  pw::prep::RegisterOctreeCommands(app, run);
  pw::prep::RegisterAcquisitionCommands(app, run);
  pw::prep::RegisterRegistrationCommands(app, run);
  pw::prep::RegisterPlanesCommands(app, run);
  pw::prep::RegisterMeshColorCommands(app, run);
  pw::prep::RegisterExportCommands(app, run);
  pw::prep::RegisterSoiCommands(app, run);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  try {
    return run ? run() : 0;
  } catch (const std::exception& e) {
    return pw::prep::ReportError({e.what()});
  }
}
