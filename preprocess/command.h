// pw-prep subcommands: each area registers its commands; main parses and runs the chosen one.
// Pattern (PDAL-like): options bound to a struct, validated, then one library call.
#pragma once

#include <CLI/CLI.hpp>

#include <cstdio>
#include <functional>
#include <memory>
#include <string>

#include "core/result.h"

namespace pw::prep {

using RunFn = std::function<int()>;

// Adds subcommand `name`; `bind` declares its options on the subcommand, writing into an Opts
// held by shared_ptr; `body` runs after parsing. Exit code: body's result.
template <class Opts>
CLI::App* AddCommand(CLI::App& app, RunFn& run, const std::string& name, const std::string& help,
                     std::function<void(CLI::App&, Opts&)> bind, std::function<int(Opts&)> body) {
  auto opts = std::make_shared<Opts>();
  CLI::App* sub = app.add_subcommand(name, help);
  bind(*sub, *opts);
  sub->callback([opts, body, &run] { run = [opts, body] { return body(*opts); }; });
  return sub;
}

// Prints "pw-prep: <message>" on stderr and returns 1.
inline int ReportError(const core::Error& e) {
  std::fprintf(stderr, "pw-prep: %s\n", e.message.c_str());
  return 1;
}

// One Register function per area (each in its own library under preprocess/).
void RegisterScanCommands(CLI::App& app, RunFn& run);          // info, convert (scan_tools)
void RegisterOctreeCommands(CLI::App& app, RunFn& run);        // oct-gen, oct-add, oct-verify
void RegisterAcquisitionCommands(CLI::App& app, RunFn& run);   // simulate, rtpi-*, bias-*
void RegisterRegistrationCommands(CLI::App& app, RunFn& run);  // denoise, rtpi-register, colorize
void RegisterPlanesCommands(CLI::App& app, RunFn& run);        // planes (hybrid layer)
void RegisterMeshColorCommands(CLI::App& app, RunFn& run);     // mesh-color (paper 003)
void RegisterExportCommands(CLI::App& app, RunFn& run);        // export-potree
void RegisterSoiCommands(CLI::App& app, RunFn& run);           // soi-build, soi-verify, soi-info

}  // namespace pw::prep
