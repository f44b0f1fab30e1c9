#include "viewer/frame_renderer.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <mutex>

#include "cache/look_ahead.h"
#include "cache/node_cache.h"
#include "gfx/context.h"
#include "octree/model.h"
#include "render/backend.h"
#include "render/node_batch.h"
#include "viewer/hybrid.h"
#include "visibility/cells.h"
#include "visibility/lod.h"
#include "visibility/plp.h"
#include "visibility/raster.h"

namespace pw::viewer {
namespace {

using Clock = std::chrono::steady_clock;

double Ms(Clock::duration d) { return std::chrono::duration<double, std::milli>(d).count(); }

core::Status CheckSettings(const RenderSettings& s) {
  if (s.width < 1 || s.height < 1 || s.width > 16384 || s.height > 16384)
    return core::Fail("viewer: framebuffer size ", std::to_string(s.width), "x",
                      std::to_string(s.height), " is out of range (1..16384)");
  if (s.visibility != "frustum" && s.visibility != "plp" && s.visibility != "cplp")
    return core::Fail("viewer: visibility \"", s.visibility, "\" is not one of frustum, plp, cplp");
  if (s.cplp_method != "queries" && s.cplp_method != "ids")
    return core::Fail("viewer: cplp method \"", s.cplp_method, "\" is not one of queries, ids");
  if (s.priority != "solidity" && s.priority != "layer")
    return core::Fail("viewer: priority \"", s.priority, "\" is not one of solidity, layer");
  if (!(s.lod > 0 && s.lod <= 1)) return core::Fail("viewer: level of detail must be in (0, 1]");
  if (s.fetch_threads < 1 || s.fetch_threads > 64 || s.prefetch_threads < 0 ||
      s.prefetch_threads > 64)
    return core::Fail("viewer: fetch threads must be 1..64 and prefetch threads 0..64");
  if (s.cpu_threads < 0 || s.cpu_threads > 64)
    return core::Fail("viewer: cpu draw threads must be 0..64 (0: the machine's cores)");
  if (!(s.point_size >= 0 && s.point_size <= 64))
    return core::Fail("viewer: point size must be 0..64");
  if (s.max_point_size < 1 || s.max_point_size > 64)
    return core::Fail("viewer: max point size must be 1..64");
  if (s.color_mode != "auto" && !render::ParseColorMode(s.color_mode).ok())
    return core::Fail("viewer: colour mode \"", s.color_mode,
                      "\" is not one of auto, rgb, intensity, elevation, normal");
  if (!(std::isfinite(s.screen_error) && s.screen_error > 0 && s.screen_error <= 1e6))
    return core::Fail("viewer: screen error must be a number of pixels in (0, 1e6]");
  if (!render::ParseSplatShape(s.splat).ok())
    return core::Fail("viewer: splat \"", s.splat, "\" is not one of square, round");
  return core::Ok();
}

}  // namespace

render::ColorMode ResolveColorMode(const std::string& mode, const octree::Metadata& m) {
  if (mode != "auto") {
    auto r = render::ParseColorMode(mode);
    return r.ok() ? *r : render::ColorMode::kRgb;
  }
  if (m.attributes & io::kColor) return render::ColorMode::kRgb;
  if ((m.attributes & io::kIntensity) && m.has_intensity_range &&
      m.intensity_high > m.intensity_low)
    return render::ColorMode::kIntensity;
  return render::ColorMode::kElevation;
}

namespace {

class OutOfCoreRenderer final : public FrameRenderer {
 public:
  static core::Result<std::unique_ptr<FrameRenderer>> Create(const std::string& dir,
                                                             const RenderSettings& s,
                                                             gfx::Context* context) {
    PW_TRY(CheckSettings(s));
    auto r = std::unique_ptr<OutOfCoreRenderer>(new OutOfCoreRenderer(s));
    PW_TRY_ASSIGN(octree::Model m, octree::Model::Open(dir));
    r->model_ = std::make_unique<octree::Model>(std::move(m));
    PW_TRY_ASSIGN(visibility::Cells c, visibility::Cells::Build(r->model_->nodes(), dir));
    r->cells_ = std::make_unique<visibility::Cells>(std::move(c));
    r->plp_ = std::make_unique<visibility::Plp>(*r->cells_);
    PW_TRY_ASSIGN(r->eight_bit_color_, EightBitColor(*r->model_));
    if (s.hybrid) {
      PW_TRY_ASSIGN(HybridScene h, LoadHybridScene(*r->model_));
      r->hybrid_ = std::make_unique<HybridScene>(std::move(h));
      r->hybrid_spacing_ = visibility::SubtreeSpacing(r->model_->nodes(), 1.0);
    }
    if (s.backend == "cpu") {
      render::BackendOptions bo;
      bo.threads = s.cpu_threads;
      PW_TRY_ASSIGN(r->backend_, render::CreateCpuBackend(bo));
    } else {
      gfx::Context* ctx = context;
      if (!ctx) {
        gfx::ContextOptions co;
        co.backend = "egl";
        co.width = s.width;
        co.height = s.height;
        co.device = s.gpu_device;
        PW_TRY_ASSIGN(r->own_context_, gfx::CreateContext(co));
        ctx = r->own_context_.get();
      }
      render::BackendOptions bo;
      bo.gpu_cache_bytes = s.cache_bytes;
      PW_TRY_ASSIGN(r->backend_, render::CreateBackend(s.backend, ctx, bo));
    }
    cache::CacheOptions co;
    co.capacity_bytes = s.cache_bytes;
    co.fetch_threads = s.fetch_threads;
    co.prefetch_threads = s.prefetch_threads;
    co.prefetch_bytes_per_frame = s.prefetch_bytes_per_frame;
    co.read_bytes_per_second = s.read_bytes_per_second;
    const octree::Model* model = r->model_.get();
    // Prefix reads: the first points a frame draws (whole blocks of a version 3 model, whole
    // nodes before), grown by reading only the points after the resident prefix.
    r->cache_ = std::make_unique<cache::NodeCache>(
        co, cache::PrefixLoader([model](int32_t node, const cache::NodeData* have, uint64_t points,
                                        cache::LoadKind) -> core::Result<cache::NodeData> {
          const size_t i = size_t(node);
          const uint64_t from = have && have->points ? have->points->size() : 0;
          const uint64_t want = std::max(model->VerifiedPrefix(i, points), from);
          cache::NodeData d;
          PW_TRY_ASSIGN(octree::NodePoints p,
                        model->ReadNodeRange(i, from, want - from, &d.disk_bytes));
          if (from > 0) {
            octree::NodePoints all = *have->points;
            all.Append(p);
            p = std::move(all);
          }
          d.complete = p.size() >= model->nodes()[i].point_count;
          d.bytes = p.bytes();
          d.points = std::make_shared<const octree::NodePoints>(std::move(p));
          return d;
        }));
    if (s.look_ahead_frames > 0 && s.prefetch_threads > 0) {
      r->plp_la_ = std::make_unique<visibility::Plp>(*r->cells_);
      cache::LookAheadOptions lo;
      lo.frames = s.look_ahead_frames;
      lo.frame_dt = s.frame_dt;
      OutOfCoreRenderer* self = r.get();
      r->look_ahead_ = std::make_unique<cache::LookAhead>(
          *r->cache_, [self](const core::View& v) { return self->PredictNodes(v); }, lo);
    }
    return std::unique_ptr<FrameRenderer>(std::move(r));
  }

  ~OutOfCoreRenderer() override {
    look_ahead_.reset();  // before the cache and the PLP it uses
    cache_.reset();
  }

  core::Result<FrameStats> Render(const core::View& view, const core::Frustum& tile) override {
    const auto t0 = Clock::now();
    FrameStats fs;
    fs.frame = ++frame_;
    if (!core::IsFinite(view.position))
      return core::Fail("viewer: frame ", std::to_string(frame_), ": eye position is not finite");
    double now =
        have_time_ ? next_time_ : std::chrono::duration<double>(t0.time_since_epoch()).count();
    have_time_ = false;
    double speed = 0;
    if (have_last_ && now > last_time_)
      speed = core::Norm(view.position - last_pos_) / (now - last_time_);
    last_pos_ = view.position;
    last_time_ = now;
    have_last_ = true;

    const RenderSettings& s = settings_;
    double lod = visibility::SnapLod(s.lod);
    if (s.adaptive_lod) {
      visibility::AdaptiveLodOptions ao;
      ao.reference_speed =
          s.reference_speed > 0 ? s.reference_speed : 0.1 * cells_->root_box().max_extent();
      lod = visibility::AdaptiveLod(s.lod, speed, ao);
    }
    fs.lod = lod;
    const core::Frustum cull = CullFrustum(tile, lod);
    {
      std::lock_guard<std::mutex> lk(la_mu_);
      la_frustum_ = cull;
      la_budget_ = s.point_budget;
      la_lod_ = lod;
    }
    cache_->BeginFrame();
    const cache::CacheStats before = cache_->stats();

    // Visibility.
    std::vector<int32_t> nodes;
    bool partial = false;
    visibility::Projector proj(view, tile, s.width, s.height);
    if (s.visibility == "frustum") {
      visibility::FrustumCuller cul(view, cull);
      auto cells = visibility::FrustumCells(*cells_, cul);
      nodes = visibility::NodesOfCells(*cells_, cells);
      fs.cells_projected = cells.size();
    } else {
      visibility::PlpOptions po;
      po.budget = s.point_budget;
      po.lod = lod;
      po.priority =
          s.priority == "layer" ? visibility::Priority::kLayer : visibility::Priority::kSolidity;
      plp_->Run(view, cull, po);
      if (s.visibility == "cplp") {
        const int margin = int(std::ceil(WidestSplat() / 2)) + 1;
        // The visible set's depth drawn with the frame's own splats (a cPLP frame is not
        // partial: every node takes its SubtreeSpacing, as in the exact frame), so that closed
        // surfaces occlude what lies behind them.
        visibility::Splat splat;
        splat.round = s.splat == "round";
        splat.max_size = s.max_point_size;
        const bool adaptive = !(s.point_size > 0);
        if (!adaptive) splat.size = int(std::clamp(std::round(s.point_size), 1.0, 64.0));
        const std::vector<double>& spacing = SubtreeSpacingAt(lod);
        auto st = plp_->Conservative(
            proj, margin, depth_,
            [&](int32_t n, visibility::DepthIdBuffer& d) {
              const uint64_t want =
                  visibility::LodPoints(model_->nodes()[size_t(n)].point_count, lod);
              auto pts = s.complete ? WaitNode(n, want) : cache_->Get(n, want);
              if (!pts) return;
              visibility::Splat sp = splat;
              if (adaptive) sp.spacing = spacing[size_t(n)];
              visibility::SplatPoints(proj, *pts, std::min<uint64_t>(want, pts->size()),
                                      uint32_t(n + 1), d, sp);
            },
            s.cplp_method == "ids" ? visibility::CplpMethod::kIdBuffer
                                   : visibility::CplpMethod::kQueries);
        fs.cplp_passes = st.passes;
      }
      nodes = plp_->draw_nodes();
      fs.cells_projected = plp_->projected().size();
      fs.front_cells = plp_->front().size();
      // PLP stopped at its budget with cells left in the front: some visible nodes are not
      // drawn (their parents' splats grow to close the gaps); cPLP draws the exact frame.
      partial = s.visibility == "plp" && fs.front_cells > 0;
    }
    std::vector<int32_t> hybrid_nodes;
    if (hybrid_) {
      // The hybrid cut, restricted by PLP/cPLP to the subtrees of what they found visible.
      std::vector<uint8_t> marked;
      if (s.visibility != "frustum") {
        marked.assign(model_->nodes().size(), 0);
        for (int32_t n : nodes)
          for (int32_t a = n; a >= 0 && !marked[size_t(a)]; a = model_->nodes()[size_t(a)].parent)
            marked[size_t(a)] = 1;
      }
      hybrid_nodes = HybridCut(*hybrid_, model_->nodes(),
                               HybridParams(view, tile, cull, marked.empty() ? nullptr : &marked));
      nodes = hybrid_nodes;
    }
    fs.nodes_visible = nodes.size();
    fs.visibility_ms = Ms(Clock::now() - t0);
    if (!hybrid_) {
      std::vector<cache::NodeRequest> wanted;
      wanted.reserve(nodes.size());
      for (int32_t n : nodes)
        wanted.push_back({n, visibility::LodPoints(model_->nodes()[size_t(n)].point_count, lod)});
      cache_->RequestFrame(std::span<const cache::NodeRequest>(wanted));
    }
    // Draw in node order: the image does not depend on the visibility order (depth ties).
    std::sort(nodes.begin(), nodes.end());
    auto td = Clock::now();
    if (hybrid_) {
      PW_TRY_ASSIGN(auto drawn, DrawHybrid(view, tile, hybrid_nodes));
      fs.nodes_drawn = drawn.nodes;
      fs.points_drawn = drawn.points;
      fs.quads_drawn = drawn.quads;
    } else {
      PW_TRY_ASSIGN(auto drawn, DrawNodes(view, tile, cull, nodes, lod, s.complete, partial,
                                          &fs.nodes_missing, &fs.nodes_partial));
      fs.nodes_drawn = drawn.nodes;
      fs.points_drawn = drawn.points;
    }
    fs.draw_ms = Ms(Clock::now() - td);
    held_.clear();  // the frame is finished: the renderer holds no node data between frames
    if (look_ahead_) look_ahead_->Update(view, now);
    const cache::CacheStats after = cache_->stats();
    fs.cache_hits = after.hits - before.hits;
    fs.bytes_read = after.bytes_read - before.bytes_read;
    fs.disk_bytes_read = after.disk_bytes - before.disk_bytes;
    fs.prefetch_hits = after.prefetch_hits - before.prefetch_hits;
    fs.prefetched = after.prefetched - before.prefetched;
    fs.cache_evictions = after.evictions - before.evictions;
    fs.cache_resident_bytes = after.resident_bytes;
    fs.frame_ms = Ms(Clock::now() - t0);

    color_valid_ = false;
    if (s.measure_accuracy) {
      PW_TRY_ASSIGN(color_, backend_->ReadColor());
      PW_TRY_ASSIGN(render::IdImage mine, backend_->ReadIds());
      PW_TRY_ASSIGN(image::FloatImage mine_depth, backend_->ReadDepth());
      ids_ = mine;
      color_valid_ = true;
      visibility::FrustumCuller cul(view, cull);
      auto all = visibility::NodesOfCells(*cells_, visibility::FrustumCells(*cells_, cul));
      std::sort(all.begin(), all.end());
      uint64_t ignore = 0;
      PW_TRY(DrawNodes(view, tile, cull, all, lod, true, false, &ignore, &ignore));
      held_.clear();
      PW_TRY_ASSIGN(render::IdImage exact, backend_->ReadIds());
      PW_TRY_ASSIGN(image::FloatImage exact_depth, backend_->ReadDepth());
      PW_TRY_ASSIGN(image::Image exact_color, backend_->ReadColor());
      fs.color_psnr = visibility::ColorPsnr(color_, exact_color);
      // Hybrid: a pixel of hybrid node h is correct where the exact point render shows a node
      // of h's subtree (h stands for it), so such exact ids are taken as h.
      if (hybrid_)
        for (size_t i = 0; i < exact.ids.size() && i < mine.ids.size(); ++i) {
          if (!mine.ids[i] || !exact.ids[i] || mine.ids[i] == exact.ids[i]) continue;
          const int32_t h = int32_t(mine.ids[i]) - 1;
          for (int32_t a = int32_t(exact.ids[i]) - 1; a >= 0; a = model_->nodes()[size_t(a)].parent)
            if (a == h) {
              exact.ids[i] = mine.ids[i];
              break;
            }
        }
      visibility::Accuracy acc = visibility::CompareIds(mine.ids, exact.ids);
      fs.accuracy = acc.all;
      fs.accuracy_foreground = acc.foreground;
      fs.accuracy_foreground_pixels = acc.foreground_pixels;
      const visibility::Accuracy surf = visibility::SurfaceAccuracies(
          mine.ids, mine_depth.data, exact.ids, exact_depth.data, model_->nodes());
      fs.accuracy_surface = surf.all;
      fs.accuracy_surface_foreground = surf.foreground;
    }
    return fs;
  }

  core::Result<image::Image> ReadColor() override {
    if (color_valid_) return color_;
    return backend_->ReadColor();
  }

  core::Result<image::Image> ReadIds() override {
    render::IdImage ids;
    if (color_valid_) {
      ids = ids_;
    } else {
      PW_TRY_ASSIGN(ids, backend_->ReadIds());
    }
    image::Image img(ids.width, ids.height);
    for (size_t i = 0; i < ids.ids.size(); ++i)
      if (ids.ids[i]) visibility::EncodeId(ids.ids[i], &img.rgba[i * 4]);
    return img;
  }

  core::Status Display(gfx::Context& window) override { return backend_->Display(window); }

  void SetTime(double seconds) override {
    next_time_ = seconds;
    have_time_ = true;
  }
  core::Box3d model_bounds() const override { return model_->metadata().bounds; }
  RenderSettings* mutable_settings() override { return &settings_; }
  void SetCanvas(const CanvasPlacement& canvas) override { canvas_ = canvas; }

 private:
  explicit OutOfCoreRenderer(const RenderSettings& s) : settings_(s) {}

  // Whether the model's 16-bit colours hold 8-bit values (every channel of the coarsest
  // non-empty node, a uniform sample of the model, is at most 255, as in many LAS files): they
  // are then drawn multiplied by 257.
  static core::Result<bool> EightBitColor(const octree::Model& m) {
    if (!(m.metadata().attributes & io::kColor)) return false;
    for (size_t i = 0; i < m.nodes().size(); ++i) {
      if (m.nodes()[i].point_count == 0) continue;
      PW_TRY_ASSIGN(octree::NodePoints p, m.ReadNode(i));
      for (const io::Rgb16& c : p.color)
        if (c.r > 255 || c.g > 255 || c.b > 255) return false;
      return !p.color.empty();
    }
    return false;
  }

  // The frustum that culls. On a wall tile: the tile's, grown by the splat radius plus one pixel
  // of rounding towards the tile's neighbours, so that a splat crossing a tile border is drawn on
  // both sides as in one render of the whole canvas, and never beyond the canvas (whose render
  // culls there too). Elsewhere the frame's own frustum.
  core::Frustum CullFrustum(const core::Frustum& tile, double lod) const {
    if (canvas_.width <= 0 || canvas_.height <= 0 || settings_.width <= 0 || settings_.height <= 0)
      return tile;
    const double m = std::ceil(WidestSplat() / 2) + 1;
    const double px = (tile.r - tile.l) / settings_.width,
                 py = (tile.t - tile.b) / settings_.height;
    const core::Frustum& g = canvas_.global;
    const double k = g.n > 0 ? tile.n / g.n : 1.0;  // the canvas's extent at the tile's near plane
    core::Frustum f = tile;
    f.l = std::max(tile.l - m * px, std::min(tile.l, g.l * k));
    f.r = std::min(tile.r + m * px, std::max(tile.r, g.r * k));
    f.b = std::max(tile.b - m * py, std::min(tile.b, g.b * k));
    f.t = std::min(tile.t + m * py, std::max(tile.t, g.t * k));
    return f;
  }

  // The widest splat of a frame (culling margins): the forced size or the adaptive maximum.
  double WidestSplat() const {
    if (settings_.point_size > 0) return std::clamp(std::round(settings_.point_size), 1.0, 64.0);
    return double(std::clamp(settings_.max_point_size, 1, 64));
  }

  std::shared_ptr<const octree::NodePoints> WaitNode(int32_t n, uint64_t points) {
    auto r = cache_->Wait(n, points);
    if (!r.ok()) {
      last_error_ = r.error().message;
      return nullptr;
    }
    return r.value();
  }

  struct Drawn {
    uint64_t nodes = 0, points = 0, quads = 0;
  };
  // The frame parameters of a view (settings, colour mode, canvas placement).
  core::Result<render::FrameParams> MakeFrame(const core::View& view,
                                              const core::Frustum& tile) const {
    const RenderSettings& s = settings_;
    const octree::Metadata& meta = model_->metadata();
    render::DrawSettings ds;
    ds.color_mode = ResolveColorMode(s.color_mode, meta);
    const bool adaptive = !(s.point_size > 0);
    ds.point_size = adaptive ? 1.0f : float(s.point_size);
    ds.max_point_size = s.max_point_size;
    PW_TRY_ASSIGN(ds.splat_shape, render::ParseSplatShape(s.splat));
    if (meta.has_intensity_range && meta.intensity_high > meta.intensity_low) {
      ds.intensity_low = meta.intensity_low;
      ds.intensity_high = meta.intensity_high;
    }
    if (eight_bit_color_) ds.rgb16_multiplier = 257;
    ds.eye_dome_lighting = s.eye_dome_lighting;
    const core::Box3d& b = meta.bounds;
    if (!b.empty()) {
      ds.elevation_min = b.min.z;
      ds.elevation_max = b.max.z > b.min.z ? b.max.z : b.min.z + 1;
    }
    render::FrameParams fp = render::MakeFrameParams(view, tile, s.width, s.height, ds);
    if (canvas_.width > 0 && canvas_.height > 0) {
      fp.canvas_projection = core::ProjectionMatrix(canvas_.global);
      fp.canvas_width = canvas_.width;
      fp.canvas_height = canvas_.height;
      fp.canvas_x = canvas_.x;
      fp.canvas_y = canvas_.y;
    }
    return fp;
  }

  HybridCutParams HybridParams(const core::View& view, const core::Frustum& tile,
                               const core::Frustum& cull,
                               const std::vector<uint8_t>* marked) const {
    HybridCutParams hp;
    hp.view = view;
    hp.cull = cull;
    hp.focal_px = core::ProjectionMatrix(tile)[5] * settings_.height / 2;
    hp.screen_error = settings_.screen_error;
    hp.marked = marked;
    return hp;
  }

  // Draws hybrid nodes: their remaining points (adaptive splats of spacing eps, or the forced
  // size) and their quads (grown with crack hiding: hybrid.h CrackHidingGrow).
  core::Result<Drawn> DrawHybrid(const core::View& view, const core::Frustum& tile,
                                 const std::vector<int32_t>& nodes) {
    PW_TRY(CheckSettings(settings_));
    const bool adaptive = !(settings_.point_size > 0);
    PW_TRY_ASSIGN(render::FrameParams fp, MakeFrame(view, tile));
    PW_TRY(backend_->Begin(fp));
    Drawn d;
    const double focal_px = core::ProjectionMatrix(tile)[5] * settings_.height / 2;
    for (int32_t n : nodes) {
      const HybridNode& h = hybrid_->nodes[size_t(n)];
      if (h.empty()) continue;
      const uint32_t id = uint32_t(n + 1);
      if (!h.local.empty()) {
        render::DrawBatch b;
        b.id = id;
        b.origin = h.cube.min;
        b.local = h.local;
        b.rgba8 = h.rgba8;
        b.count = h.local.size();
        // A hybrid node's points are on its res^3 grid, at most as dense as its subtree's.
        if (adaptive) b.spacing = std::max(h.eps, hybrid_spacing_[size_t(n)]);
        PW_TRY(backend_->Draw(b));
        d.points += b.count;
      }
      if (!h.quads.empty()) {
        const image::Image& atlas = hybrid_->atlases[h.atlas];
        render::QuadBatch q;
        q.id = id;
        q.origin = h.cube.min;
        q.quads = h.quads;
        q.atlas.key = uint64_t(h.atlas) + 1;
        q.atlas.width = atlas.width;
        q.atlas.height = atlas.height;
        q.atlas.rgba = atlas.rgba;
        q.grow = settings_.crack_hiding ? CrackHidingGrow(*hybrid_, size_t(n), view, focal_px) : 0;
        PW_TRY(backend_->DrawQuads(q));
        d.quads += h.quads.size();
      }
      ++d.nodes;
    }
    PW_TRY_ASSIGN(render::FrameCounters fc, backend_->End());
    (void)fc;
    return d;
  }

  core::Result<Drawn> DrawNodes(const core::View& view, const core::Frustum& tile,
                                const core::Frustum& cull, const std::vector<int32_t>& nodes,
                                double lod, bool complete, bool partial, uint64_t* missing,
                                uint64_t* short_nodes) {
    const RenderSettings& s = settings_;
    PW_TRY(CheckSettings(s));  // settings may change between frames
    const bool adaptive = !(s.point_size > 0);
    PW_TRY_ASSIGN(render::FrameParams fp, MakeFrame(view, tile));
    // The nodes resident now (a node's adaptive splat depends on which of its children are
    // drawn with it), then the draw.
    const size_t first = held_.size();
    std::vector<visibility::DrawnNode> drawn;
    uint64_t missed = 0;  // visible nodes not resident (a frame with gaps)
    for (int32_t n : nodes) {
      const octree::Node& node = model_->nodes()[size_t(n)];
      if (node.point_count == 0) continue;
      const uint64_t want = visibility::LodPoints(node.point_count, lod);
      std::shared_ptr<const octree::NodePoints> pts =
          complete ? WaitNode(n, want) : cache_->Get(n, want);
      if (!pts) {
        std::string err = cache_->error(n);
        if (!err.empty()) return core::Fail(err);  // a broken node is an error, not a gap
        ++*missing;
        ++missed;
        continue;
      }
      if (pts->size() < want) ++*short_nodes;
      drawn.push_back({n, std::min<uint64_t>(want, pts->size())});
      held_.push_back(std::move(pts));
    }
    std::vector<double> spacing;
    if (adaptive) {
      visibility::FrustumCuller culler(view, cull);
      spacing = visibility::DrawSpacing(model_->nodes(), SubtreeSpacingAt(lod), drawn,
                                        partial || missed > 0, culler);
    }
    PW_TRY(backend_->Begin(fp));
    Drawn d;
    for (size_t k = 0; k < drawn.size(); ++k) {
      render::DrawBatch batch =
          render::BatchFromNode(*held_[first + k], uint32_t(drawn[k].node + 1), drawn[k].count);
      if (adaptive) batch.spacing = spacing[k];
      PW_TRY(backend_->Draw(batch));
      ++d.nodes;
      d.points += drawn[k].count;
    }
    PW_TRY_ASSIGN(render::FrameCounters fc, backend_->End());
    (void)fc;
    return d;
  }

  // visibility::SubtreeSpacing at `lod`, computed when the level changes.
  const std::vector<double>& SubtreeSpacingAt(double lod) {
    if (subtree_lod_ != lod || subtree_spacing_.empty()) {
      subtree_spacing_ = visibility::SubtreeSpacing(model_->nodes(), lod);
      subtree_lod_ = lod;
    }
    return subtree_spacing_;
  }

  // Look-ahead thread: the nodes PLP (budgeted, geometry-free) wants for a predicted view.
  std::vector<cache::NodeRequest> PredictNodes(const core::View& v) {
    core::Frustum fr;
    visibility::PlpOptions po;
    {
      std::lock_guard<std::mutex> lk(la_mu_);
      fr = la_frustum_;
      po.budget = la_budget_;
      po.lod = la_lod_;
    }
    plp_la_->Run(v, fr, po);
    std::vector<cache::NodeRequest> out;
    for (int32_t n : plp_la_->draw_nodes())
      out.push_back({n, visibility::LodPoints(model_->nodes()[size_t(n)].point_count, po.lod)});
    return out;
  }

  RenderSettings settings_;
  CanvasPlacement canvas_;
  std::unique_ptr<octree::Model> model_;
  std::unique_ptr<visibility::Cells> cells_;
  std::unique_ptr<visibility::Plp> plp_, plp_la_;
  std::unique_ptr<gfx::Context> own_context_;
  std::unique_ptr<render::Backend> backend_;
  std::unique_ptr<cache::NodeCache> cache_;
  std::unique_ptr<cache::LookAhead> look_ahead_;
  std::mutex la_mu_;
  core::Frustum la_frustum_;
  uint64_t la_budget_ = 0;
  double la_lod_ = 1;
  visibility::DepthIdBuffer depth_;
  bool eight_bit_color_ = false;         // EightBitColor()
  std::unique_ptr<HybridScene> hybrid_;  // RenderSettings::hybrid
  std::vector<double> hybrid_spacing_;   // SubtreeSpacing at lod 1 (hybrid point splats)
  std::vector<double> subtree_spacing_;  // visibility::SubtreeSpacing at subtree_lod_
  double subtree_lod_ = -1;
  std::vector<std::shared_ptr<const octree::NodePoints>> held_;
  uint64_t frame_ = 0;
  bool have_time_ = false, have_last_ = false;
  double next_time_ = 0, last_time_ = 0;
  core::Vec3d last_pos_;
  bool color_valid_ = false;
  image::Image color_;
  render::IdImage ids_;
  std::string last_error_;
};

}  // namespace

core::Result<std::unique_ptr<FrameRenderer>> CreateFrameRenderer(const std::string& model_dir,
                                                                 const RenderSettings& settings) {
  return OutOfCoreRenderer::Create(model_dir, settings, nullptr);
}

core::Result<std::unique_ptr<FrameRenderer>> CreateFrameRenderer(const std::string& model_dir,
                                                                 const RenderSettings& settings,
                                                                 gfx::Context* context) {
  return OutOfCoreRenderer::Create(model_dir, settings, context);
}

}  // namespace pw::viewer
