// pw-server: the MPI render server of the display wall (--wall), or the standalone renderer
// (--standalone, server/standalone.h). Thin: parse options, run, turn the result into an exit code.
#include <cstdio>
#include <cstring>
#include <string>

#include <CLI/CLI.hpp>

#include "core/version.h"
#include "server/standalone.h"
#include "server/wall_server.h"
#include "wall/wall_config.h"

namespace {

bool HasFlag(int argc, char** argv, const char* flag) {
  for (int k = 1; k < argc; ++k)
    if (std::strcmp(argv[k], flag) == 0) return true;
  return false;
}

}  // namespace

int main(int argc, char** argv) {
  if (HasFlag(argc, argv, "--standalone")) {
    CLI::App app{"pw-server --standalone: one process renders a model (no MPI, no wall)"};
    app.set_version_flag("--version", std::string("pw-server ") + pw::core::Version());
    bool standalone = true;
    app.add_flag("--standalone", standalone, "Run the standalone renderer");
    pw::server::StandaloneOptions so;
    pw::server::AddStandaloneOptions(app, so);
    CLI11_PARSE(app, argc, argv);
    return pw::server::RunStandalone(so);
  }

  CLI::App app{
      "pw-server: display-wall render server, one MPI rank per tile (mpirun -n <tiles> pw-server "
      "--wall WALL.toml). Rank 0 takes views from pw-client over ZeroMQ and broadcasts them; each "
      "rank renders its tile; a barrier ends each frame. Also: pw-server --standalone --help."};
  app.set_version_flag("--version", std::string("pw-server ") + pw::core::Version());
  app.option_defaults()->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);
  pw::server::WallServerOptions o;
  app.add_option("--wall", o.wall_config, "Wall configuration (config/walls/*.toml)")
      ->required()
      ->check(CLI::ExistingFile);
  app.add_option("--renderer", o.renderer,
                 "model: the out-of-core renderer on the config's model; test: a synthetic "
                 "deterministic point scene (tests, demo, overhead benchmarks)")
      ->check(CLI::IsMember({"model", "test"}))
      ->capture_default_str();
  app.add_option("--soi", o.soi,
                 "Instead of a model: a Sea of Images file that every rank opens at this path; "
                 "each rank keeps its own cut cache (--cache-mb) and reconstructs its tile on "
                 "the cpu (offscreen)");
  app.add_option("--backend", o.render.backend, "Draw backend: cpu, gl-points, gl-compute")
      ->capture_default_str();
  app.add_option("--lod", o.render.lod, "Fraction of each node's points")->capture_default_str();
  app.add_option("--budget", o.render.point_budget, "Point budget per frame and tile")
      ->capture_default_str();
  uint64_t cache_mb = o.render.cache_bytes >> 20;
  app.add_option("--cache-mb", cache_mb, "Node cache (--soi: cut cache) per rank in MiB")
      ->capture_default_str();
  app.add_option("--visibility", o.render.visibility, "frustum, plp or cplp")
      ->capture_default_str();
  app.add_flag("--complete", o.render.complete,
               "Wait for every visible node each frame (reference renders, stitching tests)");
  app.add_option("--point-size", o.render.point_size,
                 "Force this splat size in pixels (0: adaptive, each node's spacing projected)")
      ->capture_default_str();
  app.add_option("--max-point-size", o.render.max_point_size,
                 "Adaptive splats: at most this many pixels")
      ->capture_default_str();
  app.add_option("--splat", o.render.splat, "Splat shape: square or round")->capture_default_str();
  app.add_option("--color", o.render.color_mode, "auto, rgb, intensity, elevation or normal")
      ->capture_default_str();
  app.add_flag("--edl", o.render.eye_dome_lighting,
               "Eye-dome lighting (each tile shades with its own depth buffer)");
  app.add_flag("--adaptive-lod", o.render.adaptive_lod,
               "Coarser level of detail while the view moves fast (speed from the client's "
               "send times, the same on every rank)");
  app.add_flag("--accuracy", o.render.measure_accuracy,
               "Each rank also renders its exact tile and reports ID and surface accuracy; rank 0 "
               "sends per-tile and whole-wall accuracy in the statistics");
  app.add_option("--fetch-threads", o.render.fetch_threads, "Fetch threads per rank")
      ->check(CLI::Range(1, 64))
      ->capture_default_str();
  app.add_option("--prefetch-threads", o.render.prefetch_threads,
                 "Prefetch threads per rank (0: no prefetching)")
      ->check(CLI::Range(0, 64))
      ->capture_default_str();
  app.add_option("--cpu-threads", o.cpu_threads,
                 "cpu backend: draw threads per rank (0: the host's cores divided among the "
                 "ranks on that host, at least 1)")
      ->check(CLI::Range(0, 64))
      ->capture_default_str();
  app.add_option("--look-ahead", o.render.look_ahead_frames,
                 "Predicted frames for prefetching (0: off)")
      ->check(CLI::Range(0, 1000))
      ->capture_default_str();
  app.add_flag("--hybrid", o.render.hybrid, "Draw the model's hybrid layer (pw-prep planes)");
  app.add_option("--screen-error", o.render.screen_error, "--hybrid: error of the cut in pixels")
      ->capture_default_str();
  app.add_option("--test-points", o.test_scene.points, "Points of the synthetic scene")
      ->capture_default_str();
  app.add_option("--test-seed", o.test_scene.seed, "Seed of the synthetic scene")
      ->capture_default_str();
  app.add_option("--test-splat", o.test_scene.splat_radius, "Splat radius of the synthetic scene")
      ->capture_default_str();
  app.add_option("--view-endpoint", o.view_endpoint, "Override [client] view_endpoint");
  app.add_option("--stats-endpoint", o.stats_endpoint, "Override [client] stats_endpoint");
  app.add_option("--write-tiles", o.write_tiles,
                 "Each rank writes DIR/frame_<seq>_r<rank>.png per frame");
  app.add_option("--write-wall", o.write_wall,
                 "Rank 0 gathers the tiles and writes the stitched canvas DIR/frame_<seq>.png");
  app.add_option("--frames", o.max_frames, "End after this many frames (0: at a quit message)")
      ->capture_default_str();
  app.add_option("--poll-ms", o.poll_ms, "Idle heartbeat: broadcast interval without views")
      ->check(CLI::Range(1, 10000))
      ->capture_default_str();
  app.add_option("--hang-timeout", o.hang_timeout_s,
                 "Least seconds a rank may wait in a broadcast or end-of-frame barrier before the "
                 "job is ended with the missing rank and host named (see --hang-factor)")
      ->check(CLI::Range(0.1, 3600.0))
      ->capture_default_str();
  app.add_option("--hang-factor", o.hang_factor,
                 "The wait allowed is also at least this many times the median slowest tile "
                 "time of the last 31 frames: a wall that is slow by nature is not a dead one")
      ->check(CLI::Range(1.0, 1000.0))
      ->capture_default_str();
  bool no_model_check = false;
  app.add_flag("--no-model-check", no_model_check,
               "Skip the start-up check that every rank's model path exists");
  app.add_option("--present", o.present,
                 "Where tiles go: window (a GLFW window per rank on the tile's display, "
                 "fullscreen on its monitor when the config says fullscreen, else windowed at "
                 "window_x/y), offscreen (no window: tests, --write-*), auto (window when the "
                 "config says fullscreen and a display is reachable)")
      ->check(CLI::IsMember({"auto", "window", "offscreen"}))
      ->capture_default_str();
  app.add_option("--status-dir", o.status_dir, "Each rank writes rank<r>.pid into this directory");
  app.add_flag("--json", o.json, "Print a one-line JSON summary on rank 0 at the end");
  bool list_tiles = false;
  app.add_flag("--list-tiles", list_tiles,
               "Print 'rank host display column row model_path' per tile and exit (no MPI; used "
               "by the deploy scripts)");
  CLI11_PARSE(app, argc, argv);
  if (list_tiles) {
    auto cfg = pw::wall::LoadWallConfig(o.wall_config);
    if (!cfg.ok()) {
      std::fprintf(stderr, "pw-server: %s\n", cfg.error().message.c_str());
      return 1;
    }
    for (int r = 0; r < cfg->ranks(); ++r) {
      const auto& t = cfg->tiles[size_t(r)];
      std::printf("%d\t%s\t%s\t%d\t%d\t%s\n", r, t.host.c_str(),
                  t.display.empty() ? "-" : t.display.c_str(), t.column, t.row,
                  cfg->ModelPathFor(r).c_str());
    }
    return 0;
  }
  o.render.cache_bytes = cache_mb << 20;
  o.check_model = !no_model_check;
  return pw::server::RunWallServer(argc, argv, o);
}
