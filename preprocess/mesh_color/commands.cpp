// pw-prep mesh-color: parse options, read the mesh, the views and their images, colour, write.
#include <nlohmann/json.hpp>

#include <cstdio>
#include <string>
#include <vector>

#include "command.h"
#include "core/progress.h"
#include "image/image.h"
#include "io/mesh.h"
#include "io/writer.h"
#include "mesh_color/mesh_color.h"
#include "mesh_color/textures.h"
#include "mesh_color/views.h"

namespace pw::prep {
namespace {

struct MeshColorOpts {
  std::string mesh, views, output;
  bool no_upsample = false;
  double density = 1;
  int uniform = 0;
  int max_resolution = 64;
  bool skip_border = false;
  double depth_tolerance = 0.01;
  double reject = 50;
  std::string blend = "blend";
  bool metrics = false;
  bool json = false;
  std::string textures, obj;
  int gutter = 2;
};

int Report(const std::string& msg) { return ReportError({msg}); }

nlohmann::json MetricsJson(const mesh_color::PixelMetrics& m) {
  return {{"pur", m.pur()},
          {"prr", m.prr()},
          {"depth_pixels", m.depth_pixels},
          {"used_pixels", m.used_pixels},
          {"hit_pixels", m.hit_pixels},
          {"hits", m.hits}};
}

int RunMeshColor(MeshColorOpts& o) {
  if (!(o.density > 0)) return Report("mesh-color: --density must be positive");
  if (o.max_resolution < 1) return Report("mesh-color: --max-resolution must be >= 1");
  if (o.uniform < 0) return Report("mesh-color: --uniform must be >= 1");
  if (o.no_upsample && o.uniform > 0)
    return Report("mesh-color: --no-upsample and --uniform exclude each other");
  if (!(o.depth_tolerance >= 0)) return Report("mesh-color: --depth-tolerance must be >= 0");
  const auto method = reg::ParseBlendMethod(o.blend);
  if (!method)
    return Report("mesh-color: --blend " + o.blend + ": expected blend, closest, angle or mean");
  if (o.textures.empty() != o.obj.empty())
    return Report("mesh-color: --textures DIR and --obj OUT.obj go together");
  auto mesh = io::ReadMesh(o.mesh);
  if (!mesh.ok()) return ReportError(mesh.error());
  auto views = mesh_color::ReadViews(o.views);
  if (!views.ok()) return ReportError(views.error());
  std::vector<image::Image> images;
  for (const auto& v : *views) {
    const std::string path = mesh_color::ResolveImage(o.views, v);
    auto img = image::ReadImage(path);
    if (!img.ok()) return ReportError(img.error());
    if (img->width != v.intrinsics.width || img->height != v.intrinsics.height)
      return Report(path + ": image is " + std::to_string(img->width) + "x" +
                    std::to_string(img->height) + " but the intrinsics of view \"" + v.name +
                    "\" say " + std::to_string(v.intrinsics.width) + "x" +
                    std::to_string(v.intrinsics.height));
    images.push_back(std::move(*img));
  }
  mesh_color::Options mo;
  mo.upsample = !o.no_upsample;
  mo.density = o.density;
  mo.uniform_resolution = o.uniform;
  mo.max_resolution = o.max_resolution;
  mo.skip_border = o.skip_border;
  mo.depth_tolerance = o.depth_tolerance;
  mo.blend.reject_threshold = o.reject;
  mo.blend.method = *method;
  core::ProgressLine line;
  auto res = mesh_color::ColorMesh(*mesh, *views, images, mo, line.fn());
  line.Finish();
  if (!res.ok()) return Report(o.mesh + ": " + res.error().message);
  {
    io::WriterOptions wo;
    wo.attributes = res->points.attributes;
    auto w = io::CreatePointWriter(o.output, wo);
    if (!w.ok()) return ReportError(w.error());
    if (auto st = (*w)->Write(res->points); !st.ok()) return ReportError(st.error());
    if (auto st = (*w)->Close(); !st.ok()) return ReportError(st.error());
  }
  mesh_color::TextureSet tex;
  if (!o.obj.empty()) {
    mesh_color::TextureOptions to;
    to.gutter = o.gutter;
    to.depth_tolerance = o.depth_tolerance;
    auto t = mesh_color::GenerateTextures(*mesh, *views, res->points, res->colored, to);
    if (!t.ok()) return Report(o.mesh + ": " + t.error().message);
    tex = std::move(*t);
    if (auto st = mesh_color::WriteTexturedObj(o.obj, o.textures, *mesh, tex); !st.ok())
      return ReportError(st.error());
  }
  const auto& r = res->report;
  uint64_t texels = 0;
  for (const auto& p : tex.patches) texels += p.texels;
  if (o.json) {
    nlohmann::json j;
    j["mesh"] = o.mesh;
    j["output"] = o.output;
    j["faces"] = r.faces;
    j["degenerate_faces"] = r.degenerate_faces + mesh->degenerate;
    j["points"] = res->points.size();
    j["vertices"] = r.vertices;
    j["edge_samples"] = r.edge_samples;
    j["face_samples"] = r.face_samples;
    j["max_resolution"] = r.max_r;
    j["capped_faces"] = r.capped_faces;
    j["colored"] = r.colored;
    j["fallback"] = r.fallback;
    j["uncolored"] = r.uncolored;
    j["seconds"] = r.seconds;
    j["views"] = nlohmann::json::array();
    for (const auto& v : r.views) {
      nlohmann::json jv = {{"name", v.name},
                           {"depth_seconds", v.depth_seconds},
                           {"visible_faces", v.visible_faces},
                           {"visible_samples", v.visible_samples},
                           {"triangles_drawn", v.raster.drawn},
                           {"border_skipped", v.raster.border_skipped},
                           {"fragments", v.raster.fragments}};
      if (o.metrics) jv["metrics"] = MetricsJson(v.metrics);
      j["views"].push_back(jv);
    }
    if (o.metrics) j["metrics"] = MetricsJson(r.overall);
    if (!o.obj.empty())
      j["textures"] = {{"obj", o.obj},
                       {"patches", tex.patches.size()},
                       {"textured_faces", tex.textured_faces},
                       {"untextured_faces", tex.untextured_faces},
                       {"texels", texels}};
    std::printf("%s\n", j.dump(2).c_str());
  } else {
    std::printf(
        "mesh-color: %zu points (%llu vertices, %llu edge, %llu face samples; R <= %d) from "
        "%zu faces and %zu views, %llu coloured (%llu by fallback), %llu unseen, %.2f s\n",
        res->points.size(), (unsigned long long)r.vertices, (unsigned long long)r.edge_samples,
        (unsigned long long)r.face_samples, r.max_r, size_t(r.faces), views->size(),
        (unsigned long long)r.colored, (unsigned long long)r.fallback,
        (unsigned long long)r.uncolored, r.seconds);
    if (r.degenerate_faces + mesh->degenerate > 0)
      std::printf("mesh-color: %llu degenerate faces skipped\n",
                  (unsigned long long)(r.degenerate_faces + mesh->degenerate));
    if (o.metrics) {
      for (const auto& v : r.views)
        std::printf("  %-20s PUR %.4f  PRR %.4f  (%llu depth pixels, %llu visible samples)\n",
                    v.name.c_str(), v.metrics.pur(), v.metrics.prr(),
                    (unsigned long long)v.metrics.depth_pixels,
                    (unsigned long long)v.visible_samples);
      std::printf("  %-20s PUR %.4f  PRR %.4f\n", "overall", r.overall.pur(), r.overall.prr());
    }
    if (!o.obj.empty())
      std::printf(
          "mesh-color: %s: %zu textures, %llu textured faces, %llu without a view that "
          "sees them whole, %llu texels\n",
          o.obj.c_str(), tex.patches.size(), (unsigned long long)tex.textured_faces,
          (unsigned long long)tex.untextured_faces, (unsigned long long)texels);
  }
  return 0;
}

}  // namespace

void RegisterMeshColorCommands(CLI::App& app, RunFn& run) {
  AddCommand<MeshColorOpts>(
      app, run, "mesh-color",
      "colour a triangle mesh from photos (paper 003): depth images, mesh-colour upsampling, "
      "blending",
      [](CLI::App& s, MeshColorOpts& o) {
        s.add_option("mesh", o.mesh, "triangle mesh (PLY or OBJ)")->required();
        s.add_option("--views", o.views, "views file (docs/formats/views.md)")->required();
        s.add_option("-o,--output", o.output, "coloured point cloud (.ply)")->required();
        s.add_flag("--no-upsample", o.no_upsample, "colour the vertices only (R = 1)");
        s.add_option("--density", o.density, "K in R = max(1, ceil(sqrt(K alpha)))")
            ->capture_default_str();
        s.add_option("--uniform", o.uniform,
                     "the same R for every face instead of the adaptive rule");
        s.add_option("--max-resolution", o.max_resolution, "largest R of a face")
            ->capture_default_str();
        s.add_flag(
            "--skip-border", o.skip_border,
            "the paper's rule: depth images leave out triangles with a vertex outside the image");
        s.add_option("--depth-tolerance", o.depth_tolerance,
                     "visible if z <= depth + this fraction of z")
            ->capture_default_str();
        s.add_option("--reject", o.reject, "median rejection threshold d_T (0-255)")
            ->capture_default_str();
        s.add_option("--blend", o.blend,
                     "colour of a sample from its photo samples: blend (median rejection, "
                     "cos/d weights), or a baseline: closest (nearest camera), angle (most "
                     "frontal view), mean")
            ->capture_default_str();
        s.add_flag("--metrics", o.metrics, "report PUR and PRR per view and overall");
        s.add_flag("--json", o.json, "print a JSON report");
        s.add_option("--textures", o.textures,
                     "also write textures generated from the coloured points into this folder");
        s.add_option("--obj", o.obj, "the textured mesh (OBJ + MTL) that uses --textures");
        s.add_option("--gutter", o.gutter, "texels of colour grown around each texture patch")
            ->capture_default_str();
      },
      RunMeshColor);
}

}  // namespace pw::prep
